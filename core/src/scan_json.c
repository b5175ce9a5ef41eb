/*
 * scan_json.c — the scan frame's JSON sidecar ("handshape.scan/1"), parsed
 * with jansson and validated field by field. Every error names the file, the
 * field (dotted path) and the offending value.
 */
#include "scan.h"
#include "skeleton.h"

#include <jansson.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define HS__SCAN_FORMAT "handshape.scan/1"

/* A short rendering of a JSON value for messages: its type and, for
 * scalars, its value. */
static void describe(const json_t *v, char *buf, size_t cap) {
    if (!v) { snprintf(buf, cap, "missing"); return; }
    switch (json_typeof(v)) {
    case JSON_STRING: snprintf(buf, cap, "the string \"%.40s\"", json_string_value(v)); break;
    case JSON_INTEGER: snprintf(buf, cap, "%lld", (long long)json_integer_value(v)); break;
    case JSON_REAL: snprintf(buf, cap, "%g", json_real_value(v)); break;
    case JSON_TRUE: snprintf(buf, cap, "true"); break;
    case JSON_FALSE: snprintf(buf, cap, "false"); break;
    case JSON_NULL: snprintf(buf, cap, "null"); break;
    case JSON_OBJECT: snprintf(buf, cap, "an object"); break;
    case JSON_ARRAY: snprintf(buf, cap, "an array of %zu", json_array_size(v)); break;
    default: snprintf(buf, cap, "?"); break;
    }
}

static hs_status get_number(const json_t *obj, const char *key, const char *field, const char *name,
                            int required, double *out, int *found) {
    const json_t *v = json_object_get(obj, key);
    if (found) *found = v != NULL;
    if (!v) {
        if (!required) return HS_OK;
        return hs__error(HS_ERR_FORMAT, "%s: field '%s' is missing (a number is required)", name,
                         field);
    }
    if (!json_is_number(v)) {
        char d[80];
        describe(v, d, sizeof d);
        return hs__error(HS_ERR_FORMAT, "%s: field '%s' is %s, not a number", name, field, d);
    }
    double x = json_number_value(v);
    if (!isfinite(x))
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: field '%s' is %g (not finite)", name, field, x);
    *out = x;
    return HS_OK;
}

/* A string member copied to a new NUL-terminated buffer; a string holding a
 * NUL byte or empty is rejected (it would name another file). */
static hs_status get_string(const json_t *obj, const char *key, const char *field, const char *name,
                            int required, size_t max_len, char **out) {
    const json_t *v = json_object_get(obj, key);
    *out = NULL;
    if (!v) {
        if (!required) return HS_OK;
        return hs__error(HS_ERR_FORMAT, "%s: field '%s' is missing (a string is required)", name,
                         field);
    }
    if (!json_is_string(v)) {
        char d[80];
        describe(v, d, sizeof d);
        return hs__error(HS_ERR_FORMAT, "%s: field '%s' is %s, not a string", name, field, d);
    }
    size_t len = json_string_length(v);
    const char *s = json_string_value(v);
    if (len == 0)
        return hs__error(HS_ERR_FORMAT, "%s: field '%s' is an empty string", name, field);
    if (strlen(s) != len)
        return hs__error(HS_ERR_FORMAT, "%s: field '%s' contains a NUL character", name, field);
    if (len > max_len)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: field '%s' is %zu characters long (at most %zu)",
                         name, field, len, max_len);
    char *c = hs__alloc(len + 1, 1, field);
    if (!c) return HS_ERR_NO_MEMORY;
    memcpy(c, s, len + 1);
    *out = c;
    return HS_OK;
}

static hs_status parse_intrinsics(const json_t *in, const char *name, hs__scan_meta *m) {
    if (!json_is_object(in)) {
        char d[80];
        describe(in, d, sizeof d);
        return hs__error(HS_ERR_FORMAT, "%s: field 'intrinsics' is %s, not an object", name, d);
    }
    double w = 0, h = 0;
    HS_TRY(get_number(in, "width", "intrinsics.width", name, 1, &w, NULL));
    HS_TRY(get_number(in, "height", "intrinsics.height", name, 1, &h, NULL));
    const char *dims[2] = {"intrinsics.width", "intrinsics.height"};
    double dv[2] = {w, h};
    for (int i = 0; i < 2; i++) {
        if (dv[i] != floor(dv[i]))
            return hs__error(HS_ERR_FORMAT, "%s: field '%s' is %g, not an integer", name, dims[i],
                             dv[i]);
        if (dv[i] < 1 || dv[i] > HS__SCAN_MAX_DIM)
            return hs__error(HS_ERR_OUT_OF_RANGE, "%s: field '%s' is %g (must be in 1..%d)", name,
                             dims[i], dv[i], HS__SCAN_MAX_DIM);
    }
    m->width = (int)w;
    m->height = (int)h;
    HS_TRY(get_number(in, "fx", "intrinsics.fx", name, 1, &m->fx, NULL));
    HS_TRY(get_number(in, "fy", "intrinsics.fy", name, 1, &m->fy, NULL));
    HS_TRY(get_number(in, "cx", "intrinsics.cx", name, 1, &m->cx, NULL));
    HS_TRY(get_number(in, "cy", "intrinsics.cy", name, 1, &m->cy, NULL));
    if (!(m->fx > 0) || m->fx > 1e6)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: field 'intrinsics.fx' is %g (must be in (0, 1e6])",
                         name, m->fx);
    if (!(m->fy > 0) || m->fy > 1e6)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: field 'intrinsics.fy' is %g (must be in (0, 1e6])",
                         name, m->fy);
    if (fabs(m->cx) > 1e6 || fabs(m->cy) > 1e6)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: field 'intrinsics.cx/cy' is (%g, %g) (|c| <= 1e6)",
                         name, m->cx, m->cy);
    m->has_intrinsics = 1;
    return HS_OK;
}

