/*
 * surface.c — the public limit-surface functions: creation from a model or a
 * raw topology, stencils, evaluation, surface walking and dense sampling.
 * The maths of the limit surface itself is in limit_surface.cpp (OpenSubdiv);
 * walking and sampling are here.
 */
#include "surface.h"

#include "model.h"

#include <stdlib.h>
#include <string.h>

/* ---- creation ----------------------------------------------------------- */

static hs_status hs__surface_build(int nv, int nf, const int32_t *faces, const char *fn,
                                   hs_surface **out) {
    hs__topology *topo = NULL;
    HS_TRY(hs__topology_create(nv, nf, faces, fn, &topo));
    hs__limit *lim = NULL;
    hs_status st = hs__limit_create(topo, &lim);
    if (st != HS_OK) {
        hs__topology_destroy(topo);
        return st;
    }
    hs_surface *s = hs__calloc(1, sizeof *s, "surface");
    if (!s) {
        hs__limit_destroy(lim);
        hs__topology_destroy(topo);
        return HS_ERR_NO_MEMORY;
    }
    s->magic = HS__SURFACE_MAGIC;
    s->nv = nv;
    s->nf = nf;
    s->topo = topo;
    s->lim = lim;
    s->max_cv = hs__limit_max_stencil(lim);
    *out = s;
    hs__clear_error();
    return HS_OK;
}

hs_status hs__surface_create_raw(int nv, int nf, const int32_t *faces, hs_surface **out) {
    static const char fn[] = "hs__surface_create_raw";
    HS_TRY(hs__check_ptr(out, fn, "out"));
    return hs__surface_build(nv, nf, faces, fn, out);
}

hs_status hs_surface_create(const hs_model *model, hs_surface **out) {
    static const char fn[] = "hs_surface_create";
    HS_TRY(hs__model_check(model, fn));
    HS_TRY(hs__check_ptr(out, fn, "out"));
    int nv, nf;
    const int32_t *faces;
    hs__model_topology(model, &nv, &nf, &faces);
    return hs__surface_build(nv, nf, faces, fn, out);
}

void hs_surface_destroy(hs_surface *s) {
    if (!s || s->magic != HS__SURFACE_MAGIC) return;
    s->magic = 0;
    hs__limit_destroy(s->lim);
    hs__topology_destroy(s->topo);
    free(s);
}

int hs_surface_max_stencil_size(const hs_surface *s) {
    if (!s || s->magic != HS__SURFACE_MAGIC) return 0;
    return s->max_cv;
}

/* ---- checks ------------------------------------------------------------- */

hs_status hs__surface_check(const hs_surface *s, const char *fn) {
    if (!s) return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: argument 'surface' is NULL", fn);
    if (s->magic != HS__SURFACE_MAGIC)
        return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: 'surface' is not a live hs_surface", fn);
    return HS_OK;
}

hs_status hs__surface_check_coord(const hs_surface *s, int32_t face, double a, double b,
                                  const char *fn, const char *what, size_t i) {
    if (face < 0 || face >= s->nf)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: %s[%zu] has face %d, outside [0, %d)", fn, what,
                         i, (int)face, s->nf);
    if (!isfinite(a) || !isfinite(b))
        return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: %s[%zu] has non-finite (a, b) = (%g, %g)",
                         fn, what, i, a, b);
    if (a < -HS__AB_TOL || b < -HS__AB_TOL || a + b > 1 + HS__AB_TOL)
        return hs__error(HS_ERR_OUT_OF_RANGE,
                         "%s: %s[%zu] has (a, b) = (%.17g, %.17g) outside the triangle a >= 0, b "
                         ">= 0, a + b <= 1",
                         fn, what, i, a, b);
    return HS_OK;
}

static hs_status hs__check_points(const hs_surface *s, const double *P, size_t count,
                                  const char *fn) {
    HS_TRY(hs__check_ptr(P, fn, "control_points"));
    return hs__check_count(count, 3 * (size_t)s->nv, fn, "control_points");
}

