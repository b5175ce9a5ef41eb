/*
 * mesh_check.c — triangle mesh topology report, self-intersection search and
 * generalized winding number (see mesh_check.h).
 */
#include "mesh_check.h"

#include <stdlib.h>
#include <string.h>

/* ---- union-find --------------------------------------------------------- */

static int uf_find(int *p, int x) {
    while (p[x] != x) {
        p[x] = p[p[x]];
        x = p[x];
    }
    return x;
}
static void uf_union(int *p, int a, int b) {
    a = uf_find(p, a);
    b = uf_find(p, b);
    if (a == b) return;
    if (a < b) p[b] = a; else p[a] = b;
}

typedef struct half_edge {
    int32_t lo, hi; /* sorted endpoints */
    int32_t face;
    int32_t forward; /* 1 if the face traverses lo -> hi */
} half_edge;

static int cmp_half_edge(const void *pa, const void *pb) {
    const half_edge *a = pa, *b = pb;
    if (a->lo != b->lo) return a->lo < b->lo ? -1 : 1;
    if (a->hi != b->hi) return a->hi < b->hi ? -1 : 1;
    if (a->face != b->face) return a->face < b->face ? -1 : 1;
    return 0;
}

static int corner_of(const int32_t *faces, int f, int v) {
    for (int k = 0; k < 3; k++)
        if (faces[3 * f + k] == v) return 3 * f + k;
    return 3 * f;
}

hs_status hs__mesh_analyze(int nv, int nf, const int32_t *faces, hs__mesh_report *r) {
    if (!r) return hs__error(HS_ERR_INVALID_ARGUMENT, "hs__mesh_analyze: report is NULL");
    memset(r, 0, sizeof *r);
    if (nv < 0 || nf < 0)
        return hs__error(HS_ERR_INVALID_ARGUMENT, "hs__mesh_analyze: negative count (nv %d, nf %d)",
                         nv, nf);
    if (nf > 0 && !faces) return hs__error(HS_ERR_INVALID_ARGUMENT, "hs__mesh_analyze: faces is NULL");
    for (long i = 0; i < 3L * nf; i++)
        if (faces[i] < 0 || faces[i] >= nv)
            return hs__error(HS_ERR_OUT_OF_RANGE,
                             "hs__mesh_analyze: face %ld corner %ld has vertex %d outside [0, %d)",
                             i / 3, i % 3, (int)faces[i], nv);
    if (nf == 0) return HS_OK;

    half_edge *he = hs__alloc((size_t)nf * 3, sizeof *he, "mesh_analyze edges");
    int *cp = hs__alloc((size_t)nf * 3, sizeof *cp, "mesh_analyze corners");
    int *vp = hs__alloc((size_t)nv, sizeof *vp, "mesh_analyze vertex sets");
    int *bp = hs__alloc((size_t)nv, sizeof *bp, "mesh_analyze boundary sets");
    int *mark = hs__alloc((size_t)nv, sizeof *mark, "mesh_analyze marks");
    if (!he || !cp || !vp || !bp || !mark) {
        free(he); free(cp); free(vp); free(bp); free(mark);
        return HS_ERR_NO_MEMORY;
    }
    int nhe = 0;
    for (int f = 0; f < nf; f++) {
        const int32_t *t = faces + 3 * f;
        if (t[0] == t[1] || t[1] == t[2] || t[2] == t[0]) {
            r->degenerate_faces++;
            continue;
        }
        for (int k = 0; k < 3; k++) {
            int a = t[k], b = t[(k + 1) % 3];
            half_edge e = {a < b ? a : b, a < b ? b : a, f, a < b};
            he[nhe++] = e;
        }
    }
    qsort(he, (size_t)nhe, sizeof *he, cmp_half_edge);
    for (int i = 0; i < 3 * nf; i++) cp[i] = i;
    for (int i = 0; i < nv; i++) vp[i] = bp[i] = i;

    int n_edges = 0;
    for (int i = 0; i < nhe;) {
        int j = i;
        while (j < nhe && he[j].lo == he[i].lo && he[j].hi == he[i].hi) j++;
        int cnt = j - i;
        n_edges++;
        uf_union(vp, he[i].lo, he[i].hi);
        if (cnt == 1) {
            r->boundary_edges++;
            uf_union(bp, he[i].lo, he[i].hi);
        } else if (cnt == 2) {
            if (he[i].forward == he[i + 1].forward) r->inconsistent_edges++;
        } else {
            r->non_manifold_edges++;
        }
        for (int k = i + 1; k < j; k++) {
            uf_union(cp, corner_of(faces, he[i].face, he[i].lo), corner_of(faces, he[k].face, he[i].lo));
            uf_union(cp, corner_of(faces, he[i].face, he[i].hi), corner_of(faces, he[k].face, he[i].hi));
        }
        i = j;
    }
    /* fans per vertex */
    for (int v = 0; v < nv; v++) mark[v] = -1;
    int n_ref = 0;
    for (int f = 0; f < nf; f++) {
        const int32_t *t = faces + 3 * f;
        if (t[0] == t[1] || t[1] == t[2] || t[2] == t[0]) continue;
        for (int k = 0; k < 3; k++) {
            int v = t[k], root = uf_find(cp, 3 * f + k);
            if (mark[v] == -1) {
                mark[v] = root;
                n_ref++;
            } else if (mark[v] >= 0 && mark[v] != root) {
                mark[v] = -2; /* flagged once */
                r->non_manifold_vertices++;
            }
        }
    }
    /* components and boundary loops: count roots */
    for (int v = 0; v < nv; v++) {
        if (mark[v] == -1) continue;
        if (uf_find(vp, v) == v) r->components++;
    }
    for (int i = 0; i < nhe; i++) mark[he[i].lo] = mark[he[i].hi] = 0;
    for (int i = 0; i < nhe;) {
        int j = i;
        while (j < nhe && he[j].lo == he[i].lo && he[j].hi == he[i].hi) j++;
        if (j - i == 1) mark[he[i].lo] = mark[he[i].hi] = 1;
        i = j;
    }
    for (int v = 0; v < nv; v++)
        if (mark[v] == 1 && uf_find(bp, v) == v) r->boundary_loops++;
    r->euler_characteristic = n_ref - n_edges + (nf - r->degenerate_faces);
    free(he); free(cp); free(vp); free(bp); free(mark);
    return HS_OK;
}

