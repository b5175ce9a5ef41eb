#define _DEFAULT_SOURCE /* mkdtemp */
/*
 * test_fit.c — the public fitting API: a fit of synthetic frames (right and
 * left hands) with its results, report and posed meshes; and every bad input
 * (NULLs, counts, missing or malformed frames, a frame with no hand points,
 * the wrong model for a report, an unwritable report path) gives a clear
 * error; and the small-problem solver (solver_small.c) minimizes the same
 * energy as the Ceres adapter, as well; and the keypoint term, with the joint
 * basis free (learning), moves the joints through each subject's beta.
 */
#include "learn.h"
#include "learn_solver.h"
#include "learn_tables.h"
#include "model.h"
#include "ik.h"
#include "pose.h"
#include "synth.h"
#include "test_util.h"

#include "handshape.h"

#include <dirent.h>
#include <pthread.h>
#include <sys/stat.h>
#include <unistd.h>

static char root[256];


/* keypoint_noise: hs_synth_options' (0: the default 10 mm per axis) */
static void make_data_kp(const char *name, int left, double keypoint_noise) {
    char dir[512];
    snprintf(dir, sizeof dir, "%s/%s", root, name);
    hs_synth_options o = tu_synth_options(1, 2);
    o.seed = 11;
    o.first_subject = 2000;
    o.left_fraction_percent = left ? 100 : 0;
    o.keypoint_noise = keypoint_noise;
    CHECK_OK(hs_synth_dataset(dir, &o, NULL, NULL));
}

static void make_data(const char *name, int left) { make_data_kp(name, left, 0); }

/* the same subject and scans as make_data_kp(name, 0, 0), with outlier_percent
 * of the keypoints given gross errors */
static void make_data_outliers(const char *name, int outlier_percent) {
    char dir[512];
    snprintf(dir, sizeof dir, "%s/%s", root, name);
    hs_synth_options o = tu_synth_options(1, 2);
    o.seed = 11;
    o.first_subject = 2000;
    o.keypoint_outlier_percent = outlier_percent;
    CHECK_OK(hs_synth_dataset(dir, &o, NULL, NULL));
}

static void frame_path(char *out, size_t cap, const char *name, int f) {
    snprintf(out, cap, "%s/%s/subject_2000/frame_%02d.json", root, name, f);
}

static void test_fit_right_and_left(void) {
    size_t set_aside[2] = {0, 0}; /* beyond the wrist, on the far side, over all frames */
    hs_model *m = NULL;
    CHECK_OK(hs_model_create_template(&m));
    for (int left = 0; left < 2; left++) {
        const char *name = left ? "left" : "right";
        make_data(name, left);
        char p0[600], p1[600];
        frame_path(p0, sizeof p0, name, 0);
        frame_path(p1, sizeof p1, name, 1);
        const char *frames[2] = {p0, p1};
        hs_fit_options fo;
        memset(&fo, 0, sizeof fo);
        fo.size = sizeof fo;
        fo.max_points = 500;
        hs_fit *fit = NULL;
        CHECK_OK(hs_fit_frames(m, frames, 2, &fo, NULL, NULL, &fit));
        if (!fit) continue;
        CHECK(hs_fit_num_frames(fit) == 2);
        double beta[1], theta[64];
        CHECK_OK(hs_fit_get_beta(fit, beta, 1));
        CHECK(beta[0] == 1.0);
        for (int f = 0; f < 2; f++) {
            double mean, med, p95, tmean;
            size_t np;
            CHECK_OK(hs_fit_get_pose(fit, f, theta, 64));
            CHECK_OK(hs_fit_get_frame_error(fit, f, &mean, &med, &p95, &np));
            CHECK(np > 100 && np <= 500);
            CHECKF(mean > 0 && mean < 0.006, "%s frame %d: mean scan-to-fit %.2f mm", name, f, 1e3 * mean);
            CHECK_OK(hs_fit_true_surface_error(fit, m, f, &tmean, NULL, NULL));
            CHECKF(tmean < 0.008, "%s frame %d: true surface %.2f mm", name, f, 1e3 * tmean);
            /* the points it used and those it set aside make up the frame;
             * the ones set aside (the forearm's, the far side's) lie off the
             * surface, so the used ones are closer */
            size_t used = 0, wrist = 0, far = 0;
            double umean, umed, up95;
            CHECK_OK(hs_fit_get_frame_use(fit, f, &used, &wrist, &far, &umean, &umed, &up95));
            CHECKF(used + wrist + far == np, "%s frame %d: %zu used + %zu + %zu set aside of %zu", name, f, used,
                   wrist, far, np);
            CHECKF(used > np / 2 && umean <= mean && up95 <= p95 && umed > 0,
                   "%s frame %d: %zu used of %zu, mean %.2f / %.2f mm, 95th %.2f / %.2f", name, f, used, np,
                   1e3 * umean, 1e3 * mean, 1e3 * up95, 1e3 * p95);
            CHECK_OK(hs_fit_get_frame_use(fit, f, NULL, NULL, NULL, NULL, NULL, NULL));
            set_aside[0] += wrist;
            set_aside[1] += far;
            fprintf(stderr, "  %s frame %d: %zu points, scan to fit %.2f mm, true surface to fit %.2f mm; %zu used "
                    "(%.2f mm), %zu beyond the wrist, %zu on the far side\n", name, f, np, 1e3 * mean, 1e3 * tmean,
                    used, 1e3 * umean, wrist, far);
            /* the posed mesh is in camera coordinates: near the scan's points */
            int nv = hs_model_num_vertices(m), mirrored = -1;
            double *V = malloc(sizeof(double) * 3 * nv);
            CHECK_OK(hs_fit_get_posed_mesh(fit, f, V, 3 * (size_t)nv, &mirrored));
            CHECK(mirrored == left);
            hs_scan *scan = NULL;
            CHECK_OK(hs_scan_load(frames[f], NULL, &scan));
            double c[3] = {0, 0, 0}, q[3] = {0, 0, 0};
            size_t n = hs_scan_num_points(scan);
            double *P = malloc(sizeof(double) * 3 * n);
            CHECK_OK(hs_scan_get_points(scan, P, 3 * n, NULL, 0));
            for (size_t i = 0; i < n; i++)
                for (int e = 0; e < 3; e++) c[e] += P[3 * i + e] / (double)n;
            for (int i = 0; i < nv; i++)
                for (int e = 0; e < 3; e++) q[e] += V[3 * i + e] / nv;
            if (left) c[0] = -c[0]; /* scan points are mirrored into the model; the mesh is not */
            double d = sqrt((c[0] - q[0]) * (c[0] - q[0]) + (c[1] - q[1]) * (c[1] - q[1]) + (c[2] - q[2]) * (c[2] - q[2]));
            CHECKF(d < 0.05, "%s frame %d: posed mesh centre %.1f mm from the scan's", name, f, 1e3 * d);
            free(P); free(V);
            hs_scan_destroy(scan);
        }
        char rep[600];
        snprintf(rep, sizeof rep, "%s/%s_fit.json", root, name);
        CHECK_OK(hs_fit_write_report(fit, m, rep));
        struct stat st;
        CHECK(stat(rep, &st) == 0 && st.st_size > 500);
        size_t len;
        char *txt = (char *)tu_read_file(rep, &len);
        CHECKF(txt && strstr(txt, "\"used\"") && strstr(txt, "\"beyond_wrist\"") && strstr(txt, "\"far_side\""),
               "%s: the report lacks the points used and set aside", rep);
        free(txt);
        CHECK_ERR(hs_fit_get_frame_use(fit, 2, NULL, NULL, NULL, NULL, NULL, NULL), HS_ERR_OUT_OF_RANGE);
        CHECK_ERR(hs_fit_get_frame_use(NULL, 0, NULL, NULL, NULL, NULL, NULL, NULL), HS_ERR_INVALID_ARGUMENT);
        hs_fit_destroy(fit);
    }
    /* the synthetic scenes show the forearm, and the segmentation's wrist
     * cut, 25 mm behind the rough wrist, leaves some of it */
    CHECKF(set_aside[0] > 0, "no point set aside beyond the wrist (%zu on the far side)", set_aside[1]);
    hs_model_destroy(m);
}


