/*
 * synth.h — the synthetic population (`hs_synth_dataset`): subjects whose
 * shapes vary non-linearly, natural random poses, a depth camera with a
 * Kinect-class sensor model, and the dataset writer.
 *
 * Files: synth_subject.c (dense template by Loop subdivision, subject shape
 * parameters and the deformation), synth_pose.c (poses and viewpoints),
 * synth_render.c (z-buffer ray casting and sensor noise), synth_write.c
 * (PNG16, binary PLY, JSON, all atomic), synth.c (the public entry).
 *
 * Determinism: every random number comes from a xoshiro256** stream seeded
 * by splitmix64 from (seed, subject index, frame index, purpose), so the
 * same options give byte-identical files on every run and machine (no time,
 * no addresses, no threads).
 *
 * ---- Ground truth written into each frame's sidecar ("ground_truth") ----
 *   "generator": "handshape synth <version>", "seed", "subject_index"
 *       (global index, first_subject + s), "frame_index";
 *   "pose": {"theta": [...], "kind": "fist"|...}: the pose vector in the
 *       template model's layout (hs_model_get_pose_dof) with the SUBJECT's
 *       neutral joints ("neutral_joints"): FK of those joints with theta
 *       gives "keypoints" exactly. theta[0..2] is the wrist position and
 *       theta[3..5] the rotation vector of the model-to-camera rotation, so
 *       the pose is already in camera coordinates (for a left hand: in the
 *       mirrored, right-hand camera frame, as hs_scan_load mirrors);
 *   "keypoints": {"<WebXR joint>": [x, y, z], ...}: the exact posed joints,
 *       camera frame, metres (actual camera, not mirrored);
 *   "keypoint_noise": sigma (m) of the isotropic Gaussian noise per axis
 *       added to them to make "init.keypoints";
 *   "surface": "frame_YY_true.ply": the posed TRUE hand surface (binary
 *       little-endian PLY, float x y z + uchar-int triangles, outward CCW),
 *       camera frame, hand only (no forearm, no wall);
 *   "neutral_surface": "neutral_true.ply" (same folder): the subject's
 *       neutral true surface in the model frame (wrist at origin, +Y to the
 *       fingers, +Z dorsal), right hand (mirror X for a left subject);
 *       every subject's surface has the same topology (vertex i corresponds);
 *   "neutral_joints": {...}: the subject's rest joints, model frame;
 *   "subject_params": {...}: the shape parameters (see hs__synth_params);
 *   "hand_length": wrist joint to the farthest point along +Y, m;
 *   "camera_from_model": {"rotation": 3x3 row-major (9), "translation": 3,
 *       "matrix": 4x4 row-major (16)}: the rigid map of the neutral model
 *       frame into the camera (for a left hand it includes the X mirror,
 *       det = -1);
 *   "mirrored": true for a left hand;
 *   "forearm": true if a forearm (not part of "surface") was rendered;
 *   "background": {"wall": true, "plane": [nx, ny, nz, d]} (n.X = d) or
 *       {"wall": false};
 *   "sensor": {"clean", "depth_noise", "model"}.
 */
#ifndef HS_SYNTH_H
#define HS_SYNTH_H

#include "internal.h"
#include "template_hand.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- random numbers ------------------------------------------------------ */

typedef struct hs__rng { uint64_t s[4]; } hs__rng;

/* Seed a stream from a key of up to four numbers (splitmix64 mixing). */
void hs__rng_seed(hs__rng *r, uint64_t a, uint64_t b, uint64_t c, uint64_t d);
uint64_t hs__rng_next(hs__rng *r);
double hs__rng_uniform(hs__rng *r);                 /* [0, 1) */
double hs__rng_range(hs__rng *r, double lo, double hi);
double hs__rng_normal(hs__rng *r);                  /* N(0, 1), Box-Muller, no cache */

/* ---- the dense template (synth_subject.c) -------------------------------- */

