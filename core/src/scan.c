/*
 * scan.c — the hs_scan handle and the public scan and dataset calls: file
 * reading with size limits, path resolution relative to the sidecar, the
 * common build path (decode, preprocess, mirror a left hand), accessors.
 */
#define _POSIX_C_SOURCE 200809L
#include "scan.h"

#include "pose.h"
#include "preprocess.h"
#include "scratch.h"
#include "skeleton.h"
#include "template_shape.h"

#include <dirent.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

/* ---- files ------------------------------------------------------------------ */

hs_status hs__read_file(const char *path, size_t max_bytes, unsigned char **data, size_t *size) {
    *data = NULL;
    *size = 0;
    struct stat sb;
    if (stat(path, &sb) != 0)
        return hs__error(HS_ERR_IO, "%s: cannot open (%s)", path, strerror(errno));
    if (!S_ISREG(sb.st_mode)) return hs__error(HS_ERR_IO, "%s: not a regular file", path);
    if ((unsigned long long)sb.st_size > max_bytes)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: %llu bytes is more than the %zu-byte limit", path,
                         (unsigned long long)sb.st_size, max_bytes);
    FILE *f = fopen(path, "rb");
    if (!f) return hs__error(HS_ERR_IO, "%s: cannot open (%s)", path, strerror(errno));
    size_t cap = (size_t)sb.st_size + 1, n = 0;
    unsigned char *buf = hs__alloc(cap, 1, path);
    if (!buf) { fclose(f); return HS_ERR_NO_MEMORY; }
    for (;;) {
        size_t got = fread(buf + n, 1, cap - n, f);
        n += got;
        if (n < cap) break;
        if (cap > max_bytes) { /* the file grew past the limit while reading */
            free(buf);
            fclose(f);
            return hs__error(HS_ERR_OUT_OF_RANGE, "%s: more than the %zu-byte limit", path, max_bytes);
        }
        unsigned char *nb = realloc(buf, cap * 2);
        if (!nb) { free(buf); fclose(f); return hs__error(HS_ERR_NO_MEMORY, "%s: reading failed", path); }
        buf = nb;
        cap *= 2;
    }
    int err = ferror(f);
    fclose(f);
    if (err) { free(buf); return hs__error(HS_ERR_IO, "%s: read error", path); }
    *data = buf;
    *size = n;
    return HS_OK;
}

/* dir (with trailing '/', or "") of a path */
static size_t dir_len(const char *path) {
    const char *s = strrchr(path, '/');
    return s ? (size_t)(s - path) + 1 : 0;
}

static const char *base_name(const char *path) { return path + dir_len(path); }

/* out = dir(json) + rel (rel absolute: rel itself). */
static hs_status resolve(const char *json_path, const char *rel, char *out, size_t cap) {
    size_t dl = rel[0] == '/' ? 0 : dir_len(json_path);
    size_t rl = strlen(rel);
    if (dl + rl + 1 > cap)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: a referenced path is longer than %zu characters",
                         json_path, cap - 1);
    memcpy(out, json_path, dl);
    memcpy(out + dl, rel, rl + 1);
    return HS_OK;
}

/* dir + stem of the sidecar (its name without ".json") + suffix */
static hs_status stem_path(const char *json_path, const char *suffix, char *out, size_t cap) {
    size_t l = strlen(json_path);
    const char *b = base_name(json_path);
    size_t bl = strlen(b);
    if (bl > 5 && strcmp(b + bl - 5, ".json") == 0) l -= 5;
    size_t sl = strlen(suffix);
    if (l + sl + 1 > cap)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: path too long", json_path);
    memcpy(out, json_path, l);
    memcpy(out + l, suffix, sl + 1);
    return HS_OK;
}

/* ---- building a scan ----------------------------------------------------- */

static void mirror(double *v, size_t n) {
    for (size_t i = 0; i < n; i++) v[3 * i] = -v[3 * i];
}

/* A frame that gives only an init pose (no keypoints, no mask): the joints
 * of the template skeleton in that pose stand in for keypoints where
 * preprocessing segments the hand (depth band, region, wrist cut), so the
 * hand is found as with keypoints instead of keeping the whole depth range
 * (the wall behind it). The pose is in the right-hand model frame, the
 * segmentation in the camera's: a left hand's joints are mirrored back.
 * Returns 0 if the pose is not a template pose (its length differs). */
