/*
 * fit.c — personalizing a model to a new user from one or more frames: the
 * public hs_fit_* API over hs__fit_frames (learn.c), and the fit report.
 */
#include "evaluate.h"
#include "ik.h"
#include "learn.h"
#include "skeleton.h"

#include <jansson.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define HS__FIT_MAGIC 0x48534654u /* "HSFT" */

struct hs_fit {
    uint32_t magic;
    int K, ndof, nv, F;
    hs__fit_result res;
    int8_t *mirrored; /* F */
    char **paths;     /* F */
};

static hs_status check_fit(const hs_fit *f, const char *fn) {
    if (!f) return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: fit is NULL", fn);
    if (f->magic != HS__FIT_MAGIC) return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: not a live hs_fit", fn);
    return HS_OK;
}

static hs_status check_frame(const hs_fit *f, int frame, const char *fn) {
    if (frame < 0 || frame >= f->F)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: frame %d is outside [0, %d]", fn, frame, f->F - 1);
    return HS_OK;
}

void hs_fit_destroy(hs_fit *f) {
    if (!f || f->magic != HS__FIT_MAGIC) return;
    f->magic = 0;
    hs__fit_result_free(&f->res);
    if (f->paths)
        for (int i = 0; i < f->F; i++) free(f->paths[i]);
    free(f->paths);
    free(f->mirrored);
    free(f);
}

hs_status hs_fit_frames(const hs_model *model, const char *const *frames, size_t num_frames,
                        const hs_fit_options *opt, hs_progress_fn progress, void *user, hs_fit **out) {
    const char *fn = "hs_fit_frames";
    HS_TRY(hs__model_check(model, fn));
    HS_TRY(hs__check_ptr(frames, fn, "frames"));
    HS_TRY(hs__check_ptr(out, fn, "out"));
    if (num_frames < 1 || num_frames > 1000)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: num_frames = %zu is outside [1, 1000]", fn, num_frames);
    hs_fit_options o;
    memset(&o, 0, sizeof o);
    if (opt) {
        if (opt->size < sizeof(uint32_t) * 2)
            return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: options.size = %u is too small", fn, opt->size);
        memcpy(&o, opt, opt->size < sizeof o ? opt->size : sizeof o);
    }
    if (o.max_points == 0) o.max_points = 1000;
    if (o.iterations == 0) o.iterations = HS__FIT_ITERATIONS;
    if (o.threads == 0) o.threads = 1;
    if (o.max_points < 10 || o.max_points > 100000)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: max_points = %d is outside [10, 100000]", fn, o.max_points);
    if (o.iterations < 1 || o.iterations > 1000)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: iterations = %d is outside [1, 1000]", fn, o.iterations);
    if (o.threads < 1 || o.threads > 64)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: threads = %d is outside [1, 64]", fn, o.threads);
    for (size_t i = 0; i < num_frames; i++)
        if (!frames[i]) return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: frames[%zu] is NULL", fn, i);
    hs_fit *f = hs__calloc(1, sizeof *f, "fit");
    if (!f) return HS_ERR_NO_MEMORY;
    f->magic = HS__FIT_MAGIC;
    f->K = model->K; f->ndof = model->ndof; f->nv = model->nv; f->F = (int)num_frames;
    f->paths = hs__calloc(num_frames, sizeof(char *), "frame paths");
    f->mirrored = hs__calloc(num_frames, 1, "frame sides");
    hs__frames d;
    hs_status st = f->paths && f->mirrored ? hs__frames_alloc(&d, (int)num_frames, model->ndof) : HS_ERR_NO_MEMORY;
    if (st != HS_OK) { hs_fit_destroy(f); return st; }
    d.S = 1;
    double t0 = hs__now();
    for (size_t i = 0; i < num_frames && st == HS_OK; i++) {
        hs_progress p = {"loading scans", 0, 1, (int)i, (int)num_frames, 0, hs__now() - t0, frames[i]};
        if (progress && progress(user, &p)) st = hs__error(HS_ERR_CANCELLED, "%s: cancelled while loading", fn);
        /* the rough pose comes from IK on the model's mean skeleton */
        if (st == HS_OK) st = hs__frames_add_file(&d, model, frames[i], 0, o.max_points);
        size_t len = strlen(frames[i]);
        if (st == HS_OK && !(f->paths[i] = hs__alloc(len + 1, 1, "frame path"))) st = HS_ERR_NO_MEMORY;
        if (st == HS_OK) memcpy(f->paths[i], frames[i], len + 1);
    }
    if (st == HS_OK) {
        memcpy(f->mirrored, d.mirrored, num_frames);
        hs__run run = {progress, user, t0, 0, 2, o.threads, 0, 0, 0};
        st = hs__fit_frames(model, &d, &run, o.iterations, HS__FIT_SHAPE_PRIOR, &f->res);
    }
    hs__frames_free(&d);
    if (st != HS_OK) { hs_fit_destroy(f); return st; }
    *out = f;
    hs__clear_error();
    return HS_OK;
}

