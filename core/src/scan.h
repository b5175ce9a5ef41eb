/*
 * scan.h — depth frames in: the hs_scan handle, the parsed JSON sidecar, the
 * 16-bit PNG / 8-bit mask decoder, the PLY point-cloud parser, and in-memory
 * variants of every loader (so the fuzz targets and tests need no files).
 *
 * Every parser takes a display name (the file name) that each error message
 * starts with, so "hand_003.json: field 'intrinsics.fx' is -5 (must be > 0)"
 * tells the user which file and which field.
 */
#ifndef HS_SCAN_H
#define HS_SCAN_H

#include "internal.h"

#ifdef __cplusplus
extern "C" {
#endif

#define HS__SCAN_MAGIC 0x4e414353u    /* "SCAN" */
#define HS__DATASET_MAGIC 0x54455344u /* "DSET" */

/* Limits on what an input may declare (stb-style), checked before any
 * allocation that depends on them. */
#define HS__SCAN_MAX_DIM 8192                       /* image width / height */
/* Depth images of at least this many pixels decode on a worker thread
 * while preprocessing starts, if that overlaps enough (scan.c; smaller
 * images: a thread costs more than it saves). */
#define HS__SCAN_THREADED_PIXELS 65536
/* 1 (default): as above; 0: never, nor preprocessing's normals thread
 * (bench_scan's one-thread comparison); 2: always (tests of the threaded
 * path). */
extern int hs__scan_threaded;
#define HS__SCAN_MAX_JSON_BYTES (16u << 20)          /* sidecar file */
#define HS__SCAN_MAX_PNG_BYTES (256u << 20)          /* PNG file */
#define HS__SCAN_MAX_PLY_BYTES ((size_t)1 << 30)     /* PLY file */
#define HS__SCAN_MAX_PLY_POINTS 50000000             /* vertices in a PLY */
#define HS__SCAN_MAX_PLY_PROPS 64                    /* properties per vertex */
#define HS__SCAN_MAX_POSE 256                        /* values in init.pose.theta */
#define HS__SCAN_MAX_PATH 4096
#define HS__SCAN_SUBJECT_CAP 64                      /* incl. NUL, as hs_scan_info */

/* The JSON sidecar, validated (scan_json.c). Paths are as written in the
 * file (relative to its folder), NULL when absent. */
typedef struct hs__scan_meta {
    int has_intrinsics;
    int width, height;
    double fx, fy, cx, cy;
    double depth_scale; /* 0 when absent (allowed only for PLY frames) */
    int is_left;
    char subject[HS__SCAN_SUBJECT_CAP];
    int has_keypoints;
    double keypoints[3 * HS_NUM_JOINTS]; /* camera frame, NOT mirrored yet */
    int32_t kp_present[HS_NUM_JOINTS];
    int has_pose;
    double *pose; /* init.pose.theta, pose_count values */
    size_t pose_count;
    char *depth_path;  /* "depth" (NULL: default stem) */
    char *mask_path;   /* "mask" (NULL: optional default STEM_mask.png) */
    char *points_path; /* "points" (a PLY frame) */
    int has_ground_truth;    /* a "ground_truth" object is present (read by evaluate.c) */
} hs__scan_meta;

hs_status hs__scan_parse_json_memory(const char *text, size_t len, const char *name,
                                     hs__scan_meta *meta);
void hs__scan_meta_free(hs__scan_meta *meta);

/* PNG decoding (scan_png.c), from memory. The depth image must be 16-bit
 * greyscale, the mask 8-bit greyscale (1, 2, 4 or 8 bit grey is accepted and
 * expanded to 8 bits). If want_w/want_h are > 0 the image must have that
 * size. *out is a new width*height array (row-major) the caller frees. */
hs_status hs__png_decode_depth(const void *data, size_t size, const char *name, int want_w,
                               int want_h, uint16_t **out, int *w, int *h);
hs_status hs__png_decode_mask(const void *data, size_t size, const char *name, int want_w,
                              int want_h, uint8_t **out);

/* A depth PNG decoded while the caller works: _start reads the header (the
 * checks above fail here) and, with threaded != 0, decodes the rows on a
 * worker thread (else, or if no thread can start, before it returns).
 * *pixels is the image, valid row by row: hs__png_rows_wait(r, k) blocks
 * until rows 0..k-1 are decoded and returns how many rows are (>= k), or 0
 * if the decode failed.
 * hs__png_finish joins the worker and frees r; it returns the decode's
 * status (its error recorded on the caller's thread) and hands the image to
 * *pixels (the caller frees it; NULL on failure, or freed if pixels is
 * NULL). r must be finished on every path. */
typedef struct hs__png_rows hs__png_rows;
hs_status hs__png_depth_start(const void *data, size_t size, const char *name, int want_w,
                              int want_h, int threaded, hs__png_rows **r, const uint16_t **pixels,
                              int *w, int *h);
int hs__png_rows_wait(hs__png_rows *r, int rows);
hs_status hs__png_finish(hs__png_rows *r, void **pixels);

/* A point cloud: n points (3n doubles), normals (3n, or NULL if the file has
 * none). */
typedef struct hs__cloud {
    size_t n;
    double *xyz;
    double *nrm;
} hs__cloud;
void hs__cloud_free(hs__cloud *c);

/* PLY (scan_ply.c), from memory: format ascii 1.0 or binary_little_endian
 * 1.0 (binary_big_endian is rejected as HS_ERR_UNSUPPORTED); an element
 * "vertex" with float/double x, y, z and optionally nx, ny, nz; any other
 * properties (also list properties) and other elements are skipped. */
hs_status hs__scan_parse_ply_memory(const void *data, size_t size, const char *name, hs__cloud *out);

/* Whole-file reading with a size cap; HS_ERR_IO names the path. */
hs_status hs__read_file(const char *path, size_t max_bytes, unsigned char **data, size_t *size);

struct hs_scan {
    uint32_t magic;
    hs_scan_info info;
    size_t n;
    double *points;  /* 3n, mirrored for a left hand */
    double *normals; /* 3n */
    double keypoints[3 * HS_NUM_JOINTS]; /* mirrored like the points */
    int32_t kp_present[HS_NUM_JOINTS];
    double *pose;
    size_t pose_count;
};

/* Build a scan from an already parsed sidecar and the bytes of its data
 * files (depth + optional mask PNG, or a PLY); `name` is the sidecar's
 * display name. The meta is consumed (moved into the scan or freed). This is
 * the common path of hs_scan_load and the fuzz targets. */
hs_status hs__scan_build(hs__scan_meta *meta, const char *name, const void *depth_png,
                         size_t depth_size, const char *depth_name, const void *mask_png,
                         size_t mask_size, const char *mask_name, const void *ply, size_t ply_size,
                         const char *ply_name, const hs_scan_options *opt, hs_scan **out);

/* Convenience for fuzzers: sidecar text + a PNG (or PLY when the sidecar
 * says "points") from memory. */
hs_status hs__scan_load_memory(const char *json, size_t json_size, const void *data,
                               size_t data_size, const void *mask, size_t mask_size,
                               const hs_scan_options *opt, hs_scan **out);

#ifdef __cplusplus
}
#endif
#endif