static int keypoints_from_pose(const hs__scan_meta *meta, double *kp, int32_t *present) {
    if (!meta->has_pose || meta->pose_count != (size_t)hs__dof_table_size()) return 0;
    double L[3 * HS_NUM_JOINTS], frames[9 * HS_NUM_JOINTS];
    hs__template_skeleton(L, frames);
    hs__fk fk;
    hs__fk_compute_skeleton(hs__dof_table_get(), hs__dof_table_size(), frames, L, meta->pose, &fk);
    for (int i = 0; i < 3 * HS_NUM_JOINTS; i++) /* the bound of sidecar keypoints */
        if (!isfinite(fk.g[i]) || fabs(fk.g[i]) > 1e3) return 0;
    memcpy(kp, fk.g, sizeof(double) * 3 * HS_NUM_JOINTS);
    if (meta->is_left) mirror(kp, HS_NUM_JOINTS);
    for (int j = 0; j < HS_NUM_JOINTS; j++) present[j] = 1;
    return 1;
}

int hs__scan_threaded = 1;

static int wait_rows(void *ctx, int rows) { return hs__png_rows_wait(ctx, rows); }

hs_status hs__scan_build(hs__scan_meta *meta, const char *name, const void *depth_png,
                         size_t depth_size, const char *depth_name, const void *mask_png,
                         size_t mask_size, const char *mask_name, const void *ply, size_t ply_size,
                         const char *ply_name, const hs_scan_options *opt, hs_scan **out) {
    hs__pp_params pp;
    hs_status st = hs__pp_params_from_options(opt, &pp);
    hs__cloud pts = {0, NULL, NULL}, raw = {0, NULL, NULL};
    uint16_t *depth = NULL;
    size_t depth_bytes = 0;
    uint8_t *mask = NULL;
    hs_scan *s = NULL;
    size_t num_raw = 0;
    if (st != HS_OK) goto fail;
    const double *kp = meta->has_keypoints ? meta->keypoints : NULL;
    const int32_t *kp_present = meta->kp_present;
    double pose_kp[3 * HS_NUM_JOINTS];
    int32_t pose_present[HS_NUM_JOINTS];
    if (!kp && !mask_png && keypoints_from_pose(meta, pose_kp, pose_present)) {
        kp = pose_kp;
        kp_present = pose_present;
    }

    if (meta->points_path) {
        st = hs__scan_parse_ply_memory(ply, ply_size, ply_name, &raw);
        if (st != HS_OK) goto fail;
        num_raw = raw.n;
        st = hs__preprocess_cloud(&raw, kp, kp_present, &pp, ply_name, &pts);
        if (st != HS_OK) goto fail;
    } else {
        /* The rows decode on a worker while a mask decodes here, or while
         * preprocessing works on the rows already there when the hand's
         * search box ends well above the image's bottom (a frame's load is
         * mostly inflate: the rows below the box decode during the rest of
         * preprocessing; when the box reaches the bottom, a second thread
         * costs more than it overlaps: measured over 40 synthetic frames). */
        hs__depth_frame probe = {meta->width, meta->height, NULL, NULL, meta->fx, meta->fy, meta->cx, meta->cy,
                                 meta->depth_scale, kp, kp_present, NULL, NULL};
        const int threaded = hs__scan_threaded == 2 ||
                             (hs__scan_threaded == 1 &&
                              (size_t)meta->width * (size_t)meta->height >= HS__SCAN_THREADED_PIXELS &&
                              (mask_png || hs__pp_rows_below_box(&probe, &pp) >= meta->height / 4));
        int w = 0, h = 0;
        const uint16_t *rows_px = NULL;
        hs__png_rows *rows = NULL;
        st = hs__png_depth_start(depth_png, depth_size, depth_name, meta->width, meta->height, threaded, &rows,
                                 &rows_px, &w, &h);
        if (st != HS_OK) goto fail;
        depth_bytes = sizeof(uint16_t) * (size_t)w * (size_t)h;
        if (mask_png)
            st = hs__png_decode_mask(mask_png, mask_size, mask_name, meta->width, meta->height, &mask);
        if (st == HS_OK) {
            hs__depth_frame f = {w, h, rows_px, mask, meta->fx, meta->fy, meta->cx, meta->cy,
                                 meta->depth_scale, kp, kp_present, wait_rows, rows};
            st = hs__preprocess_depth(&f, &pp, depth_name, &pts, &num_raw);
        }
        /* a decode error wins over what preprocessing made of a partial image */
        void *px = NULL;
        hs_status dst = hs__png_finish(rows, &px);
        depth = px;
        if (dst != HS_OK) st = dst;
        if (st != HS_OK) goto fail;
    }

    s = hs__calloc(1, sizeof *s, "scan");
    if (!s) { st = HS_ERR_NO_MEMORY; goto fail; }
    s->magic = HS__SCAN_MAGIC;
    s->n = pts.n;
    s->points = pts.xyz;
    s->normals = pts.nrm;
    pts.xyz = pts.nrm = NULL;
    memcpy(s->keypoints, meta->keypoints, sizeof s->keypoints);
    memcpy(s->kp_present, meta->kp_present, sizeof s->kp_present);
    if (meta->is_left) {
        mirror(s->points, s->n);
        mirror(s->normals, s->n);
        mirror(s->keypoints, HS_NUM_JOINTS);
    }
    s->pose = meta->pose;
    s->pose_count = meta->pose_count;
    meta->pose = NULL;

    hs_scan_info *in = &s->info;
    in->width = meta->width;
    in->height = meta->height;
    in->fx = meta->fx; in->fy = meta->fy; in->cx = meta->cx; in->cy = meta->cy;
    in->depth_scale = meta->depth_scale;
    in->is_left = meta->is_left;
    in->from_points = meta->points_path != NULL;
    memcpy(in->subject, meta->subject, sizeof in->subject);
    in->has_keypoints = meta->has_keypoints;
    for (int j = 0; j < HS_NUM_JOINTS; j++) in->num_keypoints += meta->kp_present[j] != 0;
    in->has_pose = meta->has_pose;
    in->has_ground_truth = meta->has_ground_truth;
    in->has_mask = mask != NULL;
    in->num_pose_values = s->pose_count;
    in->num_raw_points = num_raw;
    in->num_points = s->n;
    (void)name;
    *out = s;
    st = HS_OK;
fail:
    /* the depth image's block serves the thread's next frame (scratch.c) */
    if (depth) hs__scratch_give(depth, depth_bytes);
    free(mask);
    hs__cloud_free(&pts);
    hs__cloud_free(&raw);
    hs__scan_meta_free(meta);
    return st;
}

