/*
 * test_pose.c — forward kinematics and linear blend skinning: every analytic
 * Jacobian against central finite differences, the public pose call, and
 * its argument checking.
 */
#include "pose.h"
#include "test_models.h"

#define H 1e-6
#define TOL 1e-6

/* The posed position of vertex v for given (theta, neutral x, L, weights). */
typedef struct {
    hs_model *m;
    double theta[HS__MAX_DOFS];
    double L[75];
    double x[3];
    int v;
} case_t;

static void posed(case_t *c, double *p) {
    hs__fk fk;
    hs__fk_compute(c->m, c->L, c->theta, &fk);
    hs__lbs_vertex(c->m, &fk, c->L, c->v, c->x, p);
}

/* Relative error of an analytic column against FD, with a floor on the
 * scale so that zero columns are compared absolutely (1e-6 m/unit). */
static double col_err(const double *ja, const double *jn, int stride, int col) {
    double e = 0, s = 0;
    for (int r = 0; r < 3; r++) {
        double a = ja[r * stride + col], n = jn[r];
        e += (a - n) * (a - n);
        s += a * a;
    }
    return sqrt(e) / fmax(sqrt(s), 1e-3);
}

static double fd_param(case_t *c, double *param, double *out) {
    double old = *param, pp[3], pm[3];
    *param = old + H; posed(c, pp);
    *param = old - H; posed(c, pm);
    *param = old;
    for (int r = 0; r < 3; r++) out[r] = (pp[r] - pm[r]) / (2 * H);
    return 0;
}

static void setup(case_t *c, hs_model *m, tu_rng *rng, int v) {
    c->m = m;
    c->v = v;
    tm_random_pose(m, rng, c->theta);
    double beta[8] = {1, 0.3, -0.5, 0.8, 0, 0, 0, 0};
    double *V = malloc(sizeof(double) * 3 * m->nv);
    hs__shape_eval(m, beta, V, c->L);
    memcpy(c->x, &V[3 * v], sizeof c->x);
    free(V);
}

static void test_jacobian_theta(void) {
    hs_model *m = NULL;
    CHECK_OK(tm_make_synthetic(3, 11, &m));
    tu_rng rng = {5};
    double worst = 0;
    for (int trial = 0; trial < 200; trial++) {
        case_t c;
        setup(&c, m, &rng, (int)(tu_uniform(&rng) * m->nv));
        if (trial == 0) { c.theta[3] = c.theta[4] = c.theta[5] = 0; }            /* identity rotation */
        if (trial == 1) { c.theta[3] = 1e-9; c.theta[4] = -2e-9; c.theta[5] = 0; } /* series branch */
        if (trial == 2) { c.theta[3] = 3.0; c.theta[4] = 0.5; c.theta[5] = -0.4; } /* near pi */
        hs__fk fk;
        hs__fk_compute(m, c.L, c.theta, &fk);
        double J[3 * HS__MAX_DOFS], n[3];
        hs__lbs_jac_theta(m, &fk, c.L, c.theta, c.v, c.x, J);
        for (int d = 0; d < m->ndof; d++) {
            fd_param(&c, &c.theta[d], n);
            double e = col_err(J, n, m->ndof, d);
            if (e > worst) worst = e;
            CHECKF(e <= TOL, "trial %d dof %d (%s): rel err %.3g", trial, d, m->dofs[d].name, e);
        }
    }
    fprintf(stderr, "  theta: worst relative error %.3g\n", worst);
    hs_model_destroy(m);
}