/* Clamp a validated coordinate into the closed triangle. */
static inline void hs__clamp_ab(double *a, double *b) {
    if (*a < 0) *a = 0;
    if (*b < 0) *b = 0;
    double t = *a + *b;
    if (t > 1) {
        *a /= t;
        *b /= t;
    }
}

/* ---- stencils and evaluation -------------------------------------------- */

hs_status hs_surface_stencil(const hs_surface *s, int32_t face, double a, double b,
                             size_t capacity, int32_t *indices, double *w, double *wa, double *wb,
                             size_t *count) {
    static const char fn[] = "hs_surface_stencil";
    HS_TRY(hs__surface_check(s, fn));
    HS_TRY(hs__check_ptr(indices, fn, "indices"));
    HS_TRY(hs__check_ptr(w, fn, "w"));
    HS_TRY(hs__check_ptr(count, fn, "count"));
    HS_TRY(hs__surface_check_coord(s, face, a, b, fn, "coordinate", 0));
    int n;
    hs__limit_face_points(s->lim, face, &n);
    HS_TRY(hs__check_count(capacity, (size_t)n, fn, "capacity"));
    hs__clamp_ab(&a, &b);
    /* the adapter writes up to max_cv entries only when given that much */
    hs__limit_stencil(s->lim, face, a, b, indices, w, wa, wb);
    *count = (size_t)n;
    hs__clear_error();
    return HS_OK;
}

void hs__surface_eval1(const hs_surface *s, const double *P, int face, double a, double b,
                       double pos[3], double d_da[3], double d_db[3]) {
    int32_t idx[HS__LIMIT_MAX_CV];
    double w[HS__LIMIT_MAX_CV], wa[HS__LIMIT_MAX_CV], wb[HS__LIMIT_MAX_CV];
    int deriv = d_da || d_db;
    int n = hs__limit_stencil(s->lim, face, a, b, idx, w, deriv ? wa : NULL, deriv ? wb : NULL);
    double p0 = 0, p1 = 0, p2 = 0, a0 = 0, a1 = 0, a2 = 0, b0 = 0, b1 = 0, b2 = 0;
    if (deriv) {
        for (int i = 0; i < n; i++) {
            const double *q = P + 3 * (size_t)idx[i];
            p0 += w[i] * q[0]; p1 += w[i] * q[1]; p2 += w[i] * q[2];
            a0 += wa[i] * q[0]; a1 += wa[i] * q[1]; a2 += wa[i] * q[2];
            b0 += wb[i] * q[0]; b1 += wb[i] * q[1]; b2 += wb[i] * q[2];
        }
    } else {
        for (int i = 0; i < n; i++) {
            const double *q = P + 3 * (size_t)idx[i];
            p0 += w[i] * q[0]; p1 += w[i] * q[1]; p2 += w[i] * q[2];
        }
    }
    if (pos) { pos[0] = p0; pos[1] = p1; pos[2] = p2; }
    if (d_da) { d_da[0] = a0; d_da[1] = a1; d_da[2] = a2; }
    if (d_db) { d_db[0] = b0; d_db[1] = b1; d_db[2] = b2; }
}

void hs__surface_eval2(const hs_surface *s, const double *P, int face, double a, double b,
                       double pos[3], double Sa[3], double Sb[3], double Saa[3], double Sab[3],
                       double Sbb[3]) {
    int32_t idx[HS__LIMIT_MAX_CV];
    double w[6][HS__LIMIT_MAX_CV];
    int n = hs__limit_stencil2(s->lim, face, a, b, idx, w[0], w[1], w[2], w[3], w[4], w[5]);
    double *out[6] = {pos, Sa, Sb, Saa, Sab, Sbb};
    for (int k = 0; k < 6; k++) {
        double x = 0, y = 0, z = 0;
        for (int i = 0; i < n; i++) {
            const double *q = P + 3 * (size_t)idx[i];
            x += w[k][i] * q[0]; y += w[k][i] * q[1]; z += w[k][i] * q[2];
        }
        out[k][0] = x; out[k][1] = y; out[k][2] = z;
    }
}