hs_status hs__scan_load_memory(const char *json, size_t json_size, const void *data,
                               size_t data_size, const void *mask, size_t mask_size,
                               const hs_scan_options *opt, hs_scan **out) {
    hs__scan_meta meta;
    HS_TRY(hs__scan_parse_json_memory(json, json_size, "memory.json", &meta));
    if (meta.points_path)
        return hs__scan_build(&meta, "memory.json", NULL, 0, NULL, NULL, 0, NULL, data, data_size,
                              "memory.ply", opt, out);
    return hs__scan_build(&meta, "memory.json", data, data_size, "memory.png", mask_size ? mask : NULL,
                          mask_size, "memory_mask.png", NULL, 0, NULL, opt, out);
}

hs_status hs_scan_load(const char *json_path, const hs_scan_options *opt, hs_scan **out) {
    HS_TRY(hs__check_ptr(json_path, "hs_scan_load", "json_path"));
    HS_TRY(hs__check_ptr(out, "hs_scan_load", "out"));
    if (!json_path[0]) return hs__error(HS_ERR_INVALID_ARGUMENT, "hs_scan_load: json_path is empty");
    if (strlen(json_path) >= HS__SCAN_MAX_PATH)
        return hs__error(HS_ERR_INVALID_ARGUMENT, "hs_scan_load: json_path is too long");
    hs__pp_params pp;
    HS_TRY(hs__pp_params_from_options(opt, &pp)); /* fail early on bad options */

    unsigned char *js = NULL, *d1 = NULL, *d2 = NULL;
    size_t jn = 0, n1 = 0, n2 = 0;
    char *p1 = NULL, *p2 = NULL;
    hs__scan_meta meta;
    memset(&meta, 0, sizeof meta);
    hs_status st = hs__read_file(json_path, HS__SCAN_MAX_JSON_BYTES, &js, &jn);
    if (st != HS_OK) return st;
    st = hs__scan_parse_json_memory((const char *)js, jn, json_path, &meta);
    free(js);
    if (st != HS_OK) return st;

    p1 = hs__alloc(HS__SCAN_MAX_PATH, 1, "path");
    p2 = hs__alloc(HS__SCAN_MAX_PATH, 1, "path");
    if (!p1 || !p2) { st = HS_ERR_NO_MEMORY; goto out; }
    hs_scan *s = NULL;
    if (meta.points_path) {
        st = resolve(json_path, meta.points_path, p1, HS__SCAN_MAX_PATH);
        if (st == HS_OK) st = hs__read_file(p1, HS__SCAN_MAX_PLY_BYTES, &d1, &n1);
        if (st != HS_OK) goto out;
        st = hs__scan_build(&meta, json_path, NULL, 0, NULL, NULL, 0, NULL, d1, n1, p1, opt, &s);
    } else {
        st = meta.depth_path ? resolve(json_path, meta.depth_path, p1, HS__SCAN_MAX_PATH)
                             : stem_path(json_path, ".png", p1, HS__SCAN_MAX_PATH);
        if (st == HS_OK) st = hs__read_file(p1, HS__SCAN_MAX_PNG_BYTES, &d1, &n1);
        if (st != HS_OK) goto out;
        int have_mask = 0;
        if (meta.mask_path) {
            st = resolve(json_path, meta.mask_path, p2, HS__SCAN_MAX_PATH);
            have_mask = 1;
        } else {
            /* the default mask is optional: used if the file exists */
            st = meta.depth_path ? HS_OK : stem_path(json_path, "_mask.png", p2, HS__SCAN_MAX_PATH);
            struct stat sb;
            if (st == HS_OK && !meta.depth_path && stat(p2, &sb) == 0) have_mask = 1;
            if (meta.depth_path) { /* NAME_mask.png next to the named depth file */
                size_t l = strlen(p1);
                if (l > 4 && strcmp(p1 + l - 4, ".png") == 0 && l + 6 < HS__SCAN_MAX_PATH) {
                    memcpy(p2, p1, l - 4);
                    memcpy(p2 + l - 4, "_mask.png", 10);
                    if (stat(p2, &sb) == 0) have_mask = 1;
                }
            }
        }
        if (st != HS_OK) goto out;
        if (have_mask) {
            st = hs__read_file(p2, HS__SCAN_MAX_PNG_BYTES, &d2, &n2);
            if (st != HS_OK) goto out;
        }
        st = hs__scan_build(&meta, json_path, d1, n1, p1, have_mask ? d2 : NULL, n2, p2, NULL, 0, NULL,
                            opt, &s);
    }
    if (st == HS_OK) {
        *out = s;
        hs__clear_error();
    }
out:
    hs__scan_meta_free(&meta);
    free(d1); free(d2); free(p1); free(p2);
    return st;
}

