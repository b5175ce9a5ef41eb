/*
 * pose.c — shape evaluation, forward kinematics, linear blend skinning and
 * their analytic Jacobians (the maths is in pose.h).
 */
#include "pose.h"

#include "skeleton.h"

#include <string.h>

void hs__shape_eval(const hs_model *m, const double *beta, double *V, double *L) {
    if (V) {
        /* Components in groups of up to four per pass: each pass vectorizes
         * over the vertices and V is read and written K/4 times, not K. */
        const size_t n = (size_t)m->nv * 3;
        int ks[HS__MAX_COMPONENTS], nk = 0;
        for (int k = 0; k < m->K; k++)
            if (beta[k] != 0.0) ks[nk++] = k;
        if (nk == 0)
            for (size_t i = 0; i < n; i++) V[i] = 0.0;
        for (int q = 0; q < nk; q += 4) {
            const int g = nk - q < 4 ? nk - q : 4;
            const double *B[4];
            double b[4] = {0, 0, 0, 0};
            for (int t = 0; t < 4; t++) {
                int kk = ks[q + (t < g ? t : 0)];
                B[t] = m->basis_v + (size_t)kk * n;
                b[t] = t < g ? beta[kk] : 0.0;
            }
            const double *restrict B0 = B[0], *restrict B1 = B[1], *restrict B2 = B[2], *restrict B3 = B[3];
            if (q == 0)
                for (size_t i = 0; i < n; i++) V[i] = b[0] * B0[i] + b[1] * B1[i] + b[2] * B2[i] + b[3] * B3[i];
            else
                for (size_t i = 0; i < n; i++) V[i] += b[0] * B0[i] + b[1] * B1[i] + b[2] * B2[i] + b[3] * B3[i];
        }
    }
    if (L) {
        for (int i = 0; i < HS_NUM_JOINTS * 3; i++) L[i] = 0.0;
        for (int k = 0; k < m->K; k++) {
            const double *Lk = m->basis_l + (size_t)k * HS_NUM_JOINTS * 3;
            for (int i = 0; i < HS_NUM_JOINTS * 3; i++) L[i] += beta[k] * Lk[i];
        }
    }
}

/* R = rotation by angle th about the unit axis a (Rodrigues). */
static void axis_angle_matrix(const double *a, double th, double *R) {
    double c = cos(th), s = sin(th), C = 1.0 - c;
    double x = a[0], y = a[1], z = a[2];
    R[0] = c + x * x * C;     R[1] = x * y * C - z * s; R[2] = x * z * C + y * s;
    R[3] = y * x * C + z * s; R[4] = c + y * y * C;     R[5] = y * z * C - x * s;
    R[6] = z * x * C - y * s; R[7] = z * y * C + x * s; R[8] = c + z * z * C;
}

void hs__rotvec_to_matrix(const double *w, double *R) {
    double th = hs__v3_norm(w);
    if (th < 1e-12) {
        /* first order: I + [w]x, exact enough below 1e-12 */
        R[0] = 1; R[1] = -w[2]; R[2] = w[1];
        R[3] = w[2]; R[4] = 1; R[5] = -w[0];
        R[6] = -w[1]; R[7] = w[0]; R[8] = 1;
        return;
    }
    double a[3] = {w[0] / th, w[1] / th, w[2] / th};
    axis_angle_matrix(a, th, R);
}

void hs__rotvec_left_jacobian(const double *w, double *J) {
    double th2 = hs__v3_dot(w, w), th = sqrt(th2);
    double A, Bc; /* J = I + A [w]x + Bc [w]x^2 */
    if (th < 1e-4) { /* series, accurate to ~1e-17 here */
        A = 0.5 - th2 / 24.0;
        Bc = 1.0 / 6.0 - th2 / 120.0;
    } else {
        A = (1.0 - cos(th)) / th2;
        Bc = (th - sin(th)) / (th2 * th);
    }
    double K[9] = {0, -w[2], w[1], w[2], 0, -w[0], -w[1], w[0], 0}, K2[9];
    hs__m3_mul(K, K, K2);
    for (int i = 0; i < 9; i++) J[i] = A * K[i] + Bc * K2[i];
    J[0] += 1; J[4] += 1; J[8] += 1;
}

