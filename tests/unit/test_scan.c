/*
 * test_scan.c — depth frames in: exact back-projection of synthetic planes
 * and spheres, mask, left-hand mirroring, keypoint segmentation, flying
 * pixels, PLY ascii/binary round trips, subsampling count and determinism,
 * bit-identical results of the optimized preprocessing and a verbatim
 * reference copy of the straightforward one (test and synthetic frames),
 * normals, datasets, and every malformed input we know of (each must fail
 * with the right status and a message naming the file and the field), plus
 * every truncated prefix of a valid PNG and binary PLY.
 */
#define _POSIX_C_SOURCE 200809L
#include "preprocess.h"
#include "linalg.h"
#include "scan.h"

#include <jansson.h>
#include "test_util.h"

#include <dirent.h>
#include <png.h>
#include <sys/stat.h>
#include <unistd.h>

static char g_dir[256];

/* ---- helpers ---------------------------------------------------------------- */

static const char *path_in(const char *name) {
    static char buf[4][512];
    static int k = 0;
    k = (k + 1) % 4;
    snprintf(buf[k], sizeof buf[k], "%s/%s", g_dir, name);
    return buf[k];
}

static void write_bytes(const char *name, const void *data, size_t n) {
    FILE *f = fopen(path_in(name), "wb");
    if (!f) { perror(name); exit(2); }
    fwrite(data, 1, n, f);
    fclose(f);
}
static void write_text(const char *name, const char *text) { write_bytes(name, text, strlen(text)); }

static unsigned char *read_all(const char *name, size_t *n) {
    unsigned char *d = NULL;
    if (hs__read_file(path_in(name), 1u << 30, &d, n) != HS_OK) { fprintf(stderr, "read %s\n", name); exit(2); }
    return d;
}

/* A PNG of any type (bit_depth, colour type) from raw row bytes. */
static void write_png(const char *name, int w, int h, int bit_depth, int colour, const void *pixels) {
    FILE *f = fopen(path_in(name), "wb");
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, NULL, NULL, NULL);
    png_infop info = png_create_info_struct(png);
    if (!f || !png || !info || setjmp(png_jmpbuf(png))) { fprintf(stderr, "png write\n"); exit(2); }
    png_init_io(png, f);
    png_set_IHDR(png, info, (png_uint_32)w, (png_uint_32)h, bit_depth, colour, PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    if (colour == PNG_COLOR_TYPE_PALETTE) {
        png_color pal[2] = {{0, 0, 0}, {255, 255, 255}};
        png_set_PLTE(png, info, pal, 2);
    }
    png_write_info(png, info);
    int ch = colour == PNG_COLOR_TYPE_RGB ? 3 : colour == PNG_COLOR_TYPE_GRAY_ALPHA ? 2 : 1;
    size_t row = (size_t)w * ch * (bit_depth == 16 ? 2 : 1);
    unsigned char *buf = malloc(row);
    for (int y = 0; y < h; y++) {
        const unsigned char *src = (const unsigned char *)pixels + (size_t)y * row;
        if (bit_depth == 16) { /* host uint16 to big-endian */
            for (size_t i = 0; i < row / 2; i++) {
                uint16_t v;
                memcpy(&v, src + 2 * i, 2);
                buf[2 * i] = (unsigned char)(v >> 8);
                buf[2 * i + 1] = (unsigned char)(v & 255);
            }
        } else memcpy(buf, src, row);
        png_write_row(png, buf);
    }
    png_write_end(png, NULL);
    png_destroy_write_struct(&png, &info);
    free(buf);
    fclose(f);
}

static void write_depth(const char *name, int w, int h, const uint16_t *d) {
    write_png(name, w, h, 16, PNG_COLOR_TYPE_GRAY, d);
}

/* A sidecar for a w x h frame with the given extra members (",..." text). */
static void write_sidecar(const char *name, int w, int h, double fx, double fy, double cx, double cy,
                          const char *hand, const char *extra) {
    char buf[8192];
    snprintf(buf, sizeof buf,
             "{\"format\": \"handshape.scan/1\", \"intrinsics\": {\"width\": %d, \"height\": %d, "
             "\"fx\": %.17g, \"fy\": %.17g, \"cx\": %.17g, \"cy\": %.17g}, \"depth_scale\": 0.001, "
             "\"hand\": \"%s\", \"subject\": \"s01\"%s}",
             w, h, fx, fy, cx, cy, hand, extra ? extra : "");
    write_text(name, buf);
}

static hs_scan_options opts(int keep_all, int max_points) {
    hs_scan_options o;
    memset(&o, 0, sizeof o);
    o.size = sizeof o;
    o.keep_all = keep_all;
    o.max_points = max_points;
    return o;
}

/* constant-depth image */
static uint16_t *plane_image(int w, int h, uint16_t d) {
    uint16_t *img = malloc(sizeof(uint16_t) * w * h);
    for (int i = 0; i < w * h; i++) img[i] = d;
    return img;
}

/* A sphere (centre (0, 0, cz), radius R) in front of nothing, in mm. */
static uint16_t *sphere_image(int w, int h, double fx, double fy, double cx, double cy, double cz,
                              double R) {
    uint16_t *img = calloc((size_t)w * h, sizeof(uint16_t));
    for (int v = 0; v < h; v++)
        for (int u = 0; u < w; u++) {
            double dx = (u - cx) / fx, dy = (v - cy) / fy; /* ray (dx, dy, 1) */
            double a = dx * dx + dy * dy + 1, b = -2 * cz, c = cz * cz - R * R;
            double disc = b * b - 4 * a * c;
            if (disc < 0) continue;
            double t = (-b - sqrt(disc)) / (2 * a);
            img[v * w + u] = (uint16_t)lround(t * 1000.0);
        }
    return img;
}

/* Expect failure with status and a message containing both strings. */
#define CHECK_FAIL(expr, status, s1, s2)                                                           \
    do {                                                                                           \
        CHECK_ERR(expr, status);                                                                   \
        const char *tu_m = hs_last_error();                                                        \
        CHECKF(strstr(tu_m, s1) != NULL, "message \"%s\" lacks \"%s\"", tu_m, s1);                 \
        CHECKF(strstr(tu_m, s2) != NULL, "message \"%s\" lacks \"%s\"", tu_m, s2);                 \
    } while (0)


/* ---- reference: the straightforward preprocessing -------------------------- */

/* The image-frame preprocessing as first written (whole-frame passes,
 * floating-point continuity tests, plain O(m n) farthest-point sampling),
 * kept verbatim as the reference: the optimized code must give bit-identical
 * points, normals and counts. */
#include <float.h>
#define PLY_RADIUS 0.01
#define MIN_NEIGHBOURS 4
#define FPS_MAX_POINTS 5000
#define hs__pp_subsample ref_pp_subsample
#define hs__preprocess_depth ref_preprocess_depth
#define hs__pp_jump_threshold ref_jump_threshold
static double ref_jump_threshold(double z, double f, double depth_scale) {
    return 3.0 * z / f + 2.0 * depth_scale + 0.002;
}
static hs_status ref_pp_subsample(const double *P, size_t n, size_t m, size_t *sel, size_t *count);
static hs_status ref_preprocess_depth(const hs__depth_frame *f, const hs__pp_params *p, const char *name,
                                      hs__cloud *out, size_t *num_raw);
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

static int cmp_unsigned(const void *a, const void *b) {
    unsigned x = *(const unsigned *)a, y = *(const unsigned *)b;
    return x < y ? -1 : x > y;
}

static int cmp_size(const void *a, const void *b) {
    size_t x = *(const size_t *)a, y = *(const size_t *)b;
    return x < y ? -1 : x > y;
}

