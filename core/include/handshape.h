/*
 * handshape.h — the one public header of libhandshape.
 *
 * handshape learns a morphable model of the human hand from depth images
 * (Khamis et al., CVPR 2015), fits it to a new user and exports a rigged hand.
 * This header is the whole C API: the CLI and the Blender add-on are thin
 * clients of it and nothing else.
 *
 * Conventions (they hold for every function below unless its comment says
 * otherwise):
 *
 *  - Every function that can fail returns an hs_status. HS_OK is 0. On any
 *    other status, hs_last_error() returns a message that says what was wrong
 *    and where (argument, file, field, value). Output arguments are left
 *    untouched on failure unless stated.
 *  - The error message is thread-local: read it from the thread that made the
 *    failing call, before that thread calls the library again.
 *  - Handles are opaque. What hs_*_create / hs_*_load returns, the caller owns
 *    and releases with the matching hs_*_destroy; destroy(NULL) is a no-op.
 *  - Arrays are flat, row-major, caller-allocated and sized by the caller;
 *    every array argument comes with its element count so the library can
 *    check it (HS_ERR_BUFFER_TOO_SMALL names the size that is needed). Points
 *    are 3 consecutive doubles (x, y, z), metres.
 *  - Threading: functions taking a `const` handle may be called concurrently
 *    on the same handle; a non-const handle must not be used by two threads
 *    at once. Different handles are independent. The library keeps no global
 *    mutable state, never prints, never exits or aborts on input it is given.
 *  - Coordinates: the model's frame is right-handed, metres. In the rest pose
 *    the right hand lies flat, palm down: +Y runs from the wrist towards the
 *    middle fingertip, +Z out of the back of the hand (dorsal), so the thumb
 *    is on the -X side. The wrist joint is at the origin.
 */
#ifndef HANDSHAPE_H
#define HANDSHAPE_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#if defined(_WIN32)
#define HS_API __declspec(dllexport)
#else
#define HS_API __attribute__((visibility("default")))
#endif

/* ------------------------------------------------------------------------ */
/* Version                                                                   */
/* ------------------------------------------------------------------------ */

#define HS_VERSION_MAJOR 0
#define HS_VERSION_MINOR 1
#define HS_VERSION_PATCH 0
/* MAJOR*10000 + MINOR*100 + PATCH; compare with hs_version() at run time to
 * detect a library built from other sources than the header in use. */
#define HS_VERSION (HS_VERSION_MAJOR * 10000 + HS_VERSION_MINOR * 100 + HS_VERSION_PATCH)

/* The version the library was built as (HS_VERSION of its sources). */
HS_API int hs_version(void);
/* "MAJOR.MINOR.PATCH" of the library; static storage, never NULL. */
HS_API const char *hs_version_string(void);

/* ------------------------------------------------------------------------ */
/* Status and errors                                                         */
/* ------------------------------------------------------------------------ */

typedef enum hs_status {
    HS_OK = 0,
    HS_ERR_INVALID_ARGUMENT = 1, /* NULL where a value is needed, wrong count, NaN */
    HS_ERR_OUT_OF_RANGE = 2,     /* an index or value outside what is allowed */
    HS_ERR_BUFFER_TOO_SMALL = 3, /* a caller buffer is smaller than needed */
    HS_ERR_NO_MEMORY = 4,        /* an allocation failed or would be too large */
    HS_ERR_IO = 5,               /* a file could not be read or written */
    HS_ERR_FORMAT = 6,           /* a file's content is malformed */
    HS_ERR_UNSUPPORTED = 7,      /* well-formed, but not something we handle */
    HS_ERR_NUMERIC = 8,          /* a computation met a degenerate case */
    HS_ERR_CANCELLED = 9,        /* the progress callback asked to stop */
    HS_ERR_INTERNAL = 10         /* a bug in handshape: please report it */
} hs_status;

/* Short English name of a status ("invalid argument", ...); static storage,
 * never NULL (unknown codes give "unknown status"). */
HS_API const char *hs_status_str(hs_status status);

/* The message of the last failing call made on this thread, or "" if none.
 * Valid until this thread's next call into the library. */
HS_API const char *hs_last_error(void);

/* ------------------------------------------------------------------------ */
/* Progress and cancellation of long calls                                   */
/* ------------------------------------------------------------------------ */

/* What a long call (synthesis, learning, fitting) reports as it goes. */
typedef struct hs_progress {
    const char *stage;   /* what is running: "synth", "pose fit", "joint fit", ... */
    int stage_index;     /* 0-based index of the stage, */
    int num_stages;      /* of this many */
    int step, total;     /* items or iterations done in this stage, of `total` (0: unknown) */
    double cost;         /* the current energy where there is one, else 0 */
    double elapsed;      /* seconds since the call started */
    const char *what;    /* the current item ("subject_003/frame_01"), or "" */
} hs_progress;

/* A progress callback: called on the thread that made the call, with
 * pointers valid only during the callback. Return non-zero to cancel: the
 * call stops cleanly at the next safe point with HS_ERR_CANCELLED (what it
 * had written or computed so far stays consistent, as each function says). */
typedef int (*hs_progress_fn)(void *user, const hs_progress *progress);

/* ------------------------------------------------------------------------ */
/* Model: topology, skeleton, shape basis, skinning, pose degrees of freedom */
/* ------------------------------------------------------------------------ */

/* A hand model. The bare template is a model with K = 1 shape component:
 * V_1 = the template's neutral vertices, L_1 = its joint locations.
 * V(beta) = sum_k beta_k V_k, L(beta) = sum_k beta_k L_k. */
typedef struct hs_model hs_model;

/* Number of joints of every model: the 25 WebXR hand joints. */
#define HS_NUM_JOINTS 25
/* Maximum skinning influences per vertex. */
#define HS_MAX_INFLUENCES 4

/* Build the standard rigged template hand (a right hand): a triangle control
 * mesh, the 25-joint skeleton, skinning weights and the pose DOF table. The
 * result is deterministic: the same on every call and every machine.
 * *out receives a new model (K = 1) that the caller destroys. */
HS_API hs_status hs_model_create_template(hs_model **out);

/* Release a model. NULL is a no-op. */
HS_API void hs_model_destroy(hs_model *model);

/* Sizes. A NULL model gives 0. */
HS_API int hs_model_num_vertices(const hs_model *model);   /* M */
HS_API int hs_model_num_faces(const hs_model *model);      /* triangles */
HS_API int hs_model_num_joints(const hs_model *model);     /* 25 */
HS_API int hs_model_num_components(const hs_model *model); /* K */
HS_API int hs_model_num_pose_dofs(const hs_model *model);  /* length of theta */

/* Triangles as 3 vertex indices each, counter-clockwise seen from outside.
 * faces must hold 3 * num_faces int32. */