static hs_status parse_keypoints(const json_t *kp, const char *name, hs__scan_meta *m) {
    if (!json_is_object(kp)) {
        char d[80];
        describe(kp, d, sizeof d);
        return hs__error(HS_ERR_FORMAT, "%s: field 'init.keypoints' is %s, not an object", name, d);
    }
    const char *key;
    json_t *v;
    int count = 0;
    json_object_foreach((json_t *)kp, key, v) {
        int j = hs_joint_index(key);
        if (j < 0)
            return hs__error(HS_ERR_FORMAT,
                             "%s: field 'init.keypoints' names an unknown joint \"%.60s\" (WebXR "
                             "names such as \"wrist\", \"index-finger-tip\")",
                             name, key);
        if (!json_is_array(v) || json_array_size(v) != 3) {
            char d[80];
            describe(v, d, sizeof d);
            return hs__error(HS_ERR_FORMAT, "%s: field 'init.keypoints.%s' is %s, not [x, y, z]",
                             name, key, d);
        }
        for (int c = 0; c < 3; c++) {
            const json_t *e = json_array_get(v, (size_t)c);
            if (!json_is_number(e)) {
                char d[80];
                describe(e, d, sizeof d);
                return hs__error(HS_ERR_FORMAT, "%s: field 'init.keypoints.%s[%d]' is %s, not a number",
                                 name, key, c, d);
            }
            double x = json_number_value(e);
            if (!isfinite(x) || fabs(x) > 1e3)
                return hs__error(HS_ERR_OUT_OF_RANGE,
                                 "%s: field 'init.keypoints.%s[%d]' is %g (must be finite, |x| <= 1000 m)",
                                 name, key, c, x);
            m->keypoints[3 * j + c] = x;
        }
        m->kp_present[j] = 1;
        count++;
    }
    if (!m->kp_present[HS__J_WRIST])
        return hs__error(HS_ERR_FORMAT, "%s: field 'init.keypoints' has no \"wrist\" (required)", name);
    if (count - 1 < 4)
        return hs__error(HS_ERR_FORMAT,
                         "%s: field 'init.keypoints' gives %d joints besides the wrist (at least 4 needed)",
                         name, count - 1);
    m->has_keypoints = 1;
    return HS_OK;
}

static hs_status parse_pose(const json_t *pose, const char *name, hs__scan_meta *m) {
    if (!json_is_object(pose)) {
        char d[80];
        describe(pose, d, sizeof d);
        return hs__error(HS_ERR_FORMAT, "%s: field 'init.pose' is %s, not an object", name, d);
    }
    const json_t *th = json_object_get(pose, "theta");
    if (!th)
        return hs__error(HS_ERR_FORMAT, "%s: field 'init.pose.theta' is missing (an array of numbers)",
                         name);
    size_t n = json_array_size(th);
    if (!json_is_array(th) || n == 0) {
        char d[80];
        describe(th, d, sizeof d);
        return hs__error(HS_ERR_FORMAT, "%s: field 'init.pose.theta' is %s, not a non-empty array",
                         name, d);
    }
    if (n > HS__SCAN_MAX_POSE)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: field 'init.pose.theta' has %zu values (at most %d)",
                         name, n, HS__SCAN_MAX_POSE);
    m->pose = hs__alloc(n, sizeof(double), "init pose");
    if (!m->pose) return HS_ERR_NO_MEMORY;
    for (size_t i = 0; i < n; i++) {
        const json_t *e = json_array_get(th, i);
        if (!json_is_number(e)) {
            char d[80];
            describe(e, d, sizeof d);
            return hs__error(HS_ERR_FORMAT, "%s: field 'init.pose.theta[%zu]' is %s, not a number",
                             name, i, d);
        }
        double x = json_number_value(e);
        if (!isfinite(x))
            return hs__error(HS_ERR_OUT_OF_RANGE, "%s: field 'init.pose.theta[%zu]' is %g (not finite)",
                             name, i, x);
        m->pose[i] = x;
    }
    m->pose_count = n;
    m->has_pose = 1;
    return HS_OK;
}

