#define _DEFAULT_SOURCE /* mkdtemp */
/*
 * test_learn.c — the learning energy's data-term Jacobians against finite
 * differences, and a tiny end-to-end learning run whose model must explain
 * held-out subjects better than the template.
 */
#include "evaluate.h"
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

/* The set-up several tests share: the template, its limit surface and
 * frames made on it (make_frames's arguments). */
typedef struct { hs_model *m; hs_surface *surf; hs__frames d; } tmpl_frames;

static void tmpl_frames_make(tmpl_frames *t, int S, int F_per, int n_per, double scale_spread,
                             unsigned long long seed) {
    memset(t, 0, sizeof *t);
    CHECK_OK(hs_model_create_template(&t->m));
    CHECK_OK(hs_surface_create(t->m, &t->surf));
    make_frames(t->m, t->surf, S, F_per, n_per, scale_spread, seed, &t->d);
}

static void tmpl_frames_free(tmpl_frames *t) {
    hs__frames_free(&t->d);
    hs_surface_destroy(t->surf);
    hs_model_destroy(t->m);
}

/* Every Jacobian block of the data residual against central differences of
 * the residual in that block's unknowns. With
 * normalize (learning with free skin weights) the frames are posed with
 * each vertex's weights divided by their sum, and the weights are perturbed
 * so that they do not sum to one. */
static void check_data_jacobians(int normalize) {
    tmpl_frames tf;
    tmpl_frames_make(&tf, 2, 1, 40, 0.1, 9);
    hs_model *m = tf.m;
    hs_surface *surf = tf.surf;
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
    if (normalize)
        for (int i = 0; i < 4 * m->nv; i++)
            if (W[i] > 0) W[i] *= 0.9 + 0.2 * tu_uniform(&rng);
    hs__lp lp;
    CHECK_OK(hs__lp_setup(&lp, m, surf, &t, &tf.d, K, V, L, W, beta));
    lp.normalize_w = normalize;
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
    fprintf(stderr, "  data term%s: worst relative Jacobian error %.3g (residuals in mm)\n",
            normalize ? ", skin weights normalized" : "", worst);
    hs__lp_free_state(&lp);
    hs__tables_free(&t);
    free(V); free(W);
    tmpl_frames_free(&tf);
}

static void test_data_jacobians(void) {
    check_data_jacobians(0);
    check_data_jacobians(1);
}

/* The template at rest as one frame's model (the wrist at wrist_z along
 * the view axis), its limit surface, posed mesh P and tables; the test
 * fills in the frame's points. */
typedef struct trim_fixture {
    hs_model *m;
    hs_surface *surf;
    hs__frames d;
    double *P;
    hs__tables t;
} trim_fixture;

static void trim_fixture_open(trim_fixture *x, double wrist_z, size_t max_points) {
    memset(x, 0, sizeof *x);
    CHECK_OK(hs_model_create_template(&x->m));
    CHECK_OK(hs_surface_create(x->m, &x->surf));
    CHECK_OK(hs__frames_alloc(&x->d, 1, x->m->ndof));
    x->d.S = 1;
    x->d.F = 1;
    x->d.theta0[2] = wrist_z;
    const size_t nv3 = 3 * (size_t)x->m->nv;
    const double beta[1] = {1};
    x->P = malloc(sizeof(double) * nv3);
    CHECK_OK(hs_model_pose(x->m, beta, 1, x->d.theta0, x->m->ndof, x->P, nv3, NULL, 0));
    x->d.x = malloc(sizeof(double) * 3 * max_points);
    x->d.frame = calloc(max_points, sizeof(int32_t));
    CHECK_OK(hs__tables_build(x->m, &x->t));
}

static void trim_fixture_close(trim_fixture *x) {
    hs__tables_free(&x->t);
    hs__frames_free(&x->d);
    hs_surface_destroy(x->surf);
    free(x->P);
    hs_model_destroy(x->m);
}

/* Points past the model's open boundary (a forearm behind the wrist
 * opening) are weighed out when the correspondences are re-anchored; points
 * on the surface are not. */
