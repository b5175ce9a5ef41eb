/*
 * iso_surface.c — marching tetrahedra (see iso_surface.h).
 */
#include "iso_surface.h"

#include <stdlib.h>
#include <string.h>

typedef struct iso_out {
    double *v;
    int nv, cap_v;
    int32_t *f;
    int nf, cap_f;
} iso_out;

static bool grow(void **p, int *cap, int need, size_t elem, const char *what) {
    if (need <= *cap) return true;
    int nc = *cap ? *cap : 1024;
    while (nc < need) {
        if (nc > (1 << 28)) { hs__error(HS_ERR_NO_MEMORY, "iso_extract: %s too large", what); return false; }
        nc *= 2;
    }
    if (hs__mul_overflows((size_t)nc, elem)) { hs__error(HS_ERR_NO_MEMORY, "iso_extract: %s overflow", what); return false; }
    void *q = realloc(*p, (size_t)nc * elem);
    if (!q) { hs__error(HS_ERR_NO_MEMORY, "iso_extract: out of memory for %s", what); return false; }
    *p = q;
    *cap = nc;
    return true;
}

hs_status hs__iso_extract(int nx, int ny, int nz, const double lo[3], double h,
                          const double *values, double **verts, int *nv, int32_t **faces, int *nf) {
    if (!verts || !nv || !faces || !nf || !values || !lo)
        return hs__error(HS_ERR_INVALID_ARGUMENT, "hs__iso_extract: NULL argument");
    *verts = NULL; *faces = NULL; *nv = *nf = 0;
    if (nx < 2 || ny < 2 || nz < 2 || !(h > 0))
        return hs__error(HS_ERR_INVALID_ARGUMENT, "hs__iso_extract: grid %dx%dx%d, step %g", nx, ny, nz, h);
    size_t npts = (size_t)nx * ny * nz;
    if (hs__mul_overflows(npts, 7) || npts * 7 > (size_t)1 << 30)
        return hs__error(HS_ERR_NO_MEMORY, "hs__iso_extract: grid too large");
    int32_t *edge_vert = hs__alloc(npts * 7, sizeof *edge_vert, "iso_extract edge table");
    if (!edge_vert) return HS_ERR_NO_MEMORY;
    memset(edge_vert, 0xff, npts * 7 * sizeof *edge_vert);
    iso_out o = {0};
    static const int perm[6][3] = {{1, 2, 4}, {1, 4, 2}, {2, 1, 4}, {2, 4, 1}, {4, 1, 2}, {4, 2, 1}};
    hs_status st = HS_OK;
#define IDX(i, j, k) ((((size_t)(i)) * ny + (j)) * nz + (k))
    for (int i = 0; i + 1 < nx && st == HS_OK; i++)
        for (int j = 0; j + 1 < ny && st == HS_OK; j++)
            for (int k = 0; k + 1 < nz && st == HS_OK; k++) {
                size_t cidx[8];
                double cv[8];
                int nin = 0;
                for (int c = 0; c < 8; c++) {
                    cidx[c] = IDX(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
                    cv[c] = values[cidx[c]];
                    nin += cv[c] < 0;
                }
                if (nin == 0 || nin == 8) continue;
                for (int t = 0; t < 6 && st == HS_OK; t++) {
                    int tc[4] = {0, perm[t][0], perm[t][0] | perm[t][1], 7};
                    int ins[4], outs[4], ni = 0, no = 0;
                    for (int q = 0; q < 4; q++) {
                        if (cv[tc[q]] < 0) ins[ni++] = tc[q]; else outs[no++] = tc[q];
                    }
                    if (ni == 0 || no == 0) continue;
                    /* vertex on edge between cube corners a (inside) and b (outside) */
                    int eid[4][2];
                    int ne = 0;
                    if (ni == 1) {
                        for (int q = 0; q < 3; q++) { eid[ne][0] = ins[0]; eid[ne][1] = outs[q]; ne++; }
                    } else if (ni == 3) {
                        for (int q = 0; q < 3; q++) { eid[ne][0] = ins[q]; eid[ne][1] = outs[0]; ne++; }
                    } else {
                        /* cycle ac, ad, bd, bc */
                        eid[0][0] = ins[0]; eid[0][1] = outs[0];
                        eid[1][0] = ins[0]; eid[1][1] = outs[1];
                        eid[2][0] = ins[1]; eid[2][1] = outs[1];
                        eid[3][0] = ins[1]; eid[3][1] = outs[0];
                        ne = 4;
                    }
                    int vid[4];
                    double mid[4][3];
                    for (int q = 0; q < ne; q++) {
                        int a = eid[q][0], b = eid[q][1];
                        int s = a & b, u = a | b; /* lower and upper corner (s subset of u) */
                        size_t key = cidx[s] * 7 + (size_t)((s ^ u) - 1);
                        double pa[3] = {lo[0] + h * (i + (a & 1)), lo[1] + h * (j + ((a >> 1) & 1)),
                                        lo[2] + h * (k + ((a >> 2) & 1))};
                        double pb[3] = {lo[0] + h * (i + (b & 1)), lo[1] + h * (j + ((b >> 1) & 1)),
                                        lo[2] + h * (k + ((b >> 2) & 1))};
                        for (int m = 0; m < 3; m++) mid[q][m] = 0.5 * (pa[m] + pb[m]);
                        if (edge_vert[key] < 0) {
                            if (!grow((void **)&o.v, &o.cap_v, 3 * (o.nv + 1), sizeof(double), "vertices")) {
                                st = HS_ERR_NO_MEMORY;
                                break;
                            }
                            double fa = cv[a], fb = cv[b];
                            double w = fa / (fa - fb);
                            if (w < 0.05) w = 0.05;
                            if (w > 0.95) w = 0.95;
                            for (int m = 0; m < 3; m++) {
                                double x = pa[m] + w * (pb[m] - pa[m]);
                                if (pa[m] == pb[m]) x = pa[m]; /* exact on grid planes */
                                o.v[3 * o.nv + m] = x;
                            }
                            edge_vert[key] = o.nv++;
                        }
                        vid[q] = edge_vert[key];
                    }
                    if (st != HS_OK) break;
                    /* orientation from the edge midpoints: normal towards the outside */
                    double in_c[3] = {0, 0, 0}, out_c[3] = {0, 0, 0};
                    for (int q = 0; q < ni; q++)
                        for (int m = 0; m < 3; m++) in_c[m] += (lo[m] + h * ((m == 0 ? i : m == 1 ? j : k) + ((ins[q] >> m) & 1))) / ni;
                    for (int q = 0; q < no; q++)
                        for (int m = 0; m < 3; m++) out_c[m] += (lo[m] + h * ((m == 0 ? i : m == 1 ? j : k) + ((outs[q] >> m) & 1))) / no;
                    double dir[3], n[3] = {0, 0, 0};
                    hs__v3_sub(out_c, in_c, dir);
                    for (int q = 0; q < ne; q++) { /* Newell normal */
                        const double *p0 = mid[q], *p1 = mid[(q + 1) % ne];
                        n[0] += (p0[1] - p1[1]) * (p0[2] + p1[2]);
                        n[1] += (p0[2] - p1[2]) * (p0[0] + p1[0]);
                        n[2] += (p0[0] - p1[0]) * (p0[1] + p1[1]);
                    }
                    bool flip = hs__v3_dot(n, dir) < 0;
                    int ntri = ne == 3 ? 1 : 2;
                    if (!grow((void **)&o.f, &o.cap_f, 3 * (o.nf + ntri), sizeof(int32_t), "faces")) {
                        st = HS_ERR_NO_MEMORY;
                        break;
                    }
                    int tris[2][3] = {{vid[0], vid[1], vid[2]}, {vid[0], ne == 4 ? vid[2] : 0, ne == 4 ? vid[3] : 0}};
                    for (int q = 0; q < ntri; q++) {
                        int32_t *F = o.f + 3 * o.nf++;
                        F[0] = tris[q][0];
                        F[1] = flip ? tris[q][2] : tris[q][1];
                        F[2] = flip ? tris[q][1] : tris[q][2];
                    }
                }
            }
#undef IDX
    free(edge_vert);
    if (st != HS_OK) {
        free(o.v);
        free(o.f);
        return st;
    }
    *verts = o.v;
    *nv = o.nv;
    *faces = o.f;
    *nf = o.nf;
    return HS_OK;
}
