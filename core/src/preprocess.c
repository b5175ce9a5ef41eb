/*
 * preprocess.c — from a depth image (or a point cloud) to the points a fit
 * uses. The steps, in order:
 *
 *  1. Back-projection. Pixel (u, v) with depth value d != 0 has z = d *
 *     depth_scale; it is kept if depth_min <= z <= depth_max and becomes
 *     X = (u - cx) z / fx, Y = (v - cy) z / fy, Z = z (OpenCV camera frame).
 *     PLY points are kept if depth_min <= z <= depth_max and |x|, |y| <=
 *     10 depth_max.
 *  2. Segmentation. With a mask: the pixels whose mask value is non-zero.
 *     Without: with keypoints, z within [min keypoint z - band, max keypoint
 *     z + band] and |P - centroid of keypoints| <= radius; then (image
 *     frames only) the largest 4-connected component of the remaining
 *     pixels in the image grid (ties: the one met first in row-major order).
 *  3. Flying pixels (image frames). Two neighbouring pixels are continuous
 *     if their depths differ by at most tau(z) = 3 z / f + 2 depth_scale +
 *     2 mm (f = min(fx, fy), so z / f is the pixel footprint; 3 footprints
 *     keep surfaces up to ~70 degrees from the view direction). A pixel with
 *     fewer than 3 continuous 8-neighbours (among valid pixels) sits on a
 *     depth edge between surfaces and is dropped.
 *  4. Outliers. Image frames: a pixel with fewer than 4 kept pixels in its
 *     5x5 window whose depth is within 2 tau(z) (so within ~3 footprints in
 *     3D) is dropped. PLY frames: a point with fewer than 4 other points
 *     within 1 cm is dropped.
 *  5. Subsampling to at most max_points: a voxel grid whose cell size is
 *     searched so that 1 to 1.25 x max_points cells are occupied (one point
 *     per cell: the one nearest the cell centre), then farthest-point
 *     sampling down to exactly max_points (seeded at the point nearest the
 *     centroid; ties to the lower index). For max_points > 5000 the
 *     farthest-point step is skipped and the cell size gives at most
 *     max_points cells. Image frames are placed in the grid, and chosen,
 *     by where their neighbours put them: each pixel at the median depth of
 *     its 8-neighbours among the candidates (its own depth without any);
 *     PLY points at the mean of the other points within 3 mm (their own
 *     position without any). The points kept have their own measured
 *     positions. Entirely
 *     deterministic; the result is in input order.
 *  6. Normals. Image frames: PCA of the continuous valid pixels of the 5x5
 *     window (continuity tau scaled by the pixel distance); PLY frames
 *     without normals: PCA of the points within 1 cm. The normal is the
 *     eigenvector of the smallest eigenvalue, turned to face the camera
 *     (n . P < 0). With fewer than 3 neighbours the normal is the direction
 *     to the camera. PLY normals, when given, are normalized and kept as
 *     given (a zero one is estimated).
 * keep_all runs steps 1 and 6 only.
 *
 * Implementation (results are bit-identical to the straightforward loops,
 * which tests/unit/test_scan.c keeps as a reference): only the two counts of
 * step 1 look at the whole frame; with keypoints, segmentation visits only
 * the image of the box around the keypoint sphere and depth band, and
 * steps 3, 4 and 6 only the segmented pixels' bounding box (plus a 2-pixel
 * border). The continuity tests are integer intervals of raw depth values,
 * derived per depth value from the same floating-point test (exact, since
 * fl(d * depth_scale) is monotone in d). Farthest-point sampling visits only
 * the grid cells near the newly taken point whose distances can change, with
 * a tournament tree for the argmax (same tie rule). While the image is still
 * being decoded (a worker thread of scan_png.c), each step waits for the
 * rows it reads: segmentation follows the decoder down the search box, the
 * steps after it run while the rows below the box decode, and the counts of
 * those rows come last.
 */
#include "preprocess.h"
#include "linalg.h"
#include "scratch.h"

#include <float.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#define PLY_RADIUS 0.01
#define WAIT_ROWS 32
#define MIN_NEIGHBOURS 4
#define FPS_MAX_POINTS 5000

hs_status hs__pp_params_from_options(const hs_scan_options *opt, hs__pp_params *p) {
    p->max_points = 1000;
    p->depth_min = 0.1;
    p->depth_max = 2.0;
    p->band = 0.10;
    p->radius = 0.15;
    p->keep_all = 0;
    if (!opt) return HS_OK;
    if (opt->size < sizeof(hs_scan_options))
        return hs__error(HS_ERR_INVALID_ARGUMENT,
                         "hs_scan_load: options size is %u; set it to sizeof(hs_scan_options) = %zu",
                         (unsigned)opt->size, sizeof(hs_scan_options));
    if (opt->max_points < 0)
        return hs__error(HS_ERR_INVALID_ARGUMENT, "hs_scan_load: options max_points is %d (must be >= 0)",
                         opt->max_points);
    double v[4] = {opt->depth_min, opt->depth_max, opt->band, opt->radius};
    const char *n[4] = {"depth_min", "depth_max", "band", "radius"};
    for (int i = 0; i < 4; i++)
        if (!isfinite(v[i]) || v[i] < 0 || v[i] > 100)
            return hs__error(HS_ERR_INVALID_ARGUMENT,
                             "hs_scan_load: options %s is %g (must be in [0, 100] m; 0 = default)", n[i],
                             v[i]);
    if (opt->max_points) p->max_points = opt->max_points;
    if (opt->depth_min > 0) p->depth_min = opt->depth_min;
    if (opt->depth_max > 0) p->depth_max = opt->depth_max;
    if (opt->band > 0) p->band = opt->band;
    if (opt->radius > 0) p->radius = opt->radius;
    p->keep_all = opt->keep_all != 0;
    if (!(p->depth_max > p->depth_min))
        return hs__error(HS_ERR_INVALID_ARGUMENT,
                         "hs_scan_load: options depth range [%g, %g] is empty", p->depth_min, p->depth_max);
    return HS_OK;
}

double hs__pp_jump_threshold(double z, double f, double depth_scale) {
    return 3.0 * z / f + 2.0 * depth_scale + 0.002;
}

/* ---- small linear algebra ------------------------------------------------ */

/* Accumulates points; normal from their covariance, facing the camera. */
typedef struct { double s[3], ss[6]; size_t n; } pca_acc;
static void pca_add(pca_acc *a, const double *p) {
    a->s[0] += p[0]; a->s[1] += p[1]; a->s[2] += p[2];
    a->ss[0] += p[0] * p[0]; a->ss[1] += p[0] * p[1]; a->ss[2] += p[0] * p[2];
    a->ss[3] += p[1] * p[1]; a->ss[4] += p[1] * p[2]; a->ss[5] += p[2] * p[2];
    a->n++;
}
static void toward_camera(const double *P, double *n) {
    double l = hs__v3_norm(P);
    if (l > 0) { n[0] = -P[0] / l; n[1] = -P[1] / l; n[2] = -P[2] / l; }
    else { n[0] = 0; n[1] = 0; n[2] = -1; }
}
/* Points are accumulated relative to the centre point P for accuracy. */
static void pca_normal(const pca_acc *a, const double *P, double *n) {
    if (a->n < 3) { toward_camera(P, n); return; }
    double k = 1.0 / (double)a->n, m[3] = {a->s[0] * k, a->s[1] * k, a->s[2] * k};
    double C[6] = {a->ss[0] * k - m[0] * m[0], a->ss[1] * k - m[0] * m[1], a->ss[2] * k - m[0] * m[2],
                   a->ss[3] * k - m[1] * m[1], a->ss[4] * k - m[1] * m[2], a->ss[5] * k - m[2] * m[2]};
    hs__sym3_smallest_eigvec(C, n);
    if (!(hs__v3_norm(n) > 0.5)) { toward_camera(P, n); return; }
    if (hs__v3_dot(n, P) > 0) { n[0] = -n[0]; n[1] = -n[1]; n[2] = -n[2]; }
}

/* ---- voxel hashing --------------------------------------------------------- */

typedef struct {
    size_t cap; /* power of two */
    int bits;
    size_t count; /* keys of the current generation */
    uint64_t *keys;
    uint32_t *stamp;
    uint32_t *val;
    uint32_t gen;
} vhash;

static hs_status vhash_alloc(vhash *H, size_t cap, int bits) {
    H->cap = cap;
    H->bits = bits;
    H->keys = hs__scratch_alloc(cap, sizeof(uint64_t), 0, "voxel hash");
    H->stamp = hs__scratch_alloc(cap, sizeof(uint32_t), 1, "voxel hash");
    H->val = hs__scratch_alloc(cap, sizeof(uint32_t), 0, "voxel hash");
    if (!H->keys || !H->stamp || !H->val) return HS_ERR_NO_MEMORY;
    return HS_OK;
}
/* Room for n keys without growing (it grows past that). */
static hs_status vhash_init(vhash *H, size_t n) {
    memset(H, 0, sizeof *H);
    size_t cap = 16;
    int bits = 4;
    while (cap < 2 * n + 16) { cap <<= 1; bits++; }
    H->gen = 1;
    return vhash_alloc(H, cap, bits);
}
static void vhash_free(vhash *H) {
    hs__scratch_free(H->keys); hs__scratch_free(H->stamp); hs__scratch_free(H->val);
    memset(H, 0, sizeof *H);
}
static size_t vhash_home(const vhash *H, uint64_t key) {
    return (size_t)((key * 0x9E3779B97F4A7C15ull) >> (64 - H->bits));
}
/* Twice the slots, the current generation's keys and values moved over. */
static int vhash_grow(vhash *H) {
    vhash G;
    memset(&G, 0, sizeof G);
    if (vhash_alloc(&G, 2 * H->cap, H->bits + 1) != HS_OK) { vhash_free(&G); return 0; }
    G.gen = 1;
    for (size_t i = 0; i < H->cap; i++) {
        if (H->stamp[i] != H->gen) continue;
        size_t s = vhash_home(&G, H->keys[i]);
        while (G.stamp[s] == 1) s = (s + 1) & (G.cap - 1);
        G.stamp[s] = 1;
        G.keys[s] = H->keys[i];
        G.val[s] = H->val[i];
    }
    G.count = H->count;
    vhash_free(H);
    *H = G;
    return 1;
}
/* Slot of key; *fresh = 1 if newly inserted (val to be set by caller). The
 * slot stays valid until the next insertion. SIZE_MAX: out of memory. */