static void test_boundary_trim(void) {
    trim_fixture x;
    const int on = 400, off = 40;
    trim_fixture_open(&x, 0.0, (size_t)(on + off)); /* the rest pose */
    const hs_model *m = x.m;
    hs__frames *d = &x.d;
    tu_rng rng = {21};
    for (int i = 0; i < on; i++) {
        int32_t face = (int32_t)(tu_uniform(&rng) * m->nf);
        double a = tu_uniform(&rng), b = tu_uniform(&rng);
        if (a + b > 1) { a = 1 - a; b = 1 - b; }
        a = 1.0 / 3 + 0.9 * (a - 1.0 / 3); /* off the edges */
        b = 1.0 / 3 + 0.9 * (b - 1.0 / 3);
        hs__surface_eval1(x.surf, x.P, face, a, b, &d->x[3 * i], NULL, NULL);
    }
    for (int i = 0; i < off; i++) { /* a forearm: 2-5 cm behind the wrist opening (y = -2 cm) */
        double *p = &d->x[3 * (on + i)];
        const double t = 6.283185307 * tu_uniform(&rng);
        p[0] = 0.02 * cos(t);
        p[1] = -0.04 - 0.03 * tu_uniform(&rng);
        p[2] = 0.012 * sin(t);
    }
    d->N = (size_t)(on + off);
    d->frame_first[1] = d->N;
    const double beta[1] = {1};
    hs__lp lp;
    CHECK_OK(hs__lp_setup(&lp, m, x.surf, &x.t, d, 1, m->basis_v, m->basis_l, m->skin_w, beta));
    lp.trim_boundary = 1;
    CHECK_OK(hs__lp_init_correspondences(&lp, 1));
    hs__lp_reanchor(&lp, 1);
    CHECK(lp.point_weight == lp.trim_weight && lp.trim_weight);
    int on_cut = 0, off_kept = 0;
    for (int i = 0; i < on; i++) on_cut += lp.trim_weight[i] == 0.0;
    for (int i = on; i < on + off; i++) off_kept += lp.trim_weight[i] != 0.0;
    fprintf(stderr, "  trimmed %zu: %d of %d surface points, %d of %d forearm points kept\n", lp.num_trimmed, on_cut,
            on, off_kept, off);
    CHECKF(on_cut == 0 && off_kept == 0, "%d surface points trimmed, %d forearm points kept", on_cut, off_kept);
    hs__lp_free_state(&lp);
    CHECK(lp.trim_weight == NULL && lp.point_weight == NULL);
    trim_fixture_close(&x);
}

/* A depth camera sees only surface that faces it: a one-view frame's points
 * matched to the surface's far side are weighed out when the correspondences
 * are re-anchored, those on its near side are not, and a frame that may
 * hold several views (a PLY cloud, one_view 0) keeps them all. The hand
 * lies 0.5 m in front of the camera at the origin, points on its limit
 * surface: where the outward normal faces the camera (cos > 0.3 with the
 * ray towards it), and where it faces away (cos < -0.3). */
static void test_far_side_trim(void) {
    enum { NEAR = 300, FAR = 100 };
    trim_fixture x;
    trim_fixture_open(&x, 0.5, NEAR + FAR); /* the wrist 0.5 m along the view axis */
    const hs_model *m = x.m;
    hs__frames *d = &x.d;
    tu_rng rng = {23};
    int near = 0, far = 0;
    for (int tries = 0; (near < NEAR || far < FAR) && tries < 100000; tries++) {
        int32_t face = (int32_t)(tu_uniform(&rng) * m->nf);
        double a = tu_uniform(&rng), b = tu_uniform(&rng), p[3], da[3], db[3], n[3];
        if (a + b > 1) { a = 1 - a; b = 1 - b; }
        a = 1.0 / 3 + 0.9 * (a - 1.0 / 3);
        b = 1.0 / 3 + 0.9 * (b - 1.0 / 3);
        hs__surface_eval1(x.surf, x.P, face, a, b, p, da, db);
        hs__v3_cross(da, db, n);
        const double c = -hs__v3_dot(n, p) / (hs__v3_norm(n) * hs__v3_norm(p)); /* > 0: faces the camera */
        if (c > 0.3 && near < NEAR) memcpy(&d->x[3 * near++], p, sizeof p);
        else if (c < -0.3 && far < FAR) memcpy(&d->x[3 * (NEAR + far++)], p, sizeof p);
    }
    CHECKF(near == NEAR && far == FAR, "sampled %d near and %d far points", near, far);
    d->N = NEAR + FAR;
    d->frame_first[1] = d->N;
    const double beta[1] = {1};
    for (int one_view = 1; one_view >= 0; one_view--) {
        d->one_view[0] = (int8_t)one_view;
        hs__lp lp;
        CHECK_OK(hs__lp_setup(&lp, m, x.surf, &x.t, d, 1, m->basis_v, m->basis_l, m->skin_w, beta));
        CHECK_OK(hs__lp_init_correspondences(&lp, 1));
        hs__lp_reanchor(&lp, 1);
        CHECK(lp.point_weight == lp.trim_weight && lp.trim_weight);
        int near_cut = 0, far_cut = 0;
        for (int i = 0; i < NEAR; i++) near_cut += lp.trim_weight[i] == 0.0;
        for (int i = NEAR; i < NEAR + FAR; i++) far_cut += lp.trim_weight[i] == 0.0;
        fprintf(stderr, "  one view %d: %d of %d near-side and %d of %d far-side points trimmed\n", one_view,
                near_cut, NEAR, far_cut, FAR);
        CHECKF(near_cut == 0 && far_cut == (one_view ? FAR : 0), "one view %d: %d near, %d far points trimmed",
               one_view, near_cut, far_cut);
        hs__lp_free_state(&lp);
    }
    trim_fixture_close(&x);
}

