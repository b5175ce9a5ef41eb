/*
 * test_synth.c — the synthetic population: bad options, determinism, round
 * trips through hs_scan_load measured against the written true surface
 * (clean, noisy, complete visibility), the population's non-linearity and
 * hand lengths, exact and noisy keypoints, left hands, cancellation.
 */
#define _POSIX_C_SOURCE 200809L
#include "linalg.h"
#include "mesh_check.h"
#include "model.h"
#include "pose.h"
#include "synth.h"
#include "test_util.h"

#include <dirent.h>
#include <jansson.h>
#include <sys/stat.h>
#include <unistd.h>

static char g_root[256];

static const char *tmpdir(const char *name) {
    static char buf[16][512];
    static int k = 0;
    char *b = buf[k++ % 16];
    snprintf(b, 512, "%s/%s", g_root, name);
    return b;
}

/* ---- the true surface: binary PLY reader and point-to-mesh distance -------------- */

typedef struct mesh { int nv, nf; double *v; int32_t *f; } mesh;

static int read_ply(const char *path, mesh *m) {
    size_t n;
    unsigned char *b = tu_read_file(path, &n);
    if (!b) return 0;
    char *end = strstr((char *)b, "end_header\n");
    int ok = 0;
    if (end && sscanf(strstr((char *)b, "element vertex"), "element vertex %d", &m->nv) == 1 &&
        sscanf(strstr((char *)b, "element face"), "element face %d", &m->nf) == 1) {
        unsigned char *p = (unsigned char *)end + 11;
        m->v = malloc(sizeof(double) * 3 * m->nv);
        m->f = malloc(sizeof(int32_t) * 3 * m->nf);
        for (int i = 0; i < 3 * m->nv; i++) { float x; memcpy(&x, p, 4); p += 4; m->v[i] = x; }
        for (int i = 0; i < m->nf; i++) { p++; memcpy(&m->f[3 * i], p, 12); p += 12; }
        ok = (size_t)(p - b) == n;
    }
    free(b);
    return ok;
}

static void mesh_free(mesh *m) { free(m->v); free(m->f); }


#define CELL 0.004
#define MAXR 6
typedef struct grid { double lo[3]; int n[3]; int *start, *items; } grid;

static void grid_build(const mesh *m, grid *g) {
    double hi[3] = {-1e9, -1e9, -1e9};
    g->lo[0] = g->lo[1] = g->lo[2] = 1e9;
    for (int i = 0; i < m->nv; i++)
        for (int k = 0; k < 3; k++) { g->lo[k] = fmin(g->lo[k], m->v[3 * i + k]); hi[k] = fmax(hi[k], m->v[3 * i + k]); }
    for (int k = 0; k < 3; k++) g->n[k] = (int)((hi[k] - g->lo[k]) / CELL) + 1;
    size_t nc = (size_t)g->n[0] * g->n[1] * g->n[2];
    int *cnt = calloc(nc + 1, sizeof(int));
    for (int pass = 0; pass < 2; pass++) {
        for (int t = 0; t < m->nf; t++) {
            int a[3], b[3];
            for (int k = 0; k < 3; k++) {
                double mn = 1e9, mx = -1e9;
                for (int c = 0; c < 3; c++) { double x = m->v[3 * m->f[3 * t + c] + k]; mn = fmin(mn, x); mx = fmax(mx, x); }
                a[k] = (int)((mn - g->lo[k]) / CELL); b[k] = (int)((mx - g->lo[k]) / CELL);
            }
            for (int x = a[0]; x <= b[0]; x++)
                for (int y = a[1]; y <= b[1]; y++)
                    for (int z = a[2]; z <= b[2]; z++) {
                        size_t c = ((size_t)z * g->n[1] + y) * g->n[0] + x;
                        if (pass == 0) cnt[c + 1]++;
                        else g->items[g->start[c] + cnt[c]++] = t;
                    }
        }
        if (pass == 0) {
            g->start = malloc(sizeof(int) * (nc + 1));
            g->start[0] = 0;
            for (size_t c = 0; c < nc; c++) g->start[c + 1] = g->start[c] + cnt[c + 1];
            g->items = malloc(sizeof(int) * (size_t)(g->start[nc] + 1));
            memset(cnt, 0, sizeof(int) * (nc + 1));
        }
    }
    free(cnt);
}

/* distance to the mesh, capped at MAXR cells */
static double grid_dist(const mesh *m, const grid *g, const double *p) {
    int c0[3];
    for (int k = 0; k < 3; k++) c0[k] = (int)floor((p[k] - g->lo[k]) / CELL);
    double best = 1e18;
    for (int r = 0; r <= MAXR; r++) {
        for (int x = c0[0] - r; x <= c0[0] + r; x++)
            for (int y = c0[1] - r; y <= c0[1] + r; y++)
                for (int z = c0[2] - r; z <= c0[2] + r; z++) {
                    if (abs(x - c0[0]) != r && abs(y - c0[1]) != r && abs(z - c0[2]) != r) continue;
                    if (x < 0 || y < 0 || z < 0 || x >= g->n[0] || y >= g->n[1] || z >= g->n[2]) continue;
                    size_t c = ((size_t)z * g->n[1] + y) * g->n[0] + x;
                    for (int i = g->start[c]; i < g->start[c + 1]; i++) {
                        int t = g->items[i];
                        double d2 = hs__point_triangle_dist2(p, m->v + 3 * m->f[3 * t], m->v + 3 * m->f[3 * t + 1], m->v + 3 * m->f[3 * t + 2]);
                        if (d2 < best) best = d2;
                    }
                }
        if (best < 1e17 && sqrt(best) <= r * CELL) break;
    }
    return best < 1e17 ? fmin(sqrt(best), MAXR * CELL) : MAXR * CELL;
}