int hs_fit_num_frames(const hs_fit *f) { return f && f->magic == HS__FIT_MAGIC ? f->F : 0; }

hs_status hs_fit_get_beta(const hs_fit *f, double *beta, size_t count) {
    const char *fn = "hs_fit_get_beta";
    HS_TRY(check_fit(f, fn));
    HS_TRY(hs__check_ptr(beta, fn, "beta"));
    HS_TRY(hs__check_count(count, (size_t)f->K, fn, "beta"));
    memcpy(beta, f->res.beta, sizeof(double) * (size_t)f->K);
    hs__clear_error();
    return HS_OK;
}

hs_status hs_fit_get_pose(const hs_fit *f, int frame, double *theta, size_t count) {
    const char *fn = "hs_fit_get_pose";
    HS_TRY(check_fit(f, fn));
    HS_TRY(check_frame(f, frame, fn));
    HS_TRY(hs__check_ptr(theta, fn, "theta"));
    HS_TRY(hs__check_count(count, (size_t)f->ndof, fn, "theta"));
    memcpy(theta, f->res.theta + (size_t)frame * f->ndof, sizeof(double) * (size_t)f->ndof);
    hs__clear_error();
    return HS_OK;
}

hs_status hs_fit_get_keypoint_error(const hs_fit *f, double *rms, int *num_keypoints, double *weight_factor) {
    HS_TRY(check_fit(f, "hs_fit_get_keypoint_error"));
    if (rms) *rms = f->res.kp_rms;
    if (num_keypoints) *num_keypoints = f->res.kp_count;
    if (weight_factor) *weight_factor = f->res.kp_factor;
    hs__clear_error();
    return HS_OK;
}

static int count_distrusted(const double *w, size_t n) {
    int c = 0;
    for (size_t q = 0; q < n; q++) c += hs__kp_distrusted(w[q]);
    return c;
}

hs_status hs_fit_get_keypoint_weights(const hs_fit *f, int frame, double *weights, size_t count, int *distrusted) {
    const char *fn = "hs_fit_get_keypoint_weights";
    HS_TRY(check_fit(f, fn));
    HS_TRY(check_frame(f, frame, fn));
    HS_TRY(hs__check_ptr(weights, fn, "weights"));
    HS_TRY(hs__check_count(count, HS_NUM_JOINTS, fn, "weights"));
    const double *w = f->res.kp_wt + (size_t)frame * HS_NUM_JOINTS;
    memcpy(weights, w, sizeof(double) * HS_NUM_JOINTS);
    if (distrusted) *distrusted = count_distrusted(w, HS_NUM_JOINTS);
    hs__clear_error();
    return HS_OK;
}

hs_status hs_fit_get_frame_error(const hs_fit *f, int frame, double *mean, double *median, double *p95,
                                 size_t *num_points) {
    const char *fn = "hs_fit_get_frame_error";
    HS_TRY(check_fit(f, fn));
    HS_TRY(check_frame(f, frame, fn));
    if (mean) *mean = f->res.frame_stats[3 * frame];
    if (median) *median = f->res.frame_stats[3 * frame + 1];
    if (p95) *p95 = f->res.frame_stats[3 * frame + 2];
    if (num_points) *num_points = f->res.frame_points[frame];
    hs__clear_error();
    return HS_OK;
}