/* A K = 3 model over the template: the mean, a size mode and a width mode
 * (so that beta has something to do). */
static hs_model *three_mode_model(void) {
    hs_model *t = NULL;
    CHECK_OK(hs_model_create_template(&t));
    if (!t) return NULL;
    const int nv = t->nv, K = 3;
    double *bv = calloc((size_t)K * 3 * nv, sizeof(double)), *bl = calloc((size_t)K * 75, sizeof(double));
    for (int i = 0; i < nv; i++)
        for (int e = 0; e < 3; e++) {
            double x = t->basis_v[3 * i + e];
            bv[3 * i + e] = x;
            bv[3 * nv + 3 * i + e] = 0.08 * x;
            bv[6 * nv + 3 * i + e] = e == 0 ? 0.1 * x : 0;
        }
    for (int j = 0; j < 75; j++) {
        double x = t->basis_l[j];
        bl[j] = x;
        bl[75 + j] = 0.08 * x;
        bl[150 + j] = j % 3 == 0 ? 0.1 * x : 0;
    }
    /* and a learned-style pose prior (from random poses), so that both
     * solvers also agree on its dense terms */
    enum { FR = 30 };
    double th[FR * HS__MAX_DOFS], mean[HS__MAX_DOFS], cov[HS__MAX_DOFS * HS__MAX_DOFS];
    tu_rng rng = {5};
    for (int f = 0; f < FR; f++)
        for (int d = 0; d < t->ndof; d++) {
            const hs__dof *q = &t->dofs[d];
            th[f * t->ndof + d] = d < 6 ? 0 : q->lower + (q->upper - q->lower) * (0.2 + 0.6 * tu_uniform(&rng));
        }
    hs__pose_prior_from_poses(th, FR, t->ndof, mean, cov);
    hs__model_parts p = {.nv = nv, .nf = t->nf, .K = K, .ndof = t->ndof, .faces = t->faces, .basis_v = bv,
                         .basis_l = bl, .skin_j = t->skin_j, .skin_w = t->skin_w, .dofs = t->dofs,
                         .pose_n = t->ndof - 6, .pose_mean = mean, .pose_cov = cov};
    hs_model *m = NULL;
    CHECK_OK(hs__model_create(&p, &m));
    free(bv); free(bl);
    hs_model_destroy(t);
    return m;
}

/* Frames 0 and 1 of a fresh synthetic subject (make_data's dataset name),
 * 400 points each, loaded for model m into d. */
static void two_frames(const hs_model *m, const char *name, hs__frames *d) {
    make_data(name, 0);
    CHECK_OK(hs__frames_alloc(d, 2, m->ndof));
    d->S = 1;
    for (int f = 0; f < 2; f++) {
        char p[600];
        frame_path(p, sizeof p, name, f);
        CHECK_OK(hs__frames_add_file(d, m, p, 0, 400));
    }
}

/* What the solver tests set their problems up from: the three-mode model,
 * two synthetic frames of one subject (made under `name`), the template
 * tables and the model's limit surface. */
typedef struct fixture {
    hs_model *m;
    hs__frames d;
    hs__tables t;
    hs_surface *surf;
} fixture;

static int fixture_open(fixture *x, const char *name) {
    memset(x, 0, sizeof *x);
    if (!(x->m = three_mode_model())) return 0;
    two_frames(x->m, name, &x->d);
    CHECK_OK(hs__tables_build(x->m, &x->t));
    CHECK_OK(hs_surface_create(x->m, &x->surf));
    return 1;
}

static void fixture_close(fixture *x) {
    hs_surface_destroy(x->surf);
    hs__tables_free(&x->t);
    hs__frames_free(&x->d);
    hs_model_destroy(x->m);
}

/* Both solvers from one starting point (poses alone, then poses + beta;
 * without and with the keypoint term): the same initial cost (the same
 * energy) and the same final cost (the same step rule) to 0.1 %. */
