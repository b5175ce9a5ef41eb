/*
 * test_export.c — glTF export (hs_export_hand / hs_export_model) and the
 * Loop subdivision it rests on (subdivide.c).
 *
 * `test_export --write-model PATH` only writes the K = 3 test model (.hsm)
 * that tests/gltf/run.sh exports, and exits.
 */
#define _POSIX_C_SOURCE 200809L

#include "gltf_export.h"
#include "model.h"
#include "pose.h"
#include "skeleton.h"
#include "subdivide.h"
#include "test_util.h"

#include <sys/stat.h>
#include <unistd.h>

static char tmpdir[256];

static void path_in(char *buf, size_t n, const char *name) { snprintf(buf, n, "%s/%s", tmpdir, name); }

/* The template plus two smooth modes: a uniform scale (sigma 1) and a smooth
 * sinusoidal displacement field (sigma 1). */
static hs_model *make_k3(void) {
    hs_model *t = NULL, *m = NULL;
    if (hs_model_create_template(&t) != HS_OK) return NULL;
    int nv = hs_model_num_vertices(t);
    double *V = calloc((size_t)3 * 3 * nv, sizeof *V), L[3 * 75];
    hs_model_get_basis(t, 0, V, 3 * (size_t)nv, L, 75);
    for (int i = 0; i < 3 * nv; i++) V[3 * nv + i] = 0.05 * V[i];
    for (int i = 0; i < 75; i++) L[75 + i] = 0.05 * L[i];
    for (int v = 0; v < nv + 25; v++) {
        const double *x = v < nv ? V + 3 * v : L + 3 * (v - nv);
        double d[3] = {0.004 * sin(40 * x[1] + 0.3), 0.003 * sin(35 * x[0] + 1.1), 0.004 * sin(30 * x[1] + 25 * x[0])};
        double *o = v < nv ? V + 6 * nv + 3 * v : L + 150 + 3 * (v - nv);
        for (int k = 0; k < 3; k++) o[k] = d[k];
    }
    double sigma[3] = {0, 1, 1};
    if (hs_model_create_from_basis(t, 3, V, (size_t)9 * nv, L, 225, sigma, 3, NULL, &m) != HS_OK) m = NULL;
    free(V);
    hs_model_destroy(t);
    return m;
}

/* glTF -> model frame: (x, y, z)_glTF = (x, z, -y)_model */
static void from_gltf(const double *g, double *m) { m[0] = g[0]; m[1] = -g[2]; m[2] = g[1]; }

/* ---- subdivision ---------------------------------------------------------- */

static void test_subdiv_counts(void) {
    /* a closed octahedron: V 6, E 12, F 8 */
    const int32_t oct[24] = {0, 2, 4, 2, 1, 4, 1, 3, 4, 3, 0, 4, 2, 0, 5, 1, 2, 5, 3, 1, 5, 0, 3, 5};
    long V = 6, E = 12, F = 8;
    for (int L = 0; L <= 4; L++) {
        hs__subdiv *sd = NULL;
        CHECK_OK(hs__subdiv_create(6, 8, oct, L, &sd));
        if (!sd) return;
        CHECKF(hs__subdiv_num_vertices(sd) == V && hs__subdiv_num_faces(sd) == F && hs__subdiv_num_edges(sd) == E,
               "level %d: %d %d %d, want %ld %ld %ld", L, hs__subdiv_num_vertices(sd), hs__subdiv_num_faces(sd),
               hs__subdiv_num_edges(sd), V, F, E);
        CHECK(hs__subdiv_num_vertices(sd) - hs__subdiv_num_edges(sd) + hs__subdiv_num_faces(sd) == 2); /* Euler */
        /* a constant attribute stays constant (the rules are affine) */
        double in[12], *out = malloc(sizeof(double) * 2 * (size_t)V);
        for (int i = 0; i < 6; i++) { in[2 * i] = 3.5; in[2 * i + 1] = -1; }
        CHECK_OK(hs__subdiv_apply(sd, 2, in, 1, out));
        double err = 0;
        for (long i = 0; i < V; i++) err = fmax(err, fabs(out[2 * i] - 3.5) + fabs(out[2 * i + 1] + 1));
        CHECK(err < 1e-12);
        free(out);
        hs__subdiv_destroy(sd);
        long nV = V + E, nE = 2 * E + 3 * F, nF = 4 * F;
        V = nV; E = nE; F = nF;
    }
    /* the template (one boundary loop): the same counts */
    hs_model *m = NULL;
    CHECK_OK(hs_model_create_template(&m));
    if (!m) return;
    hs__subdiv *s0 = NULL, *s2 = NULL;
    CHECK_OK(hs__subdiv_create(m->nv, m->nf, m->faces, 0, &s0));
    CHECK_OK(hs__subdiv_create(m->nv, m->nf, m->faces, 2, &s2));
    if (s0 && s2) {
        long v0 = hs__subdiv_num_vertices(s0), e0 = hs__subdiv_num_edges(s0), f0 = hs__subdiv_num_faces(s0);
        long v1 = v0 + e0, f1 = 4 * f0, e1 = 2 * e0 + 3 * f0;
        CHECK(hs__subdiv_num_vertices(s2) == v1 + e1 && hs__subdiv_num_faces(s2) == 4 * f1);
    }
    hs__subdiv_destroy(s0);
    hs__subdiv_destroy(s2);
    /* errors */
    hs__subdiv *bad = NULL;
    const int32_t tri[3] = {0, 1, 7};
    CHECK_ERR(hs__subdiv_create(3, 1, tri, 1, &bad), HS_ERR_OUT_OF_RANGE);
    const int32_t fan[9] = {0, 1, 2, 0, 1, 3, 0, 1, 4}; /* an edge in three faces */
    CHECK_ERR(hs__subdiv_create(5, 3, fan, 1, &bad), HS_ERR_UNSUPPORTED);
    CHECK_ERR(hs__subdiv_create(6, 8, oct, 7, &bad), HS_ERR_OUT_OF_RANGE);
    hs_model_destroy(m);
}

