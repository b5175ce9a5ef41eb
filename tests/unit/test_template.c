/*
 * test_template.c — the generated template hand (template_hand.c) and the
 * mesh checks / writers it relies on (mesh_check.c, mesh_io.c).
 */
#include "mesh_check.h"
#include "mesh_io.h"
#include "skeleton.h"
#include "template_hand.h"
#include "template_shape.h"
#include "topology.h"
#include "test_util.h"

#include <time.h>

static hs__template_data T;
static int T_ok = 0;

/* ---- tiny meshes with known answers ------------------------------------- */

static const double tet_v[12] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
static const int32_t tet_f[12] = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3}; /* outward */

static void test_check_tetra(void) {
    hs__mesh_report r;
    CHECK_OK(hs__mesh_analyze(4, 4, tet_f, &r));
    CHECK(r.boundary_edges == 0 && r.boundary_loops == 0);
    CHECK(r.non_manifold_edges == 0 && r.non_manifold_vertices == 0);
    CHECK(r.inconsistent_edges == 0 && r.degenerate_faces == 0);
    CHECK(r.components == 1);
    CHECKF(r.euler_characteristic == 2, "euler %d", r.euler_characteristic);
    CHECK(hs__mesh_signed_volume(4, tet_v, 4, tet_f) > 0);
    double in[3] = {0.1, 0.1, 0.1}, out[3] = {2, 2, 2};
    CHECK(fabs(hs__mesh_winding_number(4, tet_v, 4, tet_f, in) - 1.0) < 1e-9);
    CHECK(fabs(hs__mesh_winding_number(4, tet_v, 4, tet_f, out)) < 1e-9);
    int n = -1;
    CHECK_OK(hs__mesh_self_intersections(4, tet_v, 4, tet_f, 0, NULL, &n));
    CHECK(n == 0);
    /* one face removed: one boundary loop of 3 edges */
    CHECK_OK(hs__mesh_analyze(4, 3, tet_f, &r));
    CHECK(r.boundary_edges == 3 && r.boundary_loops == 1 && r.euler_characteristic == 1);
    /* one face flipped: its 3 edges are inconsistent */
    int32_t flipped[12];
    memcpy(flipped, tet_f, sizeof flipped);
    flipped[1] = 1; flipped[2] = 2;
    CHECK_OK(hs__mesh_analyze(4, 4, flipped, &r));
    CHECKF(r.inconsistent_edges == 3, "inconsistent %d", r.inconsistent_edges);
    /* a degenerate face */
    int32_t deg[3] = {0, 1, 1};
    CHECK_OK(hs__mesh_analyze(4, 1, deg, &r));
    CHECK(r.degenerate_faces == 1);
    /* bad indices */
    int32_t bad[3] = {0, 1, 4};
    CHECK_ERR(hs__mesh_analyze(4, 1, bad, &r), HS_ERR_OUT_OF_RANGE);
    CHECK_ERR(hs__mesh_analyze(4, 1, tet_f, NULL), HS_ERR_INVALID_ARGUMENT);
}

static void test_check_non_manifold(void) {
    /* three triangles on the edge 0-1 */
    const int32_t fan[9] = {0, 1, 2, 1, 0, 3, 0, 1, 4};
    hs__mesh_report r;
    CHECK_OK(hs__mesh_analyze(5, 3, fan, &r));
    CHECKF(r.non_manifold_edges == 1, "non-manifold edges %d", r.non_manifold_edges);
    /* two triangles touching at one vertex: a non-manifold vertex */
    const int32_t bow[6] = {0, 1, 2, 0, 3, 4};
    CHECK_OK(hs__mesh_analyze(5, 2, bow, &r));
    CHECKF(r.non_manifold_vertices == 1, "non-manifold vertices %d", r.non_manifold_vertices);
    CHECK(r.components == 1 && r.non_manifold_edges == 0);
    /* two separate triangles: two components */
    const int32_t two[6] = {0, 1, 2, 3, 4, 5};
    CHECK_OK(hs__mesh_analyze(6, 2, two, &r));
    CHECK(r.components == 2 && r.boundary_loops == 2);
}

