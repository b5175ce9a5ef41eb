/*
 * topology.c — edge adjacency and manifold checks for triangle meshes.
 *
 * Half-edges are sorted by their undirected key (min, max vertex) so that
 * twins become neighbours in the sorted order; then each vertex's faces are
 * walked as a fan to reject bow-ties.
 */
#include "topology.h"

#include <stdlib.h>
#include <string.h>

typedef struct {
    int32_t lo, hi;
    int32_t he; /* 3*face + edge */
} hs__halfedge;

static int hs__he_cmp(const void *pa, const void *pb) {
    const hs__halfedge *a = pa, *b = pb;
    if (a->lo != b->lo) return a->lo < b->lo ? -1 : 1;
    if (a->hi != b->hi) return a->hi < b->hi ? -1 : 1;
    return (a->he > b->he) - (a->he < b->he);
}

void hs__topology_destroy(hs__topology *t) {
    if (!t) return;
    free(t->faces);
    free(t->adj);
    free(t->adj_edge);
    free(t->valence);
    free(t->boundary);
    free(t);
}

/* Walk the fan of faces around corner c of face f (vertex v), first across
 * the edge entering v, then (if a boundary stops it) the other way. Returns
 * the number of distinct faces reached, at most limit+1. */
static int hs__fan_size(const hs__topology *t, int f0, int c0, int limit) {
    int n = 1;
    /* direction 1: cross edge (c+2)%3 (prev -> v). */
    int f = f0, c = c0;
    for (;;) {
        int e = (c + 2) % 3;
        int g = t->adj[3 * f + e];
        if (g < 0) break;
        int ge = t->adj_edge[3 * f + e]; /* twin runs v -> prev, so v is corner ge */
        f = g;
        c = ge;
        if (f == f0) return n; /* closed fan */
        if (++n > limit) return n;
    }
    /* open fan: direction 2, cross edge c (v -> next). */
    f = f0;
    c = c0;
    for (;;) {
        int g = t->adj[3 * f + c];
        if (g < 0) break;
        int ge = t->adj_edge[3 * f + c]; /* twin runs next -> v: v is corner ge+1 */
        f = g;
        c = (ge + 1) % 3;
        if (f == f0) return n;
        if (++n > limit) return n;
    }
    return n;
}

