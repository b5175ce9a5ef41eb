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
 * turned by ±30° about each of the hand's axes; a start after which the
 * frame looks like its subject's others, or is explained clearly better
 * than before, is kept. The frames that were not stuck are left exactly as
 * they were. docs/learning.md has the figures.
 */
#include "learn.h"

#include "ik.h"
#include "pose.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* The level a frame's median scan residual after the pose stage is judged
 * against: the subject's other frames' best, and at least the completed
 * training subjects' median point residual at the synthetic sensor's default
 * noise (1.355 mm; learn.c, noise-adaptive regularization), so a noisier
 * sensor raises it and a single frame has one. */
#define HS__FIT_RESIDUAL_FLOOR 1.355e-3
/* Stuck: above this many times the level. The pose stages of 320 validation
 * frames (3000-3019, 5000-5039, 9000-9099; PCA and joint models) stay below
 * 1.3 times it but for a few: 1.4-1.7 (some of them turned hands), and 2.4-2.6
 * for a hand turned entirely. */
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
#define HS__FIT_RESTART_DEGREES 30.0
#define HS__FIT_RESTART_STARTS 6 /* +-angle about the hand's x, y and z axes */

/* One frame's pose and correspondences, to put back what a start changed.
 * What derives from them (boundary trimming, keypoint weights) is not kept:
 * every stage recomputes it from them before it solves, as does the fit's
 * result. */
typedef struct frame_state {
    double *theta; /* ndof */
    int32_t *face; /* the frame's points */
    double *ab;
} frame_state;

static size_t frame_points(const hs__frames *d, int f) { return d->frame_first[f + 1] - d->frame_first[f]; }

static int state_alloc(frame_state *s, int nd, size_t n) {
    s->theta = malloc(sizeof(double) * (size_t)nd);
    s->face = malloc(sizeof(int32_t) * (n ? n : 1));
    s->ab = malloc(sizeof(double) * 2 * (n ? n : 1));
    return s->theta && s->face && s->ab;
}

static void state_free(frame_state *s) {
    free(s->theta); free(s->face); free(s->ab);
    memset(s, 0, sizeof *s);
}

static void state_save(frame_state *s, const hs__lp *lp, const hs__frames *d, int f) {
    const size_t n0 = d->frame_first[f], n = frame_points(d, f);
    memcpy(s->theta, lp->theta + (size_t)f * lp->ndof, sizeof(double) * (size_t)lp->ndof);
    memcpy(s->face, lp->face + n0, sizeof(int32_t) * n);
    memcpy(s->ab, lp->ab + 2 * n0, sizeof(double) * 2 * n);
}

static void state_restore(const frame_state *s, hs__lp *lp, const hs__frames *d, int f) {
    const size_t n0 = d->frame_first[f], n = frame_points(d, f);
    memcpy(lp->theta + (size_t)f * lp->ndof, s->theta, sizeof(double) * (size_t)lp->ndof);
    memcpy(lp->face + n0, s->face, sizeof(int32_t) * n);
    memcpy(lp->ab + 2 * n0, s->ab, sizeof(double) * 2 * n);
}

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

hs_status hs__fit_restart_stuck_frames(hs__lp *lp, const hs__frames *d, hs__run *run, int rounds, int iterations,
                                       const char *name, int8_t *restarted) {
    const int F = lp->F, nd = lp->ndof;
    if (restarted) memset(restarted, 0, (size_t)F);
    if (F < 1 || lp->N == 0) return HS_OK;
    double *med = malloc(sizeof(double) * (size_t)F), *level = malloc(sizeof(double) * (size_t)F);
    int8_t *stuck = calloc((size_t)F, 1);
    frame_state *orig = calloc((size_t)F, sizeof *orig), *best = calloc((size_t)F, sizeof *best);
    double *best_med = malloc(sizeof(double) * (size_t)F);
    hs_status st = HS_OK;
    if (!med || !level || !stuck || !orig || !best || !best_med) { st = HS_ERR_NO_MEMORY; goto done; }
    for (int f = 0; f < F; f++) med[f] = frame_median(lp, f);
    int nstuck = 0;
    for (int f = 0; f < F; f++) {
        double others = INFINITY; /* the subject's other frames' best */
        for (int g = 0; g < F; g++)
            if (g != f && lp->frame_subject[g] == lp->frame_subject[f] && frame_points(d, g) > 0)
                others = fmin(others, med[g]);
        level[f] = isfinite(others) ? fmax(HS__FIT_RESIDUAL_FLOOR, others) : HS__FIT_RESIDUAL_FLOOR;
        stuck[f] = frame_points(d, f) > 0 && med[f] > HS__FIT_STUCK_FACTOR * level[f];
        nstuck += stuck[f];
    }
    if (!nstuck) goto done;
    for (int f = 0; f < F; f++) {
        if (!state_alloc(&orig[f], nd, frame_points(d, f)) ||
            (stuck[f] && !state_alloc(&best[f], nd, frame_points(d, f)))) {
            st = HS_ERR_NO_MEMORY;
            goto done;
        }
        state_save(&orig[f], lp, d, f);
        if (stuck[f]) { state_save(&best[f], lp, d, f); best_med[f] = med[f]; }
    }
    if (!run->nested) run->num_stages += HS__FIT_RESTART_STARTS;
    const double angle = HS__FIT_RESTART_DEGREES * 3.14159265358979323846 / 180;
    for (int a = 0; a < HS__FIT_RESTART_STARTS && st == HS_OK; a++) {
        /* every frame from where the pose stage left it, the stuck ones turned */
        for (int f = 0; f < F; f++) {
            state_restore(&orig[f], lp, d, f);
            if (!stuck[f]) continue;
            memcpy(lp->theta + (size_t)f * nd, d->theta0 + (size_t)f * nd, sizeof(double) * nd);
            turn_start(lp->theta + (size_t)f * nd, a / 2, a % 2 ? -angle : angle);
        }
        st = hs__lp_init_correspondences(lp, run->threads);
        if (st == HS_OK) st = hs__lp_stage(lp, HS__FREE_THETA | HS__FREE_CORR, rounds, iterations, name, run);
        if (st != HS_OK) break;
        for (int f = 0; f < F; f++) {
            if (!stuck[f]) continue;
            const double m = frame_median(lp, f);
            if (m < best_med[f] && (m < HS__FIT_UNSTUCK_FACTOR * level[f] || m < HS__FIT_BETTER_FACTOR * med[f])) {
                best_med[f] = m;
                state_save(&best[f], lp, d, f);
                if (restarted) restarted[f] = 1;
            }
        }
    }
    /* the frames that were not stuck exactly as they were; the stuck ones
     * from their best start (or as they were, if none was good enough) */
    for (int f = 0; f < F; f++) state_restore(stuck[f] ? &best[f] : &orig[f], lp, d, f);
    hs__lp_prepare_frames(lp, 0, F, false);
done:
    if (orig)
        for (int f = 0; f < F; f++) state_free(&orig[f]);
    if (best)
        for (int f = 0; f < F; f++) state_free(&best[f]);
    free(orig); free(best); free(med); free(level); free(stuck); free(best_med);
    if (st == HS_ERR_NO_MEMORY) return hs__error(st, "fit: out of memory restarting stuck frames");
    return st;
}
