/*
 * model.c — the hs_model container: creation from validated arrays,
 * accessors, and the public pose call.
 */
#include "model.h"

#include "linalg.h"
#include "pose.h"
#include "skeleton.h"

#include <stdlib.h>
#include <string.h>

hs_status hs__model_check(const hs_model *m, const char *fn) {
    if (!m) return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: model is NULL", fn);
    if (m->magic != HS__MODEL_MAGIC)
        return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: model handle is not a live hs_model", fn);
    return HS_OK;
}

void hs_model_destroy(hs_model *m) {
    if (!m || m->magic != HS__MODEL_MAGIC) return;
    m->magic = 0;
    free(m->faces);
    free(m->basis_v);
    free(m->basis_l);
    free(m->skin_j);
    free(m->skin_w);
    free(m->dofs);
    free(m->beta_sigma);
    free(m->metadata);
    free(m->pose_mean);
    free(m->pose_cov);
    free(m->pose_whiten);
    free(m);
}

/* Lower-triangular L with L L^T = A (n x n); 0 if A is not positive definite. */
static int cholesky_lower(const double *A, int n, double *L) {
    memcpy(L, A, sizeof(double) * (size_t)n * n);
    if (!hs__cholesky(L, n)) return 0;
    for (int i = 0; i < n; i++)
        for (int j = i + 1; j < n; j++) L[(size_t)i * n + j] = 0;
    return 1;
}

/* W = L^-1 (lower triangular), by forward substitution column by column. */
static void invert_lower(const double *L, int n, double *W) {
    memset(W, 0, sizeof(double) * (size_t)n * n);
    for (int c = 0; c < n; c++)
        for (int i = c; i < n; i++) {
            double s = i == c ? 1.0 : 0.0;
            for (int k = c; k < i; k++) s -= L[(size_t)i * n + k] * W[(size_t)k * n + c];
            W[(size_t)i * n + c] = s / L[(size_t)i * n + i];
        }
}

void hs__pose_prior_from_poses(const double *theta, int F, int ndof, double *mean, double *cov) {
    const int n = ndof - 6;
    const double shrink = 0.2, floor2 = (2 * 3.14159265358979323846 / 180) * (2 * 3.14159265358979323846 / 180);
    for (int i = 0; i < n; i++) {
        double m = 0;
        for (int f = 0; f < F; f++) m += theta[(size_t)f * ndof + 6 + i];
        mean[i] = F > 0 ? m / F : 0;
    }
    for (int i = 0; i < n; i++)
        for (int j = 0; j <= i; j++) {
            double c = 0;
            for (int f = 0; f < F; f++)
                c += (theta[(size_t)f * ndof + 6 + i] - mean[i]) * (theta[(size_t)f * ndof + 6 + j] - mean[j]);
            c = F > 1 ? c / (F - 1) : 0;
            c *= i == j ? 1.0 : 1.0 - shrink;
            if (i == j) c += floor2;
            cov[(size_t)i * n + j] = cov[(size_t)j * n + i] = c;
        }
}

/* Validate the arrays a model is made of; every message names the field and
 * the offending value, since the same check guards loaded model files. */
