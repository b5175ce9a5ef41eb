/*
 * test_surface.c — the Loop limit surface (hs_surface_*), surface walking,
 * dense sampling and closest points (hs_closest_*), on meshes built here:
 * an icosahedron subdivided once (valences 5, 6), an octahedron (4),
 * bipyramids (3, 7, 8 and 4), a planar hexagonal patch of a regular grid
 * (open, planar limit, affine parametrization away from its corners), a
 * bumpy sphere (random radial perturbation) and the same with a cap removed
 * (one open boundary loop, like the wrist).
 */
#include "closest.h"
#include "surface.h"
#include "test_util.h"

#include <pthread.h>
#include <stdint.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

/* ---- test meshes -------------------------------------------------------- */

typedef struct {
    int nv, nf;
    double *P;
    int32_t *F;
} tmesh;

static void tm_free(tmesh *m) {
    free(m->P);
    free(m->F);
    m->P = NULL;
    m->F = NULL;
}

static tmesh tm_alloc(int nv, int nf) {
    tmesh m = {nv, nf, calloc((size_t)nv * 3, sizeof(double)), calloc((size_t)nf * 3, sizeof(int32_t))};
    return m;
}

static tmesh tm_icosahedron(void) {
    static const int32_t F[60] = {0, 11, 5, 0, 5, 1, 0, 1, 7, 0, 7, 10, 0, 10, 11, 1, 5, 9, 5, 11, 4,
                                  11, 10, 2, 10, 7, 6, 7, 1, 8, 3, 9, 4, 3, 4, 2, 3, 2, 6, 3, 6, 8,
                                  3, 8, 9, 4, 9, 5, 2, 4, 11, 6, 2, 10, 8, 6, 7, 9, 8, 1};
    double t = (1.0 + sqrt(5.0)) / 2.0;
    double V[36] = {-1, t, 0, 1, t, 0, -1, -t, 0, 1, -t, 0, 0, -1, t, 0, 1, t,
                    0, -1, -t, 0, 1, -t, t, 0, -1, t, 0, 1, -t, 0, -1, -t, 0, 1};
    tmesh m = tm_alloc(12, 20);
    memcpy(m.P, V, sizeof V);
    memcpy(m.F, F, sizeof F);
    return m;
}

static tmesh tm_octahedron(void) {
    static const int32_t F[24] = {0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5};
    static const double V[18] = {1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1, 0, 0, -1};
    tmesh m = tm_alloc(6, 8);
    memcpy(m.P, V, sizeof V);
    memcpy(m.F, F, sizeof F);
    return m;
}

/* Two apexes (valence n) over an n-gon ring (valence 4), slightly wavy. */
static tmesh tm_bipyramid(int n) {
    tmesh m = tm_alloc(n + 2, 2 * n);
    m.P[2] = 1.3;
    m.P[5] = -0.8;
    for (int i = 0; i < n; i++) {
        double t = 2 * M_PI * i / n;
        m.P[3 * (2 + i)] = cos(t);
        m.P[3 * (2 + i) + 1] = 1.2 * sin(t);
        m.P[3 * (2 + i) + 2] = 0.1 * sin(3 * t);
        int a = 2 + i, b = 2 + (i + 1) % n;
        int32_t *f = m.F + 6 * i;
        f[0] = 0; f[1] = a; f[2] = b;
        f[3] = 1; f[4] = b; f[5] = a;
    }
    return m;
}

/* Split every triangle in four (new vertices at edge midpoints), optionally
 * projecting the vertices onto the unit sphere. */
static tmesh tm_split(const tmesh *in, int sphere) {
    int ne2 = 3 * in->nf; /* upper bound on edges */
    int32_t *ekey = malloc(sizeof(int32_t) * 2 * (size_t)ne2), *evert = malloc(sizeof(int32_t) * (size_t)ne2);
    int ne = 0;
    tmesh m = tm_alloc(in->nv + ne2, 4 * in->nf);
    memcpy(m.P, in->P, sizeof(double) * 3 * (size_t)in->nv);
    int nv = in->nv;
    for (int f = 0; f < in->nf; f++) {
        int mid[3];
        for (int k = 0; k < 3; k++) {
            int a = in->F[3 * f + k], b = in->F[3 * f + (k + 1) % 3];
            int lo = a < b ? a : b, hi = a < b ? b : a, found = -1;
            for (int e = 0; e < ne; e++)
                if (ekey[2 * e] == lo && ekey[2 * e + 1] == hi) { found = evert[e]; break; }
            if (found < 0) {
                found = nv++;
                for (int c = 0; c < 3; c++) m.P[3 * found + c] = 0.5 * (in->P[3 * a + c] + in->P[3 * b + c]);
                ekey[2 * ne] = lo; ekey[2 * ne + 1] = hi; evert[ne++] = found;
            }
            mid[k] = found;
        }
        int v0 = in->F[3 * f], v1 = in->F[3 * f + 1], v2 = in->F[3 * f + 2];
        int32_t q[12] = {v0, mid[0], mid[2], mid[0], v1, mid[1], mid[2], mid[1], v2, mid[0], mid[1], mid[2]};
        memcpy(m.F + 12 * f, q, sizeof q);
    }
    m.nv = nv;
    if (sphere)
        for (int v = 0; v < nv; v++) {
            double r = sqrt(m.P[3 * v] * m.P[3 * v] + m.P[3 * v + 1] * m.P[3 * v + 1] + m.P[3 * v + 2] * m.P[3 * v + 2]);
            for (int c = 0; c < 3; c++) m.P[3 * v + c] /= r;
        }
    free(ekey);
    free(evert);
    return m;
}

/* Unit sphere from an icosahedron split `levels` times, radii perturbed by
 * up to +-amp (fixed seed). */
static tmesh tm_bumpy(int levels, double amp, unsigned long long seed) {
    tmesh m = tm_icosahedron();
    for (int l = 0; l < levels; l++) {
        tmesh n = tm_split(&m, 1);
        tm_free(&m);
        m = n;
    }
    tu_rng rng = {seed};
    for (int v = 0; v < m.nv; v++) {
        double s = 1 + amp * (2 * tu_uniform(&rng) - 1);
        for (int c = 0; c < 3; c++) m.P[3 * v + c] *= s;
    }
    return m;
}

/* Remove the faces whose centroid has z < zcut, and the unused vertices. */
static tmesh tm_cut(const tmesh *in, double zcut) {
    int *map = malloc(sizeof(int) * (size_t)in->nv);
    for (int v = 0; v < in->nv; v++) map[v] = -1;
    tmesh m = tm_alloc(in->nv, in->nf);
    int nf = 0, nv = 0;
    for (int f = 0; f < in->nf; f++) {
        double z = 0;
        for (int k = 0; k < 3; k++) z += in->P[3 * in->F[3 * f + k] + 2] / 3;
        if (z < zcut) continue;
        for (int k = 0; k < 3; k++) {
            int v = in->F[3 * f + k];
            if (map[v] < 0) {
                map[v] = nv;
                memcpy(m.P + 3 * nv, in->P + 3 * v, 3 * sizeof(double));
                nv++;
            }
            m.F[3 * nf + k] = map[v];
        }
        nf++;
    }
    m.nv = nv;
    m.nf = nf;
    free(map);
    return m;
}

/* Planar hexagon of a regular triangle grid (edge length 1) with R rings
 * around the origin, in z = 0, counter-clockwise seen from +z. */