/* ---- accessors ------------------------------------------------------------- */

static hs_status check_scan(const hs_scan *s, const char *fn) {
    if (!s) return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: scan is NULL", fn);
    if (s->magic != HS__SCAN_MAGIC)
        return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: scan handle is not a live hs_scan", fn);
    return HS_OK;
}

void hs_scan_destroy(hs_scan *s) {
    if (!s || s->magic != HS__SCAN_MAGIC) return;
    s->magic = 0;
    free(s->points);
    free(s->normals);
    free(s->pose);
    free(s);
}

size_t hs_scan_num_points(const hs_scan *s) {
    return s && s->magic == HS__SCAN_MAGIC ? s->n : 0;
}

hs_status hs_scan_get_points(const hs_scan *s, double *points, size_t points_count, double *normals,
                             size_t normals_count) {
    HS_TRY(check_scan(s, "hs_scan_get_points"));
    if (points) HS_TRY(hs__check_count(points_count, 3 * s->n, "hs_scan_get_points", "points"));
    if (normals) HS_TRY(hs__check_count(normals_count, 3 * s->n, "hs_scan_get_points", "normals"));
    if (points) memcpy(points, s->points, 3 * s->n * sizeof(double));
    if (normals) memcpy(normals, s->normals, 3 * s->n * sizeof(double));
    hs__clear_error();
    return HS_OK;
}

