/*
 * evaluate.h — measuring a fit against held-out ground truth (design §6):
 * the true surface of a synthetic frame, and distances from points to a
 * posed limit surface.
 */
#ifndef HS_EVALUATE_H
#define HS_EVALUATE_H

#include "scan.h"
#include "surface.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The vertices of a synthetic frame's true surface (ground_truth.surface,
 * a PLY next to the sidecar), in the frame of the scan's points: mirrored
 * like them for a left hand. HS_ERR_FORMAT if the frame has no ground truth. */
hs_status hs__true_surface_points(const char *json_path, hs__cloud *out);
/* Any ground-truth mesh of a synthetic frame by its field: "surface" (the
 * posed frame, camera coordinates, mirrored like the scan) or
 * "neutral_surface" (the subject's neutral shape, the model's frame). */
hs_status hs__ground_truth_points(const char *json_path, const char *field, hs__cloud *out);

/* Distances from n points to the limit surface of control points P: the
 * closest sample, then refined on the surface. */
hs_status hs__surface_distances(const hs_surface *surf, const double *P, size_t ncp, const double *pts, size_t n,
                                double *dist);
/* The same, signed: positive where the point lies outside the surface (on
 * the side its outward normal points to), negative inside. */
hs_status hs__surface_signed_distances(const hs_surface *surf, const double *P, size_t ncp, const double *pts,
                                       size_t n, double *dist);

#ifdef __cplusplus
}
#endif
#endif