static void test_check_intersections(void) {
    /* two triangles crossing each other, sharing no vertex */
    const double v[18] = {0, 0, 0, 2, 0, 0, 0, 2, 0, /* in z = 0 */
                          0.5, 0.5, -1, 0.5, 0.5, 1, 3, 3, 0.2};
    const int32_t f[6] = {0, 1, 2, 3, 4, 5};
    int n = -1;
    int32_t pairs[2] = {-1, -1};
    CHECK_OK(hs__mesh_self_intersections(6, v, 2, f, 1, pairs, &n));
    CHECKF(n == 1, "count %d", n);
    CHECK(pairs[0] == 0 && pairs[1] == 1);
    /* moved apart: none */
    double w[18];
    memcpy(w, v, sizeof w);
    for (int i = 3; i < 6; i++) w[3 * i + 0] += 5;
    CHECK_OK(hs__mesh_self_intersections(6, w, 2, f, 0, NULL, &n));
    CHECK(n == 0);
    /* coplanar overlapping triangles */
    const double c[18] = {0, 0, 0, 2, 0, 0, 0, 2, 0, 0.5, 0.5, 0, 3, 0.5, 0, 0.5, 3, 0};
    CHECK_OK(hs__mesh_self_intersections(6, c, 2, f, 0, NULL, &n));
    CHECK(n == 1);
}

static void test_writers(void) {
    char path[256];
    snprintf(path, sizeof path, "/tmp/hs_test_template_%ld.obj", (long)time(NULL));
    CHECK_OK(hs__write_obj(path, 4, tet_v, 4, tet_f));
    FILE *fp = fopen(path, "r");
    CHECK(fp != NULL);
    if (fp) {
        int nvl = 0, nfl = 0;
        char line[256];
        while (fgets(line, sizeof line, fp)) {
            if (line[0] == 'v') nvl++;
            if (line[0] == 'f') nfl++;
        }
        fclose(fp);
        CHECK(nvl == 4 && nfl == 4);
    }
    remove(path);
    char ply[300];
    snprintf(ply, sizeof ply, "%s.ply", path);
    double col[12] = {1, 0, 0, 0, 1, 0, 0, 0, 1, 0.5, 0.5, 2};
    CHECK_OK(hs__write_ply(ply, 4, tet_v, col, 4, tet_f));
    fp = fopen(ply, "r");
    CHECK(fp != NULL);
    if (fp) {
        char line[256];
        CHECK(fgets(line, sizeof line, fp) && strncmp(line, "ply", 3) == 0);
        fclose(fp);
    }
    remove(ply);
    CHECK_ERR(hs__write_obj("/nonexistent-dir/x.obj", 4, tet_v, 4, tet_f), HS_ERR_IO);
    CHECK(strstr(hs_last_error(), "/nonexistent-dir/x.obj") != NULL);
    CHECK_ERR(hs__write_obj(NULL, 4, tet_v, 4, tet_f), HS_ERR_INVALID_ARGUMENT);
}

/* ---- the template --------------------------------------------------------- */


static double mesh_dist(const double *v, int nf, const int32_t *f, const double *p) {
    double best = INFINITY;
    for (int i = 0; i < nf; i++) {
        double d = sqrt(hs__point_triangle_dist2(p, v + 3 * f[3 * i], v + 3 * f[3 * i + 1], v + 3 * f[3 * i + 2]));
        if (d < best) best = d;
    }
    return best;
}