HS_API hs_status hs_model_get_faces(const hs_model *model, int32_t *faces, size_t faces_count);

/* Shape basis component k (0-based; k = 0 is the mean, whose beta is 1):
 * vertices (3*M doubles) and joint locations (3*25 doubles). Either output
 * may be NULL to skip it; a non-NULL one must have its full size. */
HS_API hs_status hs_model_get_basis(const hs_model *model, int k, double *vertices,
                                    size_t vertices_count, double *joints, size_t joints_count);

/* Skinning: for each vertex, HS_MAX_INFLUENCES joint indices and weights
 * (unused slots have weight 0 and joint 0). Either output may be NULL. */
HS_API hs_status hs_model_get_skinning(const hs_model *model, int32_t *joints, size_t joints_count,
                                       double *weights, size_t weights_count);

/* Joint j's WebXR name ("wrist", "index-finger-phalanx-proximal", ...) and
 * its parent (-1 for the wrist). Static storage. NULL / -2 if j is out of
 * range. */
HS_API const char *hs_joint_name(int j);
HS_API int hs_joint_parent(int j);
/* Index of a joint name, or -1. */
HS_API int hs_joint_index(const char *name);

/* Pose DOF d of the model: name (static storage while the model lives),
 * the joint it moves (-1 for the global translation / rotation DOFs) and its
 * limits (radians for rotations, metres for translations; -inf/+inf when
 * free). theta layout: [0..2] wrist translation (the wrist joint's position
 * in world coordinates), [3..5] global rotation as a rotation vector
 * (axis * angle, about the wrist), then the joint angles. */
HS_API hs_status hs_model_get_pose_dof(const hs_model *model, int d, const char **name,
                                       int *joint, double *lower, double *upper);

/* Pose the model: the neutral mesh V(beta) and skeleton L(beta), posed by
 * theta with linear blend skinning.
 *   beta: num_components values (beta[0] is normally 1, the mean);
 *   theta: num_pose_dofs values;
 *   vertices: 3*M doubles out (the posed control mesh);
 *   joints: 3*25 doubles out (posed joint positions), or NULL to skip.
 * theta values outside the limits are posed as given (limits are a prior
 * for fitting, not a clamp). Non-finite inputs are an error. */
HS_API hs_status hs_model_pose(const hs_model *model, const double *beta, size_t beta_count,
                               const double *theta, size_t theta_count, double *vertices,
                               size_t vertices_count, double *joints, size_t joints_count);

/* A named pose for hs_model_pose: theta (num_pose_dofs values out) with the
 * wrist at the origin, no global rotation and the joint angles of the preset,
 * within the model's joint limits. Presets: "rest" (all zero), "fist" (the
 * thumb across the index and middle fingers), "point" (the fist with the
 * index straight), "spread" (fingers fanned, thumb out); the exported hands'
 * preview animation goes rest -> fist -> spread -> rest. Unknown names are
 * HS_ERR_INVALID_ARGUMENT (the message lists the presets). */
HS_API hs_status hs_model_pose_preset(const hs_model *model, const char *name, double *theta,
                                      size_t theta_count);
/* Name of preset i (0, 1, ...), or NULL past the last one. Static storage. */
HS_API const char *hs_pose_preset_name(int i);

/* Inverse kinematics: the pose theta (num_pose_dofs values out) that puts
 * the joints of the shape beta closest to the given keypoints, within the
 * joint limits (soft). keypoints: 75 doubles (x, y, z per joint, joint
 * order, the model's or a camera's frame); present: 25 flags, non-zero for
 * the keypoints given (the wrist and at least 4 more are required; the values
 * of absent ones are ignored). keypoint_sigma: the keypoints' error against
 * the model's joints in metres: their noise and the mismatch between the
 * shape beta's skeleton and the hand's (0: for a hand tracker's ~10 mm
 * keypoints, 0.02 with a model's learned pose prior, which can absorb the
 * mismatch of its mean skeleton, else 0.01; chosen on validation subjects,
 * docs/learning.md). It weighs the pose prior (the model's learned
 * one, else one per joint angle centred in its range) against the
 * keypoints: pass a small value (1e-4) for exact keypoints. rms (may be NULL) receives the root-mean-square
 * keypoint error of the solution, metres. Deterministic; ~1 ms. */
HS_API hs_status hs_model_fit_keypoints(const hs_model *model, const double *beta, size_t beta_count,
                                        const double *keypoints, size_t keypoints_count,
                                        const int32_t *present, size_t present_count,
                                        double keypoint_sigma, double *theta, size_t theta_count,
                                        double *rms);

/* Write a triangle mesh to `path` as Wavefront OBJ (".obj") or ASCII PLY
 * (".ply"), chosen by the extension (case-insensitive). vertices holds
 * vertices_count doubles (3 per vertex), faces faces_count int32 (3 per
 * triangle, indices into the vertices). The file is written atomically: a
 * temporary file in the same folder, renamed over `path` when complete, so
 * an old file is never left half-overwritten. */
HS_API hs_status hs_mesh_write(const char *path, const double *vertices, size_t vertices_count,
                               const int32_t *faces, size_t faces_count);

/* ------------------------------------------------------------------------ */
/* Model files (.hsm)                                                        */
/* ------------------------------------------------------------------------ */

/* A model file holds everything a model is: topology, shape basis (K
 * components), skinning, rest frames, pose DOF table with limits, beta sigma
 * and metadata. Little-endian binary, versioned, with a 64-bit checksum and
 * a table of tagged sections (readers skip tags they do not know); the
 * layout is in docs/formats.md. Saving is deterministic: the same model
 * gives the same bytes on every run and machine, and save -> load -> save is
 * byte-identical. Files are at most 1 GiB; metadata at most 16 MiB. */

/* Save a model to `path`, atomically: the bytes go to a temporary file in
 * the same folder (path + ".tmp-<pid>-<n>"), which is flushed to disk and
 * renamed over `path`; on any failure it is removed and an existing file at
 * `path` is left untouched.
 * Errors: HS_ERR_INVALID_ARGUMENT (NULL/empty path, a model that is not a
 * live handle, metadata that is not a JSON object), HS_ERR_IO (the folder
 * does not exist or is not writable, the disk is full, `path` is a folder;
 * the message names the path and the system's reason), HS_ERR_NO_MEMORY.
 * Safe to call concurrently on the same const model (different paths). */
HS_API hs_status hs_model_save(const hs_model *model, const char *path);