static tmesh tm_hex(int R) {
    int side = 2 * R + 1;
    int *id = malloc(sizeof(int) * (size_t)side * side);
    tmesh m = tm_alloc(side * side, 2 * side * side);
    int nv = 0, nf = 0;
    for (int j = -R; j <= R; j++)
        for (int i = -R; i <= R; i++) {
            int in = abs(i) <= R && abs(j) <= R && abs(i + j) <= R;
            id[(j + R) * side + (i + R)] = in ? nv : -1;
            if (in) {
                m.P[3 * nv] = i + 0.5 * j;
                m.P[3 * nv + 1] = j * sqrt(3.0) / 2;
                m.P[3 * nv + 2] = 0;
                nv++;
            }
        }
#define HEXID(i, j) ((abs(i) <= R && abs(j) <= R) ? id[((j) + R) * side + ((i) + R)] : -1)
    for (int j = -R; j <= R; j++)
        for (int i = -R; i <= R; i++) {
            int p = HEXID(i, j), q = HEXID(i + 1, j), r = HEXID(i, j + 1), s = HEXID(i + 1, j + 1);
            if (p >= 0 && q >= 0 && r >= 0) { m.F[3 * nf] = p; m.F[3 * nf + 1] = q; m.F[3 * nf + 2] = r; nf++; }
            if (q >= 0 && s >= 0 && r >= 0) { m.F[3 * nf] = q; m.F[3 * nf + 1] = s; m.F[3 * nf + 2] = r; nf++; }
        }
#undef HEXID
    m.nv = nv;
    m.nf = nf;
    free(id);
    return m;
}

static hs_surface *tm_surface(const tmesh *m) {
    hs_surface *s = NULL;
    CHECK_OK(hs__surface_create_raw(m->nv, m->nf, m->F, &s));
    return s;
}

static double tm_diag(const tmesh *m) {
    double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
    for (int v = 0; v < m->nv; v++)
        for (int c = 0; c < 3; c++) {
            if (m->P[3 * v + c] < lo[c]) lo[c] = m->P[3 * v + c];
            if (m->P[3 * v + c] > hi[c]) hi[c] = m->P[3 * v + c];
        }
    return sqrt((hi[0] - lo[0]) * (hi[0] - lo[0]) + (hi[1] - lo[1]) * (hi[1] - lo[1]) + (hi[2] - lo[2]) * (hi[2] - lo[2]));
}

static void ev(const hs_surface *s, const tmesh *m, int f, double a, double b, double *p, double *pa, double *pb) {
    int32_t face = f;
    double ab[2] = {a, b};
    CHECK_OK(hs_surface_evaluate(s, m->P, 3 * (size_t)m->nv, 1, &face, ab, p, pa, pb));
}

static double dist3(const double *a, const double *b) {
    double d[3] = {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
    return sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
}
static double norm3(const double *a) { return sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]); }

/* All the closed and open curved test meshes. */
#define NUM_MESHES 11
static tmesh tm_get(int i, const char **name) {
    tmesh a, m;
    switch (i) {
    case 0: *name = "icosahedron split once"; a = tm_icosahedron(); m = tm_split(&a, 1); tm_free(&a); return m;
    case 1: *name = "octahedron"; return tm_octahedron();
    case 2: *name = "bipyramid 3"; return tm_bipyramid(3);
    case 3: *name = "bipyramid 7 split"; a = tm_bipyramid(7); m = tm_split(&a, 0); tm_free(&a); return m;
    case 4: *name = "bipyramid 8 split"; a = tm_bipyramid(8); m = tm_split(&a, 0); tm_free(&a); return m;
    case 5: *name = "bumpy sphere"; return tm_bumpy(2, 0.08, 7);
    case 6: *name = "bumpy sphere, cap cut (open)"; a = tm_bumpy(2, 0.08, 11); m = tm_cut(&a, -0.7); tm_free(&a); return m;
    case 7: *name = "hex patch (open, planar)"; return tm_hex(3);
    case 8: *name = "octahedron split, cap cut (open, valence 2-4 boundary)"; a = tm_octahedron(); m = tm_split(&a, 1);
        tm_free(&a); a = tm_cut(&m, -0.3); tm_free(&m); return a;
    case 9: { /* one triangle in z = 0 */
        *name = "single triangle";
        m = tm_alloc(3, 1);
        double V[9] = {0, 0, 0, 1, 0.1, 0, 0.2, 1, 0};
        memcpy(m.P, V, sizeof V);
        m.F[0] = 0; m.F[1] = 1; m.F[2] = 2;
        return m;
    }
    default: { /* two triangles in z = 0 */
        *name = "two-triangle strip";
        m = tm_alloc(4, 2);
        double V[12] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 1.2, 0.9, 0};
        memcpy(m.P, V, sizeof V);
        int32_t Fq[6] = {0, 1, 2, 1, 3, 2};
        memcpy(m.F, Fq, sizeof Fq);
        return m;
    }
    }
}

/* ---- tests -------------------------------------------------------------- */

/* A corner-relative point: at distance t from corner c, direction mix s. */
static void corner_point(int c, double t, double s, double *a, double *b) {
    double u = t * s, v = t * (1 - s); /* barycentric amounts of the two other corners */
    if (c == 0) { *a = u; *b = v; }
    else if (c == 1) { *a = 1 - u - v; *b = v; }
    else { *a = u; *b = 1 - u - v; }
}

/* Central difference of S along (da, db) at (a, b) with step h, Richardson
 * extrapolated (fourth order). */
static void fd_deriv(const hs_surface *s, const tmesh *m, int f, double a, double b, double da, double db, double h,
                     double *out) {
    double d1[3], d2[3];
    for (int k = 0; k < 2; k++) {
        double hh = k == 0 ? h : h / 2, q[3], r[3];
        ev(s, m, f, a + hh * da, b + hh * db, q, NULL, NULL);
        ev(s, m, f, a - hh * da, b - hh * db, r, NULL, NULL);
        double *d = k == 0 ? d1 : d2;
        for (int c = 0; c < 3; c++) d[c] = (q[c] - r[c]) / (2 * hh);
    }
    for (int c = 0; c < 3; c++) out[c] = (4 * d2[c] - d1[c]) / 3;
}

/* Derivatives against finite differences of the evaluated limit point, at
 * random points of every face and at points close to every corner (inside
 * and just outside the 2^-6 Gregory corner regions of irregular faces). The
 * difference step is 1e-6, or 1/8 of the distance to the triangle's border
 * near corners. */