/* Level-L limit positions equal hs_surface at each refined vertex's (face, a, b). */
static void test_subdiv_limit_vs_surface(void) {
    hs_model *m = make_k3();
    CHECK(m != NULL);
    if (!m) return;
    hs_surface *surf = NULL;
    CHECK_OK(hs_surface_create(m, &surf));
    double beta[3] = {1, 0.7, -1.2};
    double *V = malloc(sizeof(double) * 3 * m->nv);
    hs__shape_eval(m, beta, V, NULL);
    for (int L = 0; L <= 3; L++) {
        hs__subdiv *sd = NULL;
        CHECK_OK(hs__subdiv_create(m->nv, m->nf, m->faces, L, &sd));
        if (!sd || !surf) break;
        int n = hs__subdiv_num_vertices(sd);
        double *P = malloc(sizeof(double) * 3 * n), *S = malloc(sizeof(double) * 3 * n);
        CHECK_OK(hs__subdiv_apply(sd, 3, V, 1, P));
        CHECK_OK(hs_surface_evaluate(surf, V, 3 * (size_t)m->nv, (size_t)n, hs__subdiv_vertex_face(sd),
                                     hs__subdiv_vertex_ab(sd), S, NULL, NULL));
        double err = 0;
        for (int i = 0; i < 3 * n; i++) err = fmax(err, fabs(P[i] - S[i]));
        fprintf(stderr, "  level %d: %d vertices, max |limit - hs_surface| = %.3g m\n", L, n, err);
        CHECKF(err < 1e-7, "level %d: %.3g", L, err);
        /* without the limit mask the points are off the surface (but close) */
        CHECK_OK(hs__subdiv_apply(sd, 3, V, 0, P));
        double off = 0;
        for (int i = 0; i < 3 * n; i++) off = fmax(off, fabs(P[i] - S[i]));
        CHECK(off > 1e-5 && off < 0.01);
        free(P); free(S);
        hs__subdiv_destroy(sd);
    }
    free(V);
    hs_surface_destroy(surf);
    hs_model_destroy(m);
}

static void test_weights_top4(void) {
    double dense[2 * 6] = {0.1, 0.3, 0.05, 0.2, 0.25, 0.1, 0, 0, 0, 0, 0, 0};
    int32_t J[8];
    double W[8];
    hs__weights_top4(2, 6, dense, 4, J, W);
    CHECK(J[0] == 1 && J[1] == 4 && J[2] == 3 && (J[3] == 0 || J[3] == 5));
    CHECK(fabs(W[0] + W[1] + W[2] + W[3] - 1) < 1e-12 && W[3] > 0);
    CHECK(J[4] == 0 && W[4] == 1 && W[5] == 0 && J[5] == 0);
}

