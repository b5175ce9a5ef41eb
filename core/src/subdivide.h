/*
 * subdivide.h — uniform Loop subdivision of a triangle control mesh to a
 * level L, then the vertices pushed to their Loop limit positions, as a
 * reusable linear operator: the refinement is built once from the topology
 * (hs__subdiv_create) and applied to any per-vertex attribute (positions,
 * skinning weights, shape-basis vectors: hs__subdiv_apply), since every rule
 * is a fixed linear combination of control values.
 *
 * Rules (the ones OpenSubdiv's Sdc uses for SCHEME_LOOP with
 * VTX_BOUNDARY_EDGE_ONLY, so the result lies on the same limit surface as
 * hs_surface):
 *   edge point, interior edge (a, b) with opposite vertices c, d:
 *       3/8 (a + b) + 1/8 (c + d);   boundary edge: (a + b) / 2
 *   vertex point, interior of valence n: (1 - n beta) v + beta sum(nbrs),
 *       beta = (5/8 - (3/8 + 1/4 cos(2 pi / n))^2) / n;
 *       boundary vertex: 3/4 v + 1/8 (b0 + b1) (its two boundary neighbours)
 *   limit mask, interior: (1 - n chi) v + chi sum(nbrs), chi = 1 / (n + 3 / (8 beta));
 *       boundary: (b0 + 4 v + b1) / 6
 * Refined faces keep the orientation of their parent: face f of level l
 * (v0, v1, v2) with edge points e01, e12, e20 gives, at indices 4f..4f+3,
 * (v0, e01, e20), (e01, v1, e12), (e20, e12, v2), (e01, e12, e20).
 * Vertices of level l keep their indices at level l+1; edge points follow.
 *
 * Each refined vertex also knows where it lies on the base mesh: a base face
 * and (a, b) in that face's parameter domain (hs_surface's convention: (0,0)
 * its first corner, (1,0) its second, (0,1) its third), so the limit position
 * of a refined vertex is hs_surface_evaluate at that coordinate.
 */
#ifndef HS_SUBDIVIDE_H
#define HS_SUBDIVIDE_H

#include "internal.h"

#ifdef __cplusplus
extern "C" {
#endif

#define HS__SUBDIV_MAX_LEVEL 6

typedef struct hs__subdiv hs__subdiv;

/* Build the refinement of a triangle mesh (nv vertices, nf faces, 3*nf
 * indices) to `levels` (0..HS__SUBDIV_MAX_LEVEL; 0 = only the limit mask).
 * The mesh must be manifold (at most two faces per edge, each boundary vertex
 * on exactly two boundary edges); indices are checked. Errors:
 * HS_ERR_INVALID_ARGUMENT, HS_ERR_OUT_OF_RANGE, HS_ERR_UNSUPPORTED (a
 * non-manifold edge or vertex), HS_ERR_NO_MEMORY (sizes are checked). */
hs_status hs__subdiv_create(int nv, int nf, const int32_t *faces, int levels, hs__subdiv **out);
void hs__subdiv_destroy(hs__subdiv *sd);

/* Sizes and topology of the refined mesh (valid while sd lives). */
int hs__subdiv_num_vertices(const hs__subdiv *sd);
int hs__subdiv_num_faces(const hs__subdiv *sd);
int hs__subdiv_num_edges(const hs__subdiv *sd); /* of the refined mesh */
const int32_t *hs__subdiv_faces(const hs__subdiv *sd);
/* Base face (n entries) and (a, b) (2n) of each refined vertex. */
const int32_t *hs__subdiv_vertex_face(const hs__subdiv *sd);
const double *hs__subdiv_vertex_ab(const hs__subdiv *sd);

/* Refine an attribute of `dim` doubles per control vertex: in holds
 * dim*nv (base), out receives dim * num_vertices. limit = 1 pushes the
 * result to the limit (the limit mask at the last level), 0 leaves the
 * level-L subdivision values. Thread-safe on a const sd. Errors:
 * HS_ERR_INVALID_ARGUMENT (dim < 1, NULL), HS_ERR_NO_MEMORY. */
hs_status hs__subdiv_apply(const hs__subdiv *sd, int dim, const double *in, int limit, double *out);

/* Area-weighted unit vertex normals (3 per vertex) of a triangle mesh with
 * counter-clockwise faces (outward normals). A vertex whose faces have no
 * area gets (0, 0, 1). */
void hs__vertex_normals(int nv, const double *P, int nf, const int32_t *faces, double *normals);

/* Reduce dense skin weights (nj per vertex, >= 0) to the `keep` largest
 * (keep <= 4; ties to the lower joint), renormalized to sum 1, into joints
 * (4 per vertex; unused slots joint 0) and weights (4 per vertex; unused
 * 0), slots in decreasing weight. A vertex with no positive weight gets
 * joint 0 with weight 1. */
void hs__weights_top4(int nv, int nj, const double *dense, int keep, int32_t *joints, double *weights);

#ifdef __cplusplus
}
#endif
#endif