static hs_status validate_parts(const hs__model_parts *p) {
    const char *fn = "model";
    if (p->nv < 4 || p->nv > HS__MAX_MODEL_VERTICES)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: vertex count %d is outside [4, %d]", fn, p->nv,
                         HS__MAX_MODEL_VERTICES);
    if (p->nf < 1 || p->nf > 2 * HS__MAX_MODEL_VERTICES + 8)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: face count %d is out of range", fn, p->nf);
    if (p->K < 1 || p->K > HS__MAX_COMPONENTS)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: component count %d is outside [1, %d]", fn, p->K,
                         HS__MAX_COMPONENTS);
    if (!p->faces || !p->basis_v || !p->basis_l || !p->skin_j || !p->skin_w || !p->dofs)
        return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: a required array is NULL", fn);
    for (int f = 0; f < p->nf; f++) {
        const int32_t *t = &p->faces[3 * f];
        for (int c = 0; c < 3; c++)
            if (t[c] < 0 || t[c] >= p->nv)
                return hs__error(HS_ERR_OUT_OF_RANGE, "%s: faces[%d][%d] = %d is not a vertex index (0..%d)",
                                 fn, f, c, (int)t[c], p->nv - 1);
        if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2])
            return hs__error(HS_ERR_FORMAT, "%s: face %d repeats a vertex (%d %d %d)", fn, f,
                             (int)t[0], (int)t[1], (int)t[2]);
    }
    HS_TRY(hs__check_finite(p->basis_v, (size_t)p->K * 3 * p->nv, fn, "basis vertices"));
    HS_TRY(hs__check_finite(p->basis_l, (size_t)p->K * 3 * HS_NUM_JOINTS, fn, "basis joints"));
    for (int v = 0; v < p->nv; v++) {
        double sum = 0.0;
        for (int s = 0; s < HS_MAX_INFLUENCES; s++) {
            int32_t j = p->skin_j[HS_MAX_INFLUENCES * v + s];
            double w = p->skin_w[HS_MAX_INFLUENCES * v + s];
            if (j < 0 || j >= HS_NUM_JOINTS)
                return hs__error(HS_ERR_OUT_OF_RANGE, "%s: skin joint of vertex %d slot %d is %d", fn, v,
                                 s, (int)j);
            if (!(w >= 0.0 && w <= 1.0))
                return hs__error(HS_ERR_OUT_OF_RANGE, "%s: skin weight of vertex %d slot %d is %g", fn,
                                 v, s, w);
            sum += w;
        }
        if (fabs(sum - 1.0) > 1e-6)
            return hs__error(HS_ERR_OUT_OF_RANGE, "%s: skin weights of vertex %d sum to %.9g, not 1", fn,
                             v, sum);
    }
    if (p->ndof < 6 || p->ndof > HS__MAX_DOFS)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: pose DOF count %d is outside [6, %d]", fn, p->ndof,
                         HS__MAX_DOFS);
    int last_joint = 0;
    for (int d = 0; d < p->ndof; d++) {
        const hs__dof *q = &p->dofs[d];
        if (memchr(q->name, 0, sizeof q->name) == NULL || q->name[0] == 0)
            return hs__error(HS_ERR_FORMAT, "%s: pose DOF %d has no NUL-terminated name", fn, d);
        bool global = d < 6;
        if (global != (q->joint == -1) || q->axis < 0 || q->axis > 2 || (q->sign != 1 && q->sign != -1) ||
            (global && q->kind != (d < 3 ? HS__DOF_TRANSLATION : HS__DOF_ROTATION)) ||
            (!global && q->kind != HS__DOF_JOINT) || (global && q->axis != d % 3))
            return hs__error(HS_ERR_FORMAT, "%s: pose DOF %d (%s) has an invalid kind/joint/axis", fn, d,
                             q->name);
        if (!global) {
            if (q->joint < 1 || q->joint >= HS_NUM_JOINTS || q->joint < last_joint)
                return hs__error(HS_ERR_FORMAT, "%s: pose DOF %d moves joint %d out of tree order", fn, d,
                                 q->joint);
            last_joint = q->joint;
        }
        if (!(q->lower <= q->upper))
            return hs__error(HS_ERR_FORMAT, "%s: pose DOF %d has limits [%g, %g]", fn, d, q->lower,
                             q->upper);
    }
    if (p->beta_sigma) {
        HS_TRY(hs__check_finite(p->beta_sigma, (size_t)p->K, fn, "beta sigma"));
        for (int k = 0; k < p->K; k++)
            if (p->beta_sigma[k] < 0)
                return hs__error(HS_ERR_OUT_OF_RANGE, "%s: beta sigma[%d] = %g is negative", fn, k, p->beta_sigma[k]);
    }
    if (p->pose_n != 0) {
        const int n = p->pose_n;
        if (n != p->ndof - 6 || !p->pose_mean || !p->pose_cov)
            return hs__error(HS_ERR_FORMAT, "%s: the pose prior has %d DOFs, the model %d joint DOFs", fn, n,
                             p->ndof - 6);
        HS_TRY(hs__check_finite(p->pose_mean, (size_t)n, fn, "pose prior mean"));
        HS_TRY(hs__check_finite(p->pose_cov, (size_t)n * n, fn, "pose prior covariance"));
        for (int i = 0; i < n; i++)
            for (int j = 0; j < i; j++) {
                double a = p->pose_cov[(size_t)i * n + j], b = p->pose_cov[(size_t)j * n + i];
                if (fabs(a - b) > 1e-12 * (fabs(a) + fabs(b)) + 1e-300)
                    return hs__error(HS_ERR_FORMAT, "%s: the pose prior covariance is not symmetric (%d, %d)", fn, i,
                                     j);
            }
        double *L = hs__alloc((size_t)n * n, sizeof(double), "pose prior");
        if (!L) return HS_ERR_NO_MEMORY;
        int pd = cholesky_lower(p->pose_cov, n, L);
        free(L);
        if (!pd) return hs__error(HS_ERR_FORMAT, "%s: the pose prior covariance is not positive definite", fn);
    }
    if (p->frames) {
        HS_TRY(hs__check_finite(p->frames, HS_NUM_JOINTS * 9, fn, "joint frames"));
        for (int j = 0; j < HS_NUM_JOINTS; j++) {
            const double *F = &p->frames[9 * j];
            for (int a = 0; a < 3; a++)
                for (int b = 0; b < 3; b++) {
                    double d = F[a] * F[b] + F[3 + a] * F[3 + b] + F[6 + a] * F[6 + b];
                    if (fabs(d - (a == b)) > 1e-6)
                        return hs__error(HS_ERR_FORMAT, "%s: frame of joint %d is not orthonormal", fn, j);
                }
        }
    }
    return HS_OK;
}

