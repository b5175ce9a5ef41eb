/*
 * bench_scan.c — load + preprocess of 640x480 depth frames. Two frames:
 *
 *  "blob": a hand-sized blob of spheres at 0.5 m in front of a wall, with
 *          axial noise and 2% holes (written here, libpng defaults);
 *  "synth": frames of the project's synthetic generator (hs_synth_dataset:
 *          1 subject x 3 frames, default noise, written to a temp folder),
 *          the realistic case;
 *  "cloud": the generator's complete-visibility PLY frames (bench_cloud).
 *
 * For each: (a) PNG decode alone, (b) preprocessing alone, (c) the whole
 * hs_scan_load from files (JSON + PNG). Target: (c) <= 5 ms per frame. Then
 * the decode time of the synthetic depth image re-encoded with other zlib
 * levels / PNG filters (what a writer could choose). Each output is
 * summarized by a checksum of its points and normals (determinism check).
 *
 *   build/bench_scan [--quick] [--reps N] [--only blob|synth|cloud]
 *   build/bench_scan --population S F [--reps N]
 *
 * --population: the distribution of the load time over S x F fresh
 * synthetic frames (bench_population below) instead of the frames above.
 */
#include "bench_util.h"
#include "preprocess.h"
#include "scan.h"

#include <math.h>
#include <png.h>
#include <sys/stat.h>

#define W 640
#define H 480

static int g_reps = 31;

/* PNG writer for the blob frame and for the re-encoding study. level < 0:
 * libpng default; filters 0: libpng default. */
static size_t write_png16(const char *path, const uint16_t *img, int w, int h, int level, int filters) {
    FILE *f = fopen(path, "wb");
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, NULL, NULL, NULL);
    png_infop info = png_create_info_struct(png);
    if (!f || !png || !info || setjmp(png_jmpbuf(png))) { fprintf(stderr, "png\n"); exit(1); }
    png_init_io(png, f);
    if (level >= 0) png_set_compression_level(png, level);
    if (filters) png_set_filter(png, PNG_FILTER_TYPE_BASE, filters);
    png_set_IHDR(png, info, (png_uint_32)w, (png_uint_32)h, 16, PNG_COLOR_TYPE_GRAY, PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_write_info(png, info);
    png_set_swap(png);
    for (int y = 0; y < h; y++) png_write_row(png, (png_const_bytep)(img + (size_t)y * w));
    png_write_end(png, NULL);
    png_destroy_write_struct(&png, &info);
    long sz = ftell(f);
    fclose(f);
    return (size_t)sz;
}

static uint64_t fnv(uint64_t hsh, const void *p, size_t n) {
    const unsigned char *b = p;
    for (size_t i = 0; i < n; i++) { hsh ^= b[i]; hsh *= 1099511628211ull; }
    return hsh;
}

static double median_decode(const unsigned char *bytes, size_t size, int w, int h) {
    double *t = malloc(sizeof(double) * g_reps);
    for (int r = 0; r < g_reps; r++) {
        uint16_t *out = NULL;
        int ow, oh;
        double t0 = bench_now();
        if (hs__png_decode_depth(bytes, size, "f.png", w, h, &out, &ow, &oh) != HS_OK) {
            fprintf(stderr, "%s\n", hs_last_error());
            exit(1);
        }
        t[r] = bench_now() - t0;
        free(out);
    }
    double m = bench_median(t, g_reps);
    free(t);
    return m;
}

/* The median of g_reps hs_scan_load of json_path (hs__scan_threaded as
 * set); info receives the frame's; checksum (if not NULL) the FNV hash of
 * the first load's points and normals. */
