/*
 * bench_truth.h — what the benchmarks compare against in synthetic frames'
 * sidecars (ground_truth): the true pose, and the pose error measure.
 */
#ifndef HS_BENCH_TRUTH_H
#define HS_BENCH_TRUTH_H

#include "model.h"

#include <jansson.h>
#include <math.h>

/* The frame's true pose (ground_truth.pose.theta); 0 if absent. */
static inline int true_pose(const char *json_path, double *theta, int nd) {
    json_t *root = json_load_file(json_path, 0, NULL);
    json_t *t = json_object_get(json_object_get(json_object_get(root, "ground_truth"), "pose"), "theta");
    int ok = json_is_array(t) && (int)json_array_size(t) == nd;
    for (int d = 0; ok && d < nd; d++) theta[d] = json_number_value(json_array_get(t, (size_t)d));
    json_decref(root);
    return ok;
}

/* The subject's true neutral joint locations (ground_truth.neutral_joints,
 * model frame, hs_joint_name order: 3 * HS_NUM_JOINTS values); 0 if absent. */
static inline int true_neutral_joints(const char *json_path, double *L) {
    json_t *root = json_load_file(json_path, 0, NULL);
    json_t *nj = json_object_get(json_object_get(root, "ground_truth"), "neutral_joints");
    int ok = json_is_object(nj);
    for (int j = 0; ok && j < HS_NUM_JOINTS; j++) {
        json_t *p = json_object_get(nj, hs_joint_name(j));
        ok = json_is_array(p) && json_array_size(p) == 3;
        for (int c = 0; ok && c < 3; c++) L[3 * j + c] = json_number_value(json_array_get(p, (size_t)c));
    }
    json_decref(root);
    return ok;
}

/* Mean |angle error| over the joint DOFs except twists (unobservable from
 * keypoints of a straight finger), radians; sums into *sum, *count. */
static inline void angle_error(const hs_model *m, const double *a, const double *b, double *sum, int *count) {
    for (int d = 6; d < m->ndof; d++) {
        if (m->dofs[d].axis == 2) continue;
        *sum += fabs(a[d] - b[d]);
        ++*count;
    }
}

#endif
