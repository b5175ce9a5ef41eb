/*
 * test_scan.c — depth frames in: exact back-projection of synthetic planes
 * and spheres, mask, left-hand mirroring, keypoint segmentation, flying
 * pixels, PLY ascii/binary round trips, subsampling count and determinism,
 * normals, datasets, and every malformed input we know of (each must fail
 * with the right status and a message naming the file and the field), plus
 * every truncated prefix of a valid PNG and binary PLY.
 */
#define _POSIX_C_SOURCE 200809L
#include "preprocess.h"
#include "scan.h"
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
    const char *gt = hs__scan_ground_truth_json(s);
    CHECK(gt && strstr(gt, "\"wrist\":[1,2,3]") && strstr(gt, "\"note\":\"x\""));
    hs_scan_destroy(s);
    write_sidecar("noposed.json", w, h, 20, 20, 9.5, 7.5, "right", ", \"depth\": \"posed.png\"");
    CHECK_OK(hs_scan_load(path_in("noposed.json"), NULL, &s));
    CHECK_ERR(hs_scan_get_init_pose(s, th, 7), HS_ERR_OUT_OF_RANGE);
    CHECK(hs__scan_ground_truth_json(s) == NULL);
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

int main(void) {
    snprintf(g_dir, sizeof g_dir, "/tmp/hs_test_scan_XXXXXX");
    if (!mkdtemp(g_dir)) { perror("mkdtemp"); return 2; }
    RUN(test_plane_backprojection_exact);
    RUN(test_sphere_points_and_normals);
    RUN(test_mask_honoured);
    RUN(test_left_mirroring);
    RUN(test_keypoint_segmentation);
    RUN(test_flying_pixels);
    RUN(test_subsample_count_determinism);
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