static void test_jacobian_vertex_joints_weights(void) {
    hs_model *m = NULL;
    CHECK_OK(tm_make_synthetic(3, 12, &m));
    tu_rng rng = {6};
    double worst_x = 0, worst_l = 0, worst_w = 0;
    for (int trial = 0; trial < 100; trial++) {
        case_t c;
        setup(&c, m, &rng, (int)(tu_uniform(&rng) * m->nv));
        hs__fk fk;
        hs__fk_compute(m, c.L, c.theta, &fk);
        double Jx[9], JL[3 * 75], Jw[12], n[3];
        hs__lbs_jac_vertex(m, &fk, c.v, Jx);
        hs__lbs_jac_joints(m, &fk, c.v, JL);
        hs__lbs_jac_weights(m, &fk, c.L, c.v, c.x, Jw);
        for (int e = 0; e < 3; e++) {
            fd_param(&c, &c.x[e], n);
            double err = col_err(Jx, n, 3, e);
            worst_x = fmax(worst_x, err);
            CHECKF(err <= TOL, "trial %d d/dx[%d]: %.3g", trial, e, err);
        }
        for (int i = 0; i < 75; i++) {
            fd_param(&c, &c.L[i], n);
            double err = col_err(JL, n, 75, i);
            worst_l = fmax(worst_l, err);
            CHECKF(err <= TOL, "trial %d d/dL[%d]: %.3g", trial, i, err);
        }
        for (int s = 0; s < HS_MAX_INFLUENCES; s++) {
            /* p is linear in each weight (no renormalization inside LBS) */
            double *w = &m->skin_w[4 * c.v + s];
            fd_param(&c, w, n);
            double err = col_err(Jw, n, 4, s);
            worst_w = fmax(worst_w, err);
            CHECKF(err <= TOL, "trial %d d/dw[%d]: %.3g", trial, s, err);
        }
    }
    fprintf(stderr, "  x: %.3g  L: %.3g  w: %.3g (worst relative errors)\n", worst_x, worst_l, worst_w);
    hs_model_destroy(m);
}

/* The posed joint positions g_j (the keypoint term's) against FD in theta
 * and in the rest joint locations L, for every joint. */
static void joint_pos(case_t *c, int j, double *g) {
    hs__fk fk;
    hs__fk_compute(c->m, c->L, c->theta, &fk);
    memcpy(g, &fk.g[3 * j], sizeof(double) * 3);
}
static void fd_joint(case_t *c, int j, double *param, double *out) {
    double old = *param, pp[3], pm[3];
    *param = old + H; joint_pos(c, j, pp);
    *param = old - H; joint_pos(c, j, pm);
    *param = old;
    for (int r = 0; r < 3; r++) out[r] = (pp[r] - pm[r]) / (2 * H);
}

static void test_jacobian_joint_positions(void) {
    hs_model *m = NULL;
    CHECK_OK(tm_make_synthetic(3, 13, &m));
    tu_rng rng = {7};
    double worst_t = 0, worst_l = 0;
    int moved_by_own_dof = 0;
    for (int trial = 0; trial < 40; trial++) {
        case_t c;
        setup(&c, m, &rng, 0);
        hs__fk fk;
        hs__fk_compute(m, c.L, c.theta, &fk);
        for (int j = 0; j < HS_NUM_JOINTS; j++) {
            double Jt[3 * HS__MAX_DOFS], JL[3 * 75], n[3];
            hs__fk_joint_jacobians(m, &fk, c.theta, j, Jt, JL);
            for (int d = 0; d < m->ndof; d++) {
                fd_joint(&c, j, &c.theta[d], n);
                const double e = col_err(Jt, n, m->ndof, d);
                worst_t = fmax(worst_t, e);
                CHECKF(e <= TOL, "trial %d joint %d dof %d (%s): rel err %.3g", trial, j, d, m->dofs[d].name, e);
                if (m->dofs[d].joint == j && fabs(n[0]) + fabs(n[1]) + fabs(n[2]) > 1e-9) moved_by_own_dof++;
            }
            for (int i = 0; i < 75; i++) {
                fd_joint(&c, j, &c.L[i], n);
                const double e = col_err(JL, n, 75, i);
                worst_l = fmax(worst_l, e);
                CHECKF(e <= TOL, "trial %d joint %d d/dL[%d]: rel err %.3g", trial, j, i, e);
            }
        }
    }
    CHECK(moved_by_own_dof == 0); /* a joint's own rotation does not move it */
    fprintf(stderr, "  joint positions: theta %.3g  L %.3g (worst relative errors)\n", worst_t, worst_l);
    hs_model_destroy(m);
}