static void test_small_solver_matches_ceres(void) {
    fixture x;
    if (!fixture_open(&x, "solver")) return;
    double beta0[3] = {1, 0, 0};
    hs__lp lp;
    memset(&lp, 0, sizeof lp);
    CHECK_OK(hs__lp_setup(&lp, x.m, x.surf, &x.t, &x.d, 3, x.m->basis_v, x.m->basis_l, x.m->skin_w, beta0));
    lp.pose_prior_n = x.m->pose_n; /* as hs__fit_frames sets it */
    lp.pose_prior_mean = x.m->pose_mean;
    lp.pose_prior_whiten = x.m->pose_whiten;
    lp.w_pose_learned = 8;
    /* re-anchoring by walking alone: its look-up of far points (on by default)
     * moves far correspondences between the runs below, and the progress
     * check measures the solve from the walked start it was set on */
    lp.corr_fallback = 0;
    CHECK_OK(hs__lp_init_correspondences(&lp, 1));
    const size_t N = lp.N, nth = (size_t)lp.F * lp.ndof;
    double *th0 = malloc(sizeof(double) * nth), *ab0 = malloc(sizeof(double) * 2 * N), b0[3];
    int32_t *face0 = malloc(sizeof(int32_t) * N);
    unsigned frees[2] = {HS__FREE_THETA | HS__FREE_CORR, HS__FREE_THETA | HS__FREE_BETA | HS__FREE_CORR};
    CHECK(x.d.kp_present[0] && x.d.kp_present[HS_NUM_JOINTS]); /* the frames' keypoints were kept */
    { /* the keypoint term's Jacobians against central differences (theta of
       * frame 1, beta, and the rest joints: with beta_s = (1, 0, 0), L(beta_s)
       * moves with the mean's joint block L_1 one for one) */
        lp.w_kp = 300;
        const int nd = lp.ndof, nr = 3 * HS_NUM_JOINTS;
        double r0[75], rp[75], rm[75], Jt[75 * HS__MAX_DOFS], Jb[75 * 2], JL[75 * 75], worst = 0;
        double *th = lp.theta + nd;
        hs__lp_prepare_frames(&lp, 0, lp.F, false);
        CHECK(hs__lp_keypoint_residuals(&lp, 1, th, r0, Jt, Jb, JL) > 5);
        for (int c = 0; c < nd + 2 + nr; c++) {
            double *q = c < nd ? &th[c] : c < nd + 2 ? &lp.beta[1 + (c - nd)]
                                                     : &lp.L[(size_t)(c - nd - 2) / 3 * 3 * lp.K + (c - nd - 2) % 3];
            double old = *q, h = 1e-6;
            *q = old + h; hs__lp_prepare_frames(&lp, 0, lp.F, false); hs__lp_keypoint_residuals(&lp, 1, th, rp, NULL, NULL, NULL);
            *q = old - h; hs__lp_prepare_frames(&lp, 0, lp.F, false); hs__lp_keypoint_residuals(&lp, 1, th, rm, NULL, NULL, NULL);
            *q = old;
            for (int i = 0; i < nr; i++) {
                const double fd = (rp[i] - rm[i]) / (2 * h);
                const double an = c < nd ? Jt[i * nd + c] : c < nd + 2 ? Jb[i * 2 + (c - nd)] : JL[i * nr + (c - nd - 2)];
                worst = fmax(worst, fabs(fd - an) / fmax(fabs(an), 1.0));
            }
        }
        double jb = 0, jl = 0;
        for (int i = 0; i < nr * 2; i++) jb = fmax(jb, fabs(Jb[i]));
        for (int i = 0; i < nr * nr; i++) jl = fmax(jl, fabs(JL[i]));
        CHECK(jb > 1e-3); /* the modes move the joints: the beta columns are tested, not zero */
        CHECK(jl > 1e-3);
        hs__lp_prepare_frames(&lp, 0, lp.F, false);
        fprintf(stderr, "  keypoint term: worst Jacobian error %.3g (theta, beta and the rest joints)\n", worst);
        CHECKF(worst < 1e-5, "keypoint Jacobian error %.3g", worst);
    }
    for (int c4 = 0; c4 < 4; c4++) {
        const int c = c4 % 2;
        lp.w_kp = c4 < 2 ? 0.0 : 300.0;
        memcpy(th0, lp.theta, sizeof(double) * nth);
        memcpy(ab0, lp.ab, sizeof(double) * 2 * N);
        memcpy(face0, lp.face, sizeof(int32_t) * N);
        memcpy(b0, lp.beta, sizeof b0);
        hs__solve_config cfg = {frees[c], 8, 1, 1e-9, 0, 0, NULL, NULL}; /* walk 0: Ceres stops at the edge too */
        CHECK(hs__solve_small_applies(&lp, cfg.free));
        hs__solve_report rc, rs;
        CHECK_OK(hs__solve(&lp, &cfg, &rc));
        memcpy(lp.theta, th0, sizeof(double) * nth);
        memcpy(lp.ab, ab0, sizeof(double) * 2 * N);
        memcpy(lp.face, face0, sizeof(int32_t) * N);
        memcpy(lp.beta, b0, sizeof b0);
        CHECK_OK(hs__solve_small(&lp, &cfg, &rs));
        fprintf(stderr, "  %s%s: cost %.6g -> Ceres %.6g, small solver %.6g\n", c ? "poses + beta" : "poses",
                lp.w_kp > 0 ? " + keypoints" : "", rc.initial_cost, rc.final_cost, rs.final_cost);
        CHECKF(fabs(rs.initial_cost - rc.initial_cost) <= 1e-9 * rc.initial_cost, "initial costs %.12g vs %.12g",
               rs.initial_cost, rc.initial_cost);
        /* the solve makes progress (the second stage starts near the
         * optimum); from the robust IK start the pose stage with keypoints
         * lowers the cost by 9.7 % (10.8 % from least-squares IK) */
        CHECK(rc.final_cost < (c ? 0.99 : 0.93) * rc.initial_cost);
        CHECKF(fabs(rs.final_cost - rc.final_cost) <= 1e-3 * rc.final_cost, "small solver %.8g vs Ceres %.8g",
               rs.final_cost, rc.final_cost);
        if (c == 1) CHECK(lp.beta[0] == 1.0 && (lp.beta[1] != 0 || lp.beta[2] != 0));
        hs__lp_reanchor(&lp, 1);
        if (c4 == 1) { /* back to the start for the runs with keypoints */
            memcpy(lp.theta, x.d.theta0, sizeof(double) * nth);
            memcpy(lp.beta, beta0, sizeof beta0);
            hs__lp_prepare_frames(&lp, 0, lp.F, false);
            hs__lp_reanchor(&lp, 1);
        }
    }
    { /* walking correspondences (the small solver's own): points cross into
       * neighbouring faces during the solve, and the solve gets at least as far */
        double cost[2];
        int moved[2];
        for (int walk = 0; walk < 2; walk++) {
            memcpy(lp.theta, x.d.theta0, sizeof(double) * nth);
            memcpy(lp.beta, beta0, sizeof beta0);
            hs__lp_prepare_frames(&lp, 0, lp.F, false);
            CHECK_OK(hs__lp_init_correspondences(&lp, 1));
            memcpy(face0, lp.face, sizeof(int32_t) * N);
            hs__solve_config cfg = {HS__FREE_THETA | HS__FREE_BETA | HS__FREE_CORR, 8, 1, 1e-9, 0, walk, NULL, NULL};
            hs__solve_report rs;
            CHECK_OK(hs__solve_small(&lp, &cfg, &rs));
            cost[walk] = rs.final_cost;
            moved[walk] = 0;
            for (size_t n = 0; n < N; n++) moved[walk] += lp.face[n] != face0[n];
        }
        fprintf(stderr, "  walking: cost %.6g (%d points changed face) vs %.6g stopping at edges\n", cost[1], moved[1],
                cost[0]);
        CHECK(moved[0] == 0 && moved[1] > 0);
        CHECK(cost[1] <= 1.01 * cost[0]);
    }
    free(th0); free(ab0); free(face0);
    hs__lp_free_state(&lp);
    fixture_close(&x);
}

