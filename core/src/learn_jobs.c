/*
 * learn_jobs.c — independent jobs on worker threads, progress relayed to the
 * calling thread (learn_jobs.h).
 *
 * Workers take the next job index from a shared counter; which worker runs
 * a job does not matter, as jobs share nothing they write. Progress: a
 * worker's callback only posts its latest report (and reads the cancel
 * flag); the calling thread waits on a condition variable and forwards the
 * reports of the lowest-numbered running job, so what the user sees moves
 * forward through the jobs' stages as a sequential run's would.
 */
#include "learn_jobs.h"

#include "internal.h"

#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define HS__MAX_WORKERS 64

typedef struct relay {
    hs__job_fn job;
    void *ctx;
    const hs__run *run; /* the caller's */
    int n, stride, workers;
    hs_status *status;                 /* n */
    char (*message)[HS__ERROR_CAP];    /* n: the failed jobs' hs_last_error */

    pthread_mutex_t mu;
    pthread_cond_t cv;
    int next;                      /* the next job to start */
    int running;                   /* workers not yet finished */
    int current[HS__MAX_WORKERS];  /* the job each worker runs, -1: none */
    int stop;                      /* a job failed or the caller cancelled: start no more */
    int cancelled;                 /* the caller's callback asked to cancel */
    int posted;                    /* a report waits to be forwarded */
    hs_progress report;
    char stage[128], what[256];
} relay;

/* The lowest job running now (under mu); n when none. */
static int lowest_running(const relay *r) {
    int lo = r->n;
    for (int t = 0; t < r->workers; t++)
        if (r->current[t] >= 0 && r->current[t] < lo) lo = r->current[t];
    return lo;
}

typedef struct poster {
    relay *r;
    int job;
} poster;

/* A job's progress callback (on its worker): post, and answer the caller's cancel. */
static int post_progress(void *user, const hs_progress *p) {
    poster *ps = user;
    relay *r = ps->r;
    pthread_mutex_lock(&r->mu);
    const int cancel = r->cancelled;
    if (!cancel && ps->job == lowest_running(r)) {
        r->report = *p;
        snprintf(r->stage, sizeof r->stage, "%s", p->stage ? p->stage : "");
        snprintf(r->what, sizeof r->what, "%s", p->what ? p->what : "");
        r->report.stage = r->stage;
        r->report.what = r->what;
        r->posted = 1;
        pthread_cond_signal(&r->cv);
    }
    pthread_mutex_unlock(&r->mu);
    return cancel;
}

typedef struct worker_arg {
    relay *r;
    int index;
} worker_arg;

static void *worker_main(void *arg) {
    const worker_arg *w = arg;
    relay *r = w->r;
    for (;;) {
        pthread_mutex_lock(&r->mu);
        const int i = r->stop || r->next >= r->n ? -1 : r->next++;
        r->current[w->index] = i;
        pthread_mutex_unlock(&r->mu);
        if (i < 0) break;
        hs__run run = *r->run;
        run.stage_index = r->run->stage_index + i * r->stride;
        run.threads = 1;
        poster ps = {r, i};
        if (run.progress) {
            run.progress = post_progress;
            run.user = &ps;
        }
        hs__clear_error();
        const hs_status st = r->job(r->ctx, i, &run);
        r->status[i] = st;
        if (st != HS_OK) {
            snprintf(r->message[i], HS__ERROR_CAP, "%s", hs_last_error());
            pthread_mutex_lock(&r->mu);
            r->stop = 1;
            pthread_mutex_unlock(&r->mu);
        }
    }
    pthread_mutex_lock(&r->mu);
    r->current[w->index] = -1;
    r->running--;
    pthread_cond_signal(&r->cv);
    pthread_mutex_unlock(&r->mu);
    return NULL;
}

static hs_status run_in_order(int n, int stride, hs__job_fn job, void *ctx, hs__run *run) {
    const int base = run->stage_index;
    hs_status st = HS_OK;
    for (int i = 0; i < n && st == HS_OK; i++) {
        hs__run ri = *run;
        ri.stage_index = base + i * stride;
        st = job(ctx, i, &ri);
    }
    run->stage_index = base + n * stride;
    return st;
}

hs_status hs__run_jobs(int n, int stride, hs__job_fn job, void *ctx, hs__run *run) {
    int workers = run->threads < n ? run->threads : n;
    if (workers > HS__MAX_WORKERS) workers = HS__MAX_WORKERS;
    if (workers <= 1) return run_in_order(n, stride, job, ctx, run);

    relay r;
    memset(&r, 0, sizeof r);
    r.job = job;
    r.ctx = ctx;
    r.run = run;
    r.n = n;
    r.stride = stride;
    r.workers = workers;
    r.status = hs__calloc((size_t)n, sizeof *r.status, "job statuses");
    r.message = hs__calloc((size_t)n, sizeof *r.message, "job messages");
    if (!r.status || !r.message) {
        free(r.status);
        free(r.message);
        return HS_ERR_NO_MEMORY;
    }
    for (int t = 0; t < HS__MAX_WORKERS; t++) r.current[t] = -1;
    pthread_mutex_init(&r.mu, NULL);
    pthread_cond_init(&r.cv, NULL);

    pthread_t tid[HS__MAX_WORKERS];
    worker_arg args[HS__MAX_WORKERS];
    int started = 0;
    for (int t = 0; t < workers; t++) {
        args[t] = (worker_arg){&r, t};
        pthread_mutex_lock(&r.mu);
        r.running++;
        pthread_mutex_unlock(&r.mu);
        if (pthread_create(&tid[t], NULL, worker_main, &args[t]) != 0) {
            pthread_mutex_lock(&r.mu);
            r.running--;
            pthread_mutex_unlock(&r.mu);
            break;
        }
        started++;
    }

    hs_status st = HS_OK;
    if (started == 0) { /* no thread could start: the jobs run here */
        pthread_mutex_destroy(&r.mu);
        pthread_cond_destroy(&r.cv);
        free(r.status);
        free(r.message);
        return run_in_order(n, stride, job, ctx, run);
    }

    /* forward the workers' reports on this thread until they are done */
    char stage[128], what[256];
    pthread_mutex_lock(&r.mu);
    while (r.running > 0 || r.posted) {
        if (!r.posted) {
            pthread_cond_wait(&r.cv, &r.mu);
            continue;
        }
        hs_progress p = r.report;
        memcpy(stage, r.stage, sizeof stage);
        memcpy(what, r.what, sizeof what);
        p.stage = stage;
        p.what = what;
        r.posted = 0;
        pthread_mutex_unlock(&r.mu);
        const int cancel = run->progress(run->user, &p);
        pthread_mutex_lock(&r.mu);
        if (cancel) r.cancelled = r.stop = 1;
    }
    pthread_mutex_unlock(&r.mu);
    for (int t = 0; t < started; t++) pthread_join(tid[t], NULL);

    /* the lowest failed job's status and message, as a sequential run's */
    for (int i = 0; i < n && st == HS_OK; i++)
        if (r.status[i] != HS_OK) st = hs__error(r.status[i], "%s", r.message[i]);
    if (st == HS_OK && r.cancelled) st = hs__error(HS_ERR_CANCELLED, "cancelled by the progress callback");
    pthread_mutex_destroy(&r.mu);
    pthread_cond_destroy(&r.cv);
    free(r.status);
    free(r.message);
    run->stage_index += n * stride;
    return st;
}
