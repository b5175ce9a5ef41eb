/*
 * internal.h — what the library's own files share and the public header does
 * not show: error reporting, checked allocation, small vector helpers, and the
 * internal interfaces of the C++ adapters (which hide every C++ type).
 *
 * Private names use the `hs__` prefix; nothing here is exported from the
 * shared library (only HS_API symbols are visible).
 */
#ifndef HS_INTERNAL_H
#define HS_INTERNAL_H

#include "handshape.h"

#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ---- errors (error.c) ------------------------------------------------- */

/* Record a printf-style message as this thread's last error and return
 * status, so call sites read `return hs__error(HS_ERR_..., "...", ...);`. */
hs_status hs__error(hs_status status, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
/* Capacity of the thread-local last-error message, bytes (error.c). */
#define HS__ERROR_CAP 1024
/* Clear this thread's last error (called at the start of public calls that
 * succeed, so a stale message never looks current). */
void hs__clear_error(void);

/* ---- argument checks (error.c) ---------------------------------------- */

/* Each returns HS_OK or records an error naming `what` (the argument) in
 * function `fn`. */
hs_status hs__check_ptr(const void *p, const char *fn, const char *what);
hs_status hs__check_count(size_t have, size_t need, const char *fn, const char *what);
hs_status hs__check_finite(const double *v, size_t n, const char *fn, const char *what);

#define HS_TRY(expr)                                                                               \
    do {                                                                                           \
        hs_status hs__st = (expr);                                                                 \
        if (hs__st != HS_OK) return hs__st;                                                        \
    } while (0)

/* ---- files (atomic_file.c) -------------------------------------------- */

/* Write size bytes to path atomically (unique temporary file in the same
 * folder, fsync, rename); HS_ERR_IO names fn, the path and the system's
 * reason. An existing file at path is replaced whole or left untouched. */
hs_status hs__write_file_atomic(const char *fn, const char *path, const void *data, size_t size);
/* The same for a file written as a stream: hs__atomic_open creates the
 * unique temporary file (af->fp to write to); hs__atomic_commit (always call
 * it once after a successful open) flushes, syncs and renames it over path,
 * or, if `failed` or a write failed, removes it and reports HS_ERR_IO. */
typedef struct hs__atomic_file { FILE *fp; char *tmp; } hs__atomic_file;
hs_status hs__atomic_open(const char *fn, const char *path, hs__atomic_file *af);
hs_status hs__atomic_commit(const char *fn, const char *path, hs__atomic_file *af, int failed);
/* Temporary names PATH.tmp-PID-N tried, N < HS__ATOMIC_ATTEMPTS. */
#define HS__ATOMIC_ATTEMPTS 100

/* ---- time (clock.c) --------------------------------------------------- */

/* Seconds on a monotonic clock (for elapsed times in progress reports). */
double hs__now(void);

/* ---- allocation (alloc.c) --------------------------------------------- */

/* malloc/calloc of n elements of size sz with overflow checking; NULL (and
 * an HS_ERR_NO_MEMORY message naming `what`) on failure. Free with free(). */
void *hs__alloc(size_t n, size_t sz, const char *what);
void *hs__calloc(size_t n, size_t sz, const char *what);
/* true if a*b would overflow size_t. */
bool hs__mul_overflows(size_t a, size_t b);

/* ---- small 3-vector / 3x3 helpers (inline) ---------------------------- */

static inline void hs__v3_sub(const double *a, const double *b, double *o) {
    o[0] = a[0] - b[0]; o[1] = a[1] - b[1]; o[2] = a[2] - b[2];
}
static inline void hs__v3_add(const double *a, const double *b, double *o) {
    o[0] = a[0] + b[0]; o[1] = a[1] + b[1]; o[2] = a[2] + b[2];
}
static inline double hs__v3_dot(const double *a, const double *b) {
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
static inline void hs__v3_cross(const double *a, const double *b, double *o) {
    double x = a[1] * b[2] - a[2] * b[1], y = a[2] * b[0] - a[0] * b[2], z = a[0] * b[1] - a[1] * b[0];
    o[0] = x; o[1] = y; o[2] = z;
}
static inline double hs__v3_norm(const double *a) { return sqrt(hs__v3_dot(a, a)); }
/* o = M a, M row-major 3x3 */
static inline void hs__m3_mul_v(const double *M, const double *a, double *o) {
    double x = M[0] * a[0] + M[1] * a[1] + M[2] * a[2];
    double y = M[3] * a[0] + M[4] * a[1] + M[5] * a[2];
    double z = M[6] * a[0] + M[7] * a[1] + M[8] * a[2];
    o[0] = x; o[1] = y; o[2] = z;
}
/* O = A B, row-major 3x3 (O may alias neither) */
static inline void hs__m3_mul(const double *A, const double *B, double *O) {
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            O[3 * i + j] = A[3 * i] * B[j] + A[3 * i + 1] * B[3 + j] + A[3 * i + 2] * B[6 + j];
}

/* ---- limit surface adapter (limit_surface.cpp, over OpenSubdiv Bfr) --- */

/* The Loop limit surface of one triangle-mesh topology. Stencils are weights
 * on base control points, so the same handle serves every pose. The full
 * surface interface the learner uses (stencil batches, cached stencil
 * application, walking, closest points) is in surface.h / closest.h. */
typedef struct hs__limit hs__limit;
struct hs__topology;

/* Largest number of control points one face's stencil may use. */
#define HS__LIMIT_MAX_CV 512

/* Build from a topology that hs__topology_create validated. */
hs_status hs__limit_create(const struct hs__topology *topo, hs__limit **out);
void hs__limit_destroy(hs__limit *lim);
int hs__limit_max_stencil(const hs__limit *lim);
int hs__limit_num_faces(const hs__limit *lim);
/* true if Bfr represents the face by one regular (box-spline) patch. */
bool hs__limit_face_regular(const hs__limit *lim, int face);
/* The control points (base vertex indices) of a face's stencils. */
const int32_t *hs__limit_face_points(const hs__limit *lim, int face, int *count);
/* Stencil at (face, a, b) (already validated by the caller). idx/w/wa/wb
 * hold hs__limit_max_stencil entries; wa/wb may be NULL. Returns the count.
 * Thread-safe. */
int hs__limit_stencil(const hs__limit *lim, int face, double a, double b, int32_t *idx, double *w,
                      double *wa, double *wb);
/* The same with second derivatives (all arrays non-NULL). The first
 * derivatives are exact as above; the second ones are Bfr's, approximate in
 * the Gregory corner regions (used only to speed up projections). */
int hs__limit_stencil2(const hs__limit *lim, int face, double a, double b, int32_t *idx, double *w,
                       double *wa, double *wb, double *waa, double *wab, double *wbb);

#ifdef __cplusplus
}
#endif
#endif /* HS_INTERNAL_H */