/* Load a model saved by hs_model_save. *out receives a new model the caller
 * destroys. Every byte is validated before use, and nothing is allocated
 * before the sizes the file declares are checked against its length.
 * Errors: HS_ERR_IO (cannot open or read; names the path and the reason),
 * HS_ERR_FORMAT ("not a handshape model" for a wrong magic, "truncated",
 * "corrupt" for a checksum mismatch, a section out of bounds, overlapping,
 * duplicated or missing, a size that does not match its counts, invalid
 * content: the message names the path, section, field and value),
 * HS_ERR_OUT_OF_RANGE (a count beyond the library's limits: 200000
 * vertices, 64 components, 64 pose DOFs; an index or weight out of range),
 * HS_ERR_UNSUPPORTED (a format version newer than this library reads, or
 * unknown header flags), HS_ERR_NO_MEMORY. */
HS_API hs_status hs_model_load(const char *path, hs_model **out);

/* hs_model_save into a caller buffer. *size receives the file's size in
 * bytes, also on HS_ERR_BUFFER_TOO_SMALL; pass capacity 0 (buffer may then
 * be NULL) to ask for it. Writes nothing unless capacity >= *size. */
HS_API hs_status hs_model_save_memory(const hs_model *model, void *buffer, size_t capacity,
                                      size_t *size);

/* hs_model_load from `size` bytes at `data` (the whole file; trailing bytes
 * are an error). The data is not kept. Errors as hs_model_load, without
 * HS_ERR_IO; messages say "memory buffer" where a path would be. */
HS_API hs_status hs_model_load_memory(const void *data, size_t size, hs_model **out);

/* The spread (standard deviation over the training subjects) of each shape
 * coefficient beta_k: K values into sigma (count >= K), for +-3 sigma
 * inspection; 0 where unknown (the template, and k = 0, the mean). */
HS_API hs_status hs_model_get_beta_sigma(const hs_model *model, double *sigma, size_t count);

/* The learned pose prior (a Gaussian over the joint DOFs, pose DOFs 6 ..
 * num_pose_dofs - 1, from the training frames' fitted poses; fits use it in
 * place of the generic mid-range prior): the number of DOFs it covers, 0 if
 * the model has none (the template, and models from older files). */
HS_API int hs_model_pose_prior_dofs(const hs_model *model);
/* Its mean (n values, radians) and covariance (n * n, row-major), n =
 * hs_model_pose_prior_dofs; either output may be NULL. HS_ERR_OUT_OF_RANGE
 * if the model has no pose prior. */
HS_API hs_status hs_model_get_pose_prior(const hs_model *model, double *mean, size_t mean_count, double *cov,
                                         size_t cov_count);

/* The model's metadata (training provenance): JSON object text, or "" if
 * it has none (or model is NULL / not a live model). Owned by the model,
 * valid while it lives. */
HS_API const char *hs_model_metadata(const hs_model *model);

/* A model with a learned shape basis on a template's rig: the topology,
 * skinning weights and pose DOF table of `tmpl`, and K components given as
 * vertices (K * 3 * num_vertices(tmpl) doubles: V_1 .. V_K, V_1 the mean)
 * and joints (K * 75 doubles: L_1 .. L_K). The joints' rest frames are
 * derived from the new mean skeleton L_1, as for the template.
 * beta_sigma (K values, >= 0) may be NULL (all 0); metadata (a JSON object
 * text, <= 16 MiB) may be NULL or "". Everything is copied; *out receives a
 * new model the caller destroys.
 * Errors: HS_ERR_INVALID_ARGUMENT (NULL arrays, wrong counts, non-finite
 * values, metadata that is not a JSON object), HS_ERR_OUT_OF_RANGE (K
 * outside [1, 64], a negative sigma), HS_ERR_NO_MEMORY. */
HS_API hs_status hs_model_create_from_basis(const hs_model *tmpl, int K, const double *vertices,
                                            size_t vertices_count, const double *joints,
                                            size_t joints_count, const double *beta_sigma,
                                            size_t sigma_count, const char *metadata,
                                            hs_model **out);

/* ------------------------------------------------------------------------ */
/* Export: personalized rigged hand and model inspection (glTF 2.0)          */
/* ------------------------------------------------------------------------ */

/* What the exported files hold (design §5; docs/export.md):
 *  - glTF 2.0, metres. Frame: (x, y, z)_glTF = (x, z, -y)_model (a rotation
 *    of -90 degrees about X). The right hand lies as a WebXR user holds it
 *    out in front: palm down, fingers towards -Z, back of the hand +Y (up),
 *    thumb on -X, wrist joint at the origin.
 *  - One mesh "hand": the neutral surface V(beta) refined by `level` uniform
 *    Loop subdivisions and pushed to the limit, so every exported vertex lies
 *    on the model's limit surface (the surface of hs_surface); area-weighted
 *    smooth normals; JOINTS_0 (unsigned byte) / WEIGHTS_0 (float): the
 *    model's skinning weights carried through the same subdivision rules,
 *    then the 4 largest, renormalized (unused slots joint 0, weight 0); a
 *    skin-toned PBR material (base colour 0.80 0.60 0.50, metallic 0,
 *    roughness 0.6).
 *  - 25 joint nodes named as WebXR ("wrist" ... "pinky-finger-tip", the
 *    order of hs_joint_name, also the skin's joint order) in the skeleton's
 *    hierarchy (wrist the root); each oriented as WebXR orients joints:
 *    local -Z along its bone towards the fingertip (tips continue their
 *    last bone; the wrist points along the middle metacarpal), +Y towards the
 *    back of the hand: the model's rest frames, turned by the smallest
 *    rotation that aligns them with the bones of L(beta). Translations are
 *    relative to the parent. A skin with inverse bind matrices, skeleton =
 *    wrist. The mesh node is a scene root without transform.
 *  - animation = 1: "open-fist-spread", 3 s (open 0 s, fist 1 s, spread
 *    2 s, open 3 s; 10 keys per second, LINEAR rotation channels on the
 *    joints that have pose DOFs), the model's own forward kinematics of
 *    the presets "rest", "fist" and "spread" (hs_model_pose_preset).
 *  - Morph targets: for each shape mode k = 2..K (1-based; k = 1 is the
 *    mean), "mode_k_+3sigma" and "mode_k_-3sigma": POSITION deltas of
 *    +-3 sigma_k V_k refined like the mesh (weights 0; names in
 *    mesh.extras.targetNames). A mode without a known sigma (sigma_k = 0,
 *    hs_model_get_beta_sigma) gets +-1 V_k, named "mode_k_+1" / "mode_k_-1".
 *  - .glb: one binary file. .gltf: one JSON file, the buffer embedded as a
 *    base64 data URI (no side files).
 * Files are written atomically (a temporary file path + ".tmp-<pid>-<n>"
 * in the same folder, flushed and renamed over `path`; on failure it is
 * removed and an existing file at `path` is left untouched). They validate
 * with 0 errors and 0 warnings in the Khronos glTF validator and import in
 * Blender's glTF importer as an armature with 25 bones driving the mesh. */