/* The template refined by `levels` uniform Loop subdivisions and pushed to
 * the Loop limit, with the skinning weights carried by the same
 * subdivision rules (a full 25-vector per vertex). */
typedef struct hs__synth_dense {
    int nv, nf;
    double *v;       /* 3*nv, template neutral (model frame) */
    int32_t *f;      /* 3*nf, CCW outward */
    double *w;       /* HS_NUM_JOINTS*nv, >= 0, sum 1 */
    uint8_t *bnd;    /* nv: 1 on the wrist opening */
} hs__synth_dense;

/* The true surfaces' dense template: `levels` Loop subdivisions of the
 * template carrying its skin weights, after `skin_smoothing` passes of
 * neighbour averaging of those weights on the control mesh (0: none). */
hs_status hs__synth_dense_build(const hs__template_data *t, int levels, int skin_smoothing, hs__synth_dense *out);
/* `passes` passes of w_v <- (w_v + mean of w over v's edges) / 2 on
 * per-joint weights: vertex v's HS_NUM_JOINTS weights at w + v * stride.
 * Weights spread to the neighbours; each vertex's sum is kept. */
hs_status hs__synth_smooth_weights(int nv, int nf, const int32_t *faces, int passes, size_t stride, double *w);
void hs__synth_dense_free(hs__synth_dense *d);

/* One Loop subdivision step of a triangle mesh carrying `dim` attributes per
 * vertex (positions and anything else, interpolated by the same rules;
 * boundary edges use the crease rules). Outputs are allocated. */
hs_status hs__loop_subdivide(int nv, int nf, const int32_t *f, int dim, const double *attr,
                             int *onv, int *onf, int32_t **of, double **oattr, uint8_t **obnd);

/* ---- subjects (synth_subject.c) ------------------------------------------ */

/* A subject's shape parameters (all dimensionless multipliers unless noted). */
typedef struct hs__synth_params {
    double hand_length;                       /* target, metres (15..21 cm) */
    double scale;                             /* uniform scale applied last */
    double palm_width_wrist, palm_width_knuckles, palm_length;
    double palm_thick_dorsal, palm_thick_palmar;
    double bone_scale[HS_NUM_JOINTS];         /* length of the bone starting at joint j */
    double width0[HS_NUM_JOINTS], width1[HS_NUM_JOINTS]; /* radial (lateral) scale at bone start/end */
    double thick0[HS_NUM_JOINTS], thick1[HS_NUM_JOINTS]; /* radial (dorsal-palmar) scale */
    double knuckle_height[HS_NUM_JOINTS];     /* dorsal bump at joint j, metres (before scale) */
    double knuckle_sigma[HS_NUM_JOINTS];      /* its Gaussian width, metres (before scale) */
    double tip_fullness[5];                   /* palmar pad fullness of each digit's last bone */
} hs__synth_params;

typedef struct hs__synth_subject {
    hs__synth_params p;
    double joints[3 * HS_NUM_JOINTS]; /* neutral joints, model frame */
    double *v;                        /* 3*dense.nv, neutral true surface */
    double hand_length;               /* measured, metres */
} hs__synth_subject;

/* Draw the parameters of subject `index` from the dataset seed. */
void hs__synth_params_sample(uint64_t seed, int index, hs__synth_params *p);
/* The same from six shared factors, each parameter's own deviation scaled
 * by detail in [0, 1] (hs_synth_options.factored_shapes). */
void hs__synth_params_sample_factored(uint64_t seed, int index, double detail, hs__synth_params *p);
/* Deform the dense template (and the template joints) with p. */
hs_status hs__synth_subject_build(const hs__template_data *t, const hs__synth_dense *d,
                                  const hs__synth_params *p, hs__synth_subject *out);
void hs__synth_subject_free(hs__synth_subject *s);

/* ---- poses (synth_pose.c) ------------------------------------------------- */

