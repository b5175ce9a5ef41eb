/*
 * export.c — hs_export_hand / hs_export_model: the personalized rigged hand
 * and the model for inspection as glTF 2.0 (design §5; the file conventions
 * are documented in handshape.h, section Export).
 *
 * Everything is computed here in C, in the glTF frame; gltf_export.cpp only
 * assembles the document. Steps:
 *  1. V(beta), L(beta) (hs__shape_eval);
 *  2. uniform Loop refinement to the level, pushed to the limit
 *     (subdivide.c): positions, the 25 dense skinning weights (then the 4
 *     largest, renormalized) and every morph delta go through the same
 *     linear operator, so the exported rest mesh lies on the model's limit
 *     surface and the morph targets are exact refinements of V_k;
 *  3. area-weighted smooth normals of the refined mesh;
 *  4. joints: the model's rest frames, each turned by the smallest rotation
 *     that puts its -Z along the bone of L(beta) (the identity for the mean
 *     shape of a model whose frames come from its mean skeleton), expressed
 *     in the glTF frame; node TRS relative to the parent; inverse bind
 *     matrices = inverse of each joint's world rest transform;
 *  5. preview animation: forward kinematics of the model (hs__fk_compute)
 *     over a pose sequence open -> fist -> spread -> open, sampled at 10
 *     keys per second, as local rotations of the joints that have DOFs;
 *  6. hs__gltf_encode, then an atomic write (temporary file in the same
 *     folder, fsync, rename).
 *
 * Frame: glTF = C * model, C = rotation of -90 degrees about X:
 * (x, y, z)_glTF = (x, z, -y)_model. The hand lies as a WebXR user holds a
 * right hand out in front: palm down (-Y), fingers forward (-Z), back of the
 * hand up (+Y), thumb to the left (-X), wrist at the origin. In that frame a
 * WebXR joint at rest has -Z along the bone and +Y dorsal, so the wrist
 * node's rotation is close to the identity.
 */
#define _POSIX_C_SOURCE 200809L

#include "handshape.h"
#include "gltf_export.h"
#include "model.h"
#include "pose.h"
#include "skeleton.h"
#include "subdivide.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* C (row-major): glTF = C model */
static const double C_GLTF[9] = {1, 0, 0, 0, 0, 1, 0, -1, 0};

static void to_gltf(const double *m, double *g) {
    double x = m[0], y = m[1], z = m[2];
    g[0] = x; g[1] = z; g[2] = -y;
}

static int ends_with_ci(const char *s, const char *suffix) {
    size_t n = strlen(s), k = strlen(suffix);
    if (n < k) return 0;
    for (size_t i = 0; i < k; i++) {
        char a = s[n - k + i], b = suffix[i];
        if (a >= 'A' && a <= 'Z') a = (char)(a - 'A' + 'a');
        if (a != b) return 0;
    }
    return 1;
}

/* Row-major 3x3 rotation -> unit quaternion (x, y, z, w), w >= 0. */
static void mat_to_quat(const double *R, double *q) {
    double tr = R[0] + R[4] + R[8], x, y, z, w;
    if (tr > 0) {
        double s = sqrt(tr + 1.0) * 2;
        w = 0.25 * s; x = (R[7] - R[5]) / s; y = (R[2] - R[6]) / s; z = (R[3] - R[1]) / s;
    } else if (R[0] > R[4] && R[0] > R[8]) {
        double s = sqrt(1.0 + R[0] - R[4] - R[8]) * 2;
        w = (R[7] - R[5]) / s; x = 0.25 * s; y = (R[1] + R[3]) / s; z = (R[2] + R[6]) / s;
    } else if (R[4] > R[8]) {
        double s = sqrt(1.0 + R[4] - R[0] - R[8]) * 2;
        w = (R[2] - R[6]) / s; x = (R[1] + R[3]) / s; y = 0.25 * s; z = (R[5] + R[7]) / s;
    } else {
        double s = sqrt(1.0 + R[8] - R[0] - R[4]) * 2;
        w = (R[3] - R[1]) / s; x = (R[2] + R[6]) / s; y = (R[5] + R[7]) / s; z = 0.25 * s;
    }
    double n = sqrt(x * x + y * y + z * z + w * w);
    if (w < 0) n = -n;
    q[0] = x / n; q[1] = y / n; q[2] = z / n; q[3] = w / n;
}

