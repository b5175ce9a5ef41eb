/*
 * bench_scan.c — load + preprocess of a 640x480 depth frame (a hand-sized
 * blob of spheres at 0.5 m in front of a wall, with axial noise and holes):
 * (a) PNG decode alone, (b) preprocessing alone, (c) the whole
 * hs_scan_load from files (JSON + PNG). Target: (c) <= 5 ms per frame.
 *
 *   build/bench_scan [--quick]
 */
#include "bench_util.h"
#include "preprocess.h"
#include "scan.h"

#include <math.h>
#include <png.h>

#define W 640
#define H 480

static void write_png16(const char *path, const uint16_t *img) {
    FILE *f = fopen(path, "wb");
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, NULL, NULL, NULL);
    png_infop info = png_create_info_struct(png);
    if (!f || !png || !info || setjmp(png_jmpbuf(png))) { fprintf(stderr, "png\n"); exit(1); }
    png_init_io(png, f);
    png_set_IHDR(png, info, W, H, 16, PNG_COLOR_TYPE_GRAY, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
                 PNG_FILTER_TYPE_DEFAULT);
    png_write_info(png, info);
    png_set_swap(png);
    for (int y = 0; y < H; y++) png_write_row(png, (png_const_bytep)(img + (size_t)y * W));
    png_write_end(png, NULL);
    png_destroy_write_struct(&png, &info);
    fclose(f);
}

int main(int argc, char **argv) {
    int quick = argc > 1 && !strcmp(argv[1], "--quick");
    int reps = quick ? 5 : 31;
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
    if (!mkdtemp(dir)) return 1;
    char png_path[256], json_path[256];
    snprintf(png_path, sizeof png_path, "%s/f.png", dir);
    snprintf(json_path, sizeof json_path, "%s/f.json", dir);
    write_png16(png_path, img);
    FILE *jf = fopen(json_path, "w");
    fprintf(jf, "{\"format\": \"handshape.scan/1\", \"intrinsics\": {\"width\": %d, \"height\": %d, \"fx\": %g, "
                "\"fy\": %g, \"cx\": %g, \"cy\": %g}, \"depth_scale\": 0.001, \"hand\": \"right\", "
                "\"subject\": \"bench\", \"init\": {\"keypoints\": {\"wrist\": [0, 0.08, 0.5], "
                "\"thumb-tip\": [-0.07, -0.02, 0.5], \"index-finger-tip\": [-0.03, -0.09, 0.5], "
                "\"middle-finger-tip\": [0, -0.1, 0.5], \"ring-finger-tip\": [0.03, -0.09, 0.5], "
                "\"pinky-finger-tip\": [0.06, -0.06, 0.5]}}}",
            W, H, fx, fy, cx, cy);
    fclose(jf);
    unsigned char *png_bytes = NULL;
    size_t png_size = 0;
    if (hs__read_file(png_path, 1 << 28, &png_bytes, &png_size) != HS_OK) return 1;

    bench_print_machine("bench_scan");
    printf("  640x480 frame, PNG %zu bytes, max_points 1000\n", png_size);
    double *t = malloc(sizeof(double) * reps);
    /* (a) decode */
    for (int r = 0; r < reps; r++) {
        uint16_t *out = NULL;
        int w, h;
        double t0 = bench_now();
        if (hs__png_decode_depth(png_bytes, png_size, "f.png", W, H, &out, &w, &h) != HS_OK) return 1;
        t[r] = bench_now() - t0;
        free(out);
    }
    bench_report("PNG decode (16-bit 640x480)", bench_median(t, reps), 1, "frames", 0, "-");
    /* (b) preprocess */
    double kp[75] = {0};
    int32_t present[25] = {0};
    double kpv[6][3] = {{0, 0.08, 0.5}, {-0.07, -0.02, 0.5}, {-0.03, -0.09, 0.5}, {0, -0.1, 0.5}, {0.03, -0.09, 0.5},
                        {0.06, -0.06, 0.5}};
    int kj[6] = {0, 4, 9, 14, 19, 24};
    for (int i = 0; i < 6; i++) { memcpy(&kp[3 * kj[i]], kpv[i], sizeof kpv[i]); present[kj[i]] = 1; }
    hs__pp_params pp;
    hs__pp_params_from_options(NULL, &pp);
    hs__depth_frame fr = {W, H, img, NULL, fx, fy, cx, cy, 0.001, kp, present};
    size_t npts = 0;
    for (int r = 0; r < reps; r++) {
        hs__cloud c;
        size_t raw;
        double t0 = bench_now();
        if (hs__preprocess_depth(&fr, &pp, "f.png", &c, &raw) != HS_OK) { fprintf(stderr, "%s\n", hs_last_error()); return 1; }
        t[r] = bench_now() - t0;
        npts = c.n;
        hs__cloud_free(&c);
    }
    bench_report("preprocess (segment, clean, subsample, normals)", bench_median(t, reps), 1, "frames", 0, "-");
    /* (c) whole load */
    hs_scan_info info;
    memset(&info, 0, sizeof info);
    for (int r = 0; r < reps; r++) {
        hs_scan *sc = NULL;
        double t0 = bench_now();
        if (hs_scan_load(json_path, NULL, &sc) != HS_OK) { fprintf(stderr, "%s\n", hs_last_error()); return 1; }
        t[r] = bench_now() - t0;
        hs_scan_get_info(sc, &info);
        hs_scan_destroy(sc);
    }
    bench_report("hs_scan_load (files: JSON + PNG + preprocess)", bench_median(t, reps), 1, "frames", 5e-3,
                 "<= 5 ms");
    printf("  points out: %zu of %zu valid pixels\n", npts, info.num_raw_points);
    remove(png_path);
    remove(json_path);
    rmdir(dir);
    free(t); free(img); free(png_bytes);
    return 0;
}
