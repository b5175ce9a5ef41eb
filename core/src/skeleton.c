/*
 * skeleton.c — the WebXR joint table, the pose DOF table with anatomical
 * limits, and the joints' rest frames.
 */
#include "skeleton.h"

#include "model.h"

#include <string.h>

const char *const hs__joint_names[HS_NUM_JOINTS] = {
    "wrist",
    "thumb-metacarpal", "thumb-phalanx-proximal", "thumb-phalanx-distal", "thumb-tip",
    "index-finger-metacarpal", "index-finger-phalanx-proximal", "index-finger-phalanx-intermediate",
    "index-finger-phalanx-distal", "index-finger-tip",
    "middle-finger-metacarpal", "middle-finger-phalanx-proximal", "middle-finger-phalanx-intermediate",
    "middle-finger-phalanx-distal", "middle-finger-tip",
    "ring-finger-metacarpal", "ring-finger-phalanx-proximal", "ring-finger-phalanx-intermediate",
    "ring-finger-phalanx-distal", "ring-finger-tip",
    "pinky-finger-metacarpal", "pinky-finger-phalanx-proximal", "pinky-finger-phalanx-intermediate",
    "pinky-finger-phalanx-distal", "pinky-finger-tip",
};

const int hs__joint_parent[HS_NUM_JOINTS] = {
    -1,
    0, 1, 2, 3,
    0, 5, 6, 7, 8,
    0, 10, 11, 12, 13,
    0, 15, 16, 17, 18,
    0, 20, 21, 22, 23,
};

int hs__joint_digit(int j) {
    if (j <= 0 || j >= HS_NUM_JOINTS) return -1;
    return j < HS__J_INDEX ? 0 : 1 + (j - HS__J_INDEX) / 5;
}

int hs__joint_segment(int j) {
    if (j <= 0 || j >= HS_NUM_JOINTS) return -1;
    return j < HS__J_INDEX ? j - HS__J_THUMB : (j - HS__J_INDEX) % 5;
}

const char *hs_joint_name(int j) { return (j >= 0 && j < HS_NUM_JOINTS) ? hs__joint_names[j] : NULL; }

int hs_joint_parent(int j) { return (j >= 0 && j < HS_NUM_JOINTS) ? hs__joint_parent[j] : -2; }

int hs_joint_index(const char *name) {
    if (!name) return -1;
    for (int j = 0; j < HS_NUM_JOINTS; j++)
        if (strcmp(name, hs__joint_names[j]) == 0) return j;
    return -1;
}

#define DEG (3.14159265358979323846 / 180.0)
#define FREE_LO (-HUGE_VAL)
#define FREE_HI (HUGE_VAL)

/* The pose DOF table. Flexion is a rotation about -X (local), so positive
 * angles bend a bone towards the palm; abduction about +Y (dorsal) moves a
 * bone towards the thumb side; twist is about the bone. Limits follow
 * standard ranges of motion of the adult hand (e.g. Cobos et al. 2008, Lee &
 * Kunii), slightly widened: they are a prior for fitting, not a clamp. */
