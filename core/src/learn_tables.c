/*
 * learn_tables.c — what the regularizers of the learning energy need from the
 * template: vertex neighbours and the uniform Laplacian, unique edges, the
 * joint regressor that keeps bones inside the mesh, and the pose prior.
 */
#include "learn_tables.h"

#include "skeleton.h"

#include <stdlib.h>
#include <string.h>

void hs__tables_free(hs__tables *t) {
    free(t->T); free(t->lapT); free(t->nbr_off); free(t->nbr); free(t->edges);
    free(t->jr_off); free(t->jr_idx); free(t->jr_w);
    memset(t, 0, sizeof *t);
}

static int cmp_pair(const void *a, const void *b) {
    const int32_t *x = a, *y = b;
    if (x[0] != y[0]) return x[0] < y[0] ? -1 : 1;
    return (x[1] > y[1]) - (x[1] < y[1]);
}

hs_status hs__tables_build(const hs_model *m, hs__tables *t) {
    memset(t, 0, sizeof *t);
    const int nv = m->nv, nf = m->nf;
    t->T = hs__alloc(3 * (size_t)nv, sizeof(double), "template vertices");
    t->lapT = hs__alloc(3 * (size_t)nv, sizeof(double), "template Laplacian");
    int32_t *pairs = hs__alloc(12 * (size_t)nf, sizeof(int32_t), "edge pairs");
    if (!t->T || !t->lapT || !pairs) { free(pairs); hs__tables_free(t); return HS_ERR_NO_MEMORY; }
    memcpy(t->T, m->basis_v, sizeof(double) * 3 * (size_t)nv); /* the mean (k = 0) */
    /* directed half-edges both ways, sorted and deduplicated: neighbours */
    size_t np = 0;
    for (int f = 0; f < nf; f++)
        for (int k = 0; k < 3; k++) {
            int a = m->faces[3 * f + k], b = m->faces[3 * f + (k + 1) % 3];
            pairs[2 * np] = a; pairs[2 * np + 1] = b; np++;
            pairs[2 * np] = b; pairs[2 * np + 1] = a; np++;
        }
    qsort(pairs, np, 2 * sizeof(int32_t), cmp_pair);
    size_t nu = 0;
    for (size_t i = 0; i < np; i++)
        if (nu == 0 || cmp_pair(&pairs[2 * i], &pairs[2 * (nu - 1)]) != 0) {
            pairs[2 * nu] = pairs[2 * i]; pairs[2 * nu + 1] = pairs[2 * i + 1]; nu++;
        }
    t->nbr_off = hs__calloc((size_t)nv + 1, sizeof(int32_t), "neighbour offsets");
    t->nbr = hs__alloc(nu, sizeof(int32_t), "neighbours");
    t->edges = hs__alloc(nu, sizeof(int32_t), "edges"); /* nu/2 edges, 2 ints each */
    if (!t->nbr_off || !t->nbr || !t->edges) { free(pairs); hs__tables_free(t); return HS_ERR_NO_MEMORY; }
    for (size_t i = 0; i < nu; i++) {
        t->nbr_off[pairs[2 * i] + 1]++;
        t->nbr[i] = pairs[2 * i + 1];
        if (pairs[2 * i] < pairs[2 * i + 1]) {
            t->edges[2 * t->n_edges] = pairs[2 * i];
            t->edges[2 * t->n_edges + 1] = pairs[2 * i + 1];
            t->n_edges++;
        }
    }
    free(pairs);
    for (int v = 0; v < nv; v++) t->nbr_off[v + 1] += t->nbr_off[v];
    for (int v = 0; v < nv; v++) {
        int n0 = t->nbr_off[v], n1 = t->nbr_off[v + 1];
        for (int e = 0; e < 3; e++) {
            double avg = 0;
            for (int q = n0; q < n1; q++) avg += t->T[3 * t->nbr[q] + e];
            t->lapT[3 * v + e] = t->T[3 * v + e] - (n1 > n0 ? avg / (n1 - n0) : t->T[3 * v + e]);
        }
    }
    /* joint regressor: each joint ~ the mean of the template vertices around
     * it (within 1.6x the nearest vertex distance, at least 6), plus a fixed
     * offset; the learner keeps L_k close to that, so bones move with the
     * mesh and stay inside it */
    const double *J = m->basis_l;
    t->jr_off = hs__calloc(HS_NUM_JOINTS + 1, sizeof(int32_t), "regressor offsets");
    t->jr_idx = hs__alloc((size_t)HS_NUM_JOINTS * HS__JR_MAX, sizeof(int32_t), "regressor vertices");
    t->jr_w = hs__alloc((size_t)HS_NUM_JOINTS * HS__JR_MAX, sizeof(double), "regressor weights");
    if (!t->jr_off || !t->jr_idx || !t->jr_w) { hs__tables_free(t); return HS_ERR_NO_MEMORY; }
    int total = 0;
    for (int j = 0; j < HS_NUM_JOINTS; j++) {
        int best[HS__JR_MAX];
        double bd[HS__JR_MAX];
        int nb = 0;
        for (int v = 0; v < nv; v++) { /* the HS__JR_MAX nearest vertices, sorted */
            double d[3];
            hs__v3_sub(&t->T[3 * v], &J[3 * j], d);
            double dd = hs__v3_dot(d, d);
            if (nb < HS__JR_MAX || dd < bd[nb - 1]) {
                int p = nb < HS__JR_MAX ? nb++ : nb - 1;
                while (p > 0 && bd[p - 1] > dd) { bd[p] = bd[p - 1]; best[p] = best[p - 1]; p--; }
                bd[p] = dd; best[p] = v;
            }
        }
        double lim = 1.6 * 1.6 * bd[0];
        int n = 0;
        while (n < nb && (n < 6 || bd[n] <= lim)) n++;
        double c[3] = {0, 0, 0};
        for (int q = 0; q < n; q++) {
            t->jr_idx[total + q] = best[q];
            t->jr_w[total + q] = 1.0 / n;
            for (int e = 0; e < 3; e++) c[e] += t->T[3 * best[q] + e] / n;
        }
        hs__v3_sub(&J[3 * j], c, &t->jr_o[3 * j]);
        total += n;
        t->jr_off[j + 1] = total;
    }
    /* pose prior: centred in each joint DOF's range, sigma = half the range
     * (weak: it only settles what the data does not determine) */
    for (int d = 0; d < m->ndof && d < HS__MAX_DOFS; d++) {
        const hs__dof *q = &m->dofs[d];
        bool finite = isfinite(q->lower) && isfinite(q->upper);
        t->pose_mu[d] = finite ? 0.5 * (q->lower + q->upper) : 0.0;
        t->pose_sigma[d] = finite ? fmax(0.5 * (q->upper - q->lower), 1e-3) : 1.0;
    }
    return HS_OK;
}
