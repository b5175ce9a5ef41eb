/*
 * template_hand.c — builds the standard template hand (template_hand.h):
 *   1. the designed implicit hand (template_shape.c), sampled on a 2 mm grid
 *      whose first layer is the wrist cut plane;
 *   2. marching tetrahedra (iso_surface.c): a manifold, oriented surface,
 *      open on the cut plane;
 *   3. isotropic remeshing on the implicit surface (remesh.c) with a finer
 *      edge length on the digits than on the palm;
 *   4. control points fitted so that their Loop limit positions lie on the
 *      remeshed (designed) surface;
 *   5. skinning weights from distances to the bones, diffused and masked so
 *      that a digit is driven only by its own joints.
 */
#include "template_hand.h"

#include "iso_surface.h"
#include "mesh_check.h"
#include "remesh.h"
#include "skeleton.h"
#include "template_shape.h"

#include <stdlib.h>
#include <string.h>

#ifndef GRID_STEP
#define GRID_STEP 2.5 /* mm */
#endif
#ifndef REMESH_ITERS
#define REMESH_ITERS 8
#endif
#define LEN_PALM 8.4        /* target edge length on the palm, mm */
#define LEN_DIGIT 5.4       /* on the fingers and thumb, mm */
#ifndef LIMIT_FIT_ITERS
#define LIMIT_FIT_ITERS 30
#endif
#define COARSE 4           /* coarse sampling every 4 fine steps */
#define COARSE_SAFE 12.0   /* mm: |value| beyond which the sign is certain nearby */

/* ---- neighbour table ---------------------------------------------------- */

typedef struct nbr_table {
    int *start, *nb;
    uint8_t *bnd_edge; /* per entry: the edge has one face */
} nbr_table;

typedef struct dir_edge {
    int32_t a, b;
} dir_edge;
static int cmp_dir_edge(const void *pa, const void *pb) {
    const dir_edge *x = pa, *y = pb;
    if (x->a != y->a) return x->a < y->a ? -1 : 1;
    return (x->b > y->b) - (x->b < y->b);
}

static void nbr_free(nbr_table *t) {
    free(t->start); free(t->nb); free(t->bnd_edge);
    memset(t, 0, sizeof *t);
}

static hs_status nbr_build(int nv, int nf, const int32_t *faces, nbr_table *t) {
    memset(t, 0, sizeof *t);
    dir_edge *e = hs__alloc((size_t)nf * 6, sizeof *e, "template edge list");
    t->start = hs__calloc((size_t)nv + 1, sizeof *t->start, "template neighbour index");
    t->nb = hs__alloc((size_t)nf * 6, sizeof *t->nb, "template neighbours");
    t->bnd_edge = hs__alloc((size_t)nf * 6, 1, "template neighbour flags");
    if (!e || !t->start || !t->nb || !t->bnd_edge) {
        free(e);
        nbr_free(t);
        return HS_ERR_NO_MEMORY;
    }
    int n = 0;
    for (int f = 0; f < nf; f++)
        for (int k = 0; k < 3; k++) {
            int a = faces[3 * f + k], b = faces[3 * f + (k + 1) % 3];
            e[n].a = a; e[n].b = b; n++;
            e[n].a = b; e[n].b = a; n++;
        }
    qsort(e, (size_t)n, sizeof *e, cmp_dir_edge);
    int m = 0;
    for (int i = 0; i < n;) {
        int j = i;
        while (j < n && e[j].a == e[i].a && e[j].b == e[i].b) j++;
        t->nb[m] = e[i].b;
        t->bnd_edge[m] = (j - i) == 1;
        t->start[e[i].a + 1]++;
        m++;
        i = j;
    }
    for (int v = 0; v < nv; v++) t->start[v + 1] += t->start[v];
    free(e);
    return HS_OK;
}