static double load_median(const char *json_path, hs_scan_info *info, uint64_t *checksum) {
    double *t = malloc(sizeof(double) * g_reps);
    for (int r = 0; r < g_reps; r++) {
        hs_scan *sc = NULL;
        double t0 = bench_now();
        if (hs_scan_load(json_path, NULL, &sc) != HS_OK) { fprintf(stderr, "%s\n", hs_last_error()); exit(1); }
        t[r] = bench_now() - t0;
        hs_scan_get_info(sc, info);
        if (r == 0 && checksum) {
            size_t n = hs_scan_num_points(sc);
            double *xyz = malloc(sizeof(double) * 3 * (n ? n : 1)), *nrm = malloc(sizeof(double) * 3 * (n ? n : 1));
            if (hs_scan_get_points(sc, xyz, 3 * n, nrm, 3 * n) != HS_OK) { fprintf(stderr, "%s\n", hs_last_error()); exit(1); }
            *checksum = fnv(fnv(1469598103934665603ull, xyz, n * 3 * sizeof(double)), nrm, n * 3 * sizeof(double));
            free(xyz);
            free(nrm);
        }
        hs_scan_destroy(sc);
    }
    double m = bench_median(t, g_reps);
    free(t);
    return m;
}

/* (a), (b), (c) for one frame: json_path + its PNG; fr describes the decoded
 * frame (for (b)). */
static void bench_frame(const char *label, const char *json_path, const char *png_path, hs__depth_frame *fr) {
    unsigned char *png_bytes = NULL;
    size_t png_size = 0;
    if (hs__read_file(png_path, 1 << 28, &png_bytes, &png_size) != HS_OK) exit(1);
    char what[128];
    printf("  [%s] %dx%d frame, PNG %zu bytes, max_points 1000\n", label, fr->w, fr->h, png_size);
    double *t = malloc(sizeof(double) * g_reps);
    snprintf(what, sizeof what, "[%s] PNG decode (16-bit)", label);
    bench_report(what, median_decode(png_bytes, png_size, fr->w, fr->h), 1, "frames", 0, "-");
    hs__pp_params pp;
    hs__pp_params_from_options(NULL, &pp);
    size_t npts = 0;
    uint64_t hp = 1469598103934665603ull;
    for (int r = 0; r < g_reps; r++) {
        hs__cloud c;
        size_t raw;
        double t0 = bench_now();
        if (hs__preprocess_depth(fr, &pp, "f.png", &c, &raw) != HS_OK) { fprintf(stderr, "%s\n", hs_last_error()); exit(1); }
        t[r] = bench_now() - t0;
        npts = c.n;
        uint64_t hh = fnv(fnv(1469598103934665603ull, c.xyz, c.n * 3 * sizeof(double)), c.nrm,
                          c.n * 3 * sizeof(double));
        if (r == 0) hp = hh;
        else if (hh != hp) { fprintf(stderr, "[%s] preprocess is not deterministic\n", label); exit(1); }
        hs__cloud_free(&c);
    }
    snprintf(what, sizeof what, "[%s] preprocess (segment, clean, subsample, normals)", label);
    bench_report(what, bench_median(t, g_reps), 1, "frames", 0, "-");
    hs_scan_info info;
    memset(&info, 0, sizeof info);
    /* as shipped (a worker decodes the rows when the hand's box ends early
     * enough), on one thread, and always with the worker */
    const int modes[3] = {1, 0, 2};
    const char *mode_name[3] = {"JSON + PNG + preprocess, as shipped", "one thread", "rows always decoded on a worker"};
    for (int mi = 0; mi < 3; mi++) {
        hs__scan_threaded = modes[mi];
        const double tm = load_median(json_path, &info, NULL);
        snprintf(what, sizeof what, "[%s] hs_scan_load (%s)", label, mode_name[mi]);
        bench_report(what, tm, 1, "frames", mi == 0 ? 5e-3 : 0, mi == 0 ? "<= 5 ms" : "-");
    }
    hs__scan_threaded = 1;
    printf("  [%s] points out: %zu of %zu valid pixels, checksum %016llx\n", label, npts, info.num_raw_points,
           (unsigned long long)hp);
    free(t);
    free(png_bytes);
}

