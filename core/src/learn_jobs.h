/*
 * learn_jobs.h — independent jobs of a learning run (one per subject: its
 * completion, its re-posing fit) on worker threads, with their progress
 * relayed to the calling thread.
 *
 * Why per subject: Ceres' own threads gave no speed (its implicit Schur
 * products are single-threaded, its eliminator's locking cost more than a
 * second thread brought) and summed in run-dependent order, so Ceres runs
 * on one thread (solver_ceres.cpp) and the cores take whole subjects, whose
 * problems are independent: the result does not depend on the thread count.
 */
#ifndef HS_LEARN_JOBS_H
#define HS_LEARN_JOBS_H

#include "learn_state.h"

#ifdef __cplusplus
extern "C" {
#endif

/* One job: work item i of ctx, reporting through run (a copy of the
 * caller's, at stage index base + i * stride). */
typedef hs_status (*hs__job_fn)(void *ctx, int i, hs__run *run);

/* Run job(ctx, i, run_i) for every i in [0, n): on min(run->threads, n)
 * worker threads (run_i->threads = 1: the cores are taken by the jobs), or
 * in order on the calling thread when that is 1. The progress callback is
 * only ever called on the calling thread (the API's promise), one call at a
 * time; when it asks to cancel, every running job stops at its next
 * iteration. Returns HS_OK, or the status and message of the lowest i that
 * failed. Advances run->stage_index by n * stride. */
hs_status hs__run_jobs(int n, int stride, hs__job_fn job, void *ctx, hs__run *run);

#ifdef __cplusplus
}
#endif
#endif