static void test_template_build(void) {
    clock_t c0 = clock();
    hs_status st = hs__template_build(&T);
    double ms = 1e3 * (double)(clock() - c0) / CLOCKS_PER_SEC;
    CHECK_OK(st);
    T_ok = st == HS_OK;
    if (!T_ok) return;
    fprintf(stderr, "  template: %d vertices, %d faces, built in %.1f ms (cpu)\n", T.nv, T.nf, ms);
    CHECKF(T.nv >= 500 && T.nv <= 1500, "nv %d", T.nv);
    CHECK(T.nf == 2 * T.nv - 1 - 1 || T.nf > 0); /* disc: F = 2V - B - 2 + 2*0, checked below via euler */
    CHECKF(ms < 1000, "build took %.1f ms", ms); /* target 200 ms; loose bound for a loaded machine */
    CHECK_ERR(hs__template_build(NULL), HS_ERR_INVALID_ARGUMENT);
    hs__template_free(NULL);
}

static void test_template_topology(void) {
    if (!T_ok) { CHECK(T_ok); return; }
    hs__mesh_report r;
    CHECK_OK(hs__mesh_analyze(T.nv, T.nf, T.faces, &r));
    CHECK(r.non_manifold_edges == 0 && r.non_manifold_vertices == 0);
    CHECK(r.inconsistent_edges == 0 && r.degenerate_faces == 0);
    CHECKF(r.components == 1, "components %d", r.components);
    CHECKF(r.boundary_loops == 1, "boundary loops %d", r.boundary_loops);
    CHECKF(r.euler_characteristic == 1, "euler %d (a disc has 1)", r.euler_characteristic);
    CHECK(HS__TEMPLATE_Y_CUT <= -0.015 && HS__TEMPLATE_Y_CUT >= -0.025);
    /* boundary: exactly on the plane, edges of ordinary length; the rest above it */
    int *cnt = calloc((size_t)T.nv * 2, sizeof *cnt);
    double len_all = 0, len_b = 0;
    int n_all = 0, n_b = 0, below = 0, on_plane = 0;
    for (int f = 0; f < T.nf; f++)
        for (int k = 0; k < 3; k++) {
            int a = T.faces[3 * f + k], b = T.faces[3 * f + (k + 1) % 3];
            double d[3];
            hs__v3_sub(T.verts + 3 * a, T.verts + 3 * b, d);
            len_all += hs__v3_norm(d);
            n_all++;
            /* a boundary edge: no face has b -> a */
            bool twin = false;
            for (int g = 0; g < T.nf && !twin; g++)
                for (int q = 0; q < 3; q++)
                    if (T.faces[3 * g + q] == b && T.faces[3 * g + (q + 1) % 3] == a) twin = true;
            if (!twin) {
                len_b += hs__v3_norm(d);
                n_b++;
                CHECK(T.verts[3 * a + 1] == HS__TEMPLATE_Y_CUT && T.verts[3 * b + 1] == HS__TEMPLATE_Y_CUT);
            }
        }
    for (int i = 0; i < T.nv; i++) {
        if (T.verts[3 * i + 1] < HS__TEMPLATE_Y_CUT) below++;
        if (T.verts[3 * i + 1] == HS__TEMPLATE_Y_CUT) on_plane++;
    }
    CHECK(below == 0);
    CHECKF(on_plane == n_b, "on plane %d, boundary edges %d", on_plane, n_b);
    CHECK(n_b == r.boundary_edges && n_b >= 8);
    double ratio = (len_b / n_b) / (len_all / n_all);
    fprintf(stderr, "  boundary: %d edges, mean length %.2f x the mean edge\n", n_b, ratio);
    CHECKF(ratio > 0.6 && ratio < 1.8, "boundary edge length ratio %.2f", ratio);
    free(cnt);
}