static void bench_blob(void) {
    const double fx = 475.07, fy = 475.07, cx = 315.94, cy = 245.29; /* SR300-like */
    uint16_t *img = malloc(sizeof(uint16_t) * W * H);
    unsigned long long s = 777;
    /* a "hand": palm sphere + 5 finger spheres chains, at ~0.5 m; wall at 1.2 m */
    double balls[16][4] = {{0, 0.02, 0.52, 0.045}};
    int nb = 1;
    for (int f = 0; f < 5; f++)
        for (int k = 0; k < 3; k++) {
            double ang = -0.6 + 0.3 * f;
            balls[nb][0] = sin(ang) * (0.06 + 0.025 * k);
            balls[nb][1] = -cos(ang) * (0.06 + 0.025 * k) + 0.02;
            balls[nb][2] = 0.5;
            balls[nb][3] = 0.011;
            nb++;
        }
    for (int v = 0; v < H; v++)
        for (int u = 0; u < W; u++) {
            double dx = (u - cx) / fx, dy = (v - cy) / fy, best = 1.2;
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
            double z = best + 0.0015 * (bench_rand(&s) + bench_rand(&s) - 1);
            img[v * W + u] = bench_rand(&s) < 0.02 ? 0 : (uint16_t)lround(z * 1000);
        }
    char dir[] = "/tmp/hs_bench_scan_XXXXXX";
    if (!mkdtemp(dir)) exit(1);
    char png_path[256], json_path[256];
    snprintf(png_path, sizeof png_path, "%s/f.png", dir);
    snprintf(json_path, sizeof json_path, "%s/f.json", dir);
    write_png16(png_path, img, W, H, -1, 0);
    FILE *jf = fopen(json_path, "w");
    fprintf(jf, "{\"format\": \"handshape.scan/1\", \"intrinsics\": {\"width\": %d, \"height\": %d, \"fx\": %g, "
                "\"fy\": %g, \"cx\": %g, \"cy\": %g}, \"depth_scale\": 0.001, \"hand\": \"right\", "
                "\"subject\": \"bench\", \"init\": {\"keypoints\": {\"wrist\": [0, 0.08, 0.5], "
                "\"thumb-tip\": [-0.07, -0.02, 0.5], \"index-finger-tip\": [-0.03, -0.09, 0.5], "
                "\"middle-finger-tip\": [0, -0.1, 0.5], \"ring-finger-tip\": [0.03, -0.09, 0.5], "
                "\"pinky-finger-tip\": [0.06, -0.06, 0.5]}}}",
            W, H, fx, fy, cx, cy);
    fclose(jf);
    double kp[75] = {0};
    int32_t present[25] = {0};
    double kpv[6][3] = {{0, 0.08, 0.5}, {-0.07, -0.02, 0.5}, {-0.03, -0.09, 0.5}, {0, -0.1, 0.5}, {0.03, -0.09, 0.5},
                        {0.06, -0.06, 0.5}};
    int kj[6] = {0, 4, 9, 14, 19, 24};
    for (int i = 0; i < 6; i++) { memcpy(&kp[3 * kj[i]], kpv[i], sizeof kpv[i]); present[kj[i]] = 1; }
    hs__depth_frame fr = {W, H, img, NULL, fx, fy, cx, cy, 0.001, kp, present, NULL, NULL};
    bench_frame("blob", json_path, png_path, &fr);
    remove(png_path);
    remove(json_path);
    rmdir(dir);
    free(img);
}

/* Re-encode img and time its decode. */
static void reencode(const char *dir, const uint16_t *img, int w, int h, const char *what, int level,
                     int filters) {
    char path[512];
    snprintf(path, sizeof path, "%s/re.png", dir);
    size_t sz = write_png16(path, img, w, h, level, filters);
    unsigned char *bytes = NULL;
    size_t n = 0;
    if (hs__read_file(path, 1 << 28, &bytes, &n) != HS_OK) exit(1);
    char label[160];
    snprintf(label, sizeof label, "[synth] decode, %s (%zu B)", what, sz);
    bench_report(label, median_decode(bytes, n, w, h), 1, "frames", 0, "-");
    free(bytes);
    remove(path);
}

static void rm_tree(const char *dir) {
    char cmd[600];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
    if (system(cmd) != 0) fprintf(stderr, "could not remove %s\n", dir);
}

/* A synthetic dataset of S subjects x F frames (the first subject index
 * first) in a new temp folder: *dir gets the folder to remove, folder the
 * dataset inside it. */