static void test_derivatives_fd(void) {
    double worst_all = 0, worst_greg = 0;
    for (int mi = 0; mi < NUM_MESHES; mi++) {
        const char *name;
        tmesh m = tm_get(mi, &name);
        hs_surface *s = tm_surface(&m);
        if (!s) { tm_free(&m); continue; }
        tu_rng rng = {1234 + (unsigned long long)mi};
        double worst = 0;
        int wf = -1;
        double wa_ = 0, wb_ = 0;
        for (int f = 0; f < m.nf; f++) {
            double pts[64][2];
            int np = 0;
            for (int r = 0; r < 4; r++) {
                double a = 1e-4 + (1 - 3e-4) * tu_uniform(&rng), b = 1e-4 + (1 - 3e-4) * tu_uniform(&rng);
                if (a + b > 1 - 1e-4) { a = 1 - 1e-4 - a; b = 1 - 1e-4 - b; if (a < 1e-4) a = 1e-4; if (b < 1e-4) b = 1e-4; }
                pts[np][0] = a; pts[np][1] = b; np++;
            }
            static const double ts[] = {1e-5, 1e-4, 3e-3, 0.0150, 0.01560, 0.01565, 0.02, 0.1};
            for (int c = 0; c < 3; c++)
                for (int k = 0; k < 8; k++) {
                    double s_ = 0.3 + 0.4 * tu_uniform(&rng);
                    corner_point(c, ts[k], s_, &pts[np][0], &pts[np][1]);
                    np++;
                }
            for (int i = 0; i < np; i++) {
                double a = pts[i][0], b = pts[i][1];
                double border = fmin(fmin(a, b), 1 - a - b);
                double h = fmin(1e-6, border / 8);
                double p[3], pa[3], pb[3], fa[3], fb[3];
                ev(s, &m, f, a, b, p, pa, pb);
                fd_deriv(s, &m, f, a, b, 1, 0, h, fa);
                fd_deriv(s, &m, f, a, b, 0, 1, h, fb);
                double scale = fmax(norm3(pa), norm3(pb));
                double e = fmax(dist3(fa, pa), dist3(fb, pb)) / scale;
                if (!(e <= worst)) { worst = e; wf = f; wa_ = a; wb_ = b; }
                int greg = !hs__limit_face_regular(s->lim, f) && (a + b < 1.0 / 64 || a > 1 - 1.0 / 64 || b > 1 - 1.0 / 64);
                if (greg && e > worst_greg) worst_greg = e;
            }
        }
        CHECKF(worst <= 1e-6, "%s: worst relative FD error %.3g at face %d (%.6g, %.6g)", name, worst, wf, wa_, wb_);
        if (worst > worst_all) worst_all = worst;
        hs_surface_destroy(s);
        tm_free(&m);
    }
    fprintf(stderr, "    worst relative derivative error vs finite differences: %.3g (%.3g in Gregory corners)\n",
            worst_all, worst_greg);
}

/* Stencil weights: partition of unity, derivative weights sum to 0, and
 * stencil, evaluate and the cached CSR path agree. */
static void test_stencils(void) {
    const char *name;
    tmesh m = tm_get(6, &name);
    hs_surface *s = tm_surface(&m);
    if (!s) { tm_free(&m); return; }
    int cap = hs_surface_max_stencil_size(s);
    CHECK(cap >= 12 && cap <= HS__LIMIT_MAX_CV);
    int32_t *idx = malloc(sizeof(int32_t) * (size_t)cap);
    double *w = malloc(sizeof(double) * (size_t)cap), *wa = malloc(sizeof(double) * (size_t)cap), *wb = malloc(sizeof(double) * (size_t)cap);
    tu_rng rng = {99};
    enum { N = 500 };
    int32_t faces[N];
    double ab[2 * N];
    for (int i = 0; i < N; i++) {
        faces[i] = (int32_t)(tu_uniform(&rng) * m.nf);
        double a = tu_uniform(&rng), b = tu_uniform(&rng);
        if (a + b > 1) { a = 1 - a; b = 1 - b; }
        if (i % 7 == 0) { a *= 1e-3; b *= 1e-3; }
        ab[2 * i] = a; ab[2 * i + 1] = b;
    }
    double sw_worst = 0, sd_worst = 0;
    for (int i = 0; i < N; i++) {
        size_t cnt = 0;
        CHECK_OK(hs_surface_stencil(s, faces[i], ab[2 * i], ab[2 * i + 1], (size_t)cap, idx, w, wa, wb, &cnt));
        double sw = 0, sa = 0, sb = 0;
        for (size_t j = 0; j < cnt; j++) {
            CHECK(idx[j] >= 0 && idx[j] < m.nv);
            sw += w[j]; sa += wa[j]; sb += wb[j];
        }
        sw_worst = fmax(sw_worst, fabs(sw - 1));
        sd_worst = fmax(sd_worst, fmax(fabs(sa), fabs(sb)));
    }
    CHECKF(sw_worst < 1e-12, "%g", sw_worst);
    CHECKF(sd_worst < 1e-7, "%g", sd_worst);
    /* cached CSR stencils */
    size_t total = hs__surface_stencil_count(s, N, faces);
    int32_t *off = malloc(sizeof(int32_t) * (N + 1)), *cidx = malloc(sizeof(int32_t) * total);
    double *cw = malloc(sizeof(double) * total), *cwa = malloc(sizeof(double) * total), *cwb = malloc(sizeof(double) * total);
    CHECK_ERR(hs__surface_stencil_batch(s, N, faces, ab, total - 1, off, cidx, cw, cwa, cwb), HS_ERR_BUFFER_TOO_SMALL);
    CHECK_OK(hs__surface_stencil_batch(s, N, faces, ab, total, off, cidx, cw, cwa, cwb));
    double *p1 = malloc(sizeof(double) * 3 * N), *a1 = malloc(sizeof(double) * 3 * N), *b1 = malloc(sizeof(double) * 3 * N);
    double *p2 = malloc(sizeof(double) * 3 * N), *a2 = malloc(sizeof(double) * 3 * N), *b2 = malloc(sizeof(double) * 3 * N);
    CHECK_OK(hs_surface_evaluate(s, m.P, 3 * (size_t)m.nv, N, faces, ab, p1, a1, b1));
    hs__stencil_apply(N, off, cidx, cw, cwa, cwb, m.P, p2, a2, b2);
    double e = 0;
    for (int i = 0; i < 3 * N; i++) e = fmax(e, fmax(fabs(p1[i] - p2[i]), fmax(fabs(a1[i] - a2[i]), fabs(b1[i] - b2[i]))));
    CHECKF(e < 1e-13, "cached stencils differ from evaluate by %g", e);
    hs__stencil_apply(N, off, cidx, cw, NULL, NULL, m.P, p2, NULL, NULL);
    e = 0;
    for (int i = 0; i < 3 * N; i++) e = fmax(e, fabs(p1[i] - p2[i]));
    CHECK(e < 1e-13);
    free(off); free(cidx); free(cw); free(cwa); free(cwb);
    free(p1); free(a1); free(b1); free(p2); free(a2); free(b2);
    free(idx); free(w); free(wa); free(wb);
    hs_surface_destroy(s);
    tm_free(&m);
}

/* Rotate 3D vector d into a face's (a, b) step via least squares. */
static void to_param(const double *Sa, const double *Sb, const double *d, double *r) {
    double g11 = Sa[0] * Sa[0] + Sa[1] * Sa[1] + Sa[2] * Sa[2], g12 = Sa[0] * Sb[0] + Sa[1] * Sb[1] + Sa[2] * Sb[2];
    double g22 = Sb[0] * Sb[0] + Sb[1] * Sb[1] + Sb[2] * Sb[2];
    double h1 = Sa[0] * d[0] + Sa[1] * d[1] + Sa[2] * d[2], h2 = Sb[0] * d[0] + Sb[1] * d[1] + Sb[2] * d[2];
    double det = g11 * g22 - g12 * g12;
    r[0] = (g22 * h1 - g12 * h2) / det;
    r[1] = (g11 * h2 - g12 * h1) / det;
}

static int find_face_at_origin(const tmesh *m) {
    for (int f = 0; f < m->nf; f++) {
        const double *p = m->P + 3 * m->F[3 * f];
        if (fabs(p[0]) < 1e-12 && fabs(p[1]) < 1e-12) return f;
    }
    return 0;
}

/* Planar hexagon: the limit surface is the plane and the parametrization is
 * affine on faces away from the hexagon's corners, so a walk lands exactly
 * at start + J * step. */
