/*
 * subdivide.c — uniform Loop subdivision + limit mask as a linear operator
 * (see subdivide.h for the rules).
 */
#include "subdivide.h"

#include <stdlib.h>
#include <string.h>

typedef struct sd_level {
    int nv, nf, ne;
    int32_t *edges;  /* 4*ne: a, b, c, d (c, d: opposite vertices; d = -1 on a boundary) */
    double *self_w;  /* nv: weight of the vertex itself */
    double *nbr_w;   /* nv: weight of each neighbour (boundary vertices: boundary neighbours only) */
    uint8_t *bnd;    /* nv: on a boundary */
} sd_level;

struct hs__subdiv {
    int levels;
    sd_level lv[HS__SUBDIV_MAX_LEVEL]; /* the mesh of level l and its subdivision rules */
    sd_level lim;                      /* the final mesh and its limit masks */
    int nv, nf;                        /* final sizes */
    int32_t *faces;                    /* 3*nf final */
    int32_t *vface;                    /* nv */
    double *vab;                       /* 2*nv */
};

static void level_free(sd_level *l) {
    free(l->edges); free(l->self_w); free(l->nbr_w); free(l->bnd);
    memset(l, 0, sizeof *l);
}

/* Edges of a mesh: hash of (lo, hi) pairs. fe (3*nf) receives each face
 * edge's id. */
static hs_status build_edges(const char *fn, int nv, int nf, const int32_t *faces, sd_level *l, int32_t *fe,
                             int limit_rules) {
    size_t cap = 16;
    while (cap < (size_t)nf * 6) cap <<= 1;
    uint64_t *key = hs__alloc(cap, sizeof *key, "subdivision edge table");
    int32_t *id = hs__alloc(cap, sizeof *id, "subdivision edge table");
    l->edges = hs__alloc((size_t)nf * 3, 4 * sizeof(int32_t), "subdivision edges");
    l->self_w = hs__alloc((size_t)nv, sizeof(double), "subdivision weights");
    l->nbr_w = hs__alloc((size_t)nv, sizeof(double), "subdivision weights");
    l->bnd = hs__calloc((size_t)nv, 1, "subdivision boundary flags");
    int32_t *val = hs__calloc((size_t)nv, sizeof *val, "subdivision valences");
    int32_t *nbnd = hs__calloc((size_t)nv, sizeof *nbnd, "subdivision valences");
    hs_status st = HS_OK;
    if (!key || !id || !l->edges || !l->self_w || !l->nbr_w || !l->bnd || !val || !nbnd) {
        st = HS_ERR_NO_MEMORY;
        goto done;
    }
    memset(key, 0xff, cap * sizeof *key);
    l->nv = nv; l->nf = nf; l->ne = 0;
    for (int f = 0; f < nf; f++)
        for (int k = 0; k < 3; k++) {
            int32_t a = faces[3 * f + k], b = faces[3 * f + (k + 1) % 3], c = faces[3 * f + (k + 2) % 3];
            uint64_t lo = (uint64_t)(a < b ? a : b), hi = (uint64_t)(a < b ? b : a), kk = (lo << 32) | hi;
            size_t h = (size_t)((kk * 0x9E3779B97F4A7C15ull) >> 20) & (cap - 1);
            while (key[h] != UINT64_MAX && key[h] != kk) h = (h + 1) & (cap - 1);
            if (key[h] == UINT64_MAX) {
                key[h] = kk;
                id[h] = l->ne;
                int32_t *e = &l->edges[4 * l->ne];
                e[0] = a; e[1] = b; e[2] = c; e[3] = -1;
                fe[3 * f + k] = l->ne++;
            } else {
                int32_t *e = &l->edges[4 * id[h]];
                if (e[3] >= 0) {
                    st = hs__error(HS_ERR_UNSUPPORTED, "%s: edge (%d, %d) is shared by more than two faces (face %d)",
                                   fn, (int)a, (int)b, f);
                    goto done;
                }
                e[3] = c;
                fe[3 * f + k] = id[h];
            }
        }
    for (int e = 0; e < l->ne; e++) {
        const int32_t *E = &l->edges[4 * e];
        val[E[0]]++; val[E[1]]++;
        if (E[3] < 0) { nbnd[E[0]]++; nbnd[E[1]]++; }
    }
    for (int v = 0; v < nv; v++) {
        int n = val[v];
        if (nbnd[v] != 0 && nbnd[v] != 2) {
            st = hs__error(HS_ERR_UNSUPPORTED, "%s: vertex %d lies on %d boundary edges (a non-manifold vertex)", fn,
                           v, (int)nbnd[v]);
            goto done;
        }
        l->bnd[v] = nbnd[v] != 0;
        if (n == 0) { l->self_w[v] = 1; l->nbr_w[v] = 0; continue; }
        if (l->bnd[v]) {
            l->self_w[v] = limit_rules ? 4.0 / 6.0 : 0.75;
            l->nbr_w[v] = limit_rules ? 1.0 / 6.0 : 0.125;
            continue;
        }
        double cb = 0.375 + 0.25 * cos(2.0 * 3.14159265358979323846 / n);
        double beta = (0.625 - cb * cb) / n;
        if (limit_rules) {
            double chi = 1.0 / (n + 3.0 / (8.0 * beta));
            l->self_w[v] = 1.0 - n * chi;
            l->nbr_w[v] = chi;
        } else {
            l->self_w[v] = 1.0 - n * beta;
            l->nbr_w[v] = beta;
        }
    }
done:
    free(key); free(id); free(val); free(nbnd);
    return st;
}

