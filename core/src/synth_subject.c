/*
 * synth_subject.c — the synthetic subjects' TRUE surfaces: the template
 * refined by uniform Loop subdivision (denser than any model's control
 * mesh) with skinning weights carried along, and a non-linear deformation
 * per subject: bone lengths, radial width / thickness scaling around each
 * bone varying along it, palm width / thickness, Gaussian knuckle bumps and
 * fingertip pads, then a uniform scale to the drawn hand length.
 */
#include "synth.h"

#include "skeleton.h"

#include <stdlib.h>
#include <string.h>

/* ---- Loop subdivision ------------------------------------------------------ */

typedef struct edge_map {
    size_t cap;
    uint64_t *key; /* (lo << 32 | hi) + 1, 0 = empty */
    int32_t *id;
} edge_map;

static uint64_t ekey(int32_t a, int32_t b) {
    uint32_t lo = (uint32_t)(a < b ? a : b), hi = (uint32_t)(a < b ? b : a);
    return (((uint64_t)lo << 32) | hi) + 1;
}

static int32_t *emap_slot(edge_map *m, uint64_t k, int *fresh) {
    size_t h = (size_t)((k * 0x9E3779B97F4A7C15ull) >> 20) & (m->cap - 1);
    for (;;) {
        if (m->key[h] == k) { *fresh = 0; return &m->id[h]; }
        if (m->key[h] == 0) { m->key[h] = k; *fresh = 1; return &m->id[h]; }
        h = (h + 1) & (m->cap - 1);
    }
}