static void test_walk_planar(void) {
    tmesh m = tm_hex(7);
    hs_surface *s = tm_surface(&m);
    if (!s) { tm_free(&m); return; }
    int f0 = find_face_at_origin(&m);
    tu_rng rng = {5};
    double worst = 0;
    int max_cross = 0;
    for (int it = 0; it < 300; it++) {
        int32_t face = f0;
        double ab[2] = {tu_uniform(&rng) * 0.5, tu_uniform(&rng) * 0.5};
        double p0[3], Sa[3], Sb[3], p1[3];
        ev(s, &m, face, ab[0], ab[1], p0, Sa, Sb);
        double ang = 2 * M_PI * tu_uniform(&rng), len = 3.5 * tu_uniform(&rng);
        double d3[3] = {len * cos(ang), len * sin(ang), 0}, st[2];
        to_param(Sa, Sb, d3, st);
        int nc = hs__surface_walk1(s, m.P, &face, ab, st, NULL);
        if (nc > max_cross) max_cross = nc;
        CHECK(nc >= 0);
        ev(s, &m, face, ab[0], ab[1], p1, NULL, NULL);
        double want[3] = {p0[0] + d3[0], p0[1] + d3[1], p0[2] + d3[2]};
        worst = fmax(worst, dist3(p1, want));
    }
    CHECKF(worst < 1e-12, "planar walk misses its target by %g", worst);
    CHECK(max_cross >= 4);
    /* through a vertex exactly: from the centroid of f0 towards its corner 0
     * (the origin) and as far again beyond it */
    {
        int32_t face = f0;
        double ab[2] = {1.0 / 3, 1.0 / 3}, p0[3], p1[3];
        ev(s, &m, face, ab[0], ab[1], p0, NULL, NULL);
        double st[2] = {-2.0 / 3, -2.0 / 3};
        int nc = hs__surface_walk1(s, m.P, &face, ab, st, NULL);
        CHECK(nc >= 1);
        ev(s, &m, face, ab[0], ab[1], p1, NULL, NULL);
        CHECKF(fabs(p1[0] + p0[0]) < 1e-12 && fabs(p1[1] + p0[1]) < 1e-12, "through-vertex walk ends at (%g, %g), want (%g, %g)",
               p1[0], p1[1], -p0[0], -p0[1]);
        /* along an edge exactly: from corner 0 past corner 1 to twice the edge */
        face = f0; ab[0] = 0; ab[1] = 0;
        double st2[2] = {2, 0};
        const double *v0 = m.P + 3 * m.F[3 * f0], *v1 = m.P + 3 * m.F[3 * f0 + 1];
        nc = hs__surface_walk1(s, m.P, &face, ab, st2, NULL);
        ev(s, &m, face, ab[0], ab[1], p1, NULL, NULL);
        CHECKF(fabs(p1[0] - (2 * v1[0] - v0[0])) < 1e-12 && fabs(p1[1] - (2 * v1[1] - v0[1])) < 1e-12,
               "along-edge walk ends at (%g, %g) after %d crossings", p1[0], p1[1], nc);
    }
    /* a long walk stops at the boundary, on a boundary edge */
    {
        int32_t face = f0;
        double ab[2] = {0.2, 0.2};
        double st[2] = {40, 3};
        int nc = hs__surface_walk1(s, m.P, &face, ab, st, NULL);
        CHECK(nc == -1);
        CHECK(ab[0] >= 0 && ab[1] >= 0 && ab[0] + ab[1] <= 1);
        int on_boundary = 0;
        const hs__topology *t = s->topo;
        if (t->adj[3 * face] < 0 && fabs(ab[1]) < 1e-12) on_boundary = 1;
        if (t->adj[3 * face + 1] < 0 && fabs(ab[0] + ab[1] - 1) < 1e-12) on_boundary = 1;
        if (t->adj[3 * face + 2] < 0 && fabs(ab[0]) < 1e-12) on_boundary = 1;
        CHECK(on_boundary);
    }
    /* zero step: nothing moves */
    {
        int32_t face = f0;
        double ab[2] = {0.25, 0.5}, st[2] = {0, 0};
        CHECK(hs__surface_walk1(s, m.P, &face, ab, st, NULL) == 0);
        CHECK(face == f0 && ab[0] == 0.25 && ab[1] == 0.5);
    }
    hs_surface_destroy(s);
    tm_free(&m);
}

/* Curved meshes: S(walk(u, h d)) - S(u) - h J d = O(h^2) (the error ratio
 * for h and h/2 is about 4), and walks never return an invalid coordinate. */
static void test_walk_curved(void) {
    for (int mi = 0; mi < NUM_MESHES; mi++) {
        const char *name;
        tmesh m = tm_get(mi, &name);
        hs_surface *s = tm_surface(&m);
        if (!s) { tm_free(&m); continue; }
        tu_rng rng = {77 + (unsigned long long)mi};
        int bad_ratio = 0, tried = 0, invalid = 0;
        for (int it = 0; it < 200; it++) {
            int32_t f = (int32_t)(tu_uniform(&rng) * m.nf);
            double a = tu_uniform(&rng), b = tu_uniform(&rng);
            if (a + b > 1) { a = 1 - a; b = 1 - b; }
            double ang = 2 * M_PI * tu_uniform(&rng);
            double d[2] = {cos(ang), sin(ang)};
            double p0[3], Sa[3], Sb[3];
            ev(s, &m, f, a, b, p0, Sa, Sb);
            double err[2];
            int crossed = 1;
            for (int k = 0; k < 2; k++) {
                double h = k == 0 ? 0.8 : 0.4;
                int32_t face = f;
                double ab[2] = {a, b}, st[2] = {h * d[0], h * d[1]}, p1[3];
                int nc = hs__surface_walk1(s, m.P, &face, ab, st, NULL);
                if (nc <= 0) crossed = 0; /* boundary or no crossing: skip the ratio */
                if (!(face >= 0 && face < m.nf && ab[0] >= 0 && ab[1] >= 0 && ab[0] + ab[1] <= 1)) invalid++;
                ev(s, &m, face, ab[0], ab[1], p1, NULL, NULL);
                double lin[3];
                for (int c = 0; c < 3; c++) lin[c] = p0[c] + h * (Sa[c] * d[0] + Sb[c] * d[1]);
                err[k] = dist3(p1, lin);
            }
            /* small steps: error / h^2 bounded as h -> 0 */
            double hs_[3] = {1e-2, 1e-3, 1e-4}, e_over_h2[3];
            for (int k = 0; k < 3; k++) {
                int32_t face = f;
                double ab[2] = {a, b}, st[2] = {hs_[k] * d[0], hs_[k] * d[1]}, p1[3], lin[3];
                hs__surface_walk1(s, m.P, &face, ab, st, NULL);
                ev(s, &m, face, ab[0], ab[1], p1, NULL, NULL);
                for (int c = 0; c < 3; c++) lin[c] = p0[c] + hs_[k] * (Sa[c] * d[0] + Sb[c] * d[1]);
                e_over_h2[k] = dist3(p1, lin) / (hs_[k] * hs_[k]);
            }
            /* the walk may stop at a boundary: only points away from it count */
            if (crossed && m.nf > 20) { /* h = 0.8 is not small on a 2-face mesh */
                tried++;
                if (!(err[1] < 0.45 * err[0] || err[0] < 1e-9)) bad_ratio++;
            }
            double J = fmax(norm3(Sa), norm3(Sb));
            CHECKF(e_over_h2[2] < 50 * J + 1e-6 && e_over_h2[1] < 50 * J + 1e-6, "%s: small-step error/h^2 %g %g %g (|J| %g) face %d",
                   name, e_over_h2[0], e_over_h2[1], e_over_h2[2], J, f);
        }
        CHECKF(invalid == 0, "%s: %d walks returned an invalid coordinate", name, invalid);
        /* big steps cross many edges; the rule is O(h^2) for smooth paths */
        CHECKF(bad_ratio <= tried / 10, "%s: %d of %d walks do not converge like h^2", name, bad_ratio, tried);
        /* random long and degenerate steps, exact corners */
        for (int it = 0; it < 300; it++) {
            int32_t face = (int32_t)(tu_uniform(&rng) * m.nf);
            double ab[2];
            int kind = it % 3;
            if (kind == 0) { ab[0] = 0; ab[1] = 0; }
            else if (kind == 1) { ab[0] = 0.5; ab[1] = 0.5; }
            else { ab[0] = tu_uniform(&rng) * 0.5; ab[1] = tu_uniform(&rng) * 0.5; }
            double st[2] = {20 * (tu_uniform(&rng) - 0.5), 20 * (tu_uniform(&rng) - 0.5)};
            if (it % 5 == 0) { st[0] = -1; st[1] = -1; }
            if (it % 7 == 0) { st[0] = 1e-300; st[1] = -1e-300; }
            hs__surface_walk1(s, m.P, &face, ab, st, NULL);
            if (!(face >= 0 && face < m.nf && ab[0] >= 0 && ab[1] >= 0 && ab[0] + ab[1] <= 1)) invalid++;
        }
        CHECKF(invalid == 0, "%s: %d long walks returned an invalid coordinate", name, invalid);
        hs_surface_destroy(s);
        tm_free(&m);
    }
}