hs_status hs_fit_get_frame_use(const hs_fit *f, int frame, size_t *num_used, size_t *beyond_wrist, size_t *far_side,
                               double *mean, double *median, double *p95) {
    const char *fn = "hs_fit_get_frame_use";
    HS_TRY(check_fit(f, fn));
    HS_TRY(check_frame(f, frame, fn));
    const size_t *c = f->res.frame_use + 3 * frame;
    const double *u = f->res.frame_used_stats + 3 * frame;
    if (num_used) *num_used = c[0];
    if (beyond_wrist) *beyond_wrist = c[1];
    if (far_side) *far_side = c[2];
    if (mean) *mean = u[0];
    if (median) *median = u[1];
    if (p95) *p95 = u[2];
    hs__clear_error();
    return HS_OK;
}

hs_status hs_fit_get_frame_restarted(const hs_fit *f, int frame, int *restarted) {
    const char *fn = "hs_fit_get_frame_restarted";
    HS_TRY(check_fit(f, fn));
    HS_TRY(check_frame(f, frame, fn));
    HS_TRY(hs__check_ptr(restarted, fn, "restarted"));
    *restarted = f->res.restarted ? f->res.restarted[frame] : 0;
    hs__clear_error();
    return HS_OK;
}

hs_status hs_fit_get_posed_mesh(const hs_fit *f, int frame, double *vertices, size_t count, int *mirrored) {
    const char *fn = "hs_fit_get_posed_mesh";
    HS_TRY(check_fit(f, fn));
    HS_TRY(check_frame(f, frame, fn));
    HS_TRY(hs__check_ptr(vertices, fn, "vertices"));
    HS_TRY(hs__check_count(count, 3 * (size_t)f->nv, fn, "vertices"));
    const double *P = f->res.P + (size_t)frame * 3 * f->nv;
    int m = f->mirrored[frame];
    for (int i = 0; i < f->nv; i++) { /* back to the camera's frame: a left hand is un-mirrored */
        vertices[3 * i] = m ? -P[3 * i] : P[3 * i];
        vertices[3 * i + 1] = P[3 * i + 1];
        vertices[3 * i + 2] = P[3 * i + 2];
    }
    if (mirrored) *mirrored = m;
    hs__clear_error();
    return HS_OK;
}

static json_t *jarray(const double *v, size_t n) {
    json_t *a = json_array();
    for (size_t i = 0; i < n; i++) json_array_append_new(a, json_real(v[i]));
    return a;
}