static void limit_apply(int nv, const double *v, const nbr_table *t, double *out) {
    for (int i = 0; i < nv; i++) {
        int s = t->start[i], e = t->start[i + 1], n = e - s;
        bool bnd = false;
        for (int j = s; j < e; j++) bnd |= t->bnd_edge[j];
        double acc[3] = {0, 0, 0};
        if (bnd) {
            for (int j = s; j < e; j++)
                if (t->bnd_edge[j]) hs__v3_add(acc, v + 3 * t->nb[j], acc);
            for (int k = 0; k < 3; k++) out[3 * i + k] = (4.0 * v[3 * i + k] + acc[k]) / 6.0;
            continue;
        }
        if (n == 0) {
            memcpy(out + 3 * i, v + 3 * i, 3 * sizeof *out);
            continue;
        }
        double c = 3.0 / 8.0 + 0.25 * cos(2.0 * 3.14159265358979323846 / n);
        double beta = (5.0 / 8.0 - c * c) / n;
        double chi = 1.0 / (n + 3.0 / (8.0 * beta));
        for (int j = s; j < e; j++) hs__v3_add(acc, v + 3 * t->nb[j], acc);
        for (int k = 0; k < 3; k++) out[3 * i + k] = (1.0 - n * chi) * v[3 * i + k] + chi * acc[k];
    }
}

hs_status hs__loop_limit_positions(int nv, const double *v, int nf, const int32_t *faces,
                                   double *limit) {
    if (nv <= 0 || nf <= 0 || !v || !faces || !limit)
        return hs__error(HS_ERR_INVALID_ARGUMENT, "hs__loop_limit_positions: bad arguments");
    for (long i = 0; i < 3L * nf; i++)
        if (faces[i] < 0 || faces[i] >= nv)
            return hs__error(HS_ERR_OUT_OF_RANGE, "hs__loop_limit_positions: face %ld vertex %d", i / 3,
                             (int)faces[i]);
    nbr_table t;
    HS_TRY(nbr_build(nv, nf, faces, &t));
    limit_apply(nv, v, &t, limit);
    nbr_free(&t);
    return HS_OK;
}

/* ---- callbacks for the remesher ------------------------------------------ */

static double cb_eval(const void *ctx, const double p[3]) {
    return hs__hand_shape_eval((const hs__hand_shape *)ctx, p);
}
static double cb_eval_grad(const void *ctx, const double p[3], double g[3]) {
    return hs__hand_shape_grad((const hs__hand_shape *)ctx, p, g);
}
static double cb_target_len(const void *ctx, const double p[3]) {
    double d = hs__hand_shape_palm((const hs__hand_shape *)ctx, p);
    double t = (d - 1.0) / 9.0;
    t = t < 0 ? 0 : (t > 1 ? 1 : t);
    t = t * t * (3 - 2 * t);
    return LEN_PALM + t * (LEN_DIGIT - LEN_PALM);
}

/* ---- skinning ------------------------------------------------------------- */

static double seg_dist(const double *p, const double *a, const double *b) {
    double ab[3], ap[3];
    hs__v3_sub(b, a, ab);
    hs__v3_sub(p, a, ap);
    double l2 = hs__v3_dot(ab, ab);
    double t = l2 > 0 ? hs__v3_dot(ap, ab) / l2 : 0;
    t = t < 0 ? 0 : (t > 1 ? 1 : t);
    double d[3];
    for (int k = 0; k < 3; k++) d[k] = ap[k] - t * ab[k];
    return hs__v3_norm(d);
}

static bool is_tip(int j) { return j != 0 && hs__joint_segment(j) == (hs__joint_digit(j) == 0 ? 3 : 4); }
/* a phalanx joint: thumb 2,3; fingers segment 1..3 */
static bool is_phalanx(int j) {
    if (j == 0 || is_tip(j)) return false;
    return hs__joint_segment(j) >= 1;
}

/* Weights: inverse fourth power of the distance to each bone, restricted to
 * the palm joints (wrist and the five metacarpals) and the phalanges of the
 * nearest digit only, so a digit never carries another digit's phalanges.
 * Where two digits are about equally near (the webs) the phalanx weights
 * fade out (over WEB_DELTA of distance difference), so neighbouring vertices
 * on either side of a web agree on the palm joints and differ little. Four diffusion rounds over the
 * mesh, the mask again, the 4 largest, renormalized. The forearm stub
 * (y < FOREARM_Y) belongs to the wrist. */
