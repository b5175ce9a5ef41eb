/*
 * surface.h — the hs_surface handle (Loop limit surface of one topology) and
 * the internal interface the learner and fitter use in their hot loops:
 * unchecked single-point evaluation and walking, batched stencils in a flat
 * (CSR) layout, and the application of cached stencils to control points.
 *
 * Surface coordinate (face, a, b): OpenSubdiv's triangle parameterization,
 * (0,0) = corner 0, (1,0) = corner 1, (0,1) = corner 2. Edge k of a face
 * runs from corner k to corner (k+1)%3; a point at fraction t along edge k is
 * at 1 - t along the neighbour's twin edge.
 *
 * Everything here is thread-safe on a const hs_surface.
 */
#ifndef HS_SURFACE_H
#define HS_SURFACE_H

#include "internal.h"
#include "topology.h"

#ifdef __cplusplus
extern "C" {
#endif

#define HS__SURFACE_MAGIC 0x48535346u /* "HSSF" */
/* Tolerance on coordinates given by callers: a, b >= -tol, a + b <= 1 + tol. */
#define HS__AB_TOL 1e-9
/* Most edge crossings one walk step may make before it stops. */
#define HS__WALK_MAX_CROSSINGS 256

struct hs_surface {
    uint32_t magic;
    int nv, nf;
    int max_cv;
    hs__topology *topo;
    hs__limit *lim;
};

/* Build a surface straight from a topology (nf triangles over nv vertices,
 * 3*nf indices). hs_surface_create(model) is this on the model's topology. */
hs_status hs__surface_create_raw(int nv, int nf, const int32_t *faces, hs_surface **out);

/* Check a live surface handle (non-NULL, magic) for function fn. */
hs_status hs__surface_check(const hs_surface *s, const char *fn);
/* Check (face, a, b) for function fn; `what` names the argument, i the item. */
hs_status hs__surface_check_coord(const hs_surface *s, int32_t face, double a, double b,
                                  const char *fn, const char *what, size_t i);

/* ---- unchecked single-point operations (caller validated everything) ---- */

/* Limit point and (optionally, NULL to skip) derivatives at (face, a, b) for
 * control points P (3*nv). */
void hs__surface_eval1(const hs_surface *s, const double *P, int face, double a, double b,
                       double pos[3], double d_da[3], double d_db[3]);

/* Limit point, first and second derivatives (Saa, Sab, Sbb) at (face, a,
 * b); every output non-NULL. */
void hs__surface_eval2(const hs_surface *s, const double *P, int face, double a, double b,
                       double pos[3], double Sa[3], double Sb[3], double Saa[3], double Sab[3],
                       double Sbb[3]);

/* Walk one coordinate by step (in the start face's parameters), on the
 * surface of control points P. *face and ab[2] are updated in place and are
 * always a valid coordinate afterwards. Within a face the path is straight
 * in (a, b); at an edge the rest of the step is re-expressed in the
 * neighbour's parameters so that its 3D direction dS = Sa da + Sb db is kept
 * (least squares in the neighbour's [Sa' Sb'] at the crossing point).
 * step_out (may be NULL) receives the given step transported to the end
 * face (what the walk would continue with): walking (u, s/2), then
 * (u', step_out), is the same as walking (u, s). Returns the number of
 * edges crossed, or -1 if the step was cut short (a boundary edge,
 * HS__WALK_MAX_CROSSINGS, or a degenerate tangent frame). */
int hs__surface_walk1(const hs_surface *s, const double *P, int32_t *face, double ab[2],
                      const double step[2], double step_out[2]);

/* Unit normal from the derivatives at a point of face f (Sa x Sb, outward
 * for counter-clockwise faces); where Sa x Sb vanishes, the control
 * triangle's normal, and (0, 0, 1) if that vanishes too. */
void hs__unit_normal(const hs_surface *s, const double *P, int f, const double Sa[3],
                     const double Sb[3], double n[3]);

/* ---- cached stencils (for the learner's hot loop) ---------------------- */

/* Stencils of n coordinates in CSR layout: point i uses entries
 * offsets[i] .. offsets[i+1]-1 of idx / w / wa / wb. offsets holds n+1
 * entries; idx, w (and wa, wb unless NULL) hold `capacity` entries;
 * n * hs_surface_max_stencil_size(s) is always enough, and
 * hs__surface_stencil_count gives the exact total. Coordinates are
 * validated (face range, a, b as in the public API). */
hs_status hs__surface_stencil_batch(const hs_surface *s, size_t n, const int32_t *faces,
                                    const double *ab, size_t capacity, int32_t *offsets,
                                    int32_t *idx, double *w, double *wa, double *wb);
/* Total number of stencil entries the n coordinates need (faces validated
 * by the caller): sum of the per-face control-point counts. */
size_t hs__surface_stencil_count(const hs_surface *s, size_t n, const int32_t *faces);

/* Apply cached stencils: for each point i, out[3i..3i+2] = sum_j
 * w[j] P[3 idx[j] ..], and likewise out_da with wa, out_db with wb (either
 * pair may be NULL to skip). No validation: the learner's hot loop. */
void hs__stencil_apply(size_t n, const int32_t *offsets, const int32_t *idx, const double *w,
                       const double *wa, const double *wb, const double *P, double *out,
                       double *out_da, double *out_db);

#ifdef __cplusplus
}
#endif
#endif