/* Pose fitting alone recovers the poses of frames sampled on the template. */
static void test_fit_template_frames(void) {
    tmpl_frames tf;
    tmpl_frames_make(&tf, 1, 2, 300, 0.0, 17);
    hs__run run = {NULL, NULL, hs__now(), 0, 1, 2, 0, 0, 0};
    hs__fit_result res = {0};
    CHECK_OK(hs__fit_frames(tf.m, &tf.d, &run, 10, 1.0, &res));
    fprintf(stderr, "  fit of 2 frames on the template: point error mean %.3f mm, 95th %.3f mm (%.2f s)\n",
            1e3 * res.mean, 1e3 * res.p95, hs__now() - run.t0);
    /* the points carry +-0.25 mm of uniform noise per axis: |noise| ~ 0.24 mm */
    CHECKF(res.mean < 0.3e-3, "mean %.3g mm", 1e3 * res.mean);
    hs__fit_result_free(&res);
    tmpl_frames_free(&tf);
}

static char tmp_root[256];


static double true_surface_error(const hs_model *model, const hs_model *tmpl, const char *dataset) {
    hs_dataset *ds = NULL;
    CHECK_OK(hs_dataset_open(dataset, &ds));
    if (!ds) return NAN;
    hs_surface *surf = NULL;
    CHECK_OK(hs_surface_create(model, &surf));
    double sum = 0;
    size_t cnt = 0;
    for (int s = 0; s < hs_dataset_num_subjects(ds); s++) {
        hs__frames d;
        CHECK_OK(hs__frames_alloc(&d, 1, model->ndof));
        d.S = 1;
        CHECK_OK(hs__frames_add_file(&d, tmpl, hs_dataset_frame_path(ds, s, 0), 0, 300));
        hs__run run = {NULL, NULL, hs__now(), 0, 1, 2, 0, 0, 0};
        hs__fit_result res = {0};
        CHECK_OK(hs__fit_frames(model, &d, &run, 8, 1.0, &res));
        hs__cloud gt;
        CHECK_OK(hs__true_surface_points(hs_dataset_frame_path(ds, s, 0), &gt));
        double *e = malloc(sizeof(double) * gt.n);
        CHECK_OK(hs__surface_distances(surf, res.P, 3 * (size_t)model->nv, gt.xyz, gt.n, e));
        for (size_t i = 0; i < gt.n; i++) sum += e[i];
        cnt += gt.n;
        free(e);
        hs__cloud_free(&gt);
        hs__fit_result_free(&res);
        hs__frames_free(&d);
    }
    hs_surface_destroy(surf);
    hs_dataset_destroy(ds);
    return sum / (double)cnt;
}

/* Learn a tiny problem end to end (synthetic subjects, complete clean
 * scans), then personalize held-out subjects: the learned model must fit
 * their true surfaces better than the template with a global scale. The
 * model also survives save -> load -> save byte for byte. 500 points per
 * training frame: since re-anchoring looks far correspondences up again
 * (learn_problem.h, corr_fallback) the template baseline's held-out fits
 * reach 0.862 mm, and a model learned from 200 points per frame no longer
 * beats it (0.872; before, 1.169 against 1.253); from 500, 0.811. */
