/*
 * test_models.h — models for the unit tests, built from a fixed seed:
 * a synthetic rig (plausible skeleton, vertices scattered along the bones,
 * random K-component bases and random <=4-influence weights) whose only job
 * is to exercise the pose maths without depending on the template.
 */
#ifndef HS_TEST_MODELS_H
#define HS_TEST_MODELS_H

#include "model.h"
#include "skeleton.h"
#include "test_util.h"

/* Rest joint locations of a right hand (metres; +Y fingers, +Z dorsal). */
static const double tm_joints[HS_NUM_JOINTS * 3] = {
    0, 0, 0,
    -0.020, 0.015, -0.005, -0.042, 0.045, -0.008, -0.058, 0.072, -0.008, -0.068, 0.095, -0.007,
    -0.012, 0.010, 0.002, -0.025, 0.090, 0.002, -0.028, 0.133, 0.001, -0.029, 0.158, 0.000, -0.030, 0.180, -0.001,
    0.000, 0.010, 0.002, 0.000, 0.094, 0.002, 0.000, 0.142, 0.001, 0.000, 0.170, 0.000, 0.000, 0.192, -0.001,
    0.012, 0.010, 0.002, 0.022, 0.088, 0.002, 0.024, 0.134, 0.001, 0.025, 0.160, 0.000, 0.026, 0.181, -0.001,
    0.022, 0.008, 0.001, 0.040, 0.078, 0.001, 0.044, 0.112, 0.000, 0.046, 0.132, 0.000, 0.047, 0.150, -0.001,
};

static inline int tm_make_synthetic(int K, unsigned long long seed, hs_model **out) {
    tu_rng rng = {seed};
    const int nv = 240;
    int32_t faces[3 * 80];
    for (int f = 0; f < 80; f++) { faces[3 * f] = 3 * f; faces[3 * f + 1] = 3 * f + 1; faces[3 * f + 2] = 3 * f + 2; }
    double *bv = calloc((size_t)K * 3 * nv, sizeof(double));
    double *bl = calloc((size_t)K * 3 * HS_NUM_JOINTS, sizeof(double));
    int32_t *sj = calloc((size_t)nv * 4, sizeof(int32_t));
    double *sw = calloc((size_t)nv * 4, sizeof(double));
    memcpy(bl, tm_joints, sizeof tm_joints);
    for (int v = 0; v < nv; v++) {
        /* a point near a random bone, skinned to up to 4 joints of its chain */
        int j = 1 + (int)(tu_uniform(&rng) * (HS_NUM_JOINTS - 1));
        if (hs__joint_segment(j) == (hs__joint_digit(j) == 0 ? 3 : 4)) j--; /* not a tip */
        int c = j + 1;
        double t = tu_uniform(&rng);
        for (int e = 0; e < 3; e++)
            bv[3 * v + e] = (1 - t) * tm_joints[3 * j + e] + t * tm_joints[3 * c + e] + 0.008 * (tu_uniform(&rng) - 0.5);
        int chain[4] = {j, hs__joint_parent[j], c, 0};
        int n = 1 + (int)(tu_uniform(&rng) * 4);
        double sum = 0;
        for (int s = 0; s < n; s++) { sj[4 * v + s] = chain[s] < 0 ? 0 : chain[s]; sw[4 * v + s] = 0.1 + tu_uniform(&rng); sum += sw[4 * v + s]; }
        for (int s = 0; s < n; s++) sw[4 * v + s] /= sum;
    }
    for (int k = 1; k < K; k++) {
        for (int i = 0; i < 3 * nv; i++) bv[(size_t)k * 3 * nv + i] = 0.01 * (tu_uniform(&rng) - 0.5);
        for (int i = 0; i < 3 * HS_NUM_JOINTS; i++) bl[(size_t)k * 75 + i] = 0.01 * (tu_uniform(&rng) - 0.5);
    }
    hs__model_parts p = {.nv = nv, .nf = 80, .K = K, .ndof = hs__dof_table_size(), .faces = faces, .basis_v = bv,
                         .basis_l = bl, .skin_j = sj, .skin_w = sw, .dofs = hs__dof_table_get()};
    int st = hs__model_create(&p, out);
    free(bv); free(bl); free(sj); free(sw);
    return st;
}

/* A random pose within the limits (global rotation anywhere). */
static inline void tm_random_pose(const hs_model *m, tu_rng *rng, double *theta) {
    for (int d = 0; d < m->ndof; d++) {
        const hs__dof *q = &m->dofs[d];
        if (q->kind == HS__DOF_TRANSLATION) theta[d] = 0.2 * (tu_uniform(rng) - 0.5) + (d == 2 ? 0.5 : 0);
        else if (q->kind == HS__DOF_ROTATION) theta[d] = 2.0 * (tu_uniform(rng) - 0.5);
        else theta[d] = q->lower + (q->upper - q->lower) * tu_uniform(rng);
    }
}

#endif