static void test_template_orientation(void) {
    if (!T_ok) { CHECK(T_ok); return; }
    /* close the wrist with a fan around the boundary centroid */
    int nb = 0;
    int32_t *cap = malloc(sizeof(int32_t) * 3 * (size_t)(T.nf + 200));
    double *v = malloc(sizeof(double) * 3 * (size_t)(T.nv + 1));
    memcpy(v, T.verts, sizeof(double) * 3 * T.nv);
    memcpy(cap, T.faces, sizeof(int32_t) * 3 * T.nf);
    double c[3] = {0, 0, 0};
    int nc = 0;
    for (int i = 0; i < T.nv; i++)
        if (T.verts[3 * i + 1] == HS__TEMPLATE_Y_CUT) { hs__v3_add(c, T.verts + 3 * i, c); nc++; }
    for (int k = 0; k < 3; k++) c[k] /= nc > 0 ? nc : 1;
    memcpy(v + 3 * T.nv, c, sizeof c);
    int nf = T.nf;
    for (int f = 0; f < T.nf; f++)
        for (int k = 0; k < 3; k++) {
            int a = T.faces[3 * f + k], b = T.faces[3 * f + (k + 1) % 3];
            if (T.verts[3 * a + 1] != HS__TEMPLATE_Y_CUT || T.verts[3 * b + 1] != HS__TEMPLATE_Y_CUT) continue;
            bool twin = false;
            for (int g = 0; g < T.nf && !twin; g++)
                for (int q = 0; q < 3; q++)
                    if (T.faces[3 * g + q] == b && T.faces[3 * g + (q + 1) % 3] == a) twin = true;
            if (twin || nf >= T.nf + 200) continue;
            cap[3 * nf] = b; cap[3 * nf + 1] = a; cap[3 * nf + 2] = T.nv;
            nf++;
            nb++;
        }
    hs__mesh_report r;
    CHECK_OK(hs__mesh_analyze(T.nv + 1, nf, cap, &r));
    CHECKF(r.boundary_edges == 0 && r.inconsistent_edges == 0 && r.euler_characteristic == 2,
           "closed: boundary %d inconsistent %d euler %d", r.boundary_edges, r.inconsistent_edges,
           r.euler_characteristic);
    double vol = hs__mesh_signed_volume(T.nv + 1, v, nf, cap);
    fprintf(stderr, "  closed volume %.1f cm^3\n", vol * 1e6);
    CHECKF(vol > 200e-6 && vol < 600e-6, "volume %g m^3", vol);
    /* outward: a point outside has winding ~0, a point in the palm ~1 */
    double out[3] = {0.0, 0.05, 0.08}, palm[3] = {0.0, 0.05, -0.003};
    CHECK(fabs(hs__mesh_winding_number(T.nv + 1, v, nf, cap, out)) < 0.01);
    CHECK(fabs(hs__mesh_winding_number(T.nv + 1, v, nf, cap, palm) - 1.0) < 0.01);
    free(cap);
    free(v);
}

static void test_template_no_self_intersection(void) {
    if (!T_ok) { CHECK(T_ok); return; }
    int n = -1;
    CHECK_OK(hs__mesh_self_intersections(T.nv, T.verts, T.nf, T.faces, 0, NULL, &n));
    CHECKF(n == 0, "%d intersecting pairs", n);
    /* the Loop limit positions too */
    double *lim = malloc(sizeof(double) * 3 * T.nv);
    CHECK_OK(hs__loop_limit_positions(T.nv, T.verts, T.nf, T.faces, lim));
    CHECK_OK(hs__mesh_self_intersections(T.nv, lim, T.nf, T.faces, 0, NULL, &n));
    CHECKF(n == 0, "%d intersecting pairs in the limit positions", n);
    free(lim);
}

