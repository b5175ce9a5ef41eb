/*
 * skeleton.h — the 25-joint WebXR hand skeleton (names, tree) and the pose
 * degrees of freedom with their anatomical limits.
 *
 * Joint order (index: name), parents in brackets:
 *   0 wrist [-1]
 *   1 thumb-metacarpal [0]   2 thumb-phalanx-proximal [1]
 *   3 thumb-phalanx-distal [2]   4 thumb-tip [3]
 *   5..9   index-finger-  metacarpal [0], phalanx-proximal, -intermediate, -distal, -tip (chain)
 *   10..14 middle-finger- (same pattern)
 *   15..19 ring-finger-
 *   20..24 pinky-finger-
 * A joint's location is the rotation centre of the bone that starts there;
 * "-tip" joints are end points (no degrees of freedom).
 */
#ifndef HS_SKELETON_H
#define HS_SKELETON_H

#include "internal.h"

#ifdef __cplusplus
extern "C" {
#endif

enum {
    HS__J_WRIST = 0,
    HS__J_THUMB = 1,  /* first joint of the thumb chain (metacarpal) */
    HS__J_INDEX = 5,  /* first joint (metacarpal) of each finger chain */
    HS__J_MIDDLE = 10,
    HS__J_RING = 15,
    HS__J_PINKY = 20
};

extern const char *const hs__joint_names[HS_NUM_JOINTS];
extern const int hs__joint_parent[HS_NUM_JOINTS];

/* Which digit a joint belongs to: -1 wrist, 0 thumb, 1 index, ..., 4 pinky;
 * and its position in that digit's chain (0 metacarpal ... 3 or 4 tip). */
int hs__joint_digit(int j);
int hs__joint_segment(int j);

/* The default pose DOF table (struct hs__dof in model.h): its size and
 * entries (static storage). */
struct hs__dof;
int hs__dof_table_size(void);
const struct hs__dof *hs__dof_table_get(void);

/* Rest frames of the joints from their locations (75 doubles) into frames
 * (25 row-major 3x3 matrices whose columns are the local X, Y, Z axes). */
void hs__compute_rest_frames(const double *joints, double *frames);

#ifdef __cplusplus
}
#endif
#endif
