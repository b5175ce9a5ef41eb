/*
 * ik.c — inverse kinematics from keypoints: a rigid start (Horn's absolute
 * orientation on the palm joints), then Levenberg-Marquardt on all pose DOFs
 * with soft joint limits and a Gaussian prior on the joint angles, weighted
 * against the keypoints' noise level: the model's learned pose prior if it
 * has one (hs_model.pose_*), else one per angle (mean: the middle of its
 * range, sigma: a quarter of the range). It settles DOFs the keypoints do
 * not determine and keeps noisy keypoints from bending short bones wildly.
 */
#include "ik.h"

#include "linalg.h"
#include "pose.h"
#include "skeleton.h"

#include <stdlib.h>
#include <string.h>

#define IK_MAX_ITER 100
#define IK_LIMIT_WEIGHT 1.0  /* residual per radian outside a limit (keypoints are in metres) */
#ifndef IK_ROBUST
#define IK_ROBUST 2.0        /* keypoints beyond this many median distances are weighed down */
#endif
#define IK_ROBUST_PASSES 3

/* Rotation R minimizing sum |R s_i - t_i|^2 for centred point sets (Horn 1987). */
static void horn_rotation(int n, const double *src, const double *dst, double *R) {
    double S[3][3] = {{0}};
    for (int i = 0; i < n; i++)
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++) S[a][b] += src[3 * i + a] * dst[3 * i + b];
    double N[4][4] = {
        {S[0][0] + S[1][1] + S[2][2], S[1][2] - S[2][1], S[2][0] - S[0][2], S[0][1] - S[1][0]},
        {S[1][2] - S[2][1], S[0][0] - S[1][1] - S[2][2], S[0][1] + S[1][0], S[2][0] + S[0][2]},
        {S[2][0] - S[0][2], S[0][1] + S[1][0], -S[0][0] + S[1][1] - S[2][2], S[1][2] + S[2][1]},
        {S[0][1] - S[1][0], S[2][0] + S[0][2], S[1][2] + S[2][1], -S[0][0] - S[1][1] + S[2][2]}};
    double V[16], ev[4];
    hs__sym_eigen(4, &N[0][0], ev, V); /* descending: column 0 is the best rotation's quaternion */
    double w = V[0], x = V[4], y = V[8], z = V[12];
    R[0] = w * w + x * x - y * y - z * z; R[1] = 2 * (x * y - w * z);         R[2] = 2 * (x * z + w * y);
    R[3] = 2 * (x * y + w * z);         R[4] = w * w - x * x + y * y - z * z; R[5] = 2 * (y * z - w * x);
    R[6] = 2 * (x * z - w * y);         R[7] = 2 * (y * z + w * x);         R[8] = w * w - x * x - y * y + z * z;
}

void hs__matrix_to_rotvec(const double *R, double *w) {
    double c = 0.5 * (R[0] + R[4] + R[8] - 1.0);
    double v[3] = {R[7] - R[5], R[2] - R[6], R[3] - R[1]}; /* 2 sin(ang) axis */
    /* atan2, not acos: acos loses half the digits near 0 and pi */
    double ang = atan2(0.5 * hs__v3_norm(v), c);
    if (ang < 1e-6) {
        w[0] = 0.5 * v[0]; w[1] = 0.5 * v[1]; w[2] = 0.5 * v[2];
        return;
    }
    if (ang < 3.14159265358979323846 - 1e-3) {
        double f = ang / (2 * sin(ang));
        w[0] = f * v[0]; w[1] = f * v[1]; w[2] = f * v[2];
        return;
    }
    /* near pi: the axis from the symmetric part, R = 2 a a^T - I */
    int k = 0;
    if (R[4] > R[3 * k + k]) k = 1;
    if (R[8] > R[3 * k + k]) k = 2;
    double a[3];
    a[k] = sqrt(fmax(0.0, 0.5 * (R[4 * k] + 1)));
    for (int i = 0; i < 3; i++)
        if (i != k) a[i] = (R[3 * i + k] + R[3 * k + i]) / (4 * a[k]);
    double n = hs__v3_norm(a);
    if (hs__v3_dot(a, v) < 0) n = -n; /* pick the sign that matches sin(ang) > 0 */
    for (int i = 0; i < 3; i++) w[i] = ang * a[i] / n;
}

