/*
 * closest.c — the public closest-point index (hs_closest_*): a k-d tree over
 * a dense sample of the limit surface, and Gauss-Newton projection onto the
 * true limit surface by surface walking (Newton steps, Gauss-Newton where
 * the Hessian is not positive definite).
 */
#include "closest.h"

#include <stdlib.h>
#include <string.h>

double hs__closest_refine(const hs_surface *s, const double *P, const double x[3], int32_t *face,
                          double ab[2], int iters, double pos[3]) {
    int32_t f = *face;
    double u[2] = {ab[0], ab[1]};
    double p[3], Sa[3], Sb[3], Saa[3], Sab[3], Sbb[3], r[3];
    hs__surface_eval2(s, P, f, u[0], u[1], p, Sa, Sb, Saa, Sab, Sbb);
    hs__v3_sub(p, x, r);
    double e = hs__v3_dot(r, r);
    for (int it = 0; it < iters && e > 0; it++) {
        /* Newton on E = |S - x|^2 / 2: g = J^T r, H = J^T J + r . S'' ; the
         * Gauss-Newton matrix J^T J where H is not positive definite */
        double g11 = hs__v3_dot(Sa, Sa), g12 = hs__v3_dot(Sa, Sb), g22 = hs__v3_dot(Sb, Sb);
        double h1 = hs__v3_dot(Sa, r), h2 = hs__v3_dot(Sb, r);
        double H11 = g11 + hs__v3_dot(r, Saa), H12 = g12 + hs__v3_dot(r, Sab), H22 = g22 + hs__v3_dot(r, Sbb);
        double det = H11 * H22 - H12 * H12;
        if (!(H11 > 0 && det > 1e-12 * g11 * g22) || !isfinite(det)) {
            H11 = g11; H12 = g12; H22 = g22;
            det = H11 * H22 - H12 * H12;
            if (!(det > 1e-14 * g11 * g22) || !isfinite(det)) break;
        }
        double step[2] = {-(H22 * h1 - H12 * h2) / det, -(H11 * h2 - H12 * h1) / det};
        /* at most half a triangle per iteration */
        double m = fmax(fabs(step[0]), fabs(step[1]));
        if (!isfinite(m)) break;
        if (m > 0.5) { step[0] *= 0.5 / m; step[1] *= 0.5 / m; }
        /* converged: the next point would move < 1e-9 of a triangle (picometres) */
        if (fmax(fabs(step[0]), fabs(step[1])) < 1e-9) break;
        int accepted = 0;
        for (int tries = 0; tries < 6 && !accepted; tries++) {
            int32_t nf = f;
            double nu[2] = {u[0], u[1]}, np[3], nSa[3], nSb[3], nSaa[3], nSab[3], nSbb[3], nr[3];
            hs__surface_walk1(s, P, &nf, nu, step, NULL);
            hs__surface_eval2(s, P, nf, nu[0], nu[1], np, nSa, nSb, nSaa, nSab, nSbb);
            hs__v3_sub(np, x, nr);
            double ne = hs__v3_dot(nr, nr);
            if (ne < e) {
                accepted = 1;
                f = nf; u[0] = nu[0]; u[1] = nu[1];
                memcpy(p, np, sizeof p); memcpy(Sa, nSa, sizeof Sa); memcpy(Sb, nSb, sizeof Sb);
                memcpy(Saa, nSaa, sizeof Saa); memcpy(Sab, nSab, sizeof Sab); memcpy(Sbb, nSbb, sizeof Sbb);
                memcpy(r, nr, sizeof r);
                e = ne;
            } else {
                step[0] *= 0.5;
                step[1] *= 0.5;
            }
        }
        if (!accepted) break;
    }
    *face = f;
    ab[0] = u[0];
    ab[1] = u[1];
    if (pos) memcpy(pos, p, sizeof p);
    return sqrt(e);
}

/* ---- spatial ordering of the samples -------------------------------------- */

typedef struct {
    uint64_t key;
    size_t i;
} hs__morton;

static int hs__morton_cmp(const void *pa, const void *pb) {
    const hs__morton *a = pa, *b = pb;
    if (a->key != b->key) return a->key < b->key ? -1 : 1;
    return (a->i > b->i) - (a->i < b->i);
}

static uint64_t hs__spread3(uint64_t x) { /* 21 bits -> every third bit */
    x &= 0x1fffff;
    x = (x | x << 32) & 0x1f00000000ffffull;
    x = (x | x << 16) & 0x1f0000ff0000ffull;
    x = (x | x << 8) & 0x100f00f00f00f00full;
    x = (x | x << 4) & 0x10c30c30c30c30c3ull;
    x = (x | x << 2) & 0x1249249249249249ull;
    return x;
}

/* Reorder the samples along a Morton curve, so that samples near in space
 * are near in memory: queries then touch fewer cache lines. */