/* Subdivision levels (hs_export_options.level). */
#define HS_EXPORT_LEVEL_DEFAULT 0  /* = 2 */
#define HS_EXPORT_LEVEL_CONTROL -1 /* level 0: the control mesh, pushed to its limit positions */
#define HS_EXPORT_MAX_LEVEL 4

typedef enum hs_export_format {
    HS_EXPORT_FORMAT_AUTO = 0, /* from the extension of path: ".glb" or ".gltf" (case-insensitive) */
    HS_EXPORT_FORMAT_GLB = 1,  /* binary glTF, whatever the extension */
    HS_EXPORT_FORMAT_GLTF = 2  /* JSON glTF with the buffer embedded, whatever the extension */
} hs_export_format;

/* Options of hs_export_hand / hs_export_model. Zero-initialize, then set
 * size: every 0 field means its default; a NULL options pointer means all
 * defaults. */
typedef struct hs_export_options {
    uint32_t size;     /* sizeof(hs_export_options); smaller is HS_ERR_INVALID_ARGUMENT */
    int level;         /* Loop subdivision levels 1..HS_EXPORT_MAX_LEVEL; 0: the default, 2;
                          HS_EXPORT_LEVEL_CONTROL (-1): none (the control mesh at its limit) */
    int animation;     /* 1: add the preview animation open -> fist -> spread (3 s); 0 or 1 */
    int morph_targets; /* 1: the shape modes as morph targets (hs_export_hand; hs_export_model
                          always has them); 0 or 1 */
    int format;        /* hs_export_format (0: from the extension) */
} hs_export_options;

/* Export the personalized hand of shape beta (num_components values,
 * beta[0] normally 1) as a rigged, skinned glTF file at `path`: the neutral
 * mesh V(beta) and skeleton L(beta), as described above. opt may be NULL.
 * Errors: HS_ERR_INVALID_ARGUMENT (NULL model / beta / path, a model that is
 * not live, beta_count != K, non-finite beta, opt->size too small, an
 * extension other than .glb / .gltf with format 0), HS_ERR_OUT_OF_RANGE
 * (level outside [-1, 4], animation / morph_targets not 0 or 1, an unknown
 * format), HS_ERR_IO (the folder does not exist or is not writable, `path`
 * is a folder: names the path and the system's reason), HS_ERR_NO_MEMORY.
 * About 25 ms at level 2 for the 1035-vertex template (fsync included). Safe to call concurrently
 * on the same const model (different paths). */
HS_API hs_status hs_export_hand(const hs_model *model, const double *beta, size_t beta_count,
                                const hs_export_options *opt, const char *path);

/* Export the model for inspection: the mean hand (beta = 1, 0, ..., 0),
 * rigged as hs_export_hand, with every shape mode as a pair of morph targets
 * "mode_k_+3sigma" / "mode_k_-3sigma" (weights 0; a K = 1 model has none).
 * opt->morph_targets is ignored; level, animation and format apply.
 * Errors as hs_export_hand. */
HS_API hs_status hs_export_model(const hs_model *model, const hs_export_options *opt, const char *path);

/* ------------------------------------------------------------------------ */
/* Limit surface                                                             */
/* ------------------------------------------------------------------------ */

/* The Loop subdivision limit surface of a model's control mesh topology, for
 * any control-point positions (the neutral mesh, a posed mesh, ...).
 * A surface coordinate is (face, a, b): triangle index and the coordinates
 * in its parameter domain, (0,0) at its first vertex, (1,0) at its second,
 * (0,1) at its third, a >= 0, b >= 0, a + b <= 1.
 * Built once per topology (tens of ms for 1000 vertices); evaluation is
 * thread-safe on a const handle. */
typedef struct hs_surface hs_surface;

/* Build the limit surface evaluator for the model's topology. The surface
 * does not keep a reference to the model. */
HS_API hs_status hs_surface_create(const hs_model *model, hs_surface **out);
HS_API void hs_surface_destroy(hs_surface *surface);

/* Largest number of control points any one surface stencil uses. */
HS_API int hs_surface_max_stencil_size(const hs_surface *surface);

/* Stencil of the limit point at (face, a, b): the control-point indices and
 * the weights of the point and of its derivatives in a and b, so that
 * S = sum_i w[i] P[idx[i]], dS/da = sum_i wa[i] P[idx[i]], ...
 * Arrays hold capacity entries (hs_surface_max_stencil_size is enough);
 * *count receives the number used. wa / wb may be NULL. */
HS_API hs_status hs_surface_stencil(const hs_surface *surface, int32_t face, double a, double b,
                                    size_t capacity, int32_t *indices, double *w, double *wa,
                                    double *wb, size_t *count);

/* Evaluate n limit points for control points P (3*M doubles):
 * coordinates are faces[n] and ab[2n]; outputs are 3n doubles each:
 * position, dS/da, dS/db (the derivative outputs may be NULL). */
HS_API hs_status hs_surface_evaluate(const hs_surface *surface, const double *control_points,
                                     size_t control_count, size_t n, const int32_t *faces,
                                     const double *ab, double *positions, double *d_da,
                                     double *d_db);

/* Walk n surface coordinates in place by steps (2n doubles, in each start
 * face's (a, b) parameters). A step that leaves its triangle continues in the
 * neighbour across the crossed edge with the rest of the step, turned so that
 * its direction on the surface is kept (the tangent planes of the limit
 * surface agree along the edge). A step stops at a boundary (the wrist
 * opening), and after 256 edge crossings. The control points define the
 * surface on which directions are kept. Steps must be finite; every
 * coordinate stays valid. */
HS_API hs_status hs_surface_walk(const hs_surface *surface, const double *control_points,
                                 size_t control_count, size_t n, int32_t *faces, double *ab,
                                 const double *steps);

/* Dense uniform sample of the surface: each face is split into
 * density*density sub-triangles of its parameter domain (1 <= density <=
 * 1024), and one sample is taken at each one's centroid; samples come face
 * by face. Normals are (dS/da x dS/db) normalized, outward for
 * counter-clockwise faces. Outputs hold capacity samples: faces,
 * ab (2 per sample), positions and unit normals (3 per sample; normals may
 * be NULL). *count receives num_faces * density^2; if that exceeds
 * capacity, nothing is written and HS_ERR_BUFFER_TOO_SMALL is returned (pass
 * capacity 0 to ask for the count). */
HS_API hs_status hs_surface_sample(const hs_surface *surface, const double *control_points,
                                   size_t control_count, int density, size_t capacity,
                                   int32_t *faces, double *ab, double *positions,
                                   double *normals, size_t *count);

/* ------------------------------------------------------------------------ */
/* Closest points                                                            */
/* ------------------------------------------------------------------------ */

/* A spatial index (k-d tree) over a dense sample of one limit surface (the
 * surface at given control points), answering closest-point queries. */
typedef struct hs_closest hs_closest;

