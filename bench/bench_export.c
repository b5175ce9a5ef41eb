/*
 * bench_export.c — glTF export of a personalized hand (hs_export_hand):
 * template model (1035 control vertices), levels 0..3, with and without
 * morph targets / animation (K = 6 model). Median of repeated runs, written to
 * /tmp (the figure includes the fsync of the atomic write). Target: level 2
 * personalized hand <= 50 ms.
 *
 *   build/bench_export [--quick]
 */
#include "bench_util.h"
#include "model.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static hs_model *with_components(int K) {
    hs_model *t = NULL, *m = NULL;
    if (hs_model_create_template(&t) != HS_OK) { fprintf(stderr, "template: %s\n", hs_last_error()); exit(1); }
    size_t nv3 = 3 * (size_t)t->nv;
    double *bv = calloc((size_t)K * nv3, sizeof(double)), *bl = calloc((size_t)K * 75, sizeof(double));
    double *sigma = calloc((size_t)K, sizeof(double));
    memcpy(bv, t->basis_v, nv3 * sizeof(double));
    memcpy(bl, t->basis_l, 75 * sizeof(double));
    for (int k = 1; k < K; k++) {
        sigma[k] = 1;
        for (size_t i = 0; i < nv3; i++) bv[k * nv3 + i] = 0.01 * k * t->basis_v[i] / K;
        for (size_t i = 0; i < 75; i++) bl[k * 75 + i] = 0.01 * k * t->basis_l[i] / K;
    }
    if (hs_model_create_from_basis(t, K, bv, (size_t)K * nv3, bl, (size_t)K * 75, sigma, (size_t)K, NULL, &m) != HS_OK) {
        fprintf(stderr, "model: %s\n", hs_last_error());
        exit(1);
    }
    free(bv); free(bl); free(sigma);
    hs_model_destroy(t);
    return m;
}

static double run(const hs_model *m, const double *beta, int level, int anim, int morphs, int reps, const char *path) {
    double t[64];
    hs_export_options o = {0};
    o.size = sizeof o;
    o.level = level == 0 ? HS_EXPORT_LEVEL_CONTROL : level;
    o.animation = anim;
    o.morph_targets = morphs;
    for (int r = 0; r < reps; r++) {
        double t0 = bench_now();
        hs_status st = hs_export_hand(m, beta, (size_t)m->K, &o, path);
        t[r] = bench_now() - t0;
        if (st != HS_OK) { fprintf(stderr, "export: %s\n", hs_last_error()); exit(1); }
    }
    return bench_median(t, reps);
}

int main(int argc, char **argv) {
    int quick = argc > 1 && !strcmp(argv[1], "--quick");
    int reps = quick ? 3 : 15;
    bench_print_machine("bench_export");
    hs_model *t = with_components(1), *m6 = with_components(6);
    double beta1 = 1, beta6[6] = {1, 0.5, -0.3, 0.2, 0.1, -0.1};
    const char *path = "/tmp/hs_bench_export.glb";
    for (int level = 0; level <= 3; level++) {
        char what[96];
        snprintf(what, sizeof what, "hand, level %d (template, %d control vertices)", level, t->nv);
        double s = run(t, &beta1, level, 0, 0, level == 3 ? (reps + 2) / 3 : reps, path);
        bench_report(what, s, 1, "files", level == 2 ? 0.050 : 0, level == 2 ? "<= 50 ms" : "-");
        printf("    = %.2f ms\n", s * 1e3);
    }
    double s = run(m6, beta6, 2, 1, 1, reps, path);
    bench_report("hand, level 2, K = 6, 10 morph targets + animation", s, 1, "files", 0, "-");
    printf("    = %.2f ms\n", s * 1e3);
    remove(path);
    hs_model_destroy(t);
    hs_model_destroy(m6);
    return 0;
}
