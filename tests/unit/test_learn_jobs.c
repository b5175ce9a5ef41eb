#define _POSIX_C_SOURCE 200809L /* nanosleep */
/*
 * test_learn_jobs.c — learning's per-subject jobs on worker threads
 * (learn_jobs.h): every job runs once with its own stage numbering; the
 * progress callback is only called on the calling thread, moving forward;
 * a cancel there stops the jobs; the lowest failed job's status and
 * message come back whichever failed first.
 */
#include "learn_jobs.h"
#include "test_util.h"

#include <pthread.h>
#include <time.h>

#define MAX_JOBS 16

typedef struct jobs {
    int n;
    int runs[MAX_JOBS];      /* how often each job ran */
    int stage[MAX_JOBS];     /* the stage index its run started at */
    int threads[MAX_JOBS];   /* its run's thread count */
    int fail_mask;           /* jobs that fail, each with its own message */
    int slow_mask;           /* jobs that take a few ms more */
    int reports;             /* progress reports per job */
    int cancelled_seen;      /* jobs whose callback said cancel */
    pthread_mutex_t mu;
} jobs;

static void nap_ms(int ms) {
    struct timespec ts = {0, ms * 1000000L};
    nanosleep(&ts, NULL);
}

static hs_status job(void *user, int i, hs__run *run) {
    jobs *j = user;
    pthread_mutex_lock(&j->mu);
    j->runs[i]++;
    j->stage[i] = run->stage_index;
    j->threads[i] = run->threads;
    pthread_mutex_unlock(&j->mu);
    if (j->slow_mask & (1 << i)) nap_ms(30);
    for (int r = 0; r < j->reports; r++) {
        nap_ms(1);
        hs_progress p = {"job", run->stage_index, run->num_stages, r, j->reports, 1.0, 0.0, ""};
        if (run->progress && run->progress(run->user, &p)) {
            pthread_mutex_lock(&j->mu);
            j->cancelled_seen++;
            pthread_mutex_unlock(&j->mu);
            return hs__error(HS_ERR_CANCELLED, "job %d cancelled", i);
        }
    }
    if (j->fail_mask & (1 << i)) return hs__error(i == 3 ? HS_ERR_NUMERIC : HS_ERR_IO, "job %d failed", i);
    return HS_OK;
}

typedef struct watcher {
    pthread_t caller;
    int calls, wrong_thread, backwards, last_stage;
    int cancel_after; /* 0: never */
} watcher;

static int on_progress(void *user, const hs_progress *p) {
    watcher *w = user;
    w->calls++;
    if (!pthread_equal(pthread_self(), w->caller)) w->wrong_thread++;
    if (p->stage_index < w->last_stage) w->backwards++;
    w->last_stage = p->stage_index;
    return w->cancel_after > 0 && w->calls >= w->cancel_after;
}

static void init_jobs(jobs *j, int n) {
    memset(j, 0, sizeof *j);
    j->n = n;
    pthread_mutex_init(&j->mu, NULL);
}

static void test_every_job_once(void) {
    const int counts[] = {0, 1, 2, 7, 16}, thread_counts[] = {1, 2, 3, 8};
    for (size_t a = 0; a < sizeof counts / sizeof *counts; a++)
        for (size_t b = 0; b < sizeof thread_counts / sizeof *thread_counts; b++) {
            const int n = counts[a], T = thread_counts[b];
            jobs j;
            init_jobs(&j, n);
            j.reports = 3;
            watcher w = {pthread_self(), 0, 0, 0, 0, 0};
            hs__run run = {on_progress, &w, 0, 10, 10 + 2 * n + 5, T, 0, 0, 0};
            CHECK_OK(hs__run_jobs(n, 2, job, &j, &run));
            CHECKF(run.stage_index == 10 + 2 * n, "n = %d, threads %d: stage index %d after", n, T, run.stage_index);
            for (int i = 0; i < n; i++) {
                CHECKF(j.runs[i] == 1, "n = %d, threads %d: job %d ran %d times", n, T, i, j.runs[i]);
                CHECKF(j.stage[i] == 10 + 2 * i, "job %d started at stage %d", i, j.stage[i]);
                const int want_threads = T > 1 && n > 1 ? 1 : T; /* workers leave the cores to the jobs */
                CHECKF(j.threads[i] == want_threads, "n = %d, threads %d: job %d ran with %d threads", n, T, i,
                       j.threads[i]);
            }
            CHECKF(w.wrong_thread == 0, "n = %d, threads %d: %d of %d progress calls on another thread", n, T,
                   w.wrong_thread, w.calls);
            CHECKF(w.backwards == 0, "n = %d, threads %d: the stage index went back %d times", n, T, w.backwards);
            CHECKF(n == 0 || w.calls > 0, "n = %d, threads %d: no progress reached the caller", n, T);
            pthread_mutex_destroy(&j.mu);
        }
    /* no callback at all */
    jobs j;
    init_jobs(&j, 5);
    j.reports = 2;
    hs__run run = {NULL, NULL, 0, 0, 10, 2, 0, 0, 0};
    CHECK_OK(hs__run_jobs(5, 1, job, &j, &run));
    for (int i = 0; i < 5; i++) CHECK(j.runs[i] == 1);
    pthread_mutex_destroy(&j.mu);
}

static void test_cancel(void) {
    for (int T = 1; T <= 2; T++) {
        jobs j;
        init_jobs(&j, 12);
        j.reports = 20;
        watcher w = {pthread_self(), 0, 0, 0, 0, 5};
        hs__run run = {on_progress, &w, 0, 0, 12, T, 0, 0, 0};
        hs_status st = hs__run_jobs(12, 1, job, &j, &run);
        CHECKF(st == HS_ERR_CANCELLED, "threads %d: cancel gave status %d (%s)", T, st, hs_last_error());
        int ran = 0;
        for (int i = 0; i < 12; i++) ran += j.runs[i];
        CHECKF(ran < 12, "threads %d: all %d jobs ran after the cancel", T, ran);
        CHECKF(j.cancelled_seen >= 1, "threads %d: no job saw the cancel", T);
        CHECKF(w.calls <= 5 + 2 * T, "threads %d: %d progress calls after asking to cancel at the 5th", T, w.calls);
        pthread_mutex_destroy(&j.mu);
    }
}

static void test_lowest_failure_wins(void) {
    for (int T = 1; T <= 2; T++) {
        jobs j;
        init_jobs(&j, 8);
        j.fail_mask = (1 << 3) | (1 << 4);
        j.slow_mask = 1 << 3; /* job 4 fails first on two threads */
        hs__run run = {NULL, NULL, 0, 0, 8, T, 0, 0, 0};
        hs_status st = hs__run_jobs(8, 1, job, &j, &run);
        CHECKF(st == HS_ERR_NUMERIC, "threads %d: status %d, want job 3's", T, st);
        CHECKF(strcmp(hs_last_error(), "job 3 failed") == 0, "threads %d: message '%s', want job 3's", T,
               hs_last_error());
        CHECKF(j.runs[7] == 0, "threads %d: job 7 started after a failure", T);
        pthread_mutex_destroy(&j.mu);
    }
}

int main(void) {
    RUN(test_every_job_once);
    RUN(test_cancel);
    RUN(test_lowest_failure_wins);
    return test_summary();
}