/* Index the surface at control_points, sampled with `density` as in
 * hs_surface_sample (4 to 8 is typical; 1 to 64 is accepted). The control
 * points are copied; the index keeps a pointer to `surface` (for refine),
 * so destroy the index before the surface. */
HS_API hs_status hs_closest_create(const hs_surface *surface, const double *control_points,
                                   size_t control_count, int density, hs_closest **out);
HS_API void hs_closest_destroy(hs_closest *index);

/* For n query points (3n doubles), the closest sample's surface coordinate
 * (faces[n], ab[2n]), position (3n, may be NULL) and distance (n, may be NULL).
 * If refine is non-zero, each result is then moved to the local closest point
 * of the true limit surface by up to 10 Newton / Gauss-Newton steps with
 * surface walking; a refined result is never farther than the sample. Points
 * must be finite. */
HS_API hs_status hs_closest_query(const hs_closest *index, size_t n, const double *points,
                                  int refine, int32_t *faces, double *ab, double *positions,
                                  double *distances);

/* ------------------------------------------------------------------------ */
/* Synthetic data                                                            */
/* ------------------------------------------------------------------------ */

/* A synthetic population of depth scans with ground truth, in the dataset
 * layout of the Scans section below (so hs_dataset_open / hs_scan_load read
 * it as they read real data).
 *
 * Subjects: the template's surface refined by two uniform Loop subdivisions
 * (about 16 times denser than the model's control mesh) and deformed
 * non-linearly per subject: hand length 15.5-20.5 cm, per-bone length
 * ratios, finger width and thickness scaled radially about each bone and
 * varying along it, palm width (different at wrist and knuckles) and
 * thickness (dorsal and palmar apart), Gaussian knuckle bumps of
 * subject-specific height and width, fingertip pad fullness. Joints move
 * with the bones. Poses: open, spread, fist, pinch, pointing, relaxed
 * half-curl, thumbs-up with correlated finger joints, within the DOF
 * limits; the camera sees the palm, the back or a side; the hand is
 * 0.3-0.7 m away and inside the image. Depth: exact ray casting of the
 * posed true surface plus a 15 cm forearm (not part of the true surface)
 * and a wall 1.0-1.5 m away, then a Kinect-class sensor model: axial noise
 * sigma = 1.2 mm + 1.9 mm (z/m - 0.4)^2 growing past 70 degrees incidence
 * (Nguyen et al. 2012) times depth_noise, dropouts at grazing angles and
 * silhouettes, flying pixels between hand and wall, small holes, 1 mm
 * quantization.
 *
 * Output: folder/synth.json (the options and counts: the recipe), and for
 * each subject folder/subject_XXX/ (XXX = first_subject + s, 3 digits or
 * more) holding neutral_true.ply (the subject's neutral true surface, model
 * frame, binary PLY) and per frame frame_YY.json + frame_YY.png (16-bit
 * depth, depth_scale 0.001, 0 = no data) or, with full_visibility,
 * frame_YY.ply (points with normals over the whole posed true surface) +
 * frame_YY_true.ply (the posed true surface, camera frame, hand only). The
 * sidecar has "init": {"keypoints": {all 25 joints, noisy, camera frame}}
 * and "ground_truth": {"pose": {"theta"}, "keypoints" (exact), "surface",
 * "neutral_surface", "neutral_joints", "subject_params", "hand_length",
 * "camera_from_model", "mirrored", "forearm", "background", "sensor", ...}:
 * theta is the template model's pose vector for the subject's
 * neutral_joints, already in camera coordinates (theta[0..2] the wrist,
 * theta[3..5] the model-to-camera rotation; for a left hand in the mirrored,
 * right-hand frame hs_scan_load uses); "keypoints" are the exact posed
 * joints (camera frame); "surface" names frame_YY_true.ply; "neutral_surface"
 * "neutral_true.ply" (right-hand model frame; the same vertex count and
 * triangles for every subject, so vertices correspond); camera_from_model
 * holds "rotation" (9, row-major), "translation" (3) and "matrix" (4x4,
 * 16 row-major; includes the X mirror of a left hand).
 *
 * Every file is written atomically (temporary file + rename), and a frame's
 * sidecar last, so a frame is either complete or absent. The same options
 * give byte-identical files on every run and machine. Existing files of
 * the same names are replaced; others are left alone. */
typedef struct hs_synth_options {
    uint32_t size;              /* sizeof(hs_synth_options); smaller is HS_ERR_INVALID_ARGUMENT */
    uint64_t seed;              /* 0: 1 */
    int subjects;               /* 0: 20; 1..10000 */
    int frames_per_subject;     /* 0: 5; 1..1000 */
    int width, height;          /* pixels (0: 640 x 480); 16..8192 */
    double fx, fy;              /* pixels (0: 475); > 0 */
    double cx, cy;              /* pixels (0: the image centre, (width-1)/2, (height-1)/2) */
    double depth_noise;         /* multiplier of the axial noise model (0: 1 = Kinect-class); >= 0 */
    double keypoint_noise;      /* sigma per axis of init.keypoints, metres (0: 0.010; < 0: exact) */
    int clean;                  /* 1: no sensor noise, dropouts, holes or flying pixels (only the
                                   1 mm quantization) */
    int full_visibility;        /* 1: the paper's complete-data case: frame_YY.ply points sampled
                                   over the whole posed true surface instead of a depth image */
    int full_points;            /* points per full-visibility frame (0: 20000); 100..1000000 */
    int left_fraction_percent;  /* share of left-hand (mirrored) subjects, 0..100 (0: none) */
    int first_subject;          /* index of the first subject (>= 0): populations with different
                                   first_subject and the same seed are disjoint when their index
                                   ranges do not overlap */
    int no_forearm;             /* 1: do not render the forearm */
    int no_wall;                /* 1: empty background (0 = no data) instead of a wall */
    int keypoint_outlier_percent; /* share of init.keypoints, 0..100, given a gross error as a tracker
                                   that loses a finger does: moved 30-60 mm in a random direction on
                                   top of keypoint_noise (0: none; ground_truth.keypoint_outliers
                                   lists them) */
    int skin_smoothing;         /* passes of neighbour averaging of the true hands' skinning weights
                                   on the template's control mesh, 0..50 (0: the template's own):
                                   hands that bend more softly across their joints than the
                                   template's weights do, for measuring what learning the weights
                                   (hs_learn_options.learn_weights) recovers */
    double view_spread_deg;     /* azimuths (about the finger axis) each subject is seen from, degrees,
                                   0..360 (0: 360, any): with less, each subject gets a random direction
                                   of its own (palm, back, a side) and its frames are seen from within
                                   +-view_spread_deg/2 of it, so each hand's other side is never seen:
                                   training data where completing each subject alone fails */
    int factored_shapes;        /* 1: the subjects' shapes vary along six shared factors (breadth,
                                   thickness, palm length, finger length, knuckle height, fingertip
                                   fullness) and the hand length, each shape parameter's own deviation
                                   scaled by shape_detail: a population about as low-dimensional as a
                                   K-component model. 0 (default): every parameter (~150: each bone's
                                   length, widths, thicknesses) drawn on its own */
    double shape_detail;        /* with factored_shapes: 0..1, the scale of each parameter's own
                                   deviation (0: none; 1: as wide as in the default population); must
                                   be 0 without factored_shapes */
} hs_synth_options;


