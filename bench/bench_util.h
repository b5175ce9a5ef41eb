/* bench_util.h — timing, medians, machine description, report lines. */
#ifndef HS_BENCH_UTIL_H
#define HS_BENCH_UTIL_H

#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

static inline double bench_now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static inline double bench_rand(unsigned long long *s) {
    *s ^= *s << 13; *s ^= *s >> 7; *s ^= *s << 17;
    return (double)(*s >> 11) * (1.0 / 9007199254740992.0);
}

static int bench_cmp(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

static inline double bench_median(double *v, int n) {
    qsort(v, (size_t)n, sizeof *v, bench_cmp);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

static inline void bench_print_machine(const char *name) {
    char model[256] = "unknown cpu";
    FILE *f = fopen("/proc/cpuinfo", "r");
    if (f) {
        char line[512];
        while (fgets(line, sizeof line, f))
            if (!strncmp(line, "model name", 10)) {
                char *c = strchr(line, ':');
                if (c) { snprintf(model, sizeof model, "%s", c + 2); model[strcspn(model, "\n")] = 0; }
                break;
            }
        fclose(f);
    }
    printf("%s — %s, %ld cores online; median of repeated runs, one thread unless stated\n", name, model,
           sysconf(_SC_NPROCESSORS_ONLN));
}

/* One line: what, time per op, rate, target and whether it is met. */
static inline void bench_report(const char *what, double sec_per_op, double ops_per_item,
                                const char *unit, double target_sec, const char *target) {
    double ns = sec_per_op * 1e9 / ops_per_item;
    double rate = ops_per_item / sec_per_op;
    const char *verdict = target_sec <= 0 ? "" : (sec_per_op / ops_per_item <= target_sec ? "MET" : "MISSED");
    printf("  %-48s %12.1f ns/op %14.3g %s/s   target %s %s\n", what, ns, rate, unit, target, verdict);
}

#endif
