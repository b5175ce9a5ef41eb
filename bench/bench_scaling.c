/*
 * bench_scaling.c — time per iteration of the joint learning solve against
 * the total number of points (issue 4: it must grow linearly, 10 k -> 320 k).
 * The same training frames are loaded with 100, 200, ... points each; the
 * joint problem (bases, betas, poses, correspondences all free, K = 6) is set
 * up from the template and a few Levenberg-Marquardt iterations are timed
 * between the solver's iteration callbacks (problem construction and
 * re-anchoring excluded, they are printed apart).
 *
 *   build/bench_scaling [--data DIR] [--max-points 3200] [--iterations 3] [--threads 2]
 * DIR (default /tmp/hs_bench_data/train_s20_f5, synthesized if missing, the
 * standard problem's training set: 20 subjects x 5 frames).
 */
#include "bench_util.h"
#include "learn.h"
#include "learn_solver.h"
#include "learn_tables.h"

#include <sys/resource.h>
#include <sys/stat.h>

static long peak_rss_mb(void) {
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    return ru.ru_maxrss / 1024;
}

typedef struct {
    double t[64];
    int n;
} stamps;

static int on_iteration(void *user, int iteration, double cost, double elapsed) {
    (void)iteration;
    (void)cost;
    stamps *s = user;
    if (s->n < 64) s->t[s->n++] = elapsed;
    return 0;
}

int main(int argc, char **argv) {
    const char *data = "/tmp/hs_bench_data/train_s20_f5";
    int max_points = 3200, iters = 3, threads = 2;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--data") && i + 1 < argc) data = argv[++i];
        else if (!strcmp(argv[i], "--max-points") && i + 1 < argc) max_points = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--iterations") && i + 1 < argc) iters = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--threads") && i + 1 < argc) threads = atoi(argv[++i]);
        else { fprintf(stderr, "usage: see the comment at the top of bench/bench_scaling.c\n"); return 2; }
    }
    bench_print_machine("bench_scaling");
    struct stat sb;
    if (stat(data, &sb) != 0) {
        hs_synth_options o;
        memset(&o, 0, sizeof o);
        o.size = sizeof o;
        o.seed = 1;
        o.subjects = 20;
        o.frames_per_subject = 5;
        if (hs_synth_dataset(data, &o, NULL, NULL) != HS_OK) { fprintf(stderr, "%s\n", hs_last_error()); return 1; }
    }
    hs_dataset *ds = NULL;
    hs_model *tmpl = NULL;
    if (hs_dataset_open(data, &ds) != HS_OK || hs_model_create_template(&tmpl) != HS_OK) {
        fprintf(stderr, "%s\n", hs_last_error());
        return 1;
    }
    const int K = 6, nv = tmpl->nv;
    hs__tables t;
    hs_surface *surf = NULL;
    if (hs__tables_build(tmpl, &t) != HS_OK || hs_surface_create(tmpl, &surf) != HS_OK) return 1;
    /* the template as the mean, small smooth modes (a size and two stretches) */
    double *V = calloc((size_t)K * 3 * nv, sizeof(double)), *L = calloc((size_t)K * 75, sizeof(double));
    for (int k = 0; k < K; k++) {
        for (int i = 0; i < 3 * nv; i++)
            V[(size_t)k * 3 * nv + i] = k == 0 ? tmpl->basis_v[i] : (i % 3 == k % 3 ? 0.02 : 0.0) * tmpl->basis_v[i];
        for (int i = 0; i < 75; i++)
            L[(size_t)k * 75 + i] = k == 0 ? tmpl->basis_l[i] : (i % 3 == k % 3 ? 0.02 : 0.0) * tmpl->basis_l[i];
    }
    printf("  joint solve (V, L, beta, theta, correspondences free; K = %d), %d threads; seconds per iteration\n", K,
           threads);
    printf("  %10s %10s %14s %16s %12s %12s\n", "frames", "points", "s/iteration", "us/point/iter", "setup s",
           "peak MiB");
    double first_rate = 0;
    for (int P = 100; P <= max_points; P *= 2) {
        hs__frames d;
        double t0 = bench_now();
        if (hs__frames_load_dataset(ds, tmpl, P, NULL, NULL, t0, &d) != HS_OK) {
            fprintf(stderr, "load: %s\n", hs_last_error());
            return 1;
        }
        double *beta = calloc((size_t)d.S * K, sizeof(double));
        for (int s = 0; s < d.S; s++) {
            beta[(size_t)s * K] = 1;
            for (int k = 1; k < K; k++) beta[(size_t)s * K + k] = 0.1 * ((s * 7 + k * 3) % 5 - 2);
        }
        hs__lp lp;
        memset(&lp, 0, sizeof lp);
        double t1 = bench_now();
        if (hs__lp_setup(&lp, tmpl, surf, &t, &d, K, V, L, tmpl->skin_w, beta) != HS_OK ||
            hs__lp_init_correspondences(&lp, threads) != HS_OK) {
            fprintf(stderr, "setup: %s\n", hs_last_error());
            return 1;
        }
        stamps st = {{0}, 0};
        hs__solve_config cfg = {HS__FREE_THETA | HS__FREE_BETA | HS__FREE_BASIS | HS__FREE_JOINTS | HS__FREE_CORR,
                                iters, threads, 1e-12, 0, 1, on_iteration, &st};
        hs__solve_report rep;
        if (hs__lp_solve(&lp, &cfg, &rep) != HS_OK) { fprintf(stderr, "solve: %s\n", hs_last_error()); return 1; }
        double setup = bench_now() - t1 - (st.n > 0 ? st.t[st.n - 1] - st.t[0] : 0);
        double per_it = st.n > 1 ? (st.t[st.n - 1] - st.t[0]) / (st.n - 1) : rep.seconds;
        double rate = per_it / (double)d.N * 1e6;
        if (first_rate == 0) first_rate = rate;
        printf("  %10d %10zu %14.3f %16.3f %12.1f %12ld\n", d.F, d.N, per_it, rate, setup, peak_rss_mb());
        printf("SCALING points=%zu seconds_per_iteration=%.4f us_per_point=%.4f\n", d.N, per_it, rate);
        fflush(stdout);
        hs__lp_free_state(&lp);
        hs__frames_free(&d);
        free(beta);
    }
    printf("  linear growth means a flat us/point/iter column (first row: %.3f)\n", first_rate);
    free(V);
    free(L);
    hs_surface_destroy(surf);
    hs__tables_free(&t);
    hs_model_destroy(tmpl);
    hs_dataset_destroy(ds);
    return 0;
}