static void test_template_joints_inside(void) {
    if (!T_ok) { CHECK(T_ok); return; }
    CHECK(T.joints[0] == 0 && T.joints[1] == 0 && T.joints[2] == 0);
    for (int j = 0; j < HS_NUM_JOINTS; j++) {
        const double *p = T.joints + 3 * j;
        double w = hs__mesh_winding_number(T.nv, T.verts, T.nf, T.faces, p);
        CHECKF(w > 0.5, "joint %d (%s) winding number %.3f", j, hs__joint_names[j], w);
        if (j != 0) CHECKF(w > 0.9, "joint %d winding %.3f", j, w);
        double d = mesh_dist(T.verts, T.nf, T.faces, p);
        CHECKF(d > 0.0015, "joint %d (%s) only %.2f mm under the control mesh", j, hs__joint_names[j], d * 1e3);
        int seg = hs__joint_segment(j), dig = hs__joint_digit(j);
        bool tip = j != 0 && seg == (dig == 0 ? 3 : 4);
        if (tip) {
            /* 2-3 mm under the designed fingertip surface (= the limit surface) */
            hs__hand_shape s;
            hs__hand_shape_init(&s);
            double q[3] = {p[0] * 1e3, p[1] * 1e3, p[2] * 1e3};
            double depth = -hs__hand_shape_eval(&s, q);
            fprintf(stderr, "  %s: %.2f mm under the designed surface, %.2f mm under the control mesh\n",
                    hs__joint_names[j], depth, d * 1e3);
            CHECKF(depth > 2.0 && depth < 3.0, "tip joint %d at %.2f mm depth", j, depth);
            CHECKF(d > 0.0015 && d < 0.0045, "tip joint %d at %.2f mm under the control mesh", j, d * 1e3);
        }
        /* chains run distally */
        if (j != 0 && seg > 0) CHECK(p[1] > T.joints[3 * (j - 1) + 1]);
    }
}

static void test_template_limit_on_design(void) {
    if (!T_ok) { CHECK(T_ok); return; }
    hs__hand_shape s;
    hs__hand_shape_init(&s);
    double *lim = malloc(sizeof(double) * 3 * T.nv);
    CHECK_OK(hs__loop_limit_positions(T.nv, T.verts, T.nf, T.faces, lim));
    double worst = 0, mean = 0, ctrl = 0;
    for (int i = 0; i < T.nv; i++) {
        double p[3], q[3];
        for (int k = 0; k < 3; k++) { p[k] = lim[3 * i + k] * 1e3; q[k] = T.verts[3 * i + k] * 1e3; }
        double f = fabs(hs__hand_shape_eval(&s, p));
        if (f > worst && getenv("HS_TEST_VERBOSE"))
            fprintf(stderr, "    limit off %.3f mm at (%.1f %.1f %.1f)\n", f, p[0], p[1], p[2]);
        worst = fmax(worst, f);
        mean += f / T.nv;
        ctrl = fmax(ctrl, fabs(hs__hand_shape_eval(&s, q)));
    }
    fprintf(stderr, "  limit points off the design: mean %.4f mm, max %.4f mm (control points max %.3f mm)\n",
            mean, worst, ctrl);
    CHECKF(worst < 0.25 && mean < 0.01, "limit point %.3f mm off the designed surface", worst);
    CHECK(ctrl > 0.2); /* the control mesh really is inflated */
    free(lim);
}

/* our Loop limit masks agree with OpenSubdiv's limit surface at the corners */
static void test_template_limit_masks_match_opensubdiv(void) {
    if (!T_ok) { CHECK(T_ok); return; }
    double *lim = malloc(sizeof(double) * 3 * T.nv);
    CHECK_OK(hs__loop_limit_positions(T.nv, T.verts, T.nf, T.faces, lim));
    hs__limit *L = NULL;
    hs__topology *topo = NULL;
    CHECK_OK(hs__topology_create(T.nv, T.nf, T.faces, "test_template", &topo));
    if (topo) CHECK_OK(hs__limit_create(topo, &L));
    if (!L) { hs__topology_destroy(topo); free(lim); return; }
    int ms = hs__limit_max_stencil(L);
    int32_t *idx = malloc(sizeof(int32_t) * (size_t)ms);
    double *w = malloc(sizeof(double) * (size_t)ms);
    double worst = 0;
    const double ab[3][2] = {{0, 0}, {1, 0}, {0, 1}};
    for (int f = 0; f < T.nf; f++)
        for (int c = 0; c < 3; c++) {
            int n = hs__limit_stencil(L, f, ab[c][0], ab[c][1], idx, w, NULL, NULL);
            double p[3] = {0, 0, 0};
            for (int k = 0; k < n; k++)
                for (int q = 0; q < 3; q++) p[q] += w[k] * T.verts[3 * idx[k] + q];
            double d[3];
            hs__v3_sub(p, lim + 3 * T.faces[3 * f + c], d);
            worst = fmax(worst, hs__v3_norm(d));
        }
    fprintf(stderr, "  limit masks vs OpenSubdiv at the corners: max %.3g m\n", worst);
    CHECKF(worst < 1e-6, "limit positions differ from OpenSubdiv by %.3g m", worst);
    hs__limit_destroy(L);
    hs__topology_destroy(topo);
    free(idx); free(w); free(lim);
}