hs_status hs_scan_get_info(const hs_scan *s, hs_scan_info *info) {
    HS_TRY(check_scan(s, "hs_scan_get_info"));
    HS_TRY(hs__check_ptr(info, "hs_scan_get_info", "info"));
    *info = s->info;
    hs__clear_error();
    return HS_OK;
}

hs_status hs_scan_get_keypoints(const hs_scan *s, double *xyz, size_t xyz_count, int32_t *present,
                                size_t present_count) {
    HS_TRY(check_scan(s, "hs_scan_get_keypoints"));
    if (xyz) HS_TRY(hs__check_count(xyz_count, 3 * HS_NUM_JOINTS, "hs_scan_get_keypoints", "xyz"));
    if (present)
        HS_TRY(hs__check_count(present_count, HS_NUM_JOINTS, "hs_scan_get_keypoints", "present"));
    if (xyz) memcpy(xyz, s->keypoints, sizeof s->keypoints);
    if (present) memcpy(present, s->kp_present, sizeof s->kp_present);
    hs__clear_error();
    return HS_OK;
}

hs_status hs_scan_get_init_pose(const hs_scan *s, double *theta, size_t theta_count) {
    HS_TRY(check_scan(s, "hs_scan_get_init_pose"));
    if (!s->pose)
        return hs__error(HS_ERR_OUT_OF_RANGE, "hs_scan_get_init_pose: the frame has no init pose");
    HS_TRY(hs__check_ptr(theta, "hs_scan_get_init_pose", "theta"));
    HS_TRY(hs__check_count(theta_count, s->pose_count, "hs_scan_get_init_pose", "theta"));
    memcpy(theta, s->pose, s->pose_count * sizeof(double));
    hs__clear_error();
    return HS_OK;
}


/* ---- datasets ---------------------------------------------------------------- */

#define MAX_SUBJECTS 100000
#define MAX_FRAMES 1000000

typedef struct {
    char *name;
    int nf;
    char **paths;
} ds_subject;

struct hs_dataset {
    uint32_t magic;
    int ns;
    ds_subject *s;
};

static int cmp_str(const void *a, const void *b) {
    return strcmp(*(char *const *)a, *(char *const *)b);
}

static void free_strings(char **v, size_t n) {
    for (size_t i = 0; i < n; i++) free(v[i]);
    free(v);
}

/* Names in a folder: want_dirs 1 gives sub-folders, 0 gives *.json regular
 * files; sorted. */
static hs_status list_dir(const char *dir, int want_dirs, char ***out, size_t *count) {
    *out = NULL;
    *count = 0;
    DIR *d = opendir(dir);
    if (!d) return hs__error(HS_ERR_IO, "%s: cannot open folder (%s)", dir, strerror(errno));
    size_t n = 0, cap = 0;
    char **v = NULL;
    char path[HS__SCAN_MAX_PATH];
    hs_status st = HS_OK;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        const char *nm = e->d_name;
        if (nm[0] == '.') continue;
        size_t l = strlen(nm);
        if (!want_dirs && (l <= 5 || strcmp(nm + l - 5, ".json") != 0)) continue;
        if ((size_t)snprintf(path, sizeof path, "%s/%s", dir, nm) >= sizeof path) continue;
        struct stat sb;
        if (stat(path, &sb) != 0) continue;
        if (want_dirs ? !S_ISDIR(sb.st_mode) : !S_ISREG(sb.st_mode)) continue;
        if (n == (want_dirs ? MAX_SUBJECTS : MAX_FRAMES)) {
            st = hs__error(HS_ERR_OUT_OF_RANGE, "%s: more than %d entries", dir,
                           want_dirs ? MAX_SUBJECTS : MAX_FRAMES);
            break;
        }
        if (n == cap) {
            size_t nc = cap ? 2 * cap : 16;
            char **nv = realloc(v, nc * sizeof(char *));
            if (!nv) { st = hs__error(HS_ERR_NO_MEMORY, "%s: listing failed", dir); break; }
            v = nv;
            cap = nc;
        }
        v[n] = hs__alloc(l + 1, 1, "name");
        if (!v[n]) { st = HS_ERR_NO_MEMORY; break; }
        memcpy(v[n++], nm, l + 1);
    }
    closedir(d);
    if (st != HS_OK) { free_strings(v, n); return st; }
    if (n) qsort(v, n, sizeof(char *), cmp_str);
    *out = v;
    *count = n;
    return HS_OK;
}

