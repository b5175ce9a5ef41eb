/*
 * atomic_file.c — writing a whole file atomically: the bytes go to a
 * temporary file with a unique name (O_EXCL) in the target's folder, which is
 * flushed to disk and renamed over the target. A failure at any step removes
 * the temporary file and leaves an existing target untouched.
 */
#define _POSIX_C_SOURCE 200809L
#include "internal.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static int write_all(int fd, const unsigned char *p, size_t n) {
    while (n > 0) {
        ssize_t w = write(fd, p, n);
        if (w < 0) {
            if (errno == EINTR) continue;
            return -1;
        }
        p += w;
        n -= (size_t)w;
    }
    return 0;
}

hs_status hs__write_file_atomic(const char *fn, const char *path, const void *data, size_t size) {
    size_t plen = strlen(path);
    char *tmp = hs__alloc(plen + 40, 1, "temporary file name");
    if (!tmp) return HS_ERR_NO_MEMORY;
    int fd = -1, err = 0;
    for (int attempt = 0; attempt < HS__ATOMIC_ATTEMPTS && fd < 0; attempt++) {
        snprintf(tmp, plen + 40, "%s.tmp-%ld-%d", path, (long)getpid(), attempt);
        fd = open(tmp, O_WRONLY | O_CREAT | O_EXCL, 0666);
        err = errno;
        if (fd < 0 && err != EEXIST && err != EISDIR) break;
    }
    hs_status st = HS_OK;
    if (fd < 0) {
        st = hs__error(HS_ERR_IO, "%s: cannot write '%s' (temporary file '%s'): %s", fn, path, tmp, strerror(err));
    } else {
        int bad = write_all(fd, data, size) != 0;
        if (bad) err = errno;
        /* fsync may be unsupported (EINVAL) or refused on read-only file
         * systems (EROFS) without the data being at risk */
        if (!bad && fsync(fd) != 0 && errno != EINVAL && errno != EROFS) { bad = 1; err = errno; }
        if (close(fd) != 0 && !bad) { bad = 1; err = errno; }
        if (bad) st = hs__error(HS_ERR_IO, "%s: writing '%s' failed: %s", fn, tmp, strerror(err));
        else if (rename(tmp, path) != 0) {
            err = errno;
            st = hs__error(HS_ERR_IO, "%s: cannot move the temporary file '%s' over '%s': %s", fn, tmp, path,
                           strerror(err));
        }
        if (st != HS_OK) remove(tmp);
    }
    free(tmp);
    return st;
}