hs_status hs__loop_subdivide(int nv, int nf, const int32_t *f, int dim, const double *A, int *onv,
                             int *onf, int32_t **of, double **oattr, uint8_t **obnd) {
    const char *fn = "hs__loop_subdivide";
    if (nv <= 0 || nf <= 0 || nf > (1 << 26) || dim <= 0 || dim > 64)
        return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: bad sizes", fn);
    hs_status st = HS_OK;
    edge_map m = {0};
    m.cap = 1;
    while (m.cap < (size_t)nf * 4) m.cap <<= 1;
    size_t ne_max = (size_t)nf * 3;
    m.key = hs__calloc(m.cap, sizeof *m.key, "subdivision edges");
    m.id = hs__alloc(m.cap, sizeof *m.id, "subdivision edges");
    int32_t *ev = hs__alloc(ne_max * 4, sizeof *ev, "subdivision edges"); /* a, b, c, d (d=-1 boundary) */
    int32_t *fe = hs__alloc((size_t)nf * 3, sizeof *fe, "subdivision face edges");
    double *nsum = hs__calloc((size_t)nv * dim, sizeof *nsum, "subdivision sums");
    double *bsum = hs__calloc((size_t)nv * dim, sizeof *bsum, "subdivision sums");
    int *ncnt = hs__calloc((size_t)nv, sizeof *ncnt, "subdivision counts");
    int *bcnt = hs__calloc((size_t)nv, sizeof *bcnt, "subdivision counts");
    int32_t *F = NULL;
    double *O = NULL;
    uint8_t *B = NULL;
    if (!m.key || !m.id || !ev || !fe || !nsum || !bsum || !ncnt || !bcnt) { st = HS_ERR_NO_MEMORY; goto done; }
    int ne = 0;
    for (int i = 0; i < nf; i++)
        for (int k = 0; k < 3; k++) {
            int32_t a = f[3 * i + k], b = f[3 * i + (k + 1) % 3], c = f[3 * i + (k + 2) % 3];
            if (a < 0 || a >= nv || b < 0 || b >= nv) { st = hs__error(HS_ERR_OUT_OF_RANGE, "%s: face %d", fn, i); goto done; }
            int fresh;
            int32_t *slot = emap_slot(&m, ekey(a, b), &fresh);
            if (fresh) {
                *slot = ne;
                ev[4 * ne] = a; ev[4 * ne + 1] = b; ev[4 * ne + 2] = c; ev[4 * ne + 3] = -1;
                ne++;
            } else {
                ev[4 * *slot + 3] = c;
            }
            fe[3 * i + k] = *slot;
        }
    for (int e = 0; e < ne; e++) {
        int32_t a = ev[4 * e], b = ev[4 * e + 1];
        int bd = ev[4 * e + 3] < 0;
        for (int q = 0; q < dim; q++) {
            nsum[(size_t)a * dim + q] += A[(size_t)b * dim + q];
            nsum[(size_t)b * dim + q] += A[(size_t)a * dim + q];
            if (bd) {
                bsum[(size_t)a * dim + q] += A[(size_t)b * dim + q];
                bsum[(size_t)b * dim + q] += A[(size_t)a * dim + q];
            }
        }
        ncnt[a]++; ncnt[b]++;
        if (bd) { bcnt[a]++; bcnt[b]++; }
    }
    int tnv = nv + ne, tnf = 4 * nf;
    F = hs__alloc((size_t)tnf * 3, sizeof *F, "subdivided faces");
    O = hs__alloc((size_t)tnv * dim, sizeof *O, "subdivided vertices");
    B = hs__calloc((size_t)tnv, 1, "subdivided boundary");
    if (!F || !O || !B) { st = HS_ERR_NO_MEMORY; goto done; }
    for (int v = 0; v < nv; v++) {
        const double *x = A + (size_t)v * dim;
        double *o = O + (size_t)v * dim;
        if (bcnt[v] == 2) { /* crease rule on the boundary */
            for (int q = 0; q < dim; q++) o[q] = 0.75 * x[q] + 0.125 * bsum[(size_t)v * dim + q];
            B[v] = 1;
        } else if (bcnt[v] > 0) { /* a corner: keep it */
            for (int q = 0; q < dim; q++) o[q] = x[q];
            B[v] = 1;
        } else {
            int n = ncnt[v];
            double beta = n == 3 ? 3.0 / 16.0 : 3.0 / (8.0 * n);
            for (int q = 0; q < dim; q++) o[q] = (1 - n * beta) * x[q] + beta * nsum[(size_t)v * dim + q];
        }
    }
    for (int e = 0; e < ne; e++) {
        const double *a = A + (size_t)ev[4 * e] * dim, *b = A + (size_t)ev[4 * e + 1] * dim;
        double *o = O + (size_t)(nv + e) * dim;
        if (ev[4 * e + 3] < 0) {
            for (int q = 0; q < dim; q++) o[q] = 0.5 * (a[q] + b[q]);
            B[nv + e] = 1;
        } else {
            const double *c = A + (size_t)ev[4 * e + 2] * dim, *d = A + (size_t)ev[4 * e + 3] * dim;
            for (int q = 0; q < dim; q++) o[q] = 0.375 * (a[q] + b[q]) + 0.125 * (c[q] + d[q]);
        }
    }
    for (int i = 0; i < nf; i++) {
        int32_t a = f[3 * i], b = f[3 * i + 1], c = f[3 * i + 2];
        int32_t ab = nv + fe[3 * i], bc = nv + fe[3 * i + 1], ca = nv + fe[3 * i + 2];
        int32_t *o = F + 12 * (size_t)i;
        o[0] = a; o[1] = ab; o[2] = ca;
        o[3] = ab; o[4] = b; o[5] = bc;
        o[6] = ca; o[7] = bc; o[8] = c;
        o[9] = ab; o[10] = bc; o[11] = ca;
    }
    *onv = tnv; *onf = tnf; *of = F; *oattr = O;
    if (obnd) *obnd = B; else free(B);
    F = NULL; O = NULL; B = NULL;
done:
    free(m.key); free(m.id); free(ev); free(fe); free(nsum); free(bsum); free(ncnt); free(bcnt);
    free(F); free(O); free(B);
    return st;
}

/* ---- the dense template ------------------------------------------------------ */

#define ATTR_DIM (3 + HS_NUM_JOINTS)

void hs__synth_dense_free(hs__synth_dense *d) {
    if (!d) return;
    free(d->v); free(d->f); free(d->w); free(d->bnd);
    memset(d, 0, sizeof *d);
}

/* An edge counts once per face that holds it (twice inside the mesh, once
 * on the wrist opening), which keeps a pass a plain loop over faces. */
