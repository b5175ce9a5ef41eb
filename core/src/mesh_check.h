/*
 * mesh_check.h — topology and geometry checks of triangle meshes: manifoldness,
 * boundary loops, orientation consistency, components, Euler characteristic,
 * self-intersections (spatial grid), and the generalized winding number.
 * Internal: used by the template builder, the tests and the CLI.
 */
#ifndef HS_MESH_CHECK_H
#define HS_MESH_CHECK_H

#include "internal.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hs__mesh_report {
    int non_manifold_edges;    /* edges used by more than two faces */
    int non_manifold_vertices; /* vertices whose faces form more than one fan */
    int boundary_edges;        /* edges used by exactly one face */
    int boundary_loops;        /* connected components of the boundary-edge graph */
    int inconsistent_edges;    /* two-face edges traversed in the same direction by both */
    int degenerate_faces;      /* faces with a repeated vertex index */
    int components;            /* face-connected components (through shared vertices) */
    int euler_characteristic;  /* V - E + F over referenced vertices */
} hs__mesh_report;

/* Topology of nf triangles over nv vertices. HS_ERR_INVALID_ARGUMENT on a NULL
 * pointer or negative count, HS_ERR_OUT_OF_RANGE on an index outside [0, nv),
 * HS_ERR_NO_MEMORY. */
hs_status hs__mesh_analyze(int nv, int nf, const int32_t *faces, hs__mesh_report *r);

/* Number of intersecting pairs of triangles that share no vertex (a uniform
 * spatial grid over the triangles' bounding boxes; coplanar overlaps are
 * detected too). Fills up to max_pairs pairs (2 face indices each) if pairs
 * is not NULL. */
hs_status hs__mesh_self_intersections(int nv, const double *v, int nf, const int32_t *faces,
                                      int max_pairs, int32_t *pairs, int *count);

/* Squared distance from p to the triangle abc. */
double hs__point_triangle_dist2(const double *p, const double *a, const double *b, const double *c);

/* Generalized winding number of the (possibly open) mesh around p: the sum of
 * the signed solid angles of the triangles over 4 pi. > 0.5 means inside for
 * an outward-oriented mesh. Indices are not checked (call analyze first). */
double hs__mesh_winding_number(int nv, const double *v, int nf, const int32_t *faces,
                               const double p[3]);

/* Signed volume enclosed by the faces (divergence theorem; for an open mesh
 * this is the volume of the cone from the origin). */
double hs__mesh_signed_volume(int nv, const double *v, int nf, const int32_t *faces);

#ifdef __cplusplus
}
#endif
#endif