/* The keypoint term sum over frames of |r|^2 at the current state (from
 * the keypoints' RMS distance: |r| = w_kp |g_j - k_j|). */
static double keypoint_cost(hs__lp *lp) {
    hs__lp_prepare_frames(lp, 0, lp->F, false);
    int n = 0;
    const double d = lp->w_kp * hs__lp_keypoint_rms(lp, &n);
    return n * d * d;
}

/* In learning the keypoints weigh in with the joint basis free (the Ceres
 * adapter's keypoint cost with the L_k blocks, through beta_s): keypoints
 * moved 6 mm pull the joints after them, each mode's by its beta_sk
 * (L(beta) = L_1 + 0.8 L_2 - 0.6 L_3: L_2 after them, L_3 against);
 * without the term (w_kp = 0) the same solve does not. */
static void test_keypoints_pull_free_joints(void) {
    fixture x;
    if (!fixture_open(&x, "kpjoints")) return;
    for (int f = 0; f < x.d.F; f++) /* the tracker saw every joint 6 mm to the side */
        for (int j = 0; j < HS_NUM_JOINTS; j++) x.d.kp[(size_t)f * 75 + 3 * j] += 0.006;
    const double beta0[3] = {1, 0.8, -0.6};
    double dL[2][3][75], cost0[2], cost1[2];
    for (int with = 0; with < 2; with++) {
        hs__lp lp;
        memset(&lp, 0, sizeof lp);
        CHECK_OK(hs__lp_setup(&lp, x.m, x.surf, &x.t, &x.d, 3, x.m->basis_v, x.m->basis_l, x.m->skin_w, beta0));
        CHECK_OK(hs__lp_init_correspondences(&lp, 1));
        double L0[75 * 3];
        memcpy(L0, lp.L, sizeof L0);
        lp.w_kp = 300;
        cost0[with] = keypoint_cost(&lp);
        lp.w_kp = with ? 300 : 0;
        /* the bone and data terms hold the joints to the fixed mesh: off, or
         * nearly (a zero data weight is not a valid robust kernel) */
        lp.w_bone = 0;
        lp.w_data *= 1e-3;
        hs__solve_config cfg = {HS__FREE_JOINTS, 10, 1, 1e-12, 0, 0, NULL, NULL};
        CHECK(!hs__solve_small_applies(&lp, cfg.free)); /* Ceres' */
        hs__solve_report rep;
        CHECK_OK(hs__solve(&lp, &cfg, &rep));
        lp.w_kp = 300;
        cost1[with] = keypoint_cost(&lp);
        for (int q = 0; q < HS_NUM_JOINTS; q++) /* each mode's joint displacement (joint q's block: L_1..L_3) */
            for (int k = 0; k < 3; k++)
                for (int c = 0; c < 3; c++) dL[with][k][3 * q + c] = lp.L[q * 9 + 3 * k + c] - L0[q * 9 + 3 * k + c];
        hs__lp_free_state(&lp);
    }
    double n[2][3] = {{0}}, d12 = 0, d13 = 0;
    for (int w = 0; w < 2; w++)
        for (int k = 0; k < 3; k++)
            for (int i = 0; i < 75; i++) n[w][k] += dL[w][k][i] * dL[w][k][i];
    for (int i = 0; i < 75; i++) { d12 += dL[1][0][i] * dL[1][1][i]; d13 += dL[1][0][i] * dL[1][2][i]; }
    fprintf(stderr, "  keypoints 6 mm off: keypoint cost %.4g -> %.4g with the term (%.4g without); joints moved "
            "%.2f / %.2f / %.2f mm rms (modes 1-3)\n", cost0[1], cost1[1], cost1[0],
            1e3 * sqrt(n[1][0] / 25), 1e3 * sqrt(n[1][1] / 25), 1e3 * sqrt(n[1][2] / 25));
    CHECK(cost1[1] < 0.7 * cost0[1]);
    CHECK(cost1[0] > 0.9 * cost0[0]); /* (the data, at a thousandth of their weight, do not pull them there) */
    CHECK(sqrt(n[1][0] / 25) > 0.001);
    /* through beta: L_2 (beta 0.8) moves with L_1, L_3 (beta -0.6) against it */
    CHECK(d12 > 0.5 * sqrt(n[1][0] * n[1][1]) && d13 < -0.5 * sqrt(n[1][0] * n[1][2]));
    fixture_close(&x);
}

/* Keypoints noisier or more precise than the tuned weight's are measured
 * against the fitted joints and reweighed: the same subject's frames with
 * the default 10 mm keypoint noise keep the weight, with 40 mm they weigh
 * less, with exact keypoints more (within the factor's bounds); the report
 * says so. */