/* O = A^T B (row-major 3x3) */
static void m3_tmul(const double *A, const double *B, double *O) {
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            O[3 * i + j] = A[i] * B[j] + A[3 + i] * B[3 + j] + A[6 + i] * B[6 + j];
}

/* Rotation taking unit a to unit b (smallest angle), row-major. */
static void align_rotation(const double *a, const double *b, double *R) {
    double v[3], c = hs__v3_dot(a, b);
    hs__v3_cross(a, b, v);
    if (c < -1 + 1e-12) { /* opposite: half turn about any axis orthogonal to a */
        double t[3] = {1, 0, 0};
        if (fabs(a[0]) > 0.9) { t[0] = 0; t[1] = 1; }
        double u[3];
        hs__v3_cross(a, t, u);
        double n = hs__v3_norm(u);
        for (int k = 0; k < 3; k++) u[k] /= n;
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) R[3 * i + j] = 2 * u[i] * u[j] - (i == j);
        return;
    }
    double K[9] = {0, -v[2], v[1], v[2], 0, -v[0], -v[1], v[0], 0}, K2[9];
    hs__m3_mul(K, K, K2);
    double f = 1.0 / (1.0 + c);
    for (int i = 0; i < 9; i++) R[i] = (i % 4 == 0) + K[i] + f * K2[i];
}

/* Joint world rest frames of L in the model frame: the model's frames
 * aligned to L's bones (columns = local X, Y, Z). */
static void aligned_frames(const hs_model *m, const double *L, double *F) {
    for (int j = 0; j < HS_NUM_JOINTS; j++) {
        const double *M = &m->frames[9 * j];
        int child = -1;
        if (j == HS__J_WRIST) child = HS__J_MIDDLE;
        else
            for (int c = 0; c < HS_NUM_JOINTS; c++)
                if (hs__joint_parent[c] == j) { child = c; break; }
        double bone[3];
        if (child >= 0) hs__v3_sub(&L[3 * child], &L[3 * j], bone);
        else hs__v3_sub(&L[3 * j], &L[3 * hs__joint_parent[j]], bone);
        double n = hs__v3_norm(bone);
        double mz[3] = {-M[2], -M[5], -M[8]}; /* the frame's -Z */
        double nz = hs__v3_norm(mz);
        if (n < 1e-9 || nz < 1e-9) { memcpy(&F[9 * j], M, 9 * sizeof *F); continue; }
        for (int k = 0; k < 3; k++) { bone[k] /= n; mz[k] /= nz; }
        double R[9];
        align_rotation(mz, bone, R);
        hs__m3_mul(R, M, &F[9 * j]);
    }
}

/* ---- the preview animation ------------------------------------------------ */

#define ANIM_FPS 10
#define ANIM_SECONDS 3

/* ---- building the document ------------------------------------------------ */

typedef struct build {
    int nv, nf;
    float *pos, *nrm, *wgt, *targets, *ibm, *times, *rots;
    uint8_t *jnt;
    uint32_t *idx;
    char (*tnames)[48];
    const char **tname_ptrs;
    int ntargets, nkeys, nchannels;
    int chan_joint[HS_NUM_JOINTS];
    double trans[3 * HS_NUM_JOINTS], rot[4 * HS_NUM_JOINTS];
} build;

static void build_free(build *b) {
    free(b->pos); free(b->nrm); free(b->wgt); free(b->targets); free(b->ibm); free(b->times);
    free(b->rots); free(b->jnt); free(b->idx); free(b->tnames); free(b->tname_ptrs);
}