/* ---- triangle-triangle intersection ------------------------------------ */

static void tri_normal(const double *a, const double *b, const double *c, double *n) {
    double e1[3], e2[3];
    hs__v3_sub(b, a, e1);
    hs__v3_sub(c, a, e2);
    hs__v3_cross(e1, e2, n);
}

/* Does segment pq meet triangle abc (non-coplanar case)? */
static bool seg_tri(const double *p, const double *q, const double *a, const double *b,
                    const double *c) {
    double n[3], ap[3], aq[3];
    tri_normal(a, b, c, n);
    hs__v3_sub(p, a, ap);
    hs__v3_sub(q, a, aq);
    double dp = hs__v3_dot(n, ap), dq = hs__v3_dot(n, aq);
    if ((dp > 0 && dq > 0) || (dp < 0 && dq < 0) || dp == dq) return false;
    double t = dp / (dp - dq), x[3];
    for (int k = 0; k < 3; k++) x[k] = p[k] + t * (q[k] - p[k]);
    /* inside test: same side of the three edges */
    const double *v[3] = {a, b, c};
    for (int k = 0; k < 3; k++) {
        double e[3], w[3], cr[3];
        hs__v3_sub(v[(k + 1) % 3], v[k], e);
        hs__v3_sub(x, v[k], w);
        hs__v3_cross(e, w, cr);
        if (hs__v3_dot(cr, n) < 0) return false;
    }
    return true;
}