hs_status hs__subdiv_create(int nv, int nf, const int32_t *faces, int levels, hs__subdiv **out) {
    const char *fn = "hs__subdiv_create";
    if (!out || !faces) return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: NULL argument", fn);
    if (nv < 3 || nf < 1) return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: mesh of %d vertices, %d faces", fn, nv, nf);
    if (levels < 0 || levels > HS__SUBDIV_MAX_LEVEL)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: level %d outside [0, %d]", fn, levels, HS__SUBDIV_MAX_LEVEL);
    {
        double fnf = (double)nf * pow(4.0, levels), fnv = (double)nv + (double)nf * 3.0 * pow(4.0, levels);
        if (fnf * 3 > 2.0e9 || fnv > 2.0e9)
            return hs__error(HS_ERR_NO_MEMORY, "%s: %d faces refined %d times is too large", fn, nf, levels);
    }
    for (long i = 0; i < 3L * nf; i++)
        if (faces[i] < 0 || faces[i] >= nv)
            return hs__error(HS_ERR_OUT_OF_RANGE, "%s: face %ld has vertex %d outside [0, %d)", fn, i / 3,
                             (int)faces[i], nv);
    for (int f = 0; f < nf; f++) {
        const int32_t *F = faces + 3 * f;
        if (F[0] == F[1] || F[1] == F[2] || F[0] == F[2])
            return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: face %d repeats a vertex", fn, f);
    }
    hs__subdiv *sd = hs__calloc(1, sizeof *sd, "subdivision");
    if (!sd) return HS_ERR_NO_MEMORY;
    sd->levels = levels;
    hs_status st = HS_OK;
    int cnv = nv, cnf = nf;
    int32_t *cur = hs__alloc((size_t)nf * 3, sizeof *cur, "subdivision faces");
    double *cab = hs__alloc((size_t)nf * 6, sizeof *cab, "subdivision face parameters");
    int32_t *cbase = hs__alloc((size_t)nf, sizeof *cbase, "subdivision base faces");
    int32_t *fe = NULL;
    if (!cur || !cab || !cbase) { st = HS_ERR_NO_MEMORY; goto fail; }
    memcpy(cur, faces, (size_t)nf * 3 * sizeof *cur);
    for (int f = 0; f < nf; f++) {
        double *ab = cab + 6 * f;
        ab[0] = 0; ab[1] = 0; ab[2] = 1; ab[3] = 0; ab[4] = 0; ab[5] = 1;
        cbase[f] = f;
    }
    for (int l = 0; l <= levels; l++) {
        free(fe);
        fe = hs__alloc((size_t)cnf * 3, sizeof *fe, "subdivision face edges");
        if (!fe) { st = HS_ERR_NO_MEMORY; goto fail; }
        sd_level *L = l < levels ? &sd->lv[l] : &sd->lim;
        if ((st = build_edges(fn, cnv, cnf, cur, L, fe, l == levels)) != HS_OK) goto fail;
        if (l == levels) break;
        int nnf = 4 * cnf, nnv = cnv + L->ne;
        int32_t *nf_ = hs__alloc((size_t)nnf * 3, sizeof *nf_, "subdivision faces");
        double *nab = hs__alloc((size_t)nnf * 6, sizeof *nab, "subdivision face parameters");
        int32_t *nbase = hs__alloc((size_t)nnf, sizeof *nbase, "subdivision base faces");
        if (!nf_ || !nab || !nbase) { free(nf_); free(nab); free(nbase); st = HS_ERR_NO_MEMORY; goto fail; }
        for (int f = 0; f < cnf; f++) {
            int32_t v0 = cur[3 * f], v1 = cur[3 * f + 1], v2 = cur[3 * f + 2];
            int32_t e01 = cnv + fe[3 * f], e12 = cnv + fe[3 * f + 1], e20 = cnv + fe[3 * f + 2];
            const int32_t q[12] = {v0, e01, e20, e01, v1, e12, e20, e12, v2, e01, e12, e20};
            memcpy(nf_ + 12 * (size_t)f, q, sizeof q);
            const double *p = cab + 6 * f; /* corners 0, 1, 2 */
            double m01[2] = {0.5 * (p[0] + p[2]), 0.5 * (p[1] + p[3])};
            double m12[2] = {0.5 * (p[2] + p[4]), 0.5 * (p[3] + p[5])};
            double m20[2] = {0.5 * (p[4] + p[0]), 0.5 * (p[5] + p[1])};
            const double c[24] = {p[0], p[1], m01[0], m01[1], m20[0], m20[1],
                                  m01[0], m01[1], p[2], p[3], m12[0], m12[1],
                                  m20[0], m20[1], m12[0], m12[1], p[4], p[5],
                                  m01[0], m01[1], m12[0], m12[1], m20[0], m20[1]};
            memcpy(nab + 24 * (size_t)f, c, sizeof c);
            for (int s = 0; s < 4; s++) nbase[4 * f + s] = cbase[f];
        }
        free(cur); free(cab); free(cbase);
        cur = nf_; cab = nab; cbase = nbase;
        cnv = nnv; cnf = nnf;
    }
    sd->nv = cnv; sd->nf = cnf; sd->faces = cur; cur = NULL;
    sd->vface = hs__alloc((size_t)cnv, sizeof *sd->vface, "subdivision vertex faces");
    sd->vab = hs__alloc((size_t)cnv * 2, sizeof *sd->vab, "subdivision vertex parameters");
    if (!sd->vface || !sd->vab) { st = HS_ERR_NO_MEMORY; goto fail; }
    for (int v = 0; v < cnv; v++) { sd->vface[v] = 0; sd->vab[2 * v] = sd->vab[2 * v + 1] = 0; }
    for (int f = 0; f < cnf; f++)
        for (int k = 0; k < 3; k++) {
            int32_t v = sd->faces[3 * f + k];
            sd->vface[v] = cbase[f];
            sd->vab[2 * v] = cab[6 * f + 2 * k];
            sd->vab[2 * v + 1] = cab[6 * f + 2 * k + 1];
        }
    free(cab); free(cbase); free(fe);
    *out = sd;
    return HS_OK;
fail:
    free(cur); free(cab); free(cbase); free(fe);
    hs__subdiv_destroy(sd);
    return st;
}