/* Options, checked; *binary from the format or the extension. */
static hs_status check_options(const char *fn, const hs_export_options *opt, const char *path, int *level,
                               int *binary, int *animation, int *morphs) {
    if (!path || !path[0]) return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: path is NULL or empty", fn);
    hs_export_options o = {0};
    if (opt) {
        if (opt->size < sizeof(hs_export_options))
            return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: opt->size is %u, want sizeof(hs_export_options) = %zu",
                             fn, (unsigned)opt->size, sizeof(hs_export_options));
        o = *opt;
    }
    if (o.level == HS_EXPORT_LEVEL_CONTROL) *level = 0;
    else if (o.level == 0) *level = 2;
    else if (o.level >= 1 && o.level <= HS_EXPORT_MAX_LEVEL) *level = o.level;
    else
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: level %d outside [1, %d] (0: the default 2; %d: the control mesh)",
                         fn, o.level, HS_EXPORT_MAX_LEVEL, HS_EXPORT_LEVEL_CONTROL);
    if (o.animation != 0 && o.animation != 1)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: animation is %d, want 0 or 1", fn, o.animation);
    if (o.morph_targets != 0 && o.morph_targets != 1)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: morph_targets is %d, want 0 or 1", fn, o.morph_targets);
    *animation = o.animation;
    *morphs = o.morph_targets;
    switch (o.format) {
    case HS_EXPORT_FORMAT_AUTO:
        if (ends_with_ci(path, ".glb")) *binary = 1;
        else if (ends_with_ci(path, ".gltf")) *binary = 0;
        else
            return hs__error(HS_ERR_INVALID_ARGUMENT,
                             "%s: cannot tell the format of '%s': the extension must be .glb or .gltf (or set opt->format)",
                             fn, path);
        break;
    case HS_EXPORT_FORMAT_GLB: *binary = 1; break;
    case HS_EXPORT_FORMAT_GLTF: *binary = 0; break;
    default: return hs__error(HS_ERR_OUT_OF_RANGE, "%s: format %d is not an hs_export_format", fn, o.format);
    }
    return HS_OK;
}