/* ---- export ------------------------------------------------------------- */

static void test_arguments(void) {
    hs_model *m = NULL;
    CHECK_OK(hs_model_create_template(&m));
    if (!m) return;
    char p[512], q[512];
    path_in(p, sizeof p, "a.glb");
    double beta[2] = {1, 0}, nan_beta[1] = {NAN};
    hs_export_options o = {0};
    o.size = sizeof o;
    CHECK_ERR(hs_export_hand(NULL, beta, 1, NULL, p), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_export_hand(m, NULL, 1, NULL, p), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_export_hand(m, beta, 2, NULL, p), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_export_hand(m, beta, 0, NULL, p), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_export_hand(m, nan_beta, 1, NULL, p), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_export_hand(m, beta, 1, NULL, NULL), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_export_hand(m, beta, 1, NULL, ""), HS_ERR_INVALID_ARGUMENT);
    CHECK_ERR(hs_export_model(NULL, NULL, p), HS_ERR_INVALID_ARGUMENT);
    o.level = 5;
    CHECK_ERR(hs_export_hand(m, beta, 1, &o, p), HS_ERR_OUT_OF_RANGE);
    o.level = -2;
    CHECK_ERR(hs_export_model(m, &o, p), HS_ERR_OUT_OF_RANGE);
    o.level = 0;
    o.animation = 2;
    CHECK_ERR(hs_export_hand(m, beta, 1, &o, p), HS_ERR_OUT_OF_RANGE);
    o.animation = 0;
    o.format = 7;
    CHECK_ERR(hs_export_hand(m, beta, 1, &o, p), HS_ERR_OUT_OF_RANGE);
    o.format = 0;
    o.size = 4;
    CHECK_ERR(hs_export_hand(m, beta, 1, &o, p), HS_ERR_INVALID_ARGUMENT);
    o.size = sizeof o;
    path_in(q, sizeof q, "a.obj");
    CHECK_ERR(hs_export_hand(m, beta, 1, &o, q), HS_ERR_INVALID_ARGUMENT);
    CHECK(strstr(hs_last_error(), ".glb") != NULL);
    CHECK(access(q, F_OK) != 0);
    o.format = HS_EXPORT_FORMAT_GLB; /* an explicit format takes any extension */
    CHECK_OK(hs_export_hand(m, beta, 1, &o, q));
    o.format = 0;
    path_in(q, sizeof q, "no/such/folder/a.glb");
    CHECK_ERR(hs_export_hand(m, beta, 1, &o, q), HS_ERR_IO);
    CHECK(strstr(hs_last_error(), "no/such/folder") != NULL);
    snprintf(q, sizeof q, "%s/dir.glb", tmpdir); /* a folder in the way */
    mkdir(q, 0755);
    CHECK_ERR(hs_export_hand(m, beta, 1, &o, q), HS_ERR_IO);
    rmdir(q);
    /* a destroyed-looking handle */
    uint32_t magic = m->magic;
    m->magic = 0;
    CHECK_ERR(hs_export_hand(m, beta, 1, NULL, p), HS_ERR_INVALID_ARGUMENT);
    m->magic = magic;
    hs_model_destroy(m);
}

static long file_size(const char *p) {
    struct stat st;
    return stat(p, &st) == 0 ? (long)st.st_size : -1;
}