void hs__fk_compute(const hs_model *m, const double *L, const double *theta, hs__fk *fk) {
    hs__fk_compute_skeleton(m->dofs, m->ndof, m->frames, L, theta, fk);
}

void hs__fk_compute_skeleton(const hs__dof *dofs, int ndof, const double *frames, const double *L,
                             const double *theta, hs__fk *fk) {
    hs__rotvec_to_matrix(theta + 3, fk->B);
    hs__rotvec_left_jacobian(theta + 3, fk->Jl);
    fk->g[0] = theta[0]; fk->g[1] = theta[1]; fk->g[2] = theta[2];
    int d = 0; /* DOFs of one joint are contiguous and joints come in tree order */
    while (d < ndof && dofs[d].kind != HS__DOF_JOINT) d++;
    for (int j = 1; j < HS_NUM_JOINTS; j++) {
        int p = hs__joint_parent[j];
        const double *Bp = &fk->B[9 * p];
        double off[3];
        hs__v3_sub(&L[3 * j], &L[3 * p], off);
        hs__m3_mul_v(Bp, off, &fk->g[3 * j]);
        hs__v3_add(&fk->g[3 * j], &fk->g[3 * p], &fk->g[3 * j]);
        double M[9], T[9], Rd[9];
        memcpy(M, Bp, sizeof M);
        const double *F = &frames[9 * j];
        while (d < ndof && dofs[d].joint == j) {
            const hs__dof *q = &dofs[d];
            double a[3] = {q->sign * F[q->axis], q->sign * F[3 + q->axis], q->sign * F[6 + q->axis]};
            double *u = &fk->axis[3 * d];
            hs__m3_mul_v(M, a, u);
            axis_angle_matrix(a, theta[d], Rd);
            hs__m3_mul(M, Rd, T);
            memcpy(M, T, sizeof M);
            d++;
        }
        memcpy(&fk->B[9 * j], M, sizeof M);
    }
}

/* S_i(x) = B_i (x - L_i) + g_i */
static inline void bone_transform(const hs__fk *fk, const double *L, int i, const double *x,
                                  double *o) {
    double r[3];
    hs__v3_sub(x, &L[3 * i], r);
    hs__m3_mul_v(&fk->B[9 * i], r, o);
    hs__v3_add(o, &fk->g[3 * i], o);
}

void hs__lbs_vertex(const hs_model *m, const hs__fk *fk, const double *L, int v, const double *x,
                    double *p) {
    const int32_t *ji = &m->skin_j[HS_MAX_INFLUENCES * v];
    const double *wi = &m->skin_w[HS_MAX_INFLUENCES * v];
    p[0] = p[1] = p[2] = 0.0;
    for (int s = 0; s < HS_MAX_INFLUENCES; s++) {
        if (wi[s] == 0.0) continue;
        double q[3];
        bone_transform(fk, L, ji[s], x, q);
        p[0] += wi[s] * q[0]; p[1] += wi[s] * q[1]; p[2] += wi[s] * q[2];
    }
}

/* Each joint's affine map x -> B_i x + (g_i - B_i L_i), 12 numbers. */
static void joint_affine(const hs__fk *fk, const double *L, double A[HS_NUM_JOINTS][12]) {
    for (int i = 0; i < HS_NUM_JOINTS; i++) {
        const double *B = &fk->B[9 * i];
        double bl[3];
        hs__m3_mul_v(B, &L[3 * i], bl);
        for (int r = 0; r < 3; r++) {
            A[i][4 * r] = B[3 * r]; A[i][4 * r + 1] = B[3 * r + 1]; A[i][4 * r + 2] = B[3 * r + 2];
            A[i][4 * r + 3] = fk->g[3 * i + r] - bl[r];
        }
    }
}