static hs_status export_impl(const char *fn, const hs_model *m, const double *beta, int level, int binary,
                             int animation, int morphs, int model_file, const char *path) {
    hs_status st = HS_OK;
    build b;
    memset(&b, 0, sizeof b);
    hs__subdiv *sd = NULL;
    double *V = NULL, *P = NULL, *W = NULL, *Wd = NULL, *N = NULL, *tmp = NULL, *wv = NULL;
    int32_t *J4 = NULL;
    void *bytes = NULL;
    size_t nbytes = 0;
    double L[3 * HS_NUM_JOINTS];
    const int nv0 = m->nv, K = m->K;

    V = hs__alloc((size_t)nv0 * 3, sizeof *V, "export shape");
    Wd = hs__calloc((size_t)nv0 * HS_NUM_JOINTS, sizeof *Wd, "export dense weights");
    if (!V || !Wd) { st = HS_ERR_NO_MEMORY; goto done; }
    hs__shape_eval(m, beta, V, L);
    for (int v = 0; v < nv0; v++)
        for (int s = 0; s < HS_MAX_INFLUENCES; s++) {
            int32_t j = m->skin_j[HS_MAX_INFLUENCES * v + s];
            if (j >= 0 && j < HS_NUM_JOINTS) Wd[(size_t)v * HS_NUM_JOINTS + j] += m->skin_w[HS_MAX_INFLUENCES * v + s];
        }

    if ((st = hs__subdiv_create(nv0, m->nf, m->faces, level, &sd)) != HS_OK) goto done;
    const int nv = hs__subdiv_num_vertices(sd), nf = hs__subdiv_num_faces(sd);
    if (nv > 16777216) { st = hs__error(HS_ERR_UNSUPPORTED, "%s: %d vertices is too many", fn, nv); goto done; }
    b.nv = nv; b.nf = nf;
    P = hs__alloc((size_t)nv * 3, sizeof *P, "export positions");
    W = hs__alloc((size_t)nv * HS_NUM_JOINTS, sizeof *W, "export weights");
    N = hs__alloc((size_t)nv * 3, sizeof *N, "export normals");
    J4 = hs__alloc((size_t)nv * 4, sizeof *J4, "export joints");
    wv = hs__alloc((size_t)nv * 4, sizeof *wv, "export weights");
    b.pos = hs__alloc((size_t)nv * 3, sizeof(float), "export positions");
    b.nrm = hs__alloc((size_t)nv * 3, sizeof(float), "export normals");
    b.wgt = hs__alloc((size_t)nv * 4, sizeof(float), "export weights");
    b.jnt = hs__alloc((size_t)nv * 4, 1, "export joints");
    b.idx = hs__alloc((size_t)nf * 3, sizeof(uint32_t), "export indices");
    b.ibm = hs__alloc(16 * HS_NUM_JOINTS, sizeof(float), "export inverse bind matrices");
    if (!P || !W || !N || !J4 || !wv || !b.pos || !b.nrm || !b.wgt || !b.jnt || !b.idx || !b.ibm) {
        st = HS_ERR_NO_MEMORY;
        goto done;
    }
    if ((st = hs__subdiv_apply(sd, 3, V, 1, P)) != HS_OK) goto done;
    if ((st = hs__subdiv_apply(sd, HS_NUM_JOINTS, Wd, 1, W)) != HS_OK) goto done;
    const int32_t *F = hs__subdiv_faces(sd);
    hs__vertex_normals(nv, P, nf, F, N);
    hs__weights_top4(nv, HS_NUM_JOINTS, W, HS_MAX_INFLUENCES, J4, wv);
    for (int v = 0; v < nv; v++) {
        double g[3];
        to_gltf(P + 3 * v, g);
        for (int k = 0; k < 3; k++) b.pos[3 * v + k] = (float)g[k];
        to_gltf(N + 3 * v, g);
        for (int k = 0; k < 3; k++) b.nrm[3 * v + k] = (float)g[k];
        /* float weights that sum to 1 in float; unused slots joint 0, weight 0 */
        float w[4], rest = 0;
        for (int s = 1; s < 4; s++) { w[s] = (float)wv[4 * v + s]; rest += w[s]; }
        w[0] = 1.0f - rest;
        for (int s = 0; s < 4; s++) {
            b.wgt[4 * v + s] = w[s];
            b.jnt[4 * v + s] = w[s] > 0 ? (uint8_t)J4[4 * v + s] : 0;
        }
    }
    for (size_t i = 0; i < (size_t)nf * 3; i++) b.idx[i] = (uint32_t)F[i];

    /* morph targets: +-s_k V_k refined, s_k = 3 sigma_k (or 1 when sigma_k is unknown) */
    if (morphs && K > 1) {
        b.ntargets = 2 * (K - 1);
        b.targets = hs__alloc((size_t)b.ntargets * 3 * (size_t)nv, sizeof(float), "export morph targets");
        b.tnames = hs__alloc((size_t)b.ntargets, sizeof *b.tnames, "export target names");
        b.tname_ptrs = hs__alloc((size_t)b.ntargets, sizeof *b.tname_ptrs, "export target names");
        tmp = hs__alloc((size_t)nv * 3, sizeof *tmp, "export morph target");
        if (!b.targets || !b.tnames || !b.tname_ptrs || !tmp) { st = HS_ERR_NO_MEMORY; goto done; }
        for (int k = 1; k < K; k++) {
            double sigma = m->beta_sigma ? m->beta_sigma[k] : 0;
            double s = sigma > 0 ? 3 * sigma : 1;
            if ((st = hs__subdiv_apply(sd, 3, m->basis_v + (size_t)k * 3 * nv0, 1, tmp)) != HS_OK) goto done;
            for (int sign = 0; sign < 2; sign++) {
                int t = 2 * (k - 1) + sign;
                double f = sign ? -s : s;
                float *T = b.targets + (size_t)t * 3 * nv;
                for (int v = 0; v < nv; v++) {
                    double d[3] = {f * tmp[3 * v], f * tmp[3 * v + 1], f * tmp[3 * v + 2]}, g[3];
                    to_gltf(d, g);
                    for (int c = 0; c < 3; c++) T[3 * v + c] = (float)g[c];
                }
                if (sigma > 0) snprintf(b.tnames[t], sizeof b.tnames[t], "mode_%d_%s3sigma", k + 1, sign ? "-" : "+");
                else snprintf(b.tnames[t], sizeof b.tnames[t], "mode_%d_%s1", k + 1, sign ? "-" : "+");
                b.tname_ptrs[t] = b.tnames[t];
            }
        }
    }

    /* joints */
    double Fm[9 * HS_NUM_JOINTS], Rw[9 * HS_NUM_JOINTS], Lg[3 * HS_NUM_JOINTS];
    aligned_frames(m, L, Fm);
    for (int j = 0; j < HS_NUM_JOINTS; j++) {
        hs__m3_mul(C_GLTF, &Fm[9 * j], &Rw[9 * j]);
        to_gltf(&L[3 * j], &Lg[3 * j]);
    }
    for (int j = 0; j < HS_NUM_JOINTS; j++) {
        int p = hs__joint_parent[j];
        double R[9], t[3];
        if (p < 0) { memcpy(R, &Rw[9 * j], sizeof R); memcpy(t, &Lg[3 * j], sizeof t); }
        else {
            double d[3], RpT[9];
            m3_tmul(&Rw[9 * p], &Rw[9 * j], R);
            hs__v3_sub(&Lg[3 * j], &Lg[3 * p], d);
            for (int r = 0; r < 3; r++)
                for (int c = 0; c < 3; c++) RpT[3 * r + c] = Rw[9 * p + 3 * c + r];
            hs__m3_mul_v(RpT, d, t);
        }
        mat_to_quat(R, &b.rot[4 * j]);
        memcpy(&b.trans[3 * j], t, sizeof t);
        /* inverse bind: [Rw^T | -Rw^T Lg], column-major */
        const double *A = &Rw[9 * j];
        float *M = &b.ibm[16 * j];
        for (int c = 0; c < 3; c++) {
            for (int r = 0; r < 3; r++) M[4 * c + r] = (float)A[3 * c + r]; /* (Rw^T)[r][c] = Rw[c][r] */
            M[4 * c + 3] = 0;
        }
        for (int r = 0; r < 3; r++)
            M[12 + r] = (float)-(A[r] * Lg[3 * j] + A[3 + r] * Lg[3 * j + 1] + A[6 + r] * Lg[3 * j + 2]);
        M[15] = 1;
    }

    /* animation */
    if (animation) {
        int has_dof[HS_NUM_JOINTS] = {0};
        for (int d = 0; d < m->ndof; d++)
            if (m->dofs[d].kind == HS__DOF_JOINT && m->dofs[d].joint > 0) has_dof[m->dofs[d].joint] = 1;
        for (int j = 0; j < HS_NUM_JOINTS; j++)
            if (has_dof[j]) b.chan_joint[b.nchannels++] = j;
        b.nkeys = ANIM_FPS * ANIM_SECONDS + 1;
        b.times = hs__alloc((size_t)b.nkeys, sizeof(float), "export animation");
        b.rots = hs__alloc((size_t)b.nkeys * (size_t)b.nchannels * 4, sizeof(float), "export animation");
        double *th = hs__alloc((size_t)m->ndof * 5, sizeof *th, "export animation poses");
        if (!b.times || !b.rots || !th) { free(th); st = HS_ERR_NO_MEMORY; goto done; }
        double *th_open = th, *th_fist = th + m->ndof, *th_spread = th + 2 * m->ndof, *th_k = th + 3 * m->ndof;
        if (!hs__pose_preset(m, "rest", th_open) || !hs__pose_preset(m, "fist", th_fist) ||
            !hs__pose_preset(m, "spread", th_spread)) {
            free(th);
            st = hs__error(HS_ERR_INTERNAL, "%s: a preview pose preset is missing", fn);
            goto done;
        }
        const double *seq[ANIM_SECONDS + 1] = {th_open, th_fist, th_spread, th_open};
        hs__fk fk;
        for (int k = 0; k < b.nkeys; k++) {
            b.times[k] = (float)k / ANIM_FPS;
            int seg = k / ANIM_FPS;
            double u = (double)(k % ANIM_FPS) / ANIM_FPS;
            if (seg >= ANIM_SECONDS) { seg = ANIM_SECONDS - 1; u = 1; }
            u = u * u * (3 - 2 * u); /* ease in and out */
            for (int d = 0; d < m->ndof; d++) th_k[d] = (1 - u) * seq[seg][d] + u * seq[seg + 1][d];
            hs__fk_compute(m, L, th_k, &fk);
            for (int c = 0; c < b.nchannels; c++) {
                int j = b.chan_joint[c], p = hs__joint_parent[j];
                /* posed world frames in glTF: C B_j Fm_j; local = (C B_p Fm_p)^T (C B_j Fm_j) */
                double Wj[9], Wp[9], R[9], q[4];
                hs__m3_mul(&fk.B[9 * j], &Fm[9 * j], Wj);
                hs__m3_mul(&fk.B[9 * p], &Fm[9 * p], Wp);
                m3_tmul(Wp, Wj, R);
                mat_to_quat(R, q);
                float *o = b.rots + ((size_t)c * b.nkeys + k) * 4;
                if (k > 0) { /* keep consecutive keys in one hemisphere */
                    const float *pq = o - 4;
                    if (pq[0] * q[0] + pq[1] * q[1] + pq[2] * q[2] + pq[3] * q[3] < 0)
                        for (int i = 0; i < 4; i++) q[i] = -q[i];
                }
                for (int i = 0; i < 4; i++) o[i] = (float)q[i];
            }
        }
        free(th);
    }

    const char *names[HS_NUM_JOINTS];
    for (int j = 0; j < HS_NUM_JOINTS; j++) names[j] = hs__joint_names[j];
    char extras[160];
    snprintf(extras, sizeof extras, "%s; frame: glTF (x, y, z) = model (x, z, -y); level %d; K %d",
             model_file ? "handshape model (mean shape, modes as morph targets)" : "handshape personalized hand",
             level, K);
    hs__gltf_scene sc = {
        .generator = "handshape " "0.1.0",
        .mesh_name = model_file ? "hand-model" : "hand",
        .nv = nv, .nf = nf,
        .positions = b.pos, .normals = b.nrm, .joints = b.jnt, .weights = b.wgt, .indices = b.idx,
        .num_targets = b.ntargets, .target_positions = b.targets, .target_names = b.tname_ptrs,
        .num_joints = HS_NUM_JOINTS, .joint_names = names, .joint_parent = hs__joint_parent,
        .joint_translation = b.trans, .joint_rotation = b.rot, .inverse_bind = b.ibm,
        .base_color = {0.80, 0.60, 0.50, 1.0}, .metallic = 0.0, .roughness = 0.6, .material_name = "skin",
        .animation_name = "open-fist-spread",
        .num_keys = b.nkeys, .num_channels = b.nchannels, .anim_times = b.times, .anim_joint = b.chan_joint,
        .anim_rotations = b.rots,
        .extras_json = extras,
    };
    if ((st = hs__gltf_encode(&sc, binary, &bytes, &nbytes)) != HS_OK) goto done;
    st = hs__write_file_atomic(fn, path, bytes, nbytes);

done:
    free(bytes);
    hs__subdiv_destroy(sd);
    free(V); free(P); free(W); free(Wd); free(N); free(tmp); free(wv); free(J4);
    build_free(&b);
    if (st == HS_OK) hs__clear_error();
    return st;
}