static size_t vhash_slot(vhash *H, uint64_t key, int *fresh) {
    size_t mask = H->cap - 1, s = vhash_home(H, key);
    while (H->stamp[s] == H->gen) {
        if (H->keys[s] == key) { *fresh = 0; return s; }
        s = (s + 1) & mask;
    }
    if (2 * (H->count + 1) > H->cap) { /* keep the load <= 1/2 */
        if (!vhash_grow(H)) return SIZE_MAX;
        return vhash_slot(H, key, fresh);
    }
    H->stamp[s] = H->gen;
    H->keys[s] = key;
    H->count++;
    *fresh = 1;
    return s;
}
static void vhash_clear(vhash *H) {
    H->count = 0;
    if (++H->gen == 0) { memset(H->stamp, 0, H->cap * sizeof(uint32_t)); H->gen = 1; }
}

#define KEY_MAX ((1u << 21) - 2)
static uint64_t voxel_key(const double *p, const double *mn, double inv_h, uint32_t c[3]) {
    for (int k = 0; k < 3; k++) {
        double t = (p[k] - mn[k]) * inv_h;
        c[k] = t <= 0 ? 0 : t >= KEY_MAX ? KEY_MAX : (uint32_t)t;
    }
    return (uint64_t)c[0] | (uint64_t)c[1] << 21 | (uint64_t)c[2] << 42;
}

static void bbox(const double *P, size_t n, double *mn, double *mx) {
    mn[0] = mn[1] = mn[2] = DBL_MAX;
    mx[0] = mx[1] = mx[2] = -DBL_MAX;
    for (size_t i = 0; i < n; i++)
        for (int k = 0; k < 3; k++) {
            if (P[3 * i + k] < mn[k]) mn[k] = P[3 * i + k];
            if (P[3 * i + k] > mx[k]) mx[k] = P[3 * i + k];
        }
}

/* Occupied voxels at cell size h (SIZE_MAX: out of memory); with rep/repd
 * (room for rep_cap cells), the point nearest each occupied cell's centre
 * (rep[cell], cells numbered in order of first occurrence; cells past
 * rep_cap are counted, not recorded). mn and mx are the points' bounding
 * box. */
static inline size_t voxel_pass_body(const double *P, size_t n, const double *mn, double h, vhash *H,
                                     size_t *rep, double *repd, size_t rep_cap, const int clamp) {
    vhash_clear(H);
    double inv = 1.0 / h;
    size_t occ = 0;
    /* consecutive points (pixels of a row) mostly share a cell: the last
     * cell's slot is reused without a hash lookup */
    uint64_t last_key = UINT64_MAX; /* no key has all 64 bits set */
    size_t s = 0;
    for (size_t i = 0; i < n; i++) {
        uint32_t c[3];
        uint64_t key;
        if (clamp) key = voxel_key(&P[3 * i], mn, inv, c);
        else {
            for (int k = 0; k < 3; k++) c[k] = (uint32_t)((P[3 * i + k] - mn[k]) * inv);
            key = (uint64_t)c[0] | (uint64_t)c[1] << 21 | (uint64_t)c[2] << 42;
        }
        int fresh = 0;
        if (key != last_key) {
            s = vhash_slot(H, key, &fresh);
            if (s == SIZE_MAX) return SIZE_MAX;
            last_key = key;
        }
        if (fresh) H->val[s] = (uint32_t)occ++;
        if (rep) {
            uint32_t v = H->val[s];
            if (v >= rep_cap) continue;
            double d = 0;
            for (int k = 0; k < 3; k++) {
                double e = P[3 * i + k] - (mn[k] + (c[k] + 0.5) * h);
                d += e * e;
            }
            if (fresh || d < repd[v]) { rep[v] = i; repd[v] = d; }
        }
    }
    return occ;
}
static size_t voxel_pass(const double *P, size_t n, const double *mn, const double *mx, double h,
                         vhash *H, size_t *rep, double *repd, size_t rep_cap) {
    /* Every point lies in [mn, mx], so (p - mn) / h is >= 0; when the far
     * corner's is below KEY_MAX too, voxel_key's clamps never act and the
     * cell index is a plain conversion (the same value, a third of the
     * work). */
    const double inv = 1.0 / h;
    int clamp = 0;
    for (int k = 0; k < 3; k++)
        if (!((mx[k] - mn[k]) * inv < KEY_MAX)) clamp = 1;
    return clamp ? voxel_pass_body(P, n, mn, h, H, rep, repd, rep_cap, 1)
                 : voxel_pass_body(P, n, mn, h, H, rep, repd, rep_cap, 0);
}

/* Farthest-point sampling of the occ points P[rep[i]] down to m < occ: seeded
 * at the point nearest their centroid, then repeatedly the point farthest
 * from those taken (ties to the lower index); sel receives rep[] of the m
 * taken, in order of selection.
 *
 * Exactly the plain O(m occ) algorithm, faster: after taking q, only points
 * nearer to q than their current distance change, and every distance is at
 * most q's (q is the farthest), so only the grid cells within that radius
 * (slightly enlarged, so that rounding never hides a point that the full
 * loop would update) are visited; a tournament tree over the distances
 * gives the argmax with the same tie rule. The points are stored in cell order (a row of cells is one contiguous run,
 * visited without indirection); ties compare their input index. */
static hs_status fps(const double *P, const size_t *rep, size_t occ, double h, size_t m, size_t *sel) {
    size_t L = 1;
    while (L < occ) L <<= 1;
    double *Q = hs__alloc(occ, 3 * sizeof(double), "subsample");
    double *dist = hs__alloc(L, sizeof(double), "subsample");
    uint32_t *tree = hs__alloc(2 * L, sizeof(uint32_t), "subsample");
    uint32_t *orig = hs__alloc(L, sizeof(uint32_t), "subsample"); /* position -> input index */
    uint32_t *cstart = NULL, *pcell = hs__alloc(occ, sizeof(uint32_t), "subsample");
    hs_status st = HS_OK;
    if (!Q || !dist || !tree || !orig || !pcell) { st = HS_ERR_NO_MEMORY; goto out; }

    /* seed: nearest the centroid (input order, ties to the lower index) */
    double c[3] = {0, 0, 0};
    for (size_t i = 0; i < occ; i++) hs__v3_add(c, &P[3 * rep[i]], c);
    for (int k = 0; k < 3; k++) c[k] /= (double)occ;
    size_t seed = 0;
    double bd = DBL_MAX;
    for (size_t i = 0; i < occ; i++) {
        double e[3];
        hs__v3_sub(&P[3 * rep[i]], c, e);
        double d = hs__v3_dot(e, e);
        if (d < bd) { bd = d; seed = i; }
    }

    /* uniform grid over the points (cells >= 2 h, at most ~4 occ cells) */
    double mn[3] = {DBL_MAX, DBL_MAX, DBL_MAX}, mx[3] = {-DBL_MAX, -DBL_MAX, -DBL_MAX};
    for (size_t i = 0; i < occ; i++)
        for (int k = 0; k < 3; k++) {
            double v = P[3 * rep[i] + k];
            if (v < mn[k]) mn[k] = v;
            if (v > mx[k]) mx[k] = v;
        }
    double cs = 2 * h;
    int dim[3];
    for (;;) {
        double cells = 1;
        for (int k = 0; k < 3; k++) {
            double nk = floor((mx[k] - mn[k]) / cs) + 1;
            dim[k] = nk < 1e6 ? (int)nk : 1000000;
            cells *= nk;
        }
        if (cells <= 4.0 * (double)occ + 64) break;
        cs *= 1.5;
    }
    const double inv = 1.0 / cs;
    size_t ncell = (size_t)dim[0] * dim[1] * dim[2];
    cstart = hs__calloc(ncell + 1, sizeof(uint32_t), "subsample");
    if (!cstart) { st = HS_ERR_NO_MEMORY; goto out; }
    for (size_t i = 0; i < occ; i++) {
        size_t cell = 0;
        for (int k = 2; k >= 0; k--) {
            double t = (P[3 * rep[i] + k] - mn[k]) * inv;
            int ck = t <= 0 ? 0 : t >= dim[k] - 1 ? dim[k] - 1 : (int)t;
            cell = cell * (size_t)dim[k] + (size_t)ck;
        }
        pcell[i] = (uint32_t)cell;
        cstart[cell + 1]++;
    }
    for (size_t k = 0; k < ncell; k++) cstart[k + 1] += cstart[k];
    /* counting sort into cell order (stable: input order within a cell) */
    size_t cur = 0;
    for (size_t i = 0; i < occ; i++) {
        uint32_t pos = cstart[pcell[i]]++; /* cstart[k] -> end of k */
        orig[pos] = (uint32_t)i;
        memcpy(&Q[3 * (size_t)pos], &P[3 * rep[i]], 3 * sizeof(double));
        if (i == seed) cur = pos;
    }
    for (size_t k = ncell; k > 0; k--) cstart[k] = cstart[k - 1];
    cstart[0] = 0;
    for (size_t i = occ; i < L; i++) orig[i] = (uint32_t)i; /* padding: after every point */

    /* distances: DBL_MAX = not yet reached, -1 = taken, -2 = padding */
    for (size_t i = 0; i < L; i++) dist[i] = i < occ ? DBL_MAX : -2;
#define BETTER(a, b) (dist[a] > dist[b] || (dist[a] == dist[b] && orig[a] < orig[b]))
    for (size_t k = 0; k < m; k++) {
        sel[k] = rep[orig[cur]];
        const double far = dist[cur];
        dist[cur] = -1; /* taken */
        const double *q = &Q[3 * cur];
        if (far == DBL_MAX) { /* the first point: every distance changes */
            for (size_t i = 0; i < occ; i++) {
                if (dist[i] < 0) continue;
                const double *p = &Q[3 * i];
                double e0 = p[0] - q[0], e1 = p[1] - q[1], e2 = p[2] - q[2];
                double d = e0 * e0 + e1 * e1 + e2 * e2;
                if (d < dist[i]) dist[i] = d;
            }
            for (size_t i = 0; i < L; i++) tree[L + i] = (uint32_t)i;
            for (size_t i = L - 1; i >= 1; i--) {
                uint32_t a = tree[2 * i], b = tree[2 * i + 1];
                tree[i] = BETTER(a, b) ? a : b;
            }
        } else {
            const double R = sqrt(far) * (1 + 1e-9);
            int lo[3], hi[3];
            for (int j = 0; j < 3; j++) {
                double tol = 1e-9 * (fabs(q[j]) + fabs(mn[j]) + R + cs);
                double a = (q[j] - R - tol - mn[j]) * inv, b = (q[j] + R + tol - mn[j]) * inv;
                lo[j] = a <= 0 ? 0 : a >= dim[j] - 1 ? dim[j] - 1 : (int)a;
                hi[j] = b <= 0 ? 0 : b >= dim[j] - 1 ? dim[j] - 1 : (int)b;
            }
            /* the taken point's leaf */
            for (size_t t = (L + cur) >> 1; t >= 1; t >>= 1) {
                uint32_t a = tree[2 * t], b = tree[2 * t + 1];
                tree[t] = BETTER(a, b) ? a : b;
            }
            for (int z = lo[2]; z <= hi[2]; z++)
                for (int y = lo[1]; y <= hi[1]; y++) {
                    size_t row = ((size_t)z * dim[1] + y) * dim[0];
                    for (uint32_t i = cstart[row + lo[0]], e = cstart[row + hi[0] + 1]; i < e; i++) {
                        const double *p = &Q[3 * (size_t)i];
                        double e0 = p[0] - q[0], e1 = p[1] - q[1], e2 = p[2] - q[2];
                        double d = e0 * e0 + e1 * e1 + e2 * e2;
                        if (d < dist[i]) { /* never for a taken point (dist -1) */
                            dist[i] = d;
                            for (size_t t = (L + i) >> 1; t >= 1; t >>= 1) {
                                uint32_t ta = tree[2 * t], tb = tree[2 * t + 1];
                                uint32_t w = BETTER(ta, tb) ? ta : tb;
                                if (tree[t] == w && w != i) break; /* unchanged above */
                                tree[t] = w;
                            }
                        }
                    }
                }
        }
        cur = tree[1];
    }
#undef BETTER
out:
    free(Q); free(dist); free(tree); free(orig); free(cstart); free(pcell);
    return st;
}

