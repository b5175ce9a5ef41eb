/* scratch.h — per-thread reusable blocks for large transient arrays (scratch.c). */
#ifndef HS_SCRATCH_H
#define HS_SCRATCH_H

#include <stddef.h>

/* n bytes (malloc memory: free() is always allowed), one of the thread's
 * cached blocks when one fits. Not zeroed. NULL if out of memory. */
void *hs__scratch_take(size_t n);
/* Hand back a block of n bytes (from hs__scratch_take or malloc) for the
 * thread's next hs__scratch_take; it is freed at thread exit. */
void hs__scratch_give(void *p, size_t n);

/* n x sz bytes from the thread's blocks (zeroed if zero), overflow-checked;
 * NULL with the error recorded (naming what) if out of memory. Only
 * hs__scratch_free may release it (NULL is a no-op). */
void *hs__scratch_alloc(size_t n, size_t sz, int zero, const char *what);
void hs__scratch_free(void *p);

#endif