#define WEB_DELTA 24.0    /* mm: phalanges fade where two digits are this close */
#define WEB_U0 24.0      /* mm from the MCP: the webs */
#define WEB_U1 36.0
#define WRIST_RADIUS 14.0 /* mm: the wrist bone acts as a thick capsule */
#define FOREARM_Y -6.0 /* mm */
#define SKIN_DIFFUSION 8

static double smoothstep01(double t) {
    t = t < 0 ? 0 : (t > 1 ? 1 : t);
    return t * t * (3 - 2 * t);
}

static hs_status build_skin(const hs__hand_shape *s, int nv, const double *v /* mm */, int nf,
                            const int32_t *faces, int32_t *sj, double *sw) {
    const double *J = s->joints;
    double bone_a[HS_NUM_JOINTS][3], bone_b[HS_NUM_JOINTS][3];
    bool has_bone[HS_NUM_JOINTS];
    for (int j = 0; j < HS_NUM_JOINTS; j++) {
        has_bone[j] = !is_tip(j);
        memcpy(bone_a[j], J + 3 * j, sizeof bone_a[j]);
        memcpy(bone_b[j], J + 3 * (j + 1 < HS_NUM_JOINTS ? j + 1 : j), sizeof bone_b[j]);
    }
    /* the wrist bone: forearm stub and the proximal palm */
    bone_a[0][0] = 0; bone_a[0][1] = s->y_cut - 10.0; bone_a[0][2] = -2.5;
    bone_b[0][0] = 0; bone_b[0][1] = 6.0; bone_b[0][2] = -2.5;

    double *w = hs__calloc((size_t)nv * HS_NUM_JOINTS, sizeof *w, "template skin weights");
    double *w2 = hs__calloc((size_t)nv * HS_NUM_JOINTS, sizeof *w2, "template skin weights");
    int *digit = hs__alloc((size_t)nv, sizeof *digit, "template skin regions");
    nbr_table t;
    hs_status st = HS_OK;
    if (!w || !w2 || !digit) { st = HS_ERR_NO_MEMORY; goto done; }
    st = nbr_build(nv, nf, faces, &t);
    if (st != HS_OK) goto done;

    for (int i = 0; i < nv; i++) {
        const double *p = v + 3 * i;
        double *wi = w + (size_t)i * HS_NUM_JOINTS;
        /* nearest and second-nearest digit by their phalanges */
        double dig_d[5] = {INFINITY, INFINITY, INFINITY, INFINITY, INFINITY};
        for (int j = 0; j < HS_NUM_JOINTS; j++) {
            if (!has_bone[j] || !is_phalanx(j)) continue;
            double d = seg_dist(p, bone_a[j], bone_b[j]);
            int dg = hs__joint_digit(j);
            if (d < dig_d[dg]) dig_d[dg] = d;
        }
        int bd = 0;
        for (int dg = 1; dg < 5; dg++)
            if (dig_d[dg] < dig_d[bd]) bd = dg;
        double second = INFINITY;
        for (int dg = 0; dg < 5; dg++)
            if (dg != bd && dig_d[dg] < second) second = dig_d[dg];
        digit[i] = p[1] < FOREARM_Y ? -1 : bd;
        /* between two digits (a web) the phalanges fade out; beyond the web
         * (WEB_U0..WEB_U1 along the proximal phalanx) they take over */
        double fade = smoothstep01((second - dig_d[bd]) / WEB_DELTA);
        {
            int jm = bd == 0 ? 2 : 5 * bd + 1; /* MCP of the digit */
            double ax[3], d[3];
            hs__v3_sub(J + 3 * (jm + 1), J + 3 * jm, ax);
            hs__v3_sub(p, J + 3 * jm, d);
            double u = hs__v3_dot(d, ax) / hs__v3_norm(ax);
            double u0 = bd == 0 ? 0.0 : WEB_U0, u1 = bd == 0 ? 10.0 : WEB_U1;
            double along = smoothstep01((u - u0) / (u1 - u0));
            if (along > fade) fade = along;
        }
        /* w = fade * (own digit + palm joints) + (1 - fade) * (palm joints), each normalized */
        double raw[HS_NUM_JOINTS], s_all = 0, s_palm = 0;
        for (int j = 0; j < HS_NUM_JOINTS; j++) {
            raw[j] = 0;
            if (!has_bone[j]) continue;
            if (is_phalanx(j) && hs__joint_digit(j) != bd) continue;
            double dd = seg_dist(p, bone_a[j], bone_b[j]);
            if (j == 0) dd -= WRIST_RADIUS;
            if (dd < 1.0) dd = 1.0;
            raw[j] = 1.0 / (dd * dd * dd * dd);
            s_all += raw[j];
            if (!is_phalanx(j)) s_palm += raw[j];
        }
        for (int j = 0; j < HS_NUM_JOINTS; j++)
            wi[j] = fade * raw[j] / s_all + (is_phalanx(j) ? 0.0 : (1.0 - fade) * raw[j] / s_palm);
    }
    for (int round = 0; round < 2; round++) {
        for (int i = 0; i < nv; i++) {
            double *wi = w + (size_t)i * HS_NUM_JOINTS;
            for (int j = 0; j < HS_NUM_JOINTS; j++) {
                bool allowed = has_bone[j];
                if (digit[i] < 0) allowed = j == 0;
                else if (is_phalanx(j)) allowed = allowed && hs__joint_digit(j) == digit[i];
                if (!allowed) wi[j] = 0;
            }
            double sum = 0;
            for (int j = 0; j < HS_NUM_JOINTS; j++) sum += wi[j];
            if (!(sum > 0)) { wi[0] = 1; sum = 1; }
            for (int j = 0; j < HS_NUM_JOINTS; j++) wi[j] /= sum;
        }
        if (round == 1) break;
        for (int it = 0; it < SKIN_DIFFUSION; it++) {
            for (int i = 0; i < nv; i++) {
                double *o = w2 + (size_t)i * HS_NUM_JOINTS;
                const double *wi = w + (size_t)i * HS_NUM_JOINTS;
                int n = t.start[i + 1] - t.start[i];
                for (int j = 0; j < HS_NUM_JOINTS; j++) o[j] = n > 0 ? 0.5 * wi[j] : wi[j];
                for (int q = t.start[i]; q < t.start[i + 1]; q++) {
                    const double *wn = w + (size_t)t.nb[q] * HS_NUM_JOINTS;
                    for (int j = 0; j < HS_NUM_JOINTS; j++) o[j] += 0.5 * wn[j] / n;
                }
            }
            double *tmp = w; w = w2; w2 = tmp;
        }
    }
    /* keep the 4 largest */
    for (int i = 0; i < nv; i++) {
        const double *wi = w + (size_t)i * HS_NUM_JOINTS;
        int idx[HS_MAX_INFLUENCES];
        double val[HS_MAX_INFLUENCES];
        for (int k = 0; k < HS_MAX_INFLUENCES; k++) { idx[k] = 0; val[k] = -1; }
        for (int j = 0; j < HS_NUM_JOINTS; j++) {
            double x = wi[j];
            if (x <= 0) continue;
            int k = HS_MAX_INFLUENCES;
            while (k > 0 && val[k - 1] < x) k--;
            if (k >= HS_MAX_INFLUENCES) continue;
            for (int q = HS_MAX_INFLUENCES - 1; q > k; q--) { val[q] = val[q - 1]; idx[q] = idx[q - 1]; }
            val[k] = x;
            idx[k] = j;
        }
        double sum = 0;
        for (int k = 0; k < HS_MAX_INFLUENCES; k++) {
            if (val[k] < 1e-4) { val[k] = 0; idx[k] = 0; }
            sum += val[k];
        }
        if (!(sum > 0)) { val[0] = 1; idx[0] = 0; sum = 1; }
        for (int k = 0; k < HS_MAX_INFLUENCES; k++) {
            sj[HS_MAX_INFLUENCES * i + k] = idx[k];
            sw[HS_MAX_INFLUENCES * i + k] = val[k] / sum;
        }
        /* make the sum exact: put the rounding on the largest weight */
        double s2 = 0;
        for (int k = 1; k < HS_MAX_INFLUENCES; k++) s2 += sw[HS_MAX_INFLUENCES * i + k];
        sw[HS_MAX_INFLUENCES * i] = 1.0 - s2;
    }
    nbr_free(&t);
done:
    free(w); free(w2); free(digit);
    return st;
}