static void synth_into(char *dir, char *folder, size_t folder_size, int S, int F, int first, int full) {
    if (!mkdtemp(dir)) exit(1);
    snprintf(folder, folder_size, "%s/ds", dir);
    hs_synth_options so;
    memset(&so, 0, sizeof so);
    so.size = sizeof so;
    so.subjects = S;
    so.frames_per_subject = F;
    so.first_subject = first;
    so.full_visibility = full;
    if (hs_synth_dataset(folder, &so, NULL, NULL) != HS_OK) { fprintf(stderr, "%s\n", hs_last_error()); exit(1); }
}

static void bench_synth(void) {
    char dir[] = "/tmp/hs_bench_synth_XXXXXX", folder[300];
    double t0 = bench_now();
    synth_into(dir, folder, sizeof folder, 1, 3, 0, 0);
    printf("  [synth] generated 1 subject x 3 frames in %.0f ms (%s)\n", 1e3 * (bench_now() - t0), folder);
    uint16_t *first = NULL;
    int fw = 0, fh = 0;
    for (int fi = 0; fi < 3; fi++) {
        char json_path[400], png_path[400];
        snprintf(json_path, sizeof json_path, "%s/subject_000/frame_%02d.json", folder, fi);
        snprintf(png_path, sizeof png_path, "%s/subject_000/frame_%02d.png", folder, fi);
        unsigned char *js = NULL, *pb = NULL;
        size_t jn = 0, pn = 0;
        if (hs__read_file(json_path, 1 << 26, &js, &jn) != HS_OK || hs__read_file(png_path, 1 << 28, &pb, &pn) != HS_OK) {
            fprintf(stderr, "%s\n", hs_last_error());
            exit(1);
        }
        hs__scan_meta meta;
        memset(&meta, 0, sizeof meta);
        if (hs__scan_parse_json_memory((const char *)js, jn, "frame.json", &meta) != HS_OK) {
            fprintf(stderr, "%s\n", hs_last_error());
            exit(1);
        }
        uint16_t *img = NULL;
        int w, h;
        if (hs__png_decode_depth(pb, pn, "frame.png", meta.width, meta.height, &img, &w, &h) != HS_OK) exit(1);
        hs__depth_frame fr = {w, h, img, NULL, meta.fx, meta.fy, meta.cx, meta.cy, meta.depth_scale,
                              meta.has_keypoints ? meta.keypoints : NULL, meta.kp_present, NULL, NULL};
        if (meta.is_left) fprintf(stderr, "  (frame %d is a left hand: (b) sees it unmirrored)\n", fi);
        char label[32];
        snprintf(label, sizeof label, "synth %d", fi);
        bench_frame(label, json_path, png_path, &fr);
        hs__scan_meta_free(&meta);
        free(js);
        free(pb);
        if (fi == 0) { first = img; fw = w; fh = h; }
        else free(img);
    }
    /* what the writer's choices cost at decode time (frame 0) */
    reencode(dir, first, fw, fh, "zlib 3, filter Up only (as written)", 3, PNG_FILTER_UP);
    reencode(dir, first, fw, fh, "zlib 3, default (adaptive) filters", 3, 0);
    reencode(dir, first, fw, fh, "zlib 1, default filters", 1, 0);
    reencode(dir, first, fw, fh, "zlib 1, filter Up only", 1, PNG_FILTER_UP);
    reencode(dir, first, fw, fh, "zlib 1, filter Sub only", 1, PNG_FILTER_SUB);
    reencode(dir, first, fw, fh, "zlib 1, no filter", 1, PNG_FILTER_NONE);
    reencode(dir, first, fw, fh, "zlib 6, default filters", 6, 0);
    reencode(dir, first, fw, fh, "zlib 0 (stored), no filter", 0, PNG_FILTER_NONE);
    free(first);
    rm_tree(dir);
}

/* "cloud": the synthetic generator's complete-visibility frames (PLY, 20000
 * points with normals, default noise): hs_scan_load as shipped, and the
 * points out (checksum). No target: the 5 ms is the depth frames'. */