/* hs__pp_subsample; before_fps (if not NULL) is called with the voxel
 * cells' points just before farthest-point sampling runs on them (not
 * called when it does not run: few points, or m > FPS_MAX_POINTS). */
static hs_status subsample(const double *P, size_t n, size_t m, size_t *sel, size_t *count,
                           void (*before_fps)(void *ctx, const size_t *rep, size_t occ), void *ctx) {
    *count = 0;
    if (n <= m) {
        for (size_t i = 0; i < n; i++) sel[i] = i;
        *count = n;
        return HS_OK;
    }
    if (m == 0) return HS_OK;
    double mn[3], mx[3];
    bbox(P, n, mn, mx);
    double ext = fmax(mx[0] - mn[0], fmax(mx[1] - mn[1], mx[2] - mn[2]));
    if (!(ext > 0)) { sel[0] = 0; *count = 1; return HS_OK; }
    int use_fps = m <= FPS_MAX_POINTS;
    double hmin = ext / (double)(KEY_MAX - 1);

    /* the hash starts with room for a few times m cells (the search stays
     * near m) and grows if a pass needs more: a frame's preprocessing
     * touches less fresh memory (page faults are a visible part of it) */
    vhash H;
    size_t *rep = NULL;
    double *repd = NULL;
    uint8_t *taken = NULL;
    hs_status st = vhash_init(&H, n < 4 * m + 64 ? n : 4 * m + 64);
    if (st != HS_OK) goto out;

    /* Search the cell size. occ(h) is roughly area / h^2 and decreasing. */
    double lo = hmin, hi = 2 * ext; /* occ(lo) largest, occ(hi) <= 8 */
    size_t hi_target = use_fps ? m + m / 4 : m, lo_target = use_fps ? m : (m * 9) / 10;
    double best_ge = hmin, best_le = hi; /* smallest occ >= m / largest occ <= m */
    size_t occ_ge = SIZE_MAX, occ_le = 0;
    double h = ext / sqrt((double)m);
    /* Every search pass records the cells' points for up to hi_target cells:
     * the pass that lands in the target is the one selected below, and its
     * points need no pass of their own. */
    rep = hs__scratch_alloc(hi_target, sizeof(size_t), 0, "subsample");
    repd = hs__scratch_alloc(hi_target, sizeof(double), 0, "subsample");
    if (!rep || !repd) { st = HS_ERR_NO_MEMORY; goto out; }
    double h_last = -1;
    size_t occ_last = 0;
    for (int it = 0; it < 40; it++) {
        if (!(h > lo && h < hi)) h = sqrt(lo * hi);
        size_t occ = voxel_pass(P, n, mn, mx, h, &H, rep, repd, hi_target);
        if (occ == SIZE_MAX) { st = HS_ERR_NO_MEMORY; goto out; }
        h_last = h;
        occ_last = occ;
        if (occ >= m && occ < occ_ge) { occ_ge = occ; best_ge = h; }
        if (occ <= m && occ > occ_le) { occ_le = occ; best_le = h; }
        if (occ >= lo_target && occ <= hi_target) break;
        if (occ > hi_target) lo = h; else hi = h;
        if (hi / lo < 1.0001) break;
        /* area model: occ * h^2 ~ const */
        h = h * sqrt((double)occ / (0.5 * (double)(lo_target + hi_target)));
    }
    if (use_fps && occ_ge == SIZE_MAX) { /* duplicates: fewer distinct cells than m */
        best_ge = hmin;
    }
    double hsel = use_fps ? best_ge : best_le;
    /* the occupancy at hsel is known from the search, except in the
     * duplicates case; a pass that finds more cells than room is redone */
    size_t rep_cap = use_fps ? (occ_ge != SIZE_MAX ? occ_ge : m) : (occ_le > 0 ? occ_le : m);
    size_t occ = occ_last;
    if (!(hsel == h_last && occ_last <= hi_target)) { /* not the last pass's size */
        for (;;) {
            hs__scratch_free(rep);
            hs__scratch_free(repd);
            rep = hs__scratch_alloc(rep_cap, sizeof(size_t), 0, "subsample");
            repd = hs__scratch_alloc(rep_cap, sizeof(double), 0, "subsample");
            if (!rep || !repd) { st = HS_ERR_NO_MEMORY; goto out; }
            occ = voxel_pass(P, n, mn, mx, hsel, &H, rep, repd, rep_cap);
            if (occ == SIZE_MAX) { st = HS_ERR_NO_MEMORY; goto out; }
            if (occ <= rep_cap) break;
            rep_cap = occ;
        }
    }

    if (!use_fps || occ <= m) {
        size_t k = occ < m ? occ : m;
        memcpy(sel, rep, k * sizeof(size_t));
        *count = k;
    } else {
        if (before_fps) before_fps(ctx, rep, occ);
        st = fps(P, rep, occ, hsel, m, sel);
        if (st != HS_OK) goto out;
        *count = m;
    }
    /* into input order: the indices are distinct and < n, so a flag per
     * point sorts them in O(n) (qsort's comparisons cost more than the
     * voxel pass) */
    taken = hs__scratch_alloc(n, 1, 1, "subsample");
    if (!taken) { st = HS_ERR_NO_MEMORY; goto out; }
    for (size_t k = 0; k < *count; k++) taken[sel[k]] = 1;
    for (size_t i = 0, k = 0; i < n; i++)
        if (taken[i]) sel[k++] = i;
out:
    vhash_free(&H);
    hs__scratch_free(rep);
    hs__scratch_free(repd);
    hs__scratch_free(taken);
    return st;
}

hs_status hs__pp_subsample(const double *P, size_t n, size_t m, size_t *sel, size_t *count) {
    return subsample(P, n, m, sel, count, NULL, NULL);
}

/* ---- image frames ---------------------------------------------------------- */

static hs_status empty(const char *name, const char *why) {
    return hs__error(HS_ERR_NUMERIC, "%s: empty frame: %s", name, why);
}

/* The largest 4-connected component of the pixels with seg[] != 0 in a
 * bw x bh box (row stride ss), in place: other pixels are set to 0. Ties:
 * the component met first in row-major order. Labels live in a copy with a
 * one-pixel empty border, so neighbours need no bounds checks. */
static hs_status largest_component(uint8_t *seg, size_t ss, int bw, int bh) {
    const size_t pw = (size_t)bw + 2, B = pw * ((size_t)bh + 2);
    int32_t *label = hs__scratch_alloc(B, sizeof(int32_t), 1, "components"); /* 0 background, -1 unvisited */
    int32_t *queue = hs__scratch_alloc((size_t)bw * bh, sizeof(int32_t), 0, "components");
    if (!label || !queue) { hs__scratch_free(label); hs__scratch_free(queue); return HS_ERR_NO_MEMORY; }
    for (int y = 0; y < bh; y++) {
        const uint8_t *srow = seg + (size_t)y * ss;
        int32_t *lrow = label + (size_t)(y + 1) * pw + 1;
        for (int x = 0; x < bw; x++) lrow[x] = -(int32_t)(srow[x] != 0);
    }
    const int32_t off[4] = {-1, 1, -(int32_t)pw, (int32_t)pw};
    int32_t nl = 0, best = 0;
    size_t best_size = 0;
    for (int y = 0; y < bh; y++)
        for (int x = 0; x < bw; x++) {
            int32_t s0 = (int32_t)((size_t)(y + 1) * pw + 1 + x);
            if (label[s0] != -1) continue;
            nl++;
            size_t qh = 0, qt = 0;
            queue[qt++] = s0;
            label[s0] = nl;
            while (qh < qt) {
                int32_t i = queue[qh++];
                for (int k = 0; k < 4; k++) {
                    int32_t j = i + off[k];
                    if (label[j] == -1) { label[j] = nl; queue[qt++] = j; }
                }
            }
            if (qt > best_size) { best_size = qt; best = nl; }
        }
    for (int y = 0; y < bh; y++) {
        uint8_t *srow = seg + (size_t)y * ss;
        const int32_t *lrow = label + (size_t)(y + 1) * pw + 1;
        for (int x = 0; x < bw; x++) srow[x] = (uint8_t)(lrow[x] == best && best != 0);
    }
    hs__scratch_free(label);
    hs__scratch_free(queue);
    return HS_OK;
}