static hs_status hs__pp_subsample(const double *P, size_t n, size_t m, size_t *sel, size_t *count) {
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

static hs_status hs__preprocess_depth(const hs__depth_frame *f, const hs__pp_params *p, const char *name,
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
    unsigned dlo, dhi; /* the library's bounds (their own test: test_depth_bounds) */
    hs__pp_depth_bounds(scale, p->depth_min, p->depth_max, &dlo, &dhi);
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
    /* wrist plane: normal from the wrist keypoint to the centroid of the others */
    double ref_w[3] = {0, 0, 0}, ref_d[3] = {0, 0, 0};
    int ref_cut = 0;
    if (use_kp && f->present[0]) {
        double cc[3] = {0, 0, 0};
        int no = 0;
        for (int j = 1; j < HS_NUM_JOINTS; j++)
            if (f->present[j]) { for (int k = 0; k < 3; k++) cc[k] += f->keypoints[3 * j + k]; no++; }
        if (no > 0) {
            for (int k = 0; k < 3; k++) { ref_w[k] = f->keypoints[k]; ref_d[k] = cc[k] / no - f->keypoints[k]; }
            double len = sqrt(ref_d[0] * ref_d[0] + ref_d[1] * ref_d[1] + ref_d[2] * ref_d[2]);
            if (len > 1e-6) { ref_cut = 1; for (int k = 0; k < 3; k++) ref_d[k] /= len; }
        }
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
                    if (s && ref_cut) /* the wrist plane, written out independently */
                        s = (ax[u] * zz - ref_w[0]) * ref_d[0] + (ay[v] * zz - ref_w[1]) * ref_d[1] +
                                (zz - ref_w[2]) * ref_d[2] >= -0.025;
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
    /* chosen by the median depth of each pixel's candidate 8-neighbours */
    double *cs = hs__alloc(nc, 3 * sizeof(double), "candidates");
    if (!cs) { st = HS_ERR_NO_MEMORY; goto out; }
    for (size_t q = 0; q < nc; q++) {
        int u = (int)(cand[q] % (size_t)w), v = (int)(cand[q] / (size_t)w);
        unsigned z[8];
        int nz = 0;
        for (int dv = -1; dv <= 1; dv++)
            for (int du = -1; du <= 1; du++) {
                int uu = u + du, vv = v + dv;
                if ((!du && !dv) || uu < u0 || uu > u1 || vv < v0 || vv > v1 || !seg[(size_t)vv * w + uu]) continue;
                z[nz++] = D[(size_t)vv * w + uu];
            }
        qsort(z, (size_t)nz, sizeof z[0], cmp_unsigned);
        double zz = nz == 0 ? D[cand[q]] * scale
                    : nz % 2 ? z[nz / 2] * scale
                             : (double)(z[nz / 2 - 1] + z[nz / 2]) * 0.5 * scale;
        cs[3 * q] = ax[u] * zz;
        cs[3 * q + 1] = ay[v] * zz;
        cs[3 * q + 2] = zz;
    }
    st = hs__pp_subsample(nc > m ? cs : cp, nc, m, sel, &ns);
    free(cs);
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

#undef hs__pp_subsample
#undef hs__preprocess_depth
#undef hs__pp_jump_threshold

/* ---- tests ------------------------------------------------------------------- */

static void test_plane_backprojection_exact(void) {
    const int w = 64, h = 48;
    const double fx = 100, fy = 110, cx = 31.5, cy = 23.25;
    uint16_t *img = plane_image(w, h, 537);
    img[5] = 0; /* no data */
    write_depth("plane.png", w, h, img);
    write_sidecar("plane.json", w, h, fx, fy, cx, cy, "right", NULL);
    hs_scan_options o = opts(1, 0);
    hs_scan *s = NULL;
    CHECK_OK(hs_scan_load(path_in("plane.json"), &o, &s));
    CHECK(hs_scan_num_points(s) == (size_t)(w * h - 1));
    size_t n = hs_scan_num_points(s);
    double *P = malloc(sizeof(double) * 3 * n), *N = malloc(sizeof(double) * 3 * n);
    CHECK_OK(hs_scan_get_points(s, P, 3 * n, N, 3 * n));
    size_t k = 0;
    double worst = 0, worst_n = 0;
    for (int v = 0; v < h; v++)
        for (int u = 0; u < w; u++) {
            if (v * w + u == 5) continue;
            double z = 537 * 0.001;
            double X = (u - cx) * z / fx, Y = (v - cy) * z / fy;
            worst = fmax(worst, fabs(P[3 * k] - X) + fabs(P[3 * k + 1] - Y) + fabs(P[3 * k + 2] - z));
            worst_n = fmax(worst_n, fabs(N[3 * k]) + fabs(N[3 * k + 1]) + fabs(N[3 * k + 2] + 1));
            k++;
        }
    CHECKF(worst < 1e-12, "back-projection error %g", worst);
    CHECKF(worst_n < 1e-6, "plane normal error %g", worst_n);
    hs_scan_info info;
    CHECK_OK(hs_scan_get_info(s, &info));
    CHECK(info.width == w && info.height == h && info.fx == fx && info.cy == cy);
    CHECK(info.num_raw_points == (size_t)(w * h - 1) && info.num_points == n);
    CHECK(!strcmp(info.subject, "s01") && !info.is_left && !info.has_keypoints && !info.from_points);
    CHECK(info.depth_scale == 0.001);
    /* buffers too small */
    CHECK_ERR(hs_scan_get_points(s, P, 3 * n - 1, NULL, 0), HS_ERR_BUFFER_TOO_SMALL);
    CHECK_ERR(hs_scan_get_points(NULL, P, 3 * n, NULL, 0), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_scan_get_info(s, NULL), HS_ERR_INVALID_ARGUMENT);
    hs_scan_destroy(s);
    hs_scan_destroy(NULL);
    free(P); free(N); free(img);
}

static void test_sphere_points_and_normals(void) {
    const int w = 160, h = 120;
    const double fx = 150, fy = 150, cx = 79.5, cy = 59.5, cz = 0.6, R = 0.08;
    uint16_t *img = sphere_image(w, h, fx, fy, cx, cy, cz, R);
    write_depth("sphere.png", w, h, img);
    write_sidecar("sphere.json", w, h, fx, fy, cx, cy, "right", NULL);
    hs_scan_options o = opts(0, 300);
    hs_scan *s = NULL;
    CHECK_OK(hs_scan_load(path_in("sphere.json"), &o, &s));
    size_t n = hs_scan_num_points(s);
    CHECKF(n == 300, "n = %zu", n);
    double *P = malloc(sizeof(double) * 3 * n), *N = malloc(sizeof(double) * 3 * n);
    CHECK_OK(hs_scan_get_points(s, P, 3 * n, N, 3 * n));
    double worst_r = 0, worst_ang = 0;
    int facing = 1;
    for (size_t i = 0; i < n; i++) {
        double d[3] = {P[3 * i], P[3 * i + 1], P[3 * i + 2] - cz};
        double r = hs__v3_norm(d);
        worst_r = fmax(worst_r, fabs(r - R));
        double c = hs__v3_dot(d, &N[3 * i]) / r; /* outward normal = d / r */
        if (hs__v3_dot(&N[3 * i], &P[3 * i]) >= 0) facing = 0;
        if (fabs(hs__v3_norm(&N[3 * i]) - 1) > 1e-9) facing = 0;
        /* grazing silhouette points are noisier; the bulk must be tight */
        if (P[3 * i + 2] < cz - 0.5 * R) worst_ang = fmax(worst_ang, acos(fmin(1, c)));
    }
    /* quantization 1 mm in z: a point is within ~1 mm of the sphere */
    CHECKF(worst_r < 0.0015, "radius error %g", worst_r);
    CHECKF(worst_ang < 10 * 3.14159 / 180, "normal angle %g deg", worst_ang * 180 / 3.14159);
    CHECK(facing);
    hs_scan_destroy(s);
    free(P); free(N); free(img);
}

static void test_mask_honoured(void) {
    const int w = 40, h = 30;
    uint16_t *img = plane_image(w, h, 400);
    uint8_t *mask = calloc((size_t)w * h, 1);
    for (int v = 10; v < 20; v++)
        for (int u = 5; u < 25; u++) mask[v * w + u] = 255;
    write_depth("masked.png", w, h, img);
    write_png("masked_mask.png", w, h, 8, PNG_COLOR_TYPE_GRAY, mask);
    write_sidecar("masked.json", w, h, 50, 50, 20, 15, "right", NULL);
    hs_scan_options o = opts(0, 10000);
    hs_scan *s = NULL;
    CHECK_OK(hs_scan_load(path_in("masked.json"), &o, &s));
    size_t n = hs_scan_num_points(s);
    CHECKF(n == 200, "n = %zu (20 x 10 masked pixels)", n); /* a flat plane: nothing removed */
    double *P = malloc(sizeof(double) * 3 * (n ? n : 1));
    CHECK_OK(hs_scan_get_points(s, P, 3 * n, NULL, 0));
    int inside = 1;
    for (size_t i = 0; i < n; i++) {
        double u = P[3 * i] * 50 / P[3 * i + 2] + 20, v = P[3 * i + 1] * 50 / P[3 * i + 2] + 15;
        if (u < 4.999 || u > 24.001 || v < 9.999 || v > 19.001) inside = 0;
    }
    CHECK(inside);
    hs_scan_info info;
    CHECK_OK(hs_scan_get_info(s, &info));
    CHECK(info.has_mask);
    hs_scan_destroy(s);
    /* an explicit "mask" member naming a mask of the wrong size */
    uint8_t small[4] = {1, 1, 1, 1};
    write_png("small_mask.png", 2, 2, 8, PNG_COLOR_TYPE_GRAY, small);
    write_sidecar("badmask.json", w, h, 50, 50, 20, 15, "right",
                  ", \"depth\": \"masked.png\", \"mask\": \"small_mask.png\"");
    CHECK_FAIL(hs_scan_load(path_in("badmask.json"), &o, &s), HS_ERR_FORMAT, "small_mask.png", "2x2");
    /* a 16-bit mask */
    write_png("deep_mask.png", w, h, 16, PNG_COLOR_TYPE_GRAY, img);
    write_sidecar("deepmask.json", w, h, 50, 50, 20, 15, "right",
                  ", \"depth\": \"masked.png\", \"mask\": \"deep_mask.png\"");
    CHECK_FAIL(hs_scan_load(path_in("deepmask.json"), &o, &s), HS_ERR_UNSUPPORTED, "deep_mask.png", "16-bit");
    /* a named mask that does not exist */
    write_sidecar("nomask.json", w, h, 50, 50, 20, 15, "right",
                  ", \"depth\": \"masked.png\", \"mask\": \"absent_mask.png\"");
    CHECK_FAIL(hs_scan_load(path_in("nomask.json"), &o, &s), HS_ERR_IO, "absent_mask.png", "cannot open");
    free(P); free(img); free(mask);
}

static const char *KP_EXTRA =
    ", \"init\": {\"keypoints\": {\"wrist\": [0.01, 0.02, 0.5], \"thumb-tip\": [0.03, 0.0, 0.5], "
    "\"index-finger-tip\": [0.0, -0.05, 0.5], \"middle-finger-tip\": [-0.01, -0.06, 0.5], "
    "\"ring-finger-tip\": [-0.02, -0.05, 0.5]}}";

static void test_left_mirroring(void) {
    const int w = 60, h = 50;
    uint16_t *img = sphere_image(w, h, 60, 60, 29.5, 24.5, 0.5, 0.06);
    write_depth("lr.png", w, h, img);
    write_sidecar("right.json", w, h, 60, 60, 29.5, 24.5, "right", ", \"depth\": \"lr.png\"");
    char extra[2048];
    snprintf(extra, sizeof extra, ", \"depth\": \"lr.png\"%s", KP_EXTRA);
    write_sidecar("left.json", w, h, 60, 60, 29.5, 24.5, "left", extra);
    write_sidecar("right_kp.json", w, h, 60, 60, 29.5, 24.5, "right", extra);
    hs_scan_options o = opts(1, 0);
    hs_scan *r = NULL, *l = NULL, *rk = NULL;
    CHECK_OK(hs_scan_load(path_in("right.json"), &o, &r));
    CHECK_OK(hs_scan_load(path_in("left.json"), &o, &l));
    CHECK_OK(hs_scan_load(path_in("right_kp.json"), &o, &rk));
    size_t n = hs_scan_num_points(r);
    CHECK(n > 0 && n == hs_scan_num_points(l));
    double *P1 = malloc(sizeof(double) * 3 * n), *P2 = malloc(sizeof(double) * 3 * n);
    double *N1 = malloc(sizeof(double) * 3 * n), *N2 = malloc(sizeof(double) * 3 * n);
    CHECK_OK(hs_scan_get_points(r, P1, 3 * n, N1, 3 * n));
    CHECK_OK(hs_scan_get_points(l, P2, 3 * n, N2, 3 * n));
    int same = 1;
    for (size_t i = 0; i < n; i++) {
        if (P2[3 * i] != -P1[3 * i] || P2[3 * i + 1] != P1[3 * i + 1] || P2[3 * i + 2] != P1[3 * i + 2]) same = 0;
        if (N2[3 * i] != -N1[3 * i] || N2[3 * i + 1] != N1[3 * i + 1] || N2[3 * i + 2] != N1[3 * i + 2]) same = 0;
    }
    CHECK(same);
    double kl[75], kr[75];
    int32_t pl[25], pr[25];
    CHECK_OK(hs_scan_get_keypoints(l, kl, 75, pl, 25));
    CHECK_OK(hs_scan_get_keypoints(rk, kr, 75, pr, 25));
    CHECK(pl[0] == 1 && pl[4] == 1 && pl[1] == 0 && memcmp(pl, pr, sizeof pl) == 0);
    CHECK(kl[0] == -0.01 && kl[1] == 0.02 && kl[2] == 0.5 && kr[0] == 0.01);
    CHECK(kl[3 * 4] == -0.03 && kr[3 * 4] == 0.03);
    hs_scan_info info;
    CHECK_OK(hs_scan_get_info(l, &info));
    CHECK(info.is_left == 1 && info.has_keypoints && info.num_keypoints == 5);
    CHECK_ERR(hs_scan_get_keypoints(l, kl, 74, NULL, 0), HS_ERR_BUFFER_TOO_SMALL);
    /* a frame without keypoints: all flags 0 */
    CHECK_OK(hs_scan_get_keypoints(r, kr, 75, pr, 25));
    int any = 0;
    for (int j = 0; j < 25; j++) any |= pr[j];
    CHECK(!any);
    hs_scan_destroy(r); hs_scan_destroy(l); hs_scan_destroy(rk);
    free(P1); free(P2); free(N1); free(N2); free(img);
}

/* A hand-like blob at 0.5 m in front of a wall at 1.5 m, plus a far blob:
 * keypoint segmentation keeps only the blob. */
static void test_keypoint_segmentation(void) {
    const int w = 120, h = 100;
    const double f = 120, cx = 59.5, cy = 49.5;
    uint16_t *img = plane_image(w, h, 1500);
    for (int v = 30; v < 70; v++)
        for (int u = 40; u < 80; u++) img[v * w + u] = 500;
    for (int v = 2; v < 8; v++)
        for (int u = 2; u < 8; u++) img[v * w + u] = 520; /* far away laterally */
    write_depth("seg.png", w, h, img);
    char extra[2048];
    snprintf(extra, sizeof extra, ", \"depth\": \"seg.png\"%s", KP_EXTRA);
    write_sidecar("seg.json", w, h, f, f, cx, cy, "right", extra);
    hs_scan_options o = opts(0, 100000);
    hs_scan *s = NULL;
    CHECK_OK(hs_scan_load(path_in("seg.json"), &o, &s));
    size_t n = hs_scan_num_points(s);
    double *P = malloc(sizeof(double) * 3 * (n ? n : 1));
    CHECK_OK(hs_scan_get_points(s, P, 3 * n, NULL, 0));
    int ok = n > 1000 && n <= 1600;
    for (size_t i = 0; i < n; i++)
        if (fabs(P[3 * i + 2] - 0.5) > 1e-9) ok = 0;
    CHECKF(ok, "n = %zu", n);
    hs_scan_destroy(s);
    /* without keypoints the largest component (the wall) wins */
    write_sidecar("seg2.json", w, h, f, f, cx, cy, "right", ", \"depth\": \"seg.png\"");
    CHECK_OK(hs_scan_load(path_in("seg2.json"), &o, &s));
    CHECK(hs_scan_num_points(s) > 5000);
    hs_scan_destroy(s);
    free(P); free(img);
}

/* A frame whose only init is a pose (no keypoints, no mask) is segmented
 * around the template skeleton in that pose, like one with keypoints: the
 * wall behind the hand stays out. Right and left (mirrored) hands. */
static void test_pose_only_segmentation(void) {
    for (int left = 0; left < 2; left++) {
        char folder[600], jp[700], out[700];
        snprintf(folder, sizeof folder, "%s/pose_only_%d", g_dir, left);
        hs_synth_options so = tu_synth_options(1, 1);
        so.left_fraction_percent = left ? 100 : 0;
        CHECK_OK(hs_synth_dataset(folder, &so, NULL, NULL));
        snprintf(jp, sizeof jp, "%s/subject_000/frame_00.json", folder);
        json_error_t err;
        json_t *root = json_load_file(jp, 0, &err);
        CHECK(root != NULL);
        if (!root) return;
        json_t *gt = json_object_get(root, "ground_truth");
        json_t *init = json_object();
        json_object_set(init, "pose", json_object_get(gt, "pose"));
        double zmin = 1e9, zmax = -1e9;
        const char *key;
        json_t *val;
        json_object_foreach(json_object_get(gt, "keypoints"), key, val) {
            const double z = json_number_value(json_array_get(val, 2));
            zmin = fmin(zmin, z);
            zmax = fmax(zmax, z);
        }
        json_object_set_new(root, "init", init);
        snprintf(out, sizeof out, "%s/subject_000/pose_only.json", folder);
        CHECK(json_dump_file(root, out, 0) == 0);
        json_decref(root);
        hs_scan_options o = opts(0, 2000);
        hs_scan *ks = NULL, *ps = NULL;
        CHECK_OK(hs_scan_load(jp, &o, &ks));
        CHECK_OK(hs_scan_load(out, &o, &ps));
        if (!ks || !ps) { hs_scan_destroy(ks); hs_scan_destroy(ps); return; }
        hs_scan_info info;
        CHECK_OK(hs_scan_get_info(ps, &info));
        CHECK(info.is_left == left && info.has_pose && !info.has_keypoints);
        const size_t n = hs_scan_num_points(ps), nk = hs_scan_num_points(ks);
        double *P = malloc(sizeof(double) * 3 * (n ? n : 1));
        CHECK_OK(hs_scan_get_points(ps, P, 3 * n, NULL, 0));
        size_t outside = 0;
        for (size_t i = 0; i < n; i++)
            if (P[3 * i + 2] < zmin - 0.05 || P[3 * i + 2] > zmax + 0.05) outside++;
        fprintf(stderr, "  %s hand: %zu points from the pose (%zu with keypoints), %zu off the hand's depth\n",
                left ? "left" : "right", n, nk, outside);
        CHECKF(n > 200 && outside == 0, "%zu points, %zu outside [%.3f, %.3f] m", n, outside, zmin - 0.05, zmax + 0.05);
        CHECKF(n * 10 >= nk * 8, "%zu points from the pose, %zu with keypoints: the hand was not found", n, nk);
        free(P);
        hs_scan_destroy(ks);
        hs_scan_destroy(ps);
        /* an absurd pose (1e300 m away) places no keypoints: the frame loads
         * unsegmented or fails cleanly, never out of bounds (ASan/UBSan) */
        json_t *r2 = json_load_file(out, 0, &err);
        json_t *th = json_object_get(json_object_get(json_object_get(r2, "init"), "pose"), "theta");
        json_array_set_new(th, 0, json_real(1e300));
        CHECK(json_dump_file(r2, out, 0) == 0);
        json_decref(r2);
        hs_scan *bs = NULL;
        hs_status st = hs_scan_load(out, &o, &bs);
        CHECK(st == HS_OK || hs_last_error()[0] != 0);
        hs_scan_destroy(bs);
    }
}

/* A step edge with mixed (flying) pixels along it: they are removed. */
static void test_flying_pixels(void) {
    const int w = 80, h = 60;
    uint16_t *img = plane_image(w, h, 600);
    for (int v = 0; v < h; v++)
        for (int u = 40; u < w; u++) img[v * w + u] = 800;
    for (int v = 0; v < h; v++) img[v * w + 40] = (uint16_t)(650 + (v % 2) * 100); /* flying */
    write_depth("fly.png", w, h, img);
    write_sidecar("fly.json", w, h, 80, 80, 39.5, 29.5, "right", NULL);
    hs_scan_options o = opts(0, 100000);
    o.depth_max = 1.0;
    hs_scan *s = NULL;
    CHECK_OK(hs_scan_load(path_in("fly.json"), &o, &s));
    size_t n = hs_scan_num_points(s);
    double *P = malloc(sizeof(double) * 3 * (n ? n : 1));
    CHECK_OK(hs_scan_get_points(s, P, 3 * n, NULL, 0));
    int flying = 0;
    for (size_t i = 0; i < n; i++) {
        double z = P[3 * i + 2];
        if (fabs(z - 0.6) > 1e-9 && fabs(z - 0.8) > 1e-9) flying++;
    }
    CHECKF(flying == 0, "%d flying pixels kept", flying);
    CHECK(n > 2000); /* the planes themselves stay (largest component: both, joined) */
    hs_scan_destroy(s);
    free(P); free(img);
}

/* The closed-form smallest eigenvector (normals) against the Jacobi
 * solver: random rotations, eigenvalue spreads from isotropic to 1e-9
 * (a flat patch), equal pairs, and zero. */
static int e_of(int i, int j) {
    static const int m[3][3] = {{0, 1, 2}, {1, 3, 4}, {2, 4, 5}};
    return m[i][j];
}
static void test_normal_eigvec(void) {
    tu_rng rng = {11};
    double worst = 0;
    for (int t = 0; t < 3000; t++) {
        /* a random rotation from a unit quaternion */
        double q[4], l = 0;
        for (int k = 0; k < 4; k++) { q[k] = tu_uniform(&rng) - 0.5; l += q[k] * q[k]; }
        l = sqrt(l);
        for (int k = 0; k < 4; k++) q[k] /= l;
        double w = q[0], x = q[1], y = q[2], z = q[3];
        double R[9] = {1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
                       2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                       2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)};
        double ev[3] = {1e-4 * (0.2 + tu_uniform(&rng)), 0, 0};
        int kind = t % 4;
        ev[1] = ev[0] * (kind == 3 ? 1 : 0.05 + 0.95 * tu_uniform(&rng));
        ev[2] = kind == 0 ? ev[1] * pow(10, -9 * tu_uniform(&rng)) : kind == 1 ? 0 : kind == 2 ? ev[1] * 0.5 : ev[1];
        double C[6], A[9];
        int idx[6][2] = {{0, 0}, {0, 1}, {0, 2}, {1, 1}, {1, 2}, {2, 2}};
        for (int e = 0; e < 6; e++) {
            int i = idx[e][0], j = idx[e][1];
            C[e] = 0;
            for (int k = 0; k < 3; k++) C[e] += R[3 * i + k] * ev[k] * R[3 * j + k];
        }
        for (int e = 0; e < 6; e++) { A[3 * idx[e][0] + idx[e][1]] = C[e]; A[3 * idx[e][1] + idx[e][0]] = C[e]; }
        double n[3];
        double lmin = hs__sym3_smallest_eigvec(C, n);
        CHECKF(fabs(hs__v3_norm(n) - 1) < 1e-12, "trial %d: |n| = %.17g", t, hs__v3_norm(n));
        double jev[3], V[9];
        CHECK_OK(hs__sym_eigen(3, A, jev, V));
        CHECKF(fabs(lmin - jev[2]) <= 1e-12 * ev[0], "trial %d: smallest eigenvalue %.6g vs %.6g", t, lmin, jev[2]);
        /* residual |C n - lmin n| relative to the spread */
        double r = 0;
        for (int i = 0; i < 3; i++) {
            double ci = -lmin * n[i];
            for (int j = 0; j < 3; j++) ci += C[e_of(i, j)] * n[j];
            r += ci * ci;
        }
        r = sqrt(r) / ev[0];
        if (r > worst) worst = r;
        CHECKF(r < 1e-10, "trial %d (kind %d): residual %.3g", t, kind, r);
        if (kind == 0 || kind == 1 || kind == 2) { /* distinct smallest: the direction itself */
            double gap = (ev[1] - ev[2]) / ev[0];
            double d = fabs(n[0] * R[2] + n[1] * R[5] + n[2] * R[8]);
            CHECKF(1 - d < 1e-20 / (gap * gap) + 1e-14, "trial %d: normal off by %.3g (gap %.3g)", t, 1 - d, gap);
        }
    }
    fprintf(stderr, "  3x3 smallest eigenvector: worst relative residual %.2g over 3000 matrices\n", worst);
    double Z[6] = {0}, I3[6] = {2, 0, 0, 2, 0, 2}, n[3];
    hs__sym3_smallest_eigvec(Z, n);
    CHECK(fabs(hs__v3_norm(n) - 1) < 1e-15);
    CHECK(hs__sym3_smallest_eigvec(I3, n) == 2 && fabs(hs__v3_norm(n) - 1) < 1e-15);
}

static void test_subsample_count_determinism(void) {
    const int w = 200, h = 160;
    uint16_t *img = sphere_image(w, h, 200, 200, 99.5, 79.5, 0.45, 0.12);
    write_depth("sub.png", w, h, img);
    write_sidecar("sub.json", w, h, 200, 200, 99.5, 79.5, "right", NULL);
    hs_scan_options o = opts(0, 500);
    hs_scan *a = NULL, *b = NULL;
    CHECK_OK(hs_scan_load(path_in("sub.json"), &o, &a));
    CHECK_OK(hs_scan_load(path_in("sub.json"), &o, &b));
    size_t n = hs_scan_num_points(a);
    CHECKF(n == 500, "n = %zu", n);
    CHECK(hs_scan_num_points(b) == n);
    double *A = malloc(sizeof(double) * 3 * n), *B = malloc(sizeof(double) * 3 * n);
    CHECK_OK(hs_scan_get_points(a, A, 3 * n, NULL, 0));
    CHECK_OK(hs_scan_get_points(b, B, 3 * n, NULL, 0));
    CHECK(memcmp(A, B, sizeof(double) * 3 * n) == 0);
    /* evenness: nearest-neighbour distances within a factor of 4 */
    double mn = 1e9, mx = 0;
    for (size_t i = 0; i < n; i++) {
        double best = 1e9;
        for (size_t j = 0; j < n; j++) {
            if (i == j) continue;
            double e[3];
            hs__v3_sub(&A[3 * i], &A[3 * j], e);
            best = fmin(best, hs__v3_norm(e));
        }
        mn = fmin(mn, best);
        mx = fmax(mx, best);
    }
    CHECKF(mx < 4 * mn && mn > 0, "nearest-neighbour distances %g .. %g", mn, mx);
    hs_scan_destroy(a); hs_scan_destroy(b);
    /* fewer points than max_points: all kept */
    o = opts(0, 1000000);
    CHECK_OK(hs_scan_load(path_in("sub.json"), &o, &a));
    hs_scan_info info;
    CHECK_OK(hs_scan_get_info(a, &info));
    CHECK(info.num_points > 500 && info.num_points <= info.num_raw_points);
    hs_scan_destroy(a);
    /* subsample directly: duplicates and m = 1 */
    double P[30] = {0};
    size_t sel[10], cnt = 0;
    CHECK_OK(hs__pp_subsample(P, 10, 3, sel, &cnt));
    CHECK(cnt == 1);
    free(A); free(B); free(img);
}

/* ---- optimized preprocessing == reference ------------------------------------ */

static unsigned long long g_rs = 12345;
static double urand(void) {
    g_rs ^= g_rs << 13; g_rs ^= g_rs >> 7; g_rs ^= g_rs << 17;
    return (double)(g_rs >> 11) * (1.0 / 9007199254740992.0);
}

/* Both implementations on one frame: same status, counts, bytes. */
static void check_same_depth(const hs__depth_frame *f, const hs_scan_options *o, const char *what) {
    hs__pp_params pp;
    CHECK_OK(hs__pp_params_from_options(o, &pp));
    hs__cloud a, b;
    size_t ra = 0, rb = 0;
    hs_status sa = hs__preprocess_depth(f, &pp, "x.png", &a, &ra);
    char ma[512];
    snprintf(ma, sizeof ma, "%s", hs_last_error());
    hs_status sb = ref_preprocess_depth(f, &pp, "x.png", &b, &rb);
    CHECKF(sa == sb, "%s: status %d, reference %d", what, (int)sa, (int)sb);
    if (sa != HS_OK || sb != HS_OK) {
        CHECKF(strcmp(ma, hs_last_error()) == 0, "%s: message \"%s\", reference \"%s\"", what, ma, hs_last_error());
        if (sa == HS_OK) hs__cloud_free(&a);
        if (sb == HS_OK) hs__cloud_free(&b);
        return;
    }
    CHECKF(ra == rb, "%s: raw %zu, reference %zu", what, ra, rb);
    CHECKF(a.n == b.n, "%s: %zu points, reference %zu", what, a.n, b.n);
    if (a.n == b.n) {
        CHECKF(memcmp(a.xyz, b.xyz, a.n * 3 * sizeof(double)) == 0, "%s: points differ", what);
        CHECKF(memcmp(a.nrm, b.nrm, a.n * 3 * sizeof(double)) == 0, "%s: normals differ", what);
    }
    hs__cloud_free(&a);
    hs__cloud_free(&b);
}

/* A noisy blob hand (spheres) before a wall, holes and flying pixels;
 * (ox, oy) shifts it in the image (to touch the border). scale: depth_scale. */
static uint16_t *blob_image(int w, int h, double fx, double cx, double cy, double ox, double oy, double scale,
                            double noise, double holes) {
    uint16_t *img = malloc(sizeof(uint16_t) * w * h);
    double balls[16][4] = {{ox, oy + 0.02, 0.52, 0.045}};
    int nb = 1;
    for (int f = 0; f < 5; f++)
        for (int k = 0; k < 3; k++) {
            double ang = -0.6 + 0.3 * f;
            balls[nb][0] = ox + sin(ang) * (0.06 + 0.025 * k);
            balls[nb][1] = oy - cos(ang) * (0.06 + 0.025 * k) + 0.02;
            balls[nb][2] = 0.5;
            balls[nb][3] = 0.011;
            nb++;
        }
    for (int v = 0; v < h; v++)
        for (int u = 0; u < w; u++) {
            double dx = (u - cx) / fx, dy = (v - cy) / fx, best = 1.2;
            for (int b = 0; b < nb; b++) {
                double a = dx * dx + dy * dy + 1, bb = -2 * (dx * balls[b][0] + dy * balls[b][1] + balls[b][2]);
                double c = balls[b][0] * balls[b][0] + balls[b][1] * balls[b][1] + balls[b][2] * balls[b][2] -
                           balls[b][3] * balls[b][3];
                double disc = bb * bb - 4 * a * c;
                if (disc >= 0) {
                    double t = (-bb - sqrt(disc)) / (2 * a);
                    if (t > 0 && t < best) best = t;
                }
            }
            double z = best + noise * (urand() + urand() - 1);
            if (urand() < 0.01) z = 0.5 + 0.7 * urand(); /* flying */
            double q = z / scale;
            img[v * w + u] = urand() < holes ? 0 : (uint16_t)(q > 65535 ? 65535 : lround(q));
        }
    return img;
}

static void test_preprocess_matches_reference(void) {
    const int w = 320, h = 240;
    const double fx = 240, cx = 159.5, cy = 119.5;
    double kp[75] = {0};
    int32_t present[25] = {0};
    double kpv[6][3] = {{0, 0.08, 0.5}, {-0.07, -0.02, 0.5}, {-0.03, -0.09, 0.5}, {0, -0.1, 0.5},
                        {0.03, -0.09, 0.5}, {0.06, -0.06, 0.5}};
    int kj[6] = {0, 4, 9, 14, 19, 24};
    const int maxp[5] = {0, 37, 300, 6000, 1000000};
    struct { double ox, oy, scale, noise, holes; } cases[5] = {
        {0, 0, 0.001, 0.0015, 0.02},   /* centred */
        {-0.19, 0, 0.001, 0.0015, 0.02}, /* touching the left border */
        {0.2, 0.15, 0.001, 0.004, 0.1},  /* corner, noisier, more holes */
        {0, 0, 0.0001, 0.0015, 0.02},  /* 0.1 mm units: wide integer thresholds */
        {0, 0, 0.004, 0.0015, 0.0},    /* coarse units */
    };
    uint8_t *mask = malloc((size_t)w * h);
    for (int c = 0; c < 5; c++) {
        uint16_t *img = blob_image(w, h, fx, cx, cy, cases[c].ox, cases[c].oy, cases[c].scale, cases[c].noise,
                                   cases[c].holes);
        for (int i = 0; i < 6; i++) {
            kp[3 * kj[i]] = kpv[i][0] + cases[c].ox;
            kp[3 * kj[i] + 1] = kpv[i][1] + cases[c].oy;
            kp[3 * kj[i] + 2] = kpv[i][2];
            present[kj[i]] = 1;
        }
        for (int i = 0; i < w * h; i++) mask[i] = img[i] && img[i] * cases[c].scale < 0.8 ? 255 : 0;
        for (int mode = 0; mode < 4; mode++) { /* keypoints, none, mask, keep_all */
            hs__depth_frame f = {w, h, img, mode == 2 ? mask : NULL, fx, fx * 1.01, cx, cy, cases[c].scale,
                                 mode == 0 || mode == 3 ? kp : NULL, present, NULL, NULL};
            for (int k = 0; k < 5; k++) {
                if (mode == 3 && k) break;
                hs_scan_options o = opts(mode == 3, maxp[k]);
                if (c == 2 && k == 0) { o.radius = 0.08; o.band = 0.03; } /* tight segmentation */
                if (c == 4 && k == 2) { o.depth_min = 0.45; o.depth_max = 0.9; }
                char what[96];
                snprintf(what, sizeof what, "case %d mode %d max_points %d", c, mode, maxp[k]);
                check_same_depth(&f, &o, what);
            }
        }
        free(img);
    }
    /* empty frames: the same error */
    uint16_t *img = calloc((size_t)w * h, sizeof(uint16_t));
    hs__depth_frame f = {w, h, img, NULL, fx, fx, cx, cy, 0.001, kp, present, NULL, NULL};
    hs_scan_options o = opts(0, 0);
    check_same_depth(&f, &o, "all zero");
    for (int i = 0; i < w * h; i++) img[i] = 3000;
    check_same_depth(&f, &o, "out of range");
    for (int i = 0; i < w * h; i++) img[i] = 1500;
    check_same_depth(&f, &o, "no pixel near the keypoints");
    for (int i = 0; i < w * h; i++) img[i] = (i * 7919) % 5 ? 0 : 500; /* isolated pixels */
    f.keypoints = NULL;
    check_same_depth(&f, &o, "only flying pixels");
    free(img);
    free(mask);
}

/* hs__pp_subsample == the plain voxel + O(m n) farthest-point reference on
 * clouds with clusters, duplicates, exact ties (a regular grid) and lines. */
static void test_subsample_matches_reference(void) {
    const size_t ns[6] = {1200, 5000, 20000, 3000, 4000, 999};
    const size_t ms[5] = {1, 10, 500, 1000, 7000};
    for (int c = 0; c < 6; c++) {
        size_t n = ns[c];
        double *P = malloc(sizeof(double) * 3 * n);
        for (size_t i = 0; i < n; i++) {
            double *p = &P[3 * i];
            if (c == 3) { /* regular grid: many equal distances */
                p[0] = 0.001 * (double)(i % 60); p[1] = 0.001 * (double)(i / 60); p[2] = 0.5;
            } else if (c == 4) { /* duplicates and a line */
                size_t j = i % 700;
                p[0] = 0.0003 * (double)j; p[1] = j % 3 ? 0.01 : 0.0; p[2] = 0.6;
            } else { /* a curved patch with a dense cluster */
                double a = urand(), b = urand();
                if (urand() < 0.3) { a *= 0.1; b *= 0.1; }
                p[0] = 0.15 * a; p[1] = 0.12 * b; p[2] = 0.5 + 0.05 * sin(6 * a) * cos(5 * b);
            }
        }
        for (int k = 0; k < 5; k++) {
            size_t m = ms[k], cap = n < m ? n : m;
            size_t *s1 = malloc(sizeof(size_t) * cap), *s2 = malloc(sizeof(size_t) * cap), c1 = 0, c2 = 0;
            CHECK_OK(hs__pp_subsample(P, n, m, s1, &c1));
            CHECK_OK(ref_pp_subsample(P, n, m, s2, &c2));
            CHECKF(c1 == c2, "cloud %d m %zu: %zu points, reference %zu", c, m, c1, c2);
            if (c1 == c2) CHECKF(memcmp(s1, s2, c1 * sizeof(size_t)) == 0, "cloud %d m %zu: selection differs", c, m);
            free(s1); free(s2);
        }
        free(P);
    }
}

/* Frame fi of subject_000 of a synthetic dataset: the sidecar and PNG
 * bytes (the caller frees them), the parsed sidecar (hs__scan_meta_free),
 * and the depth image decoded on this thread (png_name names it). */
static void read_synth_frame(const char *folder, int fi, const char *png_name, unsigned char **js, size_t *jn,
                             unsigned char **pb, size_t *pn, hs__scan_meta *meta, uint16_t **img, int *w,
                             int *h) {
    char jp[700], pp[700];
    snprintf(jp, sizeof jp, "%s/subject_000/frame_%02d.json", folder, fi);
    snprintf(pp, sizeof pp, "%s/subject_000/frame_%02d.png", folder, fi);
    CHECK_OK(hs__read_file(jp, 1 << 26, js, jn));
    CHECK_OK(hs__read_file(pp, 1 << 28, pb, pn));
    memset(meta, 0, sizeof *meta);
    CHECK_OK(hs__scan_parse_json_memory((const char *)*js, *jn, "frame.json", meta));
    CHECK_OK(hs__png_decode_depth(*pb, *pn, png_name, meta->width, meta->height, img, w, h));
}

/* A frame of the synthetic generator, through both implementations. */
static void test_synth_frame_matches_reference(void) {
    char folder[600];
    snprintf(folder, sizeof folder, "%s/synth_ref", g_dir);
    hs_synth_options so = tu_synth_options(1, 2);
    CHECK_OK(hs_synth_dataset(folder, &so, NULL, NULL));
    for (int fi = 0; fi < 2; fi++) {
        unsigned char *js = NULL, *pb = NULL;
        size_t jn = 0, pn = 0;
        hs__scan_meta meta;
        uint16_t *img = NULL;
        int w = 0, h = 0;
        read_synth_frame(folder, fi, "frame.png", &js, &jn, &pb, &pn, &meta, &img, &w, &h);
        hs__depth_frame f = {w, h, img, NULL, meta.fx, meta.fy, meta.cx, meta.cy, meta.depth_scale,
                             meta.has_keypoints ? meta.keypoints : NULL, meta.kp_present, NULL, NULL};
        hs_scan_options o = opts(0, 0);
        check_same_depth(&f, &o, "synthetic frame");
        f.keypoints = NULL;
        check_same_depth(&f, &o, "synthetic frame, no keypoints");
        hs__scan_meta_free(&meta);
        free(img); free(js); free(pb);
    }
}

/* A synthetic 640x480 frame loaded through hs__scan_load_memory (its rows
 * decode on a worker while preprocessing starts) gives exactly what the
 * decode-then-preprocess path gives; a cut or corrupted file fails there
 * with the message the plain decode gives. (The loads are forced through
 * the worker: by default it runs only when it overlaps enough.) */
static void test_threaded_decode(void) {
    hs__scan_threaded = 2; /* every load below through the worker */
    char folder[600];
    snprintf(folder, sizeof folder, "%s/synth_threaded", g_dir);
    hs_synth_options so = tu_synth_options(1, 3);
    CHECK_OK(hs_synth_dataset(folder, &so, NULL, NULL));
    for (int fi = 0; fi < 3; fi++) {
        unsigned char *js = NULL, *pb = NULL;
        size_t jn = 0, pn = 0;
        hs__scan_meta meta;
        uint16_t *img = NULL;
        int w = 0, h = 0;
        read_synth_frame(folder, fi, "memory.png", &js, &jn, &pb, &pn, &meta, &img, &w, &h);
        CHECK((size_t)meta.width * meta.height >= HS__SCAN_THREADED_PIXELS);
        hs__depth_frame f = {w, h, img, NULL, meta.fx, meta.fy, meta.cx, meta.cy, meta.depth_scale,
                             meta.has_keypoints ? meta.keypoints : NULL, meta.kp_present, NULL, NULL};
        hs__pp_params pp_;
        CHECK_OK(hs__pp_params_from_options(NULL, &pp_));
        hs__cloud ref;
        size_t raw = 0;
        CHECK_OK(hs__preprocess_depth(&f, &pp_, "memory.png", &ref, &raw));
        hs_scan *s = NULL;
        hs__scan_threaded = fi == 2 ? 0 : 2; /* the last frame all on this thread (normals too) */
        CHECK_OK(hs__scan_load_memory((const char *)js, jn, pb, pn, NULL, 0, NULL, &s));
        hs__scan_threaded = 2;
        if (s) {
            size_t n = hs_scan_num_points(s);
            hs_scan_info info;
            CHECK_OK(hs_scan_get_info(s, &info));
            CHECKF(n == ref.n && info.num_raw_points == raw, "frame %d: %zu points (%zu raw), expected %zu (%zu)",
                   fi, n, info.num_raw_points, ref.n, raw);
            if (n == ref.n) {
                double *P = malloc(sizeof(double) * 3 * n), *N = malloc(sizeof(double) * 3 * n);
                CHECK_OK(hs_scan_get_points(s, P, 3 * n, N, 3 * n));
                if (meta.is_left) /* the scan holds a left hand mirrored (x negated) */
                    for (size_t i = 0; i < n; i++) { P[3 * i] = -P[3 * i]; N[3 * i] = -N[3 * i]; }
                CHECKF(memcmp(P, ref.xyz, sizeof(double) * 3 * n) == 0 &&
                           memcmp(N, ref.nrm, sizeof(double) * 3 * n) == 0,
                       "frame %d: points or normals differ from the plain path", fi);
                free(P); free(N);
            }
            hs_scan_destroy(s);
        }
        hs__cloud_free(&ref);
        if (fi == 0) {
            /* cuts: in the header, through the image data, before IEND */
            int bad = 0, tried = 0;
            for (int c = 0; c <= 40; c++) {
                size_t k = c < 40 ? 40 + (pn - 80) * (size_t)c / 40 : pn - 6;
                unsigned char *copy = malloc(k);
                memcpy(copy, pb, k);
                uint16_t *o = NULL;
                int ow, oh;
                hs_status s1 = hs__png_decode_depth(copy, k, "memory.png", w, h, &o, &ow, &oh);
                char m1[512];
                snprintf(m1, sizeof m1, "%s", hs_last_error());
                if (s1 == HS_OK) free(o);
                hs_scan *t = NULL;
                hs_status s2 = hs__scan_load_memory((const char *)js, jn, copy, k, NULL, 0, NULL, &t);
                if (s2 == HS_OK) hs_scan_destroy(t);
                tried++;
                if (s1 == HS_OK || s2 != s1 || strcmp(m1, hs_last_error()) != 0) {
                    if (bad++ < 3) fprintf(stderr, "  cut at %zu: plain %d \"%s\", threaded %d \"%s\"\n", k,
                                           (int)s1, m1, (int)s2, hs_last_error());
                }
                free(copy);
            }
            CHECKF(bad == 0, "%d of %d cut files: threaded load differs or succeeds", bad, tried);
            /* with a mask (decoded on this thread while the worker decodes
             * the depth), both ways the same points; a cut mask the same error */
            uint8_t *mk = calloc((size_t)w * h, 1);
            for (int v = h / 4; v < 3 * h / 4; v++)
                for (int u = w / 4; u < 3 * w / 4; u++) mk[(size_t)v * w + u] = 255;
            write_png("threaded_mask.png", w, h, 8, PNG_COLOR_TYPE_GRAY, mk);
            size_t mn = 0;
            unsigned char *mb = read_all("threaded_mask.png", &mn);
            for (int cutm = 0; cutm < 2; cutm++) {
                size_t ml = cutm ? mn / 2 : mn;
                hs_status sm[2];
                char mm[2][512];
                size_t nm[2] = {0, 0};
                double *pm[2] = {NULL, NULL};
                for (int mode = 0; mode < 2; mode++) {
                    hs__scan_threaded = mode ? 2 : 0;
                    hs_scan *t = NULL;
                    sm[mode] = hs__scan_load_memory((const char *)js, jn, pb, pn, mb, ml, NULL, &t);
                    snprintf(mm[mode], sizeof mm[mode], "%s", sm[mode] == HS_OK ? "" : hs_last_error());
                    if (t) {
                        nm[mode] = hs_scan_num_points(t);
                        pm[mode] = malloc(sizeof(double) * 3 * (nm[mode] + 1));
                        CHECK_OK(hs_scan_get_points(t, pm[mode], 3 * nm[mode], NULL, 0));
                        hs_scan_destroy(t);
                    }
                }
                hs__scan_threaded = 2;
                CHECKF(sm[0] == sm[1] && strcmp(mm[0], mm[1]) == 0 && nm[0] == nm[1] &&
                           (nm[0] == 0 || memcmp(pm[0], pm[1], sizeof(double) * 3 * nm[0]) == 0),
                       "mask%s: one thread %d \"%s\" (%zu points), worker %d \"%s\" (%zu points)",
                       cutm ? " cut" : "", (int)sm[0], mm[0], nm[0], (int)sm[1], mm[1], nm[1]);
                if (cutm) CHECKF(sm[1] != HS_OK && strstr(mm[1], "memory_mask.png"), "cut mask: \"%s\"", mm[1]);
                else CHECKF(sm[1] == HS_OK && nm[1] > 0, "mask: status %d, %zu points", (int)sm[1], nm[1]);
                free(pm[0]); free(pm[1]);
            }
            free(mb); free(mk);
            /* a flipped byte in the middle of the image data: the CRC */
            unsigned char *copy = malloc(pn);
            memcpy(copy, pb, pn);
            copy[pn / 2] ^= 0x5a;
            hs_scan *t = NULL;
            CHECK_FAIL(hs__scan_load_memory((const char *)js, jn, copy, pn, NULL, 0, NULL, &t), HS_ERR_FORMAT,
                       "memory.png", "CRC");
            free(copy);
        }
        hs__scan_meta_free(&meta);
        free(img); free(js); free(pb);
    }
    hs__scan_threaded = 1;
}

/* ---- PLY ------------------------------------------------------------------------ */

static size_t make_ply_points(double *xyz, double *nrm, int n) {
    /* a sphere cap of radius 0.07 around (0, 0, 0.55), facing the camera */
    for (int i = 0; i < n; i++) {
        double t = (i + 0.5) / n, phi = i * 2.399963229728653;
        double ct = 1 - 0.8 * t, st = sqrt(1 - ct * ct);
        double d[3] = {st * cos(phi), st * sin(phi), -ct};
        for (int k = 0; k < 3; k++) {
            xyz[3 * i + k] = 0.07 * d[k] + (k == 2 ? 0.55 : 0);
            nrm[3 * i + k] = d[k];
        }
    }
    return (size_t)n;
}

static void test_ply_ascii_round_trip(void) {
    enum { NP = 1500 };
    static double xyz[3 * NP], nrm[3 * NP];
    make_ply_points(xyz, nrm, NP);
    size_t cap = 200 + NP * 120;
    char *buf = malloc(cap);
    size_t len = (size_t)snprintf(buf, cap,
                                  "ply\r\nformat ascii 1.0\ncomment test\nelement vertex %d\n"
                                  "property double x\nproperty double y\nproperty double z\n"
                                  "property uchar red\nproperty list uchar int idx\n"
                                  "element face 1\nproperty list uchar int vertex_indices\nend_header\n",
                                  NP);
    for (int i = 0; i < NP; i++)
        len += (size_t)snprintf(buf + len, cap - len, "%.17g %.17g %.17g 7 2 1 2\n", xyz[3 * i],
                                xyz[3 * i + 1], xyz[3 * i + 2]);
    len += (size_t)snprintf(buf + len, cap - len, "3 0 1 2\n");
    write_bytes("cloud_a.ply", buf, len);
    write_text("cloud_a.json", "{\"format\": \"handshape.scan/1\", \"points\": \"cloud_a.ply\", "
                               "\"hand\": \"right\", \"subject\": \"p\"}");
    hs_scan_options o = opts(1, 0);
    hs_scan *s = NULL;
    CHECK_OK(hs_scan_load(path_in("cloud_a.json"), &o, &s));
    CHECK(hs_scan_num_points(s) == NP);
    double *P = malloc(sizeof xyz), *N = malloc(sizeof nrm);
    CHECK_OK(hs_scan_get_points(s, P, 3 * NP, N, 3 * NP));
    double err = 0, nerr = 0;
    for (int i = 0; i < 3 * NP; i++) err = fmax(err, fabs(P[i] - xyz[i]));
    for (int i = 0; i < NP; i++) nerr = fmax(nerr, 1 - hs__v3_dot(&N[3 * i], &nrm[3 * i]));
    CHECKF(err < 1e-15, "ascii round trip error %g", err);
    CHECKF(nerr < 0.02, "estimated normals off by 1 - cos = %g", nerr); /* PCA, facing camera */
    hs_scan_info info;
    CHECK_OK(hs_scan_get_info(s, &info));
    CHECK(info.from_points && info.num_raw_points == NP && info.width == 0);
    hs_scan_destroy(s);
    /* default preprocessing subsamples */
    o = opts(0, 400);
    CHECK_OK(hs_scan_load(path_in("cloud_a.json"), &o, &s));
    CHECK(hs_scan_num_points(s) == 400);
    hs_scan_destroy(s);
    free(buf); free(P); free(N);
}

static size_t make_binary_ply(unsigned char *buf, size_t cap, const double *xyz, const double *nrm,
                              int n, int use_float) {
    int len = snprintf((char *)buf, cap,
                       "ply\nformat binary_little_endian 1.0\nelement extra 2\nproperty list uchar "
                       "ushort stuff\nelement vertex %d\nproperty %s x\nproperty %s y\nproperty %s z\n"
                       "property short pad\nproperty %s nx\nproperty %s ny\nproperty %s nz\nend_header\n",
                       n, use_float ? "float" : "double", use_float ? "float" : "double",
                       use_float ? "float" : "double", use_float ? "float" : "double",
                       use_float ? "float" : "double", use_float ? "float" : "double");
    size_t p = (size_t)len;
    for (int e = 0; e < 2; e++) { /* extra: list of 2 ushorts */
        buf[p++] = 2; buf[p++] = 1; buf[p++] = 0; buf[p++] = 2; buf[p++] = 0;
    }
    for (int i = 0; i < n; i++) {
        for (int k = 0; k < 7; k++) {
            if (k == 3) { buf[p++] = 0x34; buf[p++] = 0x12; continue; }
            double v = k < 3 ? xyz[3 * i + k] : nrm[3 * i + k - 4];
            if (use_float) { float fv = (float)v; memcpy(buf + p, &fv, 4); p += 4; }
            else { memcpy(buf + p, &v, 8); p += 8; }
        }
    }
    return p;
}

static void test_ply_binary_round_trip(void) {
    enum { NP = 800 };
    static double xyz[3 * NP], nrm[3 * NP];
    make_ply_points(xyz, nrm, NP);
    size_t cap = 1000 + NP * 64;
    unsigned char *buf = malloc(cap);
    for (int fl = 0; fl < 2; fl++) {
        size_t len = make_binary_ply(buf, cap, xyz, nrm, NP, fl);
        hs__cloud c;
        CHECK_OK(hs__scan_parse_ply_memory(buf, len, "b.ply", &c));
        CHECK(c.n == NP && c.nrm != NULL);
        double err = 0;
        for (int i = 0; i < 3 * NP && c.n == NP; i++) {
            double want = fl ? (double)(float)xyz[i] : xyz[i];
            err = fmax(err, fabs(c.xyz[i] - want));
        }
        CHECKF(err == 0, "binary round trip error %g", err);
        hs__cloud_free(&c);
    }
    size_t len = make_binary_ply(buf, cap, xyz, nrm, NP, 0);
    write_bytes("cloud_b.ply", buf, len);
    char js[512];
    snprintf(js, sizeof js, "{\"format\": \"handshape.scan/1\", \"points\": \"cloud_b.ply\", "
                            "\"hand\": \"left\", \"subject\": \"p\"}");
    write_text("cloud_b.json", js);
    hs_scan_options o = opts(1, 0);
    hs_scan *s = NULL;
    CHECK_OK(hs_scan_load(path_in("cloud_b.json"), &o, &s));
    CHECK(hs_scan_num_points(s) == NP);
    double *P = malloc(sizeof xyz), *N = malloc(sizeof nrm);
    CHECK_OK(hs_scan_get_points(s, P, 3 * NP, N, 3 * NP));
    int ok = 1;
    for (int i = 0; i < NP; i++) { /* left: mirrored; given normals kept */
        if (P[3 * i] != -xyz[3 * i] || P[3 * i + 1] != xyz[3 * i + 1]) ok = 0;
        if (fabs(N[3 * i] + nrm[3 * i]) > 1e-12 || fabs(N[3 * i + 2] - nrm[3 * i + 2]) > 1e-12) ok = 0;
    }
    CHECK(ok);
    hs_scan_destroy(s);
    free(buf); free(P); free(N);
}

static void test_ply_malformed(void) {
    hs__cloud c;
    const char *hdr = "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
                      "property float z\nend_header\n";
    char buf[1024];
    snprintf(buf, sizeof buf, "%s0 0 0.5\n1 1 0.5\n", hdr);
    CHECK_OK(hs__scan_parse_ply_memory(buf, strlen(buf), "ok.ply", &c));
    CHECK(c.n == 2 && c.xyz[3] == 1 && c.nrm == NULL);
    hs__cloud_free(&c);
#define PLY_BAD(text, status, s1)                                                                  \
    CHECK_FAIL(hs__scan_parse_ply_memory(text, strlen(text), "bad.ply", &c), status, "bad.ply", s1)
    PLY_BAD("plx\nformat ascii 1.0\n", HS_ERR_FORMAT, "not a PLY");
    PLY_BAD("ply\nformat foo 1.0\nend_header\n", HS_ERR_FORMAT, "unknown format");
    PLY_BAD("ply\nformat binary_big_endian 1.0\nelement vertex 1\nproperty float x\nend_header\n",
            HS_ERR_UNSUPPORTED, "big_endian");
    PLY_BAD("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n0 0\n",
            HS_ERR_FORMAT, "'z'");
    PLY_BAD("ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float "
            "z\nend_header\n0 0 nan\n1 1 1\n", HS_ERR_FORMAT, "not finite");
    PLY_BAD("ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float "
            "z\nend_header\n0 0 1e999\n1 1 1\n", HS_ERR_FORMAT, "not finite");
    PLY_BAD("ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float "
            "z\nend_header\n0 0 1\n1 1\n", HS_ERR_FORMAT, "truncated");
    PLY_BAD("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float "
            "z\nend_header\n0 0 1,5\n", HS_ERR_FORMAT, "not a number");
    PLY_BAD("ply\nformat ascii 1.0\nelement vertex 4000000000\nproperty float x\nproperty float y\n"
            "property float z\nend_header\n0 0 1\n", HS_ERR_OUT_OF_RANGE, "limit");
    PLY_BAD("ply\nformat binary_little_endian 1.0\nelement vertex 1000000\nproperty float x\nproperty "
            "float y\nproperty float z\nend_header\n0123456789ab", HS_ERR_FORMAT, "bytes left");
    PLY_BAD("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n", HS_ERR_FORMAT, "end_header");
    PLY_BAD("ply\nformat ascii 1.0\nelement vertex -1\nproperty float x\nend_header\n", HS_ERR_FORMAT, "count");
    PLY_BAD("ply\nformat ascii 1.0\nelement vertex 1\nproperty int x\nproperty float y\nproperty float z\n"
            "end_header\n1 1 1\n", HS_ERR_UNSUPPORTED, "float or double");
    PLY_BAD("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float x\nend_header\n",
            HS_ERR_FORMAT, "twice");
    PLY_BAD("ply\nformat ascii 1.0\nelement face 1\nproperty float q\nend_header\n1\n", HS_ERR_FORMAT,
            "no 'vertex'");
    PLY_BAD("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
            "property float nx\nend_header\n1 1 1 1\n", HS_ERR_FORMAT, "nx");
    PLY_BAD("ply\nformat ascii 1.0\nelement vertex 1\nproperty float32 x\nproperty float y\nproperty float z\n"
            "blah\nend_header\n1 1 1\n", HS_ERR_FORMAT, "unknown keyword");
    /* through hs_scan_load: a missing PLY file, and an empty one */
    hs_scan *s = NULL;
    write_text("noply.json", "{\"format\": \"handshape.scan/1\", \"points\": \"missing.ply\", "
                             "\"hand\": \"right\", \"subject\": \"p\"}");
    CHECK_FAIL(hs_scan_load(path_in("noply.json"), NULL, &s), HS_ERR_IO, "missing.ply", "cannot open");
    const char *empty_ply = "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nproperty float y\n"
                            "property float z\nend_header\n";
    write_text("empty.ply", empty_ply);
    write_text("emptyply.json", "{\"format\": \"handshape.scan/1\", \"points\": \"empty.ply\", "
                                "\"hand\": \"right\", \"subject\": \"p\"}");
    CHECK_FAIL(hs_scan_load(path_in("emptyply.json"), NULL, &s), HS_ERR_NUMERIC, "empty.ply", "empty frame");
    write_text("far.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
                          "property float z\nend_header\n0 0 9\n");
    write_text("farply.json", "{\"format\": \"handshape.scan/1\", \"points\": \"far.ply\", "
                              "\"hand\": \"right\", \"subject\": \"p\"}");
    CHECK_FAIL(hs_scan_load(path_in("farply.json"), NULL, &s), HS_ERR_NUMERIC, "far.ply", "empty frame");
}

static void test_ply_truncated_prefixes(void) {
    enum { NP = 60 };
    static double xyz[3 * NP], nrm[3 * NP];
    make_ply_points(xyz, nrm, NP);
    unsigned char buf[8192];
    size_t len = make_binary_ply(buf, sizeof buf, xyz, nrm, NP, 1);
    int bad = 0;
    for (size_t k = 0; k < len; k++) {
        unsigned char *copy = malloc(k ? k : 1); /* exact size, so ASan sees overreads */
        memcpy(copy, buf, k);
        hs__cloud c;
        hs_status st = hs__scan_parse_ply_memory(copy, k, "cut.ply", &c);
        if (st == HS_OK || hs_last_error()[0] == 0 || c.xyz) bad++;
        if (st == HS_OK) hs__cloud_free(&c);
        free(copy);
    }
    CHECKF(bad == 0, "%d prefixes decoded or left no message", bad);
}

/* ---- PNG ------------------------------------------------------------------------ */

static void test_png_malformed(void) {
    const int w = 16, h = 12;
    uint16_t *img = plane_image(w, h, 500);
    uint8_t rgb[16 * 12 * 3] = {0};
    hs_scan *s = NULL;
    write_png("grey8.png", w, h, 8, PNG_COLOR_TYPE_GRAY, rgb);
    write_png("rgb.png", w, h, 8, PNG_COLOR_TYPE_RGB, rgb);
    write_png("pal.png", w, h, 8, PNG_COLOR_TYPE_PALETTE, rgb);
    uint16_t *wide = plane_image(w + 1, h, 500);
    write_png("wrongsize.png", w + 1, h, 16, PNG_COLOR_TYPE_GRAY, wide);
    free(wide);
    const char *files[4] = {"grey8.png", "rgb.png", "pal.png", "wrongsize.png"};
    const char *want[4] = {"8-bit greyscale", "RGB", "palette", "17x12"};
    hs_status st[4] = {HS_ERR_UNSUPPORTED, HS_ERR_UNSUPPORTED, HS_ERR_UNSUPPORTED, HS_ERR_FORMAT};
    for (int i = 0; i < 4; i++) {
        char extra[128];
        snprintf(extra, sizeof extra, ", \"depth\": \"%s\"", files[i]);
        write_sidecar("pngbad.json", w, h, 20, 20, 8, 6, "right", extra);
        CHECK_FAIL(hs_scan_load(path_in("pngbad.json"), NULL, &s), st[i], files[i], want[i]);
    }
    /* a header claiming 100000 x 100000: rejected before any allocation */
    write_depth("ok16.png", w, h, img);
    size_t n = 0;
    unsigned char *d = read_all("ok16.png", &n);
    unsigned char *huge = malloc(n);
    memcpy(huge, d, n);
    const uint32_t big = 100000;
    unsigned char be[4] = {(unsigned char)(big >> 24), (unsigned char)(big >> 16), (unsigned char)(big >> 8),
                           (unsigned char)big};
    memcpy(huge + 16, be, 4);
    memcpy(huge + 20, be, 4);
    uint16_t *out = NULL;
    int ow, oh;
    CHECK_FAIL(hs__png_decode_depth(huge, n, "huge.png", 0, 0, &out, &ow, &oh), HS_ERR_OUT_OF_RANGE,
               "huge.png", "100000x100000");
    /* 9000 x 10 (over the per-side limit, small area), with a valid CRC: libpng's limit also holds */
    huge[16] = 0; huge[17] = 0; huge[18] = 0x23; huge[19] = 0x28; /* 9000 */
    huge[20] = 0; huge[21] = 0; huge[22] = 0; huge[23] = 10;
    CHECK_FAIL(hs__png_decode_depth(huge, n, "wide.png", 0, 0, &out, &ow, &oh), HS_ERR_OUT_OF_RANGE,
               "wide.png", "9000x10");
    /* not a PNG at all */
    CHECK_FAIL(hs__png_decode_depth("hello world", 11, "text.png", 0, 0, &out, &ow, &oh), HS_ERR_FORMAT,
               "text.png", "not a PNG");
    /* corrupted data (CRC) */
    memcpy(huge, d, n);
    huge[n / 2] ^= 0x55;
    CHECK_ERR(hs__png_decode_depth(huge, n, "crc.png", 0, 0, &out, &ow, &oh), HS_ERR_FORMAT);
    CHECK(strstr(hs_last_error(), "crc.png") != NULL);
    /* a truncated file through hs_scan_load */
    write_bytes("trunc.png", d, n - 20);
    write_sidecar("trunc.json", w, h, 20, 20, 8, 6, "right", ", \"depth\": \"trunc.png\"");
    CHECK_FAIL(hs_scan_load(path_in("trunc.json"), NULL, &s), HS_ERR_FORMAT, "trunc.png", "");
    /* missing depth file (default stem) */
    write_sidecar("nodepth.json", w, h, 20, 20, 8, 6, "right", NULL);
    CHECK_FAIL(hs_scan_load(path_in("nodepth.json"), NULL, &s), HS_ERR_IO, "nodepth.png", "cannot open");
    /* empty frames: all zero, and all out of range */
    uint16_t *zero = plane_image(w, h, 0);
    write_depth("zero.png", w, h, zero);
    write_sidecar("zero.json", w, h, 20, 20, 8, 6, "right", NULL);
    CHECK_FAIL(hs_scan_load(path_in("zero.json"), NULL, &s), HS_ERR_NUMERIC, "zero.png", "empty frame");
    uint16_t *farimg = plane_image(w, h, 9000);
    write_depth("far.png", w, h, farimg);
    write_sidecar("far.json", w, h, 20, 20, 8, 6, "right", NULL);
    CHECK_FAIL(hs_scan_load(path_in("far.json"), NULL, &s), HS_ERR_NUMERIC, "far.png", "empty frame");
    /* a decodable frame whose only valid pixels are isolated: empty after removal */
    uint16_t *dots = plane_image(w, h, 0);
    dots[3 * w + 3] = 500;
    dots[8 * w + 10] = 500;
    write_depth("dots.png", w, h, dots);
    write_sidecar("dots.json", w, h, 20, 20, 8, 6, "right", NULL);
    CHECK_FAIL(hs_scan_load(path_in("dots.json"), NULL, &s), HS_ERR_NUMERIC, "dots.png", "empty frame");
    /* a tiny depth_scale (1e-72 m per unit): every depth is far below the
     * range, an empty frame, not a hang (the range's integer bounds once
     * looped forever above 2^53; found by fuzz_scan_json_png) */
    uint16_t *tiny = plane_image(w, h, 500);
    write_depth("tiny.png", w, h, tiny);
    char tj[600];
    snprintf(tj, sizeof tj,
             "{\"format\": \"handshape.scan/1\", \"intrinsics\": {\"width\": %d, \"height\": %d, \"fx\": 20, "
             "\"fy\": 20, \"cx\": 8, \"cy\": 6}, \"depth_scale\": 1e-72, \"hand\": \"right\", \"subject\": \"t\"}",
             w, h);
    write_text("tiny.json", tj);
    CHECK_FAIL(hs_scan_load(path_in("tiny.json"), NULL, &s), HS_ERR_NUMERIC, "tiny.png", "empty frame");
    free(tiny);
    free(dots); free(farimg); free(zero);
    free(d); free(huge); free(img);
}

static void test_png_truncated_prefixes(void) {
    const int w = 24, h = 20;
    uint16_t *img = sphere_image(w, h, 20, 20, 11.5, 9.5, 0.5, 0.2);
    write_depth("prefix.png", w, h, img);
    size_t n = 0;
    unsigned char *d = read_all("prefix.png", &n);
    uint16_t *out = NULL;
    int ow, oh, bad = 0;
    CHECK_OK(hs__png_decode_depth(d, n, "prefix.png", w, h, &out, &ow, &oh));
    CHECK(out && ow == w && oh == h && memcmp(out, img, sizeof(uint16_t) * w * h) == 0);
    free(out);
    for (size_t k = 0; k < n; k++) {
        unsigned char *copy = malloc(k ? k : 1);
        memcpy(copy, d, k);
        out = NULL;
        hs_status st = hs__png_decode_depth(copy, k, "cut.png", w, h, &out, &ow, &oh);
        if (st == HS_OK || hs_last_error()[0] == 0 || !strstr(hs_last_error(), "cut.png")) bad++;
        if (st == HS_OK) free(out);
        free(copy);
    }
    CHECKF(bad == 0, "%d of %zu prefixes decoded or gave no message", bad, n);
    free(d); free(img);
}

/* ---- the sidecar ------------------------------------------------------------------ */

static void test_json_malformed(void) {
    hs__scan_meta m;
    const char *base_intr = "\"intrinsics\": {\"width\": 4, \"height\": 3, \"fx\": 10, \"fy\": 10, "
                            "\"cx\": 2, \"cy\": 1}";
    char buf[4096];
#define JSON_OK(body)                                                                              \
    do {                                                                                           \
        snprintf(buf, sizeof buf, "%s", body);                                                     \
        CHECK_OK(hs__scan_parse_json_memory(buf, strlen(buf), "f.json", &m));                      \
        hs__scan_meta_free(&m);                                                                    \
    } while (0)
#define JSON_BAD(body, status, field)                                                              \
    do {                                                                                           \
        snprintf(buf, sizeof buf, "%s", body);                                                     \
        CHECK_FAIL(hs__scan_parse_json_memory(buf, strlen(buf), "f.json", &m), status, "f.json",   \
                   field);                                                                         \
    } while (0)
    char good[2048];
    snprintf(good, sizeof good,
             "{\"format\": \"handshape.scan/1\", %s, \"depth_scale\": 0.001, \"hand\": \"right\", "
             "\"subject\": \"a\"}", base_intr);
    JSON_OK(good);
    /* format */
    JSON_BAD("{\"intrinsics\": {}}", HS_ERR_FORMAT, "'format'");
    JSON_BAD("{\"format\": \"handshape.scan/2\"}", HS_ERR_FORMAT, "handshape.scan/2");
    JSON_BAD("{\"format\": 1}", HS_ERR_FORMAT, "'format'");
    JSON_BAD("[1, 2]", HS_ERR_FORMAT, "top level");
    JSON_BAD("{\"format\": ", HS_ERR_FORMAT, "invalid JSON");
    JSON_BAD("{\"format\": \"handshape.scan/1\", \"format\": \"handshape.scan/1\"}", HS_ERR_FORMAT,
             "invalid JSON");
    /* each field in turn: missing, mistyped, out of range */
    struct { const char *from, *to; hs_status st; const char *field; } cases[] = {
        {"\"width\": 4", "\"width\": \"4\"", HS_ERR_FORMAT, "intrinsics.width"},
        {"\"width\": 4", "\"width\": 0", HS_ERR_OUT_OF_RANGE, "intrinsics.width"},
        {"\"width\": 4", "\"width\": -3", HS_ERR_OUT_OF_RANGE, "intrinsics.width"},
        {"\"width\": 4", "\"width\": 8193", HS_ERR_OUT_OF_RANGE, "8193"},
        {"\"width\": 4", "\"width\": 4.5", HS_ERR_FORMAT, "intrinsics.width"},
        {"\"width\": 4", "\"wide\": 4", HS_ERR_FORMAT, "intrinsics.width"},
        {"\"height\": 3", "\"height\": 100000", HS_ERR_OUT_OF_RANGE, "intrinsics.height"},
        {"\"fx\": 10", "\"fx\": -5", HS_ERR_OUT_OF_RANGE, "intrinsics.fx"},
        {"\"fx\": 10", "\"fx\": 0", HS_ERR_OUT_OF_RANGE, "intrinsics.fx"},
        {"\"fx\": 10", "\"fx\": \"10\"", HS_ERR_FORMAT, "intrinsics.fx"},
        {"\"fx\": 10", "\"fx\": null", HS_ERR_FORMAT, "intrinsics.fx"},
        {"\"fy\": 10", "\"fy\": 1e999", HS_ERR_FORMAT, "overflow"},
        {"\"cx\": 2", "\"cx\": [2]", HS_ERR_FORMAT, "intrinsics.cx"},
        {"\"cy\": 1", "\"cy\": 1e300", HS_ERR_OUT_OF_RANGE, "intrinsics.cx/cy"},
        {"\"depth_scale\": 0.001", "\"depth_scale\": 0", HS_ERR_OUT_OF_RANGE, "depth_scale"},
        {"\"depth_scale\": 0.001", "\"depth_scale\": -0.001", HS_ERR_OUT_OF_RANGE, "depth_scale"},
        {"\"depth_scale\": 0.001", "\"depth_scale\": \"mm\"", HS_ERR_FORMAT, "depth_scale"},
        {"\"depth_scale\": 0.001", "\"scale\": 0.001", HS_ERR_FORMAT, "depth_scale"},
        {"\"depth_scale\": 0.001", "\"depth_scale\": -1e400", HS_ERR_FORMAT, "overflow"},
        {"\"hand\": \"right\"", "\"hand\": \"both\"", HS_ERR_FORMAT, "'hand'"},
        {"\"hand\": \"right\"", "\"hand\": 1", HS_ERR_FORMAT, "'hand'"},
        {"\"hand\": \"right\"", "\"foot\": \"right\"", HS_ERR_FORMAT, "'hand'"},
        {"\"subject\": \"a\"", "\"subject\": 7", HS_ERR_FORMAT, "'subject'"},
        {"\"subject\": \"a\"", "\"subject\": \"\"", HS_ERR_FORMAT, "'subject'"},
        {"\"subject\": \"a\"",
         "\"subject\": \"0123456789012345678901234567890123456789012345678901234567890123456789\"",
         HS_ERR_OUT_OF_RANGE, "'subject'"},
        {"\"subject\": \"a\"", "\"subject\": \"a\", \"depth\": \"x\\u0000y.png\"", HS_ERR_FORMAT, "u0000"},
        {"\"subject\": \"a\"", "\"subject\": \"a\", \"mask\": 3", HS_ERR_FORMAT, "'mask'"},
        {"\"subject\": \"a\"", "\"subject\": \"a\", \"points\": \"p.ply\", \"depth\": \"d.png\"", HS_ERR_FORMAT,
         "'points'"},
        {"\"subject\": \"a\"", "\"subject\": \"a\", \"init\": 3", HS_ERR_FORMAT, "'init'"},
        {"\"subject\": \"a\"", "\"subject\": \"a\", \"init\": {}", HS_ERR_FORMAT, "'init'"},
        {"\"subject\": \"a\"", "\"subject\": \"a\", \"ground_truth\": [1]", HS_ERR_FORMAT, "'ground_truth'"},
        {"\"subject\": \"a\"", "\"subject\": \"a\", \"init\": {\"pose\": {\"theta\": [1, \"x\"]}}",
         HS_ERR_FORMAT, "init.pose.theta[1]"},
        {"\"subject\": \"a\"", "\"subject\": \"a\", \"init\": {\"pose\": {\"beta\": [1]}}", HS_ERR_FORMAT,
         "init.pose.theta"},
        {"\"subject\": \"a\"", "\"subject\": \"a\", \"init\": {\"pose\": {\"theta\": []}}", HS_ERR_FORMAT,
         "init.pose.theta"},
        {"\"subject\": \"a\"", "\"subject\": \"a\", \"init\": {\"pose\": 5}", HS_ERR_FORMAT, "init.pose"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char *at = strstr(good, cases[i].from);
        CHECK(at != NULL);
        if (!at) continue;
        snprintf(buf, sizeof buf, "%.*s%s%s", (int)(at - good), good, cases[i].to, at + strlen(cases[i].from));
        hs_status st = hs__scan_parse_json_memory(buf, strlen(buf), "f.json", &m);
        const char *msg = hs_last_error();
        CHECKF(st == cases[i].st && strstr(msg, "f.json") && strstr(msg, cases[i].field),
               "case %zu (%s): status %s, message \"%s\"", i, cases[i].to, hs_status_str(st), msg);
        if (st == HS_OK) hs__scan_meta_free(&m);
    }
    /* intrinsics missing for a depth frame, allowed for a PLY frame */
    JSON_BAD("{\"format\": \"handshape.scan/1\", \"depth_scale\": 0.001, \"hand\": \"right\", \"subject\": \"a\"}",
             HS_ERR_FORMAT, "'intrinsics'");
    JSON_OK("{\"format\": \"handshape.scan/1\", \"points\": \"a.ply\", \"hand\": \"right\", \"subject\": \"a\"}");
    JSON_BAD("{\"format\": \"handshape.scan/1\", \"points\": \"a.ply\", \"intrinsics\": 4, \"hand\": \"right\", "
             "\"subject\": \"a\"}", HS_ERR_FORMAT, "'intrinsics'");
}

static void test_json_keypoints(void) {
    hs__scan_meta m;
    char buf[4096];
    const char *pre = "{\"format\": \"handshape.scan/1\", \"points\": \"a.ply\", \"hand\": \"right\", "
                      "\"subject\": \"a\", \"init\": {\"keypoints\": {";
    struct { const char *kp; hs_status st; const char *field; } cases[] = {
        {"\"wrist\": [0,0,0.5], \"thumb-tip\": [0,0,0.5], \"index-finger-tip\": [0,0,0.5], "
         "\"middle-finger-tip\": [0,0,0.5], \"pinky-finger-tip\": [0,0,0.5]", HS_OK, ""},
        {"\"wrist\": [0,0,0.5], \"thumb-tip\": [0,0,0.5], \"index-finger-tip\": [0,0,0.5], "
         "\"middle-finger-tip\": [0,0,0.5]", HS_ERR_FORMAT, "at least 4"},
        {"\"thumb-tip\": [0,0,0.5], \"index-finger-tip\": [0,0,0.5], \"middle-finger-tip\": [0,0,0.5], "
         "\"ring-finger-tip\": [0,0,0.5], \"pinky-finger-tip\": [0,0,0.5]", HS_ERR_FORMAT, "wrist"},
        {"\"wrist\": [0,0,0.5], \"thumb-top\": [0,0,0.5]", HS_ERR_FORMAT, "thumb-top"},
        {"\"wrist\": [0,0], \"thumb-tip\": [0,0,0.5]", HS_ERR_FORMAT, "init.keypoints.wrist"},
        {"\"wrist\": [0,0,0.5,1]", HS_ERR_FORMAT, "init.keypoints.wrist"},
        {"\"wrist\": {\"x\": 0}", HS_ERR_FORMAT, "init.keypoints.wrist"},
        {"\"wrist\": [0,\"0\",0.5]", HS_ERR_FORMAT, "init.keypoints.wrist[1]"},
        {"\"wrist\": [0,0,1e309]", HS_ERR_FORMAT, "overflow"},
        {"\"wrist\": [0,0,1e200]", HS_ERR_OUT_OF_RANGE, "init.keypoints.wrist[2]"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        snprintf(buf, sizeof buf, "%s%s}}}", pre, cases[i].kp);
        hs_status st = hs__scan_parse_json_memory(buf, strlen(buf), "k.json", &m);
        const char *msg = hs_last_error();
        if (cases[i].st == HS_OK) {
            CHECKF(st == HS_OK && m.has_keypoints && m.kp_present[0] && m.kp_present[24] && !m.kp_present[1],
                   "case %zu: %s", i, msg);
        } else {
            CHECKF(st == cases[i].st && strstr(msg, "k.json") && strstr(msg, cases[i].field),
                   "case %zu: status %s, message \"%s\"", i, hs_status_str(st), msg);
        }
        if (st == HS_OK) hs__scan_meta_free(&m);
    }
    CHECK(hs__scan_parse_json_memory(NULL, 0, "n.json", &m) == HS_ERR_FORMAT);
}

static void test_pose_and_ground_truth(void) {
    const int w = 20, h = 16;
    uint16_t *img = plane_image(w, h, 500);
    write_depth("posed.png", w, h, img);
    write_sidecar("posed.json", w, h, 20, 20, 9.5, 7.5, "left",
                  ", \"init\": {\"pose\": {\"theta\": [0.1, -0.2, 0.5, 0, 0, 1.5, 0.25]}}, "
                  "\"ground_truth\": {\"keypoints\": {\"wrist\": [1, 2, 3]}, \"note\": \"x\"}");
    hs_scan *s = NULL;
    CHECK_OK(hs_scan_load(path_in("posed.json"), NULL, &s));
    hs_scan_info info;
    CHECK_OK(hs_scan_get_info(s, &info));
    CHECK(info.has_pose && info.num_pose_values == 7 && info.has_ground_truth && !info.has_keypoints);
    double th[7];
    CHECK_OK(hs_scan_get_init_pose(s, th, 7));
    CHECK(th[0] == 0.1 && th[1] == -0.2 && th[5] == 1.5 && th[6] == 0.25);
    CHECK_ERR(hs_scan_get_init_pose(s, th, 6), HS_ERR_BUFFER_TOO_SMALL);
    hs_scan_destroy(s);
    write_sidecar("noposed.json", w, h, 20, 20, 9.5, 7.5, "right", ", \"depth\": \"posed.png\"");
    CHECK_OK(hs_scan_load(path_in("noposed.json"), NULL, &s));
    CHECK_ERR(hs_scan_get_init_pose(s, th, 7), HS_ERR_OUT_OF_RANGE);
    CHECK_OK(hs_scan_get_info(s, &info));
    CHECK(!info.has_ground_truth);
    hs_scan_destroy(s);
    free(img);
}

static void test_load_arguments(void) {
    hs_scan *s = NULL;
    hs_scan_options o = opts(0, 0);
    CHECK_ERR(hs_scan_load(NULL, NULL, &s), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_scan_load(path_in("plane.json"), NULL, NULL), HS_ERR_INVALID_ARGUMENT);
    CHECK_FAIL(hs_scan_load(path_in("does_not_exist.json"), NULL, &s), HS_ERR_IO, "does_not_exist.json", "cannot open");
    CHECK_FAIL(hs_scan_load(g_dir, NULL, &s), HS_ERR_IO, g_dir, "not a regular file");
    o.size = 4;
    CHECK_FAIL(hs_scan_load(path_in("plane.json"), &o, &s), HS_ERR_INVALID_ARGUMENT, "hs_scan_load", "size");
    o = opts(0, -1);
    CHECK_FAIL(hs_scan_load(path_in("plane.json"), &o, &s), HS_ERR_INVALID_ARGUMENT, "hs_scan_load", "max_points");
    o = opts(0, 0);
    o.depth_min = 1.0;
    o.depth_max = 0.5;
    CHECK_FAIL(hs_scan_load(path_in("plane.json"), &o, &s), HS_ERR_INVALID_ARGUMENT, "hs_scan_load", "depth range");
    o = opts(0, 0);
    o.band = NAN;
    CHECK_FAIL(hs_scan_load(path_in("plane.json"), &o, &s), HS_ERR_INVALID_ARGUMENT, "hs_scan_load", "band");
    CHECK(s == NULL);
    CHECK(hs_scan_num_points(NULL) == 0);
}

static void test_dataset(void) {
    char root[600];
    snprintf(root, sizeof root, "%s/ds", g_dir);
    mkdir(root, 0700);
    const char *subs[3] = {"ds/zeta", "ds/alpha", "ds/empty"};
    for (int i = 0; i < 3; i++) mkdir(path_in(subs[i]), 0700);
    mkdir(path_in("ds/.hidden"), 0700);
    write_text("ds/zeta/f2.json", "{}");
    write_text("ds/zeta/f1.json", "{}");
    write_text("ds/zeta/f1.png", "");
    write_text("ds/alpha/b.json", "{}");
    write_text("ds/.hidden/x.json", "{}");
    write_text("ds/top.json", "{}");
    hs_dataset *ds = NULL;
    CHECK_OK(hs_dataset_open(root, &ds));
    CHECK(hs_dataset_num_subjects(ds) == 2);
    CHECK(hs_dataset_subject_name(ds, 0) && !strcmp(hs_dataset_subject_name(ds, 0), "alpha"));
    CHECK(hs_dataset_subject_name(ds, 1) && !strcmp(hs_dataset_subject_name(ds, 1), "zeta"));
    CHECK(hs_dataset_num_frames(ds, 1) == 2 && hs_dataset_num_frames(ds, 0) == 1);
    const char *p = hs_dataset_frame_path(ds, 1, 0);
    char want[700];
    snprintf(want, sizeof want, "%s/zeta/f1.json", root);
    CHECKF(p && !strcmp(p, want), "%s", p ? p : "(null)");
    CHECK(hs_dataset_frame_path(ds, 1, 2) == NULL && hs_dataset_frame_path(ds, 2, 0) == NULL);
    CHECK(hs_dataset_num_frames(ds, -1) == 0 && hs_dataset_subject_name(ds, 5) == NULL);
    hs_dataset_destroy(ds);
    hs_dataset_destroy(NULL);
    CHECK(hs_dataset_num_subjects(NULL) == 0);
    ds = NULL;
    CHECK_FAIL(hs_dataset_open(path_in("no_such_dir"), &ds), HS_ERR_IO, "no_such_dir", "cannot open");
    CHECK_FAIL(hs_dataset_open(path_in("ds/empty"), &ds), HS_ERR_FORMAT, "ds/empty", "no subject");
    CHECK(ds == NULL);
}

static void test_memory_loader(void) {
    const int w = 24, h = 20;
    uint16_t *img = plane_image(w, h, 500);
    write_depth("mem.png", w, h, img);
    size_t n = 0;
    unsigned char *d = read_all("mem.png", &n);
    const char *js = "{\"format\": \"handshape.scan/1\", \"intrinsics\": {\"width\": 24, \"height\": 20, "
                     "\"fx\": 20, \"fy\": 20, \"cx\": 11.5, \"cy\": 9.5}, \"depth_scale\": 0.001, "
                     "\"hand\": \"right\", \"subject\": \"m\"}";
    hs_scan *s = NULL;
    CHECK_OK(hs__scan_load_memory(js, strlen(js), d, n, NULL, 0, NULL, &s));
    CHECK(hs_scan_num_points(s) == (size_t)(w * h));
    hs_scan_destroy(s);
    free(d); free(img);
}

static void test_sample_frame(void) {
    /* the shipped sample (tools/make_example_scan.py), if the tests run from the source tree */
    struct stat sb;
    if (stat("samples/scan_example/frame_0001.json", &sb) != 0) {
        fprintf(stderr, "  (samples/scan_example not found from %s; skipped)\n", ".");
        return;
    }
    hs_scan *s = NULL;
    CHECK_OK(hs_scan_load("samples/scan_example/frame_0001.json", NULL, &s));
    hs_scan_info info;
    CHECK_OK(hs_scan_get_info(s, &info));
    CHECK(info.has_keypoints && hs_scan_num_points(s) > 100);
    hs_scan_destroy(s);
    CHECK_OK(hs_scan_load("samples/scan_example/frame_0002.json", NULL, &s));
    CHECK(hs_scan_num_points(s) > 100);
    hs_scan_destroy(s);
}

static void remove_tree(const char *dir) {
    DIR *d = opendir(dir);
    if (!d) return;
    struct dirent *e;
    char p[1024];
    while ((e = readdir(d)) != NULL) {
        if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, "..")) continue;
        snprintf(p, sizeof p, "%s/%s", dir, e->d_name);
        struct stat sb;
        if (lstat(p, &sb) == 0 && S_ISDIR(sb.st_mode)) remove_tree(p);
        else unlink(p);
    }
    closedir(d);
    rmdir(dir);
}

/* The depth range's bounds on raw values are exact for every scale: a raw
 * value d >= 1 (0 is "no data", never valid) is in [dlo, dhi] iff depth_min
 * <= d * scale <= depth_max, checked over all of them (and the tiny scale
 * that once looped forever returns at once). */
static void test_depth_bounds(void) {
    const double scales[] = {1e-72, 1e-9, 1e-6, 0.0001234, 0.00025, 0.001, 0.0031, 0.01, 0.5, 1.0};
    const double ranges[][2] = {{0.1, 2.0}, {0.5, 0.5}, {0.0, 0.0}, {0.3, 0.2}, {1e-300, 1e300}, {0.001, 0.0031}};
    for (size_t i = 0; i < sizeof scales / sizeof *scales; i++)
        for (size_t r = 0; r < sizeof ranges / sizeof *ranges; r++) {
            unsigned dlo = 0, dhi = 0;
            hs__pp_depth_bounds(scales[i], ranges[r][0], ranges[r][1], &dlo, &dhi);
            int bad = -1;
            for (unsigned d = 1; d <= 65535 && bad < 0; d++) {
                const int in = ranges[r][0] <= d * scales[i] && d * scales[i] <= ranges[r][1];
                if (in != (d >= dlo && d <= dhi)) bad = (int)d;
            }
            CHECKF(bad < 0 && dlo >= 1 && dlo <= 65536, "scale %g, range [%g, %g]: bounds [%u, %u] wrong at d = %d", scales[i],
                   ranges[r][0], ranges[r][1], dlo, dhi, bad);
        }
}

/* PLY outlier removal: a point needs 4 other points within 1 cm. Cluster A
 * (5 points on a 4 mm circle about a centre: each sees the other 4) is kept;
 * cluster B (4 points on a 0.1 mm circle, so in one grid cell: 3 neighbours
 * each) and cluster C (5 points 10.5 mm apart, beyond the radius) are
 * dropped. A search that counts one too few or too many, or visits the
 * point's own cell twice, fails. */
static void test_cloud_outliers(void) {
    double xyz[3 * 14];
    size_t n = 0;
    const double centres[3][3] = {{0.0, 0.0, 0.5}, {0.2, 0.0, 0.5}, {-0.2, 0.0, 0.5}};
    const int counts[3] = {5, 4, 5};
    for (int c = 0; c < 3; c++)
        for (int k = 0; k < counts[c]; k++) {
            const double pi = 3.14159265358979323846;
            /* C: a regular pentagon whose nearest vertices, 2 rad sin(pi / 5) apart, are 10.5 mm apart */
            const double a = 2 * pi * k / counts[c],
                         rad = c == 2 ? 0.0105 / (2 * sin(pi / 5)) : c == 1 ? 0.0001 : 0.004;
            xyz[3 * n] = centres[c][0] + rad * cos(a);
            xyz[3 * n + 1] = centres[c][1] + rad * sin(a);
            xyz[3 * n + 2] = centres[c][2];
            n++;
        }
    hs__cloud in = {n, xyz, NULL}, out;
    hs__pp_params pp;
    CHECK_OK(hs__pp_params_from_options(NULL, &pp));
    CHECK_OK(hs__preprocess_cloud(&in, NULL, NULL, &pp, "outliers.ply", &out));
    CHECKF(out.n == 5, "%zu points kept, expected cluster A's 5", out.n);
    for (size_t i = 0; i < out.n; i++)
        CHECKF(fabs(out.xyz[3 * i]) < 0.005, "kept point %zu at x = %g is not cluster A's", i, out.xyz[3 * i]);
    hs__cloud_free(&out);
}

/* The kept points' mean radial offset (mm) from a sphere of radius R about c. */
static double sphere_offset(const double *xyz, const size_t *sel, size_t n, const double *c, double R) {
    double sum = 0;
    for (size_t i = 0; i < n; i++) {
        const double *x = &xyz[3 * (sel ? sel[i] : i)];
        sum += sqrt(pow(x[0] - c[0], 2) + pow(x[1] - c[1], 2) + pow(x[2] - c[2], 2)) - R;
    }
    return n ? 1e3 * sum / (double)n : 0;
}

/* PLY subsampling chooses by the neighbours' positions: a finger-sized
 * sphere (8 mm) sampled with 1 mm of radial noise, 6000 points down to
 * 400, 16 draws. Chosen by their own positions (hs__pp_subsample on the
 * points as given), one point per voxel cell prefers the points the noise
 * moved outwards, where there is more room: the kept points lie +0.42 mm
 * out on average; chosen by their true positions, -0.02. At the mean of
 * their neighbours within 3 mm, +0.25: a 3 mm ball around a point moved
 * outwards still holds more of the neighbours moved outwards, so the rule
 * takes out only part of the bias. (A probe that chose by the mean height
 * of the neighbours in a slab along each point's normal, 4-5 mm deep, got
 * +0.09 / -0.01 here but no better fits of hands: docs/learning.md.) */
static void test_cloud_subsample_less_biased(void) {
    enum { NPT = 6000, DRAWS = 16 };
    const double R = 0.008, c[3] = {0.0, 0.0, 0.5};
    double *xyz = malloc(sizeof(double) * 3 * NPT), *truth = malloc(sizeof(double) * 3 * NPT);
    double all = 0, kept = 0, own = 0, by_truth = 0;
    for (int draw = 0; draw < DRAWS; draw++) {
        g_rs = 777 + 31 * (uint64_t)draw;
        for (int i = 0; i < NPT; i++) {
            double d[3], l;
            do { /* a uniform direction */
                for (int k = 0; k < 3; k++) d[k] = 2 * urand() - 1;
                l = sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
            } while (l > 1 || l < 1e-3);
            /* radial noise, sd 1 mm (sum of 12 uniforms) */
            double e = -6;
            for (int k = 0; k < 12; k++) e += urand();
            for (int k = 0; k < 3; k++) {
                xyz[3 * i + k] = c[k] + (R + 0.001 * e) * d[k] / l;
                truth[3 * i + k] = c[k] + R * d[k] / l;
            }
        }
        hs__cloud in = {NPT, xyz, NULL}, out;
        hs_scan_options o;
        memset(&o, 0, sizeof o);
        o.size = sizeof o;
        o.max_points = 400;
        hs__pp_params pp;
        CHECK_OK(hs__pp_params_from_options(&o, &pp));
        CHECK_OK(hs__preprocess_cloud(&in, NULL, NULL, &pp, "sphere.ply", &out));
        CHECK(out.n == 400);
        all += sphere_offset(xyz, NULL, NPT, c, R) / DRAWS;
        kept += sphere_offset(out.xyz, NULL, out.n, c, R) / DRAWS;
        hs__cloud_free(&out);
        /* the same cloud chosen by its own positions, and by the true ones */
        size_t sel[400], ns = 0;
        CHECK_OK(hs__pp_subsample(xyz, NPT, 400, sel, &ns));
        CHECK(ns == 400);
        own += sphere_offset(xyz, sel, ns, c, R) / DRAWS;
        CHECK_OK(hs__pp_subsample(truth, NPT, 400, sel, &ns));
        by_truth += sphere_offset(xyz, sel, ns, c, R) / DRAWS;
    }
    printf("  sphere, %d draws: radial offset of all points %+.3f mm; of the 400 kept %+.3f mm, chosen by their "
           "own positions %+.3f, by their true ones %+.3f\n", DRAWS, all, kept, own, by_truth);
    CHECKF(fabs(all) < 0.05, "the sample itself is %+.3f mm off the sphere", all);
    CHECKF(kept - by_truth < 0.8 * (own - by_truth),
           "kept points %+.3f mm off the sphere, by their own positions %+.3f, by their true ones %+.3f: the "
           "neighbours' positions take out less than a fifth of the bias", kept, own, by_truth);
    free(xyz);
    free(truth);
}

/* The widest cloud the options allow: depth_max at its limit (100 m), two
 * patches at the lateral limit (|x| <= 10 depth_max), 2 km apart. The
 * neighbour rule's sort keys then hold ~670000 cells per axis of their
 * 2^20, and its sweep must still find each patch's neighbours: both
 * patches keep points, and the status is clear. */
static void test_cloud_widest(void) {
    enum { NPT = 600 };
    double *xyz = malloc(sizeof(double) * 3 * NPT);
    g_rs = 4242;
    for (int i = 0; i < NPT; i++) {
        xyz[3 * i] = (i < NPT / 2 ? -999.9 : 999.9) + 0.02 * urand();
        xyz[3 * i + 1] = 0.02 * urand();
        xyz[3 * i + 2] = 50.0 + 0.001 * urand();
    }
    hs__cloud in = {NPT, xyz, NULL}, out;
    hs_scan_options o;
    memset(&o, 0, sizeof o);
    o.size = sizeof o;
    o.max_points = 100;
    o.depth_max = 100;
    hs__pp_params pp;
    CHECK_OK(hs__pp_params_from_options(&o, &pp));
    CHECK_OK(hs__preprocess_cloud(&in, NULL, NULL, &pp, "wide.ply", &out));
    int left = 0, right = 0;
    for (size_t i = 0; i < out.n; i++) {
        left += out.xyz[3 * i] < 0;
        right += out.xyz[3 * i] > 0;
    }
    CHECKF(out.n == 100 && left > 0 && right > 0, "%zu points (%d left, %d right)", out.n, left, right);
    hs__cloud_free(&out);
    free(xyz);
}

int main(void) {
    snprintf(g_dir, sizeof g_dir, "/tmp/hs_test_scan_XXXXXX");
    if (!mkdtemp(g_dir)) { perror("mkdtemp"); return 2; }
    RUN(test_depth_bounds);
    RUN(test_plane_backprojection_exact);
    RUN(test_sphere_points_and_normals);
    RUN(test_mask_honoured);
    RUN(test_left_mirroring);
    RUN(test_keypoint_segmentation);
    RUN(test_pose_only_segmentation);
    RUN(test_flying_pixels);
    RUN(test_normal_eigvec);
    RUN(test_subsample_count_determinism);
    RUN(test_subsample_matches_reference);
    RUN(test_preprocess_matches_reference);
    RUN(test_synth_frame_matches_reference);
    RUN(test_threaded_decode);
    RUN(test_cloud_outliers);
    RUN(test_cloud_subsample_less_biased);
    RUN(test_cloud_widest);
    RUN(test_ply_ascii_round_trip);
    RUN(test_ply_binary_round_trip);
    RUN(test_ply_malformed);
    RUN(test_ply_truncated_prefixes);
    RUN(test_png_malformed);
    RUN(test_png_truncated_prefixes);
    RUN(test_json_malformed);
    RUN(test_json_keypoints);
    RUN(test_pose_and_ground_truth);
    RUN(test_load_arguments);
    RUN(test_dataset);
    RUN(test_memory_loader);
    RUN(test_sample_frame);
    remove_tree(g_dir);
    return test_summary();
}
