/*
 * bench_synth.c — the synthetic depth camera: rendering one 640x480 frame
 * (skinning the dense true surface, ray casting it, the wall, the sensor
 * model) against the 50 ms budget, and a whole frame end to end through
 * hs_synth_dataset (including PNG, PLY and JSON writing).
 */
#define _POSIX_C_SOURCE 200809L
#include "bench_util.h"
#include "model.h"
#include "pose.h"
#include "synth.h"

#include <stdlib.h>

int main(void) {
    bench_print_machine("bench_synth");
    hs__template_data t = {0};
    hs__synth_dense d;
    hs_model *m = NULL;
    if (hs__template_build(&t) || hs__synth_dense_build(&t, 2, 0, &d) || hs_model_create_template(&m)) {
        fprintf(stderr, "setup failed: %s\n", hs_last_error());
        return 1;
    }
    hs__synth_params p;
    hs__synth_params_sample(1, 0, &p);
    hs__synth_subject s;
    if (hs__synth_subject_build(&t, &d, &p, &s)) return 1;
    hs__synth_camera cam = {640, 480, 475, 475, 319.5, 239.5};
    hs__synth_zbuf zb;
    if (hs__synth_zbuf_alloc(&cam, &zb)) return 1;
    uint16_t *img = malloc(sizeof *img * 640 * 480);
    double *P = malloc(sizeof(double) * 3 * d.nv);
    double theta[HS__MAX_DOFS];
    const char *kind;
    hs__rng r;
    hs__rng_seed(&r, 1, 2, 3, 4);
    hs__synth_pose_sample(m, &r, theta, &kind);
    hs__synth_view_sample(&r, 0, 2 * 3.14159265358979323846, theta + 3);
    theta[0] = 0; theta[1] = 0; theta[2] = 0.4; /* the hand large in the image: the slow case */
    double plane[4] = {0, 0, 1, 1.2};
    enum { N = 15 };
    double tl[N], tr[N], ts[N], tt[N];
    size_t hand_px = 0;
    for (int it = 0; it < N; it++) {
        double t0 = bench_now();
        hs__fk fk;
        hs__fk_compute(m, s.joints, theta, &fk);
        for (int v = 0; v < d.nv; v++) {
            const double *x = s.v + 3 * v, *w = d.w + (size_t)v * HS_NUM_JOINTS;
            double acc[3] = {0, 0, 0};
            for (int j = 0; j < HS_NUM_JOINTS; j++) {
                if (w[j] == 0) continue;
                double rr[3], o[3];
                hs__v3_sub(x, &s.joints[3 * j], rr);
                hs__m3_mul_v(&fk.B[9 * j], rr, o);
                for (int c = 0; c < 3; c++) acc[c] += w[j] * (o[c] + fk.g[3 * j + c]);
            }
            for (int c = 0; c < 3; c++) P[3 * v + c] = acc[c];
        }
        double t1 = bench_now();
        hs__synth_zbuf_clear(&cam, &zb);
        hs__synth_raster(&cam, d.nv, P, d.nf, d.f, HS__LABEL_HAND, &zb);
        hs__synth_wall(&cam, plane, &zb);
        double t2 = bench_now();
        hs__synth_sensor sensor = {0, 1.0, 0.001};
        hs__synth_sensor_apply(&cam, &sensor, &zb, &r, img);
        double t3 = bench_now();
        tl[it] = t1 - t0; tr[it] = t2 - t1; ts[it] = t3 - t2; tt[it] = t3 - t0;
        if (it == 0)
            for (size_t i = 0; i < 640 * 480; i++) hand_px += zb.label[i] == HS__LABEL_HAND;
    }
    printf("  true surface: %d vertices, %d triangles (model control mesh: %d vertices); hand covers %zu pixels at 0.4 m\n",
           d.nv, d.nf, t.nv, hand_px);
    bench_report("skin the dense true surface (LBS)", bench_median(tl, N), 1, "frames", 0, "");
    bench_report("ray cast hand + wall, 640x480", bench_median(tr, N), 1, "frames", 0, "");
    bench_report("sensor model (noise, dropouts, flying px)", bench_median(ts, N), 1, "frames", 0, "");
    bench_report("render one 640x480 frame (all of the above)", bench_median(tt, N), 1, "frames", 0.050, "50 ms");
    printf("  render one frame: %.1f ms (median of %d)\n", 1e3 * bench_median(tt, N), N);

    /* end to end, with the files */
    char dir[] = "/tmp/hs_bench_synth_XXXXXX";
    if (mkdtemp(dir)) {
        hs_synth_options o = {0};
        o.size = sizeof o;
        o.subjects = 2;
        o.frames_per_subject = 5;
        double e[3];
        for (int k = 0; k < 3; k++) {
            double t0 = bench_now();
            if (hs_synth_dataset(dir, &o, NULL, NULL) != HS_OK) { fprintf(stderr, "%s\n", hs_last_error()); break; }
            e[k] = (bench_now() - t0) / 10;
        }
        bench_report("hs_synth_dataset, per frame (incl. PNG/PLY/JSON)", bench_median(e, 3), 1, "frames", 0, "");
        char cmd[128];
        snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
        if (system(cmd) != 0) fprintf(stderr, "could not remove %s\n", dir);
    }
    hs__synth_subject_free(&s);
    hs__synth_zbuf_free(&zb);
    free(img); free(P);
    hs__synth_dense_free(&d);
    hs__template_free(&t);
    hs_model_destroy(m);
    return 0;
}