static void test_atomic(void) {
    hs_model *m = NULL;
    CHECK_OK(hs_model_create_template(&m));
    if (!m) return;
    char p[512], t[600];
    path_in(p, sizeof p, "old.glb");
    FILE *f = fopen(p, "wb");
    fputs("OLD CONTENT", f);
    fclose(f);
    /* every temporary name taken (by folders): the write fails, the old file stays */
    for (int i = 0; i < HS__ATOMIC_ATTEMPTS; i++) {
        snprintf(t, sizeof t, "%s.tmp-%ld-%d", p, (long)getpid(), i);
        CHECK(mkdir(t, 0755) == 0);
    }
    double beta = 1;
    CHECK_ERR(hs_export_hand(m, &beta, 1, NULL, p), HS_ERR_IO);
    char buf[64] = {0};
    f = fopen(p, "rb");
    CHECK(f && fread(buf, 1, sizeof buf - 1, f) == 11);
    if (f) fclose(f);
    CHECK(!strcmp(buf, "OLD CONTENT"));
    for (int i = 0; i < HS__ATOMIC_ATTEMPTS; i++) {
        snprintf(t, sizeof t, "%s.tmp-%ld-%d", p, (long)getpid(), i);
        rmdir(t);
    }
    /* an unwritable folder (skipped as root, who may write anywhere) */
    if (geteuid() != 0) {
        char d[512], q[600];
        path_in(d, sizeof d, "ro");
        mkdir(d, 0755);
        snprintf(q, sizeof q, "%s/old.glb", d);
        f = fopen(q, "wb");
        fputs("OLD", f);
        fclose(f);
        chmod(d, 0555);
        CHECK_ERR(hs_export_hand(m, &beta, 1, NULL, q), HS_ERR_IO);
        CHECK(file_size(q) == 3);
        chmod(d, 0755);
        remove(q);
        rmdir(d);
    }
    /* success replaces it and leaves no temporary file */
    CHECK_OK(hs_export_hand(m, &beta, 1, NULL, p));
    CHECK(file_size(p) > 1000);
    snprintf(t, sizeof t, "%s.tmp-%ld-0", p, (long)getpid());
    CHECK(access(t, F_OK) != 0);
    hs_model_destroy(m);
}

/* Node world transforms from the summary's TRS (joints in parent-first order). */
static void quat_to_mat(const double *q, double *R) {
    double x = q[0], y = q[1], z = q[2], w = q[3];
    double M[9] = {1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w),
                   2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
                   2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)};
    memcpy(R, M, sizeof M);
}