hs_status hs_surface_evaluate(const hs_surface *s, const double *P, size_t control_count, size_t n,
                              const int32_t *faces, const double *ab, double *positions,
                              double *d_da, double *d_db) {
    static const char fn[] = "hs_surface_evaluate";
    HS_TRY(hs__surface_check(s, fn));
    HS_TRY(hs__check_points(s, P, control_count, fn));
    if (n == 0) { hs__clear_error(); return HS_OK; }
    HS_TRY(hs__check_ptr(faces, fn, "faces"));
    HS_TRY(hs__check_ptr(ab, fn, "ab"));
    HS_TRY(hs__check_ptr(positions, fn, "positions"));
    for (size_t i = 0; i < n; i++)
        HS_TRY(hs__surface_check_coord(s, faces[i], ab[2 * i], ab[2 * i + 1], fn, "coordinates", i));
    for (size_t i = 0; i < n; i++) {
        double a = ab[2 * i], b = ab[2 * i + 1];
        hs__clamp_ab(&a, &b);
        hs__surface_eval1(s, P, faces[i], a, b, positions + 3 * i, d_da ? d_da + 3 * i : NULL,
                          d_db ? d_db + 3 * i : NULL);
    }
    hs__clear_error();
    return HS_OK;
}

/* ---- cached stencils ---------------------------------------------------- */

size_t hs__surface_stencil_count(const hs_surface *s, size_t n, const int32_t *faces) {
    size_t total = 0;
    for (size_t i = 0; i < n; i++) {
        int c;
        hs__limit_face_points(s->lim, faces[i], &c);
        total += (size_t)c;
    }
    return total;
}

hs_status hs__surface_stencil_batch(const hs_surface *s, size_t n, const int32_t *faces,
                                    const double *ab, size_t capacity, int32_t *offsets,
                                    int32_t *idx, double *w, double *wa, double *wb) {
    static const char fn[] = "hs__surface_stencil_batch";
    HS_TRY(hs__surface_check(s, fn));
    HS_TRY(hs__check_ptr(offsets, fn, "offsets"));
    if (n == 0) { offsets[0] = 0; return HS_OK; }
    HS_TRY(hs__check_ptr(faces, fn, "faces"));
    HS_TRY(hs__check_ptr(ab, fn, "ab"));
    HS_TRY(hs__check_ptr(idx, fn, "idx"));
    HS_TRY(hs__check_ptr(w, fn, "w"));
    for (size_t i = 0; i < n; i++)
        HS_TRY(hs__surface_check_coord(s, faces[i], ab[2 * i], ab[2 * i + 1], fn, "coordinates", i));
    size_t need = hs__surface_stencil_count(s, n, faces);
    HS_TRY(hs__check_count(capacity, need, fn, "capacity"));
    if (need > INT32_MAX)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: %zu stencil entries exceed int32 offsets", fn, need);
    int deriv = wa || wb;
    double ta[HS__LIMIT_MAX_CV], tb[HS__LIMIT_MAX_CV];
    size_t o = 0;
    for (size_t i = 0; i < n; i++) {
        double a = ab[2 * i], b = ab[2 * i + 1];
        hs__clamp_ab(&a, &b);
        offsets[i] = (int32_t)o;
        int c;
        hs__limit_face_points(s->lim, faces[i], &c);
        if (deriv) {
            hs__limit_stencil(s->lim, faces[i], a, b, idx + o, w + o, ta, tb);
            if (wa) memcpy(wa + o, ta, (size_t)c * sizeof *wa);
            if (wb) memcpy(wb + o, tb, (size_t)c * sizeof *wb);
        } else {
            hs__limit_stencil(s->lim, faces[i], a, b, idx + o, w + o, NULL, NULL);
        }
        o += (size_t)c;
    }
    offsets[n] = (int32_t)o;
    return HS_OK;
}

