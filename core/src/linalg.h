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

#ifdef __cplusplus
}
#endif
#endif
