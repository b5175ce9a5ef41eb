/*
 * learn_state.h — a learning or fitting problem with the memory it owns:
 * the unknowns (in the layouts of learn_problem.h), the correspondences, and
 * the steps every stage uses: initialize correspondences, re-anchor them
 * between solves (walking to the closest point), run a stage, and measure.
 */
#ifndef HS_LEARN_STATE_H
#define HS_LEARN_STATE_H

#include "learn_data.h"
#include "learn_problem.h"
#include "learn_solver.h"
#include "learn_tables.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hs__run {
    hs_progress_fn progress;
    void *user;
    double t0;
    int stage_index, num_stages;
    int threads;
    double function_tolerance; /* of each solve (0: 1e-6) */
    /* a stage stops when a round lowers the cost by less than this fraction
     * of it (0: every round runs) */
    double stage_tolerance;
    /* a fit inside learning (re-posing): hs__fit_frames keeps the caller's
     * stage numbering (it always restores stage_tolerance) */
    int nested;
} hs__run;

/* Set up lp over frames d for a model with K components whose basis is
 * (V, L) in the model layout (K * 3nv, K * 75), skin weights W (nv*4) and
 * beta (S*K); the template tables t give the regularizers. lp's arrays are
 * allocated (free with hs__lp_free_state). Poses start at d->theta0. */
hs_status hs__lp_setup(hs__lp *lp, const hs_model *tmpl, const hs_surface *surf, const hs__tables *t,
                       const hs__frames *d, int K, const double *V, const double *L, const double *W,
                       const double *beta);
void hs__lp_free_state(hs__lp *lp);

/* The problem of lp's frame f alone, for fitting that frame again (a stuck
 * frame's other starts, fit_restart.c): lp's model, surface, tables and
 * term weights, frame f's points and keypoints as frame 0 of subject 0,
 * with that subject's beta and the frame's pose and correspondences. lp's
 * shape unknowns (V, L, W, the scales) are shared, read-only: a stage of
 * sub may free only theta, beta and the correspondences. sub owns the rest
 * (free with hs__lp_free_frame_problem, which is also safe on a zeroed sub
 * and on one whose set-up failed); lp must outlive it. */
hs_status hs__lp_frame_problem(const hs__lp *lp, int f, hs__lp *sub);
void hs__lp_free_frame_problem(hs__lp *sub);
/* sub's pose and correspondences back into lp's frame f (lp's caches are
 * then stale: hs__lp_prepare_frames). */
void hs__lp_commit_frame_problem(const hs__lp *sub, hs__lp *lp, int f);

/* The energy's default term weights (docs/learning.md). */
void hs__lp_default_weights(hs__lp *lp);

/* Correspondences: the closest point of each frame's posed surface
 * (k-d tree on a dense sample, then refined by walking Newton steps). */
hs_status hs__lp_init_correspondences(hs__lp *lp, int threads);
/* Re-anchoring between solves: each correspondence walks to the local
 * closest point of its frame's current surface. */
void hs__lp_reanchor(hs__lp *lp, int threads);

/* Run `rounds` solves of at most `iters` iterations over the unknowns in
 * `free`, re-anchoring correspondences before each. */
hs_status hs__lp_stage(hs__lp *lp, unsigned free, int rounds, int iters, const char *name, hs__run *run);

/* Mean, median and 95th percentile of the data points' distances to their
 * frames' surfaces (after re-anchoring), metres. */
void hs__lp_point_errors(hs__lp *lp, double *mean, double *median, double *p95);
/* The same for the points of frame f (as the correspondences stand). */
void hs__lp_frame_errors(const hs__lp *lp, int f, double *mean, double *median, double *p95, size_t *count);
/* Both at once for frame f, from one pass of distances: all[] and *count
 * as hs__lp_frame_errors gives them, and used[] (mean, median, p95) over
 * the points the fit uses, leaving out those trim_points sets aside. use[]:
 * the points used, those set aside beyond the wrist opening (matched to it:
 * the forearm's), and on the far side (matched to surface facing away from
 * the camera; learn_problem.h, trim_boundary and trim_back). */
void hs__lp_frame_use(const hs__lp *lp, int f, double all[3], size_t *count, double used[3], size_t use[3]);

/* The unknowns back in the model layout: V (K*3nv), L (K*75). */
void hs__lp_get_basis(const hs__lp *lp, double *V, double *L);

/* Sorting helper: mean / median / 95th percentile of n values (sorted in place). */
void hs__stats(double *v, size_t n, double *mean, double *median, double *p95);

#ifdef __cplusplus
}
#endif
#endif
