/*
 * error.c — statuses, the thread-local last-error message, and the argument
 * checks every public function starts with.
 */
#include "internal.h"

#include <stdarg.h>
#include <stdio.h>
#include <string.h>

/* Thread-local, so concurrent calls on different threads (the add-on's worker
 * thread and Blender's main thread) never see each other's messages. */
static _Thread_local char hs__last_error[HS__ERROR_CAP];

hs_status hs__error(hs_status status, const char *fmt, ...) {
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(hs__last_error, sizeof hs__last_error, fmt, ap);
    va_end(ap);
    return status;
}

void hs__clear_error(void) { hs__last_error[0] = '\0'; }

const char *hs_last_error(void) { return hs__last_error; }

const char *hs_status_str(hs_status status) {
    switch (status) {
    case HS_OK: return "ok";
    case HS_ERR_INVALID_ARGUMENT: return "invalid argument";
    case HS_ERR_OUT_OF_RANGE: return "out of range";
    case HS_ERR_BUFFER_TOO_SMALL: return "buffer too small";
    case HS_ERR_NO_MEMORY: return "out of memory";
    case HS_ERR_IO: return "i/o error";
    case HS_ERR_FORMAT: return "malformed input";
    case HS_ERR_UNSUPPORTED: return "unsupported";
    case HS_ERR_NUMERIC: return "numerical failure";
    case HS_ERR_CANCELLED: return "cancelled";
    case HS_ERR_INTERNAL: return "internal error";
    }
    return "unknown status";
}

int hs_version(void) { return HS_VERSION; }

const char *hs_version_string(void) {
#define HS__STR2(x) #x
#define HS__STR(x) HS__STR2(x)
    return HS__STR(HS_VERSION_MAJOR) "." HS__STR(HS_VERSION_MINOR) "." HS__STR(HS_VERSION_PATCH);
}

hs_status hs__check_ptr(const void *p, const char *fn, const char *what) {
    if (p) return HS_OK;
    return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: argument '%s' is NULL", fn, what);
}

hs_status hs__check_count(size_t have, size_t need, const char *fn, const char *what) {
    if (have >= need) return HS_OK;
    return hs__error(HS_ERR_BUFFER_TOO_SMALL, "%s: '%s' holds %zu values, %zu are needed", fn, what,
                     have, need);
}

hs_status hs__check_finite(const double *v, size_t n, const char *fn, const char *what) {
    for (size_t i = 0; i < n; i++)
        if (!isfinite(v[i]))
            return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: '%s'[%zu] is not finite (%g)", fn, what,
                             i, v[i]);
    return HS_OK;
}