static void grid_free(grid *g) { free(g->start); free(g->items); }

static int cmp_d(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

typedef struct stats { double mean, p95, expect; size_t n; } stats;

/* distances of every frame's loaded points to its true surface; expect =
 * mean over points of E|N(0, sigma_z(z, 0))| */
static stats round_trip(const char *folder, const hs_scan_options *so) {
    stats s = {0, 0, 0, 0};
    hs_dataset *ds = NULL;
    CHECK_OK(hs_dataset_open(folder, &ds));
    if (!ds) return s;
    size_t cap = 0, n = 0;
    double *all = NULL, esum = 0;
    for (int si = 0; si < hs_dataset_num_subjects(ds); si++)
        for (int fi = 0; fi < hs_dataset_num_frames(ds, si); fi++) {
            const char *path = hs_dataset_frame_path(ds, si, fi);
            hs_scan *sc = NULL;
            CHECK_OK(hs_scan_load(path, so, &sc));
            if (!sc) continue;
            char ply[600];
            snprintf(ply, sizeof ply, "%.*s_true.ply", (int)(strlen(path) - 5), path);
            mesh m = {0};
            CHECKF(read_ply(ply, &m), "%s", ply);
            grid g = {{0, 0, 0}, {0, 0, 0}, NULL, NULL};
            grid_build(&m, &g);
            size_t np = hs_scan_num_points(sc);
            double *pts = malloc(sizeof(double) * 3 * np);
            CHECK_OK(hs_scan_get_points(sc, pts, 3 * np, NULL, 0));
            hs_scan_info info;
            CHECK_OK(hs_scan_get_info(sc, &info));
            if (n + np > cap) { cap = 2 * (n + np); all = realloc(all, sizeof(double) * cap); }
            for (size_t i = 0; i < np; i++) {
                double p[3] = {pts[3 * i], pts[3 * i + 1], pts[3 * i + 2]};
                if (info.is_left) p[0] = -p[0]; /* back to the camera frame of the PLY */
                all[n++] = grid_dist(&m, &g, p);
                esum += 0.7978845608 * hs__synth_sigma_z(p[2], 0);
            }
            free(pts);
            grid_free(&g);
            mesh_free(&m);
            hs_scan_destroy(sc);
        }
    hs_dataset_destroy(ds);
    if (n) {
        double sum = 0;
        for (size_t i = 0; i < n; i++) sum += all[i];
        qsort(all, n, sizeof *all, cmp_d);
        s.mean = sum / n;
        s.p95 = all[(size_t)(0.95 * (n - 1))];
        s.expect = esum / n;
        s.n = n;
    }
    free(all);
    return s;
}

/* ---- tests ---------------------------------------------------------------------- */

static void test_bad_options(void) {
    hs_synth_options o = tu_synth_options(-1, 1);
    CHECK_ERR(hs_synth_dataset(tmpdir("bad"), &o, NULL, NULL), HS_ERR_OUT_OF_RANGE);
    o = tu_synth_options(10001, 1);
    CHECK_ERR(hs_synth_dataset(tmpdir("bad"), &o, NULL, NULL), HS_ERR_OUT_OF_RANGE);
    o = tu_synth_options(1, 1001);
    CHECK_ERR(hs_synth_dataset(tmpdir("bad"), &o, NULL, NULL), HS_ERR_OUT_OF_RANGE);
    o = tu_synth_options(1, 1); o.width = -1;
    CHECK_ERR(hs_synth_dataset(tmpdir("bad"), &o, NULL, NULL), HS_ERR_OUT_OF_RANGE);
    o = tu_synth_options(1, 1); o.height = 9000;
    CHECK_ERR(hs_synth_dataset(tmpdir("bad"), &o, NULL, NULL), HS_ERR_OUT_OF_RANGE);
    o = tu_synth_options(1, 1); o.fx = -475;
    CHECK_ERR(hs_synth_dataset(tmpdir("bad"), &o, NULL, NULL), HS_ERR_OUT_OF_RANGE);
    CHECK(strstr(hs_last_error(), "fx") != NULL);
    o = tu_synth_options(1, 1); o.fy = NAN;
    CHECK_ERR(hs_synth_dataset(tmpdir("bad"), &o, NULL, NULL), HS_ERR_OUT_OF_RANGE);
    o = tu_synth_options(1, 1); o.depth_noise = -1;
    CHECK_ERR(hs_synth_dataset(tmpdir("bad"), &o, NULL, NULL), HS_ERR_OUT_OF_RANGE);
    o = tu_synth_options(1, 1); o.left_fraction_percent = 101;
    CHECK_ERR(hs_synth_dataset(tmpdir("bad"), &o, NULL, NULL), HS_ERR_OUT_OF_RANGE);
    o = tu_synth_options(1, 1); o.keypoint_outlier_percent = 101;
    CHECK_ERR(hs_synth_dataset(tmpdir("bad"), &o, NULL, NULL), HS_ERR_OUT_OF_RANGE);
    CHECK(strstr(hs_last_error(), "keypoint_outlier_percent") != NULL);
    o = tu_synth_options(1, 1); o.keypoint_outlier_percent = -1;
    CHECK_ERR(hs_synth_dataset(tmpdir("bad"), &o, NULL, NULL), HS_ERR_OUT_OF_RANGE);
    o = tu_synth_options(1, 1); o.size = 4;
    CHECK_ERR(hs_synth_dataset(tmpdir("bad"), &o, NULL, NULL), HS_ERR_INVALID_ARGUMENT);
    o = tu_synth_options(1, 1);
    CHECK_ERR(hs_synth_dataset(NULL, &o, NULL, NULL), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_synth_dataset("", &o, NULL, NULL), HS_ERR_INVALID_ARGUMENT);
    /* unwritable: the parent is a regular file */
    const char *file = tmpdir("a_file");
    FILE *f = fopen(file, "w");
    fclose(f);
    char sub[600];
    snprintf(sub, sizeof sub, "%s/ds", file);
    CHECK_ERR(hs_synth_dataset(sub, &o, NULL, NULL), HS_ERR_IO);
    CHECK(strstr(hs_last_error(), "a_file") != NULL);
    CHECK_ERR(hs_synth_dataset("/nonexistent_hs_dir/ds", &o, NULL, NULL), HS_ERR_IO);
}

static int same_file(const char *a, const char *b) {
    size_t na = 0, nb = 0;
    unsigned char *x = tu_read_file(a, &na), *y = tu_read_file(b, &nb);
    int same = x && y && na == nb && memcmp(x, y, na) == 0;
    free(x); free(y);
    return same;
}

static void test_determinism(void) {
    hs_synth_options o = tu_synth_options(2, 2);
    o.left_fraction_percent = 50;
    CHECK_OK(hs_synth_dataset(tmpdir("det1"), &o, NULL, NULL));
    CHECK_OK(hs_synth_dataset(tmpdir("det2"), &o, NULL, NULL));
    o.seed = 2;
    CHECK_OK(hs_synth_dataset(tmpdir("det3"), &o, NULL, NULL));
    static const char *files[] = {"synth.json", "subject_000/neutral_true.ply", "subject_000/frame_00.json",
                                  "subject_000/frame_00.png", "subject_000/frame_00_true.ply",
                                  "subject_001/frame_01.json", "subject_001/frame_01.png",
                                  "subject_001/frame_01_true.ply"};
    int ndiff = 0;
    for (size_t i = 0; i < sizeof files / sizeof *files; i++) {
        char a[600], b[600], c[600];
        snprintf(a, sizeof a, "%s/%s", tmpdir("det1"), files[i]);
        snprintf(b, sizeof b, "%s/%s", tmpdir("det2"), files[i]);
        snprintf(c, sizeof c, "%s/%s", tmpdir("det3"), files[i]);
        CHECKF(same_file(a, b), "%s differs between two runs with one seed", files[i]);
        ndiff += !same_file(a, c);
    }
    CHECKF(ndiff >= 7, "only %d of 8 files differ with another seed", ndiff);
}

static void test_round_trip_clean(void) {
    hs_synth_options o = tu_synth_options(2, 2);
    o.clean = 1; o.no_forearm = 1; o.no_wall = 1;
    o.left_fraction_percent = 50;
    CHECK_OK(hs_synth_dataset(tmpdir("clean"), &o, NULL, NULL));
    hs_scan_options so = {sizeof so, 0, 0, 0, 0, 0, 1};
    stats s = round_trip(tmpdir("clean"), &so);
    fprintf(stderr, "  clean, keep_all: %zu points, mean %.3f mm, p95 %.3f mm\n", s.n, 1e3 * s.mean, 1e3 * s.p95);
    CHECK(s.n > 10000);
    CHECKF(s.mean < 0.0005, "mean %.3f mm", 1e3 * s.mean);
    CHECKF(s.p95 < 0.0010, "p95 %.3f mm", 1e3 * s.p95);
    hs_scan_options def = {sizeof def, 0, 0, 0, 0, 0, 0};
    s = round_trip(tmpdir("clean"), &def);
    fprintf(stderr, "  clean, preprocessed: %zu points, mean %.3f mm, p95 %.3f mm\n", s.n, 1e3 * s.mean, 1e3 * s.p95);
    CHECK(s.n >= 3000);
    CHECKF(s.mean < 0.0005, "mean %.3f mm", 1e3 * s.mean);
}

static void test_round_trip_noisy(void) {
    hs_synth_options o = tu_synth_options(2, 2);
    o.no_forearm = 1;
    CHECK_OK(hs_synth_dataset(tmpdir("noisy"), &o, NULL, NULL));
    hs_scan_options def = {sizeof def, 0, 0, 0, 0, 0, 0};
    stats s = round_trip(tmpdir("noisy"), &def);
    fprintf(stderr, "  default noise, preprocessed: %zu points, mean %.3f mm, p95 %.3f mm; "
                    "E|N(0, sigma_z(z))| at the points' depths %.3f mm\n",
            s.n, 1e3 * s.mean, 1e3 * s.p95, 1e3 * s.expect);
    /* the distance to the surface is the axial error projected on the normal
     * (<= it), plus quantization, plus the grazing-angle growth */
    CHECKF(s.mean > 0.5 * s.expect && s.mean < 2.0 * s.expect, "mean %.3f mm vs expected %.3f", 1e3 * s.mean,
           1e3 * s.expect);
    CHECKF(s.p95 < 5 * s.expect, "p95 %.3f mm", 1e3 * s.p95);
    /* twice the noise: about twice the error */
    o.depth_noise = 2;
    CHECK_OK(hs_synth_dataset(tmpdir("noisy2"), &o, NULL, NULL));
    stats s2 = round_trip(tmpdir("noisy2"), &def);
    fprintf(stderr, "  noise x2, preprocessed: mean %.3f mm, p95 %.3f mm\n", 1e3 * s2.mean, 1e3 * s2.p95);
    CHECKF(s2.mean > 1.5 * s.mean && s2.mean < 2.6 * s.mean, "x2 noise: mean %.3f vs %.3f mm", 1e3 * s2.mean,
           1e3 * s.mean);
    /* with the forearm and the wall: the wall fills the image, and the
     * forearm points the preprocessing keeps (near the wrist) lie off the
     * hand's true surface */
    o = tu_synth_options(1, 2);
    CHECK_OK(hs_synth_dataset(tmpdir("arm"), &o, NULL, NULL));
    stats s3 = round_trip(tmpdir("arm"), &def);
    hs_scan *sc = NULL;
    char path[600];
    snprintf(path, sizeof path, "%s/subject_000/frame_00.json", tmpdir("arm"));
    CHECK_OK(hs_scan_load(path, NULL, &sc));
    hs_scan_info info;
    memset(&info, 0, sizeof info);
    if (sc) CHECK_OK(hs_scan_get_info(sc, &info));
    hs_scan_destroy(sc);
    fprintf(stderr, "  default noise + forearm + wall, preprocessed: %zu valid pixels, mean %.3f mm, p95 %.3f mm\n",
            info.num_raw_points, 1e3 * s3.mean, 1e3 * s3.p95);
    CHECK(info.num_raw_points > 200000);
    CHECK(s3.p95 > s.p95);
}

static void test_full_visibility(void) {
    hs_synth_options o = tu_synth_options(1, 2);
    o.full_visibility = 1; o.clean = 1; o.full_points = 3000;
    CHECK_OK(hs_synth_dataset(tmpdir("full"), &o, NULL, NULL));
    hs_scan_options so = {sizeof so, 0, 0, 0, 0, 0, 1};
    stats s = round_trip(tmpdir("full"), &so);
    fprintf(stderr, "  complete visibility, clean: %zu points, mean %.4f mm\n", s.n, 1e3 * s.mean);
    CHECK(s.n == 6000);
    CHECKF(s.mean < 1e-5, "mean %.4f mm", 1e3 * s.mean);
    o.clean = 0;
    CHECK_OK(hs_synth_dataset(tmpdir("full_noisy"), &o, NULL, NULL));
    s = round_trip(tmpdir("full_noisy"), &so);
    fprintf(stderr, "  complete visibility, noise: mean %.3f mm (sigma 1.2 mm along the normal)\n", 1e3 * s.mean);
    CHECKF(s.mean > 0.6e-3 && s.mean < 1.2e-3, "mean %.3f mm", 1e3 * s.mean);
}


static void test_population(void) {
    hs__template_data t = {0};
    CHECK_OK(hs__template_build(&t));
    hs__synth_dense d;
    CHECK_OK(hs__synth_dense_build(&t, 2, 0, &d));
    CHECKF(d.nv > 10 * t.nv, "dense %d vs control %d vertices", d.nv, t.nv);
    enum { S = 20 };
    double *X = malloc(sizeof(double) * S * 3 * d.nv);
    double lmin = 1, lmax = 0;
    for (int s = 0; s < S; s++) {
        hs__synth_params p;
        hs__synth_params_sample(1, s, &p);
        hs__synth_subject sub;
        CHECK_OK(hs__synth_subject_build(&t, &d, &p, &sub));
        memcpy(X + (size_t)s * 3 * d.nv, sub.v, sizeof(double) * 3 * d.nv);
        lmin = fmin(lmin, sub.hand_length);
        lmax = fmax(lmax, sub.hand_length);
        CHECKF(sub.hand_length >= 0.15 && sub.hand_length <= 0.21, "subject %d: hand length %.1f cm", s,
               100 * sub.hand_length);
        hs__synth_subject_free(&sub);
    }
    fprintf(stderr, "  hand lengths %.1f .. %.1f cm\n", 100 * lmin, 100 * lmax);
    size_t D = 3 * (size_t)d.nv;
    for (size_t i = 0; i < D; i++) { /* centre */
        double m = 0;
        for (int s = 0; s < S; s++) m += X[s * D + i] / S;
        for (int s = 0; s < S; s++) X[s * D + i] -= m;
    }
    double G[S * S];
    for (int a = 0; a < S; a++)
        for (int b = 0; b < S; b++) {
            double g = 0;
            for (size_t i = 0; i < D; i++) g += X[a * D + i] * X[b * D + i];
            G[a * S + b] = g;
        }
    double ev[S], U[S * S], tot = 0;
    CHECK_OK(hs__sym_eigen(S, G, ev, U));
    for (int i = 0; i < S; i++) { ev[i] = fmax(ev[i], 0); tot += ev[i]; }
    qsort(ev, S, sizeof *ev, cmp_d);
    double acc = 0;
    int k = 0;
    while (k < S && acc < 0.999 * tot) { acc += ev[S - 1 - k]; k++; }
    fprintf(stderr, "  PCA of 20 neutral true surfaces (%d vertices): %d components for 99.9%% "
                    "(first: %.1f%%, first 6: %.2f%%)\n", d.nv, k, 100 * ev[S - 1] / tot,
            100 * (ev[S - 1] + ev[S - 2] + ev[S - 3] + ev[S - 4] + ev[S - 5] + ev[S - 6]) / tot);
    CHECKF(k > 6, "only %d components hold 99.9%% of the variance", k);
    free(X);
    hs__synth_dense_free(&d);
    hs__template_free(&t);
}

/* skin_smoothing spreads the true hands' weights across their joints: the
 * dense weights stay a partition of unity, and each vertex's largest weight
 * is smaller on average than with the template's own; out-of-range values
 * are refused with the field named. */
static void test_skin_smoothing(void) {
    hs__template_data t = {0};
    CHECK_OK(hs__template_build(&t));
    hs__synth_dense d0, d4;
    CHECK_OK(hs__synth_dense_build(&t, 1, 0, &d0));
    CHECK_OK(hs__synth_dense_build(&t, 1, 4, &d4));
    CHECK(d0.nv == d4.nv);
    double worst = 0, moved = 0, top0 = 0, top4 = 0;
    for (int v = 0; v < d4.nv; v++) {
        double sum = 0, max0 = 0, max4 = 0;
        for (int j = 0; j < HS_NUM_JOINTS; j++) {
            const double w0 = d0.w[(size_t)v * HS_NUM_JOINTS + j], w4 = d4.w[(size_t)v * HS_NUM_JOINTS + j];
            CHECK(w4 >= 0);
            sum += w4;
            max0 = fmax(max0, w0);
            max4 = fmax(max4, w4);
            moved = fmax(moved, fabs(w4 - w0));
        }
        worst = fmax(worst, fabs(sum - 1));
        top0 += max0 / d4.nv;
        top4 += max4 / d4.nv;
    }
    fprintf(stderr, "  skin smoothing 4: mean largest weight per vertex %.3f -> %.3f, largest change %.2f\n", top0,
            top4, moved);
    CHECKF(worst < 1e-12, "weights sum to 1 within %.3g", worst);
    CHECKF(top4 < top0 - 0.02 && moved > 0.1, "mean largest weight %.3f -> %.3f, largest change %.3f", top0, top4,
           moved);
    hs__synth_dense_free(&d0);
    hs__synth_dense_free(&d4);
    hs__template_free(&t);
    hs_synth_options o = tu_synth_options(1, 1);
    o.skin_smoothing = 51;
    CHECK(hs_synth_dataset(tmpdir("skin_bad"), &o, NULL, NULL) == HS_ERR_OUT_OF_RANGE);
    CHECK(strstr(hs_last_error(), "skin_smoothing is 51") != NULL);
}

static json_t *load_json(const char *path) {
    json_error_t e;
    return json_load_file(path, 0, &e);
}

static void get_joints(json_t *o, double *xyz) {
    for (int j = 0; j < HS_NUM_JOINTS; j++) {
        json_t *a = json_object_get(o, hs_joint_name(j));
        for (int k = 0; k < 3; k++) xyz[3 * j + k] = json_real_value(json_array_get(a, k));
    }
}

static void test_keypoints(void) {
    hs_synth_options o = tu_synth_options(3, 3);
    o.left_fraction_percent = 50;
    o.first_subject = 100;
    CHECK_OK(hs_synth_dataset(tmpdir("kp"), &o, NULL, NULL));
    hs_model *m = NULL;
    CHECK_OK(hs_model_create_template(&m));
    hs_dataset *ds = NULL;
    CHECK_OK(hs_dataset_open(tmpdir("kp"), &ds));
    if (!ds || !m) return;
    CHECK(hs_dataset_num_subjects(ds) == 3);
    CHECK(!strcmp(hs_dataset_subject_name(ds, 0), "subject_100"));
    double ss = 0, maxfk = 0;
    int n = 0, nleft = 0;
    for (int si = 0; si < hs_dataset_num_subjects(ds); si++)
        for (int fi = 0; fi < hs_dataset_num_frames(ds, si); fi++) {
            const char *path = hs_dataset_frame_path(ds, si, fi);
            json_t *root = load_json(path);
            CHECKF(root != NULL, "%s", path);
            if (!root) continue;
            json_t *gt = json_object_get(root, "ground_truth");
            double exact[75], L[75], theta[HS__MAX_DOFS];
            get_joints(json_object_get(gt, "keypoints"), exact);
            get_joints(json_object_get(gt, "neutral_joints"), L);
            json_t *th = json_object_get(json_object_get(gt, "pose"), "theta");
            CHECK((int)json_array_size(th) == m->ndof);
            for (int d = 0; d < m->ndof; d++) {
                theta[d] = json_real_value(json_array_get(th, d));
                if (d >= 6) CHECKF(theta[d] >= m->dofs[d].lower - 1e-9 && theta[d] <= m->dofs[d].upper + 1e-9,
                                   "%s: %s = %g outside its limits", path, m->dofs[d].name, theta[d]);
            }
            int left = json_is_true(json_object_get(gt, "mirrored"));
            nleft += left;
            hs__fk fk;
            hs__fk_compute(m, L, theta, &fk);
            for (int j = 0; j < HS_NUM_JOINTS; j++)
                for (int k = 0; k < 3; k++)
                    maxfk = fmax(maxfk, fabs((left && k == 0 ? -fk.g[3 * j] : fk.g[3 * j + k]) - exact[3 * j + k]));
            /* noisy keypoints through the loader (mirrored for a left hand) */
            hs_scan *sc = NULL;
            CHECK_OK(hs_scan_load(path, NULL, &sc));
            double kp[75];
            int32_t pr[25];
            CHECK_OK(hs_scan_get_keypoints(sc, kp, 75, pr, 25));
            for (int j = 0; j < HS_NUM_JOINTS; j++) {
                CHECK(pr[j] == 1);
                for (int k = 0; k < 3; k++) {
                    double e = (left && k == 0 ? -kp[3 * j] : kp[3 * j + k]) - exact[3 * j + k];
                    ss += e * e;
                    n++;
                }
            }
            /* keypoints inside the image, 0.3 .. 0.75 m away */
            double z = exact[2];
            CHECKF(z > 0.25 && z < 0.8, "%s: wrist at %.2f m", path, z);
            hs_scan_destroy(sc);
            json_decref(root);
        }
    double sd = sqrt(ss / n);
    fprintf(stderr, "  exact keypoints vs FK of the truth: max %.2g m; noisy keypoints: sigma %.4f m "
                    "(configured 0.010) over %d values; %d left frames\n", maxfk, sd, n, nleft);
    CHECKF(maxfk < 1e-8, "%g", maxfk);
    CHECKF(fabs(sd - 0.010) < 0.0015, "sigma %.4f", sd);
    CHECK(nleft > 0 && nleft < 9);
    hs_dataset_destroy(ds);
    hs_model_destroy(m);
}

/* Gross keypoint errors: the listed joints (ground_truth.keypoint_outliers)
 * are 30-60 mm off beyond the noise, the others within it; the scans are
 * those of the same seed without outliers. */
static void test_keypoint_outliers(void) {
    hs_synth_options o = tu_synth_options(2, 3);
    o.keypoint_noise = 0.002;
    CHECK_OK(hs_synth_dataset(tmpdir("kpo0"), &o, NULL, NULL));
    o.keypoint_outlier_percent = 20;
    CHECK_OK(hs_synth_dataset(tmpdir("kpo20"), &o, NULL, NULL));
    int listed = 0, total = 0;
    for (int si = 0; si < 2; si++)
        for (int fi = 0; fi < 3; fi++) {
            char a[600], b[600];
            snprintf(a, sizeof a, "%s/subject_%03d/frame_%02d.png", tmpdir("kpo0"), si, fi);
            snprintf(b, sizeof b, "%s/subject_%03d/frame_%02d.png", tmpdir("kpo20"), si, fi);
            CHECKF(same_file(a, b), "%s: the depth image changed with the outliers", b);
            snprintf(b, sizeof b, "%s/subject_%03d/frame_%02d.json", tmpdir("kpo20"), si, fi);
            json_t *root = load_json(b);
            CHECKF(root != NULL, "%s", b);
            if (!root) continue;
            json_t *gt = json_object_get(root, "ground_truth"), *lost = json_object_get(gt, "keypoint_outliers");
            CHECKF(json_is_array(lost), "%s: no ground_truth.keypoint_outliers", b);
            double exact[75], noisy[75];
            get_joints(json_object_get(gt, "keypoints"), exact);
            get_joints(json_object_get(json_object_get(root, "init"), "keypoints"), noisy);
            for (int j = 0; j < HS_NUM_JOINTS; j++) {
                int is_listed = 0;
                for (size_t q = 0; q < json_array_size(lost); q++)
                    is_listed |= !strcmp(json_string_value(json_array_get(lost, q)), hs_joint_name(j));
                double r[3];
                hs__v3_sub(&noisy[3 * j], &exact[3 * j], r);
                const double e = hs__v3_norm(r);
                if (is_listed) CHECKF(e > 0.020 && e < 0.075, "%s: %s %.1f mm off", b, hs_joint_name(j), 1e3 * e);
                else CHECKF(e < 0.015, "%s: %s %.1f mm off, not listed", b, hs_joint_name(j), 1e3 * e);
                listed += is_listed;
                total++;
            }
            json_decref(root);
        }
    fprintf(stderr, "  %d of %d keypoints moved (20 %% asked)\n", listed, total);
    CHECKF(listed >= 15 && listed <= 45, "%d of %d keypoints moved", listed, total);
}

/* Largest azimuth (about the finger axis) between one subject's views,
 * degrees: the smallest arc holding every frame's camera direction. */
static double view_arc_deg(const char *folder, int subject, int frames) {
    double az[64];
    for (int f = 0; f < frames && f < 64; f++) {
        char path[600];
        snprintf(path, sizeof path, "%s/subject_%03d/frame_%02d.json", folder, subject, f);
        json_t *root = load_json(path);
        if (!root) return -1;
        json_t *R = json_object_get(json_object_get(json_object_get(root, "ground_truth"), "camera_from_model"),
                                    "rotation");
        /* the camera's axis in the model frame is R's third row; the camera sits opposite it */
        az[f] = atan2(-json_real_value(json_array_get(R, 6)), -json_real_value(json_array_get(R, 8))) * 180 / 3.14159265358979323846;
        json_decref(root);
    }
    double best = 360;
    for (int a = 0; a < frames; a++) { /* the arc that starts at frame a's azimuth */
        double span = 0;
        for (int b = 0; b < frames; b++) span = fmax(span, fmod(az[b] - az[a] + 720, 360));
        best = fmin(best, span);
    }
    return best;
}

/* view_spread_deg: each subject's frames from within its own arc; without
 * it the views go all round (so the check can fail); the joint angles are
 * the same seed's. */
static void test_view_spread(void) {
    hs_synth_options o = tu_synth_options(3, 6);
    o.clean = 1;
    CHECK_OK(hs_synth_dataset(tmpdir("vs_all"), &o, NULL, NULL));
    o.view_spread_deg = 60;
    CHECK_OK(hs_synth_dataset(tmpdir("vs_60"), &o, NULL, NULL));
    double widest_all = 0;
    for (int s = 0; s < 3; s++) {
        double a60 = view_arc_deg(tmpdir("vs_60"), s, 6), all = view_arc_deg(tmpdir("vs_all"), s, 6);
        fprintf(stderr, "  subject %d: views within %.0f degrees (spread 60), %.0f (any)\n", s, a60, all);
        CHECKF(a60 >= 0 && a60 <= 60 + 1e-6, "subject %d: %.1f degrees", s, a60);
        widest_all = fmax(widest_all, all);
    }
    CHECKF(widest_all > 120, "without a spread the views span only %.0f degrees", widest_all);
    /* the same hand poses, only seen from elsewhere */
    for (int f = 0; f < 6; f++) {
        char pa[600], pb[600];
        snprintf(pa, sizeof pa, "%s/subject_001/frame_%02d.json", tmpdir("vs_all"), f);
        snprintf(pb, sizeof pb, "%s/subject_001/frame_%02d.json", tmpdir("vs_60"), f);
        json_t *ra = load_json(pa), *rb = load_json(pb);
        json_t *ta = ra ? json_object_get(json_object_get(json_object_get(ra, "ground_truth"), "pose"), "theta") : NULL;
        json_t *tb = rb ? json_object_get(json_object_get(json_object_get(rb, "ground_truth"), "pose"), "theta") : NULL;
        CHECK(ta && tb && json_array_size(ta) == json_array_size(tb) && json_array_size(ta) > 6);
        for (size_t d = 6; ta && tb && d < json_array_size(ta); d++)
            CHECKF(json_real_value(json_array_get(ta, d)) == json_real_value(json_array_get(tb, d)), "frame %d DOF %zu", f,
                   d);
        json_decref(ra);
        json_decref(rb);
    }
    o.view_spread_deg = 361;
    CHECK_ERR(hs_synth_dataset(tmpdir("vs_bad"), &o, NULL, NULL), HS_ERR_OUT_OF_RANGE);
    CHECK(strstr(hs_last_error(), "view_spread_deg is 361") != NULL);
    o.view_spread_deg = -1;
    CHECK_ERR(hs_synth_dataset(tmpdir("vs_bad"), &o, NULL, NULL), HS_ERR_OUT_OF_RANGE);
    o.view_spread_deg = NAN;
    CHECK_ERR(hs_synth_dataset(tmpdir("vs_bad"), &o, NULL, NULL), HS_ERR_OUT_OF_RANGE);
}

/* factored_shapes: at detail 0 every bone of every digit gets the same
 * width and thickness scale (the shared factors) where the default
 * population draws each on its own (so the check can fail); the detail
 * brings each parameter's own deviation back, within its scaled range;
 * the recipe records it and bad values are refused by name. */
static int widths_shared(const hs__synth_params *p) {
    for (int j = 2; j < HS_NUM_JOINTS; j++)
        if (p->width0[j] != p->width0[1] || p->thick0[j] != p->thick0[1]) return 0;
    return 1;
}

static void test_factored_shapes(void) {
    int shared_default = 0;
    for (int s = 0; s < 8; s++) {
        hs__synth_params a, b, c;
        hs__synth_params_sample(1, s, &a);
        hs__synth_params_sample_factored(1, s, 0, &b);
        hs__synth_params_sample_factored(1, s, 0.5, &c);
        shared_default += widths_shared(&a);
        CHECKF(widths_shared(&b), "subject %d: detail 0 but the bones' widths differ", s);
        CHECKF(!widths_shared(&c), "subject %d: detail 0.5 but every bone has the same width", s);
        CHECK(c.hand_length == b.hand_length);
        for (int j = 1; j < HS_NUM_JOINTS; j++) {
            /* own deviations at 0.5: half of fw's 3 %, the digit's 7 % and the bone's 5 %
               (at detail 1 up to 0.86 .. 1.16) */
            double r = c.width0[j] / b.width0[j];
            CHECKF(r > 0.92 && r < 1.08, "subject %d joint %d: width %.3f of detail 0's", s, j, r);
        }
    }
    CHECKF(shared_default == 0, "%d default subjects with every bone's width alike", shared_default);

    hs_synth_options o = tu_synth_options(2, 1);
    o.clean = 1;
    o.factored_shapes = 1;
    o.shape_detail = 0.3;
    CHECK_OK(hs_synth_dataset(tmpdir("fs_03"), &o, NULL, NULL));
    char path[600];
    snprintf(path, sizeof path, "%s/synth.json", tmpdir("fs_03"));
    json_t *r = load_json(path);
    CHECK(r && json_is_true(json_object_get(r, "factored_shapes")));
    CHECK(r && json_real_value(json_object_get(r, "shape_detail")) == 0.3);
    json_decref(r);
    o.shape_detail = 1.5;
    CHECK_ERR(hs_synth_dataset(tmpdir("fs_bad"), &o, NULL, NULL), HS_ERR_OUT_OF_RANGE);
    CHECK(strstr(hs_last_error(), "shape_detail is 1.5") != NULL);
    o.shape_detail = NAN;
    CHECK_ERR(hs_synth_dataset(tmpdir("fs_bad"), &o, NULL, NULL), HS_ERR_OUT_OF_RANGE);
    o.shape_detail = 0.3;
    o.factored_shapes = 2;
    CHECK_ERR(hs_synth_dataset(tmpdir("fs_bad"), &o, NULL, NULL), HS_ERR_OUT_OF_RANGE);
    CHECK(strstr(hs_last_error(), "factored_shapes is 2") != NULL);
    o.factored_shapes = 0;
    CHECK_ERR(hs_synth_dataset(tmpdir("fs_bad"), &o, NULL, NULL), HS_ERR_OUT_OF_RANGE);
    CHECK(strstr(hs_last_error(), "but factored_shapes is 0") != NULL);
}

typedef struct cancel_state { int calls, stop_at; } cancel_state;
static int cancel_cb(void *user, const hs_progress *p) {
    cancel_state *c = user;
    c->calls++;
    return p->step >= c->stop_at;
}

static void test_cancel(void) {
    hs_synth_options o = tu_synth_options(2, 3);
    cancel_state c = {0, 4};
    CHECK_ERR(hs_synth_dataset(tmpdir("cancel"), &o, cancel_cb, &c), HS_ERR_CANCELLED);
    CHECK(c.calls == 5);
    /* exactly 4 complete frames, no temporary files, no orphans */
    int json = 0, png = 0, ply = 0, tmp = 0;
    for (int s = 0; s < 2; s++) {
        char dir[600];
        snprintf(dir, sizeof dir, "%s/subject_%03d", tmpdir("cancel"), s);
        DIR *d = opendir(dir);
        if (!d) continue;
        struct dirent *e;
        while ((e = readdir(d))) {
            const char *n = e->d_name;
            size_t l = strlen(n);
            if (l > 5 && !strcmp(n + l - 5, ".json")) json++;
            if (l > 4 && !strcmp(n + l - 4, ".png")) png++;
            if (l > 9 && !strcmp(n + l - 9, "_true.ply") && strcmp(n, "neutral_true.ply")) ply++;
            if (strstr(n, ".tmp")) tmp++;
        }
        closedir(d);
    }
    CHECKF(json == 4 && png == 4 && ply == 4 && tmp == 0, "json %d png %d true ply %d tmp %d", json, png, ply, tmp);
    /* and a completed run reports the end */
    cancel_state c2 = {0, 1000};
    o = tu_synth_options(1, 2);
    CHECK_OK(hs_synth_dataset(tmpdir("progress"), &o, cancel_cb, &c2));
    CHECK(c2.calls == 3);
}


int main(void) {
    snprintf(g_root, sizeof g_root, "/tmp/hs_test_synth_XXXXXX");
    if (!mkdtemp(g_root)) { perror("mkdtemp"); return 1; }
    RUN(test_bad_options);
    RUN(test_determinism);
    RUN(test_round_trip_clean);
    RUN(test_round_trip_noisy);
    RUN(test_full_visibility);
    RUN(test_population);
    RUN(test_skin_smoothing);
    RUN(test_keypoints);
    RUN(test_keypoint_outliers);
    RUN(test_view_spread);
    RUN(test_factored_shapes);
    RUN(test_cancel);
    tu_rm_rf(g_root);
    return test_summary();
}