/* Many small steps (each continuing with the step transported to the face
 * the previous one ended in) land where one big step lands. */
static void test_walk_small_vs_big(void) {
    for (int mi = 0; mi < NUM_MESHES; mi++) {
        const char *name;
        tmesh m = tm_get(mi, &name);
        hs_surface *s = tm_surface(&m);
        if (!s) { tm_free(&m); continue; }
        tu_rng rng = {8};
        double worst = 0;
        for (int it = 0; it < 40; it++) {
            int32_t f = (int32_t)(tu_uniform(&rng) * m.nf);
            double ang = 2 * M_PI * tu_uniform(&rng);
            double st[2] = {0.9 * cos(ang), 0.9 * sin(ang)};
            int32_t f1 = f;
            double ab1[2] = {0.3, 0.3};
            hs__surface_walk1(s, m.P, &f1, ab1, st, NULL);
            double pbig[3], psmall[3];
            ev(s, &m, f1, ab1[0], ab1[1], pbig, NULL, NULL);
            int32_t f2 = f;
            double ab2[2] = {0.3, 0.3}, sub[2] = {st[0] / 16, st[1] / 16};
            for (int k = 0; k < 16; k++) {
                double vo[2];
                int nc = hs__surface_walk1(s, m.P, &f2, ab2, sub, vo);
                if (nc < 0) break; /* stopped at a boundary: the big walk stopped there too */
                sub[0] = vo[0];
                sub[1] = vo[1];
            }
            ev(s, &m, f2, ab2[0], ab2[1], psmall, NULL, NULL);
            double e = dist3(psmall, pbig) / tm_diag(&m);
            if (e > worst) worst = e;
        }
        CHECKF(worst < 1e-9, "%s: 16 small walks end %g (x diagonal) away from one big walk", name, worst);
        hs_surface_destroy(s);
        tm_free(&m);
    }
}

static void test_sample(void) {
    for (int mi = 0; mi < NUM_MESHES; mi++) {
        const char *name;
        tmesh m = tm_get(mi, &name);
        hs_surface *s = tm_surface(&m);
        if (!s) { tm_free(&m); continue; }
        for (int d = 1; d <= 4; d++) {
            size_t count = 0;
            CHECK_ERR(hs_surface_sample(s, m.P, 3 * (size_t)m.nv, d, 0, NULL, NULL, NULL, NULL, &count), HS_ERR_BUFFER_TOO_SMALL);
            CHECK(count == (size_t)m.nf * d * d);
            size_t n = count;
            int32_t *F = malloc(sizeof(int32_t) * n);
            double *ab = malloc(sizeof(double) * 2 * n), *p = malloc(sizeof(double) * 3 * n), *nr = malloc(sizeof(double) * 3 * n);
            CHECK_ERR(hs_surface_sample(s, m.P, 3 * (size_t)m.nv, d, n - 1, F, ab, p, nr, &count), HS_ERR_BUFFER_TOO_SMALL);
            CHECK_OK(hs_surface_sample(s, m.P, 3 * (size_t)m.nv, d, n, F, ab, p, nr, &count));
            CHECK(count == n);
            int bad_unit = 0, bad_out = 0, bad_ab = 0, bad_face = 0;
            double centroid[3] = {0, 0, 0};
            for (int v = 0; v < m.nv; v++)
                for (int c = 0; c < 3; c++) centroid[c] += m.P[3 * v + c] / m.nv;
            for (size_t i = 0; i < n; i++) {
                if (F[i] != (int32_t)(i / ((size_t)d * d))) bad_face++;
                if (!(ab[2 * i] > 0 && ab[2 * i + 1] > 0 && ab[2 * i] + ab[2 * i + 1] < 1)) bad_ab++;
                if (fabs(norm3(nr + 3 * i) - 1) > 1e-12) bad_unit++;
                double rel[3] = {p[3 * i] - centroid[0], p[3 * i + 1] - centroid[1], p[3 * i + 2] - centroid[2]};
                /* every test mesh is star-shaped about its centroid except the planar patch (normal +z) */
                double dot = (mi == 7 || mi >= 9) ? nr[3 * i + 2] : rel[0] * nr[3 * i] + rel[1] * nr[3 * i + 1] + rel[2] * nr[3 * i + 2];
                if (!(dot > 0)) bad_out++;
            }
            CHECKF(bad_face == 0 && bad_ab == 0 && bad_unit == 0 && bad_out == 0, "%s density %d: %d %d %d %d", name, d,
                   bad_face, bad_ab, bad_unit, bad_out);
            /* per face: the mean of the centroids is the face centroid, and they are distinct */
            double ma = 0, mb = 0;
            for (int j = 0; j < d * d; j++) { ma += ab[2 * j]; mb += ab[2 * j + 1]; }
            CHECK(fabs(ma / (d * d) - 1.0 / 3) < 1e-12 && fabs(mb / (d * d) - 1.0 / 3) < 1e-12);
            int dup = 0;
            for (int j = 0; j < d * d; j++)
                for (int k = 0; k < j; k++)
                    if (fabs(ab[2 * j] - ab[2 * k]) < 1e-12 && fabs(ab[2 * j + 1] - ab[2 * k + 1]) < 1e-12) dup++;
            CHECK(dup == 0);
            /* positions are the evaluated surface */
            double q[3];
            ev(s, &m, F[n / 2], ab[n / 2 * 2], ab[n / 2 * 2 + 1], q, NULL, NULL);
            CHECK(dist3(q, p + 3 * (n / 2)) < 1e-15 * (1 + norm3(q)) + 1e-15);
            /* normals may be NULL */
            CHECK_OK(hs_surface_sample(s, m.P, 3 * (size_t)m.nv, d, n, F, ab, p, NULL, &count));
            free(F); free(ab); free(p); free(nr);
        }
        hs_surface_destroy(s);
        tm_free(&m);
    }
}

