/*
 * template_shape.h — the designed adult right hand as a smooth implicit
 * surface (signed distance-like function, negative inside) and its rest
 * skeleton. Units are millimetres here; template_hand.c scales to metres.
 *
 * Frame: wrist joint at the origin, +Y towards the middle fingertip, +Z
 * dorsal, thumb on -X (right hand, palm down).
 */
#ifndef HS_TEMPLATE_SHAPE_H
#define HS_TEMPLATE_SHAPE_H

#include "internal.h"

#ifdef __cplusplus
extern "C" {
#endif

#define HS__SHAPE_MAX_PRIMS 64

/* One primitive: a round cone (capsule with two radii) or an ellipsoid, in a
 * local frame (axis, lateral, dorsal) with the dorsal coordinate divided by
 * `flat` (elliptic cross-sections). */
typedef struct hs__shape_prim {
    int kind;           /* 0 round cone, 1 ellipsoid */
    double a[3];        /* cone start / ellipsoid centre */
    double axis[3], lat[3], dor[3];
    double len, r0, r1; /* cone */
    double rad[3];      /* ellipsoid radii along axis, lat, dor */
    double flat;
    double bc[3], br;   /* bounding sphere (culling) */
} hs__shape_prim;

/* A group of primitives joined with a sharp or smooth union; groups are then
 * smooth-unioned with the hand in order with blend radius `k`. */
typedef struct hs__shape_group {
    int first, count;
    double k_inner; /* blend among the group's primitives (0 = sharp min) */
    double k;       /* blend with what came before */
    double ba[3], bb[3], br; /* bounding capsule (culling) */
} hs__shape_group;

typedef struct hs__hand_shape {
    hs__shape_prim prim[HS__SHAPE_MAX_PRIMS];
    hs__shape_group group[16];
    int nprim, ngroup;
    /* palm: rounded box with a curved distal edge and a tapering width */
    double palm_cx, palm_cz, palm_hz, palm_r, palm_y0;
    double fore_rx, fore_rz, fore_cz, fore_y1, fore_k;
    double joints[HS_NUM_JOINTS * 3]; /* mm */
    double y_cut;                     /* wrist opening plane, mm */
    double box_lo[3], box_hi[3];      /* extraction box, mm */
} hs__hand_shape;

/* Fills the deterministic adult hand design. */
void hs__hand_shape_init(hs__hand_shape *s);
/* Implicit value at p (mm; < 0 inside). */
double hs__hand_shape_eval(const hs__hand_shape *s, const double p[3]);
/* Value of the palm/forearm part alone (used for the edge-length field). */
double hs__hand_shape_palm(const hs__hand_shape *s, const double p[3]);
/* The template's rest joint locations (metres) and rest frames, without
 * building its mesh (cheap). */
void hs__template_skeleton(double *L, double *frames);
/* Forward-difference gradient; returns the value. */
double hs__hand_shape_grad(const hs__hand_shape *s, const double p[3], double g[3]);

#ifdef __cplusplus
}
#endif
#endif
