/*
 * preprocess.h — per-frame preprocessing of depth images and point clouds:
 * back-projection, segmentation, flying-pixel and outlier removal,
 * deterministic even subsampling, normals. The steps and their thresholds
 * are documented in preprocess.c and in handshape.h (Scans).
 */
#ifndef HS_PREPROCESS_H
#define HS_PREPROCESS_H

#include "scan.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hs__pp_params {
    int max_points;
    double depth_min, depth_max, band, radius;
    int keep_all;
} hs__pp_params;

/* Options (NULL = defaults) to parameters, validated. */
hs_status hs__pp_params_from_options(const hs_scan_options *opt, hs__pp_params *p);

typedef struct hs__depth_frame {
    int w, h;
    const uint16_t *depth;
    const uint8_t *mask; /* NULL: none */
    double fx, fy, cx, cy, depth_scale;
    const double *keypoints; /* 75 doubles, camera frame; NULL: none */
    const int32_t *present;  /* 25 flags */
    /* NULL: every row of depth is there. Else the image is still being
     * decoded: wait_rows(wait_ctx, k) blocks until rows 0..k-1 are and
     * returns how many are (>= k), or 0 if the decode failed
     * (preprocessing then stops with an error the decoder's finish
     * replaces). */
    int (*wait_rows)(void *wait_ctx, int rows);
    void *wait_ctx;
} hs__depth_frame;

/* The continuity threshold between neighbouring pixels at depth z (metres):
 * 3 pixel footprints + 2 depth quanta + 2 mm of sensor noise. */
double hs__pp_jump_threshold(double z, double f, double depth_scale);

/* The depth range [depth_min, depth_max] (metres) as bounds on raw 16-bit
 * values: *dlo..*dhi are exactly the d >= 1 (0 is "no data") with
 * depth_min <= d*scale <= depth_max (empty when *dlo > *dhi; 1 <= *dlo <=
 * 65536). Terminates for every scale > 0. */
void hs__pp_depth_bounds(double scale, double depth_min, double depth_max, unsigned *dlo, unsigned *dhi);

/* Rows of the image below segmentation's search box: with keypoints (no
 * mask, not keep_all), the image rows past the box around the keypoint
 * sphere; 0 otherwise. Needs no pixels (f->depth may be NULL). */
int hs__pp_rows_below_box(const hs__depth_frame *f, const hs__pp_params *p);

/* Depth image to points + normals. *num_raw receives the number of pixels
 * with non-zero depth. HS_ERR_NUMERIC "empty frame" if nothing is left. */
hs_status hs__preprocess_depth(const hs__depth_frame *f, const hs__pp_params *p, const char *name,
                               hs__cloud *out, size_t *num_raw);

/* Point cloud (normals optional) to points + normals. */
hs_status hs__preprocess_cloud(const hs__cloud *in, const double *keypoints, const int32_t *present,
                               const hs__pp_params *p, const char *name, hs__cloud *out);

/* Deterministic even subsample: indices (into P, n points) of at most m
 * points; *count receives how many. sel must hold min(n, m) entries. */
hs_status hs__pp_subsample(const double *P, size_t n, size_t m, size_t *sel, size_t *count);

#ifdef __cplusplus
}
#endif
#endif