/* 2D segment intersection (proper or touching). */
static bool seg2(const double *a, const double *b, const double *c, const double *d) {
    double d1 = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
    double d2 = (b[0] - a[0]) * (d[1] - a[1]) - (b[1] - a[1]) * (d[0] - a[0]);
    double d3 = (d[0] - c[0]) * (a[1] - c[1]) - (d[1] - c[1]) * (a[0] - c[0]);
    double d4 = (d[0] - c[0]) * (b[1] - c[1]) - (d[1] - c[1]) * (b[0] - c[0]);
    return ((d1 >= 0) != (d2 >= 0) || d1 == 0 || d2 == 0) &&
           ((d3 >= 0) != (d4 >= 0) || d3 == 0 || d4 == 0) &&
           !(d1 == 0 && d2 == 0 && d3 == 0 && d4 == 0 &&
             (fmax(a[0], b[0]) < fmin(c[0], d[0]) || fmax(c[0], d[0]) < fmin(a[0], b[0]) ||
              fmax(a[1], b[1]) < fmin(c[1], d[1]) || fmax(c[1], d[1]) < fmin(a[1], b[1])));
}
static bool point_in_tri2(const double *p, const double *a, const double *b, const double *c) {
    double s1 = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
    double s2 = (c[0] - b[0]) * (p[1] - b[1]) - (c[1] - b[1]) * (p[0] - b[0]);
    double s3 = (a[0] - c[0]) * (p[1] - c[1]) - (a[1] - c[1]) * (p[0] - c[0]);
    return (s1 >= 0 && s2 >= 0 && s3 >= 0) || (s1 <= 0 && s2 <= 0 && s3 <= 0);
}

static bool coplanar_tri_tri(const double *n, const double *const A[3], const double *const B[3]) {
    int ax = 0; /* drop the largest normal component */
    if (fabs(n[1]) > fabs(n[ax])) ax = 1;
    if (fabs(n[2]) > fabs(n[ax])) ax = 2;
    int i0 = ax == 0 ? 1 : 0, i1 = ax == 2 ? 1 : 2;
    double a[3][2], b[3][2];
    for (int k = 0; k < 3; k++) {
        a[k][0] = A[k][i0]; a[k][1] = A[k][i1];
        b[k][0] = B[k][i0]; b[k][1] = B[k][i1];
    }
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            if (seg2(a[i], a[(i + 1) % 3], b[j], b[(j + 1) % 3])) return true;
    return point_in_tri2(a[0], b[0], b[1], b[2]) || point_in_tri2(b[0], a[0], a[1], a[2]);
}

static bool tri_tri(const double *const A[3], const double *const B[3]) {
    double na[3], nb[3];
    tri_normal(A[0], A[1], A[2], na);
    tri_normal(B[0], B[1], B[2], nb);
    double db[3], da[3];
    for (int k = 0; k < 3; k++) {
        double w[3];
        hs__v3_sub(B[k], A[0], w);
        db[k] = hs__v3_dot(na, w);
        hs__v3_sub(A[k], B[0], w);
        da[k] = hs__v3_dot(nb, w);
    }
    if ((db[0] > 0 && db[1] > 0 && db[2] > 0) || (db[0] < 0 && db[1] < 0 && db[2] < 0)) return false;
    if ((da[0] > 0 && da[1] > 0 && da[2] > 0) || (da[0] < 0 && da[1] < 0 && da[2] < 0)) return false;
    if (db[0] == 0 && db[1] == 0 && db[2] == 0) return coplanar_tri_tri(na, A, B);
    for (int k = 0; k < 3; k++) {
        if (seg_tri(A[k], A[(k + 1) % 3], B[0], B[1], B[2])) return true;
        if (seg_tri(B[k], B[(k + 1) % 3], A[0], A[1], A[2])) return true;
    }
    return false;
}