/* The continuity tests |dn scale - d scale| <= k tau(d scale) (k = 1, 2) as
 * exact integer intervals of dn: fl(dn * scale) is monotone in dn, so the dn
 * passing the floating-point test form [d - lo, d + hi]. Computed lazily per
 * depth value d in [dmin, dmax]. lo is capped at d - 1 so that dn = 0 (no
 * data) never passes. */
typedef struct {
    int32_t *t; /* 4 per d: lo1, hi1, lo2, hi2; lo1 = -1: not computed */
    unsigned dmin;
    double f, scale;
} cont_tab;

static int cont_pass(unsigned dn, double zz, double lim, double scale) {
    return fabs(dn * scale - zz) <= lim;
}
static const int32_t *cont_get(cont_tab *T, unsigned d) {
    int32_t *e = &T->t[4 * (size_t)(d - T->dmin)];
    if (e[0] >= 0) return e;
    const double scale = T->scale, zz = d * scale, tau = hs__pp_jump_threshold(zz, T->f, scale);
    for (int k = 1; k <= 2; k++) {
        const double lim = tau * k; /* == 2 * tau for k = 2 */
        double est = lim / scale;
        long hmax = 65535 - (long)d, lmax = (long)d - 1;
        long hi = est < (double)hmax ? (long)est : hmax, lo = est < (double)lmax ? (long)est : lmax;
        if (hi < 0) hi = 0;
        if (lo < 0) lo = 0;
        while (hi < hmax && cont_pass(d + (unsigned)hi + 1, zz, lim, scale)) hi++;
        while (hi > 0 && !cont_pass(d + (unsigned)hi, zz, lim, scale)) hi--;
        while (lo < lmax && cont_pass(d - (unsigned)lo - 1, zz, lim, scale)) lo++;
        while (lo > 0 && !cont_pass(d - (unsigned)lo, zz, lim, scale)) lo--;
        e[2 * (k - 1)] = (int32_t)lo;
        e[2 * (k - 1) + 1] = (int32_t)hi;
    }
    return e;
}
/* dn within [d - lo, d + hi] */
#define CONT(dn, d, lo, hi) ((uint32_t)((int32_t)(dn) - (int32_t)(d) + (lo)) <= (uint32_t)((lo) + (hi)))

/* ax[] (increasing) index range [*a, *b] with lo <= ax[i] <= hi. */
static void table_range(const double *ax, int n, double lo, double hi, int *a, int *b) {
    int i = 0, j = n - 1;
    while (i < n && ax[i] < lo) i++;
    while (j >= 0 && ax[j] > hi) j--;
    *a = i;
    *b = j;
}

/* The wrist plane: with the wrist keypoint and others, points farther than
 * HS__WRIST_CUT behind the wrist (against the direction from the wrist to
 * the other keypoints' centroid, which runs into the hand) are forearm, not
 * hand: the model ends a little past the wrist. Returns 0 if there is no
 * wrist keypoint (no cut). */
#define HS__WRIST_CUT 0.025
static int wrist_plane(const double *kp, const int32_t *present, double *wrist, double *dir) {
    if (!present[0]) return 0;
    double c[3] = {0, 0, 0};
    int n = 0;
    for (int j = 1; j < HS_NUM_JOINTS; j++)
        if (present[j]) { hs__v3_add(c, &kp[3 * j], c); n++; }
    if (n == 0) return 0;
    for (int k = 0; k < 3; k++) { wrist[k] = kp[k]; dir[k] = c[k] / n - kp[k]; }
    double len = hs__v3_norm(dir);
    if (!(len > 1e-6)) return 0;
    for (int k = 0; k < 3; k++) dir[k] /= len;
    return 1;
}

/* What segmentation knows before any pixel: the depth range as raw values
 * [dlo, dhi] (exactly those d with depth_min <= d * scale <= depth_max),
 * whether keypoints or a mask segment, the keypoints' centroid, band (raw
 * [qlo, qhi], the depth range within [min keypoint z - band, max + band])
 * and wrist cut, and the search box [U0, U1] x [V0, V1]: the whole frame,
 * or with keypoints the image of the box around the sphere |P - c| <=
 * radius within the band (enlarged by a margin, so that every pixel
 * passing the test lies inside it; U1 < U0: nothing can pass). */
typedef struct {
    unsigned dlo, dhi, qlo, qhi;
    int use_kp, use_mask, cut;
    double c[3], wr[3], wd[3];
    int U0, U1, V0, V1;
} pp_search;

void hs__pp_depth_bounds(double scale, double depth_min, double depth_max, unsigned *dlo, unsigned *dhi) {
    double lo_d = ceil(depth_min / scale), hi_d = floor(depth_max / scale);
    /* into [1, 65536] and [0, 65535] first: beyond 2^53 a step of 1 is lost
     * to rounding and the loops below would never end (a sidecar's tiny
     * depth_scale; found by fuzz_scan_json_png) */
    if (!(lo_d >= 1)) lo_d = 1;
    if (lo_d > 65536) lo_d = 65536;
    if (!(hi_d <= 65535)) hi_d = 65535;
    if (hi_d < 0) hi_d = 0;
    while (lo_d > 1 && (lo_d - 1) * scale >= depth_min) lo_d--;
    while (lo_d <= 65535 && lo_d * scale < depth_min) lo_d++;
    while (hi_d < 65535 && (hi_d + 1) * scale <= depth_max) hi_d++;
    while (hi_d >= 1 && hi_d * scale > depth_max) hi_d--;
    *dlo = (unsigned)lo_d;
    *dhi = (unsigned)hi_d;
}

static void search_setup(const hs__depth_frame *f, const hs__pp_params *p, const double *ax, const double *ay,
                         pp_search *S) {
    const double scale = f->depth_scale;
    const int w = f->w, h = f->h;
    memset(S, 0, sizeof *S);
    hs__pp_depth_bounds(scale, p->depth_min, p->depth_max, &S->dlo, &S->dhi);
    const unsigned dlo = S->dlo, dhi = S->dhi;
    S->use_kp = f->keypoints && !f->mask && !p->keep_all;
    S->use_mask = f->mask && !p->keep_all;
    S->cut = S->use_kp && wrist_plane(f->keypoints, f->present, S->wr, S->wd);
    double *c = S->c;
    unsigned klo = 0, khi = 0;
    if (S->use_kp) {
        double kzmin = DBL_MAX, kzmax = -DBL_MAX;
        int nk = 0;
        for (int j = 0; j < HS_NUM_JOINTS; j++)
            if (f->present[j]) {
                hs__v3_add(c, &f->keypoints[3 * j], c);
                kzmin = fmin(kzmin, f->keypoints[3 * j + 2]);
                kzmax = fmax(kzmax, f->keypoints[3 * j + 2]);
                nk++;
            }
        for (int k = 0; k < 3; k++) c[k] /= nk;
        /* both clamped to the 16-bit range before the conversion: with a tiny
         * depth_scale the quotients exceed any unsigned (fuzz_scan_json_png,
         * corpus regress_keypoint_depth_overflow) */
        double a = fmin(fmax((kzmin - p->band) / scale, 0), 65536), b = fmin((kzmax + p->band) / scale, 65535);
        klo = (unsigned)ceil(a);
        khi = b < 0 ? 0 : (unsigned)floor(b);
    }
    S->qlo = klo > dlo ? klo : dlo;
    S->qhi = khi < dhi ? khi : dhi;
    S->U0 = 0; S->U1 = w - 1; S->V0 = 0; S->V1 = h - 1;
    if (S->use_kp) {
        const double rr = p->radius * (1 + 1e-6) + 1e-6;
        double zl = fmax(S->qlo * scale, c[2] - rr), zh = fmin(S->qhi * scale, c[2] + rr);
        if (S->qlo > S->qhi || !(zl <= zh) || !(zl > 0)) { S->U1 = -1; S->V1 = -1; }
        else {
            double xl = fmin((c[0] - rr) / zl, (c[0] - rr) / zh), xh = fmax((c[0] + rr) / zl, (c[0] + rr) / zh);
            double yl = fmin((c[1] - rr) / zl, (c[1] - rr) / zh), yh = fmax((c[1] + rr) / zl, (c[1] + rr) / zh);
            table_range(ax, w, xl - 1e-9 * (1 + fabs(xl)), xh + 1e-9 * (1 + fabs(xh)), &S->U0, &S->U1);
            table_range(ay, h, yl - 1e-9 * (1 + fabs(yl)), yh + 1e-9 * (1 + fabs(yh)), &S->V0, &S->V1);
        }
    }
}

int hs__pp_rows_below_box(const hs__depth_frame *f, const hs__pp_params *p) {
    double *ax = hs__alloc((size_t)f->w, sizeof(double), "tables");
    double *ay = hs__alloc((size_t)f->h, sizeof(double), "tables");
    int below = 0;
    if (ax && ay) {
        for (int u = 0; u < f->w; u++) ax[u] = (u - f->cx) / f->fx;
        for (int v = 0; v < f->h; v++) ay[v] = (v - f->cy) / f->fy;
        pp_search S;
        search_setup(f, p, ax, ay, &S);
        if (S.use_kp && S.U0 <= S.U1 && S.V0 <= S.V1) below = f->h - 1 - S.V1;
    }
    free(ax);
    free(ay);
    return below;
}

/* Step 6 for an image frame: the normal at candidate ci, from the valid
 * pixels of its 5x5 window continuous with the centre (tau for the
 * 8-neighbours, 2 tau for the outer ring). */
typedef struct {
    const uint16_t *E;
    size_t EW;
    int u0, v0, w;
    const size_t *cand;
    const double *cp, *ax, *ay;
    double scale;
    cont_tab *T; /* filled lazily: one thread at a time */
} nrm_ctx;

