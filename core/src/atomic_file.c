/*
 * atomic_file.c — writing a file atomically, whole or as a stream: the bytes go to a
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

hs_status hs__atomic_open(const char *fn, const char *path, hs__atomic_file *af) {
    af->fp = NULL;
    size_t plen = strlen(path);
    af->tmp = hs__alloc(plen + 40, 1, "temporary file name");
    if (!af->tmp) return HS_ERR_NO_MEMORY;
    int fd = -1, err = 0;
    for (int attempt = 0; attempt < HS__ATOMIC_ATTEMPTS && fd < 0; attempt++) {
        snprintf(af->tmp, plen + 40, "%s.tmp-%ld-%d", path, (long)getpid(), attempt);
        fd = open(af->tmp, O_WRONLY | O_CREAT | O_EXCL, 0666);
        err = errno;
        if (fd < 0 && err != EEXIST && err != EISDIR) break;
    }
    if (fd >= 0) {
        af->fp = fdopen(fd, "wb");
        if (!af->fp) { err = errno; close(fd); remove(af->tmp); }
    }
    if (!af->fp) {
        hs_status st = hs__error(HS_ERR_IO, "%s: cannot write '%s' (temporary file '%s'): %s", fn, path, af->tmp,
                                 strerror(err));
        free(af->tmp);
        af->tmp = NULL;
        return st;
    }
    return HS_OK;
}

hs_status hs__atomic_commit(const char *fn, const char *path, hs__atomic_file *af, int failed) {
    int bad = failed || ferror(af->fp), err = bad ? errno : 0;
    if (!bad && fflush(af->fp) != 0) { bad = 1; err = errno; }
    /* fsync may be unsupported (EINVAL) or refused on read-only file
     * systems (EROFS) without the data being at risk */
    if (!bad && fsync(fileno(af->fp)) != 0 && errno != EINVAL && errno != EROFS) { bad = 1; err = errno; }
    if (fclose(af->fp) != 0 && !bad) { bad = 1; err = errno; }
    hs_status st = HS_OK;
    if (bad) st = hs__error(HS_ERR_IO, "%s: writing '%s' failed: %s", fn, af->tmp, err ? strerror(err) : "error");
    else if (rename(af->tmp, path) != 0) {
        err = errno;
        st = hs__error(HS_ERR_IO, "%s: cannot move the temporary file '%s' over '%s': %s", fn, af->tmp, path,
                       strerror(err));
    }
    if (st != HS_OK) remove(af->tmp);
    free(af->tmp);
    af->tmp = NULL;
    af->fp = NULL;
    return st;
}

hs_status hs__write_file_atomic(const char *fn, const char *path, const void *data, size_t size) {
    hs__atomic_file af;
    HS_TRY(hs__atomic_open(fn, path, &af));
    int bad = size > 0 && fwrite(data, 1, size, af.fp) != size;
    return hs__atomic_commit(fn, path, &af, bad);
}