hs_status hs__mesh_self_intersections(int nv, const double *v, int nf, const int32_t *faces,
                                      int max_pairs, int32_t *pairs, int *count) {
    if (!count) return hs__error(HS_ERR_INVALID_ARGUMENT, "hs__mesh_self_intersections: count is NULL");
    *count = 0;
    if (nv < 0 || nf < 0 || (nf > 0 && (!v || !faces)))
        return hs__error(HS_ERR_INVALID_ARGUMENT, "hs__mesh_self_intersections: bad mesh arguments");
    for (long i = 0; i < 3L * nf; i++)
        if (faces[i] < 0 || faces[i] >= nv)
            return hs__error(HS_ERR_OUT_OF_RANGE,
                             "hs__mesh_self_intersections: face %ld has vertex %d outside [0, %d)",
                             i / 3, (int)faces[i], nv);
    if (nf < 2) return HS_OK;
    double *box = hs__alloc((size_t)nf * 6, sizeof *box, "self_intersections boxes");
    if (!box) return HS_ERR_NO_MEMORY;
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    double mean_ext = 0;
    for (int f = 0; f < nf; f++) {
        double *b = box + 6 * f;
        for (int k = 0; k < 3; k++) { b[k] = INFINITY; b[3 + k] = -INFINITY; }
        for (int c = 0; c < 3; c++) {
            const double *p = v + 3 * faces[3 * f + c];
            for (int k = 0; k < 3; k++) {
                if (!isfinite(p[k])) {
                    free(box);
                    return hs__error(HS_ERR_INVALID_ARGUMENT,
                                     "hs__mesh_self_intersections: vertex %d is not finite",
                                     (int)faces[3 * f + c]);
                }
                b[k] = fmin(b[k], p[k]);
                b[3 + k] = fmax(b[3 + k], p[k]);
            }
        }
        for (int k = 0; k < 3; k++) {
            lo[k] = fmin(lo[k], b[k]);
            hi[k] = fmax(hi[k], b[3 + k]);
            mean_ext += b[3 + k] - b[k];
        }
    }
    mean_ext /= 3.0 * nf;
    double cell = mean_ext > 0 ? 1.5 * mean_ext : 1.0;
    int dim[3];
    for (;;) { /* at most ~8 cells per triangle */
        double total = 1;
        for (int k = 0; k < 3; k++) {
            double n = floor((hi[k] - lo[k]) / cell) + 1;
            if (n > 256) n = 256;
            dim[k] = (int)n;
            total *= n;
        }
        if (total <= 8.0 * nf + 4096) break;
        cell *= 1.25;
    }
    double inv[3];
    for (int k = 0; k < 3; k++) inv[k] = (hi[k] > lo[k]) ? dim[k] / (hi[k] - lo[k]) * (1 - 1e-12) : 0;
    size_t ncell = (size_t)dim[0] * dim[1] * dim[2];
    int *start = hs__calloc(ncell + 1, sizeof *start, "self_intersections grid");
    if (!start) { free(box); return HS_ERR_NO_MEMORY; }
    /* counting pass, then fill (CSR) */
    int *items = NULL;
    size_t nitems = 0;
    for (int pass = 0; pass < 2; pass++) {
        for (int f = 0; f < nf; f++) {
            int c0[3], c1[3];
            for (int k = 0; k < 3; k++) {
                c0[k] = (int)((box[6 * f + k] - lo[k]) * inv[k]);
                c1[k] = (int)((box[6 * f + 3 + k] - lo[k]) * inv[k]);
                if (c1[k] >= dim[k]) c1[k] = dim[k] - 1;
                if (c0[k] >= dim[k]) c0[k] = dim[k] - 1;
            }
            for (int x = c0[0]; x <= c1[0]; x++)
                for (int y = c0[1]; y <= c1[1]; y++)
                    for (int z = c0[2]; z <= c1[2]; z++) {
                        size_t id = ((size_t)x * dim[1] + y) * dim[2] + z;
                        if (pass == 0) start[id + 1]++;
                        else items[start[id]++] = f;
                    }
        }
        if (pass == 0) {
            for (size_t i = 0; i < ncell; i++) start[i + 1] += start[i];
            nitems = (size_t)start[ncell];
            items = hs__alloc(nitems ? nitems : 1, sizeof *items, "self_intersections cells");
            if (!items) { free(box); free(start); return HS_ERR_NO_MEMORY; }
        }
    }
    /* after fill, start[i] is the end of cell i; shift back */
    for (size_t i = ncell; i > 0; i--) start[i] = start[i - 1];
    start[0] = 0;
    int n_found = 0;
    for (size_t id = 0; id < ncell; id++) {
        int x = (int)(id / ((size_t)dim[1] * dim[2])), y = (int)((id / dim[2]) % dim[1]),
            z = (int)(id % dim[2]);
        int cc[3] = {x, y, z};
        for (int i = start[id]; i < start[id + 1]; i++) {
            int f = items[i];
            const double *bf = box + 6 * f;
            for (int j = i + 1; j < start[id + 1]; j++) {
                int g = items[j];
                const double *bg = box + 6 * g;
                bool overlap = true, owner = true;
                for (int k = 0; k < 3 && overlap; k++) {
                    double l = fmax(bf[k], bg[k]), h = fmin(bf[3 + k], bg[3 + k]);
                    if (l > h) overlap = false;
                    int c = (int)((l - lo[k]) * inv[k]);
                    if (c >= dim[k]) c = dim[k] - 1;
                    if (c != cc[k]) owner = false;
                }
                if (!overlap || !owner) continue;
                const int32_t *tf = faces + 3 * f, *tg = faces + 3 * g;
                bool share = false;
                for (int a = 0; a < 3; a++)
                    for (int b = 0; b < 3; b++)
                        if (tf[a] == tg[b]) share = true;
                if (share) continue;
                const double *A[3] = {v + 3 * tf[0], v + 3 * tf[1], v + 3 * tf[2]};
                const double *B[3] = {v + 3 * tg[0], v + 3 * tg[1], v + 3 * tg[2]};
                if (tri_tri(A, B)) {
                    if (pairs && n_found < max_pairs) {
                        pairs[2 * n_found] = f < g ? f : g;
                        pairs[2 * n_found + 1] = f < g ? g : f;
                    }
                    n_found++;
                }
            }
        }
    }
    free(box); free(start); free(items);
    *count = n_found;
    return HS_OK;
}