/* Generate a synthetic dataset into `folder` (created if missing; its
 * parent must exist). opt may be NULL (all defaults). progress may be NULL;
 * it is called before each frame (step = frames done) and once at the end
 * (step = total).
 * Errors: HS_ERR_INVALID_ARGUMENT (NULL folder, opt->size too small),
 * HS_ERR_OUT_OF_RANGE (an option outside its range; the message names it),
 * HS_ERR_IO (a folder or file cannot be created or written; names the path),
 * HS_ERR_CANCELLED (the progress callback returned non-zero; frames written
 * so far are complete), HS_ERR_NO_MEMORY. About 30 ms per frame on one
 * core (depth frames). Not thread-safe for one folder; independent folders
 * may be generated concurrently. */
HS_API hs_status hs_synth_dataset(const char *folder, const hs_synth_options *opt,
                                  hs_progress_fn progress, void *user);

/* ------------------------------------------------------------------------ */
/* Scans: depth frames in                                                    */
/* ------------------------------------------------------------------------ */

/* One depth frame, loaded and preprocessed: points (and unit normals) in
 * camera coordinates plus the frame's metadata and rough initialization.
 *
 * A frame is a JSON sidecar NAME.json (format "handshape.scan/1", design
 * §5; fields listed below) with either a 16-bit greyscale depth PNG (default
 * NAME.png; value * depth_scale = metres along the optical axis, 0 = no
 * data) and an optional 8-bit mask (default NAME_mask.png if that file
 * exists; non-zero = hand), or "points": a PLY point cloud (ascii or
 * binary_little_endian; camera coordinates, metres). Referenced files are
 * resolved relative to the sidecar's folder.
 *
 * Sidecar fields: "format" (required), "intrinsics" {width, height (1..8192),
 * fx, fy (> 0), cx, cy} (required for depth images), "depth_scale" (metres per
 * unit, (0, 1], required for depth images), "hand" ("right" | "left"),
 * "subject" (1..63 characters), optional "depth" / "mask" / "points" (paths),
 * optional "init": {"keypoints": {"<WebXR joint>": [x, y, z], ...}} (camera
 * frame, metres; the wrist and at least 4 more joints) and/or {"pose":
 * {"theta": [...]}}, optional "ground_truth": {...} (kept, not interpreted).
 * Duplicate keys are an error.
 *
 * Camera frame: OpenCV — x right, y down, z forward, metres. A pixel (u, v)
 * (column, row; pixel centres at integer coordinates) with depth z
 * back-projects to X = (u - cx) z / fx, Y = (v - cy) z / fy, Z = z.
 *
 * Left hands: the model is a right hand, so a "hand": "left" frame is
 * mirrored into the right-hand frame by negating camera X of its points,
 * normals and keypoints (info.is_left = 1). To bring results back to the
 * camera, negate X again (a mirrored model is a left hand).
 *
 * Preprocessing, in this order (hs_scan_options tunes it):
 *  1. back-projection of every pixel with depth in [depth_min, depth_max];
 *  2. segmentation: the mask if there is one; otherwise the depth range and,
 *     with keypoints, depth within [min keypoint z - band, max + band],
 *     distance <= radius from the keypoints' centroid, and at most 2.5 cm
 *     behind the wrist (the plane through the wrist keypoint whose normal
 *     points to the other keypoints' centroid: the forearm is cut off), then
 *     the largest 4-connected component of the image grid. A frame whose
 *     only init is a pose (of the template's DOF count) is segmented the
 *     same way around the template skeleton's joints in that pose;
 *  3. flying-pixel removal: a pixel with fewer than 3 of its 8 neighbours
 *     continuous with it (|dz| <= 3 z/f + 2 depth_scale + 2 mm) is dropped;
 *  4. outlier removal: a point with fewer than 4 neighbours within about
 *     2.5 pixel footprints (image frames) or within 1 cm (PLY) is dropped;
 *  5. subsampling to at most max_points points spread evenly over the
 *     surface (a voxel grid, each cell's point nearest its centre, then
 *     farthest-point sampling; image frames are placed in the grid at the
 *     median depth of their 8 neighbours, PLY points at the mean of the
 *     points within 3 mm, so that the choice does not prefer the points
 *     the sensor's noise moved; the points keep their own positions;
 *     deterministic: the same input gives the same points on every run and
 *     machine);
 *  6. normals: PCA of the 5x5 pixel neighbourhood (image frames) or of the
 *     nearest neighbours within 1 cm (PLY frames without normals), oriented
 *     towards the camera; PLY normals, when given, are normalized and kept.
 * PLY frames skip step 3 and the connected-component part of step 2. */
typedef struct hs_scan hs_scan;

/* Options of hs_scan_load. Zero-initialize, then set size; every 0 field
 * means its default. */
typedef struct hs_scan_options {
    uint32_t size;    /* sizeof(hs_scan_options); smaller is HS_ERR_INVALID_ARGUMENT */
    int max_points;   /* at most this many points (0: 1000); >= 0 */
    double depth_min; /* metres (0: 0.1) */
    double depth_max; /* metres (0: 2.0); must exceed depth_min */
    double band;      /* depth band around the keypoints' depth range, m (0: 0.10) */
    double radius;    /* 3D radius around the keypoints' centroid, m (0: 0.15) */
    int keep_all;     /* 1: only steps 1 and 6 (raw back-projection, mask and
                         keypoints ignored, no removal, no subsampling) */
} hs_scan_options;

/* What a frame is. */
typedef struct hs_scan_info {
    int width, height;        /* intrinsics (0 if a PLY frame's sidecar has none) */
    double fx, fy, cx, cy;    /* pixels (0 if absent) */
    double depth_scale;       /* metres per depth unit (0 for a PLY frame without one) */
    int is_left;              /* 1: a left hand, mirrored into the right-hand frame */
    int from_points;          /* 1: the frame is a PLY point cloud */
    char subject[64];         /* "subject", NUL-terminated */
    int has_keypoints;        /* init.keypoints given */
    int num_keypoints;        /* how many of the 25 joints it gives */
    int has_pose;             /* init.pose given */
    int has_ground_truth;     /* "ground_truth" present (synthetic frames) */
    int has_mask;             /* a mask image was used */
    size_t num_pose_values;   /* length of init.pose.theta */
    size_t num_raw_points;    /* valid depth pixels / PLY vertices before preprocessing */
    size_t num_points;        /* points after preprocessing (hs_scan_num_points) */
} hs_scan_info;

