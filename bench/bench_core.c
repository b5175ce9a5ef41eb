/*
 * bench_core.c — the foundation's figures: (a) posing the control mesh from
 * (beta, theta), (b) limit point + derivatives at fixed coordinates, with and
 * without cached stencils, (c) closest-point queries. Prints ns per operation
 * and rates (median of several runs), with the machine it ran on.
 *
 *   build/bench_core [--quick]
 */
#include "bench_util.h"
#include "model.h"
#include "pose.h"
#include "skeleton.h"
#include "surface.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* The template with K-1 extra random components of a few millimetres. */
static hs_model *template_with_components(int K) {
    hs_model *t = NULL;
    if (hs_model_create_template(&t) != HS_OK) {
        fprintf(stderr, "template: %s\n", hs_last_error());
        exit(1);
    }
    size_t nv3 = 3 * (size_t)t->nv;
    double *bv = calloc((size_t)K * nv3, sizeof(double)), *bl = calloc((size_t)K * 75, sizeof(double));
    memcpy(bv, t->basis_v, nv3 * sizeof(double));
    memcpy(bl, t->basis_l, 75 * sizeof(double));
    unsigned long long s = 12345;
    for (size_t i = nv3; i < (size_t)K * nv3; i++) bv[i] = 0.003 * (bench_rand(&s) - 0.5);
    for (size_t i = 75; i < (size_t)K * 75; i++) bl[i] = 0.003 * (bench_rand(&s) - 0.5);
    hs__model_parts p = {.nv = t->nv, .nf = t->nf, .K = K, .ndof = t->ndof, .faces = t->faces, .basis_v = bv,
                         .basis_l = bl, .skin_j = t->skin_j, .skin_w = t->skin_w, .dofs = t->dofs};
    hs_model *m = NULL;
    if (hs__model_create(&p, &m) != HS_OK) { fprintf(stderr, "model: %s\n", hs_last_error()); exit(1); }
    free(bv); free(bl);
    hs_model_destroy(t);
    return m;
}

static void random_pose(const hs_model *m, unsigned long long *s, double *theta) {
    for (int d = 0; d < m->ndof; d++) {
        const hs__dof *q = &m->dofs[d];
        if (q->kind == HS__DOF_TRANSLATION) theta[d] = d == 2 ? 0.5 : 0.0;
        else if (q->kind == HS__DOF_ROTATION) theta[d] = bench_rand(s) - 0.5;
        else theta[d] = q->lower + (q->upper - q->lower) * bench_rand(s);
    }
}

