/*
 * learn.h — learning (joint, and the PCA / template baselines) and fitting,
 * on frames already in memory (the public hs_learn loads a dataset first).
 */
#ifndef HS_LEARN_H
#define HS_LEARN_H

#include "learn_state.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hs__learn_report {
    double template_error, template_median, template_p95; /* training points to the posed template */
    double train_error, train_median, train_p95;          /* training points to the learned model */
    double *theta; /* F * ndof: the training frames' final poses (malloc'd; the caller frees), or NULL */
    double *beta;  /* S * K: the training subjects' coefficients in the output model (likewise; PCA and joint) */
} hs__learn_report;

/* Re-posing passes after the first PCA (repose_frames in learn.c). */
#ifndef HS__LEARN_REPOSE_PASSES
#define HS__LEARN_REPOSE_PASSES 2
#endif

hs_status hs__learn_frames(const hs_model *tmpl, const hs__frames *d, const hs_learn_options *opt, hs__run *run,
                           hs_model **out, hs__learn_report *rep);

typedef struct hs__fit_result {
    double mean, median, p95; /* data point to fitted surface, metres */
    double *beta;             /* S*K */
    double *theta;            /* F*ndof */
    double *P;                /* F*3nv: each frame's posed control mesh */
    double *frame_stats;      /* F*3: mean, median, 95th percentile per frame, metres */
    size_t *frame_points;     /* F: points per frame */
    double *frame_used_stats; /* F*3: the same over the points the fit used (not set aside) */
    size_t *frame_use;        /* F*3: points used, set aside beyond the wrist opening, on the far side */
    hs_surface *surf;         /* the fitted model's limit surface (for distances to the fit) */
    double kp_rms;            /* keypoints to the fitted joints, RMS over all frames, metres (0: none) */
    int kp_count;             /* keypoints present in all frames */
    double kp_factor;         /* what their weight was scaled by for their measured noise (1: kept) */
    double *kp_wt;            /* F*25: each keypoint's robust weight at the end (lp.kp_wt; 0: absent) */
    int8_t *restarted;        /* F: 1 where the pose fit was stuck and another start was kept (fit_restart.c) */
} hs__fit_result;

/* Frames of lp whose pose stage (just run) left the scan unexplained, their
 * median residual over HS__FIT_STUCK_FACTOR times the subject's other
 * frames' (or the default sensor's), are fitted again by the same pose stage
 * (rounds, iterations, name) from their start (d->theta0) turned about the
 * hand's axes, each start on a problem of that frame alone (on run->threads
 * cores); a start that makes the frame look like the others, or
 * explains it clearly better than before, is kept.
 * The other frames' poses and correspondences are left as they were.
 * restarted (F, may be NULL): 1 for the frames where another start was
 * kept. fit_restart.c has the why. */
hs_status hs__fit_restart_stuck_frames(hs__lp *lp, const hs__frames *d, hs__run *run, int rounds, int iterations,
                                       const char *name, int8_t *restarted);

/* PCA of the subjects' shapes X (S x D, D = 3 nv + 75; a row per subject)
 * into the model layout: the mean and K-1 modes scaled to one standard
 * deviation over the subjects, as V (K x 3nv) and L (K x 75), with basis
 * (K x D) as scratch, and each subject's beta (S x K: beta_s1 = 1, unit
 * variance per mode). Modes past the data's rank stay zero. */
hs_status hs__pca_basis(int S, int nv, const double *X, int K, double *basis, double *beta, double *V, double *L);

/* Fit a model (bases fixed) to frames: beta per subject, theta per frame.
 * shape_prior multiplies the weight of the beta prior (fits: HS__FIT_SHAPE_PRIOR;
 * learning's re-posing: 1). */
hs_status hs__fit_frames(const hs_model *model, const hs__frames *d, hs__run *run, int iterations,
                         double shape_prior, hs__fit_result *res);
void hs__fit_result_free(hs__fit_result *r);

/* The completed training subjects' median point residual at the synthetic
 * sensor's default noise, where the shape weights were tuned (the standard
 * training set's `residual_mm`: 0.918 mm since session 19's subsampling,
 * which stopped choosing the noisiest points; 1.30-1.355 mm before, 2.18 mm
 * then at twice the noise). Learning scales its shape regularizers by how
 * far the data's residual is above it (learn.c, noise-adaptive
 * regularization); fits judge stuck frames against at least it
 * (fit_restart.c). */
#define HS__REF_RESIDUAL 0.000918

/* Levenberg-Marquardt iterations per round of a fit (hs_fit_options'
 * default): with the trust region carried from round to round, one step
 * per correspondence update converges furthest in a given time (validation
 * subjects, docs/learning.md). */
#define HS__FIT_ITERATIONS 1

/* The weight of a fit's shape prior (beta_k ~ N(0, 1) per mode), times the
 * learning problem's: hs_fit_frames' shape_prior. Chosen on the validation
 * subjects with session 19's points (standard models; posed mm, PCA /
 * joint): 3000-3019 from 2 frames, x1 1.213 / 1.130, x0.5 1.194 / 1.119,
 * x0.25 1.190 / 1.116, x0.1 1.190 / 1.115; from 1 frame x1 1.188 / 1.174,
 * x0.5 1.166 / 1.171, x0.1 1.193 / 1.184; 5000-5039 from 2 frames x1
 * 1.174 / 1.122, x0.5 1.150 / 1.109. The points became less noisy, so the
 * data can carry more of beta. (Learning's re-posing keeps x1.) */
#ifndef HS__FIT_SHAPE_PRIOR
#define HS__FIT_SHAPE_PRIOR 0.5
#endif

#ifdef __cplusplus
}
#endif
#endif
