/*
 * mesh_io.c — atomic ASCII OBJ / PLY writers (see mesh_io.h).
 */
#include "mesh_io.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static hs_status check_mesh(const char *fn, const char *path, int nv, const double *v, int nf,
                            const int32_t *faces) {
    if (!path || !path[0]) return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: path is NULL or empty", fn);
    if (nv < 0 || nf < 0 || (nv > 0 && !v) || (nf > 0 && !faces))
        return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: bad mesh arguments for '%s'", fn, path);
    for (long i = 0; i < 3L * nf; i++)
        if (faces[i] < 0 || faces[i] >= nv)
            return hs__error(HS_ERR_OUT_OF_RANGE, "%s: face %ld has vertex %d outside [0, %d) ('%s')",
                             fn, i / 3, (int)faces[i], nv, path);
    return HS_OK;
}

/* Opens "<path>.tmp" for writing; *tmp receives the allocated name. */
static FILE *open_tmp(const char *fn, const char *path, char **tmp, hs_status *st) {
    size_t n = strlen(path);
    *tmp = hs__alloc(n + 5, 1, "mesh writer temp name");
    if (!*tmp) { *st = HS_ERR_NO_MEMORY; return NULL; }
    memcpy(*tmp, path, n);
    memcpy(*tmp + n, ".tmp", 5);
    FILE *fp = fopen(*tmp, "wb");
    if (!fp) {
        *st = hs__error(HS_ERR_IO, "%s: cannot write '%s' (temporary '%s'): %s", fn, path, *tmp,
                        strerror(errno));
        free(*tmp);
        *tmp = NULL;
        return NULL;
    }
    *st = HS_OK;
    return fp;
}

static hs_status finish(const char *fn, const char *path, char *tmp, FILE *fp) {
    int bad = ferror(fp);
    int err = errno;
    if (fclose(fp) != 0 && !bad) { bad = 1; err = errno; }
    if (bad) {
        remove(tmp);
        free(tmp);
        return hs__error(HS_ERR_IO, "%s: writing '%s' failed: %s", fn, path, strerror(err));
    }
    if (rename(tmp, path) != 0) {
        err = errno;
        remove(tmp);
        free(tmp);
        return hs__error(HS_ERR_IO, "%s: cannot move the temporary file over '%s': %s", fn, path,
                         strerror(err));
    }
    free(tmp);
    return HS_OK;
}

hs_status hs__write_obj(const char *path, int nv, const double *v, int nf, const int32_t *faces) {
    HS_TRY(check_mesh("hs__write_obj", path, nv, v, nf, faces));
    char *tmp;
    hs_status st;
    FILE *fp = open_tmp("hs__write_obj", path, &tmp, &st);
    if (!fp) return st;
    fprintf(fp, "# handshape mesh: %d vertices, %d triangles\n", nv, nf);
    for (int i = 0; i < nv; i++) fprintf(fp, "v %.9g %.9g %.9g\n", v[3 * i], v[3 * i + 1], v[3 * i + 2]);
    for (int f = 0; f < nf; f++)
        fprintf(fp, "f %d %d %d\n", (int)faces[3 * f] + 1, (int)faces[3 * f + 1] + 1, (int)faces[3 * f + 2] + 1);
    return finish("hs__write_obj", path, tmp, fp);
}

static int to_byte(double c) {
    if (!(c > 0)) return 0;
    if (c >= 1) return 255;
    return (int)(c * 255.0 + 0.5);
}

hs_status hs__write_ply(const char *path, int nv, const double *v, const double *colors_or_null,
                        int nf, const int32_t *faces) {
    HS_TRY(check_mesh("hs__write_ply", path, nv, v, nf, faces));
    char *tmp;
    hs_status st;
    FILE *fp = open_tmp("hs__write_ply", path, &tmp, &st);
    if (!fp) return st;
    fprintf(fp, "ply\nformat ascii 1.0\ncomment handshape mesh\nelement vertex %d\n"
                "property double x\nproperty double y\nproperty double z\n", nv);
    if (colors_or_null) fprintf(fp, "property uchar red\nproperty uchar green\nproperty uchar blue\n");
    fprintf(fp, "element face %d\nproperty list uchar int vertex_indices\nend_header\n", nf);
    for (int i = 0; i < nv; i++) {
        fprintf(fp, "%.9g %.9g %.9g", v[3 * i], v[3 * i + 1], v[3 * i + 2]);
        if (colors_or_null)
            fprintf(fp, " %d %d %d", to_byte(colors_or_null[3 * i]), to_byte(colors_or_null[3 * i + 1]),
                    to_byte(colors_or_null[3 * i + 2]));
        fputc('\n', fp);
    }
    for (int f = 0; f < nf; f++)
        fprintf(fp, "3 %d %d %d\n", (int)faces[3 * f], (int)faces[3 * f + 1], (int)faces[3 * f + 2]);
    return finish("hs__write_ply", path, tmp, fp);
}
