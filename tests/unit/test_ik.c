/*
 * test_ik.c — inverse kinematics: exact keypoints give back the pose
 * (keypoint error <= 1 mm), 10 mm noise lands within a few degrees, bad
 * arguments are refused.
 */
#include "ik.h"
#include "pose.h"
#include "test_models.h"

static double gauss(tu_rng *r) {
    double u = fmax(tu_uniform(r), 1e-300), v = tu_uniform(r);
    return sqrt(-2 * log(u)) * cos(6.283185307179586 * v);
}

/* A natural random pose: joint angles in the inner 80 % of their range
 * with abduction kept small, as hands do. */
static void natural_pose(const hs_model *m, tu_rng *rng, double *theta) {
    tm_random_pose(m, rng, theta);
    for (int d = 6; d < m->ndof; d++) {
        const hs__dof *q = &m->dofs[d];
        double lo = q->lower, hi = q->upper;
        if (q->axis == 1) { lo *= 0.5; hi *= 0.5; }
        theta[d] = lo + (hi - lo) * (0.1 + 0.8 * tu_uniform(rng));
    }
}

static void test_rotvec_roundtrip(void) {
    tu_rng rng = {3};
    for (int i = 0; i < 1000; i++) {
        double w[3], R[9], w2[3], R2[9];
        double ang = i < 20 ? 3.14159265358979 - 1e-7 * i : 3.1 * tu_uniform(&rng);
        double a[3] = {gauss(&rng), gauss(&rng), gauss(&rng)}, n = hs__v3_norm(a);
        for (int c = 0; c < 3; c++) w[c] = ang * a[c] / n;
        hs__rotvec_to_matrix(w, R);
        hs__matrix_to_rotvec(R, w2);
        hs__rotvec_to_matrix(w2, R2);
        double e = 0;
        for (int c = 0; c < 9; c++) e = fmax(e, fabs(R[c] - R2[c]));
        CHECKF(e < 1e-9, "angle %.9f: matrix error %.3g", ang, e);
    }
}

/* IK trials on random natural poses with keypoint noise (sigma per axis);
 * `outliers` keypoints per trial (never the wrist) are moved 50 mm in a
 * random direction, as by a tracker that loses a finger. Errors are
 * against the true pose and keypoints. */
static void run_ik_trials_outliers(double noise, int outliers, int use_template, double *mean_kp_mm,
                                   double *mean_angle_deg) {
    const int noisy = noise > 0;
    hs_model *m = NULL;
    if (use_template) CHECK_OK(hs_model_create_template(&m));
    else CHECK_OK(tm_make_synthetic(1, 21, &m));
    if (!m) return;
    size_t nv3 = 3 * (size_t)m->nv;
    double *V = malloc(sizeof(double) * nv3);
    tu_rng rng = {noisy ? 77 : 42};
    double beta[1] = {1}, kp_sum = 0, ang_sum = 0;
    int n_ang = 0, trials = 60;
    for (int t = 0; t < trials; t++) {
        double theta[HS__MAX_DOFS], kp[75], est[HS__MAX_DOFS], rms = 0;
        int32_t present[25];
        natural_pose(m, &rng, theta);
        CHECK_OK(hs_model_pose(m, beta, 1, theta, m->ndof, V, nv3, kp, 75));
        for (int j = 0; j < 25; j++) present[j] = 1;
        if (noisy)
            for (int i = 0; i < 75; i++) kp[i] += noise * gauss(&rng);
        for (int o = 0; o < outliers; o++) {
            const int j = 1 + (int)(tu_uniform(&rng) * 24) % 24;
            double dir[3] = {gauss(&rng), gauss(&rng), gauss(&rng)}, l = hs__v3_norm(dir);
            for (int c = 0; c < 3; c++) kp[3 * j + c] += 0.050 * dir[c] / l;
        }
        CHECK_OK(hs_model_fit_keypoints(m, beta, 1, kp, 75, present, 25, noisy ? noise : 1e-4, est, m->ndof, &rms));
        double g[75];
        CHECK_OK(hs_model_pose(m, beta, 1, est, m->ndof, V, nv3, g, 75));
        double true_kp[75];
        CHECK_OK(hs_model_pose(m, beta, 1, theta, m->ndof, V, nv3, true_kp, 75));
        double e = 0;
        for (int j = 0; j < 25; j++) {
            double r[3];
            hs__v3_sub(&g[3 * j], noisy ? &true_kp[3 * j] : &kp[3 * j], r);
            e += hs__v3_norm(r) / 25;
        }
        kp_sum += e;
        if (!noisy) CHECKF(e <= 1e-3, "trial %d: mean keypoint error %.3g mm", t, 1e3 * e);
        for (int d = 6; d < m->ndof; d++) {
            if (m->dofs[d].axis == 2) continue; /* twist is unobservable from a straight thumb */
            ang_sum += fabs(est[d] - theta[d]);
            n_ang++;
        }
    }
    *mean_kp_mm = 1e3 * kp_sum / trials;
    *mean_angle_deg = ang_sum / n_ang * 180 / 3.14159265358979;
    free(V);
    hs_model_destroy(m);
}

static void run_ik_trials_sigma(double noise, int use_template, double *mean_kp_mm, double *mean_angle_deg) {
    run_ik_trials_outliers(noise, 0, use_template, mean_kp_mm, mean_angle_deg);
}

static void run_ik_trials(int noisy, int use_template, double *mean_kp_mm, double *mean_angle_deg) {
    run_ik_trials_sigma(noisy ? 0.010 : 0, use_template, mean_kp_mm, mean_angle_deg);
}

