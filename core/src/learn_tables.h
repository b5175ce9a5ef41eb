/*
 * learn_tables.h — tables derived from the template for the regularizers of
 * the learning energy (learn_problem.h says how each is used).
 */
#ifndef HS_LEARN_TABLES_H
#define HS_LEARN_TABLES_H

#include "pose.h"

#ifdef __cplusplus
extern "C" {
#endif

#define HS__JR_MAX 16 /* most template vertices in one joint's regressor */

typedef struct hs__tables {
    double *T, *lapT;          /* 3*nv: template vertices, their uniform Laplacian */
    int32_t *nbr_off, *nbr;    /* CSR vertex neighbours */
    int32_t *edges;            /* 2 per unique edge */
    size_t n_edges;
    int32_t *jr_off, *jr_idx;  /* CSR joint regressor */
    double *jr_w;
    double jr_o[HS_NUM_JOINTS * 3];
    double pose_mu[HS__MAX_DOFS], pose_sigma[HS__MAX_DOFS];
} hs__tables;

hs_status hs__tables_build(const hs_model *tmpl, hs__tables *t);
void hs__tables_free(hs__tables *t);

#ifdef __cplusplus
}
#endif
#endif
