/*
 * fit_restart.c — frames whose pose fit is stuck in a wrong basin, fitted
 * again from other starts.
 *
 * A fit's pose stage starts from inverse kinematics on the frame's rough
 * keypoints. Ten-millimetre keypoints put the palm's orientation 10-20°
 * off, and for some views (a fist seen from the side, a thumbs-up) the
 * pose stage then settles with the whole hand turned: the scan is not
 * explained (its median distance to the fit well above the subject's other
 * frames'), and the shape stage after it bends beta to absorb the wrong
 * pose, spoiling every frame of the subject (validation subject 9042: beta
 * at -6.9 standard deviations, 5.5 mm posed error against 1.5). Such a
 * frame is recognized by that residual and fitted again from its start
 * turned by ±30° about each of the hand's axes, on a problem of that frame
 * alone; a start after which the frame looks like its subject's others, or
 * is explained clearly better than before, is kept. A frame none of those
 * unsticks (a start turned by 90° or more: the back of the hand taken for
 * the palm) is tried from ±90° and 180° turns next. The frames that were
 * not stuck are left exactly as they were. docs/learning.md has the figures.
 */
#include "learn.h"

#include "ik.h"
#include "learn_jobs.h"
#include "pose.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* The level a frame's median scan residual after the pose stage is judged
 * against: the subject's other frames' best, and at least the completed
 * training subjects' median point residual at the synthetic sensor's default
 * noise (HS__REF_RESIDUAL, learn.h), so a noisier sensor raises it and a
 * single frame has one. */
#ifndef HS__FIT_RESIDUAL_FLOOR
#define HS__FIT_RESIDUAL_FLOOR HS__REF_RESIDUAL
#endif
/* Stuck: above this many times the level. The pose stages of 320 validation
 * frames (3000-3019, 5000-5039, 9000-9099; PCA and joint models) stay below
 * 1.3 times it but for a few: 1.4-1.7 (some of them turned hands), and 2.4-2.6
 * for a hand turned entirely. Session 13 flagged at 1.3, which then refitted
 * two more validation frames than 1.5, both better. Since re-anchoring looks
 * far correspondences up again (learn_state.c) 1.3 and 1.5 give the same
 * fits on all those frames, on the standard test subjects and on 5000-5039
 * from one frame, and 1.5 flags fewer frames for nothing: mean fits 3-30 ms
 * faster from 2 frames, 60-80 instead of 115-126 ms from one (docs/learning.md,
 * session 18). 1.15 refits 13 more frames for 0.001-0.002 mm at 50-60 ms
 * more; without restarts 9000-9099 loses 0.02-0.04 mm. */
#ifndef HS__FIT_STUCK_FACTOR
#define HS__FIT_STUCK_FACTOR 1.5
#endif
/* Another start is kept when its pose stage leaves the frame below where it
 * was and either below this many times the level (it then looks like its
 * subject's other frames) ... */
#ifndef HS__FIT_UNSTUCK_FACTOR
#define HS__FIT_UNSTUCK_FACTOR 1.25
#endif
/* ... or below this fraction of where it was (a frame can be harder than its
 * subject's others: from its true pose, a synthetic frame's median was 1.3
 * times its sibling's, so the level alone rejected good starts). */
#ifndef HS__FIT_BETTER_FACTOR
#define HS__FIT_BETTER_FACTOR 0.8
#endif
/* The starts, in two rings: first the frame's start turned +-30 degrees
 * about each of the hand's axes; a frame that none of those unsticks, then
 * +-90 degrees about each axis and 180 about each (the hand seen from its
 * other side: the palm for the back, as a tracker may take it). The second
 * ring costs only such frames; a frame the first ring unsticks comes out as
 * it did before the second ring existed. */
typedef struct start_turn {
    int axis;
    double degrees;
} start_turn;
static const start_turn ring1[] = {{0, 30}, {0, -30}, {1, 30}, {1, -30}, {2, 30}, {2, -30}};
static const start_turn ring2[] = {{0, 90}, {0, -90}, {1, 90}, {1, -90}, {2, 90}, {2, -90}, {0, 180}, {1, 180},
                                   {2, 180}};

static size_t frame_points(const hs__frames *d, int f) { return d->frame_first[f + 1] - d->frame_first[f]; }

static double frame_median(const hs__lp *lp, int f) {
    double mean, median, p95;
    size_t count;
    hs__lp_frame_errors(lp, f, &mean, &median, &p95, &count);
    return count ? median : 0;
}

/* theta's global rotation R -> R Rot(axis, angle): the hand turned about its
 * own axis through the wrist (the root) */
static void turn_start(double *theta, int axis, double angle) {
    double w[3] = {0, 0, 0}, Rl[9], R0[9], R1[9];
    w[axis] = angle;
    hs__rotvec_to_matrix(w, Rl);
    hs__rotvec_to_matrix(theta + 3, R0);
    hs__m3_mul(R0, Rl, R1);
    hs__matrix_to_rotvec(R1, theta + 3);
}

/* The starts: job i fits stuck frame frames[i / STARTS] again from its
 * start turned the (i % STARTS)-th way, on a problem of that frame alone.
 * The pose stage fits each frame on its own anyway (beta is held), so the
 * other frames need not be solved again, and the starts, independent, run
 * on the cores (learn_jobs.h): the same result at any thread count. */
typedef struct starts {
    const hs__lp *lp;
    const hs__frames *d;
    const int *frames;
    const start_turn *turns; /* the ring */
    int nturns;
    int rounds, iterations;
    const char *name;
    hs__lp *sub;    /* per job: its frame's problem, kept for the choice (zeroed until made) */
    double *median; /* per job: the frame's median scan residual after it */
} starts;