struct hs_model;
/* Joint angles of a natural random pose (theta[6..ndof), within the DOF
 * limits; theta[0..5] set to 0). *kind: static name of the pose family. */
void hs__synth_pose_sample(const struct hs_model *m, hs__rng *r, double *theta, const char **kind);
/* Random model-to-camera rotation (rotation vector) viewing the hand from
 * the palm, the back or a side (never straight along the forearm). */
/* The camera's rotation (a rotation vector, camera from model) of a random
 * view: azimuth about the finger axis within +-spread/2 of centre (radians;
 * spread 2 pi: any), elevation -25..50 degrees, rolled up to 100 degrees.
 * The same draws from r whatever the spread. */
void hs__synth_view_sample(hs__rng *r, double centre, double spread, double *rotvec);

/* ---- rendering (synth_render.c) ------------------------------------------ */

typedef struct hs__synth_camera {
    int width, height;
    double fx, fy, cx, cy;
} hs__synth_camera;

enum { HS__LABEL_NONE = 0, HS__LABEL_HAND = 1, HS__LABEL_ARM = 2, HS__LABEL_WALL = 3 };

/* Per-pixel ray casting result. */
typedef struct hs__synth_zbuf {
    double *z;      /* depth along the optical axis, 0 = nothing */
    float *cosi;    /* |cos| of the incidence angle */
    uint8_t *label; /* HS__LABEL_* */
} hs__synth_zbuf;

hs_status hs__synth_zbuf_alloc(const hs__synth_camera *cam, hs__synth_zbuf *zb);
void hs__synth_zbuf_free(hs__synth_zbuf *zb);
void hs__synth_zbuf_clear(const hs__synth_camera *cam, hs__synth_zbuf *zb);
/* Rasterize a triangle mesh in camera coordinates: per pixel centre inside a
 * projected triangle, the exact depth of the ray-plane intersection;
 * nearest wins. Triangles with a vertex closer than 1 cm are skipped. */
void hs__synth_raster(const hs__synth_camera *cam, int nv, const double *v, int nf,
                      const int32_t *f, uint8_t label, hs__synth_zbuf *zb);
/* Fill pixels that hit nothing with the plane n.X = d (n unit, d > 0). */
void hs__synth_wall(const hs__synth_camera *cam, const double plane[4], hs__synth_zbuf *zb);

/* The sensor model. */
typedef struct hs__synth_sensor {
    int clean;           /* 1: only quantization */
    double depth_noise;  /* multiplier of the axial noise */
    double depth_scale;  /* metres per unit (0.001) */
} hs__synth_sensor;

/* Axial noise sigma (m) at depth z (m) and incidence angle theta (rad),
 * before the depth_noise multiplier: Nguyen, Izadi & Lovell 2012. */
double hs__synth_sigma_z(double z, double theta);
/* Turn the ray-cast buffer into the sensor's uint16 image (w*h). */
void hs__synth_sensor_apply(const hs__synth_camera *cam, const hs__synth_sensor *s,
                            const hs__synth_zbuf *zb, hs__rng *r, uint16_t *out);

/* ---- writing (synth_write.c) ---------------------------------------------- */

/* Every writer goes through "<path>.tmp" and rename; HS_ERR_IO names path. */
hs_status hs__synth_write_png16(const char *path, int w, int h, const uint16_t *px);
/* Binary little-endian PLY triangle mesh (float x y z; uchar/int faces). */
hs_status hs__synth_write_ply_mesh(const char *path, int nv, const double *v, int nf,
                                   const int32_t *f);
/* Binary little-endian PLY point cloud (float x y z nx ny nz). */
hs_status hs__synth_write_ply_points(const char *path, size_t n, const double *p, const double *nrm);
/* A jansson value (json_t *), dumped with 2-space indentation. */
hs_status hs__synth_write_json(const char *path, const void *json);

#ifdef __cplusplus
}
#endif
#endif