/* Blend a vertex's (up to 4) joint maps and apply them to x. */
static inline void skin_apply(const double A[HS_NUM_JOINTS][12], const int32_t *J, const double *W,
                              double x0, double x1, double x2, double *p) {
    const double *a0 = A[J[0]], *a1 = A[J[1]], *a2 = A[J[2]], *a3 = A[J[3]];
    double T[12];
    for (int e = 0; e < 12; e++) T[e] = W[0] * a0[e] + W[1] * a1[e] + W[2] * a2[e] + W[3] * a3[e];
    p[0] = T[0] * x0 + T[1] * x1 + T[2] * x2 + T[3];
    p[1] = T[4] * x0 + T[5] * x1 + T[6] * x2 + T[7];
    p[2] = T[8] * x0 + T[9] * x1 + T[10] * x2 + T[11];
}

void hs__lbs(const hs_model *m, const hs__fk *fk, const double *V, const double *L, double *P) {
    /* Each joint's affine map once, then per vertex a branch-free blend of
     * its 4 slots (unused slots: weight 0, joint 0) and one 3x4 apply. */
    double A[HS_NUM_JOINTS][12];
    joint_affine(fk, L, A);
    for (int v = 0; v < m->nv; v++) {
        /* read x fully before writing p: P may alias V (in-place skinning) */
        const double x0 = V[3 * v], x1 = V[3 * v + 1], x2 = V[3 * v + 2];
        skin_apply(A, &m->skin_j[4 * v], &m->skin_w[4 * v], x0, x1, x2, &P[3 * v]);
    }
}

static inline bool in_subtree(int i, int j) {
    for (; i >= 0; i = hs__joint_parent[i])
        if (i == j) return true;
    return false;
}

/* The global DOFs' columns of the Jacobian of a posed point p (3 x ndof,
 * row-major): dp/dt = I, dp/domega = -[p - t]x J_l(omega). Other columns are
 * left as they are. */
static void global_dof_columns(const hs_model *m, const hs__fk *fk, const double *theta, const double *p,
                               double *J) {
    const int nd = m->ndof;
    double r[3];
    hs__v3_sub(p, theta, r);
    double K[9] = {0, r[2], -r[1], -r[2], 0, r[0], r[1], -r[0], 0}, KJ[9]; /* -[r]x */
    hs__m3_mul(K, fk->Jl, KJ);
    for (int d = 0; d < nd; d++) {
        const hs__dof *q = &m->dofs[d];
        if (q->kind == HS__DOF_TRANSLATION) J[q->axis * nd + d] = 1.0;
        else if (q->kind == HS__DOF_ROTATION)
            for (int c = 0; c < 3; c++) J[c * nd + d] = KJ[3 * c + q->axis];
    }
}

void hs__lbs_jac_theta(const hs_model *m, const hs__fk *fk, const double *L, const double *theta,
                       int v, const double *x, double *J) {
    const int nd = m->ndof;
    memset(J, 0, sizeof(double) * 3 * (size_t)nd);
    const int32_t *ji = &m->skin_j[HS_MAX_INFLUENCES * v];
    const double *wi = &m->skin_w[HS_MAX_INFLUENCES * v];
    double S[HS_MAX_INFLUENCES][3], p[3] = {0, 0, 0};
    for (int s = 0; s < HS_MAX_INFLUENCES; s++) {
        bone_transform(fk, L, ji[s], x, S[s]);
        for (int c = 0; c < 3; c++) p[c] += wi[s] * S[s][c];
    }
    global_dof_columns(m, fk, theta, p, J); /* translation, then rotation about the wrist */
    for (int d = 0; d < nd; d++) {
        const hs__dof *q = &m->dofs[d];
        if (q->kind == HS__DOF_JOINT) {
            const double *u = &fk->axis[3 * d], *gj = &fk->g[3 * q->joint];
            for (int s = 0; s < HS_MAX_INFLUENCES; s++) {
                if (wi[s] == 0.0 || !in_subtree(ji[s], q->joint)) continue;
                double rel[3], t[3];
                hs__v3_sub(S[s], gj, rel);
                hs__v3_cross(u, rel, t);
                for (int c = 0; c < 3; c++) J[c * nd + d] += wi[s] * t[c];
            }
        }
    }
}

