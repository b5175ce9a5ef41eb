/*
 * test_util.h — the unit tests' tiny harness. Each test file defines test
 * functions, lists them in main with RUN(name), and ends with
 * `return test_summary();`, which prints "N passed, N failed" and returns
 * non-zero if any check failed.
 */
#ifndef HS_TEST_UTIL_H
#define HS_TEST_UTIL_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int tu_checks_failed_in_test = 0;
static int tu_tests_passed = 0, tu_tests_failed = 0;

#define CHECK(cond)                                                                                \
    do {                                                                                           \
        if (!(cond)) {                                                                             \
            fprintf(stderr, "  FAIL %s:%d: %s\n", __FILE__, __LINE__, #cond);                      \
            tu_checks_failed_in_test++;                                                            \
        }                                                                                          \
    } while (0)

#define CHECKF(cond, ...)                                                                          \
    do {                                                                                           \
        if (!(cond)) {                                                                             \
            fprintf(stderr, "  FAIL %s:%d: %s: ", __FILE__, __LINE__, #cond);                      \
            fprintf(stderr, __VA_ARGS__);                                                          \
            fprintf(stderr, "\n");                                                                 \
            tu_checks_failed_in_test++;                                                            \
        }                                                                                          \
    } while (0)

/* A status call that must succeed; prints the library's message if not. */
#define CHECK_OK(expr)                                                                             \
    do {                                                                                           \
        hs_status tu_st = (expr);                                                                  \
        if (tu_st != HS_OK) {                                                                      \
            fprintf(stderr, "  FAIL %s:%d: %s -> %s: %s\n", __FILE__, __LINE__, #expr,             \
                    hs_status_str(tu_st), hs_last_error());                                        \
            tu_checks_failed_in_test++;                                                            \
        }                                                                                          \
    } while (0)

/* A status call that must fail with `want` and leave a non-empty message. */
#define CHECK_ERR(expr, want)                                                                      \
    do {                                                                                           \
        hs_status tu_st = (expr);                                                                  \
        if (tu_st != (want) || hs_last_error()[0] == '\0') {                                       \
            fprintf(stderr, "  FAIL %s:%d: %s -> %s (want %s), message \"%s\"\n", __FILE__,        \
                    __LINE__, #expr, hs_status_str(tu_st), hs_status_str(want), hs_last_error());  \
            tu_checks_failed_in_test++;                                                            \
        }                                                                                          \
    } while (0)

#define RUN(fn)                                                                                    \
    do {                                                                                           \
        tu_checks_failed_in_test = 0;                                                              \
        fprintf(stderr, "[ RUN  ] %s\n", #fn);                                                     \
        fn();                                                                                      \
        if (tu_checks_failed_in_test) {                                                            \
            tu_tests_failed++;                                                                     \
            fprintf(stderr, "[ FAIL ] %s (%d checks)\n", #fn, tu_checks_failed_in_test);           \
        } else {                                                                                   \
            tu_tests_passed++;                                                                     \
            fprintf(stderr, "[  OK  ] %s\n", #fn);                                                 \
        }                                                                                          \
    } while (0)

static inline int test_summary(void) {
    printf("%d passed, %d failed\n", tu_tests_passed, tu_tests_failed);
    return tu_tests_failed ? 1 : 0;
}

/* Deterministic xorshift random numbers for tests (fixed seeds). */
typedef struct { unsigned long long s; } tu_rng;
static inline double tu_uniform(tu_rng *r) {
    r->s ^= r->s << 13; r->s ^= r->s >> 7; r->s ^= r->s << 17;
    return (double)(r->s >> 11) * (1.0 / 9007199254740992.0);
}

/* Options for a synthetic dataset of `subjects` x `frames` per subject, the
 * generator's defaults otherwise (set more fields before hs_synth_dataset). */
#include "handshape.h"
static inline hs_synth_options tu_synth_options(int subjects, int frames) {
    hs_synth_options o;
    memset(&o, 0, sizeof o);
    o.size = sizeof o;
    o.subjects = subjects;
    o.frames_per_subject = frames;
    return o;
}

/* A whole file, NUL-terminated (so text can be searched with strstr);
 * *n: its length. NULL if it cannot be read whole. The caller frees. */
static inline unsigned char *tu_read_file(const char *path, size_t *n) {
    *n = 0;
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    long len = fseek(f, 0, SEEK_END) == 0 ? ftell(f) : -1;
    unsigned char *b = len >= 0 && fseek(f, 0, SEEK_SET) == 0 ? (unsigned char *)malloc((size_t)len + 1) : NULL;
    if (b && fread(b, 1, (size_t)len, f) != (size_t)len) { free(b); b = NULL; }
    fclose(f);
    if (b) { b[len] = 0; *n = (size_t)len; }
    return b;
}

/* Remove a file or a folder tree (test temp folders). POSIX. */
#include <dirent.h>
#include <unistd.h>
static inline void tu_rm_rf(const char *path) {
    DIR *d = opendir(path);
    if (d) {
        struct dirent *e;
        while ((e = readdir(d))) {
            if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, "..")) continue;
            size_t n = strlen(path) + strlen(e->d_name) + 2;
            char *p = (char *)malloc(n);
            if (!p) continue;
            snprintf(p, n, "%s/%s", path, e->d_name);
            tu_rm_rf(p);
            free(p);
        }
        closedir(d);
        rmdir(path);
    } else {
        unlink(path);
    }
}

#endif
