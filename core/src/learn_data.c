/*
 * learn_data.c — the frames a learning or fitting run works on: every
 * frame's preprocessed points, its subject, and its rough initial pose (the
 * sidecar's pose, or inverse kinematics from its keypoints on the template).
 */
#include "learn_data.h"

#include "ik.h"
#include "scan.h"

#include <stdlib.h>
#include <string.h>

void hs__frames_free(hs__frames *d) {
    free(d->frame_subject); free(d->x); free(d->frame); free(d->theta0); free(d->frame_first); free(d->mirrored);
    free(d->kp); free(d->kp_present); free(d->one_view);
    memset(d, 0, sizeof *d);
}

/* Append one loaded scan as frame d->F (arrays sized by the caller). */
static hs_status add_scan(hs__frames *d, const hs_model *tmpl, const hs_scan *scan, int subject,
                          const char *path) {
    const int nd = tmpl->ndof, f = d->F;
    size_t n = hs_scan_num_points(scan);
    double *pts = hs__alloc(3 * n, sizeof(double), "scan points");
    if (!pts) return HS_ERR_NO_MEMORY;
    hs_status st = hs_scan_get_points(scan, pts, 3 * n, NULL, 0);
    if (st != HS_OK) { free(pts); return st; }
    double *nx = realloc(d->x, sizeof(double) * 3 * (d->N + n));
    int32_t *nfr = realloc(d->frame, sizeof(int32_t) * (d->N + n));
    if (nx) d->x = nx;
    if (nfr) d->frame = nfr;
    if (!nx || !nfr) { free(pts); return hs__error(HS_ERR_NO_MEMORY, "growing the point arrays failed"); }
    memcpy(d->x + 3 * d->N, pts, sizeof(double) * 3 * n);
    for (size_t i = 0; i < n; i++) d->frame[d->N + i] = f;
    free(pts);
    d->frame_first[f] = d->N;
    d->N += n;
    d->frame_subject[f] = subject;
    hs_scan_info info;
    HS_TRY(hs_scan_get_info(scan, &info));
    d->mirrored[f] = (int8_t)(info.is_left != 0);
    d->one_view[f] = (int8_t)(info.from_points == 0);
    /* the keypoints are kept: a fit also weighs them (weakly) against the
     * surface, which is all that places a finger neither view sees */
    double kp[3 * HS_NUM_JOINTS];
    int32_t present[HS_NUM_JOINTS];
    if (info.has_keypoints) {
        HS_TRY(hs_scan_get_keypoints(scan, kp, 3 * HS_NUM_JOINTS, present, HS_NUM_JOINTS));
        memcpy(d->kp + (size_t)f * 3 * HS_NUM_JOINTS, kp, sizeof kp);
        for (int j = 0; j < HS_NUM_JOINTS; j++) d->kp_present[(size_t)f * HS_NUM_JOINTS + j] = present[j] != 0;
    }
    /* the rough initialization: the sidecar's pose if it gives one, else IK
     * from its keypoints on the given skeleton */
    double *th = d->theta0 + (size_t)f * nd;
    if (info.has_pose && info.num_pose_values == (size_t)nd) {
        HS_TRY(hs_scan_get_init_pose(scan, th, (size_t)nd));
    } else if (info.has_keypoints) {
        hs__ik_result r;
        HS_TRY(hs__ik_solve(tmpl, tmpl->basis_l, kp, present, hs__ik_default_sigma(tmpl), th, &r));
    } else {
        return hs__error(HS_ERR_FORMAT, "%s: the frame has no 'init' (keypoints or pose) to start from", path);
    }
    d->F++;
    return HS_OK;
}

hs_status hs__frames_alloc(hs__frames *d, int max_frames, int ndof) {
    memset(d, 0, sizeof *d);
    d->frame_subject = hs__calloc((size_t)max_frames, sizeof(int32_t), "frame subjects");
    d->theta0 = hs__calloc((size_t)max_frames * ndof, sizeof(double), "initial poses");
    d->frame_first = hs__calloc((size_t)max_frames + 1, sizeof(size_t), "frame offsets");
    d->mirrored = hs__calloc((size_t)max_frames, 1, "frame sides");
    d->kp = hs__calloc((size_t)max_frames * 3 * HS_NUM_JOINTS, sizeof(double), "frame keypoints");
    d->kp_present = hs__calloc((size_t)max_frames * HS_NUM_JOINTS, 1, "frame keypoints");
    d->one_view = hs__calloc((size_t)max_frames, 1, "frame views");
    d->capacity = max_frames;
    if (!d->frame_subject || !d->theta0 || !d->frame_first || !d->mirrored || !d->kp || !d->kp_present || !d->one_view) {
        hs__frames_free(d);
        return HS_ERR_NO_MEMORY;
    }
    return HS_OK;
}

hs_status hs__frames_add_file(hs__frames *d, const hs_model *tmpl, const char *json_path, int subject,
                              int max_points) {
    if (d->F >= d->capacity) return hs__error(HS_ERR_INTERNAL, "hs__frames_add_file: more frames than allocated");
    hs_scan_options o;
    memset(&o, 0, sizeof o);
    o.size = sizeof o;
    o.max_points = max_points;
    hs_scan *scan = NULL;
    HS_TRY(hs_scan_load(json_path, &o, &scan));
    hs_status st = add_scan(d, tmpl, scan, subject, json_path);
    hs_scan_destroy(scan);
    if (st == HS_OK) d->frame_first[d->F] = d->N;
    return st;
}

hs_status hs__frames_load_dataset(const hs_dataset *ds, const hs_model *tmpl, int max_points,
                                  hs_progress_fn progress, void *user, double t0, hs__frames *d) {
    int S = hs_dataset_num_subjects(ds), total = 0;
    for (int s = 0; s < S; s++) total += hs_dataset_num_frames(ds, s);
    if (S < 1 || total < 1) return hs__error(HS_ERR_INVALID_ARGUMENT, "the dataset has no frames");
    HS_TRY(hs__frames_alloc(d, total, tmpl->ndof));
    d->S = S;
    int done = 0;
    for (int s = 0; s < S; s++)
        for (int f = 0; f < hs_dataset_num_frames(ds, s); f++) {
            const char *path = hs_dataset_frame_path(ds, s, f);
            hs_progress p = {"loading scans", 0, 1, done, total, 0, hs__now() - t0, path};
            if (progress && progress(user, &p)) {
                hs__frames_free(d);
                return hs__error(HS_ERR_CANCELLED, "cancelled while loading %s", path);
            }
            hs_status st = hs__frames_add_file(d, tmpl, path, s, max_points);
            if (st != HS_OK) { hs__frames_free(d); return st; }
            done++;
        }
    return HS_OK;
}