/* Solve the n x n SPD system A x = b in place by Cholesky; false if not SPD. */
static bool cholesky_solve(int n, double *A, double *b) {
    for (int j = 0; j < n; j++) {
        double d = A[j * n + j];
        for (int k = 0; k < j; k++) d -= A[j * n + k] * A[j * n + k];
        if (!(d > 0)) return false;
        d = sqrt(d);
        A[j * n + j] = d;
        for (int i = j + 1; i < n; i++) {
            double s = A[i * n + j];
            for (int k = 0; k < j; k++) s -= A[i * n + k] * A[j * n + k];
            A[i * n + j] = s / d;
        }
    }
    for (int i = 0; i < n; i++) {
        double s = b[i];
        for (int k = 0; k < i; k++) s -= A[i * n + k] * b[k];
        b[i] = s / A[i * n + i];
    }
    for (int i = n - 1; i >= 0; i--) {
        double s = b[i];
        for (int k = i + 1; k < n; k++) s -= A[k * n + i] * b[k];
        b[i] = s / A[i * n + i];
    }
    return true;
}

static bool is_strict_ancestor(int a, int j) {
    for (j = hs__joint_parent[j]; j >= 0; j = hs__joint_parent[j])
        if (j == a) return true;
    return false;
}

/* Cost and, if JtJ != NULL, the normal equations of the IK energy. */
static double ik_energy(const hs_model *m, const double *L, const double *kp, const int32_t *present,
                        const double *wt, double sigma, const double *theta, double *JtJ, double *Jtr) {
    const int nd = m->ndof;
    hs__fk fk;
    hs__fk_compute(m, L, theta, &fk);
    if (JtJ) {
        memset(JtJ, 0, sizeof(double) * nd * nd);
        memset(Jtr, 0, sizeof(double) * nd);
    }
    double cost = 0;
    double J[3 * HS__MAX_DOFS];
    for (int j = 0; j < HS_NUM_JOINTS; j++) {
        if (!present[j]) continue;
        double r[3];
        hs__v3_sub(&fk.g[3 * j], &kp[3 * j], r);
        const double w = wt ? wt[j] : 1.0;
        cost += w * hs__v3_dot(r, r);
        if (!JtJ) continue;
        memset(J, 0, sizeof J);
        double q[3];
        hs__v3_sub(&fk.g[3 * j], theta, q);
        double K[9] = {0, q[2], -q[1], -q[2], 0, q[0], q[1], -q[0], 0}, KJ[9];
        hs__m3_mul(K, fk.Jl, KJ);
        for (int d = 0; d < nd; d++) {
            const hs__dof *dof = &m->dofs[d];
            if (dof->kind == HS__DOF_TRANSLATION) J[dof->axis * nd + d] = 1;
            else if (dof->kind == HS__DOF_ROTATION)
                for (int c = 0; c < 3; c++) J[c * nd + d] = KJ[3 * c + dof->axis];
            else if (is_strict_ancestor(dof->joint, j)) {
                double rel[3], t[3];
                hs__v3_sub(&fk.g[3 * j], &fk.g[3 * dof->joint], rel);
                hs__v3_cross(&fk.axis[3 * d], rel, t);
                for (int c = 0; c < 3; c++) J[c * nd + d] = t[c];
            }
        }
        for (int a = 0; a < nd; a++) {
            for (int c = 0; c < 3; c++) Jtr[a] += w * J[c * nd + a] * r[c];
            for (int b = 0; b <= a; b++) {
                double s = J[a] * J[b] + J[nd + a] * J[nd + b] + J[2 * nd + a] * J[2 * nd + b];
                JtJ[a * nd + b] += w * s;
            }
        }
    }
    /* a model's learned pose prior (MAP under it: keypoint residuals in
     * metres, so the Mahalanobis residuals are scaled by the keypoint noise) */
    const bool learned = m->pose_n == nd - 6 && m->pose_n > 0;
    if (learned) {
        const int n = m->pose_n;
        const double *W = m->pose_whiten, *mu = m->pose_mean;
        for (int i = 0; i < n; i++) {
            double r = 0;
            for (int j = 0; j <= i; j++) r += W[i * n + j] * (theta[6 + j] - mu[j]);
            r *= sigma;
            cost += r * r;
            if (!JtJ) continue;
            for (int a = 0; a <= i; a++) {
                const double ja = sigma * W[i * n + a];
                Jtr[6 + a] += ja * r;
                for (int b = 0; b <= a; b++) JtJ[(6 + a) * nd + 6 + b] += ja * sigma * W[i * n + b];
            }
        }
    }
    for (int d = 6; d < nd; d++) { /* soft limits and the generic angle prior */
        const hs__dof *dof = &m->dofs[d];
        double th = theta[d], viol = th > dof->upper ? th - dof->upper : (th < dof->lower ? th - dof->lower : 0);
        double wp = learned ? 0.0 : sigma / (0.25 * (dof->upper - dof->lower) + 1e-3); /* metres per radian */
        double rl = IK_LIMIT_WEIGHT * viol, rr = wp * (th - 0.5 * (dof->lower + dof->upper));
        cost += rl * rl + rr * rr;
        if (JtJ) {
            double jl = viol != 0 ? IK_LIMIT_WEIGHT : 0;
            JtJ[d * nd + d] += jl * jl + wp * wp;
            Jtr[d] += jl * rl + wp * rr;
        }
    }
    if (JtJ)
        for (int a = 0; a < nd; a++)
            for (int b = a + 1; b < nd; b++) JtJ[a * nd + b] = JtJ[b * nd + a];
    return cost;
}