static void test_jacobian_beta(void) {
    const int K = 5;
    hs_model *m = NULL;
    CHECK_OK(tm_make_synthetic(K, 13, &m));
    tu_rng rng = {7};
    double beta[5] = {1, 0.2, -0.7, 0.4, 1.1}, worst = 0;
    double *V = malloc(sizeof(double) * 3 * m->nv);
    for (int trial = 0; trial < 100; trial++) {
        double theta[HS__MAX_DOFS], L[75];
        tm_random_pose(m, &rng, theta);
        int v = (int)(tu_uniform(&rng) * m->nv);
        hs__shape_eval(m, beta, V, L);
        hs__fk fk;
        hs__fk_compute(m, L, theta, &fk);
        double J[3 * 5];
        hs__lbs_jac_beta(m, &fk, v, J);
        for (int k = 0; k < K; k++) {
            double pp[3], pm[3], n[3], b0 = beta[k];
            beta[k] = b0 + H; hs__shape_eval(m, beta, V, L); hs__fk_compute(m, L, theta, &fk);
            hs__lbs_vertex(m, &fk, L, v, &V[3 * v], pp);
            beta[k] = b0 - H; hs__shape_eval(m, beta, V, L); hs__fk_compute(m, L, theta, &fk);
            hs__lbs_vertex(m, &fk, L, v, &V[3 * v], pm);
            beta[k] = b0;
            for (int r = 0; r < 3; r++) n[r] = (pp[r] - pm[r]) / (2 * H);
            double err = col_err(J, n, K, k);
            worst = fmax(worst, err);
            CHECKF(err <= TOL, "trial %d d/dbeta[%d]: %.3g", trial, k, err);
        }
    }
    fprintf(stderr, "  beta: worst relative error %.3g\n", worst);
    free(V);
    hs_model_destroy(m);
}

/* The fast whole-mesh skinning and the per-vertex one agree; rest pose at
 * the origin with zero rotation reproduces the neutral mesh. */
static void test_lbs_consistency(void) {
    hs_model *m = NULL;
    CHECK_OK(tm_make_synthetic(2, 14, &m));
    tu_rng rng = {8};
    double theta[HS__MAX_DOFS], beta[2] = {1, 0.5}, L[75];
    double *V = malloc(sizeof(double) * 3 * m->nv), *P = malloc(sizeof(double) * 3 * m->nv);
    hs__shape_eval(m, beta, V, L);
    tm_random_pose(m, &rng, theta);
    hs__fk fk;
    hs__fk_compute(m, L, theta, &fk);
    hs__lbs(m, &fk, V, L, P);
    double worst = 0;
    for (int v = 0; v < m->nv; v++) {
        double p[3];
        hs__lbs_vertex(m, &fk, L, v, &V[3 * v], p);
        for (int e = 0; e < 3; e++) worst = fmax(worst, fabs(p[e] - P[3 * v + e]));
    }
    CHECKF(worst < 1e-14, "lbs vs lbs_vertex: %.3g", worst);
    /* the rest pose with the wrist placed at its rest location reproduces
     * the neutral mesh and skeleton */
    memset(theta, 0, sizeof theta);
    memcpy(theta, L, 3 * sizeof(double));
    hs__fk_compute(m, L, theta, &fk);
    hs__lbs(m, &fk, V, L, P);
    worst = 0;
    for (int i = 0; i < 3 * m->nv; i++) worst = fmax(worst, fabs(P[i] - V[i]));
    CHECKF(worst < 1e-15, "rest pose moved a vertex by %.3g", worst);
    /* joints of the rest pose are the rest joints */
    for (int j = 0; j < HS_NUM_JOINTS; j++)
        for (int e = 0; e < 3; e++) CHECK(fabs(fk.g[3 * j + e] - L[3 * j + e]) < 1e-15);
    free(V); free(P);
    hs_model_destroy(m);
}

