/* scratch.h — a per-thread reusable buffer for large transient arrays (scratch.c). */
#ifndef HS_SCRATCH_H
#define HS_SCRATCH_H

#include <stddef.h>

/* n bytes (malloc memory: free() is always allowed), the thread's cached
 * block when it fits. NULL if out of memory. */
void *hs__scratch_take(size_t n);
/* Hand back a block of n bytes (from hs__scratch_take or malloc) for the
 * thread's next hs__scratch_take; it is freed at thread exit. */
void hs__scratch_give(void *p, size_t n);

#endif
