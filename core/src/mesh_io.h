/*
 * mesh_io.h — ASCII OBJ and PLY writers for triangle meshes. Files are written
 * atomically: to a temporary file in the same folder, then renamed over the
 * target. Numbers are formatted with "%.9g" (the library never changes the
 * locale). Errors (HS_ERR_IO) name the path.
 */
#ifndef HS_MESH_IO_H
#define HS_MESH_IO_H

#include "internal.h"

#ifdef __cplusplus
extern "C" {
#endif

hs_status hs__write_obj(const char *path, int nv, const double *v, int nf, const int32_t *faces);
/* colors_or_null: 3*nv values in [0, 1] (clamped), written as uchar red/green/blue. */
hs_status hs__write_ply(const char *path, int nv, const double *v, const double *colors_or_null,
                        int nf, const int32_t *faces);

#ifdef __cplusplus
}
#endif
#endif