/* Levenberg-Marquardt on the IK energy from theta (updated); returns the
 * iterations. */
static int ik_lm(const hs_model *m, const double *L, const double *kp, const int32_t *present, const double *wt,
                 double sigma, double *theta) {
    const int nd = m->ndof;
    double A[HS__MAX_DOFS * HS__MAX_DOFS], g[HS__MAX_DOFS], JtJ[HS__MAX_DOFS * HS__MAX_DOFS];
    double trial[HS__MAX_DOFS];
    double mu = 1e-4, cost = ik_energy(m, L, kp, present, wt, sigma, theta, JtJ, g);
    int it = 0;
    for (; it < IK_MAX_ITER; it++) {
        bool improved = false;
        for (int tries = 0; tries < 12 && !improved; tries++) {
            memcpy(A, JtJ, sizeof(double) * nd * nd);
            for (int d = 0; d < nd; d++) { A[d * nd + d] += mu * (1.0 + JtJ[d * nd + d]); trial[d] = -g[d]; }
            if (!cholesky_solve(nd, A, trial)) { mu *= 10; continue; }
            for (int d = 0; d < nd; d++) trial[d] += theta[d];
            double c2 = ik_energy(m, L, kp, present, wt, sigma, trial, NULL, NULL);
            if (c2 < cost) {
                double gain = cost - c2;
                memcpy(theta, trial, sizeof(double) * nd);
                cost = ik_energy(m, L, kp, present, wt, sigma, theta, JtJ, g);
                mu = fmax(mu * 0.3, 1e-10);
                improved = true;
                if (gain < 1e-14 * (1 + cost)) it = IK_MAX_ITER; /* converged */
            } else {
                mu *= 10;
            }
        }
        if (!improved) break;
    }
    return it > IK_MAX_ITER ? IK_MAX_ITER : it;
}