void hs__stencil_apply(size_t n, const int32_t *restrict offsets, const int32_t *restrict idx,
                       const double *restrict w, const double *restrict wa,
                       const double *restrict wb, const double *restrict P, double *restrict out,
                       double *restrict out_da, double *restrict out_db) {
    int da = wa && out_da, db = wb && out_db;
    for (size_t i = 0; i < n; i++) {
        const int32_t j0 = offsets[i], j1 = offsets[i + 1];
        double x = 0, y = 0, z = 0;
        if (!da && !db) {
            for (int32_t j = j0; j < j1; j++) {
                const double *q = P + 3 * (size_t)idx[j];
                x += w[j] * q[0]; y += w[j] * q[1]; z += w[j] * q[2];
            }
        } else {
            double ax = 0, ay = 0, az = 0, bx = 0, by = 0, bz = 0;
            for (int32_t j = j0; j < j1; j++) {
                const double *q = P + 3 * (size_t)idx[j];
                x += w[j] * q[0]; y += w[j] * q[1]; z += w[j] * q[2];
                if (da) { ax += wa[j] * q[0]; ay += wa[j] * q[1]; az += wa[j] * q[2]; }
                if (db) { bx += wb[j] * q[0]; by += wb[j] * q[1]; bz += wb[j] * q[2]; }
            }
            if (da) { out_da[3 * i] = ax; out_da[3 * i + 1] = ay; out_da[3 * i + 2] = az; }
            if (db) { out_db[3 * i] = bx; out_db[3 * i + 1] = by; out_db[3 * i + 2] = bz; }
        }
        out[3 * i] = x; out[3 * i + 1] = y; out[3 * i + 2] = z;
    }
}

/* ---- walking -------------------------------------------------------------- */

/* Map the point at (a, b) on edge k of a face to the neighbour's coordinates
 * on its twin edge kk. */
static void hs__edge_to_twin(int k, double a, double b, int kk, double *na, double *nb) {
    double t = k == 0 ? a : k == 1 ? b : 1 - b; /* fraction along edge k */
    if (t < 0) t = 0;
    if (t > 1) t = 1;
    double u = 1 - t; /* fraction along the twin */
    if (kk == 0) { *na = u; *nb = 0; }
    else if (kk == 1) { *na = 1 - u; *nb = u; }
    else { *na = 0; *nb = 1 - u; }
}

/* Solve the 2x2 least-squares J' r' = d (J' = [Sa Sb] as two 3-vectors).
 * Returns 0 if the frame is degenerate. */
static int hs__lsq2(const double Sa[3], const double Sb[3], const double d[3], double r[2]) {
    double g11 = hs__v3_dot(Sa, Sa), g12 = hs__v3_dot(Sa, Sb), g22 = hs__v3_dot(Sb, Sb);
    double h1 = hs__v3_dot(Sa, d), h2 = hs__v3_dot(Sb, d);
    double det = g11 * g22 - g12 * g12;
    if (!(det > 1e-14 * g11 * g22) || !isfinite(det)) return 0;
    r[0] = (g22 * h1 - g12 * h2) / det;
    r[1] = (g11 * h2 - g12 * h1) / det;
    return isfinite(r[0]) && isfinite(r[1]);
}

