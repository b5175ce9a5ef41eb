/*
 * alloc.c — allocation with overflow-checked sizes; a failure records a
 * message naming what was being allocated.
 */
#include "internal.h"

#include <stdlib.h>

bool hs__mul_overflows(size_t a, size_t b) { return b != 0 && a > SIZE_MAX / b; }

void *hs__alloc(size_t n, size_t sz, const char *what) {
    if (hs__mul_overflows(n, sz)) {
        hs__error(HS_ERR_NO_MEMORY, "allocating %s: %zu x %zu bytes overflows", what, n, sz);
        return NULL;
    }
    size_t bytes = n * sz;
    void *p = malloc(bytes ? bytes : 1);
    if (!p) hs__error(HS_ERR_NO_MEMORY, "allocating %s: %zu bytes failed", what, n * sz);
    return p;
}

void *hs__calloc(size_t n, size_t sz, const char *what) {
    if (hs__mul_overflows(n, sz)) {
        hs__error(HS_ERR_NO_MEMORY, "allocating %s: %zu x %zu bytes overflows", what, n, sz);
        return NULL;
    }
    void *p = calloc(n ? n : 1, sz ? sz : 1);
    if (!p) hs__error(HS_ERR_NO_MEMORY, "allocating %s: %zu bytes failed", what, n * sz);
    return p;
}