hs_status hs__synth_smooth_weights(int nv, int nf, const int32_t *faces, int passes, size_t stride, double *w) {
    if (passes <= 0) return HS_OK;
    double *acc = hs__alloc((size_t)nv * HS_NUM_JOINTS, sizeof *acc, "skin smoothing");
    int *cnt = hs__calloc((size_t)nv, sizeof *cnt, "skin smoothing");
    if (!acc || !cnt) { free(acc); free(cnt); return HS_ERR_NO_MEMORY; }
    for (int f = 0; f < 3 * nf; f++) cnt[faces[f]] += 2; /* each corner: the two edges it ends */
    for (int p = 0; p < passes; p++) {
        memset(acc, 0, sizeof *acc * (size_t)nv * HS_NUM_JOINTS);
        for (int f = 0; f < nf; f++)
            for (int e = 0; e < 3; e++) {
                const size_t a = (size_t)faces[3 * f + e], b = (size_t)faces[3 * f + (e + 1) % 3];
                for (int j = 0; j < HS_NUM_JOINTS; j++) {
                    acc[a * HS_NUM_JOINTS + j] += w[b * stride + j];
                    acc[b * HS_NUM_JOINTS + j] += w[a * stride + j];
                }
            }
        for (size_t v = 0; v < (size_t)nv; v++)
            if (cnt[v] > 0)
                for (int j = 0; j < HS_NUM_JOINTS; j++)
                    w[v * stride + j] = 0.5 * w[v * stride + j] + 0.5 * acc[v * HS_NUM_JOINTS + j] / cnt[v];
    }
    free(acc); free(cnt);
    return HS_OK;
}

hs_status hs__synth_dense_build(const hs__template_data *t, int levels, int skin_smoothing, hs__synth_dense *out) {
    memset(out, 0, sizeof *out);
    if (levels < 1 || levels > 4) return hs__error(HS_ERR_OUT_OF_RANGE, "hs__synth_dense_build: levels %d", levels);
    if (skin_smoothing < 0 || skin_smoothing > 50)
        return hs__error(HS_ERR_OUT_OF_RANGE, "hs__synth_dense_build: skin_smoothing %d", skin_smoothing);
    double *A = hs__calloc((size_t)t->nv * ATTR_DIM, sizeof *A, "dense template");
    int32_t *F = hs__alloc((size_t)t->nf * 3, sizeof *F, "dense template");
    if (!A || !F) { free(A); free(F); return HS_ERR_NO_MEMORY; }
    memcpy(F, t->faces, sizeof *F * 3 * (size_t)t->nf);
    for (int v = 0; v < t->nv; v++) {
        memcpy(A + (size_t)v * ATTR_DIM, t->verts + 3 * v, 3 * sizeof(double));
        for (int s = 0; s < HS_MAX_INFLUENCES; s++) {
            double w = t->skin_weight[HS_MAX_INFLUENCES * v + s];
            if (w > 0) A[(size_t)v * ATTR_DIM + 3 + t->skin_joint[HS_MAX_INFLUENCES * v + s]] += w;
        }
    }
    hs_status sst = hs__synth_smooth_weights(t->nv, t->nf, F, skin_smoothing, ATTR_DIM, A + 3);
    if (sst != HS_OK) { free(A); free(F); return sst; }
    int nv = t->nv, nf = t->nf;
    uint8_t *bnd = NULL;
    for (int l = 0; l < levels; l++) {
        int nnv, nnf;
        int32_t *nF;
        double *nA;
        uint8_t *nb;
        hs_status st = hs__loop_subdivide(nv, nf, F, ATTR_DIM, A, &nnv, &nnf, &nF, &nA, &nb);
        free(A); free(F); free(bnd);
        if (st != HS_OK) return st;
        A = nA; F = nF; bnd = nb; nv = nnv; nf = nnf;
    }
    double *P = hs__alloc((size_t)nv * 3, sizeof *P, "dense template");
    double *L = hs__alloc((size_t)nv * 3, sizeof *L, "dense template");
    double *W = hs__alloc((size_t)nv * HS_NUM_JOINTS, sizeof *W, "dense template");
    hs_status st = HS_OK;
    if (!P || !L || !W) { st = HS_ERR_NO_MEMORY; goto fail; }
    for (int v = 0; v < nv; v++) {
        memcpy(P + 3 * v, A + (size_t)v * ATTR_DIM, 3 * sizeof(double));
        double s = 0;
        for (int j = 0; j < HS_NUM_JOINTS; j++) {
            double w = A[(size_t)v * ATTR_DIM + 3 + j];
            W[(size_t)v * HS_NUM_JOINTS + j] = w > 1e-9 ? w : 0.0;
            s += W[(size_t)v * HS_NUM_JOINTS + j];
        }
        for (int j = 0; j < HS_NUM_JOINTS; j++) W[(size_t)v * HS_NUM_JOINTS + j] /= s;
    }
    st = hs__loop_limit_positions(nv, P, nf, F, L);
    if (st != HS_OK) goto fail;
    free(P); free(A);
    out->nv = nv; out->nf = nf; out->v = L; out->f = F; out->w = W; out->bnd = bnd;
    return HS_OK;
fail:
    free(P); free(L); free(W); free(A); free(F); free(bnd);
    return st;
}