hs_status hs_fit_write_report(const hs_fit *f, const hs_model *model, const char *path) {
    const char *fn = "hs_fit_write_report";
    HS_TRY(check_fit(f, fn));
    HS_TRY(hs__model_check(model, fn));
    HS_TRY(hs__check_ptr(path, fn, "path"));
    if (model->K != f->K || model->ndof != f->ndof)
        return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: the model is not the one fitted (K %d vs %d)", fn, model->K, f->K);
    json_t *root = json_object();
    json_object_set_new(root, "format", json_string("handshape.fit/1"));
    json_object_set_new(root, "beta", jarray(f->res.beta, (size_t)f->K));
    json_t *names = json_array();
    for (int d = 0; d < f->ndof; d++) json_array_append_new(names, json_string(model->dofs[d].name));
    json_object_set_new(root, "pose_dofs", names);
    json_t *kp = json_object();
    json_object_set_new(kp, "count", json_integer(f->res.kp_count));
    json_object_set_new(kp, "rms_mm", json_real(1e3 * f->res.kp_rms));
    json_object_set_new(kp, "weight_factor", json_real(f->res.kp_factor));
    const int distrusted = count_distrusted(f->res.kp_wt, (size_t)f->F * HS_NUM_JOINTS);
    json_object_set_new(kp, "distrusted", json_integer(distrusted));
    json_object_set_new(root, "keypoints", kp);
    json_t *frames = json_array();
    for (int i = 0; i < f->F; i++) {
        json_t *fr = json_object();
        json_object_set_new(fr, "scan", json_string(f->paths[i]));
        json_object_set_new(fr, "hand", json_string(f->mirrored[i] ? "left" : "right"));
        json_object_set_new(fr, "points", json_integer((json_int_t)f->res.frame_points[i]));
        json_t *r = json_object();
        json_object_set_new(r, "mean_mm", json_real(1e3 * f->res.frame_stats[3 * i]));
        json_object_set_new(r, "median_mm", json_real(1e3 * f->res.frame_stats[3 * i + 1]));
        json_object_set_new(r, "p95_mm", json_real(1e3 * f->res.frame_stats[3 * i + 2]));
        json_object_set_new(fr, "residual", r);
        /* the points the fit used and those it set aside (hs_fit_get_frame_use) */
        const size_t *c = f->res.frame_use + 3 * i;
        const double *u = f->res.frame_used_stats + 3 * i;
        json_t *used = json_object();
        json_object_set_new(used, "points", json_integer((json_int_t)c[0]));
        json_object_set_new(used, "mean_mm", json_real(1e3 * u[0]));
        json_object_set_new(used, "median_mm", json_real(1e3 * u[1]));
        json_object_set_new(used, "p95_mm", json_real(1e3 * u[2]));
        json_object_set_new(fr, "used", used);
        json_t *aside = json_object();
        json_object_set_new(aside, "beyond_wrist", json_integer((json_int_t)c[1]));
        json_object_set_new(aside, "far_side", json_integer((json_int_t)c[2]));
        json_object_set_new(fr, "set_aside", aside);
        json_t *lost = json_array();
        for (int j = 0; j < HS_NUM_JOINTS; j++) {
            if (hs__kp_distrusted(f->res.kp_wt[(size_t)i * HS_NUM_JOINTS + j]))
                json_array_append_new(lost, json_string(hs__joint_names[j]));
        }
        json_object_set_new(fr, "keypoints_distrusted", lost);
        json_object_set_new(fr, "restarted", json_boolean(f->res.restarted && f->res.restarted[i]));
        json_object_set_new(fr, "theta", jarray(f->res.theta + (size_t)i * f->ndof, (size_t)f->ndof));
        json_array_append_new(frames, fr);
    }
    json_object_set_new(root, "frames", frames);
    char *txt = json_dumps(root, JSON_INDENT(2) | JSON_REAL_PRECISION(9));
    json_decref(root);
    if (!txt) return hs__error(HS_ERR_NO_MEMORY, "%s: formatting the report failed", fn);
    size_t len = strlen(txt);
    hs_status st = hs__write_file_atomic(fn, path, txt, len);
    free(txt);
    if (st == HS_OK) hs__clear_error();
    return st;
}

hs_status hs_fit_true_surface_error(const hs_fit *f, const hs_model *model, int frame, double *mean, double *median,
                                    double *p95) {
    const char *fn = "hs_fit_true_surface_error";
    HS_TRY(check_fit(f, fn));
    HS_TRY(hs__model_check(model, fn));
    HS_TRY(check_frame(f, frame, fn));
    if (model->K != f->K || model->nv != f->nv)
        return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: the model is not the one fitted", fn);
    hs__cloud gt;
    HS_TRY(hs__true_surface_points(f->paths[frame], &gt));
    double *d = hs__alloc(gt.n ? gt.n : 1, sizeof(double), "distances");
    hs_status st = d ? HS_OK : HS_ERR_NO_MEMORY;
    /* the ground truth is mirrored like the scan, so it meets the fit in the
     * model's frame; the fit's own limit surface measures it */
    if (st == HS_OK)
        st = hs__surface_distances(f->res.surf, f->res.P + (size_t)frame * 3 * f->nv, 3 * (size_t)f->nv, gt.xyz,
                                   gt.n, d);
    if (st == HS_OK) {
        double a, b, c;
        hs__stats(d, gt.n, &a, &b, &c);
        if (mean) *mean = a;
        if (median) *median = b;
        if (p95) *p95 = c;
        hs__clear_error();
    }
    free(d);
    hs__cloud_free(&gt);
    return st;
}