int hs__surface_walk1(const hs_surface *s, const double *P, int32_t *face, double ab[2],
                      const double step[2], double step_out[2]) {
    int f = *face;
    double a = ab[0], b = ab[1];
    hs__clamp_ab(&a, &b);
    double da = step[0], db = step[1];
    double rem = 1; /* fraction of the step still to walk */
    int crossings = 0, cut = 0, entered = -1; /* edge of f we entered through */
    for (;;) {
        if (da == 0 && db == 0) break;
        /* a step that would leave at once through the edge it came in by runs
         * (numerically) along that edge: slide along the edge instead of
         * bouncing between the two faces */
        if (entered == 0 && b <= 0 && db < 0) db = 0;
        else if (entered == 2 && a <= 0 && da < 0) da = 0;
        else if (entered == 1 && a + b >= 1 && da + db > 0) {
            double t1 = 0.5 * (da - db);
            da = t1;
            db = -t1;
        }
        if (da == 0 && db == 0) break;
        /* largest t in [0, 1] keeping (a + t da, b + t db) in the triangle */
        double t = 1;
        int edge = -1;
        if (db < 0 && b + db < 0) {
            double te = -b / db;
            if (te < t) { t = te; edge = 0; }
        }
        if (da + db > 0 && a + b + da + db > 1) {
            double te = (1 - a - b) / (da + db);
            if (te < t) { t = te; edge = 1; }
        }
        if (da < 0 && a + da < 0) {
            double te = -a / da;
            if (te < t) { t = te; edge = 2; }
        }
        if (t < 0) t = 0;
        if (edge < 0) {
            a += da;
            b += db;
            hs__clamp_ab(&a, &b);
            break;
        }
        /* move to the crossing point, exactly onto edge `edge` */
        a += t * da;
        b += t * db;
        if (edge == 0) b = 0;
        else if (edge == 1) { double sum = a + b; if (sum > 0) { a /= sum; b /= sum; } else { a = 1; b = 0; } }
        else a = 0;
        hs__clamp_ab(&a, &b);
        double ra = (1 - t) * da, rb = (1 - t) * db;
        int g = s->topo->adj[3 * f + edge];
        if (g < 0 || crossings >= HS__WALK_MAX_CROSSINGS) { cut = 1; break; }
        int gk = s->topo->adj_edge[3 * f + edge];
        double na, nb;
        hs__edge_to_twin(edge, a, b, gk, &na, &nb);
        /* keep the 3D direction of the rest of the step */
        double Sa[3], Sb[3], Ta[3], Tb[3], d3[3], r[2];
        hs__surface_eval1(s, P, f, a, b, NULL, Sa, Sb);
        hs__surface_eval1(s, P, g, na, nb, NULL, Ta, Tb);
        for (int i = 0; i < 3; i++) d3[i] = Sa[i] * ra + Sb[i] * rb;
        if (!hs__lsq2(Ta, Tb, d3, r)) { cut = 1; break; }
        f = g;
        a = na;
        b = nb;
        da = r[0];
        db = r[1];
        rem *= 1 - t;
        entered = gk;
        crossings++;
    }
    *face = f;
    ab[0] = a;
    ab[1] = b;
    if (step_out) {
        if (rem > 0 && isfinite(da / rem) && isfinite(db / rem)) {
            step_out[0] = da / rem;
            step_out[1] = db / rem;
        } else {
            step_out[0] = step[0];
            step_out[1] = step[1];
        }
    }
    return cut ? -1 : crossings;
}

hs_status hs_surface_walk(const hs_surface *s, const double *P, size_t control_count, size_t n,
                          int32_t *faces, double *ab, const double *steps) {
    static const char fn[] = "hs_surface_walk";
    HS_TRY(hs__surface_check(s, fn));
    HS_TRY(hs__check_points(s, P, control_count, fn));
    if (n == 0) { hs__clear_error(); return HS_OK; }
    HS_TRY(hs__check_ptr(faces, fn, "faces"));
    HS_TRY(hs__check_ptr(ab, fn, "ab"));
    HS_TRY(hs__check_ptr(steps, fn, "steps"));
    for (size_t i = 0; i < n; i++)
        HS_TRY(hs__surface_check_coord(s, faces[i], ab[2 * i], ab[2 * i + 1], fn, "coordinates", i));
    HS_TRY(hs__check_finite(steps, 2 * n, fn, "steps"));
    for (size_t i = 0; i < n; i++) hs__surface_walk1(s, P, faces + i, ab + 2 * i, steps + 2 * i, NULL);
    hs__clear_error();
    return HS_OK;
}