/* ---- parameters --------------------------------------------------------------- */

static int is_tip(int j) { return j != 0 && hs__joint_segment(j) == (hs__joint_digit(j) == 0 ? 3 : 4); }
/* palm joints: the wrist and the four finger metacarpals move with the palm map */
static int is_palm(int j) { return j == 0 || j == HS__J_INDEX || j == HS__J_MIDDLE || j == HS__J_RING || j == HS__J_PINKY; }

void hs__synth_params_sample(uint64_t seed, int index, hs__synth_params *p) {
    hs__rng r;
    hs__rng_seed(&r, seed, (uint64_t)index, 0x5ab1ec7ull, 0);
    memset(p, 0, sizeof *p);
    p->hand_length = hs__rng_range(&r, 0.155, 0.205);
    p->palm_width_wrist = hs__rng_range(&r, 0.88, 1.12);
    p->palm_width_knuckles = hs__rng_range(&r, 0.88, 1.15);
    p->palm_length = hs__rng_range(&r, 0.90, 1.10);
    p->palm_thick_dorsal = hs__rng_range(&r, 0.85, 1.20);
    p->palm_thick_palmar = hs__rng_range(&r, 0.80, 1.30);
    double fw = hs__rng_range(&r, 0.82, 1.20), ft = hs__rng_range(&r, 0.82, 1.20);
    double kh = hs__rng_range(&r, 0.0, 1.0), tf = hs__rng_range(&r, 0.0, 0.25);
    for (int d = 0; d < 5; d++) {
        double dl = hs__rng_range(&r, 0.90, 1.10); /* the digit's length ratio */
        double dw = fw * hs__rng_range(&r, 0.93, 1.07), dt = ft * hs__rng_range(&r, 0.93, 1.07);
        int j0 = d == 0 ? HS__J_THUMB : HS__J_INDEX + 5 * (d - 1);
        int nseg = d == 0 ? 4 : 5;
        for (int s = 0; s < nseg; s++) {
            int j = j0 + s;
            p->bone_scale[j] = (s == 0 && d > 0) ? 1.0 : dl * hs__rng_range(&r, 0.93, 1.07);
            p->width0[j] = dw * hs__rng_range(&r, 0.95, 1.05);
            p->width1[j] = p->width0[j] * hs__rng_range(&r, 0.86, 1.06);
            p->thick0[j] = dt * hs__rng_range(&r, 0.95, 1.05);
            p->thick1[j] = p->thick0[j] * hs__rng_range(&r, 0.86, 1.06);
            if (s == 1 || s == 2) { /* the knuckles: segment 1 is the MCP joint (the thumb's too) */
                int mcp = s == 1;
                p->knuckle_height[j] = kh * (mcp ? 0.0025 : 0.0015) * hs__rng_range(&r, 0.6, 1.4);
                p->knuckle_sigma[j] = mcp ? hs__rng_range(&r, 0.005, 0.009) : hs__rng_range(&r, 0.003, 0.006);
            }
        }
        p->tip_fullness[d] = tf * hs__rng_range(&r, 0.7, 1.3);
    }
    p->bone_scale[0] = 1.0;
    p->width0[0] = p->width1[0] = p->thick0[0] = p->thick1[0] = 1.0;
}