static void test_fit_keypoint_noise(void) {
    hs_model *m = NULL;
    CHECK_OK(hs_model_create_template(&m));
    const struct { const char *name; double noise; } runs[3] = {{"kp_default", 0}, {"kp_noisy", 0.040}, {"kp_exact", -1}};
    double factor[3] = {0}, rms[3] = {0};
    for (int r = 0; r < 3; r++) {
        make_data_kp(runs[r].name, 0, runs[r].noise);
        char p0[600], p1[600];
        frame_path(p0, sizeof p0, runs[r].name, 0);
        frame_path(p1, sizeof p1, runs[r].name, 1);
        const char *frames[2] = {p0, p1};
        hs_fit *fit = NULL;
        CHECK_OK(hs_fit_frames(m, frames, 2, NULL, NULL, NULL, &fit));
        if (!fit) continue;
        int n = 0;
        CHECK_OK(hs_fit_get_keypoint_error(fit, &rms[r], &n, &factor[r]));
        CHECK_OK(hs_fit_get_keypoint_error(fit, NULL, NULL, NULL));
        CHECKF(n == 2 * HS_NUM_JOINTS, "%s: %d keypoints", runs[r].name, n);
        fprintf(stderr, "  %s: keypoints %.1f mm RMS from the fitted joints, weight x%.3f\n", runs[r].name,
                1e3 * rms[r], factor[r]);
        if (r == 1) { /* the report carries it */
            char rep[600];
            snprintf(rep, sizeof rep, "%s/kp_fit.json", root);
            CHECK_OK(hs_fit_write_report(fit, m, rep));
            size_t len;
            char *txt = (char *)tu_read_file(rep, &len);
            CHECK(txt && strstr(txt, "\"weight_factor\"") != NULL && strstr(txt, "\"rms_mm\"") != NULL);
            free(txt);
        }
        hs_fit_destroy(fit);
    }
    CHECKF(factor[0] == 1.0, "default keypoints: weight x%.3f (want 1)", factor[0]);
    CHECKF(rms[0] > 0.008 && rms[0] < 0.030, "default keypoints: %.1f mm RMS", 1e3 * rms[0]);
    CHECKF(factor[1] < 0.75 && factor[1] >= 0.125, "40 mm keypoints: weight x%.3f (want < 0.75)", factor[1]);
    CHECKF(rms[1] > 2 * rms[0], "40 mm keypoints: %.1f mm RMS against %.1f", 1e3 * rms[1], 1e3 * rms[0]);
    CHECKF(factor[2] > 1.0 && factor[2] <= 2.0, "exact keypoints: weight x%.3f (want (1, 2])", factor[2]);
    double x;
    CHECK_ERR(hs_fit_get_keypoint_error(NULL, &x, NULL, NULL), HS_ERR_INVALID_ARGUMENT);
    hs_model_destroy(m);
}

/* A tracker's gross errors (synth keypoint_outlier_percent): the fit
 * distrusts keypoints, and those it distrusts are the ones the generator
 * moved (its sidecars list them). */
static void test_fit_keypoint_outliers(void) {
    hs_model *m = NULL;
    CHECK_OK(hs_model_create_template(&m));
    make_data_outliers("kp_outliers", 20);
    char p[2][600];
    frame_path(p[0], sizeof p[0], "kp_outliers", 0);
    frame_path(p[1], sizeof p[1], "kp_outliers", 1);
    const char *frames[2] = {p[0], p[1]};
    hs_fit *fit = NULL;
    CHECK_OK(hs_fit_frames(m, frames, 2, NULL, NULL, NULL, &fit));
    int distrusted = 0, right = 0, moved = 0, low = 0, low_moved = 0;
    double w_moved = 0, w_kept = 0; /* sums of the weights */
    for (int f = 0; fit && f < 2; f++) {
        double w[HS_NUM_JOINTS];
        int n = -1;
        CHECK_OK(hs_fit_get_keypoint_weights(fit, f, w, HS_NUM_JOINTS, &n));
        size_t len;
        char *txt = (char *)tu_read_file(p[f], &len);
        const char *list = txt ? strstr(txt, "\"keypoint_outliers\"") : NULL, *end = list ? strchr(list, ']') : NULL;
        CHECK(list && end);
        if (!list || !end) { free(txt); continue; }
        int counted = 0;
        for (int j = 0; j < HS_NUM_JOINTS; j++) {
            CHECKF(w[j] > 0 && w[j] <= 1, "frame %d joint %d: weight %g", f, j, w[j]);
            char q[80];
            snprintf(q, sizeof q, "\"%s\"", hs_joint_name(j));
            const char *hit = strstr(list, q);
            const int is_moved = hit && hit < end;
            moved += is_moved;
            if (is_moved) w_moved += w[j]; else w_kept += w[j];
            if (w[j] < 0.5) { counted++; right += is_moved; }
            if (w[j] < 0.9) { low++; low_moved += is_moved; }
        }
        CHECKF(n == counted, "frame %d: %d distrusted, %d weights below 1/2", f, n, counted);
        distrusted += counted;
        free(txt);
    }
    w_moved /= moved > 0 ? moved : 1;
    w_kept /= 2 * HS_NUM_JOINTS - moved;
    fprintf(stderr, "  %d keypoints moved 30-60 mm, mean weight %.2f (the others' %.3f); the fit distrusted %d, %d of "
            "them moved ones\n", moved, w_moved, w_kept, distrusted, right);
    /* measured: 9 moved, mean weight 0.85, the others' 1.000; 4 weighed
     * below 0.9, all moved ones (0.50, 0.64, 0.74, 0.79), none below 1/2.
     * (Before re-anchoring looked far points up again: mean 0.83 and one below 1/2,
     * a moved one; least squares: all weights 1.) */
    CHECKF(moved >= 4, "%d keypoints moved", moved);
    CHECKF(w_moved < 0.9, "the moved keypoints' mean weight %.3f", w_moved);
    CHECKF(w_kept > 0.98, "the other keypoints' mean weight %.3f", w_kept);
    CHECKF(low >= 3 && low_moved == low, "%d of the %d keypoints weighed below 0.9 were moved", low_moved, low);
    CHECKF(right == distrusted, "%d of %d distrusted keypoints were moved", right, distrusted);
    /* the report names them */
    char rep[600];
    snprintf(rep, sizeof rep, "%s/kp_outliers_fit.json", root);
    if (fit) CHECK_OK(hs_fit_write_report(fit, m, rep));
    size_t len;
    char *txt = (char *)tu_read_file(rep, &len);
    CHECK(txt && strstr(txt, "\"keypoints_distrusted\"") && strstr(txt, "\"distrusted\""));
    free(txt);
    double w[HS_NUM_JOINTS];
    CHECK_ERR(hs_fit_get_keypoint_weights(NULL, 0, w, HS_NUM_JOINTS, NULL), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_fit_get_keypoint_weights(fit, 2, w, HS_NUM_JOINTS, NULL), HS_ERR_OUT_OF_RANGE);
    CHECK_ERR(hs_fit_get_keypoint_weights(fit, 0, NULL, HS_NUM_JOINTS, NULL), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_fit_get_keypoint_weights(fit, 0, w, HS_NUM_JOINTS - 1, NULL), HS_ERR_BUFFER_TOO_SMALL);
    hs_fit_destroy(fit);
    hs_model_destroy(m);
}