/* ---- sampling ------------------------------------------------------------- */

/* Parameters of sub-triangle centroid j (0 <= j < d*d) of a face split d x d:
 * first the d(d+1)/2 upright sub-triangles row by row, then the d(d-1)/2
 * inverted ones. */
static void hs__sample_ab(int d, int j, double *a, double *b) {
    int up = d * (d + 1) / 2;
    double off = 1.0 / 3.0;
    int rows = d;
    if (j >= up) {
        j -= up;
        off = 2.0 / 3.0;
        rows = d - 1;
    }
    int bi = 0;
    while (j >= rows - bi) { j -= rows - bi; bi++; }
    *a = (j + off) / d;
    *b = (bi + off) / d;
}

void hs__unit_normal(const hs_surface *s, const double *P, int f, const double Sa[3],
                     const double Sb[3], double n[3]) {
    hs__v3_cross(Sa, Sb, n);
    double len = hs__v3_norm(n);
    if (!(len > 0) || !isfinite(len)) { /* degenerate: the control triangle's normal */
        const int32_t *t = s->topo->faces + 3 * (size_t)f;
        double e1[3], e2[3];
        hs__v3_sub(P + 3 * (size_t)t[1], P + 3 * (size_t)t[0], e1);
        hs__v3_sub(P + 3 * (size_t)t[2], P + 3 * (size_t)t[0], e2);
        hs__v3_cross(e1, e2, n);
        len = hs__v3_norm(n);
        if (!(len > 0) || !isfinite(len)) { n[0] = 0; n[1] = 0; n[2] = 1; return; }
    }
    n[0] /= len; n[1] /= len; n[2] /= len;
}

hs_status hs_surface_sample(const hs_surface *s, const double *P, size_t control_count,
                            int density, size_t capacity, int32_t *faces, double *ab,
                            double *positions, double *normals, size_t *count) {
    static const char fn[] = "hs_surface_sample";
    HS_TRY(hs__surface_check(s, fn));
    HS_TRY(hs__check_points(s, P, control_count, fn));
    HS_TRY(hs__check_ptr(count, fn, "count"));
    if (density < 1 || density > 1024)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: density %d is outside [1, 1024]", fn, density);
    size_t per = (size_t)density * (size_t)density;
    if (hs__mul_overflows(per, (size_t)s->nf) || hs__mul_overflows(per * (size_t)s->nf, 3 * sizeof(double)))
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: density %d gives too many samples", fn, density);
    size_t total = per * (size_t)s->nf;
    if (capacity < total) {
        *count = total;
        return hs__error(HS_ERR_BUFFER_TOO_SMALL,
                         "%s: capacity %zu is smaller than the %zu samples (%d faces x %d^2)", fn,
                         capacity, total, s->nf, density);
    }
    HS_TRY(hs__check_ptr(faces, fn, "faces"));
    HS_TRY(hs__check_ptr(ab, fn, "ab"));
    HS_TRY(hs__check_ptr(positions, fn, "positions"));
    HS_TRY(hs__check_finite(P, 3 * (size_t)s->nv, fn, "control_points"));
    size_t o = 0;
    for (int f = 0; f < s->nf; f++) {
        for (int j = 0; j < (int)per; j++, o++) {
            double a, b, Sa[3], Sb[3];
            hs__sample_ab(density, j, &a, &b);
            faces[o] = f;
            ab[2 * o] = a;
            ab[2 * o + 1] = b;
            if (normals) {
                hs__surface_eval1(s, P, f, a, b, positions + 3 * o, Sa, Sb);
                hs__unit_normal(s, P, f, Sa, Sb, normals + 3 * o);
            } else {
                hs__surface_eval1(s, P, f, a, b, positions + 3 * o, NULL, NULL);
            }
        }
    }
    *count = total;
    hs__clear_error();
    return HS_OK;
}