/* The factored population (hs_synth_options.factored_shapes): where the
 * sampler above draws ~150 parameters independently (widths, thicknesses
 * and lengths of every bone on their own), measured hands vary mostly
 * along a few shared factors: a broad hand has broad fingers, a thick palm
 * thick fingers. Here six factors set every parameter -- breadth (palm and
 * finger widths), thickness (palm back and front, fingers), palm length,
 * finger length, knuckle height and fingertip fullness -- besides the hand
 * length, and each parameter's own deviation of the independent population
 * is kept scaled by `detail` (0: none; 1: as wide as there). The knuckles'
 * widths are fixed. Every draw is made whatever `detail`, so one seed gives
 * the same factors at any detail. Used to measure what the learners gain
 * when the population is about as low-dimensional as a K-component model
 * (docs/learning.md, "A population of few factors"). */
void hs__synth_params_sample_factored(uint64_t seed, int index, double detail, hs__synth_params *p) {
    hs__rng r;
    hs__rng_seed(&r, seed, (uint64_t)index, 0x5ab1ec7ull, 0);
    memset(p, 0, sizeof *p);
    const double D = detail;
    p->hand_length = hs__rng_range(&r, 0.155, 0.205);
    double zb = hs__rng_range(&r, -1, 1), zt = hs__rng_range(&r, -1, 1), zl = hs__rng_range(&r, -1, 1),
           zf = hs__rng_range(&r, -1, 1);
    /* a parameter's own deviation from 1, drawn over [lo, hi] and scaled by D */
#define OWN(lo, hi) (1.0 + D * (hs__rng_range(&r, lo, hi) - 1.0))
    p->palm_width_wrist = (1 + 0.12 * zb) * OWN(0.97, 1.03);
    p->palm_width_knuckles = (1 + 0.13 * zb) * OWN(0.97, 1.03);
    p->palm_length = (1 + 0.10 * zl) * OWN(0.97, 1.03);
    p->palm_thick_dorsal = (1 + 0.17 * zt) * OWN(0.97, 1.03);
    p->palm_thick_palmar = (1 + 0.25 * zt) * OWN(0.97, 1.03);
    double fw = (1 + 0.18 * zb) * OWN(0.97, 1.03), ft = (1 + 0.18 * zt) * OWN(0.97, 1.03);
    double kh = hs__rng_range(&r, 0.0, 1.0), tf = hs__rng_range(&r, 0.0, 0.25);
    for (int d = 0; d < 5; d++) {
        double dl = (1 + 0.10 * zf) * OWN(0.97, 1.03);
        double dw = fw * OWN(0.93, 1.07), dt = ft * OWN(0.93, 1.07);
        int j0 = d == 0 ? HS__J_THUMB : HS__J_INDEX + 5 * (d - 1);
        int nseg = d == 0 ? 4 : 5;
        for (int s = 0; s < nseg; s++) {
            int j = j0 + s;
            p->bone_scale[j] = (s == 0 && d > 0) ? 1.0 : dl * OWN(0.93, 1.07);
            p->width0[j] = dw * OWN(0.95, 1.05);
            /* the taper's own deviation about the independent population's mean, 0.96 */
            p->width1[j] = p->width0[j] * (0.96 + D * (hs__rng_range(&r, 0.86, 1.06) - 0.96));
            p->thick0[j] = dt * OWN(0.95, 1.05);
            p->thick1[j] = p->thick0[j] * (0.96 + D * (hs__rng_range(&r, 0.86, 1.06) - 0.96));
            if (s == 1 || s == 2) { /* the knuckles, as above */
                int mcp = s == 1;
                p->knuckle_height[j] = kh * (mcp ? 0.0025 : 0.0015) * OWN(0.6, 1.4);
                p->knuckle_sigma[j] = mcp ? 0.007 : 0.0045;
            }
        }
        p->tip_fullness[d] = tf * OWN(0.7, 1.3);
    }
#undef OWN
    p->bone_scale[0] = 1.0;
    p->width0[0] = p->width1[0] = p->thick0[0] = p->thick1[0] = 1.0;
}

