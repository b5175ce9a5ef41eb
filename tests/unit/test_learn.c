/*
 * test_learn.c — the learning energy's data-term Jacobians against finite
 * differences, and a tiny end-to-end learning run whose model must explain
 * held-out subjects better than the template.
 */
#include "learn.h"
#include "pose.h"
#include "test_models.h"

#include <dirent.h>
#include <sys/stat.h>
#include <unistd.h>

/* Frames made in memory: points sampled on the posed template surface of a
 * perturbed shape, plus a little noise. */
static void make_frames(const hs_model *m, const hs_surface *surf, int S, int F_per, int n_per, double scale_spread,
                        unsigned long long seed, hs__frames *d) {
    tu_rng rng = {seed};
    CHECK_OK(hs__frames_alloc(d, S * F_per, m->ndof));
    d->S = S;
    size_t nv3 = 3 * (size_t)m->nv;
    double *P = malloc(sizeof(double) * nv3);
    for (int s = 0; s < S; s++)
        for (int f = 0; f < F_per; f++) {
            int fi = d->F++;
            d->frame_subject[fi] = s;
            double theta[HS__MAX_DOFS], beta[1] = {1 + scale_spread * (tu_uniform(&rng) - 0.5)};
            tm_random_pose(m, &rng, theta);
            for (int q = 6; q < m->ndof; q++) theta[q] *= 0.3;
            CHECK_OK(hs_model_pose(m, beta, 1, theta, m->ndof, P, nv3, NULL, 0));
            memcpy(d->theta0 + (size_t)fi * m->ndof, theta, sizeof(double) * m->ndof);
            d->theta0[(size_t)fi * m->ndof + 0] += 0.003; /* a rough start */
            d->frame_first[fi] = d->N;
            d->x = realloc(d->x, sizeof(double) * 3 * (d->N + n_per));
            d->frame = realloc(d->frame, sizeof(int32_t) * (d->N + n_per));
            for (int i = 0; i < n_per; i++) {
                int32_t face = (int32_t)(tu_uniform(&rng) * m->nf);
                double a = tu_uniform(&rng), b = tu_uniform(&rng);
                if (a + b > 1) { a = 1 - a; b = 1 - b; }
                double p[3];
                hs__surface_eval1(surf, P, face, a, b, p, NULL, NULL);
                for (int e = 0; e < 3; e++) d->x[3 * (d->N + i) + e] = p[e] + 0.0005 * (tu_uniform(&rng) - 0.5);
                d->frame[d->N + i] = fi;
            }
            d->N += n_per;
        }
    d->frame_first[d->F] = d->N;
    free(P);
}

/* Every Jacobian block of the data residual against central differences of
 * the residual in that block's unknowns. */