void hs__subdiv_destroy(hs__subdiv *sd) {
    if (!sd) return;
    for (int l = 0; l < HS__SUBDIV_MAX_LEVEL; l++) level_free(&sd->lv[l]);
    level_free(&sd->lim);
    free(sd->faces); free(sd->vface); free(sd->vab);
    free(sd);
}

int hs__subdiv_num_vertices(const hs__subdiv *sd) { return sd ? sd->nv : 0; }
int hs__subdiv_num_faces(const hs__subdiv *sd) { return sd ? sd->nf : 0; }
int hs__subdiv_num_edges(const hs__subdiv *sd) { return sd ? sd->lim.ne : 0; }
const int32_t *hs__subdiv_faces(const hs__subdiv *sd) { return sd->faces; }
const int32_t *hs__subdiv_vertex_face(const hs__subdiv *sd) { return sd->vface; }
const double *hs__subdiv_vertex_ab(const hs__subdiv *sd) { return sd->vab; }

/* Vertex rule (self weight + neighbour weights) of level l on x into y
 * (the first nv entries); with edge points when `edge_points`. */
static void apply_level(const sd_level *L, int dim, const double *x, double *y, int edge_points) {
    for (int v = 0; v < L->nv; v++) {
        double w = L->self_w[v];
        for (int d = 0; d < dim; d++) y[(size_t)v * dim + d] = w * x[(size_t)v * dim + d];
    }
    for (int e = 0; e < L->ne; e++) {
        const int32_t *E = &L->edges[4 * e];
        int32_t a = E[0], b = E[1];
        const double *xa = x + (size_t)a * dim, *xb = x + (size_t)b * dim;
        int boundary = E[3] < 0;
        if (boundary || !L->bnd[a]) {
            double w = L->nbr_w[a];
            double *ya = y + (size_t)a * dim;
            for (int d = 0; d < dim; d++) ya[d] += w * xb[d];
        }
        if (boundary || !L->bnd[b]) {
            double w = L->nbr_w[b];
            double *yb = y + (size_t)b * dim;
            for (int d = 0; d < dim; d++) yb[d] += w * xa[d];
        }
        if (!edge_points) continue;
        double *ye = y + (size_t)(L->nv + e) * dim;
        if (boundary) {
            for (int d = 0; d < dim; d++) ye[d] = 0.5 * (xa[d] + xb[d]);
        } else {
            const double *xc = x + (size_t)E[2] * dim, *xd = x + (size_t)E[3] * dim;
            for (int d = 0; d < dim; d++) ye[d] = 0.375 * (xa[d] + xb[d]) + 0.125 * (xc[d] + xd[d]);
        }
    }
}