static void depth_normal(const nrm_ctx *c, size_t ci, double *n) {
    const size_t i = c->cand[ci];
    const double *P = &c->cp[3 * ci];
    const int u = (int)(i % (size_t)c->w), v = (int)(i / (size_t)c->w);
    const size_t e = (size_t)(v - c->v0 + 2) * c->EW + (size_t)(u - c->u0 + 2);
    const unsigned d = c->E[e];
    const int32_t *t = cont_get(c->T, d);
    pca_acc acc;
    memset(&acc, 0, sizeof acc);
    for (int dv = -2; dv <= 2; dv++) {
        int vv = v + dv;
        const uint16_t *er = &c->E[e + (ptrdiff_t)dv * (ptrdiff_t)c->EW];
        for (int du = -2; du <= 2; du++) {
            unsigned dn = er[du];
            int ring = abs(du) > abs(dv) ? abs(du) : abs(dv);
            const int32_t lo = t[ring == 2 ? 2 : 0], hi = t[ring == 2 ? 3 : 1];
            if (!CONT(dn, d, lo, hi)) continue;
            int uu = u + du;
            double zn = dn * c->scale;
            double q[3] = {c->ax[uu] * zn - P[0], c->ay[vv] * zn - P[1], zn - P[2]};
            pca_add(&acc, q);
        }
    }
    pca_normal(&acc, P, n);
}

/* While farthest-point sampling picks among the voxel cells' points, a
 * second thread computes the normals of all of them (~10 % more than are
 * kept, in parallel instead of after). */
typedef struct {
    nrm_ctx nc;
    size_t *rep;  /* the cells' points (candidate indices), copied */
    double *nrm;  /* 3 per cell */
    size_t occ;
    int running;  /* the thread was started (join it) */
    pthread_t thread;
} nrm_job;

static void *nrm_job_run(void *arg) {
    nrm_job *j = arg;
    for (size_t k = 0; k < j->occ; k++) depth_normal(&j->nc, j->rep[k], &j->nrm[3 * k]);
    return NULL;
}

static void nrm_job_start(void *arg, const size_t *rep, size_t occ) {
    nrm_job *j = arg;
    j->rep = hs__scratch_alloc(occ, sizeof(size_t), 0, "normals");
    j->nrm = hs__scratch_alloc(occ, 3 * sizeof(double), 0, "normals");
    if (!j->rep || !j->nrm) return; /* the normals are then computed after */
    memcpy(j->rep, rep, occ * sizeof(size_t));
    j->occ = occ;
    j->running = pthread_create(&j->thread, NULL, nrm_job_run, j) == 0;
    if (!j->running) j->occ = 0; /* none computed: the caller computes them */
}

/* The counts of step 1: pixels with depth data and within the depth range,
 * over rows [0, rows). */
typedef struct {
    size_t raw, inrange;
    int rows; /* counted so far */
    int pad_;
    uint16_t lo16, span16;
    int any_range; /* dlo <= dhi */
} pp_counts;

/* Counts the rows up to k (after waiting for them), and past k up to
 * k_max those already decoded; 0 if the decode failed. */
static int count_rows_upto(const hs__depth_frame *f, pp_counts *c, int k, int k_max) {
    if (k <= c->rows) return 1;
    if (f->wait_rows) {
        int got = f->wait_rows(f->wait_ctx, k);
        if (got < k) return 0;
        k = got < k_max ? got : k_max;
    }
    const int w = f->w;
    for (int v = c->rows; v < k; v++) {
        const uint16_t *row = f->depth + (size_t)v * w;
        uint32_t nr = 0, ni = 0;
        for (int u = 0; u < w; u++) {
            uint16_t d = row[u];
            nr += d != 0;
            ni += (uint16_t)(d - c->lo16) <= c->span16;
        }
        c->raw += nr;
        c->inrange += c->any_range ? ni : 0;
    }
    c->rows = k;
    return 1;
}
static int count_rows(const hs__depth_frame *f, pp_counts *c, int k) { return count_rows_upto(f, c, k, k); }

/* The errors of complete counts, recorded; 0 if none. */
static int counts_error(const char *name, const pp_counts *c, const hs__pp_params *p) {
    if (c->raw == 0) {
        empty(name, "no pixel has depth data (all zero)");
        return 1;
    }
    if (c->inrange == 0) {
        hs__error(HS_ERR_NUMERIC, "%s: empty frame: none of %zu pixels with depth lies in [%g, %g] m",
                  name, c->raw, p->depth_min, p->depth_max);
        return 1;
    }
    return 0;
}

/* Order a and b (a <= b) without a branch: the compare-exchange of a
 * sorting network, which compilers turn into conditional moves. */
#define PP_CSWAP(a, b)                          \
    do {                                        \
        const unsigned lo_ = a < b ? a : b;     \
        const unsigned hi_ = a < b ? b : a;     \
        a = lo_;                                \
        b = hi_;                                \
    } while (0)

/* The sum of the 4th and 5th smallest of 8 values (twice their median):
 * Batcher's odd-even merge sort of 8, less the comparators that cannot
 * move those two. Most candidates are inside the hand with all 8
 * neighbours; an insertion sort's data-dependent branches cost them ~70 ns
 * each (0.65 ms of a frame's 9200 candidates), this ~10. */
static unsigned median8_x2(unsigned a0, unsigned a1, unsigned a2, unsigned a3, unsigned a4, unsigned a5,
                           unsigned a6, unsigned a7) {
    PP_CSWAP(a0, a1); PP_CSWAP(a2, a3); PP_CSWAP(a4, a5); PP_CSWAP(a6, a7);
    PP_CSWAP(a0, a2); PP_CSWAP(a1, a3); PP_CSWAP(a4, a6); PP_CSWAP(a5, a7);
    PP_CSWAP(a1, a2); PP_CSWAP(a5, a6);
    PP_CSWAP(a0, a4); PP_CSWAP(a1, a5); PP_CSWAP(a2, a6); PP_CSWAP(a3, a7);
    PP_CSWAP(a2, a4); PP_CSWAP(a3, a5);
    PP_CSWAP(a3, a4);
    (void)a0; (void)a1; (void)a2; (void)a5; (void)a6; (void)a7;
    return a3 + a4;
}
#undef PP_CSWAP

/* Where the subsampler looks for each candidate pixel (the pixels of seg in
 * row-major order, as the candidates are listed): back-projected at the
 * median raw depth of its 8-neighbours that are candidates too (seg, the
 * search box at U0, V0 with row stride SW; the candidates lie in [u0, u1] x
 * [v0, v1]); the mean of the two middle
 * values for an even count; its own depth without such neighbours. Why: a
 * choice made on the pixel's own depth selects its noise. One point per
 * occupied voxel cell then over-represents the pixels the noise moved out
 * of the surface's cells, most where that side is empty space: behind the
 * silhouettes, into the fingers. The chosen points' own depths are what
 * the scan keeps. On 24 synthetic frames, depth error of the kept points
 * against the clean render (mm, front-facing sd / 60-70 degrees mean):
 * every pixel 1.31 / +0.01, chosen by their own depth 1.97 / +0.21, by
 * their neighbours' 1.34 / -0.03 (docs/learning.md, "Subsampling noisy
 * scans"). */
static void neighbour_positions(const uint16_t *D, int w, double scale, const double *ax, const double *ay,
                                const uint8_t *seg, int U0, int V0, size_t SW, int u0, int u1, int v0, int v1,
                                double *cs) {
    size_t q = 0;
    for (int v = v0; v <= v1; v++) {
        const size_t sr = (size_t)(v - V0) * SW, dr = (size_t)v * w; /* row starts in seg and D */
        const int rows_in = v > v0 && v < v1;
        for (int u = u0; u <= u1; u++) {
            const size_t si = sr + (size_t)(u - U0), di = dr + (size_t)u;
            if (!seg[si]) continue;
            double zz;
            if (rows_in && u > u0 && u < u1 && seg[si - SW - 1] && seg[si - SW] && seg[si - SW + 1] &&
                seg[si - 1] && seg[si + 1] && seg[si + SW - 1] && seg[si + SW] && seg[si + SW + 1]) {
                /* inside: all 8 neighbours are candidates (the even count's mean of the middle two) */
                const size_t up = di - (size_t)w, dn = di + (size_t)w;
                zz = (double)median8_x2(D[up - 1], D[up], D[up + 1], D[di - 1], D[di + 1], D[dn - 1], D[dn],
                                        D[dn + 1]) * 0.5 * scale;
            } else {
                unsigned z[8];
                int nz = 0;
                for (int dv = -1; dv <= 1; dv++)
                    for (int du = -1; du <= 1; du++) {
                        const int uu = u + du, vv = v + dv;
                        if ((!du && !dv) || uu < u0 || uu > u1 || vv < v0 || vv > v1) continue;
                        if (!seg[(size_t)(vv - V0) * SW + (size_t)(uu - U0)]) continue;
                        unsigned d = D[(size_t)vv * w + uu];
                        int k = nz++;
                        for (; k > 0 && z[k - 1] > d; k--) z[k] = z[k - 1]; /* insertion: at most 8 */
                        z[k] = d;
                    }
                zz = nz == 0 ? D[di] * scale
                     : nz % 2 ? z[nz / 2] * scale
                              : (double)(z[nz / 2 - 1] + z[nz / 2]) * 0.5 * scale;
            }
            cs[3 * q] = ax[u] * zz;
            cs[3 * q + 1] = ay[v] * zz;
            cs[3 * q + 2] = zz;
            q++;
        }
    }
}

/* The decode of the rows failed: the decoder's finish reports why. */
static hs_status decode_failed(const char *name) {
    return hs__error(HS_ERR_FORMAT, "%s: the image could not be decoded", name);
}