/* Bending a finger moves only vertices skinned to that finger. */
static void test_finger_isolation(void) {
    hs_model *m = NULL;
    CHECK_OK(tm_make_synthetic(1, 15, &m));
    double theta[HS__MAX_DOFS] = {0}, beta[1] = {1};
    int d = -1;
    for (int i = 0; i < m->ndof; i++)
        if (strcmp(m->dofs[i].name, "index-finger-phalanx-intermediate.flex") == 0) d = i;
    CHECK(d >= 0);
    if (d < 0) { hs_model_destroy(m); return; }
    theta[d] = 1.0;
    double *P0 = malloc(sizeof(double) * 3 * m->nv), *P1 = malloc(sizeof(double) * 3 * m->nv);
    double zero[HS__MAX_DOFS] = {0};
    CHECK_OK(hs_model_pose(m, beta, 1, zero, m->ndof, P0, 3 * m->nv, NULL, 0));
    CHECK_OK(hs_model_pose(m, beta, 1, theta, m->ndof, P1, 3 * m->nv, NULL, 0));
    for (int v = 0; v < m->nv; v++) {
        bool skinned = false;
        for (int s = 0; s < 4; s++)
            if (m->skin_w[4 * v + s] > 0 && (m->skin_j[4 * v + s] >= 7 && m->skin_j[4 * v + s] <= 9)) skinned = true;
        double mv = 0;
        for (int e = 0; e < 3; e++) mv = fmax(mv, fabs(P1[3 * v + e] - P0[3 * v + e]));
        if (skinned) CHECK(mv > 1e-6);
        else CHECKF(mv == 0.0, "vertex %d moved %.3g", v, mv);
    }
    free(P0); free(P1);
    hs_model_destroy(m);
}

static void test_pose_arguments(void) {
    hs_model *m = NULL;
    CHECK_OK(tm_make_synthetic(2, 16, &m));
    double beta[2] = {1, 0}, theta[HS__MAX_DOFS] = {0}, joints[75];
    size_t nv3 = 3 * (size_t)m->nv;
    double *P = malloc(sizeof(double) * nv3);
    int nd = m->ndof;
    CHECK_ERR(hs_model_pose(NULL, beta, 2, theta, nd, P, nv3, NULL, 0), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_model_pose(m, NULL, 2, theta, nd, P, nv3, NULL, 0), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_model_pose(m, beta, 1, theta, nd, P, nv3, NULL, 0), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_model_pose(m, beta, 2, theta, nd - 1, P, nv3, NULL, 0), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_model_pose(m, beta, 2, theta, nd, P, nv3 - 1, NULL, 0), HS_ERR_BUFFER_TOO_SMALL);
    CHECK_ERR(hs_model_pose(m, beta, 2, theta, nd, P, nv3, joints, 74), HS_ERR_BUFFER_TOO_SMALL);
    theta[7] = NAN;
    CHECK_ERR(hs_model_pose(m, beta, 2, theta, nd, P, nv3, NULL, 0), HS_ERR_INVALID_ARGUMENT);
    CHECK(strstr(hs_last_error(), "theta") != NULL);
    theta[7] = 0;
    beta[1] = INFINITY;
    CHECK_ERR(hs_model_pose(m, beta, 2, theta, nd, P, nv3, NULL, 0), HS_ERR_INVALID_ARGUMENT);
    beta[1] = 0;
    CHECK_OK(hs_model_pose(m, beta, 2, theta, nd, P, nv3, joints, 75));
    CHECK(hs_last_error()[0] == '\0');
    /* a destroyed-looking handle is refused, not dereferenced blindly */
    hs_model fake;
    memset(&fake, 0, sizeof fake);
    CHECK_ERR(hs_model_pose(&fake, beta, 2, theta, nd, P, nv3, NULL, 0), HS_ERR_INVALID_ARGUMENT);
    CHECK(hs_model_num_vertices(NULL) == 0);
    hs_model_destroy(NULL);
    free(P);
    hs_model_destroy(m);
}