static hs_status parse_root(const json_t *root, const char *name, hs__scan_meta *m) {
    if (!json_is_object(root))
        return hs__error(HS_ERR_FORMAT, "%s: the top level is not a JSON object", name);

    const json_t *fmt = json_object_get(root, "format");
    if (!fmt)
        return hs__error(HS_ERR_FORMAT, "%s: field 'format' is missing (must be \"%s\")", name,
                         HS__SCAN_FORMAT);
    if (!json_is_string(fmt) || strcmp(json_string_value(fmt), HS__SCAN_FORMAT) != 0 ||
        json_string_length(fmt) != strlen(HS__SCAN_FORMAT)) {
        char d[80];
        describe(fmt, d, sizeof d);
        return hs__error(HS_ERR_FORMAT, "%s: field 'format' is %s (must be \"%s\")", name, d,
                         HS__SCAN_FORMAT);
    }

    HS_TRY(get_string(root, "points", "points", name, 0, HS__SCAN_MAX_PATH - 1, &m->points_path));
    HS_TRY(get_string(root, "depth", "depth", name, 0, HS__SCAN_MAX_PATH - 1, &m->depth_path));
    HS_TRY(get_string(root, "mask", "mask", name, 0, HS__SCAN_MAX_PATH - 1, &m->mask_path));
    if (m->points_path && (m->depth_path || m->mask_path))
        return hs__error(HS_ERR_FORMAT,
                         "%s: field 'points' (a PLY frame) cannot be combined with 'depth' or 'mask'",
                         name);

    const json_t *in = json_object_get(root, "intrinsics");
    if (in) HS_TRY(parse_intrinsics(in, name, m));
    else if (!m->points_path)
        return hs__error(HS_ERR_FORMAT, "%s: field 'intrinsics' is missing (required for a depth image)",
                         name);

    int found = 0;
    HS_TRY(get_number(root, "depth_scale", "depth_scale", name, !m->points_path, &m->depth_scale,
                      &found));
    if (found && (!(m->depth_scale > 0) || m->depth_scale > 1.0))
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: field 'depth_scale' is %g (must be in (0, 1] m)",
                         name, m->depth_scale);

    char *hand = NULL;
    HS_TRY(get_string(root, "hand", "hand", name, 1, 16, &hand));
    if (strcmp(hand, "right") == 0) m->is_left = 0;
    else if (strcmp(hand, "left") == 0) m->is_left = 1;
    else {
        hs__error(HS_ERR_FORMAT, "%s: field 'hand' is \"%s\" (must be \"right\" or \"left\")", name,
                  hand);
        free(hand);
        return HS_ERR_FORMAT;
    }
    free(hand);

    char *subject = NULL;
    HS_TRY(get_string(root, "subject", "subject", name, 1, HS__SCAN_SUBJECT_CAP - 1, &subject));
    memcpy(m->subject, subject, strlen(subject) + 1);
    free(subject);

    const json_t *init = json_object_get(root, "init");
    if (init) {
        if (!json_is_object(init)) {
            char d[80];
            describe(init, d, sizeof d);
            return hs__error(HS_ERR_FORMAT, "%s: field 'init' is %s, not an object", name, d);
        }
        const json_t *kp = json_object_get(init, "keypoints");
        const json_t *pose = json_object_get(init, "pose");
        if (!kp && !pose)
            return hs__error(HS_ERR_FORMAT, "%s: field 'init' has neither 'keypoints' nor 'pose'", name);
        if (kp) HS_TRY(parse_keypoints(kp, name, m));
        if (pose) HS_TRY(parse_pose(pose, name, m));
    }

    const json_t *gt = json_object_get(root, "ground_truth");
    if (gt) {
        if (!json_is_object(gt)) {
            char d[80];
            describe(gt, d, sizeof d);
            return hs__error(HS_ERR_FORMAT, "%s: field 'ground_truth' is %s, not an object", name, d);
        }
        /* evaluation reads it from the file when asked (hs__ground_truth_points) */
        m->has_ground_truth = 1;
    }
    return HS_OK;
}

hs_status hs__scan_parse_json_memory(const char *text, size_t len, const char *name,
                                     hs__scan_meta *m) {
    memset(m, 0, sizeof *m);
    if (!name) name = "(scan json)";
    if (!text && len) return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: no text", name);
    if (len > HS__SCAN_MAX_JSON_BYTES)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: %zu bytes is larger than the %u-byte limit", name,
                         len, (unsigned)HS__SCAN_MAX_JSON_BYTES);
    json_error_t err;
    /* JSON_DECODE_INT_AS_REAL is not used: integers beyond 64 bits are
     * rejected by jansson itself, as are overflowing reals (1e999). */
    json_t *root = json_loadb(text ? text : "", len, JSON_REJECT_DUPLICATES, &err);
    if (!root)
        return hs__error(HS_ERR_FORMAT, "%s: invalid JSON at line %d, column %d: %s", name, err.line,
                         err.column, err.text);
    hs_status st = parse_root(root, name, m);
    json_decref(root);
    if (st != HS_OK) hs__scan_meta_free(m);
    return st;
}

void hs__scan_meta_free(hs__scan_meta *m) {
    if (!m) return;
    free(m->pose);
    free(m->depth_path);
    free(m->mask_path);
    free(m->points_path);
    memset(m, 0, sizeof *m);
}