/* Load and preprocess one frame from its JSON sidecar. opt may be NULL
 * (defaults). *out receives a new scan the caller destroys.
 * Errors: HS_ERR_IO (a file is missing or unreadable; names the path),
 * HS_ERR_FORMAT (malformed JSON / PNG / PLY, a missing or mistyped field; the
 * message names file, field and value), HS_ERR_OUT_OF_RANGE (a value outside
 * its range, e.g. fx <= 0, width > 8192), HS_ERR_UNSUPPORTED (a PNG that is
 * not 16-bit grey, a big-endian PLY), HS_ERR_NUMERIC (no valid points left:
 * "empty frame"), HS_ERR_NO_MEMORY. */
HS_API hs_status hs_scan_load(const char *json_path, const hs_scan_options *opt, hs_scan **out);

/* Release a scan. NULL is a no-op. */
HS_API void hs_scan_destroy(hs_scan *scan);

/* Number of preprocessed points (0 for NULL). */
HS_API size_t hs_scan_num_points(const hs_scan *scan);

/* The points (3n doubles) and unit normals (3n doubles, oriented towards the
 * camera), n = hs_scan_num_points. Either output may be NULL to skip it; a
 * non-NULL one must hold 3n values (HS_ERR_BUFFER_TOO_SMALL otherwise). */
HS_API hs_status hs_scan_get_points(const hs_scan *scan, double *points, size_t points_count,
                                    double *normals, size_t normals_count);

/* The frame's metadata. */
HS_API hs_status hs_scan_get_info(const hs_scan *scan, hs_scan_info *info);

/* The initialization keypoints: xyz holds 3*25 doubles (joint order of
 * hs_joint_name, camera frame, mirrored like the points for a left hand),
 * present 25 flags (1 = given). Joints not given are 0 with present 0; a
 * frame without keypoints gives all-zero flags (still HS_OK). Either output
 * may be NULL. */
HS_API hs_status hs_scan_get_keypoints(const hs_scan *scan, double *xyz, size_t xyz_count,
                                       int32_t *present, size_t present_count);

/* The initialization pose "init": {"pose": {"theta": [...]}}: the values of
 * theta in the model's pose vector layout (hs_model_get_pose_dof: [0..2]
 * wrist translation, [3..5] global rotation vector, then joint angles),
 * taken as written: it is already in the model's (right-hand) frame, so no
 * mirroring is applied to it. theta must hold info.num_pose_values values.
 * HS_ERR_OUT_OF_RANGE if the frame has no init pose. */
HS_API hs_status hs_scan_get_init_pose(const hs_scan *scan, double *theta, size_t theta_count);

/* A dataset: a folder with one sub-folder per subject, each holding that
 * subject's frames (NAME.json with NAME.png or a PLY). Opening lists it
 * without loading anything: subjects are the sub-folders that hold at least
 * one *.json, sorted by name (byte order); frames are their *.json files,
 * sorted. Names starting with '.' are skipped; files in the top folder are
 * ignored. */
typedef struct hs_dataset hs_dataset;

/* List a dataset. HS_ERR_IO if the folder cannot be read, HS_ERR_FORMAT if it
 * holds no subject with frames. */
HS_API hs_status hs_dataset_open(const char *folder, hs_dataset **out);
/* Release a dataset. NULL is a no-op. */
HS_API void hs_dataset_destroy(hs_dataset *ds);
/* Number of subjects (0 for NULL). */
HS_API int hs_dataset_num_subjects(const hs_dataset *ds);
/* Number of frames of a subject (0 for NULL or an index out of range). */
HS_API int hs_dataset_num_frames(const hs_dataset *ds, int subject);
/* A subject's folder name (NULL for NULL or an index out of range); valid
 * while the dataset lives. */
HS_API const char *hs_dataset_subject_name(const hs_dataset *ds, int subject);
/* A frame's sidecar path (folder/subject/NAME.json), for hs_scan_load; NULL
 * for NULL or an index out of range; valid while the dataset lives. */
HS_API const char *hs_dataset_frame_path(const hs_dataset *ds, int subject, int frame);

/* ------------------------------------------------------------------------ */
/* Learning                                                                  */
/* ------------------------------------------------------------------------ */

/* How a model is learned from a dataset. */
typedef enum hs_learn_method {
    HS_LEARN_JOINT = 0,   /* the paper's: one robust energy over all scans, all unknowns jointly */
    HS_LEARN_PCA = 1,     /* baseline: complete each subject separately, then PCA */
    HS_LEARN_TEMPLATE = 2 /* baseline: the template alone, with a global scale (K = 2) */
} hs_learn_method;

/* Options of hs_learn. Zero-initialize, set size; 0 means the default. */
typedef struct hs_learn_options {
    uint32_t size;       /* sizeof(hs_learn_options) */
    int components;      /* K, including the mean (0: 6), 1..64 */
    int method;          /* hs_learn_method (0: joint) */
    int max_points;      /* points per frame after preprocessing (0: 1000) */
    int iterations;      /* Levenberg-Marquardt iterations per round (0: 10) */
    int rounds;          /* rounds of the joint stage, correspondences re-anchored between (0: 1) */
    double robust_scale; /* metres: scale of the Cauchy kernel on point distances (0: 0.0025);
                            the first pass, from the template, runs at twice it */
    int learn_weights;   /* 1: learn the skinning weights too, held near the template's (0: keep
                            the template's; on the synthetic populations, also on hands skinned
                            otherwise, learning them did not help: docs/learning.md "Skin weights") */
    double smoothness;   /* multiplies the weights of the shape regularizers; 0: chosen from
                            the data, 1 at the noise of a Kinect-class sensor and the square of
                            the noise ratio for noisier scans (docs/learning.md) */
    int threads;         /* worker threads (0: 2) */
} hs_learn_options;

/* Learn a model from a dataset (hs_dataset_open): every frame is loaded and
 * preprocessed, initialized from its keypoints, and the energy of
 * docs/learning.md is minimized. *out receives a new model with K
 * components whose beta_sigma are the spreads over the training subjects.
 * progress (may be NULL) is called after every solver iteration with the
 * stage, iteration and cost; non-zero cancels (HS_ERR_CANCELLED, nothing is
 * returned). Uses `threads` threads; blocks the caller until done (run it on
 * a worker thread to keep a UI responsive). Needs at least 2 subjects.
 * Reproducible: the same dataset and options give the same model, byte for
 * byte once saved, whatever `threads`. */
HS_API hs_status hs_learn(const hs_dataset *dataset, const hs_learn_options *options,
                          hs_progress_fn progress, void *user, hs_model **out);

