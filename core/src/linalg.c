/*
 * linalg.c — the small dense linear algebra the C side needs: the
 * eigen-decomposition of a symmetric matrix (cyclic Jacobi), used for PCA
 * over subjects (n = number of subjects, tens to hundreds) and Horn's
 * method in IK; the closed-form smallest eigenvector of a 3x3 covariance
 * (point normals in preprocessing); Cholesky factor and solve (the small
 * fit solver, the pose prior's whitening).
 */
#include "linalg.h"

#include <stdlib.h>
#include <string.h>

hs_status hs__sym_eigen(int n, double *A, double *evals, double *V) {
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) V[i * n + j] = i == j;
    for (int sweep = 0; sweep < 100; sweep++) {
        double off = 0, diag = 0;
        for (int p = 0; p < n; p++) {
            diag += A[p * n + p] * A[p * n + p];
            for (int q = p + 1; q < n; q++) off += A[p * n + q] * A[p * n + q];
        }
        if (off <= 1e-30 * (diag + 1e-300)) break;
        for (int p = 0; p < n; p++)
            for (int q = p + 1; q < n; q++) {
                double apq = A[p * n + q];
                if (fabs(apq) < 1e-300) continue;
                double th = (A[q * n + q] - A[p * n + p]) / (2 * apq);
                double t = (th >= 0 ? 1.0 : -1.0) / (fabs(th) + sqrt(th * th + 1));
                double c = 1 / sqrt(t * t + 1), s = t * c;
                for (int k = 0; k < n; k++) {
                    double akp = A[k * n + p], akq = A[k * n + q];
                    A[k * n + p] = c * akp - s * akq;
                    A[k * n + q] = s * akp + c * akq;
                }
                for (int k = 0; k < n; k++) {
                    double apk = A[p * n + k], aqk = A[q * n + k];
                    A[p * n + k] = c * apk - s * aqk;
                    A[q * n + k] = s * apk + c * aqk;
                }
                for (int k = 0; k < n; k++) {
                    double vkp = V[k * n + p], vkq = V[k * n + q];
                    V[k * n + p] = c * vkp - s * vkq;
                    V[k * n + q] = s * vkp + c * vkq;
                }
            }
    }
    for (int i = 0; i < n; i++) evals[i] = A[i * n + i];
    /* sort descending, columns along */
    for (int i = 0; i < n; i++) {
        int b = i;
        for (int j = i + 1; j < n; j++)
            if (evals[j] > evals[b]) b = j;
        if (b == i) continue;
        double t = evals[i]; evals[i] = evals[b]; evals[b] = t;
        for (int k = 0; k < n; k++) { t = V[k * n + i]; V[k * n + i] = V[k * n + b]; V[k * n + b] = t; }
    }
    return HS_OK;
}

/* Closed form: the eigenvalues are the roots of the characteristic cubic in
 * trigonometric form (after shifting by the mean eigenvalue and scaling by
 * the spread, so the cubic is well conditioned); the eigenvector of the
 * smallest is the largest cross product of two rows of C - lambda I (those
 * rows span the other eigenvectors' plane). ~4x faster than Jacobi sweeps,
 * which matters for the per-point normals of every depth frame. */
double hs__sym3_smallest_eigvec(const double C[6], double n[3]) {
    double s = 0;
    for (int k = 0; k < 6; k++) s = fmax(s, fabs(C[k]));
    n[0] = 0; n[1] = 0; n[2] = 1;
    if (!(s > 0) || !isfinite(s)) return 0;
    const double a00 = C[0] / s, a01 = C[1] / s, a02 = C[2] / s, a11 = C[3] / s, a12 = C[4] / s, a22 = C[5] / s;
    const double q = (a00 + a11 + a22) / 3;
    const double b00 = a00 - q, b11 = a11 - q, b22 = a22 - q;
    const double p1 = a01 * a01 + a02 * a02 + a12 * a12;
    const double p = sqrt((b00 * b00 + b11 * b11 + b22 * b22 + 2 * p1) / 6);
    if (!(p > 1e-300)) return q * s; /* a multiple of I: every direction */
    /* det((A - qI) / p) / 2 = cos(3 phi) */
    const double det = b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02) + a02 * (a01 * a12 - b11 * a02);
    double r = det / (2 * p * p * p);
    r = r < -1 ? -1 : r > 1 ? 1 : r;
    const double phi = acos(r) / 3;
    const double lmin = q + 2 * p * cos(phi + 2.0943951023931957); /* + 2 pi / 3 */
    const double r0[3] = {a00 - lmin, a01, a02}, r1[3] = {a01, a11 - lmin, a12}, r2[3] = {a02, a12, a22 - lmin};
    double c[3][3];
    hs__v3_cross(r0, r1, c[0]);
    hs__v3_cross(r0, r2, c[1]);
    hs__v3_cross(r1, r2, c[2]);
    int best = 0;
    double bn = hs__v3_dot(c[0], c[0]);
    for (int k = 1; k < 3; k++) {
        double d = hs__v3_dot(c[k], c[k]);
        if (d > bn) { bn = d; best = k; }
    }
    /* rank(A - lmin I) <= 1: the two smallest eigenvalues are equal, any unit
     * vector orthogonal to the remaining row is an answer */
    const double *rows[3] = {r0, r1, r2};
    double rmax = 0;
    int ri = 0;
    for (int k = 0; k < 3; k++) {
        double d = hs__v3_dot(rows[k], rows[k]);
        if (d > rmax) { rmax = d; ri = k; }
    }
    if (bn > 1e-24 * rmax * rmax && bn > 0) {
        double l = sqrt(bn);
        for (int k = 0; k < 3; k++) n[k] = c[best][k] / l;
    } else if (rmax > 0) {
        const double *v = rows[ri];
        /* cross with the axis least aligned with v */
        int ax = fabs(v[0]) <= fabs(v[1]) && fabs(v[0]) <= fabs(v[2]) ? 0 : fabs(v[1]) <= fabs(v[2]) ? 1 : 2;
        double e[3] = {0, 0, 0}, t[3];
        e[ax] = 1;
        hs__v3_cross(v, e, t);
        double l = hs__v3_norm(t);
        for (int k = 0; k < 3; k++) n[k] = t[k] / l;
    }
    return lmin * s;
}

int hs__cholesky(double *A, int n) {
    for (int j = 0; j < n; j++) {
        double d = A[(size_t)j * n + j];
        for (int k = 0; k < j; k++) d -= A[(size_t)j * n + k] * A[(size_t)j * n + k];
        if (!(d > 0) || !isfinite(d)) return 0;
        d = sqrt(d);
        A[(size_t)j * n + j] = d;
        for (int i = j + 1; i < n; i++) {
            double s = A[(size_t)i * n + j];
            for (int k = 0; k < j; k++) s -= A[(size_t)i * n + k] * A[(size_t)j * n + k];
            A[(size_t)i * n + j] = s / d;
        }
    }
    return 1;
}

void hs__cholesky_solve(const double *L, int n, double *x) {
    for (int i = 0; i < n; i++) {
        double s = x[i];
        for (int k = 0; k < i; k++) s -= L[(size_t)i * n + k] * x[k];
        x[i] = s / L[(size_t)i * n + i];
    }
    for (int i = n - 1; i >= 0; i--) {
        double s = x[i];
        for (int k = i + 1; k < n; k++) s -= L[(size_t)k * n + i] * x[k];
        x[i] = s / L[(size_t)i * n + i];
    }
}