static void test_template_proportions(void) {
    if (!T_ok) { CHECK(T_ok); return; }
    double *lim = malloc(sizeof(double) * 3 * T.nv);
    CHECK_OK(hs__loop_limit_positions(T.nv, T.verts, T.nf, T.faces, lim));
    double ymax = -1, xmin = 1, xmax = -1, zmin = 1, zmax = -1;
    double y0 = T.joints[3 * 21 + 1], y1 = T.joints[3 * 6 + 1]; /* pinky / index MCP */
    for (int i = 0; i < T.nv; i++) {
        const double *p = lim + 3 * i;
        ymax = fmax(ymax, p[1]);
        bool thumb = false;
        for (int k = 0; k < HS_MAX_INFLUENCES; k++) {
            int j = T.skin_joint[HS_MAX_INFLUENCES * i + k];
            if (j >= 1 && j <= 4 && T.skin_weight[HS_MAX_INFLUENCES * i + k] > 0.3) thumb = true;
        }
        if (!thumb && p[1] > y0 - 0.012 && p[1] < y1) { xmin = fmin(xmin, p[0]); xmax = fmax(xmax, p[0]); }
        if (p[1] > 0.03 && p[1] < 0.07 && p[0] > -0.005 && p[0] < 0.015) { zmin = fmin(zmin, p[2]); zmax = fmax(zmax, p[2]); }
    }
    double len = ymax, br = xmax - xmin, th = zmax - zmin;
    fprintf(stderr, "  hand length %.1f mm, palm breadth %.1f mm, palm thickness %.1f mm\n", len * 1e3, br * 1e3, th * 1e3);
    CHECKF(len >= 0.180 && len <= 0.190, "hand length %.1f mm", len * 1e3);
    CHECKF(br >= 0.080 && br <= 0.090, "palm breadth %.1f mm", br * 1e3);
    CHECKF(th >= 0.022 && th <= 0.032, "palm thickness %.1f mm", th * 1e3);
    /* finger lengths (MCP to tip joint): middle longest, pinky shortest, ring ~ index */
    double L[5];
    for (int d = 1; d <= 4; d++) {
        double a[3];
        hs__v3_sub(T.joints + 3 * (5 * d + 4), T.joints + 3 * (5 * d + 1), a);
        L[d] = hs__v3_norm(a);
    }
    CHECK(L[2] > L[1] && L[2] > L[3] && L[4] < L[1] && L[4] < L[3]);
    CHECK(fabs(L[1] - L[3]) < 0.008);
    CHECK(T.joints[3 * 21 + 1] < T.joints[3 * 16 + 1]); /* pinky MCP lower */
    /* thumb on -X, 35-45 degrees from the index at the metacarpal */
    double a[3], b[3];
    hs__v3_sub(T.joints + 3 * 2, T.joints + 3 * 1, a);
    hs__v3_sub(T.joints + 3 * 9, T.joints + 3 * 6, b);
    double ang = acos(hs__v3_dot(a, b) / (hs__v3_norm(a) * hs__v3_norm(b))) * 180 / 3.14159265358979;
    fprintf(stderr, "  thumb metacarpal at %.1f deg from the index\n", ang);
    CHECK(T.joints[3 * 4] < T.joints[3 * 6] - 0.02);
    CHECKF(ang >= 35 && ang <= 45, "thumb angle %.1f", ang);
    free(lim);
}

