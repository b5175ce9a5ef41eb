/*
 * closest.h — closest points on a limit surface: a k-d tree over a dense
 * sample (closest.cpp, nanoflann, behind a C interface) and the Gauss-Newton
 * projection onto the true limit surface by walking (closest.c).
 */
#ifndef HS_CLOSEST_H
#define HS_CLOSEST_H

#include "surface.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- k-d tree over 3D points (closest.cpp) ------------------------------ */

typedef struct hs__kdtree hs__kdtree;

/* Build over n points (3n doubles, copied), 1 <= n < 2^32. */
hs_status hs__kdtree_create(const double *points, size_t n, hs__kdtree **out);
void hs__kdtree_destroy(hs__kdtree *t);
/* Index of the point nearest q, and its squared distance (dist2 may be
 * NULL). Thread-safe on a const tree. q must be finite. */
size_t hs__kdtree_nearest(const hs__kdtree *t, const double q[3], double *dist2);

/* ---- the public index --------------------------------------------------- */

#define HS__CLOSEST_MAGIC 0x48534350u /* "HSCP" */
/* Gauss-Newton iterations of hs_closest_query's refinement. */
#define HS__CLOSEST_ITERS 10

struct hs_closest {
    uint32_t magic;
    const hs_surface *surface; /* not owned: must outlive the index */
    double *P;                 /* copy of the control points, 3*nv */
    size_t ns;                 /* samples, in Morton order of their positions */
    int32_t *faces;            /* ns */
    double *ab;                /* 2*ns */
    double *pos;               /* 3*ns */
    hs__kdtree *tree;
};

/* Move (face, ab) towards the closest point of the limit surface (control
 * points P) to x, by at most `iters` Newton steps on |x - S(u)|^2 (the
 * Gauss-Newton step where the Hessian is not positive definite), each taken
 * by walking and accepted only if it reduces the distance (halved up to 5
 * times otherwise): the result is never farther than the start.
 * pos (may be NULL) receives S(u). Returns the distance |x - S(u)|.
 * No validation (x finite, coordinate valid); thread-safe. */
double hs__closest_refine(const hs_surface *s, const double *P, const double x[3], int32_t *face,
                          double ab[2], int iters, double pos[3]);

#ifdef __cplusplus
}
#endif
#endif