static void test_ik_exact(void) {
    for (int t = 0; t < 2; t++) {
        double kp, ang;
        run_ik_trials(0, t, &kp, &ang);
        fprintf(stderr, "  %s, exact keypoints: mean keypoint error %.4f mm, mean |joint angle error| %.3f deg\n",
                t ? "template" : "synthetic rig", kp, ang);
        CHECK(kp <= 1.0);
    }
}

static void test_ik_noisy(void) {
    for (int t = 0; t < 2; t++) {
        double kp, ang;
        run_ik_trials(1, t, &kp, &ang);
        fprintf(stderr, "  %s, 10 mm keypoint noise: mean error to true keypoints %.2f mm, mean |joint angle error| %.2f deg\n",
                t ? "template" : "synthetic rig", kp, ang);
        CHECKF(ang <= 10.0, "mean joint angle error %.2f deg", ang);
    }
    /* how the error grows with the noise (the figure of issue 3): with
     * sigma = 10 mm per axis on 2-4.5 cm phalanges one keypoint's direction
     * is uncertain by ~20 deg, and the estimate is the posterior's mode
     * under the angle prior (a second start from mid-range changes nothing:
     * no local minima), so ~10 deg is what the data allow; measured 5.1, 7.6
     * and 9.7 deg at 2.5, 5 and 10 mm */
    const double sig[3] = {0.0025, 0.005, 0.010};
    double prev = 0, first = 0;
    for (int i = 0; i < 3; i++) {
        double kp, ang;
        run_ik_trials_sigma(sig[i], 1, &kp, &ang);
        fprintf(stderr, "  template, %.1f mm keypoint noise: mean |joint angle error| %.2f deg\n", 1e3 * sig[i], ang);
        CHECK(ang > prev); /* more noise, more error */
        if (i == 0) first = ang;
        prev = ang;
    }
    CHECKF(first < 0.6 * prev, "2.5 mm noise %.2f deg vs 10 mm %.2f deg", first, prev);
}

/* A tracker's gross errors: 3 of the 25 keypoints 50 mm off. The robust
 * reweighing (ik.c, IK_ROBUST) keeps the joint angles near those of the
 * noisy keypoints alone; least squares let the outliers bend the fingers. */
static void test_ik_outliers(void) {
    double kp0, ang0, kp3, ang3;
    run_ik_trials_outliers(0.010, 0, 1, &kp0, &ang0);
    run_ik_trials_outliers(0.010, 3, 1, &kp3, &ang3);
    fprintf(stderr, "  template, 10 mm noise: mean |joint angle error| %.2f deg; with 3 keypoints 50 mm off: %.2f deg, "
            "keypoints %.2f -> %.2f mm from the true ones\n", ang0, ang3, kp0, kp3);
    /* measured +0.49 deg / +1.50 mm; least squares (IK_ROBUST 0) gave
     * +1.37 deg / +2.69 mm */
    CHECKF(ang3 <= ang0 + 1.0, "outliers: %.2f deg against %.2f deg without", ang3, ang0);
    CHECKF(kp3 <= kp0 + 2.0, "outliers: %.2f mm against %.2f mm without", kp3, kp0);
}

static void test_ik_arguments(void) {
    hs_model *m = NULL;
    CHECK_OK(tm_make_synthetic(1, 22, &m));
    double beta[1] = {1}, kp[75] = {0}, th[HS__MAX_DOFS];
    int32_t present[25] = {0};
    present[0] = present[6] = present[11] = present[16] = 1;
    CHECK_ERR(hs_model_fit_keypoints(m, beta, 1, kp, 75, present, 25, 0, th, m->ndof, NULL), HS_ERR_INVALID_ARGUMENT);
    CHECK(strstr(hs_last_error(), "at least 4") != NULL);
    present[21] = 1;
    present[0] = 0;
    CHECK_ERR(hs_model_fit_keypoints(m, beta, 1, kp, 75, present, 25, 0, th, m->ndof, NULL), HS_ERR_INVALID_ARGUMENT);
    CHECK(strstr(hs_last_error(), "wrist") != NULL);
    present[0] = 1;
    kp[3 * 16 + 1] = NAN;
    CHECK_ERR(hs_model_fit_keypoints(m, beta, 1, kp, 75, present, 25, 0, th, m->ndof, NULL), HS_ERR_INVALID_ARGUMENT);
    CHECK(strstr(hs_last_error(), "ring-finger-phalanx-proximal") != NULL);
    kp[3 * 16 + 1] = 0;
    CHECK_ERR(hs_model_fit_keypoints(m, beta, 1, kp, 74, present, 25, 0, th, m->ndof, NULL), HS_ERR_BUFFER_TOO_SMALL);
    CHECK_ERR(hs_model_fit_keypoints(m, beta, 1, kp, 75, present, 25, 0, th, m->ndof - 1, NULL), HS_ERR_BUFFER_TOO_SMALL);
    CHECK_ERR(hs_model_fit_keypoints(NULL, beta, 1, kp, 75, present, 25, 0, th, m->ndof, NULL), HS_ERR_INVALID_ARGUMENT);
    /* all keypoints at one spot: degenerate, but still an answer, not a crash */
    CHECK_OK(hs_model_fit_keypoints(m, beta, 1, kp, 75, present, 25, 0, th, m->ndof, NULL));
    hs_model_destroy(m);
}

int main(void) {
    RUN(test_rotvec_roundtrip);
    RUN(test_ik_exact);
    RUN(test_ik_noisy);
    RUN(test_ik_outliers);
    RUN(test_ik_arguments);
    return test_summary();
}
