/*
 * topology.h — edge adjacency of a triangle mesh, vertex valences, boundary
 * flags, and the manifold checks every limit-surface topology must pass
 * before it reaches OpenSubdiv.
 */
#ifndef HS_TOPOLOGY_H
#define HS_TOPOLOGY_H

#include "internal.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Edge k of face f runs from corner k to corner (k+1)%3:
 * k = 0: v0->v1, 1: v1->v2, 2: v2->v0. */
typedef struct hs__topology {
    int nv, nf;
    int32_t *faces;    /* 3*nf, a copy */
    int32_t *adj;      /* 3*nf: neighbour face across edge (f,k), or -1 at a boundary */
    int8_t *adj_edge;  /* 3*nf: the neighbour's edge index (0..2), or -1 */
    int32_t *valence;  /* nv: number of edges at the vertex */
    uint8_t *boundary; /* nv: 1 if the vertex lies on a boundary edge */
    int num_boundary_edges;
} hs__topology;

/* Build and validate. Fails (HS_ERR_INVALID_ARGUMENT / HS_ERR_OUT_OF_RANGE /
 * HS_ERR_UNSUPPORTED, message naming fn, face, edge or vertex) on: counts
 * out of range, vertex index out of range, a face repeating a vertex, an edge
 * shared by more than two faces, two faces using an edge in the same
 * direction (inconsistent orientation), a vertex whose faces do not form one
 * fan (bow-tie), a vertex used by no face. */
hs_status hs__topology_create(int nv, int nf, const int32_t *faces, const char *fn,
                              hs__topology **out);
void hs__topology_destroy(hs__topology *t);

#ifdef __cplusplus
}
#endif
#endif