static hs_status hs__closest_sort(hs_closest *c) {
    size_t ns = c->ns;
    hs__morton *m = hs__alloc(ns, sizeof *m, "closest-point sample order");
    int32_t *f2 = hs__alloc(ns, sizeof *f2, "closest-point sample faces");
    double *ab2 = hs__alloc(ns, 2 * sizeof *ab2, "closest-point sample coordinates");
    double *p2 = hs__alloc(ns, 3 * sizeof *p2, "closest-point sample positions");
    if (!m || !f2 || !ab2 || !p2) {
        free(m); free(f2); free(ab2); free(p2);
        return HS_ERR_NO_MEMORY;
    }
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (size_t i = 0; i < ns; i++)
        for (int k = 0; k < 3; k++) {
            lo[k] = fmin(lo[k], c->pos[3 * i + k]);
            hi[k] = fmax(hi[k], c->pos[3 * i + k]);
        }
    double ext = fmax(hi[0] - lo[0], fmax(hi[1] - lo[1], hi[2] - lo[2]));
    double scale = ext > 0 && isfinite(ext) ? 2097151.0 / ext : 0;
    for (size_t i = 0; i < ns; i++) {
        uint64_t key = 0;
        for (int k = 0; k < 3; k++) {
            double q = (c->pos[3 * i + k] - lo[k]) * scale;
            uint64_t u = q > 0 ? (uint64_t)fmin(q, 2097151.0) : 0;
            key |= hs__spread3(u) << k;
        }
        m[i].key = key;
        m[i].i = i;
    }
    qsort(m, ns, sizeof *m, hs__morton_cmp);
    for (size_t j = 0; j < ns; j++) {
        size_t i = m[j].i;
        f2[j] = c->faces[i];
        memcpy(ab2 + 2 * j, c->ab + 2 * i, 2 * sizeof *ab2);
        memcpy(p2 + 3 * j, c->pos + 3 * i, 3 * sizeof *p2);
    }
    free(m);
    free(c->faces); free(c->ab); free(c->pos);
    c->faces = f2;
    c->ab = ab2;
    c->pos = p2;
    return HS_OK;
}

void hs_closest_destroy(hs_closest *c) {
    if (!c || c->magic != HS__CLOSEST_MAGIC) return;
    c->magic = 0;
    hs__kdtree_destroy(c->tree);
    free(c->P);
    free(c->faces);
    free(c->ab);
    free(c->pos);
    free(c);
}

hs_status hs_closest_create(const hs_surface *s, const double *P, size_t control_count,
                            int density, hs_closest **out) {
    static const char fn[] = "hs_closest_create";
    HS_TRY(hs__surface_check(s, fn));
    HS_TRY(hs__check_ptr(P, fn, "control_points"));
    HS_TRY(hs__check_count(control_count, 3 * (size_t)s->nv, fn, "control_points"));
    HS_TRY(hs__check_ptr(out, fn, "out"));
    if (density < 1 || density > 64)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: density %d is outside [1, 64]", fn, density);
    HS_TRY(hs__check_finite(P, 3 * (size_t)s->nv, fn, "control_points"));
    size_t ns = (size_t)s->nf * (size_t)density * (size_t)density;
    hs_closest *c = hs__calloc(1, sizeof *c, "closest-point index");
    if (!c) return HS_ERR_NO_MEMORY;
    c->magic = HS__CLOSEST_MAGIC;
    c->surface = s;
    c->ns = ns;
    c->P = hs__alloc(3 * (size_t)s->nv, sizeof(double), "closest-point control points");
    c->faces = hs__alloc(ns, sizeof(int32_t), "closest-point sample faces");
    c->ab = hs__alloc(ns, 2 * sizeof(double), "closest-point sample coordinates");
    c->pos = hs__alloc(ns, 3 * sizeof(double), "closest-point sample positions");
    if (!c->P || !c->faces || !c->ab || !c->pos) {
        hs_closest_destroy(c);
        return HS_ERR_NO_MEMORY;
    }
    memcpy(c->P, P, 3 * (size_t)s->nv * sizeof(double));
    size_t count = 0;
    hs_status st = hs_surface_sample(s, P, control_count, density, ns, c->faces, c->ab, c->pos,
                                     NULL, &count);
    if (st == HS_OK) st = hs__closest_sort(c);
    if (st == HS_OK) st = hs__kdtree_create(c->pos, ns, &c->tree);
    if (st != HS_OK) {
        hs_closest_destroy(c);
        return st;
    }
    *out = c;
    hs__clear_error();
    return HS_OK;
}

hs_status hs_closest_query(const hs_closest *c, size_t n, const double *points, int refine,
                           int32_t *faces, double *ab, double *positions, double *distances) {
    static const char fn[] = "hs_closest_query";
    if (!c) return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: argument 'index' is NULL", fn);
    if (c->magic != HS__CLOSEST_MAGIC)
        return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: 'index' is not a live hs_closest", fn);
    if (n == 0) { hs__clear_error(); return HS_OK; }
    HS_TRY(hs__check_ptr(points, fn, "points"));
    HS_TRY(hs__check_ptr(faces, fn, "faces"));
    HS_TRY(hs__check_ptr(ab, fn, "ab"));
    if (hs__mul_overflows(n, 3 * sizeof(double)))
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: n = %zu is too large", fn, n);
    HS_TRY(hs__check_finite(points, 3 * n, fn, "points"));
    for (size_t i = 0; i < n; i++) {
        const double *x = points + 3 * i;
        double d2;
        size_t j = hs__kdtree_nearest(c->tree, x, &d2);
        int32_t f = c->faces[j];
        double u[2] = {c->ab[2 * j], c->ab[2 * j + 1]};
        double d = sqrt(d2), p[3];
        memcpy(p, c->pos + 3 * j, sizeof p);
        if (refine) d = hs__closest_refine(c->surface, c->P, x, &f, u, HS__CLOSEST_ITERS, p);
        faces[i] = f;
        ab[2 * i] = u[0];
        ab[2 * i + 1] = u[1];
        if (positions) memcpy(positions + 3 * i, p, sizeof p);
        if (distances) distances[i] = d;
    }
    hs__clear_error();
    return HS_OK;
}
