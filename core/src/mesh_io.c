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

hs_status hs__write_obj(const char *path, int nv, const double *v, int nf, const int32_t *faces) {
    HS_TRY(check_mesh("hs__write_obj", path, nv, v, nf, faces));
    hs__atomic_file af;
    HS_TRY(hs__atomic_open("hs__write_obj", path, &af));
    FILE *fp = af.fp;
    fprintf(fp, "# handshape mesh: %d vertices, %d triangles\n", nv, nf);
    for (int i = 0; i < nv; i++) fprintf(fp, "v %.9g %.9g %.9g\n", v[3 * i], v[3 * i + 1], v[3 * i + 2]);
    for (int f = 0; f < nf; f++)
        fprintf(fp, "f %d %d %d\n", (int)faces[3 * f] + 1, (int)faces[3 * f + 1] + 1, (int)faces[3 * f + 2] + 1);
    return hs__atomic_commit("hs__write_obj", path, &af, 0);
}

static int to_byte(double c) {
    if (!(c > 0)) return 0;
    if (c >= 1) return 255;
    return (int)(c * 255.0 + 0.5);
}

hs_status hs__write_ply(const char *path, int nv, const double *v, const double *colors_or_null,
                        int nf, const int32_t *faces) {
    HS_TRY(check_mesh("hs__write_ply", path, nv, v, nf, faces));
    hs__atomic_file af;
    HS_TRY(hs__atomic_open("hs__write_ply", path, &af));
    FILE *fp = af.fp;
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
    return hs__atomic_commit("hs__write_ply", path, &af, 0);
}