static const hs__dof hs__dof_table[] = {
    {"translation.x", -1, HS__DOF_TRANSLATION, 0, 1, FREE_LO, FREE_HI},
    {"translation.y", -1, HS__DOF_TRANSLATION, 1, 1, FREE_LO, FREE_HI},
    {"translation.z", -1, HS__DOF_TRANSLATION, 2, 1, FREE_LO, FREE_HI},
    {"rotation.x", -1, HS__DOF_ROTATION, 0, 1, FREE_LO, FREE_HI},
    {"rotation.y", -1, HS__DOF_ROTATION, 1, 1, FREE_LO, FREE_HI},
    {"rotation.z", -1, HS__DOF_ROTATION, 2, 1, FREE_LO, FREE_HI},
    /* thumb: CMC (3), MCP (2), IP (1) */
    {"thumb-metacarpal.flex", 1, HS__DOF_JOINT, 0, -1, -20 * DEG, 55 * DEG},
    {"thumb-metacarpal.abduct", 1, HS__DOF_JOINT, 1, 1, -20 * DEG, 50 * DEG},
    {"thumb-metacarpal.twist", 1, HS__DOF_JOINT, 2, 1, -35 * DEG, 35 * DEG},
    {"thumb-phalanx-proximal.flex", 2, HS__DOF_JOINT, 0, -1, -15 * DEG, 75 * DEG},
    {"thumb-phalanx-proximal.abduct", 2, HS__DOF_JOINT, 1, 1, -15 * DEG, 15 * DEG},
    {"thumb-phalanx-distal.flex", 3, HS__DOF_JOINT, 0, -1, -25 * DEG, 90 * DEG},
    /* index, middle: MCP (2), PIP, DIP */
    {"index-finger-phalanx-proximal.flex", 6, HS__DOF_JOINT, 0, -1, -30 * DEG, 95 * DEG},
    {"index-finger-phalanx-proximal.abduct", 6, HS__DOF_JOINT, 1, 1, -25 * DEG, 25 * DEG},
    {"index-finger-phalanx-intermediate.flex", 7, HS__DOF_JOINT, 0, -1, -5 * DEG, 115 * DEG},
    {"index-finger-phalanx-distal.flex", 8, HS__DOF_JOINT, 0, -1, -15 * DEG, 90 * DEG},
    {"middle-finger-phalanx-proximal.flex", 11, HS__DOF_JOINT, 0, -1, -30 * DEG, 95 * DEG},
    {"middle-finger-phalanx-proximal.abduct", 11, HS__DOF_JOINT, 1, 1, -20 * DEG, 20 * DEG},
    {"middle-finger-phalanx-intermediate.flex", 12, HS__DOF_JOINT, 0, -1, -5 * DEG, 115 * DEG},
    {"middle-finger-phalanx-distal.flex", 13, HS__DOF_JOINT, 0, -1, -15 * DEG, 90 * DEG},
    /* ring, pinky: CMC (2: the palm's cupping), MCP (2), PIP, DIP */
    {"ring-finger-metacarpal.flex", 15, HS__DOF_JOINT, 0, -1, -5 * DEG, 20 * DEG},
    {"ring-finger-metacarpal.abduct", 15, HS__DOF_JOINT, 1, 1, -8 * DEG, 8 * DEG},
    {"ring-finger-phalanx-proximal.flex", 16, HS__DOF_JOINT, 0, -1, -30 * DEG, 95 * DEG},
    {"ring-finger-phalanx-proximal.abduct", 16, HS__DOF_JOINT, 1, 1, -20 * DEG, 20 * DEG},
    {"ring-finger-phalanx-intermediate.flex", 17, HS__DOF_JOINT, 0, -1, -5 * DEG, 115 * DEG},
    {"ring-finger-phalanx-distal.flex", 18, HS__DOF_JOINT, 0, -1, -15 * DEG, 90 * DEG},
    {"pinky-finger-metacarpal.flex", 20, HS__DOF_JOINT, 0, -1, -5 * DEG, 30 * DEG},
    {"pinky-finger-metacarpal.abduct", 20, HS__DOF_JOINT, 1, 1, -12 * DEG, 12 * DEG},
    {"pinky-finger-phalanx-proximal.flex", 21, HS__DOF_JOINT, 0, -1, -30 * DEG, 95 * DEG},
    {"pinky-finger-phalanx-proximal.abduct", 21, HS__DOF_JOINT, 1, 1, -30 * DEG, 30 * DEG},
    {"pinky-finger-phalanx-intermediate.flex", 22, HS__DOF_JOINT, 0, -1, -5 * DEG, 115 * DEG},
    {"pinky-finger-phalanx-distal.flex", 23, HS__DOF_JOINT, 0, -1, -15 * DEG, 90 * DEG},
};

int hs__dof_table_size(void) { return (int)(sizeof hs__dof_table / sizeof hs__dof_table[0]); }
const hs__dof *hs__dof_table_get(void) { return hs__dof_table; }

/* Rest frames: local -Z along the bone towards the child (the fingertip),
 * local +Y towards the back of the hand (for the thumb, towards its nail,
 * which faces half sideways in the rest pose), X = Y x Z. This is the WebXR
 * hand-asset orientation, so glTF export can use the frames as they are. */
void hs__compute_rest_frames(const double *joints, double *frames) {
    for (int j = 0; j < HS_NUM_JOINTS; j++) {
        int child = -1;
        if (j == HS__J_WRIST) child = HS__J_MIDDLE; /* the wrist points along the middle metacarpal */
        else
            for (int c = 0; c < HS_NUM_JOINTS; c++)
                if (hs__joint_parent[c] == j) { child = c; break; }
        double bone[3];
        if (child >= 0) hs__v3_sub(&joints[3 * child], &joints[3 * j], bone);
        else hs__v3_sub(&joints[3 * j], &joints[3 * hs__joint_parent[j]], bone); /* tips continue the last bone */
        double n = hs__v3_norm(bone);
        double z[3] = {0, -1, 0};
        if (n > 1e-12) { z[0] = -bone[0] / n; z[1] = -bone[1] / n; z[2] = -bone[2] / n; }
        double up[3] = {0, 0, 1};
        if (hs__joint_digit(j) == 0) { up[0] = -0.70710678118654752; up[2] = 0.70710678118654752; }
        /* Gram-Schmidt: Y = up minus its component along Z */
        double d = hs__v3_dot(up, z), y[3] = {up[0] - d * z[0], up[1] - d * z[1], up[2] - d * z[2]};
        double yn = hs__v3_norm(y);
        if (yn < 1e-9) { y[0] = 1; y[1] = 0; y[2] = 0; yn = 1; } /* bone along "up": any orthogonal Y */
        y[0] /= yn; y[1] /= yn; y[2] /= yn;
        double x[3];
        hs__v3_cross(y, z, x);
        double *F = &frames[9 * j]; /* columns X, Y, Z */
        for (int r = 0; r < 3; r++) { F[3 * r] = x[r]; F[3 * r + 1] = y[r]; F[3 * r + 2] = z[r]; }
    }
}
