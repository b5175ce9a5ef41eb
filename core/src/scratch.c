/*
 * scratch.c — one reusable buffer per thread for the largest transient
 * allocation of a scan load (the decoded depth image, 600 KB for 640x480).
 * Loading a dataset allocates and frees it once per frame; glibc returns
 * such blocks to the kernel (unmap or heap trim) and every page faults in
 * again on the next frame — about 10 % of a frame's load time. Keeping the
 * block for the thread's next frame avoids that. The buffer is ordinary
 * malloc memory (free() on it is always safe); a thread's cached buffer is
 * freed when the thread exits.
 */
#include "scratch.h"

#include <pthread.h>
#include <stdlib.h>

typedef struct { void *p; size_t cap; } slot;

static pthread_key_t key;
static pthread_once_t once = PTHREAD_ONCE_INIT;
static int key_ok;

static void release(void *v) {
    slot *s = v;
    if (s) free(s->p);
    free(s);
}

static void make_key(void) { key_ok = pthread_key_create(&key, release) == 0; }

static slot *my_slot(void) {
    pthread_once(&once, make_key);
    if (!key_ok) return NULL;
    slot *s = pthread_getspecific(key);
    if (!s) {
        s = calloc(1, sizeof *s);
        if (s && pthread_setspecific(key, s) != 0) { free(s); s = NULL; }
    }
    return s;
}

void *hs__scratch_take(size_t n) {
    slot *s = my_slot();
    /* the cached block if it fits without wasting more than half of it */
    if (s && s->p && s->cap >= n && s->cap / 2 <= n) {
        void *p = s->p;
        s->p = NULL;
        s->cap = 0;
        return p;
    }
    return malloc(n ? n : 1);
}

void hs__scratch_give(void *p, size_t n) {
    if (!p) return;
    slot *s = my_slot();
    if (!s) { free(p); return; }
    free(s->p); /* keep the newest */
    s->p = p;
    s->cap = n;
}