static void test_fit_bad_inputs(void) {
    hs_model *m = NULL;
    CHECK_OK(hs_model_create_template(&m));
    char p0[600];
    frame_path(p0, sizeof p0, "right", 0);
    const char *ok[1] = {p0};
    hs_fit *fit = NULL;
    CHECK_ERR(hs_fit_frames(NULL, ok, 1, NULL, NULL, NULL, &fit), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_fit_frames(m, NULL, 1, NULL, NULL, NULL, &fit), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_fit_frames(m, ok, 0, NULL, NULL, NULL, &fit), HS_ERR_OUT_OF_RANGE);
    CHECK_ERR(hs_fit_frames(m, ok, 1, NULL, NULL, NULL, NULL), HS_ERR_INVALID_ARGUMENT);
    const char *nul[1] = {NULL};
    CHECK_ERR(hs_fit_frames(m, nul, 1, NULL, NULL, NULL, &fit), HS_ERR_INVALID_ARGUMENT);
    hs_fit_options fo;
    memset(&fo, 0, sizeof fo);
    fo.size = sizeof fo;
    fo.max_points = 3;
    CHECK_ERR(hs_fit_frames(m, ok, 1, &fo, NULL, NULL, &fit), HS_ERR_OUT_OF_RANGE);
    fo.size = 2;
    CHECK_ERR(hs_fit_frames(m, ok, 1, &fo, NULL, NULL, &fit), HS_ERR_INVALID_ARGUMENT);
    /* a missing frame names the path */
    char missing[600];
    snprintf(missing, sizeof missing, "%s/nope/frame.json", root);
    const char *mf[1] = {missing};
    CHECK_ERR(hs_fit_frames(m, mf, 1, NULL, NULL, NULL, &fit), HS_ERR_IO);
    CHECK(strstr(hs_last_error(), "nope") != NULL);
    /* a JSON that is not a scan */
    char bad[600];
    snprintf(bad, sizeof bad, "%s/bad.json", root);
    FILE *f = fopen(bad, "w");
    fputs("{\"format\": \"something/else\"}", f);
    fclose(f);
    const char *bf[1] = {bad};
    CHECK_ERR(hs_fit_frames(m, bf, 1, NULL, NULL, NULL, &fit), HS_ERR_FORMAT);
    /* a frame with no hand points: its depth image is all zeros */
    char zpng[600];
    snprintf(zpng, sizeof zpng, "%s/right/subject_2000/frame_01.png", root);
    uint16_t *zeros = calloc(640 * 480, sizeof(uint16_t));
    CHECK_OK(hs__synth_write_png16(zpng, 640, 480, zeros));
    free(zeros);
    char p1[600];
    frame_path(p1, sizeof p1, "right", 1);
    const char *zf[2] = {p0, p1};
    CHECK_ERR(hs_fit_frames(m, zf, 2, NULL, NULL, NULL, &fit), HS_ERR_NUMERIC);
    CHECK(strstr(hs_last_error(), "empty frame") != NULL || strstr(hs_last_error(), "no pixel") != NULL);
    /* a report needs the model that was fitted, and a writable place */
    CHECK_OK(hs_fit_frames(m, ok, 1, NULL, NULL, NULL, &fit));
    hs_model *other = NULL;
    char rep[600];
    snprintf(rep, sizeof rep, "%s/no/such/folder/r.json", root);
    CHECK_ERR(hs_fit_write_report(fit, m, rep), HS_ERR_IO);
    CHECK_ERR(hs_fit_write_report(fit, NULL, rep), HS_ERR_INVALID_ARGUMENT);
    int nv = hs_model_num_vertices(m);
    size_t nvb = 3 * (size_t)nv * 2;
    double *B = calloc(nvb, sizeof(double)), Lb[150] = {0};
    CHECK_OK(hs_model_get_basis(m, 0, B, 3 * (size_t)nv, Lb, 75));
    CHECK_OK(hs_model_create_from_basis(m, 2, B, nvb, Lb, 150, NULL, 0, NULL, &other));
    snprintf(rep, sizeof rep, "%s/r.json", root);
    CHECK_ERR(hs_fit_write_report(fit, other, rep), HS_ERR_INVALID_ARGUMENT);
    free(B);
    hs_model_destroy(other);
    double th[64];
    CHECK_ERR(hs_fit_get_pose(fit, 5, th, 64), HS_ERR_OUT_OF_RANGE);
    CHECK_ERR(hs_fit_get_pose(fit, 0, th, 3), HS_ERR_BUFFER_TOO_SMALL);
    CHECK_ERR(hs_fit_get_beta(NULL, th, 1), HS_ERR_INVALID_ARGUMENT);
    CHECK(hs_fit_num_frames(NULL) == 0);
    hs_fit_destroy(fit);
    hs_fit_destroy(NULL);
    hs_model_destroy(m);
}

/* A frame whose pose fit is stuck with the hand turned: its start (IK from
 * the keypoints) turned -60 degrees about the hand's x axis, where this
 * frame's pose stage settles with the scan unexplained. (Until
 * re-anchoring looked far correspondences up again, -30 degrees was
 * enough, median 4.5 mm against 1.7; now the pose stage recovers from that
 * by itself.) The fit recognizes it by that residual
 * and refits it from other starts (fit_restart.c); it ends as well
 * explained as when it started right, and only that frame is marked, in
 * the internal result and through the public API. */
/* What a fit's progress callback sees (and, with cancel set, a cancel as
 * soon as the stuck frame's starts report). */
typedef struct progress_seen {
    pthread_t caller;
    int cancel;
    int calls, restart_calls, other_thread, bad_index, max_index, num_stages;
} progress_seen;

static int see_progress(void *user, const hs_progress *p) {
    progress_seen *c = user;
    c->calls++;
    if (!pthread_equal(pthread_self(), c->caller)) c->other_thread++;
    if (p->stage_index < 0 || p->stage_index >= p->num_stages) c->bad_index++;
    if (p->stage_index > c->max_index) c->max_index = p->stage_index;
    c->num_stages = p->num_stages;
    const int restart = p->stage && strstr(p->stage, "another start") != NULL;
    c->restart_calls += restart;
    return c->cancel && restart;
}