/* ------------------------------------------------------------------------ */
/* Fitting a new user                                                        */
/* ------------------------------------------------------------------------ */

/* Options of hs_fit_frames. Zero-initialize, set size; 0 means the default. */
typedef struct hs_fit_options {
    uint32_t size;   /* sizeof(hs_fit_options) */
    int max_points;  /* points per frame after preprocessing (0: 1000) */
    int iterations;  /* solver iterations per round (0: 1; a fit runs at most 28 rounds, 48 when it
                      * reweighs the keypoints: hs_fit_get_keypoint_error) */
    int threads;     /* worker threads (0: 1) */
} hs_fit_options;

/* The result of personalizing a model to one user: one beta (shape) for all
 * frames, one theta (pose) per frame, residual statistics. */
typedef struct hs_fit hs_fit;

/* Fit `model` (its bases fixed) to num_frames scans of one user (sidecar
 * paths, as for hs_scan_load): each frame starts from its rough
 * initialization (keypoints by IK, or its pose), then poses, the shared
 * beta and every correspondence are optimized with the robust energy. A
 * depth-image frame's points whose closest surface point faces away from
 * the camera (a wrong match through a thin finger) weigh nothing while they
 * do; a PLY cloud's points are all weighed (it may hold several views).
 * Left-hand frames are mirrored into the right-hand model and mirrored back
 * in hs_fit_get_posed_mesh. progress may be NULL; non-zero cancels.
 * About 0.1-0.3 s for 2 frames x 1000 points. */
HS_API hs_status hs_fit_frames(const hs_model *model, const char *const *frames, size_t num_frames,
                               const hs_fit_options *options, hs_progress_fn progress, void *user,
                               hs_fit **out);
HS_API void hs_fit_destroy(hs_fit *fit);
/* Number of frames fitted (0 for NULL). */
HS_API int hs_fit_num_frames(const hs_fit *fit);
/* The user's shape coefficients (K values; beta[0] = 1). */
HS_API hs_status hs_fit_get_beta(const hs_fit *fit, double *beta, size_t beta_count);
/* Frame `frame`'s pose (num_pose_dofs values, the model's right-hand frame). */
HS_API hs_status hs_fit_get_pose(const hs_fit *fit, int frame, double *theta, size_t theta_count);
/* Distances of the frame's points to the fitted surface (metres): mean,
 * median, 95th percentile, and the number of points; outputs may be NULL. */
HS_API hs_status hs_fit_get_frame_error(const hs_fit *fit, int frame, double *mean, double *median,
                                        double *p95, size_t *num_points);
/* What the fit made of frame `frame`'s points (hs_fit_get_frame_error counts
 * them all). *num_used weighed in. The fit set the others aside (weight 0):
 * *beyond_wrist were matched to the model's wrist opening (the forearm's:
 * the model ends at the wrist) and *far_side, in a depth image, to surface
 * facing away from the camera, which the camera cannot have seen (noise, or
 * a finger fitted a little off). mean, median, p95: the used points'
 * distances to the fitted surface (metres; 0 if none). Outputs may be NULL. */
HS_API hs_status hs_fit_get_frame_use(const hs_fit *fit, int frame, size_t *num_used, size_t *beyond_wrist,
                                      size_t *far_side, double *mean, double *median, double *p95);
/* The frames' keypoints (their sidecars' rough joint positions) against
 * the fitted joints: root mean square distance over all frames' present
 * keypoints (metres, 0 if the frames had none) and how many there were.
 * *weight_factor: what the fit scaled their weight by for their measured
 * noise: 1 for keypoints about as noisy as a tracker with ~10 mm error per
 * axis (the weight's tuning), below 1 for noisier ones, above 1 for more
 * precise ones (within [0.125, 2]); the poses are then fitted again with
 * the new weight. Outputs may be NULL. */
HS_API hs_status hs_fit_get_keypoint_error(const hs_fit *fit, double *rms, int *num_keypoints,
                                           double *weight_factor);
/* How much the fit trusted frame `frame`'s keypoints, in joint order
 * (weights: 25 values). 1: weighed fully; below 1: farther from its fitted
 * joint than the others suggest, as a tracker's gross error (a lost or
 * swapped finger) is, and weighed down: (c / e)^2 at a distance e beyond
 * c = 2 x the median keypoint distance (at least 5 mm); 0: the frame's
 * sidecar does not give that joint. *num_distrusted (may be NULL): how
 * many of the frame's keypoints were weighed below 1/2. */
HS_API hs_status hs_fit_get_keypoint_weights(const hs_fit *fit, int frame, double *weights, size_t weights_count,
                                             int *num_distrusted);
/* *restarted: 1 if frame `frame`'s pose fit was stuck in a wrong basin and
 * the fit kept another start, 0 otherwise. A pose fit starts from inverse
 * kinematics on the frame's rough keypoints (or the sidecar's pose); from
 * some views (a fist seen from the side) it can settle with the whole hand
 * turned, leaving the scan unexplained: its median distance to the fit
 * above 1.5 times that of the subject's other frames (or of a frame from
 * the default sensor, at least). Such a frame is fitted again from its
 * start turned by +-30 degrees about each of the hand's axes, and a start
 * after which the frame is explained about as well as the others (within
 * 1.25 times) or clearly better than before (by 20 %) is kept; if none is,
 * from its start turned by +-90 and 180 degrees about each axis (a start
 * with the back of the hand taken for the palm), by the same rule. If none
 * of those is kept either, the frame stays as it was, and its residual
 * (hs_fit_get_frame_error) says it is suspect. */
HS_API hs_status hs_fit_get_frame_restarted(const hs_fit *fit, int frame, int *restarted);
/* The frame's posed control mesh (3 * num_vertices doubles) in the scan's
 * camera coordinates; *mirrored (may be NULL) is 1 for a left hand, whose
 * triangles then wind the other way (reverse them to keep outward normals). */
HS_API hs_status hs_fit_get_posed_mesh(const hs_fit *fit, int frame, double *vertices,
                                       size_t vertices_count, int *mirrored);
/* For synthetic frames with ground truth (hs_synth_dataset): distances from
 * the frame's true surface to the fitted surface, metres (design §6).
 * HS_ERR_FORMAT if the frame has no ground truth. `model` is the model fitted. */
HS_API hs_status hs_fit_true_surface_error(const hs_fit *fit, const hs_model *model, int frame,
                                           double *mean, double *median, double *p95);
/* Write the fit as JSON ("handshape.fit/1": beta, pose DOF names, and per
 * frame the scan, hand, point count, residual mean / median / p95 in mm and
 * theta), atomically. `model` is the model that was fitted. */
HS_API hs_status hs_fit_write_report(const hs_fit *fit, const hs_model *model, const char *path);

#ifdef __cplusplus
}
#endif
#endif /* HANDSHAPE_H */