static void test_closest(void) {
    for (int mi = 5; mi <= 6; mi++) {
        const char *name;
        tmesh m = tm_get(mi, &name);
        hs_surface *s = tm_surface(&m);
        if (!s) { tm_free(&m); continue; }
        const int d = 5;
        hs_closest *c = NULL;
        CHECK_OK(hs_closest_create(s, m.P, 3 * (size_t)m.nv, d, &c));
        if (!c) { hs_surface_destroy(s); tm_free(&m); continue; }
        size_t ns = (size_t)m.nf * d * d, cnt;
        int32_t *F = malloc(sizeof(int32_t) * ns);
        double *ab = malloc(sizeof(double) * 2 * ns), *p = malloc(sizeof(double) * 3 * ns);
        CHECK_OK(hs_surface_sample(s, m.P, 3 * (size_t)m.nv, d, ns, F, ab, p, NULL, &cnt));
        enum { N = 300 };
        double x[3 * N];
        tu_rng rng = {42};
        for (int i = 0; i < N; i++) {
            double r = i < N / 2 ? 0.7 + 0.6 * tu_uniform(&rng) : 3 * tu_uniform(&rng);
            double th = 2 * M_PI * tu_uniform(&rng), z = 2 * tu_uniform(&rng) - 1, rr = sqrt(1 - z * z);
            x[3 * i] = r * rr * cos(th); x[3 * i + 1] = r * rr * sin(th); x[3 * i + 2] = r * z;
        }
        int32_t qf[N], rf[N];
        double qab[2 * N], qp[3 * N], qd[N], rab[2 * N], rp[3 * N], rd[N];
        CHECK_OK(hs_closest_query(c, N, x, 0, qf, qab, qp, qd));
        CHECK_OK(hs_closest_query(c, N, x, 1, rf, rab, rp, rd));
        int wrong = 0, worse = 0, notortho = 0, badcoord = 0;
        double gain = 0;
        for (int i = 0; i < N; i++) {
            double best = 1e300;
            for (size_t j = 0; j < ns; j++) best = fmin(best, dist3(x + 3 * i, p + 3 * j));
            if (fabs(best - qd[i]) > 1e-12) wrong++;
            if (fabs(dist3(x + 3 * i, qp + 3 * i) - qd[i]) > 1e-12) wrong++;
            if (rd[i] > qd[i] + 1e-15) worse++;
            gain += qd[i] - rd[i];
            if (!(rf[i] >= 0 && rf[i] < m.nf && rab[2 * i] >= 0 && rab[2 * i + 1] >= 0 && rab[2 * i] + rab[2 * i + 1] <= 1)) badcoord++;
            /* the refined point is a stationary point: x - S is normal to the
             * surface (unless it stopped on the open boundary) */
            double q[3], Sa[3], Sb[3];
            ev(s, &m, rf[i], rab[2 * i], rab[2 * i + 1], q, Sa, Sb);
            CHECK(dist3(q, rp + 3 * i) < 1e-14);
            double rv[3] = {x[3 * i] - q[0], x[3 * i + 1] - q[1], x[3 * i + 2] - q[2]};
            double ca = fabs(rv[0] * Sa[0] + rv[1] * Sa[1] + rv[2] * Sa[2]) / (norm3(Sa) * (norm3(rv) + 1e-300));
            double cb = fabs(rv[0] * Sb[0] + rv[1] * Sb[1] + rv[2] * Sb[2]) / (norm3(Sb) * (norm3(rv) + 1e-300));
            int on_boundary = 0;
            for (int k = 0; k < 3; k++)
                if (s->topo->adj[3 * rf[i] + k] < 0) on_boundary = 1;
            if (!on_boundary && rd[i] > 1e-9 && fmax(ca, cb) > 1e-4) notortho++;
        }
        CHECKF(wrong == 0, "%s: %d kd-tree answers differ from brute force", name, wrong);
        CHECKF(worse == 0, "%s: refinement made %d answers worse", name, worse);
        CHECKF(badcoord == 0, "%s: %d invalid refined coordinates", name, badcoord);
        CHECKF(notortho <= N / 50, "%s: %d refined points are not stationary", name, notortho);
        CHECK(gain > 0);
        /* points just off the surface: refinement recovers the offset */
        double worst = 0;
        for (int i = 0; i < 100; i++) {
            int32_t f = (int32_t)(tu_uniform(&rng) * m.nf);
            double a = tu_uniform(&rng), b = tu_uniform(&rng);
            if (a + b > 1) { a = 1 - a; b = 1 - b; }
            double q[3], Sa[3], Sb[3], nrm[3];
            ev(s, &m, f, a, b, q, Sa, Sb);
            nrm[0] = Sa[1] * Sb[2] - Sa[2] * Sb[1]; nrm[1] = Sa[2] * Sb[0] - Sa[0] * Sb[2]; nrm[2] = Sa[0] * Sb[1] - Sa[1] * Sb[0];
            double ln = norm3(nrm), off = 0.01;
            double y[3] = {q[0] + off * nrm[0] / ln, q[1] + off * nrm[1] / ln, q[2] + off * nrm[2] / ln};
            int32_t of;
            double oab[2], od;
            CHECK_OK(hs_closest_query(c, 1, y, 1, &of, oab, NULL, &od));
            worst = fmax(worst, fabs(od - off));
        }
        CHECKF(worst < 1e-6, "%s: refined distance off by %g for points 0.01 off the surface", name, worst);
        /* output pointers may be NULL */
        CHECK_OK(hs_closest_query(c, N, x, 1, qf, qab, NULL, NULL));
        free(F); free(ab); free(p);
        hs_closest_destroy(c);
        hs_surface_destroy(s);
        tm_free(&m);
    }
}