static hs_status run_start(void *ctx, int i, hs__run *run) {
    starts *c = ctx;
    const int f = c->frames[i / c->nturns], nd = c->lp->ndof;
    const start_turn *t = &c->turns[i % c->nturns];
    hs__lp *sub = &c->sub[i];
    HS_TRY(hs__lp_frame_problem(c->lp, f, sub));
    memcpy(sub->theta, c->d->theta0 + (size_t)f * nd, sizeof(double) * (size_t)nd);
    turn_start(sub->theta, t->axis, t->degrees * 3.14159265358979323846 / 180);
    HS_TRY(hs__lp_init_correspondences(sub, 1));
    HS_TRY(hs__lp_stage(sub, HS__FREE_THETA | HS__FREE_CORR, c->rounds, c->iterations, c->name, run));
    c->median[i] = frame_median(sub, 0);
    return HS_OK;
}

/* Every start of the ring for the nstuck frames whose level is set (>= 0),
 * then each such frame from its best start that passes, in the starts'
 * order (med[f] becomes its median), or as it was if none does. A frame
 * still stuck keeps its level for the next ring; the others' is cleared
 * (-1). *left: how many are still stuck. */
static hs_status refit_stuck(hs__lp *lp, const hs__frames *d, hs__run *run, int rounds, int iterations,
                             const char *name, const start_turn *turns, int nturns, double *med,
                             double *level, int nstuck, int8_t *restarted, int *left) {
    const int n = nstuck * nturns;
    int *frames = hs__alloc((size_t)nstuck, sizeof(int), "stuck frames");
    starts c = {lp, d, frames, turns, nturns, rounds, iterations, name,
                hs__calloc((size_t)n, sizeof(hs__lp), "restart problems"),
                hs__alloc((size_t)n, sizeof(double), "restart residuals")};
    *left = 0;
    hs_status st = HS_OK;
    if (!frames || !c.sub || !c.median) st = HS_ERR_NO_MEMORY;
    if (st == HS_OK) {
        for (int f = 0, q = 0; f < lp->F; f++)
            if (level[f] >= 0) frames[q++] = f;
        if (!run->nested) run->num_stages += n;
        st = hs__run_jobs(n, 1, run_start, &c, run);
    }
    int committed = 0;
    for (int q = 0; q < nstuck && st == HS_OK; q++) {
        const int f = frames[q];
        int chosen = -1;
        double best = med[f];
        for (int a = 0; a < nturns; a++) {
            const double m = c.median[q * nturns + a];
            if (m < best && (m < HS__FIT_UNSTUCK_FACTOR * level[f] || m < HS__FIT_BETTER_FACTOR * med[f])) {
                best = m;
                chosen = q * nturns + a;
            }
        }
        if (chosen >= 0) {
            hs__lp_commit_frame_problem(&c.sub[chosen], lp, f);
            committed = 1;
            med[f] = best;
        }
        /* still stuck: left for the next ring, which must do better */
        if (med[f] > HS__FIT_STUCK_FACTOR * level[f]) (*left)++;
        else level[f] = -1;
        if (restarted && chosen >= 0) restarted[f] = 1;
    }
    if (committed) hs__lp_prepare_frames(lp, 0, lp->F, false); /* the caches of the new poses */
    for (int i = 0; c.sub && i < n; i++) hs__lp_free_frame_problem(&c.sub[i]); /* made or still zeroed */
    free(frames); free(c.sub); free(c.median);
    return st;
}

hs_status hs__fit_restart_stuck_frames(hs__lp *lp, const hs__frames *d, hs__run *run, int rounds, int iterations,
                                       const char *name, int8_t *restarted) {
    const int F = lp->F;
    if (restarted) memset(restarted, 0, (size_t)F);
    if (F < 1 || lp->N == 0) return HS_OK;
    double *med = hs__alloc((size_t)F, sizeof(double), "frame residuals");
    double *level = hs__alloc((size_t)F, sizeof(double), "frame levels");
    hs_status st = med && level ? HS_OK : HS_ERR_NO_MEMORY;
    int nstuck = 0;
    for (int f = 0; f < F && st == HS_OK; f++) med[f] = frame_median(lp, f);
    /* stuck: above HS__FIT_STUCK_FACTOR times the level, every frame judged
     * before any is refitted; level -1 marks the frames that are not */
    for (int f = 0; f < F && st == HS_OK; f++) {
        double others = INFINITY; /* the subject's other frames' best */
        for (int g = 0; g < F; g++)
            if (g != f && lp->frame_subject[g] == lp->frame_subject[f] && frame_points(d, g) > 0)
                others = fmin(others, med[g]);
        level[f] = isfinite(others) ? fmax(HS__FIT_RESIDUAL_FLOOR, others) : HS__FIT_RESIDUAL_FLOOR;
        if (frame_points(d, f) > 0 && med[f] > HS__FIT_STUCK_FACTOR * level[f]) nstuck++;
        else level[f] = -1;
    }
    int left = 0;
    if (st == HS_OK && nstuck)
        st = refit_stuck(lp, d, run, rounds, iterations, name, ring1, (int)(sizeof ring1 / sizeof *ring1), med, level,
                         nstuck, restarted, &left);
    if (st == HS_OK && left)
        st = refit_stuck(lp, d, run, rounds, iterations, name, ring2, (int)(sizeof ring2 / sizeof *ring2), med, level,
                         left, restarted, &left);
    free(med); free(level);
    if (st == HS_ERR_NO_MEMORY) return hs__error(st, "fit: out of memory restarting stuck frames");
    return st;
}
