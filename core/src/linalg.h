/* linalg.h — small dense linear algebra in C (linalg.c). */
#ifndef HS_LINALG_H
#define HS_LINALG_H

#include "internal.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Eigen-decomposition of the symmetric n x n matrix A (row-major; destroyed):
 * eigenvalues in descending order, eigenvectors as the columns of V (n x n). */
hs_status hs__sym_eigen(int n, double *A, double *evals, double *V);

/* Unit eigenvector of the smallest eigenvalue of the symmetric 3x3 matrix
 * C = [xx xy xz; . yy yz; . . zz] (closed form, no iteration): the normal of
 * a covariance of surface points. Degenerate cases (two or three equal
 * smallest eigenvalues, C = 0) still give a unit vector, one of the valid
 * answers. Returns the smallest eigenvalue. */
double hs__sym3_smallest_eigvec(const double C[6], double n[3]);

/* In-place Cholesky A = L L^T of a symmetric n x n matrix (row-major; only
 * the lower triangle is read, L is left there, the upper is untouched).
 * Returns 0 if A is not (numerically) positive definite. */
int hs__cholesky(double *A, int n);
/* Solve L L^T x = b in place (L from hs__cholesky). */
void hs__cholesky_solve(const double *L, int n, double *x);

#ifdef __cplusplus
}
#endif
#endif