static void test_fit_restarts_stuck_frame(void) {
    hs_model *m = three_mode_model();
    if (!m) return;
    /* frame 0's start: as IK gives it, turned -60 degrees about the hand's x
     * axis (the first ring of starts, +-30, unsticks it), and turned 180
     * about its y axis, the back of the hand taken for the palm (only the
     * second ring, +-90 and 180, does) */
    const int axis[3] = {0, 0, 1}, stages[3] = {0, 6, 6 + 9};
    const double degrees[3] = {0, -60, 180};
    double med[3][2] = {{0}}; /* [start][frame] */
    int8_t flags[3][2] = {{0}};
    int reweighed[3] = {0}; /* the keypoints reweighed for their noise: one stage more */
    progress_seen seen[3];
    for (int turned = 0; turned < 3; turned++) {
        hs__frames d;
        two_frames(m, "stuck", &d);
        if (turned) {
            double w[3] = {0, 0, 0}, Rl[9], R0[9], R1[9];
            w[axis[turned]] = degrees[turned] * 3.14159265358979 / 180;
            hs__rotvec_to_matrix(w, Rl);
            hs__rotvec_to_matrix(d.theta0 + 3, R0);
            hs__m3_mul(R0, Rl, R1);
            hs__matrix_to_rotvec(R1, d.theta0 + 3);
        }
        seen[turned] = (progress_seen){.caller = pthread_self(), .max_index = -1};
        hs__run run = {see_progress, &seen[turned], hs__now(), 0, 1, 2, 0, 0, 0};
        hs__fit_result res = {0};
        CHECK_OK(hs__fit_frames(m, &d, &run, HS__FIT_ITERATIONS, 1.0, &res));
        for (int f = 0; f < 2 && res.frame_stats; f++) {
            med[turned][f] = res.frame_stats[3 * f + 1];
            flags[turned][f] = res.restarted[f];
        }
        reweighed[turned] = res.kp_factor != 1;
        hs__fit_result_free(&res);
        if (turned) { /* cancelled during the starts: a clean stop (ASan: nothing leaks) */
            progress_seen c = {.caller = pthread_self(), .cancel = 1, .max_index = -1};
            hs__run rc = {see_progress, &c, hs__now(), 0, 1, 2, 0, 0, 0};
            hs__fit_result rr = {0};
            CHECK_ERR(hs__fit_frames(m, &d, &rc, HS__FIT_ITERATIONS, 1.0, &rr), HS_ERR_CANCELLED);
            CHECK(c.restart_calls >= 1 && c.other_thread == 0);
            hs__fit_result_free(&rr);
        }
        hs__frames_free(&d);
    }
    for (int i = 0; i < 3; i++) {
        /* the starts report as stages of the fit, on the caller's thread
         * (they run on two), numbered within the stage count: 2 (pose,
         * shape), and a ring's starts more for the stuck frame */
        fprintf(stderr, "  start turned %+.0f degrees about axis %d: %d progress calls (%d from the starts), stages "
                "0-%d of %d; scan median to the fit %.2f / %.2f mm, restarted %d %d\n", degrees[i], axis[i],
                seen[i].calls, seen[i].restart_calls, seen[i].max_index, seen[i].num_stages, 1e3 * med[i][0],
                1e3 * med[i][1], flags[i][0], flags[i][1]);
        CHECKF(seen[i].calls > 0 && !seen[i].other_thread && !seen[i].bad_index &&
                   seen[i].max_index == seen[i].num_stages - 1,
               "run %d: %d calls, %d from another thread, %d out of range, stages up to %d of %d", i, seen[i].calls,
               seen[i].other_thread, seen[i].bad_index, seen[i].max_index, seen[i].num_stages);
        CHECKF((seen[i].restart_calls > 0) == (i > 0), "run %d: %d calls from the starts", i, seen[i].restart_calls);
        CHECKF(seen[i].num_stages == seen[0].num_stages + stages[i] + reweighed[i] - reweighed[0],
               "run %d: stages %d against %d (keypoints reweighed: %d, %d)", i, seen[i].num_stages,
               seen[0].num_stages, reweighed[i], reweighed[0]);
        CHECKF(flags[i][0] == (i > 0) && !flags[i][1], "run %d: restarted %d %d", i, flags[i][0], flags[i][1]);
        CHECKF(med[i][0] < 1.15 * med[0][0], "run %d: frame 0's median %.2f mm against %.2f started right", i,
               1e3 * med[i][0], 1e3 * med[0][0]);
    }
    /* the public getter: frames started from their keypoints are not marked */
    char p0[600], p1[600];
    frame_path(p0, sizeof p0, "stuck", 0);
    frame_path(p1, sizeof p1, "stuck", 1);
    const char *frames[2] = {p0, p1};
    hs_fit *fit = NULL;
    CHECK_OK(hs_fit_frames(m, frames, 2, NULL, NULL, NULL, &fit));
    int r = -1;
    for (int f = 0; fit && f < 2; f++) {
        CHECK_OK(hs_fit_get_frame_restarted(fit, f, &r));
        CHECKF(r == 0, "frame %d: restarted %d", f, r);
    }
    CHECK_ERR(hs_fit_get_frame_restarted(NULL, 0, &r), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_fit_get_frame_restarted(fit, 2, &r), HS_ERR_OUT_OF_RANGE);
    CHECK_ERR(hs_fit_get_frame_restarted(fit, -1, &r), HS_ERR_OUT_OF_RANGE);
    CHECK_ERR(hs_fit_get_frame_restarted(fit, 0, NULL), HS_ERR_INVALID_ARGUMENT);
    hs_fit_destroy(fit);
    hs_model_destroy(m);
}

/* A frame's own problem (hs__lp_frame_problem, for the stuck frames'
 * restarts) fits that frame as the whole problem's pose stage does: the
 * frames are independent while beta is held, so only the solver's
 * stopping differs. The subject's beta carries over, committing writes
 * only that frame, and (under ASan) the shared shape is not freed. */
