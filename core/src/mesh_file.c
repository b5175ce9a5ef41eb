/*
 * mesh_file.c — the public mesh writer: validates, then dispatches on the
 * file extension to the OBJ / PLY writers of mesh_io.c.
 */
#include "internal.h"
#include "mesh_io.h"

#include <ctype.h>
#include <string.h>

static bool ends_with_ci(const char *s, const char *suffix) {
    size_t n = strlen(s), m = strlen(suffix);
    if (n < m) return false;
    for (size_t i = 0; i < m; i++)
        if (tolower((unsigned char)s[n - m + i]) != suffix[i]) return false;
    return true;
}

hs_status hs_mesh_write(const char *path, const double *vertices, size_t vertices_count,
                        const int32_t *faces, size_t faces_count) {
    const char *fn = "hs_mesh_write";
    HS_TRY(hs__check_ptr(path, fn, "path"));
    HS_TRY(hs__check_ptr(vertices, fn, "vertices"));
    HS_TRY(hs__check_ptr(faces, fn, "faces"));
    if (vertices_count % 3 || faces_count % 3 || vertices_count == 0 || faces_count == 0)
        return hs__error(HS_ERR_INVALID_ARGUMENT,
                         "%s: vertices_count (%zu) and faces_count (%zu) must be positive multiples of 3",
                         fn, vertices_count, faces_count);
    if (vertices_count / 3 > INT32_MAX || faces_count / 3 > INT32_MAX)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: mesh too large", fn);
    int nv = (int)(vertices_count / 3), nf = (int)(faces_count / 3);
    for (size_t i = 0; i < faces_count; i++)
        if (faces[i] < 0 || faces[i] >= nv)
            return hs__error(HS_ERR_OUT_OF_RANGE, "%s: faces[%zu] = %d is not a vertex index (0..%d)", fn, i,
                             (int)faces[i], nv - 1);
    HS_TRY(hs__check_finite(vertices, vertices_count, fn, "vertices"));
    hs_status st;
    if (ends_with_ci(path, ".obj")) st = hs__write_obj(path, nv, vertices, nf, faces);
    else if (ends_with_ci(path, ".ply")) st = hs__write_ply(path, nv, vertices, NULL, nf, faces);
    else
        return hs__error(HS_ERR_UNSUPPORTED, "%s: '%s': unknown mesh extension (use .obj or .ply)", fn, path);
    if (st == HS_OK) hs__clear_error();
    return st;
}