static void test_bad_arguments(void) {
    tmesh m = tm_bumpy(1, 0.05, 1);
    hs_surface *s = tm_surface(&m);
    if (!s) { tm_free(&m); return; }
    size_t nc = 3 * (size_t)m.nv;
    int32_t idx[HS__LIMIT_MAX_CV];
    double w[HS__LIMIT_MAX_CV], wa[HS__LIMIT_MAX_CV], wb[HS__LIMIT_MAX_CV];
    size_t cnt;
    /* creation */
    hs_surface *t = NULL;
    CHECK_ERR(hs_surface_create(NULL, &t), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs__surface_create_raw(m.nv, m.nf, NULL, &t), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs__surface_create_raw(m.nv, m.nf, m.F, NULL), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs__surface_create_raw(m.nv, 0, m.F, &t), HS_ERR_OUT_OF_RANGE);
    CHECK_ERR(hs__surface_create_raw(-5, m.nf, m.F, &t), HS_ERR_OUT_OF_RANGE);
    CHECK_ERR(hs__surface_create_raw(m.nv - 1, m.nf, m.F, &t), HS_ERR_OUT_OF_RANGE);
    CHECK(t == NULL);
    {
        /* non-manifold: an edge of three faces; inconsistent orientation; bow-tie; repeated vertex; unused vertex */
        int32_t fin[9] = {0, 1, 2, 1, 0, 3, 0, 1, 4};
        CHECK_ERR(hs__surface_create_raw(5, 3, fin, &t), HS_ERR_UNSUPPORTED);
        CHECK(strstr(hs_last_error(), "shared by 3 faces") != NULL);
        int32_t flip[6] = {0, 1, 2, 0, 1, 3};
        CHECK_ERR(hs__surface_create_raw(4, 2, flip, &t), HS_ERR_UNSUPPORTED);
        CHECK(strstr(hs_last_error(), "orientation") != NULL);
        int32_t bow[6] = {0, 1, 2, 0, 3, 4};
        CHECK_ERR(hs__surface_create_raw(5, 2, bow, &t), HS_ERR_UNSUPPORTED);
        CHECK(strstr(hs_last_error(), "vertex 0") != NULL);
        int32_t rep[3] = {0, 1, 1};
        CHECK_ERR(hs__surface_create_raw(3, 1, rep, &t), HS_ERR_INVALID_ARGUMENT);
        int32_t one[3] = {0, 1, 2};
        CHECK_ERR(hs__surface_create_raw(4, 1, one, &t), HS_ERR_UNSUPPORTED);
        CHECK_OK(hs__surface_create_raw(3, 1, one, &t)); /* a single open triangle is fine */
        hs_surface_destroy(t);
        t = NULL;
    }
    hs_surface_destroy(NULL);
    CHECK(hs_surface_max_stencil_size(NULL) == 0);
    /* stencil */
    CHECK_ERR(hs_surface_stencil(NULL, 0, 0.2, 0.2, HS__LIMIT_MAX_CV, idx, w, wa, wb, &cnt), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_surface_stencil(s, -1, 0.2, 0.2, HS__LIMIT_MAX_CV, idx, w, wa, wb, &cnt), HS_ERR_OUT_OF_RANGE);
    CHECK_ERR(hs_surface_stencil(s, m.nf, 0.2, 0.2, HS__LIMIT_MAX_CV, idx, w, wa, wb, &cnt), HS_ERR_OUT_OF_RANGE);
    CHECK(strstr(hs_last_error(), "hs_surface_stencil") != NULL);
    CHECK_ERR(hs_surface_stencil(s, 0, NAN, 0.2, HS__LIMIT_MAX_CV, idx, w, wa, wb, &cnt), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_surface_stencil(s, 0, 0.2, INFINITY, HS__LIMIT_MAX_CV, idx, w, wa, wb, &cnt), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_surface_stencil(s, 0, 0.6, 0.6, HS__LIMIT_MAX_CV, idx, w, wa, wb, &cnt), HS_ERR_OUT_OF_RANGE);
    CHECK_ERR(hs_surface_stencil(s, 0, -1e-6, 0.2, HS__LIMIT_MAX_CV, idx, w, wa, wb, &cnt), HS_ERR_OUT_OF_RANGE);
    CHECK_OK(hs_surface_stencil(s, 0, -1e-10, 1 + 0.5e-9, HS__LIMIT_MAX_CV, idx, w, wa, wb, &cnt)); /* within tolerance */
    CHECK_ERR(hs_surface_stencil(s, 0, 0.2, 0.2, 3, idx, w, wa, wb, &cnt), HS_ERR_BUFFER_TOO_SMALL);
    CHECK_ERR(hs_surface_stencil(s, 0, 0.2, 0.2, HS__LIMIT_MAX_CV, NULL, w, wa, wb, &cnt), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_surface_stencil(s, 0, 0.2, 0.2, HS__LIMIT_MAX_CV, idx, NULL, wa, wb, &cnt), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_surface_stencil(s, 0, 0.2, 0.2, HS__LIMIT_MAX_CV, idx, w, wa, wb, NULL), HS_ERR_INVALID_ARGUMENT);
    CHECK_OK(hs_surface_stencil(s, 0, 0.2, 0.2, HS__LIMIT_MAX_CV, idx, w, NULL, NULL, &cnt));
    /* evaluate */
    int32_t f1 = 3, fbad = 1000000;
    double ab1[2] = {0.2, 0.3}, abnan[2] = {0.2, NAN}, about[2] = {0.7, 0.7}, p[3], pa[3], pb[3];
    CHECK_ERR(hs_surface_evaluate(s, NULL, nc, 1, &f1, ab1, p, pa, pb), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_surface_evaluate(s, m.P, nc - 1, 1, &f1, ab1, p, pa, pb), HS_ERR_BUFFER_TOO_SMALL);
    CHECK_ERR(hs_surface_evaluate(s, m.P, nc, 1, NULL, ab1, p, pa, pb), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_surface_evaluate(s, m.P, nc, 1, &f1, NULL, p, pa, pb), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_surface_evaluate(s, m.P, nc, 1, &f1, ab1, NULL, pa, pb), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_surface_evaluate(s, m.P, nc, 1, &fbad, ab1, p, pa, pb), HS_ERR_OUT_OF_RANGE);
    CHECK_ERR(hs_surface_evaluate(s, m.P, nc, 1, &f1, abnan, p, pa, pb), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_surface_evaluate(s, m.P, nc, 1, &f1, about, p, pa, pb), HS_ERR_OUT_OF_RANGE);
    CHECK_OK(hs_surface_evaluate(s, m.P, nc, 1, &f1, ab1, p, NULL, NULL));
    CHECK_OK(hs_surface_evaluate(s, m.P, nc, 0, NULL, NULL, NULL, NULL, NULL));
    /* walk */
    double st[2] = {0.1, 0.1}, stnan[2] = {NAN, 0};
    CHECK_ERR(hs_surface_walk(NULL, m.P, nc, 1, &f1, ab1, st), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_surface_walk(s, m.P, nc, 1, &f1, ab1, NULL), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_surface_walk(s, m.P, nc, 1, &f1, ab1, stnan), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_surface_walk(s, m.P, nc, 1, &fbad, ab1, st), HS_ERR_OUT_OF_RANGE);
    CHECK_ERR(hs_surface_walk(s, m.P, nc, 1, &f1, about, st), HS_ERR_OUT_OF_RANGE);
    CHECK(f1 == 3 && ab1[0] == 0.2 && ab1[1] == 0.3); /* untouched on failure */
    CHECK_OK(hs_surface_walk(s, m.P, nc, 1, &f1, ab1, st));
    /* walking on non-finite control points stops, with a valid coordinate */
    {
        double *bad = malloc(sizeof(double) * nc);
        memcpy(bad, m.P, sizeof(double) * nc);
        for (size_t i = 0; i < nc; i++) bad[i] = NAN;
        int32_t f = 0;
        double ab[2] = {0.3, 0.3}, big[2] = {5, -3};
        CHECK_OK(hs_surface_walk(s, bad, nc, 1, &f, ab, big));
        CHECK(f >= 0 && f < m.nf && ab[0] >= 0 && ab[1] >= 0 && ab[0] + ab[1] <= 1);
        size_t c2;
        CHECK_ERR(hs_surface_sample(s, bad, nc, 2, 0, NULL, NULL, NULL, NULL, &c2), HS_ERR_BUFFER_TOO_SMALL);
        int32_t F2[4 * 80];
        double AB2[8 * 80], P2[12 * 80];
        CHECK_ERR(hs_surface_sample(s, bad, nc, 2, 4 * 80, F2, AB2, P2, NULL, &c2), HS_ERR_INVALID_ARGUMENT);
        hs_closest *c = NULL;
        CHECK_ERR(hs_closest_create(s, bad, nc, 2, &c), HS_ERR_INVALID_ARGUMENT);
        free(bad);
    }
    /* sample */
    CHECK_ERR(hs_surface_sample(s, m.P, nc, 0, 0, NULL, NULL, NULL, NULL, &cnt), HS_ERR_OUT_OF_RANGE);
    CHECK_ERR(hs_surface_sample(s, m.P, nc, -3, 0, NULL, NULL, NULL, NULL, &cnt), HS_ERR_OUT_OF_RANGE);
    CHECK_ERR(hs_surface_sample(s, m.P, nc, 100000, 0, NULL, NULL, NULL, NULL, &cnt), HS_ERR_OUT_OF_RANGE);
    CHECK_ERR(hs_surface_sample(s, m.P, nc, 2, 0, NULL, NULL, NULL, NULL, NULL), HS_ERR_INVALID_ARGUMENT);
    {
        size_t n = (size_t)m.nf * 4;
        int32_t *F = malloc(sizeof(int32_t) * n);
        double *ab = malloc(sizeof(double) * 2 * n), *pp = malloc(sizeof(double) * 3 * n);
        CHECK_ERR(hs_surface_sample(s, m.P, nc, 2, n, NULL, ab, pp, NULL, &cnt), HS_ERR_INVALID_ARGUMENT);
        CHECK_ERR(hs_surface_sample(s, m.P, nc, 2, n, F, NULL, pp, NULL, &cnt), HS_ERR_INVALID_ARGUMENT);
        CHECK_ERR(hs_surface_sample(s, m.P, nc, 2, n, F, ab, NULL, NULL, &cnt), HS_ERR_INVALID_ARGUMENT);
        free(F); free(ab); free(pp);
    }
    /* closest */
    hs_closest *c = NULL;
    CHECK_ERR(hs_closest_create(NULL, m.P, nc, 4, &c), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_closest_create(s, NULL, nc, 4, &c), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_closest_create(s, m.P, 2, 4, &c), HS_ERR_BUFFER_TOO_SMALL);
    CHECK_ERR(hs_closest_create(s, m.P, nc, 0, &c), HS_ERR_OUT_OF_RANGE);
    CHECK_ERR(hs_closest_create(s, m.P, nc, 4, NULL), HS_ERR_INVALID_ARGUMENT);
    CHECK(c == NULL);
    CHECK_OK(hs_closest_create(s, m.P, nc, 2, &c));
    double x[3] = {0.1, 2, 0}, xnan[3] = {0, NAN, 0}, ab[2], d;
    int32_t f;
    CHECK_ERR(hs_closest_query(NULL, 1, x, 0, &f, ab, NULL, &d), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_closest_query(c, 1, NULL, 0, &f, ab, NULL, &d), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_closest_query(c, 1, x, 0, NULL, ab, NULL, &d), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_closest_query(c, 1, x, 0, &f, NULL, NULL, &d), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_closest_query(c, 1, xnan, 1, &f, ab, NULL, &d), HS_ERR_INVALID_ARGUMENT);
    CHECK_OK(hs_closest_query(c, 1, x, 1, &f, ab, NULL, &d));
    CHECK_OK(hs_closest_query(c, 0, NULL, 1, NULL, NULL, NULL, NULL));
    hs_closest_destroy(c);
    hs_closest_destroy(NULL);
    hs_surface_destroy(s);
    tm_free(&m);
}