/* ---- the deformation ------------------------------------------------------------ */

static double smooth01(double t) {
    t = t < 0 ? 0 : (t > 1 ? 1 : t);
    return t * t * (3 - 2 * t);
}

/* the palm map (wrist and finger metacarpals): width varies from wrist to
 * knuckles, thickness differs on the back and the palm side */
static void palm_map(const hs__synth_params *p, const double *x, double *o) {
    double s = smooth01(x[1] / 0.09);
    double wx = p->palm_width_wrist + (p->palm_width_knuckles - p->palm_width_wrist) * s;
    o[0] = x[0] * wx;
    o[1] = x[1] * p->palm_length;
    o[2] = x[2] * (x[2] > 0 ? p->palm_thick_dorsal : p->palm_thick_palmar);
}

/* the segment of joint j's bone: start and end joint */
static void bone_of(int j, int *s, int *e) {
    if (is_tip(j)) { *s = hs__joint_parent[j]; *e = j; }
    else { *s = j; *e = j + 1; }
}

/* rotation taking unit a to unit b (minimal) */
static void align_rot(const double *a, const double *b, double *R) {
    double v[3], c = hs__v3_dot(a, b);
    hs__v3_cross(a, b, v);
    if (c < -0.999) { /* never happens for bone scalings; keep identity */
        for (int i = 0; i < 9; i++) R[i] = (i % 4 == 0);
        return;
    }
    double k = 1.0 / (1.0 + c);
    R[0] = c + k * v[0] * v[0];        R[1] = k * v[0] * v[1] - v[2]; R[2] = k * v[0] * v[2] + v[1];
    R[3] = k * v[1] * v[0] + v[2];     R[4] = c + k * v[1] * v[1];    R[5] = k * v[1] * v[2] - v[0];
    R[6] = k * v[2] * v[0] - v[1];     R[7] = k * v[2] * v[1] + v[0]; R[8] = c + k * v[2] * v[2];
}

void hs__synth_subject_free(hs__synth_subject *s) {
    if (!s) return;
    free(s->v);
    s->v = NULL;
}