static int cmp_dist(const void *a, const void *b) {
    const double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

double hs__kp_robust_threshold(double *dist, size_t n, double factor) {
    if (!n) return HS__KP_ROBUST_FLOOR;
    qsort(dist, n, sizeof(double), cmp_dist);
    return fmax(HS__KP_ROBUST_FLOOR, factor * dist[n / 2]);
}

/* Distances |g_j(theta) - k_j| of all 25 joints from their keypoints. */
static void joint_distances(const hs_model *m, const double *L, const double *kp, const double *theta, double *e) {
    hs__fk fk;
    hs__fk_compute(m, L, theta, &fk);
    for (int j = 0; j < HS_NUM_JOINTS; j++) {
        double r[3];
        hs__v3_sub(&fk.g[3 * j], &kp[3 * j], r);
        e[j] = hs__v3_norm(r);
    }
}

/* The robust weights at theta into wt (25); 0 when none is below 1 (all
 * keypoints within the threshold: nothing to reweigh). */
static int robust_weights(const hs_model *m, const double *L, const double *kp, const int32_t *present,
                          const double *theta, double *wt) {
    if (!(IK_ROBUST > 0)) return 0;
    double e[HS_NUM_JOINTS], sorted[HS_NUM_JOINTS];
    joint_distances(m, L, kp, theta, e);
    size_t n = 0;
    for (int j = 0; j < HS_NUM_JOINTS; j++)
        if (present[j]) sorted[n++] = e[j];
    const double c = hs__kp_robust_threshold(sorted, n, IK_ROBUST);
    int any = 0;
    for (int j = 0; j < HS_NUM_JOINTS; j++) {
        wt[j] = present[j] ? hs__kp_robust_weight(e[j], c) : 1.0;
        any |= wt[j] < 1;
    }
    return any;
}

hs_status hs__ik_solve(const hs_model *m, const double *L, const double *kp, const int32_t *present,
                       double sigma, double *theta, hs__ik_result *res) {
    const int nd = m->ndof;
    /* rigid start on the palm (joints that do not bend relative to the wrist
     * much); all present joints if fewer than 3 palm joints are given */
    static const int palm[] = {0, 1, 5, 6, 10, 11, 15, 16, 20, 21};
    int sel[HS_NUM_JOINTS], ns = 0;
    for (size_t i = 0; i < sizeof palm / sizeof palm[0]; i++)
        if (present[palm[i]]) sel[ns++] = palm[i];
    if (ns < 3) {
        ns = 0;
        for (int j = 0; j < HS_NUM_JOINTS; j++)
            if (present[j]) sel[ns++] = j;
    }
    double src[3 * HS_NUM_JOINTS], dst[3 * HS_NUM_JOINTS], cs[3] = {0}, cd[3] = {0};
    for (int i = 0; i < ns; i++)
        for (int c = 0; c < 3; c++) { cs[c] += L[3 * sel[i] + c] / ns; cd[c] += kp[3 * sel[i] + c] / ns; }
    for (int i = 0; i < ns; i++)
        for (int c = 0; c < 3; c++) {
            src[3 * i + c] = L[3 * sel[i] + c] - cs[c];
            dst[3 * i + c] = kp[3 * sel[i] + c] - cd[c];
        }
    double R[9];
    horn_rotation(ns, src, dst, R);
    memset(theta, 0, sizeof(double) * nd);
    double off[3], Ro[3];
    hs__v3_sub(&L[0], cs, off); /* wrist = cd + R (L_wrist - centroid) */
    hs__m3_mul_v(R, off, Ro);
    hs__v3_add(cd, Ro, theta);
    hs__matrix_to_rotvec(R, theta + 3);

    int it = ik_lm(m, L, kp, present, NULL, sigma, theta);
    /* a tracker's gross errors (a lost finger): reweighed least squares
     * with the keypoints farther than IK_ROBUST x the median distance
     * weighed (c / e)^2, as fits do (learn_problem.h, kp_robust) */
    for (int pass = 0; pass < IK_ROBUST_PASSES; pass++) {
        double wt[HS_NUM_JOINTS];
        if (!robust_weights(m, L, kp, present, theta, wt)) break;
        it += ik_lm(m, L, kp, present, wt, sigma, theta);
    }
    double e[HS_NUM_JOINTS], sum = 0, mx = 0;
    joint_distances(m, L, kp, theta, e);
    int np = 0;
    for (int j = 0; j < HS_NUM_JOINTS; j++) {
        if (!present[j]) continue;
        sum += e[j] * e[j];
        mx = fmax(mx, e[j]);
        np++;
    }
    if (res) {
        res->iterations = it;
        res->rms = sqrt(sum / np);
        res->max_err = mx;
    }
    for (int d = 0; d < nd; d++)
        if (!isfinite(theta[d])) return hs__error(HS_ERR_NUMERIC, "inverse kinematics diverged (DOF %d)", d);
    return HS_OK;
}

hs_status hs_model_fit_keypoints(const hs_model *m, const double *beta, size_t beta_count,
                                 const double *keypoints, size_t keypoints_count, const int32_t *present,
                                 size_t present_count, double keypoint_sigma, double *theta,
                                 size_t theta_count, double *rms) {
    const char *fn = "hs_model_fit_keypoints";
    HS_TRY(hs__model_check(m, fn));
    HS_TRY(hs__check_ptr(beta, fn, "beta"));
    HS_TRY(hs__check_ptr(keypoints, fn, "keypoints"));
    HS_TRY(hs__check_ptr(present, fn, "present"));
    HS_TRY(hs__check_ptr(theta, fn, "theta"));
    if (beta_count != (size_t)m->K)
        return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: beta has %zu values, the model has K = %d", fn,
                         beta_count, m->K);
    HS_TRY(hs__check_count(keypoints_count, 3 * HS_NUM_JOINTS, fn, "keypoints"));
    HS_TRY(hs__check_count(present_count, HS_NUM_JOINTS, fn, "present"));
    HS_TRY(hs__check_count(theta_count, (size_t)m->ndof, fn, "theta"));
    HS_TRY(hs__check_finite(beta, beta_count, fn, "beta"));
    if (!(keypoint_sigma >= 0 && keypoint_sigma < 1))
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: keypoint_sigma %g m is outside [0, 1)", fn, keypoint_sigma);
    if (keypoint_sigma == 0) keypoint_sigma = hs__ik_default_sigma(m);
    int np = 0;
    for (int j = 0; j < HS_NUM_JOINTS; j++) {
        if (!present[j]) continue;
        np++;
        for (int c = 0; c < 3; c++)
            if (!isfinite(keypoints[3 * j + c]))
                return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: keypoint '%s' is not finite", fn,
                                 hs__joint_names[j]);
    }
    if (!present[0])
        return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: the wrist keypoint is required", fn);
    if (np < 5)
        return hs__error(HS_ERR_INVALID_ARGUMENT,
                         "%s: %d keypoints given; the wrist and at least 4 more are required", fn, np);
    double L[3 * HS_NUM_JOINTS], th[HS__MAX_DOFS];
    hs__shape_eval(m, beta, NULL, L);
    hs__ik_result r;
    HS_TRY(hs__ik_solve(m, L, keypoints, present, keypoint_sigma, th, &r));
    memcpy(theta, th, sizeof(double) * (size_t)m->ndof);
    if (rms) *rms = r.rms;
    hs__clear_error();
    return HS_OK;
}

double hs__ik_default_sigma(const hs_model *m) {
    return m && m->pose_n > 0 && m->pose_n == m->ndof - 6 ? HS__IK_SIGMA_LEARNED : HS__IK_SIGMA_GENERIC;
}
