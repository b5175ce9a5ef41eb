/*
 * ik.h — inverse kinematics: a pose theta from (noisy) joint keypoints, within
 * the joint limits. Used for the rough initialization of every frame.
 */
#ifndef HS_IK_H
#define HS_IK_H

#include "model.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hs__ik_result {
    int iterations;
    double rms;      /* root-mean-square keypoint error at the solution, metres */
    double max_err;  /* largest keypoint error, metres */
} hs__ik_result;

/* Keypoint error assumed when the caller gives none: a hand tracker's
 * ~10 mm noise; with a model's learned pose prior, 20 mm (the noise plus the
 * mismatch of the model's mean skeleton with the user's, which the prior
 * can absorb): on the validation subjects (3000-3019, 10 mm keypoints) the
 * IK's mean angle error under the learned prior is 5.06 / 4.91 / 4.87 /
 * 5.00 / 5.28 deg for 12 / 15 / 20 / 25 / 30 mm (the re-posed training's
 * joint model; 5.7 / 5.1 / 5.0 / 5.1 / 5.4 for 10 / 15 / 20 / 25 / 30 mm
 * with the earlier one's), while under the generic mid-range
 * prior (the template, learning's start) a larger value only pulls towards
 * mid-range (held-out error of the fits after learning: 1.50 -> 1.70 mm). */
#define HS__IK_SIGMA_GENERIC 0.010
#define HS__IK_SIGMA_LEARNED 0.020
/* The default for model m: HS__IK_SIGMA_LEARNED if it has a learned pose
 * prior, else HS__IK_SIGMA_GENERIC. */
double hs__ik_default_sigma(const hs_model *m);

/* Robust keypoints (IK and fits): a tracker's gross errors, such as a lost
 * finger, are weighed down. A keypoint farther than c from its joint gets
 * the weight (c / e)^2 on its squared residual (least squares within c,
 * a logarithmic loss beyond), c = factor x the median distance of the
 * keypoints and at least HS__KP_ROBUST_FLOOR, so exact keypoints are not
 * all "outliers" of a tiny median. hs__kp_robust_threshold sorts dist
 * (n values) in place and returns c (HS__KP_ROBUST_FLOOR when n is 0). */
#define HS__KP_ROBUST_FLOOR 0.005
double hs__kp_robust_threshold(double *dist, size_t n, double factor);
static inline double hs__kp_robust_weight(double e, double c) { return e > c ? (c / e) * (c / e) : 1.0; }
/* A keypoint the weights distrust: weighed below 1/2 (0 is an absent one,
 * in the fit's per-keypoint weights). One definition for the API's counts
 * and the fit report (handshape.h documents the 1/2 for clients). */
static inline int hs__kp_distrusted(double w) { return w > 0 && w < 0.5; }

/* keypoints: 75 doubles (joint order), present: 25 flags; L: the rest joint
 * locations of the subject (L(beta)); sigma: the keypoints' noise (metres,
 * > 0), which weighs the joint-angle prior; theta: ndof out. Needs the wrist
 * and at least 4 more joints (the caller checks). */
hs_status hs__ik_solve(const hs_model *m, const double *L, const double *keypoints,
                       const int32_t *present, double sigma, double *theta, hs__ik_result *res);

/* Rotation vector of a rotation matrix (row-major), robust near pi. */
void hs__matrix_to_rotvec(const double *R, double *w);

#ifdef __cplusplus
}
#endif
#endif