static void check_file(const char *path, const hs_model *m, const double *beta, int level, int want_targets,
                       int want_anim) {
    hs__gltf_summary s;
    CHECK_OK(hs__gltf_read_summary(path, &s));
    if (!s.positions) { hs__gltf_summary_free(&s); CHECK(0); return; }
    /* structure */
    CHECK(s.num_meshes == 1 && s.num_skins == 1 && s.num_nodes == 26);
    CHECK(s.num_joints == HS_NUM_JOINTS);
    for (int j = 0; j < HS_NUM_JOINTS && j < s.num_joints; j++) {
        CHECKF(!strcmp(s.joint_names[j], hs_joint_name(j)), "joint %d: %s", j, s.joint_names[j]);
        CHECKF(s.joint_parent[j] == hs_joint_parent(j), "joint %d parent %d", j, s.joint_parent[j]);
    }
    CHECK(s.skeleton_root == 0);
    CHECK(s.mesh_node_parent == -1);
    CHECK(s.has_normals && s.has_skin_attributes);
    CHECK(s.num_targets == want_targets);
    CHECK(s.num_animations == (want_anim ? 1 : 0));
    if (want_anim) CHECK(s.num_channels >= 15);
    CHECK(fabs(s.base_color[0] - 0.8) < 1e-6 && fabs(s.base_color[1] - 0.6) < 1e-6 && s.metallic == 0 &&
          fabs(s.roughness - 0.6) < 1e-6);

    /* the rest mesh is V(beta) refined to the level, on the limit surface */
    hs__subdiv *sd = NULL;
    CHECK_OK(hs__subdiv_create(m->nv, m->nf, m->faces, level, &sd));
    if (sd) {
        int n = hs__subdiv_num_vertices(sd);
        CHECK(s.num_vertices == n && s.num_indices == 3 * hs__subdiv_num_faces(sd));
        double *V = malloc(sizeof(double) * 3 * m->nv), *P = malloc(sizeof(double) * 3 * n), L[75];
        hs__shape_eval(m, beta, V, L);
        CHECK_OK(hs__subdiv_apply(sd, 3, V, 1, P));
        double err = 0;
        for (int v = 0; v < n && v < s.num_vertices; v++) {
            double x[3];
            from_gltf(s.positions + 3 * v, x);
            for (int k = 0; k < 3; k++) err = fmax(err, fabs(x[k] - P[3 * v + k]));
        }
        CHECKF(err < 1e-6, "rest mesh vs V(beta) refined: %.3g m", err);

        /* joints: world positions = L(beta), -Z along the bone, IBM = inverse world */
        double Rw[25 * 9], tw[25 * 3];
        double jerr = 0, ibm_err = 0, axis_err = 0, dorsal_min = 1;
        for (int j = 0; j < HS_NUM_JOINTS; j++) {
            double R[9];
            quat_to_mat(&s.joint_rotation[4 * j], R);
            int p = s.joint_parent[j];
            if (p < 0) { memcpy(&Rw[9 * j], R, sizeof R); memcpy(&tw[3 * j], &s.joint_translation[3 * j], 3 * sizeof(double)); }
            else {
                hs__m3_mul(&Rw[9 * p], R, &Rw[9 * j]);
                double d[3];
                hs__m3_mul_v(&Rw[9 * p], &s.joint_translation[3 * j], d);
                hs__v3_add(&tw[3 * p], d, &tw[3 * j]);
            }
            double x[3];
            from_gltf(&tw[3 * j], x);
            for (int k = 0; k < 3; k++) jerr = fmax(jerr, fabs(x[k] - L[3 * j + k]));
            /* world * IBM = identity */
            const double *I = &s.inverse_bind[16 * j];
            for (int r = 0; r < 3; r++)
                for (int c = 0; c < 4; c++) {
                    double v = 0;
                    for (int k = 0; k < 3; k++) v += Rw[9 * j + 3 * r + k] * I[4 * c + k];
                    v += tw[3 * j + r] * I[4 * c + 3];
                    ibm_err = fmax(ibm_err, fabs(v - (r == c)));
                }
            /* -Z along the bone (child minus joint; tips: joint minus parent) */
            int child = -1;
            if (j == 0) child = HS__J_MIDDLE;
            else
                for (int c = 0; c < 25; c++)
                    if (hs_joint_parent(c) == j) { child = c; break; }
            double bone[3], mz[3] = {-Rw[9 * j + 2], -Rw[9 * j + 5], -Rw[9 * j + 8]}, mzm[3];
            if (child >= 0) hs__v3_sub(&L[3 * child], &L[3 * j], bone);
            else hs__v3_sub(&L[3 * j], &L[3 * hs_joint_parent(j)], bone);
            from_gltf(mz, mzm);
            double nb = hs__v3_norm(bone);
            axis_err = fmax(axis_err, 1 - hs__v3_dot(mzm, bone) / nb);
            /* +Y towards the back of the hand (model +Z) */
            double y[3] = {Rw[9 * j + 1], Rw[9 * j + 4], Rw[9 * j + 7]}, ym[3];
            from_gltf(y, ym);
            dorsal_min = fmin(dorsal_min, ym[2]);
        }
        CHECKF(jerr < 1e-6, "joints vs L(beta): %.3g m", jerr);
        CHECKF(ibm_err < 1e-5, "world * inverse bind - I: %.3g", ibm_err);
        CHECKF(axis_err < 1e-9, "-Z vs bone: 1 - cos = %.3g", axis_err);
        CHECKF(dorsal_min > 0.3, "+Y dorsal: min model-Z component %.3g", dorsal_min);

        /* weights: <= 4, non-negative, sum 1, unused slots joint 0 */
        double wsum_err = 0;
        int bad_slot = 0;
        for (int v = 0; v < s.num_vertices; v++) {
            const float *jw = s.joints_weights + 8 * v;
            double sum = 0;
            for (int k = 0; k < 4; k++) {
                if (jw[4 + k] < 0) bad_slot++;
                if (jw[4 + k] == 0 && jw[k] != 0) bad_slot++;
                if (jw[k] >= HS_NUM_JOINTS) bad_slot++;
                sum += jw[4 + k];
            }
            wsum_err = fmax(wsum_err, fabs(sum - 1));
        }
        CHECK(bad_slot == 0);
        CHECKF(wsum_err < 1e-6, "weight sums: %.3g", wsum_err);
        free(V); free(P);
    }
    hs__subdiv_destroy(sd);
    hs__gltf_summary_free(&s);
}

