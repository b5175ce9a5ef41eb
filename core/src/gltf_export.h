/*
 * gltf_export.h — the internal C interface of gltf_export.cpp, the only file
 * that includes tinygltf. export.c computes everything (refined mesh,
 * normals, weights, joint transforms, morph deltas, animation keys) in the
 * glTF frame; this adapter only assembles and serializes the glTF document,
 * and reads one back (for tests). Every C++ exception is caught and turned
 * into a status.
 */
#ifndef HS_GLTF_EXPORT_H
#define HS_GLTF_EXPORT_H

#include "internal.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Everything one document holds, already in glTF conventions (Y up,
 * metres, quaternions x y z w, matrices column-major). Borrowed. */
typedef struct hs__gltf_scene {
    const char *generator;    /* asset.generator */
    const char *mesh_name;    /* mesh and its node */
    int nv, nf;
    const float *positions;   /* 3*nv */
    const float *normals;     /* 3*nv, unit */
    const uint8_t *joints;    /* 4*nv, indices into the skin's joints (= joint order) */
    const float *weights;     /* 4*nv, sum 1 */
    const uint32_t *indices;  /* 3*nf */
    int num_targets;
    const float *target_positions;   /* num_targets * 3*nv: POSITION deltas */
    const char *const *target_names; /* num_targets, into mesh.extras.targetNames */
    int num_joints;
    const char *const *joint_names;  /* num_joints */
    const int *joint_parent;         /* num_joints, -1 for the root; parents come first */
    const double *joint_translation; /* 3 per joint, relative to the parent */
    const double *joint_rotation;    /* 4 per joint (x y z w), relative to the parent */
    const float *inverse_bind;       /* 16 per joint, column-major */
    double base_color[4], metallic, roughness;
    const char *material_name;
    /* Preview animation: num_keys times (increasing) and, for each of
     * num_channels joints anim_joint[c], num_keys unit quaternions. */
    const char *animation_name;
    int num_keys, num_channels;
    const float *anim_times;     /* num_keys */
    const int *anim_joint;       /* num_channels */
    const float *anim_rotations; /* num_channels * num_keys * 4 */
    const char *extras_json;     /* NULL, or a provenance text stored as asset.extras.handshape */
} hs__gltf_scene;

/* Serialize to a new malloc'd buffer (*bytes, *size): GLB if binary, else
 * glTF JSON with the buffer embedded as a base64 data URI. Errors:
 * HS_ERR_NO_MEMORY, HS_ERR_INTERNAL (tinygltf failed; message says why). */
hs_status hs__gltf_encode(const hs__gltf_scene *scene, int binary, void **bytes, size_t *size);

/* What a file holds, as far as the tests need it (read back with tinygltf). */
typedef struct hs__gltf_summary {
    int num_nodes, num_meshes, num_skins, num_animations, num_channels;
    int num_vertices, num_indices, num_targets, has_normals, has_skin_attributes;
    int num_joints;                      /* of the first skin */
    char joint_names[64][64];            /* the skin's joints, in its order */
    int joint_parent[64];                /* parent as an index into the skin's joints (-1 none) */
    double joint_translation[64 * 3];    /* node TRS */
    double joint_rotation[64 * 4];
    double inverse_bind[64 * 16];        /* column-major */
    int skeleton_root;                   /* index into the skin's joints of skin.skeleton, or -1 */
    int mesh_node_parent;                /* -1 if the mesh's node is a scene root */
    double *positions;                   /* 3*num_vertices, malloc'd */
    float *joints_weights;               /* 8*num_vertices: 4 joints then 4 weights, malloc'd */
    char target_names[128][64];          /* first 128 of mesh.extras.targetNames */
    double base_color[4], metallic, roughness;
} hs__gltf_summary;

/* Read a .glb/.gltf back. Free with hs__gltf_summary_free. Errors:
 * HS_ERR_IO / HS_ERR_FORMAT (tinygltf's message), HS_ERR_NO_MEMORY. */
hs_status hs__gltf_read_summary(const char *path, hs__gltf_summary *out);
void hs__gltf_summary_free(hs__gltf_summary *s);

#ifdef __cplusplus
}
#endif
#endif