/* A const surface and index used from 4 threads at once give the results
 * of one thread (run under ThreadSanitizer too if available). */
typedef struct {
    const hs_surface *s;
    const hs_closest *c;
    const tmesh *m;
    size_t n;
    const int32_t *faces;
    const double *ab, *steps, *x;
    double *pos, *pa, *pb, *wab, *cab, *cd;
    int32_t *wf, *cf;
    int ok;
} thread_job;

static void *thread_run(void *arg) {
    thread_job *j = arg;
    j->ok = hs_surface_evaluate(j->s, j->m->P, 3 * (size_t)j->m->nv, j->n, j->faces, j->ab, j->pos, j->pa, j->pb) == HS_OK;
    memcpy(j->wf, j->faces, sizeof(int32_t) * j->n);
    memcpy(j->wab, j->ab, sizeof(double) * 2 * j->n);
    j->ok &= hs_surface_walk(j->s, j->m->P, 3 * (size_t)j->m->nv, j->n, j->wf, j->wab, j->steps) == HS_OK;
    j->ok &= hs_closest_query(j->c, j->n, j->x, 1, j->cf, j->cab, NULL, j->cd) == HS_OK;
    return NULL;
}

static void test_threads(void) {
    const char *name;
    tmesh m = tm_get(6, &name);
    hs_surface *s = tm_surface(&m);
    hs_closest *c = NULL;
    if (s) CHECK_OK(hs_closest_create(s, m.P, 3 * (size_t)m.nv, 3, &c));
    if (!s || !c) { hs_surface_destroy(s); tm_free(&m); return; }
    enum { N = 2000, T = 4 };
    static int32_t faces[N];
    static double ab[2 * N], steps[2 * N], x[3 * N];
    tu_rng rng = {3};
    for (int i = 0; i < N; i++) {
        faces[i] = (int32_t)(tu_uniform(&rng) * m.nf);
        double a = tu_uniform(&rng), b = tu_uniform(&rng);
        if (a + b > 1) { a = 1 - a; b = 1 - b; }
        ab[2 * i] = a; ab[2 * i + 1] = b;
        steps[2 * i] = 2 * (tu_uniform(&rng) - 0.5); steps[2 * i + 1] = 2 * (tu_uniform(&rng) - 0.5);
        for (int k = 0; k < 3; k++) x[3 * i + k] = 1.5 * (tu_uniform(&rng) - 0.5);
    }
    thread_job jobs[T + 1];
    for (int t = 0; t <= T; t++) {
        thread_job *j = &jobs[t];
        j->s = s; j->c = c; j->m = &m; j->n = N; j->faces = faces; j->ab = ab; j->steps = steps; j->x = x;
        j->pos = malloc(sizeof(double) * 3 * N); j->pa = malloc(sizeof(double) * 3 * N); j->pb = malloc(sizeof(double) * 3 * N);
        j->wab = malloc(sizeof(double) * 2 * N); j->cab = malloc(sizeof(double) * 2 * N); j->cd = malloc(sizeof(double) * N);
        j->wf = malloc(sizeof(int32_t) * N); j->cf = malloc(sizeof(int32_t) * N);
    }
    thread_run(&jobs[T]); /* reference, this thread */
    pthread_t th[T];
    for (int t = 0; t < T; t++) CHECK(pthread_create(&th[t], NULL, thread_run, &jobs[t]) == 0);
    for (int t = 0; t < T; t++) pthread_join(th[t], NULL);
    for (int t = 0; t <= T; t++) {
        thread_job *j = &jobs[t];
        CHECK(j->ok);
        if (t < T) {
            CHECK(memcmp(j->pos, jobs[T].pos, sizeof(double) * 3 * N) == 0);
            CHECK(memcmp(j->pa, jobs[T].pa, sizeof(double) * 3 * N) == 0);
            CHECK(memcmp(j->wab, jobs[T].wab, sizeof(double) * 2 * N) == 0);
            CHECK(memcmp(j->wf, jobs[T].wf, sizeof(int32_t) * N) == 0);
            CHECK(memcmp(j->cd, jobs[T].cd, sizeof(double) * N) == 0);
        }
    }
    for (int t = 0; t <= T; t++) {
        thread_job *j = &jobs[t];
        free(j->pos); free(j->pa); free(j->pb); free(j->wab); free(j->cab); free(j->cd); free(j->wf); free(j->cf);
    }
    hs_closest_destroy(c);
    hs_surface_destroy(s);
    tm_free(&m);
}

int main(void) {
    RUN(test_bad_arguments);
    RUN(test_derivatives_fd);
    RUN(test_stencils);
    RUN(test_walk_planar);
    RUN(test_walk_curved);
    RUN(test_walk_small_vs_big);
    RUN(test_sample);
    RUN(test_closest);
    RUN(test_threads);
    return test_summary();
}