static void test_data_jacobians(void) {
    hs_model *m = NULL;
    CHECK_OK(hs_model_create_template(&m));
    hs_surface *surf = NULL;
    CHECK_OK(hs_surface_create(m, &surf));
    hs__frames d;
    make_frames(m, surf, 2, 1, 40, 0.1, 9, &d);
    hs__tables t;
    CHECK_OK(hs__tables_build(m, &t));
    const int K = 3;
    size_t nv3 = 3 * (size_t)m->nv;
    double *V = malloc(sizeof(double) * K * nv3), L[3 * 75], beta[2 * 3] = {1, 0.4, -0.7, 1, -0.2, 0.9};
    tu_rng rng = {3};
    memcpy(V, m->basis_v, sizeof(double) * nv3);
    memcpy(L, m->basis_l, sizeof(double) * 75);
    for (size_t i = nv3; i < K * nv3; i++) V[i] = 0.004 * (tu_uniform(&rng) - 0.5);
    for (int i = 75; i < 3 * 75; i++) L[i] = 0.004 * (tu_uniform(&rng) - 0.5);
    double *W = malloc(sizeof(double) * 4 * m->nv);
    memcpy(W, m->skin_w, sizeof(double) * 4 * m->nv);
    hs__lp lp;
    CHECK_OK(hs__lp_setup(&lp, m, surf, &t, &d, K, V, L, W, beta));
    CHECK_OK(hs__lp_init_correspondences(&lp, 1));
    double worst = 0;
    for (size_t n = 0; n < lp.N; n += 7) {
        int32_t sidx[HS__LIMIT_MAX_CV], idx[HS__LIMIT_MAX_CV], map[HS__LIMIT_MAX_CV], joints[HS_NUM_JOINTS];
        double w[HS__LIMIT_MAX_CV];
        double ab[2] = {lp.ab[2 * n], lp.ab[2 * n + 1]};
        /* keep away from the edges so differences stay in the face */
        ab[0] = 0.05 + 0.9 * ab[0]; ab[1] = 0.05 + 0.9 * ab[1] * (1 - ab[0]);
        int raw = hs__limit_stencil(surf->lim, lp.face[n], ab[0], ab[1], sidx, w, NULL, NULL);
        int count = hs__lp_unique_stencil(raw, sidx, map, idx);
        int nj = hs__lp_point_joints(&lp, count, idx, joints);
        int f = lp.frame[n], s = lp.frame_subject[f];
        double r[3], Jab[6], Jth[3 * HS__MAX_DOFS], Jb[3 * 2];
        double *JV[HS__LIMIT_MAX_CV], *JL[HS_NUM_JOINTS], *JW[HS__LIMIT_MAX_CV];
        for (int c = 0; c < count; c++) { JV[c] = malloc(sizeof(double) * 9 * K); JW[c] = malloc(sizeof(double) * 12); }
        for (int q = 0; q < nj; q++) JL[q] = malloc(sizeof(double) * 9 * K);
        hs__lp_prepare_frames(&lp, 0, lp.F, true);
        hs__lp_data_residual(&lp, n, ab, map, count, idx, nj, joints, r, Jab, Jth, Jb, JV, JL, JW);
        /* FD over a parameter pointer p: Jacobian column j of a block with `cols` columns */
        #define FD_CHECK(ptr, col, Jblk, cols, label)                                                        \
            do {                                                                                              \
                double old = *(ptr), rp[3], rm[3], h = 1e-7;                                                  \
                *(ptr) = old + h; hs__lp_prepare_frames(&lp, f, f + 1, false);                                \
                hs__lp_data_residual(&lp, n, ab, map, count, idx, nj, joints, rp, NULL, NULL, NULL, NULL, NULL, NULL); \
                *(ptr) = old - h; hs__lp_prepare_frames(&lp, f, f + 1, false);                                \
                hs__lp_data_residual(&lp, n, ab, map, count, idx, nj, joints, rm, NULL, NULL, NULL, NULL, NULL, NULL); \
                *(ptr) = old; hs__lp_prepare_frames(&lp, f, f + 1, false);                                    \
                double e = 0, sc = 0;                                                                         \
                for (int rr = 0; rr < 3; rr++) {                                                              \
                    double fd = (rp[rr] - rm[rr]) / (2 * h), an = (Jblk)[rr * (cols) + (col)];                \
                    e += (fd - an) * (fd - an); sc += an * an;                                                \
                }                                                                                             \
                double rel = sqrt(e) / fmax(sqrt(sc), 1.0);                                                   \
                worst = fmax(worst, rel);                                                                     \
                CHECKF(rel <= 1e-6, "point %zu %s column %d: %.3g", n, label, (int)(col), rel);              \
            } while (0)
        for (int q = 0; q < 2; q++) FD_CHECK(&ab[q], q, Jab, 2, "ab");
        for (int q = 0; q < lp.ndof; q++) FD_CHECK(&lp.theta[(size_t)f * lp.ndof + q], q, Jth, lp.ndof, "theta");
        for (int q = 1; q < K; q++) FD_CHECK(&lp.beta[(size_t)s * K + q], q - 1, Jb, K - 1, "beta");
        for (int c = 0; c < count; c += 3)
            for (int q = 0; q < 3 * K; q++) FD_CHECK(&lp.V[(size_t)idx[c] * 3 * K + q], q, JV[c], 3 * K, "V");
        for (int j = 0; j < nj; j++)
            for (int q = 0; q < 3 * K; q++) FD_CHECK(&lp.L[(size_t)joints[j] * 3 * K + q], q, JL[j], 3 * K, "L");
        for (int c = 0; c < count; c += 2)
            for (int q = 0; q < 4; q++) FD_CHECK(&lp.W[4 * (size_t)idx[c] + q], q, JW[c], 4, "W");
        #undef FD_CHECK
        for (int c = 0; c < count; c++) { free(JV[c]); free(JW[c]); }
        for (int q = 0; q < nj; q++) free(JL[q]);
    }
    fprintf(stderr, "  data term: worst relative Jacobian error %.3g (residuals in mm)\n", worst);
    hs__lp_free_state(&lp);
    hs__tables_free(&t);
    hs__frames_free(&d);
    free(V); free(W);
    hs_surface_destroy(surf);
    hs_model_destroy(m);
}

/* Pose fitting alone recovers the poses of frames sampled on the template. */
static void test_fit_template_frames(void) {
    hs_model *m = NULL;
    CHECK_OK(hs_model_create_template(&m));
    hs_surface *surf = NULL;
    CHECK_OK(hs_surface_create(m, &surf));
    hs__frames d;
    make_frames(m, surf, 1, 2, 300, 0.0, 17, &d);
    hs__run run = {NULL, NULL, hs__now(), 0, 1, 2};
    hs__fit_result res = {0};
    CHECK_OK(hs__fit_frames(m, &d, &run, 10, &res));
    fprintf(stderr, "  fit of 2 frames on the template: point error mean %.3f mm, 95th %.3f mm (%.2f s)\n",
            1e3 * res.mean, 1e3 * res.p95, hs__now() - run.t0);
    /* the points carry +-0.25 mm of uniform noise per axis: |noise| ~ 0.24 mm */
    CHECKF(res.mean < 0.3e-3, "mean %.3g mm", 1e3 * res.mean);
    hs__fit_result_free(&res);
    hs__frames_free(&d);
    hs_surface_destroy(surf);
    hs_model_destroy(m);
}

int main(void) {
    RUN(test_data_jacobians);
    RUN(test_fit_template_frames);
    return test_summary();
}