static void test_learn_end_to_end(void) {
    snprintf(tmp_root, sizeof tmp_root, "/tmp/hs_test_learn_XXXXXX");
    if (!mkdtemp(tmp_root)) { CHECK(0); return; }
    char train[300], test[300];
    snprintf(train, sizeof train, "%s/train", tmp_root);
    snprintf(test, sizeof test, "%s/test", tmp_root);
    hs_synth_options o = tu_synth_options(8, 2);
    o.seed = 5;
    o.clean = 1;
    o.full_visibility = 1;
    o.full_points = 3000;
    CHECK_OK(hs_synth_dataset(train, &o, NULL, NULL));
    o.subjects = 3;
    o.frames_per_subject = 1;
    o.first_subject = 1000;
    CHECK_OK(hs_synth_dataset(test, &o, NULL, NULL));
    hs_model *tmpl = NULL;
    CHECK_OK(hs_model_create_template(&tmpl));
    hs_dataset *ds = NULL;
    CHECK_OK(hs_dataset_open(train, &ds));
    hs__frames d;
    CHECK_OK(hs__frames_load_dataset(ds, tmpl, 500, NULL, NULL, hs__now(), &d));
    hs_learn_options lo;
    memset(&lo, 0, sizeof lo);
    lo.size = sizeof lo;
    lo.components = 3;
    lo.rounds = 2;
    lo.iterations = 6;
    hs__run run = {NULL, NULL, hs__now(), 0, 1, 2, 0, 0, 0};
    hs_model *learned = NULL, *base = NULL;
    hs__learn_report rep;
    CHECK_OK(hs__learn_frames(tmpl, &d, &lo, &run, &learned, &rep));
    free(rep.theta);
    free(rep.beta);
    lo.method = HS_LEARN_TEMPLATE;
    CHECK_OK(hs__learn_frames(tmpl, &d, &lo, &run, &base, NULL));
    if (learned && base) {
        double e_learned = true_surface_error(learned, tmpl, test), e_base = true_surface_error(base, tmpl, test);
        fprintf(stderr, "  training points: %.3f mm on the template, %.3f mm on the learned model\n",
                1e3 * rep.template_error, 1e3 * rep.train_error);
        fprintf(stderr, "  held-out true surface to fit: learned %.3f mm, template + scale %.3f mm\n", 1e3 * e_learned,
                1e3 * e_base);
        CHECK(rep.train_error < rep.template_error);
        CHECKF(e_learned < e_base, "learned %.3f mm is not better than the template's %.3f mm", 1e3 * e_learned,
               1e3 * e_base);
        /* the learned pose prior: over every joint DOF, its mean the training
         * poses' (the template baseline learns none) */
        CHECK(hs_model_pose_prior_dofs(learned) == learned->ndof - 6 && hs_model_pose_prior_dofs(base) == 0);
        if (learned->pose_n > 0) {
            const int pn = learned->pose_n;
            double mean_sd = 0;
            for (int i = 0; i < pn; i++) {
                const hs__dof *q = &learned->dofs[6 + i];
                CHECKF(learned->pose_mean[i] >= q->lower - 0.2 && learned->pose_mean[i] <= q->upper + 0.2,
                       "prior mean of %s: %.3f outside [%.3f, %.3f]", q->name, learned->pose_mean[i], q->lower,
                       q->upper);
                mean_sd += sqrt(learned->pose_cov[(size_t)i * pn + i]) / pn;
            }
            CHECKF(mean_sd > 0.035 && mean_sd < 0.8, "prior standard deviation %.3f rad on average", mean_sd);
        }
        /* the joint stage's modes in PCA's form: the training subjects' beta
         * have unit spread per mode, the largest mode first */
        double sig[3] = {0};
        CHECK_OK(hs_model_get_beta_sigma(learned, sig, 3));
        CHECKF(sig[0] == 0 && fabs(sig[1] - 1) < 1e-9 && fabs(sig[2] - 1) < 1e-9, "beta sigma %g %g %g", sig[0],
               sig[1], sig[2]);
        const size_t nv3 = 3 * (size_t)learned->nv;
        double n1s = 0, n2s = 0;
        for (size_t q = 0; q < nv3; q++) {
            n1s += learned->basis_v[nv3 + q] * learned->basis_v[nv3 + q];
            n2s += learned->basis_v[2 * nv3 + q] * learned->basis_v[2 * nv3 + q];
        }
        for (int q = 0; q < 75; q++) {
            n1s += learned->basis_l[75 + q] * learned->basis_l[75 + q];
            n2s += learned->basis_l[150 + q] * learned->basis_l[150 + q];
        }
        CHECKF(n1s >= n2s, "mode 1 (%.3g) is smaller than mode 2 (%.3g)", sqrt(n1s), sqrt(n2s));
        /* save -> load -> save is byte-identical */
        size_t n1 = 0, n2 = 0;
        hs_model_save_memory(learned, NULL, 0, &n1);
        unsigned char *b1 = malloc(n1), *b2 = malloc(n1);
        CHECK_OK(hs_model_save_memory(learned, b1, n1, &n1));
        hs_model *back = NULL;
        CHECK_OK(hs_model_load_memory(b1, n1, &back));
        CHECK_OK(hs_model_save_memory(back, b2, n1, &n2));
        CHECK(n1 == n2 && memcmp(b1, b2, n1) == 0);
        hs_model_destroy(back);
        free(b1); free(b2);
    }
    hs_model_destroy(learned);
    hs_model_destroy(base);
    hs__frames_free(&d);
    hs_dataset_destroy(ds);
    hs_model_destroy(tmpl);
    tu_rm_rf(tmp_root);
}