hs_status hs__model_create(const hs__model_parts *p, hs_model **out) {
    HS_TRY(validate_parts(p));
    hs_model *m = hs__calloc(1, sizeof *m, "model");
    if (!m) return HS_ERR_NO_MEMORY;
    m->magic = HS__MODEL_MAGIC;
    m->nv = p->nv; m->nf = p->nf; m->K = p->K; m->ndof = p->ndof;
    size_t nvb = (size_t)p->K * 3 * p->nv, nlb = (size_t)p->K * 3 * HS_NUM_JOINTS;
    m->faces = hs__alloc((size_t)p->nf * 3, sizeof(int32_t), "model faces");
    m->basis_v = hs__alloc(nvb, sizeof(double), "model vertex basis");
    m->basis_l = hs__alloc(nlb, sizeof(double), "model joint basis");
    m->skin_j = hs__alloc((size_t)p->nv * HS_MAX_INFLUENCES, sizeof(int32_t), "skin joints");
    m->skin_w = hs__alloc((size_t)p->nv * HS_MAX_INFLUENCES, sizeof(double), "skin weights");
    m->dofs = hs__alloc((size_t)p->ndof, sizeof(hs__dof), "pose DOFs");
    m->beta_sigma = hs__calloc((size_t)p->K, sizeof(double), "beta sigma");
    if (p->metadata) {
        size_t len = strlen(p->metadata);
        m->metadata = hs__alloc(len + 1, 1, "model metadata");
        if (m->metadata) memcpy(m->metadata, p->metadata, len + 1);
    }
    if (!m->faces || !m->basis_v || !m->basis_l || !m->skin_j || !m->skin_w || !m->dofs || !m->beta_sigma ||
        (p->metadata && !m->metadata)) {
        hs_model_destroy(m);
        return HS_ERR_NO_MEMORY;
    }
    memcpy(m->faces, p->faces, sizeof(int32_t) * 3 * (size_t)p->nf);
    memcpy(m->basis_v, p->basis_v, sizeof(double) * nvb);
    memcpy(m->basis_l, p->basis_l, sizeof(double) * nlb);
    memcpy(m->skin_j, p->skin_j, sizeof(int32_t) * HS_MAX_INFLUENCES * (size_t)p->nv);
    memcpy(m->skin_w, p->skin_w, sizeof(double) * HS_MAX_INFLUENCES * (size_t)p->nv);
    memcpy(m->dofs, p->dofs, sizeof(hs__dof) * (size_t)p->ndof);
    if (p->beta_sigma) memcpy(m->beta_sigma, p->beta_sigma, sizeof(double) * (size_t)p->K);
    /* Rest frames come from the mean skeleton (or the model file), and stay
     * fixed as beta varies: this keeps every derivative in beta simple. */
    if (p->frames) memcpy(m->frames, p->frames, sizeof m->frames);
    else hs__compute_rest_frames(p->basis_l, m->frames);
    if (p->pose_n) {
        const size_t n = (size_t)p->pose_n;
        m->pose_mean = hs__alloc(n, sizeof(double), "pose prior");
        m->pose_cov = hs__alloc(n * n, sizeof(double), "pose prior");
        m->pose_whiten = hs__alloc(n * n, sizeof(double), "pose prior");
        double *L = hs__alloc(n * n, sizeof(double), "pose prior");
        if (!m->pose_mean || !m->pose_cov || !m->pose_whiten || !L) {
            free(L);
            hs_model_destroy(m);
            return HS_ERR_NO_MEMORY;
        }
        memcpy(m->pose_mean, p->pose_mean, sizeof(double) * n);
        memcpy(m->pose_cov, p->pose_cov, sizeof(double) * n * n);
        cholesky_lower(m->pose_cov, (int)n, L); /* positive definite: validated */
        invert_lower(L, (int)n, m->pose_whiten);
        free(L);
        m->pose_n = p->pose_n;
    }
    *out = m;
    return HS_OK;
}

int hs_model_num_vertices(const hs_model *m) { return m && m->magic == HS__MODEL_MAGIC ? m->nv : 0; }
int hs_model_num_faces(const hs_model *m) { return m && m->magic == HS__MODEL_MAGIC ? m->nf : 0; }
int hs_model_num_joints(const hs_model *m) { return m && m->magic == HS__MODEL_MAGIC ? HS_NUM_JOINTS : 0; }
int hs_model_num_components(const hs_model *m) { return m && m->magic == HS__MODEL_MAGIC ? m->K : 0; }
int hs_model_num_pose_dofs(const hs_model *m) { return m && m->magic == HS__MODEL_MAGIC ? m->ndof : 0; }