/* ---- the build -------------------------------------------------------------- */

void hs__template_free(hs__template_data *t) {
    if (!t) return;
    free(t->verts); free(t->faces); free(t->skin_joint); free(t->skin_weight);
    memset(t, 0, sizeof *t);
}

hs_status hs__template_build(hs__template_data *out) {
    if (!out) return hs__error(HS_ERR_INVALID_ARGUMENT, "hs__template_build: out is NULL");
    memset(out, 0, sizeof *out);
    hs__hand_shape *s = hs__alloc(1, sizeof *s, "template shape");
    if (!s) return HS_ERR_NO_MEMORY;
    hs__hand_shape_init(s);

    /* 1. sample */
    int dim[3];
    for (int k = 0; k < 3; k++) dim[k] = (int)ceil((s->box_hi[k] - s->box_lo[k]) / GRID_STEP) + 1;
    size_t npts = (size_t)dim[0] * dim[1] * dim[2];
    double *val = hs__alloc(npts, sizeof *val, "template grid");
    double *verts = NULL, *target = NULL, *lim = NULL, *nrm = NULL;
    int32_t *faces = NULL;
    int nv = 0, nf = 0;
    hs_status st = HS_OK;
    nbr_table t = {0};
    if (!val) { free(s); return HS_ERR_NO_MEMORY; }
    /* coarse samples every COARSE fine steps: a fine sample near a coarse
     * one that is far from the surface only needs its sign */
    int cd[3];
    for (int k = 0; k < 3; k++) cd[k] = (dim[k] - 1) / COARSE + 2;
    double *cval = hs__alloc((size_t)cd[0] * cd[1] * cd[2], sizeof *cval, "template coarse grid");
    if (!cval) { free(val); free(s); return HS_ERR_NO_MEMORY; }
    for (int i = 0; i < cd[0]; i++)
        for (int j = 0; j < cd[1]; j++)
            for (int k = 0; k < cd[2]; k++) {
                double p[3] = {s->box_lo[0] + GRID_STEP * COARSE * i, s->box_lo[1] + GRID_STEP * COARSE * j,
                               s->box_lo[2] + GRID_STEP * COARSE * k};
                cval[((size_t)i * cd[1] + j) * cd[2] + k] = hs__hand_shape_eval(s, p);
            }
    for (int i = 0; i < dim[0]; i++)
        for (int j = 0; j < dim[1]; j++)
            for (int k = 0; k < dim[2]; k++) {
                int ci = (i + COARSE / 2) / COARSE, cj = (j + COARSE / 2) / COARSE, ck = (k + COARSE / 2) / COARSE;
                double fc = cval[((size_t)ci * cd[1] + cj) * cd[2] + ck];
                double f;
                if (fabs(fc) > COARSE_SAFE) {
                    f = fc;
                } else {
                    double p[3] = {s->box_lo[0] + GRID_STEP * i, s->box_lo[1] + GRID_STEP * j,
                                   s->box_lo[2] + GRID_STEP * k};
                    f = hs__hand_shape_eval(s, p);
                }
                if (f == 0) f = 1e-9;
                val[((size_t)i * dim[1] + j) * dim[2] + k] = f;
            }
    free(cval);
    /* 2. extract */
    st = hs__iso_extract(dim[0], dim[1], dim[2], s->box_lo, GRID_STEP, val, &verts, &nv, &faces, &nf);
    free(val);
    if (st != HS_OK) goto fail;
    /* 3. remesh */
    {
        hs__remesh_params prm = {cb_eval, cb_eval_grad, cb_target_len, s, s->y_cut, REMESH_ITERS, 1.0};
        st = hs__remesh(&prm, &verts, &nv, &faces, &nf);
        if (st != HS_OK) goto fail;
    }
    {
        hs__mesh_report r;
        st = hs__mesh_analyze(nv, nf, faces, &r);
        if (st != HS_OK) goto fail;
        if (r.non_manifold_edges || r.non_manifold_vertices || r.inconsistent_edges ||
            r.degenerate_faces || r.boundary_loops != 1 || r.components != 1) {
            st = hs__error(HS_ERR_INTERNAL,
                           "hs__template_build: generated mesh is not a manifold disc (nm edges %d, "
                           "nm vertices %d, inconsistent %d, boundary loops %d, components %d)",
                           r.non_manifold_edges, r.non_manifold_vertices, r.inconsistent_edges,
                           r.boundary_loops, r.components);
            goto fail;
        }
    }
    /* 4. control points whose Loop limit is the designed surface */
    target = hs__alloc((size_t)nv * 3, sizeof *target, "template limit targets");
    lim = hs__alloc((size_t)nv * 3, sizeof *lim, "template limit positions");
    if (!target || !lim) { st = HS_ERR_NO_MEMORY; goto fail; }
    memcpy(target, verts, (size_t)nv * 3 * sizeof *target);
    st = nbr_build(nv, nf, faces, &t);
    if (st != HS_OK) goto fail;
    /* Normal-only correction: moving control points along the surface normal
     * puts the limit points on the surface without amplifying the tangential
     * irregularity of the remeshed vertices (the inverse of the limit mask
     * amplifies high frequencies up to 4x). */
    nrm = hs__alloc((size_t)nv * 3, sizeof *nrm, "template normals");
    if (!nrm) { st = HS_ERR_NO_MEMORY; goto fail; }
    for (int i = 0; i < nv; i++) {
        double *n = nrm + 3 * i;
        hs__hand_shape_grad(s, target + 3 * i, n);
        if (target[3 * i + 1] == s->y_cut) n[1] = 0; /* boundary: stay in the cut plane */
        double l = hs__v3_norm(n);
        for (int k = 0; k < 3; k++) n[k] = l > 0 ? n[k] / l : 0;
    }
    for (int it = 0; it < LIMIT_FIT_ITERS; it++) {
        limit_apply(nv, verts, &t, lim);
        for (int i = 0; i < nv; i++) {
            double d[3], *n = nrm + 3 * i;
            hs__v3_sub(target + 3 * i, lim + 3 * i, d);
            double r = hs__v3_dot(d, n);
            for (int k = 0; k < 3; k++) verts[3 * i + k] += r * n[k];
        }
    }
    nbr_free(&t);
    /* 5. skinning (in mm) */
    out->skin_joint = hs__alloc((size_t)nv * HS_MAX_INFLUENCES, sizeof *out->skin_joint, "template skin joints");
    out->skin_weight = hs__alloc((size_t)nv * HS_MAX_INFLUENCES, sizeof *out->skin_weight, "template skin weights");
    if (!out->skin_joint || !out->skin_weight) { st = HS_ERR_NO_MEMORY; goto fail; }
    st = build_skin(s, nv, target, nf, faces, out->skin_joint, out->skin_weight);
    if (st != HS_OK) goto fail;
    /* to metres */
    for (int i = 0; i < 3 * nv; i++) verts[i] *= 1e-3;
    for (int i = 0; i < 3 * HS_NUM_JOINTS; i++) out->joints[i] = s->joints[i] * 1e-3;
    /* boundary vertices exactly on the cut plane */
    {
        double yc = s->y_cut * 1e-3;
        for (int i = 0; i < nv; i++)
            if (fabs(verts[3 * i + 1] - yc) < 1e-9) verts[3 * i + 1] = HS__TEMPLATE_Y_CUT;
    }
    out->nv = nv;
    out->nf = nf;
    out->verts = verts;
    out->faces = faces;
    free(target); free(lim); free(nrm); free(s);
    return HS_OK;
fail:
    nbr_free(&t);
    free(verts); free(faces); free(target); free(lim); free(nrm); free(s);
    free(out->skin_joint); free(out->skin_weight);
    memset(out, 0, sizeof *out);
    return st;
}