/* Learning the skin weights too (learn_weights): the model stores them as
 * an exact partition of unity, and the training frames posed by the saved
 * model, with learning's own beta and poses, are explained as well as
 * learning said they were (it once optimized weights that did not sum to
 * one, which the model's renormalization then undid). */
static void test_learn_skin_weights(void) {
    tmpl_frames tf;
    tmpl_frames_make(&tf, 4, 2, 1500, 0.15, 21);
    const hs_model *tmpl = tf.m;
    hs_learn_options lo;
    memset(&lo, 0, sizeof lo);
    lo.size = sizeof lo;
    lo.components = 2;
    lo.iterations = 6;
    lo.learn_weights = 1;
    hs__run run = {NULL, NULL, hs__now(), 0, 1, 2, 0, 0, 0};
    hs_model *learned = NULL;
    hs__learn_report rep;
    memset(&rep, 0, sizeof rep);
    CHECK_OK(hs__learn_frames(tmpl, &tf.d, &lo, &run, &learned, &rep));
    if (learned && rep.theta && rep.beta) {
        double worst_sum = 0, changed = 0;
        int negative = 0;
        for (int i = 0; i < learned->nv; i++) {
            double sum = 0;
            for (int s = 0; s < HS_MAX_INFLUENCES; s++) {
                const double w = learned->skin_w[HS_MAX_INFLUENCES * i + s];
                negative += w < 0;
                sum += w;
                changed = fmax(changed, fabs(w - tmpl->skin_w[HS_MAX_INFLUENCES * i + s]));
            }
            worst_sum = fmax(worst_sum, fabs(sum - 1));
        }
        fprintf(stderr, "  learned skin weights: largest change %.3f, worst |sum - 1| %.2g\n", changed, worst_sum);
        CHECK(negative == 0);
        CHECKF(worst_sum < 1e-12, "skin weights sum to 1 within %.3g", worst_sum);
        CHECKF(changed > 1e-4, "the skin weights did not move (largest change %.3g)", changed);
        /* the saved model posed with learning's beta and poses */
        hs__tables t;
        CHECK_OK(hs__tables_build(learned, &t));
        hs_surface *ls = NULL;
        CHECK_OK(hs_surface_create(learned, &ls));
        hs__lp lp;
        CHECK_OK(hs__lp_setup(&lp, learned, ls, &t, &tf.d, learned->K, learned->basis_v, learned->basis_l,
                              learned->skin_w, rep.beta));
        memcpy(lp.theta, rep.theta, sizeof(double) * (size_t)tf.d.F * learned->ndof);
        CHECK_OK(hs__lp_init_correspondences(&lp, 1));
        double mean, median, p95;
        hs__lp_point_errors(&lp, &mean, &median, &p95);
        fprintf(stderr, "  training points: %.4f mm as learned, %.4f mm posed by the saved model\n",
                1e3 * rep.train_error, 1e3 * mean);
        CHECKF(mean <= 1.01 * rep.train_error + 1e-6, "the saved model explains the training points %.4f mm, learning "
               "said %.4f mm", 1e3 * mean, 1e3 * rep.train_error);
        hs__lp_free_state(&lp);
        hs_surface_destroy(ls);
        hs__tables_free(&t);
    }
    free(rep.theta);
    free(rep.beta);
    hs_model_destroy(learned);
    tmpl_frames_free(&tf);
}

