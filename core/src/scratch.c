/*
 * scratch.c — a few reusable blocks per thread for the large transient
 * allocations of a scan load (the decoded depth image, 600 KB for 640x480,
 * and preprocessing's per-frame arrays). Loading a dataset allocates and
 * frees them once per frame; glibc returns such blocks to the kernel (unmap
 * or heap trim) and every page faults in again on the next frame: ~300 page
 * faults and ~5 % of a frame's load time. Keeping the blocks for the
 * thread's next frame avoids that. Blocks are ordinary malloc memory (free()
 * on one is always safe); a thread's cached blocks are freed when the thread
 * exits.
 */
#include "scratch.h"
#include "internal.h"

#include <pthread.h>
#include <stdlib.h>
#include <string.h>

#define SLOTS 16

typedef struct { void *p[SLOTS]; size_t cap[SLOTS]; } pool;

static pthread_key_t key;
static pthread_once_t once = PTHREAD_ONCE_INIT;
static int key_ok;

static void release(void *v) {
    pool *s = v;
    if (!s) return;
    for (int i = 0; i < SLOTS; i++) free(s->p[i]);
    free(s);
}

static void make_key(void) { key_ok = pthread_key_create(&key, release) == 0; }

static pool *my_pool(void) {
    pthread_once(&once, make_key);
    if (!key_ok) return NULL;
    pool *s = pthread_getspecific(key);
    if (!s) {
        s = calloc(1, sizeof *s);
        if (s && pthread_setspecific(key, s) != 0) { free(s); s = NULL; }
    }
    return s;
}

void *hs__scratch_take(size_t n) {
    pool *s = my_pool();
    /* the smallest cached block that fits without wasting more than half */
    int best = -1;
    if (s)
        for (int i = 0; i < SLOTS; i++)
            if (s->p[i] && s->cap[i] >= n && s->cap[i] / 2 <= n && (best < 0 || s->cap[i] < s->cap[best]))
                best = i;
    if (best >= 0) {
        void *p = s->p[best];
        s->p[best] = NULL;
        s->cap[best] = 0;
        return p;
    }
    return malloc(n ? n : 1);
}

void hs__scratch_give(void *p, size_t n) {
    if (!p) return;
    pool *s = my_pool();
    if (!s) { free(p); return; }
    /* an empty slot, else the smallest block makes room for a larger one */
    int at = -1;
    for (int i = 0; i < SLOTS; i++)
        if (!s->p[i]) { at = i; break; }
    if (at < 0) {
        at = 0;
        for (int i = 1; i < SLOTS; i++)
            if (s->cap[i] < s->cap[at]) at = i;
        if (s->cap[at] >= n) { free(p); return; }
        free(s->p[at]);
    }
    s->p[at] = p;
    s->cap[at] = n;
}

/* hs__scratch_alloc blocks carry their size in front (so hs__scratch_free
 * needs no size); 16 bytes keep the array aligned like malloc's. */
#define HEAD 16

void *hs__scratch_alloc(size_t n, size_t sz, int zero, const char *what) {
    if (hs__mul_overflows(n, sz) || n * sz > SIZE_MAX - HEAD) {
        hs__error(HS_ERR_NO_MEMORY, "allocating %s: %zu x %zu bytes overflows", what, n, sz);
        return NULL;
    }
    size_t bytes = n * sz + HEAD;
    unsigned char *b = hs__scratch_take(bytes);
    if (!b) {
        hs__error(HS_ERR_NO_MEMORY, "allocating %s: %zu bytes failed", what, n * sz);
        return NULL;
    }
    memcpy(b, &bytes, sizeof bytes);
    if (zero) memset(b + HEAD, 0, n * sz);
    return b + HEAD;
}

void hs__scratch_free(void *p) {
    if (!p) return;
    unsigned char *b = (unsigned char *)p - HEAD;
    size_t bytes;
    memcpy(&bytes, b, sizeof bytes);
    hs__scratch_give(b, bytes);
}