/* (b) limit point + derivatives, (c) closest points, on the posed mesh P. */
static void bench_surface(const hs_model *m, const double *P, int quick, int reps) {
    double t0 = bench_now();
    hs_surface *srf = NULL;
    if (hs_surface_create(m, &srf) != HS_OK) { fprintf(stderr, "surface: %s\n", hs_last_error()); exit(1); }
    printf("  %-48s %12.1f ms\n", "surface creation (once per topology)", 1e3 * (bench_now() - t0));
    const size_t n = quick ? 20000 : 200000;
    int32_t *faces = malloc(n * sizeof(int32_t));
    double *ab = malloc(2 * n * sizeof(double)), *pos = malloc(3 * n * sizeof(double));
    double *da = malloc(3 * n * sizeof(double)), *db = malloc(3 * n * sizeof(double));
    unsigned long long s = 99;
    for (size_t i = 0; i < n; i++) {
        faces[i] = (int32_t)(bench_rand(&s) * m->nf);
        double a = bench_rand(&s), b = bench_rand(&s);
        if (a + b > 1) { a = 1 - a; b = 1 - b; }
        ab[2 * i] = a; ab[2 * i + 1] = b;
    }
    size_t ncp = 3 * (size_t)m->nv;
    double t[16];
    for (int r = 0; r < reps; r++) {
        t0 = bench_now();
        hs_surface_evaluate(srf, P, ncp, n, faces, ab, pos, da, db);
        t[r] = (bench_now() - t0) / n;
    }
    bench_report("limit point + d/da + d/db, stencils evaluated", bench_median(t, reps), 1, "points", 0.5e-6,
                 ">= 2 M/s");
    /* cached stencils: what the learner does between re-anchoring steps */
    size_t cap = hs__surface_stencil_count(srf, n, faces);
    int32_t *off = malloc((n + 1) * sizeof(int32_t)), *idx = malloc(cap * sizeof(int32_t));
    double *w = malloc(cap * sizeof(double)), *wa = malloc(cap * sizeof(double)), *wb = malloc(cap * sizeof(double));
    if (hs__surface_stencil_batch(srf, n, faces, ab, cap, off, idx, w, wa, wb) != HS_OK) {
        fprintf(stderr, "stencils: %s\n", hs_last_error());
        exit(1);
    }
    printf("  %-48s %12.1f entries per point on average\n", "stencil size", (double)cap / n);
    for (int r = 0; r < reps; r++) {
        t0 = bench_now();
        hs__stencil_apply(n, off, idx, w, wa, wb, P, pos, da, db);
        t[r] = (bench_now() - t0) / n;
    }
    bench_report("limit point + d/da + d/db, stencils cached", bench_median(t, reps), 1, "points", 50e-9,
                 ">= 20 M/s");
    /* (c) closest points: queries scattered around the surface (+-5 mm) */
    const int density = 4; /* the learner's default: ~1.7 mm sample spacing on the template */
    t0 = bench_now();
    hs_closest *cl = NULL;
    if (hs_closest_create(srf, P, ncp, density, &cl) != HS_OK) { fprintf(stderr, "closest: %s\n", hs_last_error()); exit(1); }
    printf("  %-48s %12.1f ms (%d samples)\n", "closest-point index build", 1e3 * (bench_now() - t0),
           m->nf * density * density);
    double *q = malloc(3 * n * sizeof(double)), *dist = malloc(n * sizeof(double));
    for (size_t i = 0; i < 3 * n; i++) q[i] = pos[i] + 0.01 * (bench_rand(&s) - 0.5);
    for (int r = 0; r < reps; r++) {
        t0 = bench_now();
        hs_closest_query(cl, n, q, 0, faces, ab, NULL, dist);
        t[r] = (bench_now() - t0) / n;
    }
    bench_report("closest sample (k-d tree), no refinement", bench_median(t, reps), 1, "queries", 1e-6, ">= 1 M/s");
    size_t nr = n / 10;
    for (int r = 0; r < reps; r++) {
        t0 = bench_now();
        hs_closest_query(cl, nr, q, 1, faces, ab, NULL, dist);
        t[r] = (bench_now() - t0) / nr;
    }
    bench_report("closest point on the limit surface (refined)", bench_median(t, reps), 1, "queries", 0, "(info)");
    free(q); free(dist); free(off); free(idx); free(w); free(wa); free(wb);
    free(faces); free(ab); free(pos); free(da); free(db);
    hs_closest_destroy(cl);
    hs_surface_destroy(srf);
}

int main(int argc, char **argv) {
    int quick = argc > 1 && !strcmp(argv[1], "--quick");
    int reps = quick ? 3 : 7;
    bench_print_machine("bench_core");

    /* (a) posing */
    const int K = 8;
    hs_model *m = template_with_components(K);
    printf("model: %d vertices, %d faces, K = %d, %d pose DOFs\n", m->nv, m->nf, K, m->ndof);
    double beta[8] = {1, 0.5, -0.3, 0.2, 0.1, -0.4, 0.6, -0.2}, theta[HS__MAX_DOFS];
    unsigned long long s = 7;
    random_pose(m, &s, theta);
    double *P = malloc(sizeof(double) * 3 * m->nv), joints[75];
    int n_pose = quick ? 2000 : 20000;
    double t_pose[16];
    for (int r = 0; r < reps; r++) {
        double t0 = bench_now();
        for (int i = 0; i < n_pose; i++) {
            theta[7] = 0.001 * (i & 15); /* defeat caching of identical calls */
            hs_model_pose(m, beta, K, theta, m->ndof, P, 3 * (size_t)m->nv, joints, 75);
        }
        t_pose[r] = (bench_now() - t0) / n_pose;
    }
    bench_report("pose (shape + FK + LBS), whole mesh", bench_median(t_pose, reps), 1, "poses",
                 20e-6, "<= 20 us per pose");

    /* (b), (c): limit surface and closest points */
    bench_surface(m, P, quick, reps);

    free(P);
    hs_model_destroy(m);
    return 0;
}