static void test_template_quality(void) {
    if (!T_ok) { CHECK(T_ok); return; }
    double minang = 180;
    int *val = calloc((size_t)T.nv, sizeof *val);
    for (int f = 0; f < T.nf; f++)
        for (int k = 0; k < 3; k++) {
            const double *a = T.verts + 3 * T.faces[3 * f + k], *b = T.verts + 3 * T.faces[3 * f + (k + 1) % 3],
                         *c = T.verts + 3 * T.faces[3 * f + (k + 2) % 3];
            double u[3], w[3];
            hs__v3_sub(b, a, u);
            hs__v3_sub(c, a, w);
            double ang = acos(hs__v3_dot(u, w) / (hs__v3_norm(u) * hs__v3_norm(w))) * 180 / 3.14159265358979;
            minang = fmin(minang, ang);
            val[T.faces[3 * f + k]]++;
        }
    int six = 0, extreme = 0;
    for (int i = 0; i < T.nv; i++) {
        int v = val[i] + (T.verts[3 * i + 1] == HS__TEMPLATE_Y_CUT); /* faces + 1 on the boundary */
        bool bnd = T.verts[3 * i + 1] == HS__TEMPLATE_Y_CUT;
        if (!bnd && v == 6) six++;
        if (v < (bnd ? 3 : 4) || v > 10) extreme++;
    }
    fprintf(stderr, "  min angle %.2f deg, %d of %d vertices of valence 6\n", minang, six, T.nv);
    CHECKF(minang >= 15.0, "min angle %.2f", minang);
    CHECK(six > 0.6 * T.nv);
    CHECK(extreme == 0);
    free(val);
}