hs_status hs__preprocess_depth(const hs__depth_frame *f, const hs__pp_params *p, const char *name,
                               hs__cloud *out, size_t *num_raw) {
    memset(out, 0, sizeof *out);
    *num_raw = 0;
    const int w = f->w, h = f->h;
    const uint16_t *D = f->depth;
    const double scale = f->depth_scale;
    hs_status st = HS_OK;
    uint8_t *seg = NULL;
    uint16_t *E = NULL, *K = NULL;
    cont_tab T = {NULL, 0, 0, 0};
    double *ax = hs__alloc((size_t)w, sizeof(double), "tables");
    double *ay = hs__alloc((size_t)h, sizeof(double), "tables");
    size_t *cand = NULL, *sel = NULL;
    double *cp = NULL, *cs = NULL;
    nrm_job job;
    memset(&job, 0, sizeof job);
    if (!ax || !ay) { st = HS_ERR_NO_MEMORY; goto out; }
    for (int u = 0; u < w; u++) ax[u] = (u - f->cx) / f->fx;
    for (int v = 0; v < h; v++) ay[v] = (v - f->cy) / f->fy;
    const double fpix = fmin(f->fx, f->fy);

    /* 1. back-projection (the depth range as raw values) and 2. the search
     * box of segmentation */
    pp_search S;
    search_setup(f, p, ax, ay, &S);
    const unsigned dlo = S.dlo, dhi = S.dhi;
#define VALID(d) ((unsigned)(d) >= dlo && (unsigned)(d) <= dhi)
    const int use_kp = S.use_kp, use_mask = S.use_mask, cut = S.cut;
    const double *c = S.c, *wr = S.wr, *wd = S.wd, r2 = p->radius * p->radius;
    /* The counts over the whole frame (vectorizable), row by row as the rows
     * arrive: with a decode in progress (f->wait_rows) everything below waits
     * for the rows it reads, and the counts of the rows past the hand are
     * made last, while those rows decode. Their two errors come before any
     * other "empty frame" (as if counted first): EMPTY() completes them. */
    pp_counts rc = {0, 0, 0, 0, dlo <= dhi ? (uint16_t)dlo : (uint16_t)0,
                    dlo <= dhi ? (uint16_t)(dhi - dlo) : (uint16_t)0, dlo <= dhi};
#define COUNT_TO(k)                                                                       \
    do {                                                                                  \
        if (!count_rows(f, &rc, (k))) { st = decode_failed(name); goto out; }             \
    } while (0)
#define EMPTY(why)                                                                        \
    do {                                                                                  \
        COUNT_TO(h);                                                                      \
        st = counts_error(name, &rc, p) ? HS_ERR_NUMERIC : empty(name, (why));            \
        goto out;                                                                         \
    } while (0)
    if (!f->wait_rows) {
        COUNT_TO(h);
        if (counts_error(name, &rc, p)) { st = HS_ERR_NUMERIC; goto out; }
    }

    /* 2. segmentation, inside the search box */
    const int U0 = S.U0, U1 = S.U1, V0 = S.V0, V1 = S.V1;
    const unsigned qlo = S.qlo, qspan = S.qhi - S.qlo; /* qspan used only when qlo <= qhi */
    if (U1 < U0 || V1 < V0) EMPTY("no pixel is left after hand segmentation");
    /* seg: the search box, row stride SW; (u, v) at SEG(u, v) */
    const size_t SW = (size_t)(U1 - U0 + 1);
    seg = hs__scratch_alloc(SW, (size_t)(V1 - V0 + 1), 0, "segmentation");
    if (!seg) { st = HS_ERR_NO_MEMORY; goto out; }
#define SEG(u, v) seg[(size_t)((v) - V0) * SW + (size_t)((u) - U0)]
    int u0 = w, u1 = -1, v0 = h, v1 = -1;
    for (int v = V0; v <= V1; v++) {
        /* rows in blocks (each wait for the decoder is a sleep and a
         * wake-up, tens of microseconds), and every row decoded by then */
        if (v >= rc.rows && !count_rows_upto(f, &rc, v + WAIT_ROWS <= V1 + 1 ? v + WAIT_ROWS : V1 + 1, V1 + 1)) {
            st = decode_failed(name);
            goto out;
        }
        const uint16_t *row = D + (size_t)v * w;
        const uint8_t *mrow = use_mask ? f->mask + (size_t)v * w : NULL;
        uint8_t *srow = &SEG(U0, v);
        int any = 0;
        for (int u = U0; u <= U1; u++) {
            unsigned d = row[u];
            int s;
            if (use_kp) { /* VALID(d) && klo <= d <= khi && within the sphere */
                s = d - qlo <= qspan;
                if (s) {
                    double zz = d * scale, X = ax[u] * zz, Y = ay[v] * zz;
                    double e0 = X - c[0], e1 = Y - c[1], e2 = zz - c[2];
                    s = e0 * e0 + e1 * e1 + e2 * e2 <= r2;
                    if (s && cut)
                        s = (X - wr[0]) * wd[0] + (Y - wr[1]) * wd[1] + (zz - wr[2]) * wd[2] >= -HS__WRIST_CUT;
                }
            } else {
                s = VALID(d);
                if (s && use_mask) s = mrow[u] != 0;
            }
            srow[u - U0] = (uint8_t)s;
            if (s) {
                if (u < u0) u0 = u;
                if (u > u1) u1 = u;
                any = 1;
            }
        }
        if (any) {
            if (v < v0) v0 = v;
            v1 = v;
        }
    }
    if (u1 < 0) EMPTY("no pixel is left after hand segmentation");
    const int bw = u1 - u0 + 1, bh = v1 - v0 + 1;
    COUNT_TO(v1 + 3 < h ? v1 + 3 : h); /* E's rows */

    /* E: the depth of the valid pixels of the box [u0-2, u1+2] x [v0-2, v1+2]
     * (0 elsewhere, also outside the frame); stride EW, (u, v) at EI(u, v) */
    const size_t EW = (size_t)bw + 4;
    E = hs__scratch_alloc(EW * ((size_t)bh + 4), sizeof(uint16_t), 1, "segmentation");
    if (!E) { st = HS_ERR_NO_MEMORY; goto out; }
#define EI(u, v) ((size_t)((v) - v0 + 2) * EW + (size_t)((u) - u0 + 2))
    unsigned dmin = 65535, dmax = 0;
    for (int v = v0 - 2 < 0 ? 0 : v0 - 2; v <= v1 + 2 && v < h; v++)
        for (int u = u0 - 2 < 0 ? 0 : u0 - 2; u <= u1 + 2 && u < w; u++) {
            unsigned d = D[(size_t)v * w + u];
            if (VALID(d)) {
                E[EI(u, v)] = (uint16_t)d;
                if (d < dmin) dmin = d;
                if (d > dmax) dmax = d;
            }
        }
    T.dmin = dmin;
    T.f = fpix;
    T.scale = scale;
    T.t = hs__alloc((size_t)(dmax - dmin + 1), 4 * sizeof(int32_t), "continuity");
    if (!T.t) { st = HS_ERR_NO_MEMORY; goto out; }
    memset(T.t, 0xff, (size_t)(dmax - dmin + 1) * 4 * sizeof(int32_t));

    if (!p->keep_all) {
        /* 2. (no mask) the largest connected component */
        if (!f->mask) {
            st = largest_component(&SEG(u0, v0), SW, bw, bh);
            if (st != HS_OK) goto out;
        }
        /* 3. flying pixels: K receives the depth of the survivors (0 elsewhere,
         * same layout as E) */
        K = hs__scratch_alloc(EW * ((size_t)bh + 4), sizeof(uint16_t), 1, "segmentation");
        if (!K) { st = HS_ERR_NO_MEMORY; goto out; }
        const ptrdiff_t ew = (ptrdiff_t)EW;
        const ptrdiff_t nb8[8] = {-ew - 1, -ew, -ew + 1, -1, 1, ew - 1, ew, ew + 1};
        for (int v = v0; v <= v1; v++)
            for (int u = u0; u <= u1; u++) {
                if (!SEG(u, v)) continue;
                size_t e = EI(u, v);
                unsigned d = E[e];
                const int32_t *t = cont_get(&T, d);
                const int32_t lo = t[0], hi = t[1];
                int cont = 0;
                for (int k = 0; k < 8; k++) cont += CONT(E[e + nb8[k]], d, lo, hi);
                if (cont >= 3) K[e] = (uint16_t)d;
            }
        /* 4. outliers: seg receives the result */
        for (int v = v0; v <= v1; v++)
            for (int u = u0; u <= u1; u++) {
                size_t e = EI(u, v);
                unsigned d = K[e];
                SEG(u, v) = 0;
                if (!d) continue;
                const int32_t *t = cont_get(&T, d);
                const int32_t lo = t[2], hi = t[3];
                int cnt = -1; /* the pixel itself passes */
                for (int dv = -2; dv <= 2 && cnt < MIN_NEIGHBOURS; dv++) {
                    const uint16_t *kr = &K[e + (ptrdiff_t)dv * ew];
                    for (int du = -2; du <= 2; du++) cnt += CONT(kr[du], d, lo, hi);
                }
                SEG(u, v) = cnt >= MIN_NEIGHBOURS;
            }
    }

    /* candidates, in row-major order */
    size_t nc = 0;
    for (int v = v0; v <= v1; v++)
        for (int u = u0; u <= u1; u++) nc += SEG(u, v) != 0;
    if (nc == 0) EMPTY("no point is left after flying-pixel and outlier removal");
    cand = hs__scratch_alloc(nc, sizeof(size_t), 0, "candidates");
    cp = hs__scratch_alloc(nc, 3 * sizeof(double), 0, "candidates");
    if (!cand || !cp) { st = HS_ERR_NO_MEMORY; goto out; }
    nc = 0;
    for (int v = v0; v <= v1; v++)
        for (int u = u0; u <= u1; u++) {
            if (!SEG(u, v)) continue;
            size_t i = (size_t)v * w + u;
            double zz = D[i] * scale;
            cand[nc] = i;
            cp[3 * nc] = ax[u] * zz;
            cp[3 * nc + 1] = ay[v] * zz;
            cp[3 * nc + 2] = zz;
            nc++;
        }

    /* 5. subsample, choosing by where each pixel's neighbours say it is */
    size_t m = p->keep_all ? nc : (size_t)p->max_points;
    size_t ns = 0;
    sel = hs__alloc(nc < m ? nc : m, sizeof(size_t), "subsample");
    if (!sel) { st = HS_ERR_NO_MEMORY; goto out; }
    const double *sp = cp; /* the positions the subsampler chooses by */
    if (nc > m) {
        cs = hs__scratch_alloc(nc, 3 * sizeof(double), 0, "candidates");
        if (!cs) { st = HS_ERR_NO_MEMORY; goto out; }
        neighbour_positions(D, w, scale, ax, ay, seg, U0, V0, SW, u0, u1, v0, v1, cs);
        sp = cs;
    }
    const nrm_ctx nctx = {E, EW, u0, v0, w, cand, cp, ax, ay, scale, &T};
    job.nc = nctx;
    st = subsample(sp, nc, m, sel, &ns, hs__scan_threaded ? nrm_job_start : NULL, &job);
    if (job.running) {
        pthread_join(job.thread, NULL);
        job.running = 0;
    }
    if (st != HS_OK) goto out;

    out->xyz = hs__alloc(ns, 3 * sizeof(double), "scan points");
    out->nrm = hs__alloc(ns, 3 * sizeof(double), "scan normals");
    if (!out->xyz || !out->nrm) { st = HS_ERR_NO_MEMORY; goto out; }
    out->n = ns;

    /* 6. normals: from the second thread's, else here */
    uint32_t *cell_of = job.occ ? hs__scratch_alloc(nc, sizeof(uint32_t), 1, "normals") : NULL;
    if (cell_of)
        for (size_t k = 0; k < job.occ; k++) cell_of[job.rep[k]] = (uint32_t)k + 1;
    for (size_t k = 0; k < ns; k++) {
        memcpy(&out->xyz[3 * k], &cp[3 * sel[k]], 3 * sizeof(double));
        if (cell_of && cell_of[sel[k]]) memcpy(&out->nrm[3 * k], &job.nrm[3 * (cell_of[sel[k]] - 1)], 3 * sizeof(double));
        else depth_normal(&nctx, sel[k], &out->nrm[3 * k]);
    }
    hs__scratch_free(cell_of);
    COUNT_TO(h); /* the rows past the hand */
    *num_raw = rc.raw;
#undef COUNT_TO
#undef EMPTY
#undef VALID
#undef SEG
#undef EI
out:
    hs__scratch_free(seg); hs__scratch_free(E); hs__scratch_free(K); free(T.t); free(ax); free(ay);
    hs__scratch_free(cand); free(sel); hs__scratch_free(cp); hs__scratch_free(cs);
    hs__scratch_free(job.rep); hs__scratch_free(job.nrm);
    if (st != HS_OK) hs__cloud_free(out);
    return st;
}

