/*
 * iso_surface.h — marching tetrahedra (Kuhn 6-tetrahedra split of each grid
 * cube, conforming across cubes) of the zero level set of sampled values.
 * The result is a consistently oriented 2-manifold (normals point towards
 * positive values); where the surface meets the grid's border it is open.
 */
#ifndef HS_ISO_SURFACE_H
#define HS_ISO_SURFACE_H

#include "internal.h"

#ifdef __cplusplus
extern "C" {
#endif

/* values[(i*ny + j)*nz + k] at lo + h*(i, j, k); a value >= 0 counts as
 * outside. On success *verts (3 * *nv) and *faces (3 * *nf) are allocated
 * (free with free()). */
hs_status hs__iso_extract(int nx, int ny, int nz, const double lo[3], double h,
                          const double *values, double **verts, int *nv, int32_t **faces, int *nf);

#ifdef __cplusplus
}
#endif
#endif