hs_status hs__topology_create(int nv, int nf, const int32_t *faces, const char *fn,
                              hs__topology **out) {
    HS_TRY(hs__check_ptr(faces, fn, "faces"));
    HS_TRY(hs__check_ptr(out, fn, "out"));
    if (nv < 3 || nv > (1 << 28))
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: number of vertices %d is outside [3, 2^28]", fn, nv);
    if (nf < 1 || nf > (1 << 28))
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: number of faces %d is outside [1, 2^28]", fn, nf);
    for (int f = 0; f < nf; f++) {
        for (int k = 0; k < 3; k++) {
            int32_t v = faces[3 * f + k];
            if (v < 0 || v >= nv)
                return hs__error(HS_ERR_OUT_OF_RANGE,
                                 "%s: face %d corner %d has vertex index %d, outside [0, %d)", fn,
                                 f, k, (int)v, nv);
        }
        if (faces[3 * f] == faces[3 * f + 1] || faces[3 * f + 1] == faces[3 * f + 2] ||
            faces[3 * f] == faces[3 * f + 2])
            return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: face %d repeats a vertex (%d %d %d)",
                             fn, f, (int)faces[3 * f], (int)faces[3 * f + 1], (int)faces[3 * f + 2]);
    }

    size_t n3 = 3 * (size_t)nf;
    hs__topology *t = hs__calloc(1, sizeof *t, "topology");
    hs__halfedge *he = hs__alloc(n3, sizeof *he, "topology half-edges");
    int32_t *first = hs__alloc((size_t)nv, sizeof *first, "topology vertex corners");
    int32_t *nfaces = hs__calloc((size_t)nv, sizeof *nfaces, "topology vertex face counts");
    if (t) {
        t->nv = nv;
        t->nf = nf;
        t->faces = hs__alloc(n3, sizeof *t->faces, "topology faces");
        t->adj = hs__alloc(n3, sizeof *t->adj, "topology adjacency");
        t->adj_edge = hs__alloc(n3, sizeof *t->adj_edge, "topology adjacency");
        t->valence = hs__calloc((size_t)nv, sizeof *t->valence, "topology valences");
        t->boundary = hs__calloc((size_t)nv, sizeof *t->boundary, "topology boundary flags");
    }
    hs_status st = HS_OK;
    if (!t || !he || !first || !nfaces || !t->faces || !t->adj || !t->adj_edge || !t->valence ||
        !t->boundary) {
        st = HS_ERR_NO_MEMORY; /* message already recorded */
        goto done;
    }
    memcpy(t->faces, faces, n3 * sizeof *faces);
    for (int v = 0; v < nv; v++) first[v] = -1;
    for (size_t i = 0; i < n3; i++) {
        int32_t a = faces[i], b = faces[i - i % 3 + (i % 3 + 1) % 3];
        he[i].lo = a < b ? a : b;
        he[i].hi = a < b ? b : a;
        he[i].he = (int32_t)i;
        t->adj[i] = -1;
        t->adj_edge[i] = -1;
        nfaces[a]++;
        if (first[a] < 0) first[a] = (int32_t)i;
    }
    qsort(he, n3, sizeof *he, hs__he_cmp);
    for (size_t i = 0; i < n3;) {
        size_t j = i + 1;
        while (j < n3 && he[j].lo == he[i].lo && he[j].hi == he[i].hi) j++;
        int fa = he[i].he / 3, ka = he[i].he % 3;
        if (j - i > 2) {
            st = hs__error(HS_ERR_UNSUPPORTED,
                           "%s: edge (%d, %d) is shared by %zu faces (faces %d, %d, %d, ...): the "
                           "mesh is not a manifold",
                           fn, (int)he[i].lo, (int)he[i].hi, j - i, fa, he[i + 1].he / 3,
                           he[i + 2].he / 3);
            goto done;
        }
        t->valence[he[i].lo]++;
        t->valence[he[i].hi]++;
        if (j - i == 2) {
            int fb = he[i + 1].he / 3, kb = he[i + 1].he % 3;
            if (faces[3 * fa + ka] == faces[3 * fb + kb]) {
                st = hs__error(HS_ERR_UNSUPPORTED,
                               "%s: faces %d and %d use edge (%d, %d) in the same direction: "
                               "orientations are inconsistent",
                               fn, fa, fb, (int)faces[3 * fa + ka],
                               (int)faces[3 * fa + (ka + 1) % 3]);
                goto done;
            }
            t->adj[3 * fa + ka] = fb;
            t->adj_edge[3 * fa + ka] = (int8_t)kb;
            t->adj[3 * fb + kb] = fa;
            t->adj_edge[3 * fb + kb] = (int8_t)ka;
        } else {
            t->boundary[he[i].lo] = 1;
            t->boundary[he[i].hi] = 1;
            t->num_boundary_edges++;
        }
        i = j;
    }
    for (int v = 0; v < nv; v++) {
        if (first[v] < 0) {
            st = hs__error(HS_ERR_UNSUPPORTED, "%s: vertex %d is used by no face", fn, v);
            goto done;
        }
        int fan = hs__fan_size(t, first[v] / 3, first[v] % 3, nfaces[v]);
        if (fan != nfaces[v]) {
            st = hs__error(HS_ERR_UNSUPPORTED,
                           "%s: the %d faces at vertex %d do not form one fan (the fan of face "
                           "%d has %d): non-manifold vertex",
                           fn, (int)nfaces[v], v, first[v] / 3, fan);
            goto done;
        }
    }
done:
    free(he);
    free(first);
    free(nfaces);
    if (st != HS_OK) {
        hs__topology_destroy(t);
        return st;
    }
    *out = t;
    return HS_OK;
}