static void test_template_skin(void) {
    if (!T_ok) { CHECK(T_ok); return; }
    int bad_sum = 0, bad_neg = 0, bad_idx = 0, tip_w = 0, cross = 0, forearm_bad = 0, digit_bad = 0;
    for (int i = 0; i < T.nv; i++) {
        const int32_t *J = T.skin_joint + HS_MAX_INFLUENCES * i;
        const double *W = T.skin_weight + HS_MAX_INFLUENCES * i;
        double s = 0;
        int top = 0;
        for (int k = 0; k < HS_MAX_INFLUENCES; k++) {
            s += W[k];
            if (W[k] < 0) bad_neg++;
            if (J[k] < 0 || J[k] >= HS_NUM_JOINTS) { bad_idx++; continue; }
            if (W[k] == 0 && J[k] != 0) bad_idx++;
            int seg = hs__joint_segment(J[k]), dig = hs__joint_digit(J[k]);
            if (J[k] != 0 && seg == (dig == 0 ? 3 : 4) && W[k] > 0) tip_w++;
            if (W[k] > W[top]) top = k;
        }
        if (fabs(s - 1) > 1e-12) bad_sum++;
        /* a digit's vertex carries no weight of another digit's phalanges */
        int tj = J[top];
        if (tj != 0 && hs__joint_segment(tj) >= 1) {
            for (int k = 0; k < HS_MAX_INFLUENCES; k++)
                if (W[k] > 0 && J[k] != 0 && hs__joint_segment(J[k]) >= 1 &&
                    hs__joint_digit(J[k]) != hs__joint_digit(tj))
                    cross++;
        }
        if (T.verts[3 * i + 1] < -0.007 && (tj != 0 || W[top] < 0.9)) forearm_bad++;
        /* a vertex beyond a finger's PIP belongs to that finger */
        for (int d = 1; d <= 4; d++) {
            const double *pip = T.joints + 3 * (5 * d + 2);
            double dd[3];
            hs__v3_sub(T.verts + 3 * i, pip, dd);
            if (T.verts[3 * i + 1] > pip[1] && hs__v3_norm(dd) < 0.012 && hs__joint_digit(tj) != d) digit_bad++;
        }
    }
    CHECKF(bad_sum == 0, "%d sums", bad_sum);
    CHECK(bad_neg == 0 && bad_idx == 0);
    CHECKF(tip_w == 0, "%d tip weights", tip_w);
    CHECKF(cross == 0, "%d cross-digit weights", cross);
    CHECKF(forearm_bad == 0, "%d forearm vertices not on the wrist", forearm_bad);
    CHECKF(digit_bad == 0, "%d finger vertices on another digit", digit_bad);
    /* smoothness: per joint, the weight difference across an edge */
    double worst = 0;
    for (int f = 0; f < T.nf; f++)
        for (int k = 0; k < 3; k++) {
            int a = T.faces[3 * f + k], b = T.faces[3 * f + (k + 1) % 3];
            double wa[HS_NUM_JOINTS] = {0}, wb[HS_NUM_JOINTS] = {0};
            for (int q = 0; q < HS_MAX_INFLUENCES; q++) {
                wa[T.skin_joint[4 * a + q]] += T.skin_weight[4 * a + q];
                wb[T.skin_joint[4 * b + q]] += T.skin_weight[4 * b + q];
            }
            for (int j = 0; j < HS_NUM_JOINTS; j++) {
                if (fabs(wa[j] - wb[j]) > worst && getenv("HS_TEST_VERBOSE"))
                    fprintf(stderr, "    jump %.3f joint %d at (%.1f %.1f %.1f) - (%.1f %.1f %.1f) mm\n", fabs(wa[j] - wb[j]), j,
                            T.verts[3 * a] * 1e3, T.verts[3 * a + 1] * 1e3, T.verts[3 * a + 2] * 1e3,
                            T.verts[3 * b] * 1e3, T.verts[3 * b + 1] * 1e3, T.verts[3 * b + 2] * 1e3);
                worst = fmax(worst, fabs(wa[j] - wb[j]));
            }
        }
    fprintf(stderr, "  max weight jump across an edge %.3f\n", worst);
    CHECKF(worst <= 0.5, "weight jump %.3f", worst);
}

static void test_template_deterministic(void) {
    if (!T_ok) { CHECK(T_ok); return; }
    hs__template_data U;
    CHECK_OK(hs__template_build(&U));
    CHECK(U.nv == T.nv && U.nf == T.nf);
    if (U.nv == T.nv && U.nf == T.nf) {
        CHECK(memcmp(U.verts, T.verts, sizeof(double) * 3 * T.nv) == 0);
        CHECK(memcmp(U.faces, T.faces, sizeof(int32_t) * 3 * T.nf) == 0);
        CHECK(memcmp(U.joints, T.joints, sizeof T.joints) == 0);
        CHECK(memcmp(U.skin_joint, T.skin_joint, sizeof(int32_t) * 4 * T.nv) == 0);
        CHECK(memcmp(U.skin_weight, T.skin_weight, sizeof(double) * 4 * T.nv) == 0);
    }
    hs__template_free(&U);
    CHECK(U.verts == NULL && U.nv == 0);
}

int main(void) {
    RUN(test_check_tetra);
    RUN(test_check_non_manifold);
    RUN(test_check_intersections);
    RUN(test_writers);
    RUN(test_template_build);
    RUN(test_template_topology);
    RUN(test_template_orientation);
    RUN(test_template_no_self_intersection);
    RUN(test_template_joints_inside);
    RUN(test_template_limit_on_design);
    RUN(test_template_limit_masks_match_opensubdiv);
    RUN(test_template_proportions);
    RUN(test_template_quality);
    RUN(test_template_skin);
    RUN(test_template_deterministic);
    hs__template_free(&T);
    return test_summary();
}
