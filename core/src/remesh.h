/*
 * remesh.h — isotropic remeshing of a triangle mesh lying on an implicit
 * surface (Botsch & Kobbelt 2004): split long edges, collapse short ones
 * (link condition, no normal flips), flip edges towards valence 6 (4 on the
 * boundary), tangential relaxation and projection back on the surface.
 * Boundary vertices stay on the plane y = y_plane and on the surface's
 * trace in it; the boundary is never collapsed across.
 */
#ifndef HS_REMESH_H
#define HS_REMESH_H

#include "internal.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hs__remesh_params {
    /* implicit value at p; value and gradient in g */
    double (*eval)(const void *ctx, const double p[3]);
    double (*eval_grad)(const void *ctx, const double p[3], double g[3]);
    /* target edge length at p */
    double (*target_len)(const void *ctx, const double p[3]);
    const void *ctx;
    double y_plane;   /* the boundary plane y = y_plane */
    int iterations;   /* split/collapse/flip/relax rounds (10-20) */
    double tolerance_scale; /* projection stops at |value| < 1e-4 * this (a length unit) */
} hs__remesh_params;

/* Remesh in place: *verts / *faces are malloc'ed arrays that are replaced by
 * newly allocated ones (the old ones are freed) on success. */
hs_status hs__remesh(const hs__remesh_params *prm, double **verts, int *nv, int32_t **faces, int *nf);

/* Project p on the surface (Newton steps along the gradient); if on_plane,
 * stay in the plane y = y_plane. */
void hs__remesh_project(const hs__remesh_params *prm, double p[3], bool on_plane);

#ifdef __cplusplus
}
#endif
#endif