/* ---- point clouds ------------------------------------------------------------ */

/* A uniform grid over points: cells of size h, points sorted by cell. */
typedef struct {
    vhash H;
    double mn[3], inv;
    size_t *start; /* per cell, ncell + 1 */
    size_t *idx;   /* point indices grouped by cell */
} pgrid;

static hs_status pgrid_build(pgrid *g, const double *P, size_t n, double hcell) {
    memset(g, 0, sizeof *g);
    double mx[3];
    bbox(P, n, g->mn, mx);
    for (int k = 0; k < 3; k++) g->mn[k] -= 3 * hcell; /* room for the query ring */
    g->inv = 1.0 / hcell;
    HS_TRY(vhash_init(&g->H, n));
    uint32_t *cell = hs__alloc(n, sizeof(uint32_t), "point grid");
    if (!cell) return HS_ERR_NO_MEMORY;
    vhash_clear(&g->H);
    size_t nc = 0;
    for (size_t i = 0; i < n; i++) {
        uint32_t c[3];
        int fresh;
        size_t s = vhash_slot(&g->H, voxel_key(&P[3 * i], g->mn, g->inv, c), &fresh);
        if (s == SIZE_MAX) { free(cell); return HS_ERR_NO_MEMORY; }
        if (fresh) g->H.val[s] = (uint32_t)nc++;
        cell[i] = g->H.val[s];
    }
    g->start = hs__calloc(nc + 1, sizeof(size_t), "point grid");
    g->idx = hs__alloc(n, sizeof(size_t), "point grid");
    if (!g->start || !g->idx) { free(cell); return HS_ERR_NO_MEMORY; }
    for (size_t i = 0; i < n; i++) g->start[cell[i] + 1]++;
    for (size_t c = 0; c < nc; c++) g->start[c + 1] += g->start[c];
    size_t *fill = hs__alloc(nc + 1, sizeof(size_t), "point grid");
    if (!fill) { free(cell); return HS_ERR_NO_MEMORY; }
    memcpy(fill, g->start, (nc + 1) * sizeof(size_t));
    for (size_t i = 0; i < n; i++) g->idx[fill[cell[i]]++] = i;
    free(fill);
    free(cell);
    return HS_OK;
}

static void pgrid_free(pgrid *g) {
    vhash_free(&g->H);
    free(g->start);
    free(g->idx);
}

/* Range of points in the cell at integer coordinates c (or an empty one). */
static int pgrid_cell(pgrid *g, int64_t cx, int64_t cy, int64_t cz, size_t *b, size_t *e) {
    if (cx < 0 || cy < 0 || cz < 0 || cx > KEY_MAX || cy > KEY_MAX || cz > KEY_MAX) return 0;
    uint64_t key = (uint64_t)cx | (uint64_t)cy << 21 | (uint64_t)cz << 42;
    size_t mask = g->H.cap - 1, s = (size_t)((key * 0x9E3779B97F4A7C15ull) >> (64 - g->H.bits));
    while (g->H.stamp[s] == g->H.gen) {
        if (g->H.keys[s] == key) {
            *b = g->start[g->H.val[s]];
            *e = g->start[g->H.val[s] + 1];
            return 1;
        }
        s = (s + 1) & mask;
    }
    return 0;
}

/* Points within r of P (cells are r / sqrt(3) wide, so 2 rings). Calls
 * visit for each (other) point; stops early when visit returns non-zero.
 * own_first: P's own cell first, then the others. A search that stops
 * early (count_visit) then mostly stops there at a scanner's density; from
 * the far corner of the 5 x 5 x 5 cells it had visited a third of them
 * first (the outlier pass was two thirds of a 20000-point cloud's load).
 * Otherwise the cells in order, which fixes which 256 points the normals'
 * PCA takes (pca_visit). */
typedef int (*visit_fn)(void *ctx, const double *q);
/* The points of cell (cx, cy, cz) within r2 (squared) of P, self aside, to
 * fn; non-zero when fn asked to stop. */
static int pgrid_visit_cell(pgrid *g, int64_t cx, int64_t cy, int64_t cz, const double *P, const double *pts,
                            double r2, size_t self, visit_fn fn, void *ctx) {
    size_t b, e;
    if (!pgrid_cell(g, cx, cy, cz, &b, &e)) return 0;
    for (size_t k = b; k < e; k++) {
        size_t j = g->idx[k];
        if (j == self) continue;
        const double *q = &pts[3 * j];
        double e0 = q[0] - P[0], e1 = q[1] - P[1], e2 = q[2] - P[2];
        if (e0 * e0 + e1 * e1 + e2 * e2 <= r2 && fn(ctx, q)) return 1;
    }
    return 0;
}
static void pgrid_near(pgrid *g, const double *P, const double *pts, double r, size_t self, int own_first,
                       visit_fn fn, void *ctx) {
    uint32_t c[3];
    voxel_key(P, g->mn, g->inv, c);
    const int64_t x = c[0], y = c[1], z = c[2];
    double r2 = r * r;
    if (own_first && pgrid_visit_cell(g, x, y, z, P, pts, r2, self, fn, ctx)) return;
    for (int dz = -2; dz <= 2; dz++)
        for (int dy = -2; dy <= 2; dy++)
            for (int dx = -2; dx <= 2; dx++) {
                if (own_first && !dx && !dy && !dz) continue; /* visited first */
                if (pgrid_visit_cell(g, x + dx, y + dy, z + dz, P, pts, r2, self, fn, ctx)) return;
            }
}

typedef struct { int n; } count_ctx;
static int count_visit(void *ctx, const double *q) {
    (void)q;
    return ++((count_ctx *)ctx)->n >= MIN_NEIGHBOURS;
}
typedef struct { pca_acc acc; const double *P; } pca_ctx;
static int pca_visit(void *ctx, const double *q) {
    pca_ctx *c = ctx;
    double e[3];
    hs__v3_sub(q, c->P, e);
    pca_add(&c->acc, e);
    return c->acc.n >= 256;
}

/* Where the subsampler looks for each point of a cloud: the mean of the
 * other points within CLOUD_NEAR of it, its own position without any. The
 * reason is image frames' (neighbour_positions): choosing by a point's own
 * position selects its noise. On a convex surface more of the space a
 * point's noise can move it into lies outside, so one point per occupied
 * voxel cell prefers the points moved outwards, and fits came out fat
 * (docs/learning.md, "What bounds the lead"). The kept points keep their
 * own positions. 3 mm holds ~9 neighbours at the synthetic clouds' spacing
 * (20000 points over a hand and wrist); a sparser cloud's points keep more
 * of their own positions.
 *
 * The search: cells of CLOUD_NEAR, the points sorted by cell (z, then y,
 * then x), so a row of 3 cells is one run of the sorted array; for each of
 * the 9 rows around a point, its run's ends only move forward as the
 * points are visited in that order, so they are two cursors each. A hashed
 * grid's look-ups of every cell near each point cost 60-75 ms per 20000
 * points; this ~7, the ~240 candidates each point checks (bench_scan
 * --only cloud). */
#ifndef CLOUD_NEAR
#define CLOUD_NEAR 0.003
#endif
#define CLOUD_AXIS_MAX ((1u << 20) - 1) /* cells per axis, so x + 1 fits its 21 bits */

/* LSD radix sort of (key, value) by key, 16 bits a pass (keys < 2^63). */
static hs_status radix_sort_keys(uint64_t *K, uint32_t *V, size_t n) {
    uint64_t *K2 = hs__alloc(n, sizeof(uint64_t), "subsample");
    uint32_t *V2 = hs__alloc(n, sizeof(uint32_t), "subsample");
    size_t *cnt = hs__alloc(65536, sizeof(size_t), "subsample");
    if (!K2 || !V2 || !cnt) { free(K2); free(V2); free(cnt); return HS_ERR_NO_MEMORY; }
    for (int shift = 0; shift < 64; shift += 16) {
        memset(cnt, 0, 65536 * sizeof(size_t));
        for (size_t i = 0; i < n; i++) cnt[(K[i] >> shift) & 0xffff]++;
        if (cnt[K[0] >> shift & 0xffff] == n) continue; /* one digit: nothing moves */
        for (size_t d = 0, acc = 0; d < 65536; d++) { const size_t c = cnt[d]; cnt[d] = acc; acc += c; }
        for (size_t i = 0; i < n; i++) {
            const size_t o = cnt[(K[i] >> shift) & 0xffff]++;
            K2[o] = K[i];
            V2[o] = V[i];
        }
        memcpy(K, K2, n * sizeof(uint64_t));
        memcpy(V, V2, n * sizeof(uint32_t));
    }
    free(K2); free(V2); free(cnt);
    return HS_OK;
}