void hs__fk_joint_jacobians(const hs_model *m, const hs__fk *fk, const double *theta, int j, double *J_theta,
                            double *J_L) {
    const int nd = m->ndof;
    memset(J_theta, 0, sizeof(double) * 3 * (size_t)nd);
    const double *g = &fk->g[3 * j];
    global_dof_columns(m, fk, theta, g, J_theta);
    for (int d = 0; d < nd; d++) {
        const hs__dof *q = &m->dofs[d];
        if (q->kind == HS__DOF_JOINT && q->joint != j && in_subtree(j, q->joint)) { /* a joint's own DOFs do not move it */
            double rel[3], t[3];
            hs__v3_sub(g, &fk->g[3 * q->joint], rel);
            hs__v3_cross(&fk->axis[3 * d], rel, t);
            for (int c = 0; c < 3; c++) J_theta[c * nd + d] = t[c];
        }
    }
    if (!J_L) return;
    const int nc = 3 * HS_NUM_JOINTS;
    memset(J_L, 0, sizeof(double) * 3 * (size_t)nc);
    for (int q = j; q >= 0; q = hs__joint_parent[q]) {
        const int p = hs__joint_parent[q];
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++) {
                double v = 0;
                if (p >= 0) v += fk->B[9 * p + 3 * a + b];
                if (q != j) v -= fk->B[9 * q + 3 * a + b];
                J_L[a * nc + 3 * q + b] = v;
            }
    }
}

void hs__lbs_jac_vertex(const hs_model *m, const hs__fk *fk, int v, double *J) {
    const int32_t *ji = &m->skin_j[HS_MAX_INFLUENCES * v];
    const double *wi = &m->skin_w[HS_MAX_INFLUENCES * v];
    for (int e = 0; e < 9; e++) J[e] = 0.0;
    for (int s = 0; s < HS_MAX_INFLUENCES; s++)
        for (int e = 0; e < 9; e++) J[e] += wi[s] * fk->B[9 * ji[s] + e];
}

void hs__lbs_jac_joints(const hs_model *m, const hs__fk *fk, int v, double *J) {
    const int nc = HS_NUM_JOINTS * 3;
    memset(J, 0, sizeof(double) * 3 * nc);
    const int32_t *ji = &m->skin_j[HS_MAX_INFLUENCES * v];
    const double *wi = &m->skin_w[HS_MAX_INFLUENCES * v];
    for (int s = 0; s < HS_MAX_INFLUENCES; s++) {
        if (wi[s] == 0.0) continue;
        for (int mj = ji[s]; mj >= 0; mj = hs__joint_parent[mj]) {
            int pm = hs__joint_parent[mj];
            const double *Bm = &fk->B[9 * mj];
            for (int r = 0; r < 3; r++)
                for (int c = 0; c < 3; c++) {
                    double val = -Bm[3 * r + c] + (pm >= 0 ? fk->B[9 * pm + 3 * r + c] : 0.0);
                    J[r * nc + 3 * mj + c] += wi[s] * val;
                }
        }
    }
}

void hs__lbs_jac_weights(const hs_model *m, const hs__fk *fk, const double *L, int v,
                         const double *x, double *J) {
    const int32_t *ji = &m->skin_j[HS_MAX_INFLUENCES * v];
    for (int s = 0; s < HS_MAX_INFLUENCES; s++) {
        double q[3];
        bone_transform(fk, L, ji[s], x, q);
        for (int c = 0; c < 3; c++) J[c * HS_MAX_INFLUENCES + s] = q[c];
    }
}

void hs__lbs_jac_beta(const hs_model *m, const hs__fk *fk, int v, double *J) {
    double Mv[9], JL[3 * HS_NUM_JOINTS * 3];
    hs__lbs_jac_vertex(m, fk, v, Mv);
    hs__lbs_jac_joints(m, fk, v, JL);
    const int nc = HS_NUM_JOINTS * 3;
    for (int k = 0; k < m->K; k++) {
        const double *Vk = m->basis_v + (size_t)k * 3 * m->nv + 3 * (size_t)v;
        const double *Lk = m->basis_l + (size_t)k * nc;
        double o[3];
        hs__m3_mul_v(Mv, Vk, o);
        for (int r = 0; r < 3; r++) {
            double acc = o[r];
            for (int c = 0; c < nc; c++) acc += JL[r * nc + c] * Lk[c];
            J[r * m->K + k] = acc;
        }
    }
}