double hs__mesh_winding_number(int nv, const double *v, int nf, const int32_t *faces,
                               const double p[3]) {
    (void)nv;
    double sum = 0;
    for (int f = 0; f < nf; f++) {
        double a[3], b[3], c[3];
        hs__v3_sub(v + 3 * faces[3 * f], p, a);
        hs__v3_sub(v + 3 * faces[3 * f + 1], p, b);
        hs__v3_sub(v + 3 * faces[3 * f + 2], p, c);
        double la = hs__v3_norm(a), lb = hs__v3_norm(b), lc = hs__v3_norm(c), bc[3];
        hs__v3_cross(b, c, bc);
        double num = hs__v3_dot(a, bc);
        double den = la * lb * lc + hs__v3_dot(a, b) * lc + hs__v3_dot(b, c) * la + hs__v3_dot(c, a) * lb;
        sum += 2.0 * atan2(num, den);
    }
    return sum / (4.0 * 3.14159265358979323846);
}

double hs__mesh_signed_volume(int nv, const double *v, int nf, const int32_t *faces) {
    (void)nv;
    double vol = 0;
    for (int f = 0; f < nf; f++) {
        double bc[3];
        hs__v3_cross(v + 3 * faces[3 * f + 1], v + 3 * faces[3 * f + 2], bc);
        vol += hs__v3_dot(v + 3 * faces[3 * f], bc);
    }
    return vol / 6.0;
}

double hs__point_triangle_dist2(const double *p, const double *a, const double *b, const double *c) {
    /* the closest point by Voronoi regions (Ericson, Real-Time Collision Detection 5.1.5) */
    double ab[3], ac[3], ap[3], q[3];
    hs__v3_sub(b, a, ab); hs__v3_sub(c, a, ac); hs__v3_sub(p, a, ap);
    double d1 = hs__v3_dot(ab, ap), d2 = hs__v3_dot(ac, ap);
    if (d1 <= 0 && d2 <= 0) { memcpy(q, a, sizeof q); goto out; }
    double bp[3]; hs__v3_sub(p, b, bp);
    double d3 = hs__v3_dot(ab, bp), d4 = hs__v3_dot(ac, bp);
    if (d3 >= 0 && d4 <= d3) { memcpy(q, b, sizeof q); goto out; }
    double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) {
        double t = d1 / (d1 - d3);
        for (int k = 0; k < 3; k++) q[k] = a[k] + t * ab[k];
        goto out;
    }
    double cp[3]; hs__v3_sub(p, c, cp);
    double d5 = hs__v3_dot(ab, cp), d6 = hs__v3_dot(ac, cp);
    if (d6 >= 0 && d5 <= d6) { memcpy(q, c, sizeof q); goto out; }
    double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) {
        double t = d2 / (d2 - d6);
        for (int k = 0; k < 3; k++) q[k] = a[k] + t * ac[k];
        goto out;
    }
    double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
        double t = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        for (int k = 0; k < 3; k++) q[k] = b[k] + t * (c[k] - b[k]);
        goto out;
    }
    {
        double den = 1.0 / (va + vb + vc), v = vb * den, w = vc * den;
        for (int k = 0; k < 3; k++) q[k] = a[k] + v * ab[k] + w * ac[k];
    }
out:;
    double d[3];
    hs__v3_sub(p, q, d);
    return hs__v3_dot(d, d);
}