static void bench_cloud(void) {
    char dir[] = "/tmp/hs_bench_cloud_XXXXXX", folder[300];
    synth_into(dir, folder, sizeof folder, 1, 3, 0, 1);
    for (int fi = 0; fi < 3; fi++) {
        char json_path[400], what[128];
        snprintf(json_path, sizeof json_path, "%s/subject_000/frame_%02d.json", folder, fi);
        hs_scan_info info;
        memset(&info, 0, sizeof info);
        uint64_t hp = 0;
        const double tm = load_median(json_path, &info, &hp);
        snprintf(what, sizeof what, "[cloud %d] hs_scan_load (JSON + PLY + preprocess)", fi);
        bench_report(what, tm, 1, "frames", 0, "-");
        printf("  [cloud %d] points out: %zu of %zu points, checksum %016llx\n", fi, info.num_points, info.num_raw_points,
               (unsigned long long)hp);
    }
    rm_tree(dir);
}

static int cmp_double(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

/* --population S F: S subjects x F frames (fresh subjects, index 7000 on),
 * each frame loaded g_reps times as shipped and on one thread, frame by
 * frame in turn (so both see the same minute); the distribution over the
 * frames of the per-frame medians. One frame's figure says little: the
 * hand's size and where its box ends move the load by a third. */
static void bench_population(int S, int F) {
    char dir[] = "/tmp/hs_bench_pop_XXXXXX", folder[300];
    synth_into(dir, folder, sizeof folder, S, F, 7000, 0);
    const int n = S * F;
    double *med[2] = {malloc(sizeof(double) * n), malloc(sizeof(double) * n)};
    double *t = malloc(sizeof(double) * g_reps);
    for (int k = 0; k < n; k++) {
        char json_path[400];
        snprintf(json_path, sizeof json_path, "%s/subject_%03d/frame_%02d.json", folder, 7000 + k / F, k % F);
        for (int mi = 0; mi < 2; mi++) {
            hs__scan_threaded = mi == 0 ? 1 : 0;
            for (int r = 0; r < g_reps; r++) {
                hs_scan *sc = NULL;
                double t0 = bench_now();
                if (hs_scan_load(json_path, NULL, &sc) != HS_OK) { fprintf(stderr, "%s\n", hs_last_error()); exit(1); }
                t[r] = bench_now() - t0;
                hs_scan_destroy(sc);
            }
            med[mi][k] = bench_median(t, g_reps);
        }
    }
    hs__scan_threaded = 1;
    for (int mi = 0; mi < 2; mi++) {
        int within = 0;
        for (int k = 0; k < n; k++) within += med[mi][k] <= 5e-3;
        qsort(med[mi], (size_t)n, sizeof(double), cmp_double);
        printf("  [population %d frames] hs_scan_load %-11s per-frame medians: median %.2f ms, p90 %.2f ms, worst %.2f ms; "
               "%d of %d frames <= 5 ms %s\n",
               n, mi == 0 ? "as shipped," : "one thread,", 1e3 * med[mi][n / 2], 1e3 * med[mi][(9 * n) / 10 < n ? (9 * n) / 10 : n - 1],
               1e3 * med[mi][n - 1], within, n, mi == 0 ? (1e3 * med[mi][n / 2] <= 5 ? "(target: median <= 5 ms MET)" : "(target: median <= 5 ms MISSED)") : "");
    }
    free(med[0]); free(med[1]); free(t);
    rm_tree(dir);
}

int main(int argc, char **argv) {
    const char *only = NULL;
    int pop_s = 0, pop_f = 0;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--quick")) g_reps = 5;
        else if (!strcmp(argv[i], "--reps") && i + 1 < argc) g_reps = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--only") && i + 1 < argc) only = argv[++i];
        else if (!strcmp(argv[i], "--population") && i + 2 < argc) {
            pop_s = atoi(argv[++i]);
            pop_f = atoi(argv[++i]);
        }
    }
    if (g_reps < 1) g_reps = 1;
    bench_print_machine("bench_scan");
    if (pop_s > 0 && pop_f > 0) {
        bench_population(pop_s, pop_f);
        return 0;
    }
    if (!only || !strcmp(only, "blob")) bench_blob();
    if (!only || !strcmp(only, "synth")) bench_synth();
    if (!only || !strcmp(only, "cloud")) bench_cloud();
    return 0;
}