hs_status hs__synth_subject_build(const hs__template_data *t, const hs__synth_dense *d,
                                  const hs__synth_params *p, hs__synth_subject *out) {
    memset(out, 0, sizeof *out);
    out->p = *p;
    const double *L = t->joints;
    double frames[9 * HS_NUM_JOINTS];
    hs__compute_rest_frames(L, frames);
    /* new joints: palm joints and the knuckles by the palm map, then each
     * chain by scaled bone vectors */
    double J[3 * HS_NUM_JOINTS];
    palm_map(p, &L[0], &J[0]);
    for (int j = 1; j < HS_NUM_JOINTS; j++) {
        int par = hs__joint_parent[j];
        int knuckle = hs__joint_digit(j) > 0 && hs__joint_segment(j) == 1;
        if (is_palm(j) || knuckle || j == HS__J_THUMB) palm_map(p, &L[3 * j], &J[3 * j]);
        else {
            double k = p->bone_scale[par];
            for (int c = 0; c < 3; c++) J[3 * j + c] = J[3 * par + c] + k * (L[3 * j + c] - L[3 * par + c]);
        }
    }
    /* per-bone alignment of the rest direction to the new one */
    double Ra[9 * HS_NUM_JOINTS];
    for (int j = 0; j < HS_NUM_JOINTS; j++) {
        int s, e;
        bone_of(j, &s, &e);
        double a[3], b[3];
        hs__v3_sub(&L[3 * e], &L[3 * s], a);
        hs__v3_sub(&J[3 * e], &J[3 * s], b);
        double na = hs__v3_norm(a), nb = hs__v3_norm(b);
        for (int c = 0; c < 3; c++) { a[c] /= na; b[c] /= nb; }
        align_rot(a, b, &Ra[9 * j]);
    }
    double *V = hs__alloc((size_t)d->nv * 3, sizeof *V, "subject surface");
    if (!V) return HS_ERR_NO_MEMORY;
    for (int v = 0; v < d->nv; v++) {
        const double *x = d->v + 3 * v;
        const double *w = d->w + (size_t)v * HS_NUM_JOINTS;
        double acc[3] = {0, 0, 0};
        for (int j = 0; j < HS_NUM_JOINTS; j++) {
            if (w[j] <= 0) continue;
            double y[3];
            if (is_palm(j)) palm_map(p, x, y);
            else {
                int s, e;
                bone_of(j, &s, &e);
                double dv[3], r[3];
                hs__v3_sub(&L[3 * e], &L[3 * s], dv);
                double len2 = hs__v3_dot(dv, dv);
                hs__v3_sub(x, &L[3 * s], r);
                double tt = hs__v3_dot(r, dv) / len2;
                for (int c = 0; c < 3; c++) r[c] -= tt * dv[c];
                const double *F = &frames[9 * s]; /* columns X (lateral), Y (dorsal), Z */
                double rl[3];
                for (int c = 0; c < 3; c++) rl[c] = F[c] * r[0] + F[3 + c] * r[1] + F[6 + c] * r[2];
                double u = tt < 0 ? 0 : (tt > 1 ? 1 : tt);
                int bs = s; /* bone parameters live at the bone's start joint */
                double wx = p->width0[bs] + (p->width1[bs] - p->width0[bs]) * u;
                double ty = p->thick0[bs] + (p->thick1[bs] - p->thick0[bs]) * u;
                rl[0] *= wx;
                rl[1] *= ty;
                if (is_tip(e) && rl[1] < 0) { /* the fingertip pad */
                    int dg = hs__joint_digit(e);
                    rl[1] *= 1.0 + p->tip_fullness[dg] * smooth01((tt - 0.25) / 0.6);
                }
                double rr[3];
                for (int c = 0; c < 3; c++) rr[c] = F[3 * c] * rl[0] + F[3 * c + 1] * rl[1] + F[3 * c + 2] * rl[2];
                double ro[3];
                hs__m3_mul_v(&Ra[9 * j], rr, ro);
                for (int c = 0; c < 3; c++) y[c] = J[3 * s + c] + tt * (J[3 * e + c] - J[3 * s + c]) + ro[c];
            }
            for (int c = 0; c < 3; c++) acc[c] += w[j] * y[c];
        }
        /* knuckle bumps on the back of the joints */
        for (int j = 1; j < HS_NUM_JOINTS; j++) {
            double h = p->knuckle_height[j];
            if (h <= 0) continue;
            double r[3];
            hs__v3_sub(x, &L[3 * j], r);
            double d2 = hs__v3_dot(r, r), sg = p->knuckle_sigma[j];
            if (d2 > 9 * sg * sg) continue;
            const double *F = &frames[9 * j];
            double up[3] = {F[1], F[4], F[7]};
            double nr = sqrt(d2);
            double c = nr > 1e-9 ? hs__v3_dot(r, up) / nr : 0;
            if (c <= 0) continue;
            double g = h * exp(-d2 / (2 * sg * sg)) * c * c;
            double upn[3];
            hs__m3_mul_v(&Ra[9 * j], up, upn);
            for (int q = 0; q < 3; q++) acc[q] += g * upn[q];
        }
        memcpy(V + 3 * v, acc, sizeof acc);
    }
    /* uniform scale to the drawn hand length (wrist joint to the farthest
     * point along +Y) */
    double ymax = -1e9;
    for (int v = 0; v < d->nv; v++) ymax = fmax(ymax, V[3 * v + 1]);
    double len = ymax - J[1];
    if (!(len > 0.01)) { free(V); return hs__error(HS_ERR_INTERNAL, "synth: degenerate subject"); }
    double sc = p->hand_length / len;
    for (int i = 0; i < 3 * d->nv; i++) V[i] *= sc;
    for (int i = 0; i < 3 * HS_NUM_JOINTS; i++) J[i] *= sc;
    out->p.scale = sc;
    memcpy(out->joints, J, sizeof J);
    out->v = V;
    ymax = -1e9;
    for (int v = 0; v < d->nv; v++) ymax = fmax(ymax, V[3 * v + 1]);
    out->hand_length = ymax - J[1];
    return HS_OK;
}
