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
 *     max_points cells. Entirely deterministic; the result is in input order.
 *  6. Normals. Image frames: PCA of the continuous valid pixels of the 5x5
 *     window (continuity tau scaled by the pixel distance); PLY frames
 *     without normals: PCA of the points within 1 cm. The normal is the
 *     eigenvector of the smallest eigenvalue, turned to face the camera
 *     (n . P < 0). With fewer than 3 neighbours the normal is the direction
 *     to the camera. PLY normals, when given, are normalized and kept as
 *     given (a zero one is estimated).
 * keep_all runs steps 1 and 6 only.
 */
#include "preprocess.h"

#include <float.h>
#include <stdlib.h>
#include <string.h>

#define PLY_RADIUS 0.01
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

/* Unit eigenvector of the smallest eigenvalue of a symmetric 3x3 matrix
 * (cyclic Jacobi). */
static void smallest_eigvec(const double C[6] /* xx xy xz yy yz zz */, double n[3]) {
    double a[3][3] = {{C[0], C[1], C[2]}, {C[1], C[3], C[4]}, {C[2], C[4], C[5]}};
    double V[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    for (int sweep = 0; sweep < 12; sweep++) {
        double off = fabs(a[0][1]) + fabs(a[0][2]) + fabs(a[1][2]);
        double scale = fabs(a[0][0]) + fabs(a[1][1]) + fabs(a[2][2]);
        if (off <= 1e-15 * scale || off == 0) break;
        for (int p = 0; p < 2; p++)
            for (int q = p + 1; q < 3; q++) {
                if (a[p][q] == 0) continue;
                double theta = (a[q][q] - a[p][p]) / (2 * a[p][q]);
                double t = (theta >= 0 ? 1 : -1) / (fabs(theta) + sqrt(theta * theta + 1));
                double c = 1 / sqrt(t * t + 1), s = t * c;
                for (int k = 0; k < 3; k++) { /* A = A J */
                    double akp = a[k][p], akq = a[k][q];
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for (int k = 0; k < 3; k++) { /* A = J^T A */
                    double apk = a[p][k], aqk = a[q][k];
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
                for (int k = 0; k < 3; k++) {
                    double vkp = V[k][p], vkq = V[k][q];
                    V[k][p] = c * vkp - s * vkq;
                    V[k][q] = s * vkp + c * vkq;
                }
            }
    }
    int m = 0;
    if (a[1][1] < a[m][m]) m = 1;
    if (a[2][2] < a[m][m]) m = 2;
    n[0] = V[0][m]; n[1] = V[1][m]; n[2] = V[2][m];
    double l = hs__v3_norm(n);
    if (l > 0) { n[0] /= l; n[1] /= l; n[2] /= l; }
}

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
    smallest_eigvec(C, n);
    if (!(hs__v3_norm(n) > 0.5)) { toward_camera(P, n); return; }
    if (hs__v3_dot(n, P) > 0) { n[0] = -n[0]; n[1] = -n[1]; n[2] = -n[2]; }
}

/* ---- voxel hashing --------------------------------------------------------- */

typedef struct {
    size_t cap; /* power of two */
    int bits;
    uint64_t *keys;
    uint32_t *stamp;
    uint32_t *val;
    uint32_t gen;
} vhash;

static hs_status vhash_init(vhash *H, size_t n) {
    memset(H, 0, sizeof *H);
    size_t cap = 16;
    int bits = 4;
    while (cap < 2 * n + 16) { cap <<= 1; bits++; }
    H->cap = cap;
    H->bits = bits;
    H->keys = hs__alloc(cap, sizeof(uint64_t), "voxel hash");
    H->stamp = hs__calloc(cap, sizeof(uint32_t), "voxel hash");
    H->val = hs__alloc(cap, sizeof(uint32_t), "voxel hash");
    if (!H->keys || !H->stamp || !H->val) return HS_ERR_NO_MEMORY;
    return HS_OK;
}
static void vhash_free(vhash *H) {
    free(H->keys); free(H->stamp); free(H->val);
    memset(H, 0, sizeof *H);
}
/* Slot of key; *fresh = 1 if newly inserted (val to be set by caller). */
static size_t vhash_slot(vhash *H, uint64_t key, int *fresh) {
    size_t mask = H->cap - 1, s = (size_t)((key * 0x9E3779B97F4A7C15ull) >> (64 - H->bits));
    while (H->stamp[s] == H->gen) {
        if (H->keys[s] == key) { *fresh = 0; return s; }
        s = (s + 1) & mask;
    }
    H->stamp[s] = H->gen;
    H->keys[s] = key;
    *fresh = 1;
    return s;
}
static void vhash_clear(vhash *H) {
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

/* Occupied voxels at cell size h; with rep/repd, the point nearest each
 * occupied cell's centre (rep[cell], cells numbered in order of first
 * occurrence). */
static size_t voxel_pass(const double *P, size_t n, const double *mn, double h, vhash *H, size_t *rep,
                         double *repd) {
    vhash_clear(H);
    double inv = 1.0 / h;
    size_t occ = 0;
    for (size_t i = 0; i < n; i++) {
        uint32_t c[3];
        uint64_t key = voxel_key(&P[3 * i], mn, inv, c);
        int fresh;
        size_t s = vhash_slot(H, key, &fresh);
        if (fresh) H->val[s] = (uint32_t)occ++;
        if (rep) {
            double d = 0;
            for (int k = 0; k < 3; k++) {
                double e = P[3 * i + k] - (mn[k] + (c[k] + 0.5) * h);
                d += e * e;
            }
            uint32_t v = H->val[s];
            if (fresh || d < repd[v]) { rep[v] = i; repd[v] = d; }
        }
    }
    return occ;
}

static int cmp_size(const void *a, const void *b) {
    size_t x = *(const size_t *)a, y = *(const size_t *)b;
    return x < y ? -1 : x > y;
}

hs_status hs__pp_subsample(const double *P, size_t n, size_t m, size_t *sel, size_t *count) {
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

    vhash H;
    hs_status st = vhash_init(&H, n);
    size_t *rep = hs__alloc(n, sizeof(size_t), "subsample");
    double *repd = hs__alloc(n, sizeof(double), "subsample");
    double *dist = NULL;
    if (st != HS_OK || !rep || !repd) { st = HS_ERR_NO_MEMORY; goto out; }

    /* Search the cell size. occ(h) is roughly area / h^2 and decreasing. */
    double lo = hmin, hi = 2 * ext; /* occ(lo) largest, occ(hi) <= 8 */
    size_t hi_target = use_fps ? m + m / 4 : m, lo_target = use_fps ? m : (m * 9) / 10;
    double best_ge = hmin, best_le = hi; /* smallest occ >= m / largest occ <= m */
    size_t occ_ge = SIZE_MAX, occ_le = 0;
    double h = ext / sqrt((double)m);
    for (int it = 0; it < 40; it++) {
        if (!(h > lo && h < hi)) h = sqrt(lo * hi);
        size_t occ = voxel_pass(P, n, mn, h, &H, NULL, NULL);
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
    size_t occ = voxel_pass(P, n, mn, hsel, &H, rep, repd);

    if (!use_fps || occ <= m) {
        size_t k = occ < m ? occ : m;
        memcpy(sel, rep, k * sizeof(size_t));
        *count = k;
    } else {
        /* farthest-point sampling of the occ representatives down to m */
        dist = hs__alloc(occ, sizeof(double), "subsample");
        if (!dist) { st = HS_ERR_NO_MEMORY; goto out; }
        double c[3] = {0, 0, 0};
        for (size_t i = 0; i < occ; i++) hs__v3_add(c, &P[3 * rep[i]], c);
        for (int k = 0; k < 3; k++) c[k] /= (double)occ;
        size_t cur = 0;
        double bd = DBL_MAX;
        for (size_t i = 0; i < occ; i++) {
            double e[3];
            hs__v3_sub(&P[3 * rep[i]], c, e);
            double d = hs__v3_dot(e, e);
            if (d < bd) { bd = d; cur = i; }
        }
        for (size_t i = 0; i < occ; i++) dist[i] = DBL_MAX;
        for (size_t k = 0; k < m; k++) {
            sel[k] = rep[cur];
            dist[cur] = -1; /* taken */
            const double *q = &P[3 * rep[cur]];
            size_t nxt = 0;
            double far = -1;
            for (size_t i = 0; i < occ; i++) {
                if (dist[i] < 0) continue;
                const double *p = &P[3 * rep[i]];
                double e0 = p[0] - q[0], e1 = p[1] - q[1], e2 = p[2] - q[2];
                double d = e0 * e0 + e1 * e1 + e2 * e2;
                if (d < dist[i]) dist[i] = d;
                if (dist[i] > far) { far = dist[i]; nxt = i; }
            }
            cur = nxt;
        }
        *count = m;
    }
    qsort(sel, *count, sizeof(size_t), cmp_size);
out:
    vhash_free(&H);
    free(rep);
    free(repd);
    free(dist);
    return st;
}

/* ---- image frames ---------------------------------------------------------- */

static hs_status empty(const char *name, const char *why) {
    return hs__error(HS_ERR_NUMERIC, "%s: empty frame: %s", name, why);
}

/* The largest 4-connected component of seg (values 1) inside the box
 * [u0, u1] x [v0, v1] (seg is 0 outside it), in place: other pixels are set
 * to 0. Ties: the component met first in row-major order. */
static hs_status largest_component(uint8_t *seg, int w, int u0, int u1, int v0, int v1) {
    const int bw = u1 - u0 + 1, bh = v1 - v0 + 1;
    size_t B = (size_t)bw * bh;
    int32_t *label = hs__calloc(B, sizeof(int32_t), "components");
    int32_t *queue = hs__alloc(B, sizeof(int32_t), "components");
    if (!label || !queue) { free(label); free(queue); return HS_ERR_NO_MEMORY; }
    int32_t nl = 0, best = 0;
    size_t best_size = 0;
#define SEG(b) seg[(size_t)(v0 + (b) / bw) * w + u0 + (b) % bw]
    for (size_t s = 0; s < B; s++) {
        if (!SEG(s) || label[s]) continue;
        nl++;
        size_t qh = 0, qt = 0;
        queue[qt++] = (int32_t)s;
        label[s] = nl;
        while (qh < qt) {
            int32_t i = queue[qh++];
            int u = i % bw, v = i / bw;
            int32_t nb[4] = {u > 0 ? i - 1 : -1, u < bw - 1 ? i + 1 : -1, v > 0 ? i - bw : -1,
                             v < bh - 1 ? i + bw : -1};
            for (int k = 0; k < 4; k++)
                if (nb[k] >= 0 && SEG(nb[k]) && !label[nb[k]]) {
                    label[nb[k]] = nl;
                    queue[qt++] = nb[k];
                }
        }
        if (qt > best_size) { best_size = qt; best = nl; }
    }
    for (size_t s = 0; s < B; s++)
        if (SEG(s) && label[s] != best) SEG(s) = 0;
#undef SEG
    free(label);
    free(queue);
    return HS_OK;
}

hs_status hs__preprocess_depth(const hs__depth_frame *f, const hs__pp_params *p, const char *name,
                               hs__cloud *out, size_t *num_raw) {
    memset(out, 0, sizeof *out);
    const int w = f->w, h = f->h;
    const size_t N = (size_t)w * h;
    const uint16_t *D = f->depth;
    const double scale = f->depth_scale;
    hs_status st = HS_OK;
    uint8_t *seg = hs__alloc(N, 1, "segmentation");
    uint8_t *keep = hs__alloc(N, 1, "segmentation");
    double *ax = hs__alloc((size_t)w, sizeof(double), "tables");
    double *ay = hs__alloc((size_t)h, sizeof(double), "tables");
    size_t *cand = NULL, *sel = NULL;
    double *cp = NULL;
    if (!seg || !keep || !ax || !ay) { st = HS_ERR_NO_MEMORY; goto out; }
    for (int u = 0; u < w; u++) ax[u] = (u - f->cx) / f->fx;
    for (int v = 0; v < h; v++) ay[v] = (v - f->cy) / f->fy;
    const double fpix = fmin(f->fx, f->fy);

    /* 1. back-projection. The depth range as integer bounds on the raw
     * values, [dlo, dhi], exactly those d with depth_min <= d*scale <= depth_max. */
    double lo_d = ceil(p->depth_min / scale), hi_d = floor(p->depth_max / scale);
    if (lo_d < 1) lo_d = 1;
    while (lo_d > 1 && (lo_d - 1) * scale >= p->depth_min) lo_d--;
    while (lo_d <= 65535 && lo_d * scale < p->depth_min) lo_d++;
    if (hi_d > 65535) hi_d = 65535;
    while (hi_d < 65535 && (hi_d + 1) * scale <= p->depth_max) hi_d++;
    while (hi_d >= 1 && hi_d * scale > p->depth_max) hi_d--;
    const unsigned dlo = (unsigned)fmin(lo_d, 65536), dhi = (unsigned)fmax(hi_d, 0);
#define VALID(d) ((unsigned)(d) >= dlo && (unsigned)(d) <= dhi)
    const int use_kp = f->keypoints && !f->mask && !p->keep_all;
    const int use_mask = f->mask && !p->keep_all;
    double c[3] = {0, 0, 0}, r2 = p->radius * p->radius;
    unsigned klo = 0, khi = 0;
    if (use_kp) {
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
        double a = fmax((kzmin - p->band) / scale, 0), b = fmin((kzmax + p->band) / scale, 65535);
        klo = (unsigned)ceil(a);
        khi = b < 0 ? 0 : (unsigned)floor(b);
    }
    size_t raw = 0, inrange = 0;
    int u0 = w, u1 = -1, v0 = h, v1 = -1;
    for (int v = 0; v < h; v++) {
        const uint16_t *row = D + (size_t)v * w;
        uint8_t *srow = seg + (size_t)v * w;
        for (int u = 0; u < w; u++) {
            unsigned d = row[u];
            raw += d != 0;
            int s = VALID(d);
            inrange += (size_t)s;
            if (s && use_mask) s = f->mask[(size_t)v * w + u] != 0;
            if (s && use_kp) {
                if (d < klo || d > khi) s = 0;
                else {
                    double zz = d * scale;
                    double e0 = ax[u] * zz - c[0], e1 = ay[v] * zz - c[1], e2 = zz - c[2];
                    s = e0 * e0 + e1 * e1 + e2 * e2 <= r2;
                }
            }
            srow[u] = (uint8_t)s;
            if (s) {
                if (u < u0) u0 = u;
                if (u > u1) u1 = u;
                if (v < v0) v0 = v;
                v1 = v;
            }
        }
    }
    *num_raw = raw;
    if (raw == 0) { st = empty(name, "no pixel has depth data (all zero)"); goto out; }
    if (inrange == 0) {
        hs__error(HS_ERR_NUMERIC, "%s: empty frame: none of %zu pixels with depth lies in [%g, %g] m",
                  name, raw, p->depth_min, p->depth_max);
        st = HS_ERR_NUMERIC;
        goto out;
    }
    if (u1 < 0) { st = empty(name, "no pixel is left after hand segmentation"); goto out; }

    if (!p->keep_all) {
        /* 2. (no mask) the largest connected component */
        if (!f->mask) {
            st = largest_component(seg, w, u0, u1, v0, v1);
            if (st != HS_OK) goto out;
        }
        /* 3. flying pixels: keep receives the survivors (inside the box) */
        for (int v = v0; v <= v1; v++)
            for (int u = u0; u <= u1; u++) {
                size_t i = (size_t)v * w + u;
                keep[i] = 0;
                if (!seg[i]) continue;
                double zz = D[i] * scale, tau = hs__pp_jump_threshold(zz, fpix, scale);
                int cont = 0;
                for (int dv = -1; dv <= 1; dv++)
                    for (int du = -1; du <= 1; du++) {
                        int uu = u + du, vv = v + dv;
                        if ((!du && !dv) || uu < 0 || vv < 0 || uu >= w || vv >= h) continue;
                        unsigned dn = D[(size_t)vv * w + uu];
                        if (VALID(dn) && fabs(dn * scale - zz) <= tau) cont++;
                    }
                keep[i] = cont >= 3;
            }
        /* 4. outliers: seg receives the result */
        for (int v = v0; v <= v1; v++)
            for (int u = u0; u <= u1; u++) {
                size_t i = (size_t)v * w + u;
                seg[i] = 0;
                if (!keep[i]) continue;
                double zz = D[i] * scale, tau2 = 2 * hs__pp_jump_threshold(zz, fpix, scale);
                int cnt = 0;
                for (int vv = v - 2 < v0 ? v0 : v - 2; vv <= v + 2 && vv <= v1; vv++)
                    for (int uu = u - 2 < u0 ? u0 : u - 2; uu <= u + 2 && uu <= u1; uu++) {
                        size_t j = (size_t)vv * w + uu;
                        if (j != i && keep[j] && fabs(D[j] * scale - zz) <= tau2) cnt++;
                    }
                seg[i] = cnt >= MIN_NEIGHBOURS;
            }
    }

    /* candidates, in row-major order */
    size_t nc = 0;
    for (int v = v0; v <= v1; v++)
        for (int u = u0; u <= u1; u++) nc += seg[(size_t)v * w + u] != 0;
    if (nc == 0) {
        st = empty(name, "no point is left after flying-pixel and outlier removal");
        goto out;
    }
    cand = hs__alloc(nc, sizeof(size_t), "candidates");
    cp = hs__alloc(nc, 3 * sizeof(double), "candidates");
    if (!cand || !cp) { st = HS_ERR_NO_MEMORY; goto out; }
    nc = 0;
    for (int v = v0; v <= v1; v++)
        for (int u = u0; u <= u1; u++) {
            size_t i = (size_t)v * w + u;
            if (!seg[i]) continue;
            double zz = D[i] * scale;
            cand[nc] = i;
            cp[3 * nc] = ax[u] * zz;
            cp[3 * nc + 1] = ay[v] * zz;
            cp[3 * nc + 2] = zz;
            nc++;
        }

    /* 5. subsample */
    size_t m = p->keep_all ? nc : (size_t)p->max_points;
    size_t ns = 0;
    sel = hs__alloc(nc < m ? nc : m, sizeof(size_t), "subsample");
    if (!sel) { st = HS_ERR_NO_MEMORY; goto out; }
    st = hs__pp_subsample(cp, nc, m, sel, &ns);
    if (st != HS_OK) goto out;

    out->xyz = hs__alloc(ns, 3 * sizeof(double), "scan points");
    out->nrm = hs__alloc(ns, 3 * sizeof(double), "scan normals");
    if (!out->xyz || !out->nrm) { st = HS_ERR_NO_MEMORY; goto out; }
    out->n = ns;

    /* 6. normals */
    for (size_t k = 0; k < ns; k++) {
        size_t ci = sel[k], i = cand[ci];
        const double *P = &cp[3 * ci];
        memcpy(&out->xyz[3 * k], P, 3 * sizeof(double));
        int u = (int)(i % (size_t)w), v = (int)(i / (size_t)w);
        double zz = D[i] * scale, tau = hs__pp_jump_threshold(zz, fpix, scale);
        pca_acc acc;
        memset(&acc, 0, sizeof acc);
        for (int dv = -2; dv <= 2; dv++) {
            int vv = v + dv;
            if (vv < 0 || vv >= h) continue;
            for (int du = -2; du <= 2; du++) {
                int uu = u + du;
                if (uu < 0 || uu >= w) continue;
                unsigned dn = D[(size_t)vv * w + uu];
                if (!VALID(dn)) continue;
                double zn = dn * scale;
                int dist = abs(du) > abs(dv) ? abs(du) : abs(dv);
                if (fabs(zn - zz) > tau * (dist ? dist : 1)) continue;
                double q[3] = {ax[uu] * zn - P[0], ay[vv] * zn - P[1], zn - P[2]};
                pca_add(&acc, q);
            }
        }
        pca_normal(&acc, P, &out->nrm[3 * k]);
    }
#undef VALID
out:
    free(seg); free(keep); free(ax); free(ay);
    free(cand); free(sel); free(cp);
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
 * visit for each (other) point; stops early when visit returns non-zero. */
typedef int (*visit_fn)(void *ctx, const double *q);
static void pgrid_near(pgrid *g, const double *P, const double *pts, double r, size_t self, visit_fn fn,
                       void *ctx) {
    uint32_t c[3];
    voxel_key(P, g->mn, g->inv, c);
    double r2 = r * r;
    for (int dz = -2; dz <= 2; dz++)
        for (int dy = -2; dy <= 2; dy++)
            for (int dx = -2; dx <= 2; dx++) {
                size_t b, e;
                if (!pgrid_cell(g, (int64_t)c[0] + dx, (int64_t)c[1] + dy, (int64_t)c[2] + dz, &b, &e))
                    continue;
                for (size_t k = b; k < e; k++) {
                    size_t j = g->idx[k];
                    if (j == self) continue;
                    const double *q = &pts[3 * j];
                    double e0 = q[0] - P[0], e1 = q[1] - P[1], e2 = q[2] - P[2];
                    if (e0 * e0 + e1 * e1 + e2 * e2 <= r2 && fn(ctx, q)) return;
                }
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

hs_status hs__preprocess_cloud(const hs__cloud *in, const double *kp, const int32_t *present,
                               const hs__pp_params *p, const char *name, hs__cloud *out) {
    memset(out, 0, sizeof *out);
    hs_status st = HS_OK;
    if (in->n == 0) return empty(name, "the point cloud has no vertices");
    double *P = hs__alloc(in->n, 3 * sizeof(double), "cloud");
    size_t *orig = hs__alloc(in->n, sizeof(size_t), "cloud");
    size_t *sel = NULL;
    pgrid g;
    memset(&g, 0, sizeof g);
    if (!P || !orig) { st = HS_ERR_NO_MEMORY; goto out; }

    /* 1. range; 2. segmentation by keypoints */
    double c[3] = {0, 0, 0}, kzmin = DBL_MAX, kzmax = -DBL_MAX;
    int use_kp = kp && !p->keep_all;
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
            pgrid_near(&g, &P[3 * i], P, PLY_RADIUS, i, count_visit, &cc);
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
    /* 5. subsample */
    size_t m = p->keep_all ? nk : (size_t)p->max_points, ns = 0;
    sel = hs__alloc(nk < m ? nk : m, sizeof(size_t), "subsample");
    if (!sel) { st = HS_ERR_NO_MEMORY; goto out; }
    st = hs__pp_subsample(P, nk, m, sel, &ns);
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
        pgrid_near(&g, x, P, PLY_RADIUS, sel[k], pca_visit, &pc);
        pca_normal(&pc.acc, x, nv);
    }
out:
    pgrid_free(&g);
    free(P); free(orig); free(sel);
    if (st != HS_OK) hs__cloud_free(out);
    return st;
}