/* Bad arguments and options of the public hs_learn are refused, with a
 * message, before any work. */
static void test_learn_arguments(void) {
    char dir[256];
    snprintf(dir, sizeof dir, "/tmp/hs_test_learn_args_XXXXXX");
    if (!mkdtemp(dir)) { CHECK(0); return; }
    char one[300];
    snprintf(one, sizeof one, "%s/one", dir);
    hs_synth_options so = tu_synth_options(1, 1);
    CHECK_OK(hs_synth_dataset(one, &so, NULL, NULL));
    hs_dataset *ds = NULL;
    CHECK_OK(hs_dataset_open(one, &ds));
    hs_model *m = NULL;
    hs_learn_options o;
    memset(&o, 0, sizeof o);
    o.size = sizeof o;
    CHECK_ERR(hs_learn(NULL, &o, NULL, NULL, &m), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_learn(ds, &o, NULL, NULL, NULL), HS_ERR_INVALID_ARGUMENT);
    o.size = 4;
    CHECK_ERR(hs_learn(ds, &o, NULL, NULL, &m), HS_ERR_INVALID_ARGUMENT);
    o.size = sizeof o;
    struct { int *field; int value; const char *name; } bad[] = {
        {&o.components, 65, "components"}, {&o.components, -1, "components"}, {&o.method, 7, "method"},
        {&o.max_points, 5, "max_points"}, {&o.iterations, 5000, "iterations"}, {&o.rounds, -2, "rounds"},
        {&o.threads, 100, "threads"}};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        int keep = *bad[i].field;
        *bad[i].field = bad[i].value;
        CHECK_ERR(hs_learn(ds, &o, NULL, NULL, &m), HS_ERR_OUT_OF_RANGE);
        CHECKF(strstr(hs_last_error(), bad[i].name) != NULL, "message '%s' does not name %s", hs_last_error(),
               bad[i].name);
        *bad[i].field = keep;
    }
    o.robust_scale = -1;
    CHECK_ERR(hs_learn(ds, &o, NULL, NULL, &m), HS_ERR_OUT_OF_RANGE);
    o.robust_scale = 0;
    o.smoothness = -3;
    CHECK_ERR(hs_learn(ds, &o, NULL, NULL, &m), HS_ERR_OUT_OF_RANGE);
    o.smoothness = 0;
    /* one subject cannot make a shape space */
    CHECK_ERR(hs_learn(ds, &o, NULL, NULL, &m), HS_ERR_INVALID_ARGUMENT);
    CHECK(strstr(hs_last_error(), "2 subjects") != NULL);
    CHECK(m == NULL);
    hs_dataset_destroy(ds);
    tu_rm_rf(dir);
}

/* The metadata's "smoothness" (the shape regularizers' scale learning used),
 * or -1. */
static double meta_smoothness(const hs_model *m) {
    const char *p = m ? strstr(hs_model_metadata(m), "\"smoothness\": ") : NULL;
    return p ? strtod(p + 14, NULL) : -1;
}

/* Noise-adaptive regularization: with the smoothness left at 0, learning
 * keeps the tuned weights on scans with the default sensor noise and scales
 * them up on noisier ones (by the squared ratio of the completed subjects'
 * residuals, docs/learning.md); an explicit smoothness is used as given. */