void hs_dataset_destroy(hs_dataset *ds) {
    if (!ds || ds->magic != HS__DATASET_MAGIC) return;
    ds->magic = 0;
    for (int i = 0; i < ds->ns; i++) {
        free(ds->s[i].name);
        free_strings(ds->s[i].paths, (size_t)ds->s[i].nf);
    }
    free(ds->s);
    free(ds);
}

hs_status hs_dataset_open(const char *folder, hs_dataset **out) {
    HS_TRY(hs__check_ptr(folder, "hs_dataset_open", "folder"));
    HS_TRY(hs__check_ptr(out, "hs_dataset_open", "out"));
    size_t fl = strlen(folder);
    while (fl > 1 && folder[fl - 1] == '/') fl--;
    if (fl == 0 || fl + 2 >= HS__SCAN_MAX_PATH / 2)
        return hs__error(HS_ERR_INVALID_ARGUMENT, "hs_dataset_open: folder path is empty or too long");
    char root[HS__SCAN_MAX_PATH / 2];
    memcpy(root, folder, fl);
    root[fl] = '\0';
    char **subs = NULL;
    size_t nsub = 0;
    HS_TRY(list_dir(root, 1, &subs, &nsub));
    hs_dataset *ds = hs__calloc(1, sizeof *ds, "dataset");
    if (ds) ds->s = hs__calloc(nsub ? nsub : 1, sizeof(ds_subject), "dataset");
    if (!ds || !ds->s) { free(ds); free_strings(subs, nsub); return HS_ERR_NO_MEMORY; }
    ds->magic = HS__DATASET_MAGIC;
    hs_status st = HS_OK;
    char dir[HS__SCAN_MAX_PATH];
    for (size_t i = 0; i < nsub && st == HS_OK; i++) {
        if ((size_t)snprintf(dir, sizeof dir, "%s/%s", root, subs[i]) >= sizeof dir) continue;
        char **frames = NULL;
        size_t nfr = 0;
        st = list_dir(dir, 0, &frames, &nfr);
        if (st != HS_OK) break;
        if (nfr == 0) { free(frames); continue; }
        for (size_t k = 0; k < nfr && st == HS_OK; k++) { /* name -> full path */
            size_t l = strlen(dir) + 1 + strlen(frames[k]) + 1;
            char *p = hs__alloc(l, 1, "frame path");
            if (!p) { st = HS_ERR_NO_MEMORY; break; }
            snprintf(p, l, "%s/%s", dir, frames[k]);
            free(frames[k]);
            frames[k] = p;
        }
        ds_subject *s = &ds->s[ds->ns++];
        s->name = subs[i];
        subs[i] = NULL;
        s->nf = (int)nfr;
        s->paths = frames;
    }
    free_strings(subs, nsub);
    if (st == HS_OK && ds->ns == 0)
        st = hs__error(HS_ERR_FORMAT, "%s: no subject folder with frames (*.json) in it", root);
    if (st != HS_OK) { hs_dataset_destroy(ds); return st; }
    *out = ds;
    hs__clear_error();
    return HS_OK;
}

static int ds_ok(const hs_dataset *ds) { return ds && ds->magic == HS__DATASET_MAGIC; }

int hs_dataset_num_subjects(const hs_dataset *ds) { return ds_ok(ds) ? ds->ns : 0; }

int hs_dataset_num_frames(const hs_dataset *ds, int subject) {
    return ds_ok(ds) && subject >= 0 && subject < ds->ns ? ds->s[subject].nf : 0;
}

const char *hs_dataset_subject_name(const hs_dataset *ds, int subject) {
    return ds_ok(ds) && subject >= 0 && subject < ds->ns ? ds->s[subject].name : NULL;
}

const char *hs_dataset_frame_path(const hs_dataset *ds, int subject, int frame) {
    if (!ds_ok(ds) || subject < 0 || subject >= ds->ns) return NULL;
    if (frame < 0 || frame >= ds->s[subject].nf) return NULL;
    return ds->s[subject].paths[frame];
}