static uint64_t cloud_key(uint64_t x, uint64_t y, uint64_t z) { return x | y << 21 | z << 42; }

static hs_status cloud_neighbour_positions(const double *P, size_t n, double *cs) {
    double mn[3], mx[3];
    bbox(P, n, mn, mx);
    const double inv = 1.0 / CLOUD_NEAR;
    int fits = n <= UINT32_MAX; /* the sort's values */
    for (int k = 0; k < 3; k++) fits &= (mx[k] - mn[k]) * inv < CLOUD_AXIS_MAX;
    /* The options bound a cloud to 2 km across (depth_max <= 100 m, |x|, |y|
     * <= 10 depth_max: ~670000 cells); should that change, a wider cloud is
     * chosen by its positions as given rather than overflow the keys. */
    if (!fits) {
        memcpy(cs, P, n * 3 * sizeof(double));
        return HS_OK;
    }
    uint64_t *K = hs__alloc(n, sizeof(uint64_t), "subsample");
    uint32_t *I = hs__alloc(n, sizeof(uint32_t), "subsample");
    double *Q = hs__alloc(n, 3 * sizeof(double), "subsample");
    hs_status st = K && I && Q ? HS_OK : HS_ERR_NO_MEMORY;
    if (st == HS_OK) {
        for (size_t i = 0; i < n; i++) {
            uint64_t c[3];
            for (int k = 0; k < 3; k++) c[k] = (uint64_t)((P[3 * i + k] - mn[k]) * inv);
            K[i] = cloud_key(c[0], c[1], c[2]);
            I[i] = (uint32_t)i;
        }
        st = radix_sort_keys(K, I, n);
    }
    if (st == HS_OK) {
        /* the points in sorted order: each row's candidates are contiguous */
        for (size_t k = 0; k < n; k++) memcpy(&Q[3 * k], &P[3 * (size_t)I[k]], 3 * sizeof(double));
        const uint64_t M = (1u << 21) - 1;
        const double r2 = CLOUD_NEAR * CLOUD_NEAR;
        size_t lo[9] = {0}, hi[9] = {0};
        for (size_t s = 0; s < n; s++) {
            const uint64_t x = K[s] & M, y = K[s] >> 21 & M, z = K[s] >> 42;
            const double *p = &Q[3 * s];
            double sum[3] = {0, 0, 0};
            int cnt = 0;
            for (int r = 0; r < 9; r++) {
                const int dy = r % 3 - 1, dz = r / 3 - 1;
                if ((dy < 0 && y == 0) || (dz < 0 && z == 0)) continue; /* no such row */
                const uint64_t yy = y + (uint64_t)(int64_t)dy, zz = z + (uint64_t)(int64_t)dz;
                const uint64_t first = cloud_key(x > 0 ? x - 1 : 0, yy, zz), last = cloud_key(x + 1, yy, zz);
                while (lo[r] < n && K[lo[r]] < first) lo[r]++;
                if (hi[r] < lo[r]) hi[r] = lo[r];
                while (hi[r] < n && K[hi[r]] <= last) hi[r]++;
                for (size_t k = lo[r]; k < hi[r]; k++) {
                    const double *q = &Q[3 * k];
                    const double e0 = q[0] - p[0], e1 = q[1] - p[1], e2 = q[2] - p[2];
                    if (k != s && e0 * e0 + e1 * e1 + e2 * e2 <= r2) {
                        hs__v3_add(sum, q, sum);
                        cnt++;
                    }
                }
            }
            double *c = &cs[3 * (size_t)I[s]];
            if (cnt == 0) memcpy(c, p, 3 * sizeof(double));
            else
                for (int k = 0; k < 3; k++) c[k] = sum[k] / cnt;
        }
    }
    free(K); free(I); free(Q);
    return st;
}

hs_status hs__preprocess_cloud(const hs__cloud *in, const double *kp, const int32_t *present,
                               const hs__pp_params *p, const char *name, hs__cloud *out) {
    memset(out, 0, sizeof *out);
    hs_status st = HS_OK;
    if (in->n == 0) return empty(name, "the point cloud has no vertices");
    double *P = hs__alloc(in->n, 3 * sizeof(double), "cloud");
    size_t *orig = hs__alloc(in->n, sizeof(size_t), "cloud");
    size_t *sel = NULL;
    double *cs = NULL; /* the subsampler's positions */
    pgrid g;
    memset(&g, 0, sizeof g);
    if (!P || !orig) { st = HS_ERR_NO_MEMORY; goto out; }

    /* 1. range; 2. segmentation by keypoints */
    double c[3] = {0, 0, 0}, kzmin = DBL_MAX, kzmax = -DBL_MAX, wr[3] = {0, 0, 0}, wd[3] = {0, 0, 0};
    int use_kp = kp && !p->keep_all;
    const int cut = use_kp && wrist_plane(kp, present, wr, wd);
    if (use_kp) {
        int nk = 0;
        for (int j = 0; j < HS_NUM_JOINTS; j++)
            if (present[j]) {
                hs__v3_add(c, &kp[3 * j], c);
                kzmin = fmin(kzmin, kp[3 * j + 2]);
                kzmax = fmax(kzmax, kp[3 * j + 2]);
                nk++;
            }
        for (int k = 0; k < 3; k++) c[k] /= nk;
    }
    size_t n = 0, inrange = 0;
    double lat = 10 * p->depth_max;
    for (size_t i = 0; i < in->n; i++) {
        const double *x = &in->xyz[3 * i];
        if (!(x[2] >= p->depth_min && x[2] <= p->depth_max && fabs(x[0]) <= lat && fabs(x[1]) <= lat))
            continue;
        inrange++;
        if (use_kp) {
            if (x[2] < kzmin - p->band || x[2] > kzmax + p->band) continue;
            double e[3];
            hs__v3_sub(x, c, e);
            if (hs__v3_dot(e, e) > p->radius * p->radius) continue;
            if (cut) {
                hs__v3_sub(x, wr, e);
                if (hs__v3_dot(e, wd) < -HS__WRIST_CUT) continue;
            }
        }
        memcpy(&P[3 * n], x, 3 * sizeof(double));
        orig[n++] = i;
    }
    if (inrange == 0) {
        hs__error(HS_ERR_NUMERIC, "%s: empty frame: none of %zu points lies in depth [%g, %g] m", name,
                  in->n, p->depth_min, p->depth_max);
        st = HS_ERR_NUMERIC;
        goto out;
    }
    if (n == 0) { st = empty(name, "no point is left after hand segmentation"); goto out; }

    st = pgrid_build(&g, P, n, PLY_RADIUS / sqrt(3.0));
    if (st != HS_OK) goto out;

    /* 4. outliers */
    size_t nk = 0;
    if (!p->keep_all) {
        uint8_t *ok = hs__alloc(n, 1, "outliers");
        if (!ok) { st = HS_ERR_NO_MEMORY; goto out; }
        for (size_t i = 0; i < n; i++) {
            count_ctx cc = {0};
            pgrid_near(&g, &P[3 * i], P, PLY_RADIUS, i, 1, count_visit, &cc);
            ok[i] = cc.n >= MIN_NEIGHBOURS;
        }
        for (size_t i = 0; i < n; i++)
            if (ok[i]) {
                if (nk != i) { memmove(&P[3 * nk], &P[3 * i], 3 * sizeof(double)); orig[nk] = orig[i]; }
                nk++;
            }
        free(ok);
        if (nk == 0) { st = empty(name, "no point is left after outlier removal"); goto out; }
    } else {
        nk = n;
    }
    /* 5. subsample, choosing by where each point's neighbours say it is */
    size_t m = p->keep_all ? nk : (size_t)p->max_points, ns = 0;
    sel = hs__alloc(nk < m ? nk : m, sizeof(size_t), "subsample");
    if (!sel) { st = HS_ERR_NO_MEMORY; goto out; }
    const double *sp = P;
    if (nk > m) {
        cs = hs__alloc(nk, 3 * sizeof(double), "subsample");
        if (!cs) { st = HS_ERR_NO_MEMORY; goto out; }
        st = cloud_neighbour_positions(P, nk, cs);
        if (st != HS_OK) goto out;
        sp = cs;
    }
    st = hs__pp_subsample(sp, nk, m, sel, &ns);
    if (st != HS_OK) goto out;
    out->xyz = hs__alloc(ns, 3 * sizeof(double), "scan points");
    out->nrm = hs__alloc(ns, 3 * sizeof(double), "scan normals");
    if (!out->xyz || !out->nrm) { st = HS_ERR_NO_MEMORY; goto out; }
    out->n = ns;
    /* 6. normals, from the points that survived outlier removal */
    pgrid_free(&g);
    memset(&g, 0, sizeof g);
    st = pgrid_build(&g, P, nk, PLY_RADIUS / sqrt(3.0));
    if (st != HS_OK) goto out;
    for (size_t k = 0; k < ns; k++) {
        const double *x = &P[3 * sel[k]];
        double *nv = &out->nrm[3 * k];
        memcpy(&out->xyz[3 * k], x, 3 * sizeof(double));
        if (in->nrm) {
            const double *g0 = &in->nrm[3 * orig[sel[k]]];
            double l = hs__v3_norm(g0);
            if (l > 1e-12 && isfinite(l)) {
                nv[0] = g0[0] / l; nv[1] = g0[1] / l; nv[2] = g0[2] / l;
                continue;
            }
        }
        pca_ctx pc;
        memset(&pc, 0, sizeof pc);
        pc.P = x;
        double zero[3] = {0, 0, 0};
        pca_add(&pc.acc, zero);
        pgrid_near(&g, x, P, PLY_RADIUS, sel[k], 0, pca_visit, &pc);
        pca_normal(&pc.acc, x, nv);
    }
out:
    pgrid_free(&g);
    free(P); free(orig); free(sel); free(cs);
    if (st != HS_OK) hs__cloud_free(out);
    return st;
}
