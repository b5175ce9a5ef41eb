/* clock.c — a monotonic clock for progress reports and timings. */
#define _POSIX_C_SOURCE 200809L
#include "internal.h"

#include <time.h>

double hs__now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}