hs_status hs_export_hand(const hs_model *model, const double *beta, size_t beta_count,
                         const hs_export_options *opt, const char *path) {
    const char *fn = "hs_export_hand";
    HS_TRY(hs__model_check(model, fn));
    HS_TRY(hs__check_ptr(beta, fn, "beta"));
    if (beta_count != (size_t)model->K)
        return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: beta_count is %zu, the model has K = %d components", fn,
                         beta_count, model->K);
    HS_TRY(hs__check_finite(beta, beta_count, fn, "beta"));
    int level, binary, animation, morphs;
    HS_TRY(check_options(fn, opt, path, &level, &binary, &animation, &morphs));
    return export_impl(fn, model, beta, level, binary, animation, morphs, 0, path);
}

hs_status hs_export_model(const hs_model *model, const hs_export_options *opt, const char *path) {
    const char *fn = "hs_export_model";
    HS_TRY(hs__model_check(model, fn));
    int level, binary, animation, morphs;
    HS_TRY(check_options(fn, opt, path, &level, &binary, &animation, &morphs));
    double *beta = hs__calloc((size_t)model->K, sizeof *beta, "export beta");
    if (!beta) return HS_ERR_NO_MEMORY;
    beta[0] = 1;
    hs_status st = export_impl(fn, model, beta, level, binary, animation, 1, 1, path);
    free(beta);
    return st;
}
