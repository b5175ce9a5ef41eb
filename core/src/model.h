/*
 * model.h — the hs_model container shared by the library's files: topology,
 * skeleton, shape basis, skinning weights and pose DOF table.
 */
#ifndef HS_MODEL_H
#define HS_MODEL_H

#include "internal.h"

#ifdef __cplusplus
extern "C" {
#endif

#define HS__MODEL_MAGIC 0x48534d44u /* "HSMD": checked on every public call */

/* One pose degree of freedom. Global DOFs (joint -1) are the wrist
 * translation (kind TRANSLATION, component `axis`) and the rotation vector
 * (kind ROTATION, component `axis`). Joint DOFs (kind JOINT) rotate joint
 * `joint` about `sign` times its rest-frame axis `axis` (0 = local X, the
 * flexion axis; 1 = local Y, dorsal: abduction; 2 = local Z, along the bone:
 * twist); signs make positive flexion bend towards the palm. A joint's DOFs
 * apply in table order: R = R(d_first) R(d_second) ... */
#define HS__DOF_NAME_CAP 48

typedef struct hs__dof {
    char name[HS__DOF_NAME_CAP]; /* NUL-terminated */
    int joint;
    int kind;
    int axis;
    int sign;
    double lower, upper;
} hs__dof;

enum { HS__DOF_TRANSLATION = 0, HS__DOF_ROTATION = 1, HS__DOF_JOINT = 2 };

struct hs_model {
    uint32_t magic;
    int nv, nf, K, ndof;
    int32_t *faces;     /* 3*nf */
    double *basis_v;    /* K * 3*nv: V_k */
    double *basis_l;    /* K * 3*HS_NUM_JOINTS: L_k */
    int32_t *skin_j;    /* HS_MAX_INFLUENCES*nv */
    double *skin_w;     /* HS_MAX_INFLUENCES*nv */
    double frames[HS_NUM_JOINTS * 9]; /* rest orientation of each joint, row-major, columns = local X,Y,Z */
    hs__dof *dofs;      /* ndof */
    double *beta_sigma; /* K: the spread of each shape coefficient over the training
                           subjects (for +-3 sigma inspection; 0 for k = 0, the mean) */
    char *metadata;     /* NUL-terminated JSON object text (training provenance), or NULL */
    /* a learned Gaussian prior on the joint DOFs (6 .. ndof-1), or none
     * (pose_n = 0): mean, covariance, and its whitening W = chol(cov)^-1
     * (lower triangular) so that |W (theta - mean)|^2 is the Mahalanobis
     * distance. Learned from the training frames' fitted poses. */
    int pose_n;          /* 0 or ndof - 6 */
    double *pose_mean;   /* pose_n */
    double *pose_cov;    /* pose_n * pose_n, row-major */
    double *pose_whiten; /* pose_n * pose_n, row-major, lower triangular */
};

#define HS__MAX_MODEL_VERTICES 200000
#define HS__MAX_COMPONENTS 64

/* The arrays a model is made of (borrowed; hs__model_create copies them). */
typedef struct hs__model_parts {
    int nv, nf, K, ndof;
    const int32_t *faces;
    const double *basis_v, *basis_l;
    const int32_t *skin_j;
    const double *skin_w;
    const hs__dof *dofs;
    const double *beta_sigma; /* K values, or NULL for all 0 */
    const char *metadata;     /* JSON object text, or NULL */
    const double *frames;     /* 25 rest frames (row-major 3x3), or NULL to derive them
                                 from the mean skeleton (basis_l's first component) */
    int pose_n;               /* 0, or ndof - 6 with: */
    const double *pose_mean;  /* pose_n values */
    const double *pose_cov;   /* pose_n * pose_n: symmetric positive definite */
} hs__model_parts;

/* The pose prior of a model from poses (F x ndof): mean and covariance of the
 * joint DOFs, shrunk towards its diagonal (with few frames) and floored at
 * (2 degrees)^2, so it is always positive definite. mean / cov receive
 * ndof - 6 and (ndof - 6)^2 values. */
void hs__pose_prior_from_poses(const double *theta, int F, int ndof, double *mean, double *cov);

/* Validate every count, index and value of the parts, then build a model. */
hs_status hs__model_create(const hs__model_parts *parts, hs_model **out);

/* Check that `m` is a live model (non-NULL, magic intact); names fn. */
hs_status hs__model_check(const hs_model *m, const char *fn);

/* A vertex's HS_MAX_INFLUENCES skin weights divided by their sum, as a
 * model stores them (slot 0 alone if they sum to 0); w and out may be the
 * same. Learning with free weights poses with these too. */
static inline void hs__skin_normalize(const double *w, double *out) {
    double sum = 0;
    for (int s = 0; s < HS_MAX_INFLUENCES; s++) sum += w[s];
    for (int s = 0; s < HS_MAX_INFLUENCES; s++) out[s] = sum > 0 ? w[s] / sum : (s == 0);
}

/* The control-mesh topology of a model. */
static inline void hs__model_topology(const hs_model *m, int *nv, int *nf, const int32_t **faces) {
    *nv = m->nv; *nf = m->nf; *faces = m->faces;
}

#ifdef __cplusplus
}
#endif
#endif