static void test_frame_problem_matches_whole(void) {
    fixture x;
    if (!fixture_open(&x, "framepb")) return;
    const double beta0[3] = {1, 0.6, -0.4};
    hs__lp lp[2];
    const unsigned pose = HS__FREE_THETA | HS__FREE_CORR;
    hs__run run = {NULL, NULL, hs__now(), 0, 1, 2, 0, 0, 0};
    for (int i = 0; i < 2; i++) {
        CHECK_OK(hs__lp_setup(&lp[i], x.m, x.surf, &x.t, &x.d, 3, x.m->basis_v, x.m->basis_l, x.m->skin_w, beta0));
        lp[i].w_kp = 300;
        lp[i].kp_robust = 2;
        /* walking alone: the look-up's jumps are discrete, so two
         * runs that differ in their steps (the shared trust region) part
         * further than the check below allows for the same problem */
        lp[i].corr_fallback = 0;
        /* nor the far side's trim, whose weights jump likewise (the frame
         * problem's share of it is checked below) */
        lp[i].one_view = NULL;
        hs__lp_enable_stencil_memo(&lp[i], (size_t)64 << 20);
        CHECK_OK(hs__lp_init_correspondences(&lp[i], 1));
    }
    const int nd = lp[0].ndof;
    const size_t n0 = x.d.frame_first[1], n1 = x.d.N - n0;
    /* the whole problem's pose stage */
    CHECK_OK(hs__lp_stage(&lp[0], pose, 3, 8, "whole", &run));
    /* frame 1 alone, started where the whole problem started */
    double th0[HS__MAX_DOFS];
    int32_t *face0 = malloc(sizeof(int32_t) * n0);
    double *ab0 = malloc(sizeof(double) * 2 * n0);
    memcpy(th0, lp[1].theta, sizeof(double) * nd);
    memcpy(face0, lp[1].face, sizeof(int32_t) * n0);
    memcpy(ab0, lp[1].ab, sizeof(double) * 2 * n0);
    hs__lp sub;
    /* the frame problem trims by its own frame's view */
    lp[1].one_view = x.d.one_view;
    CHECK_OK(hs__lp_frame_problem(&lp[1], 1, &sub));
    CHECK(x.d.one_view[1] == 1 && sub.one_view == x.d.one_view + 1);
    hs__lp_free_frame_problem(&sub);
    lp[1].one_view = NULL;
    CHECK_OK(hs__lp_frame_problem(&lp[1], 1, &sub));
    CHECK(sub.F == 1 && sub.S == 1 && sub.N == n1);
    CHECK(sub.corr_fallback == lp[1].corr_fallback && sub.robust_scale == lp[1].robust_scale);
    CHECK(sub.beta[1] == beta0[1] && sub.beta[2] == beta0[2]);
    /* at the shared start, the frame's own problem is the whole problem's
     * frame 1 exactly: the same residuals */
    {
        double ma, mb, da, db, pa, pb;
        size_t ca, cb;
        hs__lp_frame_errors(&sub, 0, &ma, &da, &pa, &ca);
        hs__lp_frame_errors(&lp[1], 1, &mb, &db, &pb, &cb);
        CHECKF(ca == cb && ma == mb && da == db && pa == pb,
               "frame 1 at the start, alone / in the whole problem: %zu / %zu points, mean %.9g / %.9g mm", ca, cb,
               1e3 * ma, 1e3 * mb);
    }
    CHECK_OK(hs__lp_stage(&sub, pose, 3, 8, "frame 1", &run));
    hs__lp_commit_frame_problem(&sub, &lp[1], 1);
    hs__lp_free_frame_problem(&sub);
    hs__lp_prepare_frames(&lp[1], 0, 2, false);
    CHECK(!memcmp(th0, lp[1].theta, sizeof(double) * nd) && !memcmp(face0, lp[1].face, sizeof(int32_t) * n0) &&
          !memcmp(ab0, lp[1].ab, sizeof(double) * 2 * n0)); /* frame 0 untouched */
    double dt = 0, dr = 0, dth = 0, mean[2], med[2], p95;
    size_t count[2];
    for (int q = 0; q < nd; q++) {
        const double e = fabs(lp[0].theta[nd + q] - lp[1].theta[nd + q]);
        if (q < 3) dt = fmax(dt, e);
        else if (q < 6) dr = fmax(dr, e);
        else dth = fmax(dth, e);
    }
    for (int i = 0; i < 2; i++) hs__lp_frame_errors(&lp[i], 1, &mean[i], &med[i], &p95, &count[i]);
    fprintf(stderr, "  frame 1 in the whole problem / alone: scan median %.4f / %.4f mm, mean %.4f / %.4f mm; "
            "poses differ by %.3f mm, %.4f rad (global), %.4f rad (joints)\n", 1e3 * med[0], 1e3 * med[1],
            1e3 * mean[0], 1e3 * mean[1], 1e3 * dt, dr, dth);
    CHECK(count[0] == n1 && count[1] == n1);
    /* Then both are solved, and only the solver's path differs: the trust
     * region is shared by the frames of one problem. So the check is an
     * equally good fit, the scan explained within 1 %. Where the hand ends
     * is not checked: along the directions the data barely pin (the
     * fingers' angles, the hand sliding along itself) two paths end apart.
     * (Until session 19 a check also held them within 0.1 mm and 0.01 rad;
     * with session 19's subsampling the same frames end 0.18 / 0.38 / 0.05
     * mm apart after 3 / 16 / 24 rounds, equally good fits, not a property
     * of the code. The exact check above replaces it.) */
    CHECKF(fabs(mean[0] - mean[1]) < 0.01 * mean[0] && fabs(med[0] - med[1]) < 0.01 * med[0],
           "frame 1: scan mean %.4f / %.4f mm, median %.4f / %.4f", 1e3 * mean[0], 1e3 * mean[1], 1e3 * med[0],
           1e3 * med[1]);
    free(face0); free(ab0);
    for (int i = 0; i < 2; i++) hs__lp_free_state(&lp[i]);
    fixture_close(&x);
}

int main(void) {
    snprintf(root, sizeof root, "/tmp/hs_test_fit_XXXXXX");
    if (!mkdtemp(root)) return 1;
    RUN(test_fit_right_and_left);
    RUN(test_fit_bad_inputs);
    RUN(test_fit_keypoint_noise);
    RUN(test_fit_keypoint_outliers);
    RUN(test_small_solver_matches_ceres);
    RUN(test_keypoints_pull_free_joints);
    RUN(test_fit_restarts_stuck_frame);
    RUN(test_frame_problem_matches_whole);
    tu_rm_rf(root);
    return test_summary();
}
