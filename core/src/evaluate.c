/*
 * evaluate.c — ground-truth measurements for experiments and tests.
 */
#include "evaluate.h"

#include <jansson.h>
#include <stdlib.h>
#include <string.h>

hs_status hs__true_surface_points(const char *json_path, hs__cloud *out) { return hs__ground_truth_points(json_path, "surface", out); }

hs_status hs__ground_truth_points(const char *json_path, const char *field, hs__cloud *out) {
    memset(out, 0, sizeof *out);
    unsigned char *txt = NULL;
    size_t len = 0;
    HS_TRY(hs__read_file(json_path, 1u << 24, &txt, &len));
    json_error_t err;
    json_t *root = json_loadb((const char *)txt, len, 0, &err);
    free(txt);
    if (!root) return hs__error(HS_ERR_FORMAT, "%s: line %d: %s", json_path, err.line, err.text);
    json_t *gt = json_object_get(root, "ground_truth");
    const char *name = json_string_value(json_object_get(gt, field));
    /* the neutral surface is in the model's (right-hand) frame already */
    int mirrored = json_is_true(json_object_get(gt, "mirrored")) && strcmp(field, "surface") == 0;
    hs_status st = HS_OK;
    if (!gt || !name) st = hs__error(HS_ERR_FORMAT, "%s: no 'ground_truth.%s'", json_path, field);
    char path[4096];
    if (st == HS_OK) {
        const char *slash = strrchr(json_path, '/');
        int dir = slash ? (int)(slash - json_path) : 0;
        if (snprintf(path, sizeof path, "%.*s%s%s", dir, json_path, slash ? "/" : "", name) >= (int)sizeof path)
            st = hs__error(HS_ERR_OUT_OF_RANGE, "%s: ground truth path too long", json_path);
    }
    json_decref(root);
    if (st != HS_OK) return st;
    unsigned char *ply = NULL;
    size_t plen = 0;
    HS_TRY(hs__read_file(path, 1u << 30, &ply, &plen));
    st = hs__scan_parse_ply_memory(ply, plen, path, out);
    free(ply);
    if (st == HS_OK && mirrored)
        for (size_t i = 0; i < out->n; i++) out->xyz[3 * i] = -out->xyz[3 * i];
    return st;
}

/* Both distance queries: the closest sample, refined on the surface; with
 * sign, negated where the point lies inside (the faces wind
 * counter-clockwise seen from outside, so Sa x Sb points out). */
static hs_status distances(const hs_surface *surf, const double *P, size_t ncp, const double *pts, size_t n,
                           int sign, double *dist) {
    hs_closest *cl = NULL;
    HS_TRY(hs_closest_create(surf, P, ncp, 4, &cl));
    int32_t *face = hs__alloc(n, sizeof(int32_t), "faces");
    double *ab = hs__alloc(2 * n, sizeof(double), "coordinates");
    double *pos = sign ? hs__alloc(3 * n, sizeof(double), "positions") : NULL;
    hs_status st = face && ab && (pos || !sign) ? hs_closest_query(cl, n, pts, 1, face, ab, pos, dist)
                                                : HS_ERR_NO_MEMORY;
    for (size_t i = 0; sign && st == HS_OK && i < n; i++) {
        double S[3], Sa[3], Sb[3], nrm[3], e[3];
        hs__surface_eval1(surf, P, face[i], ab[2 * i], ab[2 * i + 1], S, Sa, Sb);
        hs__v3_cross(Sa, Sb, nrm);
        hs__v3_sub(pts + 3 * i, pos + 3 * i, e);
        if (hs__v3_dot(e, nrm) < 0) dist[i] = -dist[i];
    }
    free(face);
    free(ab);
    free(pos);
    hs_closest_destroy(cl);
    return st;
}

hs_status hs__surface_distances(const hs_surface *surf, const double *P, size_t ncp, const double *pts, size_t n,
                                double *dist) {
    return distances(surf, P, ncp, pts, n, 0, dist);
}

hs_status hs__surface_signed_distances(const hs_surface *surf, const double *P, size_t ncp, const double *pts,
                                       size_t n, double *dist) {
    return distances(surf, P, ncp, pts, n, 1, dist);
}
