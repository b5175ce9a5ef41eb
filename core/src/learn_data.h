/*
 * learn_data.h — frames loaded for learning or fitting: points of all frames
 * in one array, each frame's subject and rough initial pose.
 */
#ifndef HS_LEARN_DATA_H
#define HS_LEARN_DATA_H

#include "model.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hs__frames {
    int S, F;               /* subjects, frames */
    int capacity;           /* frames allocated */
    int32_t *frame_subject; /* F */
    size_t *frame_first;    /* F + 1: frame f's points are [frame_first[f], frame_first[f+1]) */
    size_t N;               /* points */
    double *x;              /* 3N, camera frame (left hands mirrored) */
    int32_t *frame;         /* N */
    double *theta0;         /* F * ndof: rough initial poses */
    int8_t *mirrored;       /* F: 1 for a left-hand frame (mirrored into the right-hand model) */
    double *kp;             /* F * 75: the sidecar's rough keypoints (camera frame, mirrored like x) */
    int8_t *kp_present;     /* F * 25: which of them the sidecar gives (all 0: none) */
    int8_t *one_view;       /* F: 1 for a depth-image frame, seen from one viewpoint at the camera
                               frame's origin; 0 for a PLY cloud, which may hold several views */
} hs__frames;

hs_status hs__frames_alloc(hs__frames *d, int max_frames, int ndof);
/* Load one frame (its sidecar path) for subject `subject`, initial pose by
 * IK on the template tmpl's skeleton. */
hs_status hs__frames_add_file(hs__frames *d, const hs_model *tmpl, const char *json_path, int subject,
                              int max_points);
/* Load every frame of a dataset (subjects in dataset order). */
hs_status hs__frames_load_dataset(const hs_dataset *ds, const hs_model *tmpl, int max_points,
                                  hs_progress_fn progress, void *user, double t0, hs__frames *d);
void hs__frames_free(hs__frames *d);

#ifdef __cplusplus
}
#endif
#endif