/* Distance from p to the segment a..b. */
static double segment_distance(const double *p, const double *a, const double *b) {
    double ab[3], ap[3], t = 0, n = 0, d = 0;
    for (int e = 0; e < 3; e++) { ab[e] = b[e] - a[e]; ap[e] = p[e] - a[e]; t += ab[e] * ap[e]; n += ab[e] * ab[e]; }
    t = n > 0 ? fmin(1, fmax(0, t / n)) : 0;
    for (int e = 0; e < 3; e++) d += (a[e] + t * ab[e] - p[e]) * (a[e] + t * ab[e] - p[e]);
    return sqrt(d);
}

/* The named presets: within the joint limits, rest all zero, the fist's
 * thumb across the index and middle fingers (the old preview's thumb, flexed
 * into the palm, had its IP joint 48 mm from either finger's middle phalanx:
 * this check fails on it), and bad arguments refused with a message. */
static void test_pose_presets(void) {
    hs_model *m = NULL;
    CHECK_OK(hs_model_create_template(&m));
    if (!m) return;
    int nd = m->ndof, n = 0;
    double theta[HS__MAX_DOFS], beta[1] = {1}, J[75];
    double *P = malloc(sizeof(double) * 3 * (size_t)m->nv);
    for (; hs_pose_preset_name(n); n++) {
        const char *name = hs_pose_preset_name(n);
        CHECK_OK(hs_model_pose_preset(m, name, theta, (size_t)nd));
        int moved = 0;
        for (int d = 0; d < nd; d++) {
            CHECKF(theta[d] >= m->dofs[d].lower && theta[d] <= m->dofs[d].upper, "%s: %s = %g", name,
                   m->dofs[d].name, theta[d]);
            if (m->dofs[d].kind != HS__DOF_JOINT) CHECK(theta[d] == 0);
            moved |= theta[d] != 0;
        }
        CHECKF(moved == (strcmp(name, "rest") != 0), "%s", name);
    }
    CHECK(n == 4);
    CHECK(hs_pose_preset_name(-1) == NULL);
    CHECK_OK(hs_model_pose_preset(m, "fist", theta, (size_t)nd));
    CHECK_OK(hs_model_pose(m, beta, 1, theta, (size_t)nd, P, 3 * (size_t)m->nv, J, 75));
    const double *ip = &J[3 * hs_joint_index("thumb-phalanx-distal")];
    double d_index = segment_distance(ip, &J[3 * hs_joint_index("index-finger-phalanx-intermediate")],
                                      &J[3 * hs_joint_index("index-finger-phalanx-distal")]);
    double d_middle = segment_distance(ip, &J[3 * hs_joint_index("middle-finger-phalanx-intermediate")],
                                       &J[3 * hs_joint_index("middle-finger-phalanx-distal")]);
    CHECKF(fmin(d_index, d_middle) < 0.025, "thumb IP %.1f / %.1f mm from the index / middle phalanx",
           1000 * d_index, 1000 * d_middle);
    CHECK_ERR(hs_model_pose_preset(m, "wave", theta, (size_t)nd), HS_ERR_INVALID_ARGUMENT);
    CHECK(strstr(hs_last_error(), "'wave'") && strstr(hs_last_error(), "fist, point"));
    CHECK_ERR(hs_model_pose_preset(m, "fist", theta, (size_t)nd - 1), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_model_pose_preset(m, NULL, theta, (size_t)nd), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_model_pose_preset(m, "fist", NULL, (size_t)nd), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_model_pose_preset(NULL, "fist", theta, (size_t)nd), HS_ERR_INVALID_ARGUMENT);
    free(P);
    hs_model_destroy(m);
}

int main(void) {
    RUN(test_jacobian_theta);
    RUN(test_jacobian_vertex_joints_weights);
    RUN(test_jacobian_joint_positions);
    RUN(test_jacobian_beta);
    RUN(test_lbs_consistency);
    RUN(test_finger_isolation);
    RUN(test_pose_arguments);
    RUN(test_pose_presets);
    return test_summary();
}