hs_status hs_model_get_faces(const hs_model *m, int32_t *faces, size_t faces_count) {
    const char *fn = "hs_model_get_faces";
    HS_TRY(hs__model_check(m, fn));
    HS_TRY(hs__check_ptr(faces, fn, "faces"));
    HS_TRY(hs__check_count(faces_count, (size_t)m->nf * 3, fn, "faces"));
    memcpy(faces, m->faces, sizeof(int32_t) * 3 * (size_t)m->nf);
    hs__clear_error();
    return HS_OK;
}

hs_status hs_model_get_basis(const hs_model *m, int k, double *vertices, size_t vertices_count,
                             double *joints, size_t joints_count) {
    const char *fn = "hs_model_get_basis";
    HS_TRY(hs__model_check(m, fn));
    if (k < 0 || k >= m->K)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: component %d is outside [0, %d]", fn, k, m->K - 1);
    size_t nvv = (size_t)m->nv * 3;
    if (vertices) HS_TRY(hs__check_count(vertices_count, nvv, fn, "vertices"));
    if (joints) HS_TRY(hs__check_count(joints_count, HS_NUM_JOINTS * 3, fn, "joints"));
    if (vertices) memcpy(vertices, m->basis_v + (size_t)k * nvv, sizeof(double) * nvv);
    if (joints)
        memcpy(joints, m->basis_l + (size_t)k * HS_NUM_JOINTS * 3, sizeof(double) * HS_NUM_JOINTS * 3);
    hs__clear_error();
    return HS_OK;
}

hs_status hs_model_get_skinning(const hs_model *m, int32_t *joints, size_t joints_count,
                                double *weights, size_t weights_count) {
    const char *fn = "hs_model_get_skinning";
    HS_TRY(hs__model_check(m, fn));
    size_t n = (size_t)m->nv * HS_MAX_INFLUENCES;
    if (joints) HS_TRY(hs__check_count(joints_count, n, fn, "joints"));
    if (weights) HS_TRY(hs__check_count(weights_count, n, fn, "weights"));
    if (joints) memcpy(joints, m->skin_j, sizeof(int32_t) * n);
    if (weights) memcpy(weights, m->skin_w, sizeof(double) * n);
    hs__clear_error();
    return HS_OK;
}

hs_status hs_model_get_pose_dof(const hs_model *m, int d, const char **name, int *joint,
                                double *lower, double *upper) {
    const char *fn = "hs_model_get_pose_dof";
    HS_TRY(hs__model_check(m, fn));
    if (d < 0 || d >= m->ndof)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: DOF %d is outside [0, %d]", fn, d, m->ndof - 1);
    const hs__dof *q = &m->dofs[d];
    if (name) *name = q->name;
    if (joint) *joint = q->joint;
    if (lower) *lower = q->lower;
    if (upper) *upper = q->upper;
    hs__clear_error();
    return HS_OK;
}

hs_status hs_model_pose(const hs_model *m, const double *beta, size_t beta_count, const double *theta,
                        size_t theta_count, double *vertices, size_t vertices_count, double *joints,
                        size_t joints_count) {
    const char *fn = "hs_model_pose";
    HS_TRY(hs__model_check(m, fn));
    HS_TRY(hs__check_ptr(beta, fn, "beta"));
    HS_TRY(hs__check_ptr(theta, fn, "theta"));
    HS_TRY(hs__check_ptr(vertices, fn, "vertices"));
    if (beta_count != (size_t)m->K)
        return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: beta has %zu values, the model has K = %d", fn,
                         beta_count, m->K);
    if (theta_count != (size_t)m->ndof)
        return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: theta has %zu values, the model has %d pose DOFs",
                         fn, theta_count, m->ndof);
    HS_TRY(hs__check_count(vertices_count, (size_t)m->nv * 3, fn, "vertices"));
    if (joints) HS_TRY(hs__check_count(joints_count, HS_NUM_JOINTS * 3, fn, "joints"));
    HS_TRY(hs__check_finite(beta, beta_count, fn, "beta"));
    HS_TRY(hs__check_finite(theta, theta_count, fn, "theta"));
    double L[HS_NUM_JOINTS * 3];
    hs__fk fk;
    /* The neutral mesh is built in the output buffer, then skinned in place:
     * each vertex is read before it is overwritten. */
    hs__shape_eval(m, beta, vertices, L);
    hs__fk_compute(m, L, theta, &fk);
    hs__lbs(m, &fk, vertices, L, vertices);
    if (joints) memcpy(joints, fk.g, sizeof fk.g);
    hs__clear_error();
    return HS_OK;
}