static void test_export_template(void) {
    hs_model *m = NULL;
    CHECK_OK(hs_model_create_template(&m));
    if (!m) return;
    double beta = 1;
    char p[512];
    for (int level = 0; level <= 3; level++) {
        hs_export_options o = {0};
        o.size = sizeof o;
        o.level = level == 0 ? HS_EXPORT_LEVEL_CONTROL : level;
        o.animation = level == 2;
        snprintf(p, sizeof p, "%s/template_l%d.%s", tmpdir, level, level == 1 ? "gltf" : "glb");
        CHECK_OK(hs_export_hand(m, &beta, 1, &o, p));
        check_file(p, m, &beta, level, 0, level == 2);
    }
    /* NULL options: level 2, .glb */
    path_in(p, sizeof p, "template_default.glb");
    CHECK_OK(hs_export_hand(m, &beta, 1, NULL, p));
    check_file(p, m, &beta, 2, 0, 0);
    /* K = 1: the model file has no morph targets */
    path_in(p, sizeof p, "template_model.glb");
    CHECK_OK(hs_export_model(m, NULL, p));
    check_file(p, m, &beta, 2, 0, 0);
    hs_model_destroy(m);
}

static void test_export_k3(void) {
    hs_model *m = make_k3();
    CHECK(m != NULL);
    if (!m) return;
    double beta[3] = {1, 0.8, -1.5};
    char p[512];
    hs_export_options o = {0};
    o.size = sizeof o;
    o.morph_targets = 1;
    o.animation = 1;
    path_in(p, sizeof p, "k3_hand.glb");
    CHECK_OK(hs_export_hand(m, beta, 3, &o, p));
    check_file(p, m, beta, 2, 4, 1);
    hs__gltf_summary s;
    CHECK_OK(hs__gltf_read_summary(p, &s));
    CHECK(!strcmp(s.target_names[0], "mode_2_+3sigma") && !strcmp(s.target_names[1], "mode_2_-3sigma") &&
          !strcmp(s.target_names[2], "mode_3_+3sigma") && !strcmp(s.target_names[3], "mode_3_-3sigma"));
    hs__gltf_summary_free(&s);
    /* the model for inspection: the mean, 4 targets */
    double mean[3] = {1, 0, 0};
    path_in(p, sizeof p, "k3_model.gltf");
    CHECK_OK(hs_export_model(m, NULL, p));
    check_file(p, m, mean, 2, 4, 0);
    hs_model_destroy(m);
}

static void test_concurrent_const(void) {
    /* two exports of the same const model give identical bytes (deterministic) */
    hs_model *m = NULL;
    CHECK_OK(hs_model_create_template(&m));
    if (!m) return;
    double beta = 1;
    char a[512], b[512];
    path_in(a, sizeof a, "det_a.glb");
    path_in(b, sizeof b, "det_b.glb");
    CHECK_OK(hs_export_hand(m, &beta, 1, NULL, a));
    CHECK_OK(hs_export_hand(m, &beta, 1, NULL, b));
    long na = file_size(a), nb = file_size(b);
    CHECK(na > 0 && na == nb);
    if (na > 0 && na == nb) {
        char *x = malloc((size_t)na), *y = malloc((size_t)nb);
        FILE *fa = fopen(a, "rb"), *fb = fopen(b, "rb");
        CHECK(fread(x, 1, (size_t)na, fa) == (size_t)na && fread(y, 1, (size_t)nb, fb) == (size_t)nb);
        CHECK(memcmp(x, y, (size_t)na) == 0);
        fclose(fa); fclose(fb); free(x); free(y);
    }
    hs_model_destroy(m);
}

int main(int argc, char **argv) {
    if (argc == 3 && !strcmp(argv[1], "--write-model")) {
        hs_model *m = make_k3();
        hs_status st = m ? hs_model_save(m, argv[2]) : HS_ERR_INTERNAL;
        if (st != HS_OK) fprintf(stderr, "test_export: %s: %s\n", hs_status_str(st), hs_last_error());
        hs_model_destroy(m);
        return st == HS_OK ? 0 : 1;
    }
    snprintf(tmpdir, sizeof tmpdir, "/tmp/hs_test_export_%ld", (long)getpid());
    mkdir(tmpdir, 0755);
    RUN(test_subdiv_counts);
    RUN(test_subdiv_limit_vs_surface);
    RUN(test_weights_top4);
    RUN(test_arguments);
    RUN(test_atomic);
    RUN(test_export_template);
    RUN(test_export_k3);
    RUN(test_concurrent_const);
    char cmd[300];
    snprintf(cmd, sizeof cmd, "rm -rf '%s'", tmpdir);
    if (system(cmd) != 0) fprintf(stderr, "could not remove %s\n", tmpdir);
    return test_summary();
}