hs_status hs__subdiv_apply(const hs__subdiv *sd, int dim, const double *in, int limit, double *out) {
    if (!sd || !in || !out || dim < 1)
        return hs__error(HS_ERR_INVALID_ARGUMENT, "hs__subdiv_apply: bad arguments");
    if (sd->levels == 0) {
        if (limit) apply_level(&sd->lim, dim, in, out, 0);
        else memcpy(out, in, (size_t)sd->nv * dim * sizeof *out);
        return HS_OK;
    }
    size_t n = (size_t)sd->nv * dim;
    double *A = hs__alloc(n, sizeof *A, "subdivision buffer");
    double *B = limit || sd->levels > 1 ? hs__alloc(n, sizeof *B, "subdivision buffer") : NULL;
    if (!A || (!B && (limit || sd->levels > 1))) { free(A); free(B); return HS_ERR_NO_MEMORY; }
    const double *x = in;
    int steps = sd->levels + (limit ? 1 : 0);
    for (int s = 0; s < steps; s++) {
        double *y = s == steps - 1 ? out : (s % 2 ? B : A);
        if (s < sd->levels) apply_level(&sd->lv[s], dim, x, y, 1);
        else apply_level(&sd->lim, dim, x, y, 0);
        x = y;
    }
    free(A); free(B);
    return HS_OK;
}

void hs__vertex_normals(int nv, const double *P, int nf, const int32_t *faces, double *N) {
    memset(N, 0, (size_t)nv * 3 * sizeof *N);
    for (int f = 0; f < nf; f++) {
        const int32_t *F = faces + 3 * f;
        double e1[3], e2[3], c[3];
        hs__v3_sub(P + 3 * F[1], P + 3 * F[0], e1);
        hs__v3_sub(P + 3 * F[2], P + 3 * F[0], e2);
        hs__v3_cross(e1, e2, c); /* |c| = twice the area: area weighting */
        for (int k = 0; k < 3; k++) hs__v3_add(N + 3 * F[k], c, N + 3 * F[k]);
    }
    for (int v = 0; v < nv; v++) {
        double *n = N + 3 * v, l = hs__v3_norm(n);
        if (l > 1e-300) { n[0] /= l; n[1] /= l; n[2] /= l; }
        else { n[0] = 0; n[1] = 0; n[2] = 1; }
    }
}

void hs__weights_top4(int nv, int nj, const double *dense, int keep, int32_t *joints, double *weights) {
    if (keep > 4) keep = 4;
    if (keep < 1) keep = 1;
    for (int v = 0; v < nv; v++) {
        const double *w = dense + (size_t)v * nj;
        int32_t *J = joints + 4 * v;
        double *W = weights + 4 * v;
        for (int s = 0; s < 4; s++) { J[s] = 0; W[s] = 0; }
        int n = 0;
        for (int j = 0; j < nj; j++) {
            double x = w[j];
            if (!(x > 0)) continue;
            /* insertion into the sorted top list (strictly greater moves up: ties keep the lower joint first) */
            int pos = n < keep ? n : keep;
            while (pos > 0 && x > W[pos - 1]) pos--;
            if (pos >= keep) continue;
            int last = n < keep ? n : keep - 1;
            for (int s = last; s > pos; s--) { J[s] = J[s - 1]; W[s] = W[s - 1]; }
            J[pos] = j; W[pos] = x;
            if (n < keep) n++;
        }
        double sum = 0;
        for (int s = 0; s < n; s++) sum += W[s];
        if (n == 0 || !(sum > 0)) { J[0] = 0; W[0] = 1; continue; }
        for (int s = 0; s < n; s++) W[s] /= sum;
    }
}