static void test_learn_noise_adaptive(void) {
    char root[64], dir[128];
    snprintf(root, sizeof root, "/tmp/hs_test_noise_XXXXXX");
    if (!mkdtemp(root)) { CHECK(0); return; }
    hs_model *tmpl = NULL;
    CHECK_OK(hs_model_create_template(&tmpl));
    double used[3] = {-1, -1, -1};
    for (int run = 0; run < 3; run++) {
        hs_synth_options so = tu_synth_options(3, 2);
        so.seed = 11;
        so.depth_noise = run == 0 ? 1.0 : 3.0;
        snprintf(dir, sizeof dir, "%s/noise%g", root, so.depth_noise);
        if (run < 2) CHECK_OK(hs_synth_dataset(dir, &so, NULL, NULL)); /* run 2: run 1's frames */
        hs_dataset *ds = NULL;
        hs__frames d;
        memset(&d, 0, sizeof d);
        CHECK_OK(hs_dataset_open(dir, &ds));
        CHECK_OK(hs__frames_load_dataset(ds, tmpl, 300, NULL, NULL, hs__now(), &d));
        hs_learn_options lo;
        memset(&lo, 0, sizeof lo);
        lo.size = sizeof lo;
        lo.components = 2;
        lo.method = HS_LEARN_PCA;
        lo.iterations = 4;
        if (run == 2) lo.smoothness = 1; /* given: kept */
        hs__run r = {NULL, NULL, hs__now(), 0, 1, 2, 0, 0, 0};
        hs_model *m = NULL;
        CHECK_OK(hs__learn_frames(tmpl, &d, &lo, &r, &m, NULL));
        used[run] = meta_smoothness(m);
        fprintf(stderr, "  depth noise x%g, smoothness %s: learned with %g (%s)\n", so.depth_noise,
                run == 2 ? "1" : "auto", used[run], m ? hs_model_metadata(m) : "-");
        hs_model_destroy(m);
        hs__frames_free(&d);
        hs_dataset_destroy(ds);
    }
    CHECKF(used[0] == 1, "default noise: smoothness %g, expected the tuned 1", used[0]);
    CHECKF(used[1] > 2, "three times the noise: smoothness %g, expected more than 2", used[1]);
    CHECKF(used[2] == 1, "an explicit smoothness of 1 became %g", used[2]);
    hs_model_destroy(tmpl);
    tu_rm_rf(root);
}

/* Learning is reproducible: the same data and options give a byte-identical
 * model file at any thread count, however the heap is laid out. Ceres
 * orders a Schur group's parameter blocks by address, so unknowns in
 * separate allocations made every step's rounding, and the model, depend on
 * where malloc put them; and Ceres' own threads sum in the order they run.
 * Here the first run learns on one thread, the second on two with a
 * fragmented heap. */
static void test_learn_deterministic(void) {
    char root[64];
    snprintf(root, sizeof root, "/tmp/hs_test_det_XXXXXX");
    if (!mkdtemp(root)) { CHECK(0); return; }
    hs_synth_options so = tu_synth_options(3, 2);
    so.seed = 21;
    CHECK_OK(hs_synth_dataset(root, &so, NULL, NULL));
    hs_dataset *ds = NULL;
    CHECK_OK(hs_dataset_open(root, &ds));
    hs_learn_options lo;
    memset(&lo, 0, sizeof lo);
    lo.size = sizeof lo;
    lo.components = 2;
    lo.max_points = 200;
    lo.iterations = 4;
    unsigned char *file[2] = {NULL, NULL};
    size_t size[2] = {0, 0};
    void *hole[64] = {NULL};
    for (int run = 0; run < 2; run++) {
        if (run == 1) /* blocks of many sizes, every other one freed: a different layout */
            for (int i = 0; i < 64; i++) hole[i] = malloc(1000 + 7919 * (size_t)i);
        for (int i = 0; run == 1 && i < 64; i += 2) { free(hole[i]); hole[i] = NULL; }
        hs_model *m = NULL;
        lo.threads = 1 + run;
        CHECK_OK(hs_learn(ds, &lo, NULL, NULL, &m));
        if (m) {
            hs_model_save_memory(m, NULL, 0, &size[run]);
            file[run] = malloc(size[run]);
            CHECK_OK(hs_model_save_memory(m, file[run], size[run], &size[run]));
        }
        hs_model_destroy(m);
    }
    for (int i = 0; i < 64; i++) free(hole[i]);
    size_t differ = 0;
    if (file[0] && file[1] && size[0] == size[1])
        for (size_t q = 0; q < size[0]; q++) differ += file[0][q] != file[1][q];
    CHECKF(size[0] == size[1] && size[0] > 0 && differ == 0, "two learns of the same data (1 and 2 threads): %zu / %zu bytes, %zu differ",
           size[0], size[1], differ);
    free(file[0]);
    free(file[1]);
    hs_dataset_destroy(ds);
    tu_rm_rf(root);
}

int main(void) {
    RUN(test_learn_arguments);
    RUN(test_data_jacobians);
    RUN(test_boundary_trim);
    RUN(test_far_side_trim);
    RUN(test_fit_template_frames);
    RUN(test_learn_end_to_end);
    RUN(test_learn_skin_weights);
    RUN(test_learn_noise_adaptive);
    RUN(test_learn_deterministic);
    return test_summary();
}
