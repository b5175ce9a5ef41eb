/*
 * dump_template.c — writes the template hand as OBJ (+ joints text file,
 * "x y z" per line in metres) and prints its quality figures.
 * Not built by CMake (needs only the C files below, no C++); compile by hand, e.g.
 *   gcc -std=c11 -O2 -Icore/include -Icore/src tools/dump_template.c \
 *       core/src/{template_hand,template_shape,iso_surface,remesh,mesh_check,mesh_io,skeleton,alloc,error}.c \
 *       -lm -o /tmp/dump_template
 *   /tmp/dump_template out.obj joints.txt [weights.ply]
 */
#include "mesh_check.h"
#include "mesh_io.h"
#include "template_hand.h"

#include <stdio.h>
#include <stdlib.h>
#include <time.h>

static double now(void) {
    struct timespec ts;
    timespec_get(&ts, TIME_UTC);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

int main(int argc, char **argv) {
    if (argc < 3) {
        fprintf(stderr, "usage: %s out.obj joints.txt [weights.ply]\n", argv[0]);
        return 2;
    }
    hs__template_data t;
    double t0 = now();
    clock_t c0 = clock();
    hs_status st = hs__template_build(&t);
    clock_t c1 = clock();
    double t1 = now();
    if (st != HS_OK) {
        fprintf(stderr, "build failed: %s\n", hs_last_error());
        return 1;
    }
    printf("build %.1f ms wall, %.1f ms cpu: %d vertices, %d faces\n", 1e3 * (t1 - t0),
           1e3 * (double)(c1 - c0) / CLOCKS_PER_SEC, t.nv, t.nf);
    hs__mesh_report r;
    hs__mesh_analyze(t.nv, t.nf, t.faces, &r);
    printf("non-manifold e/v %d/%d boundary edges %d loops %d inconsistent %d degenerate %d components %d euler %d\n",
           r.non_manifold_edges, r.non_manifold_vertices, r.boundary_edges, r.boundary_loops,
           r.inconsistent_edges, r.degenerate_faces, r.components, r.euler_characteristic);
    int cnt = 0;
    double t2 = now();
    int32_t pairs[20];
    hs__mesh_self_intersections(t.nv, t.verts, t.nf, t.faces, 10, pairs, &cnt);
    printf("self-intersections %d (%.1f ms)\n", cnt, 1e3 * (now() - t2));
    for (int i = 0; i < cnt && i < 10; i++) {
        const int32_t *F = t.faces + 3 * pairs[2 * i];
        const double *p = t.verts + 3 * F[0];
        printf("  pair %d %d near %.4f %.4f %.4f\n", pairs[2 * i], pairs[2 * i + 1], p[0], p[1], p[2]);
    }
    /* angles and valence */
    double minang = 180;
    int hist[20] = {0};
    int *val = calloc((size_t)t.nv, sizeof *val);
    int nbelow[4] = {0};
    for (int f = 0; f < t.nf; f++) {
        for (int k = 0; k < 3; k++) {
            const double *a = t.verts + 3 * t.faces[3 * f + k], *b = t.verts + 3 * t.faces[3 * f + (k + 1) % 3],
                         *c = t.verts + 3 * t.faces[3 * f + (k + 2) % 3];
            double u[3], w[3];
            hs__v3_sub(b, a, u);
            hs__v3_sub(c, a, w);
            double ang = acos(hs__v3_dot(u, w) / (hs__v3_norm(u) * hs__v3_norm(w))) * 180 / 3.14159265358979;
            if (ang < minang) minang = ang;
            if (ang < 10) nbelow[0]++;
            if (ang < 15) nbelow[1]++;
            if (ang < 20) nbelow[2]++;
            if (ang < 25) nbelow[3]++;
            val[t.faces[3 * f + k]]++;
        }
    }
    printf("min angle %.2f deg; angles <10: %d <15: %d <20: %d <25: %d\n", minang, nbelow[0], nbelow[1], nbelow[2], nbelow[3]);
    int bhist[20] = {0};
    for (int i = 0; i < t.nv; i++) {
        int v = val[i];
        if (t.verts[3 * i + 1] == HS__TEMPLATE_Y_CUT) bhist[v + 1 < 19 ? v + 1 : 19]++; /* boundary: faces + 1 */
        else hist[v < 19 ? v : 19]++;
    }
    printf("valence histogram, interior:");
    for (int v = 0; v < 20; v++)
        if (hist[v]) printf(" %d:%d", v, hist[v]);
    printf("; boundary:");
    for (int v = 0; v < 20; v++)
        if (bhist[v]) printf(" %d:%d", v, bhist[v]);
    printf("\n");
    double ymax = -1, xmin = 1, xmax = -1, zmin = 1, zmax = -1;
    double *lim = malloc(sizeof(double) * 3 * t.nv);
    hs__loop_limit_positions(t.nv, t.verts, t.nf, t.faces, lim);
    for (int i = 0; i < t.nv; i++) {
        const double *p = lim + 3 * i;
        if (p[1] > ymax) ymax = p[1];
    }
    /* palm breadth at the index/pinky metacarpal heads, non-thumb vertices */
    double y0 = t.joints[3 * 21 + 1], y1 = t.joints[3 * 6 + 1];
    for (int i = 0; i < t.nv; i++) {
        const double *p = lim + 3 * i;
        bool thumb = false;
        for (int k = 0; k < 4; k++) {
            int j = t.skin_joint[4 * i + k];
            if (j >= 1 && j <= 4 && t.skin_weight[4 * i + k] > 0.3) thumb = true;
        }
        if (p[1] > y0 - 0.012 && p[1] < y1 && !thumb) {
            if (p[0] < xmin) xmin = p[0];
            if (p[0] > xmax) xmax = p[0];
        }
        if (p[1] > 0.03 && p[1] < 0.07 && p[0] > -0.005 && p[0] < 0.015) {
            if (p[2] < zmin) zmin = p[2];
            if (p[2] > zmax) zmax = p[2];
        }
    }
    printf("(Loop limit) hand length %.1f mm, palm breadth %.1f mm, palm thickness %.1f mm\n", ymax * 1e3, (xmax - xmin) * 1e3,
           (zmax - zmin) * 1e3);
    for (int j = 0; j < HS_NUM_JOINTS; j++) {
        double w = hs__mesh_winding_number(t.nv, t.verts, t.nf, t.faces, t.joints + 3 * j);
        if (w < 0.9) printf("joint %d winding %.3f\n", j, w);
    }
    {
        const double *J = t.joints;
        double a[3], b[3];
        hs__v3_sub(J + 3 * 4, J + 3 * 2, a);
        hs__v3_sub(J + 3 * 9, J + 3 * 6, b);
        double ca = hs__v3_dot(a, b) / (hs__v3_norm(a) * hs__v3_norm(b));
        hs__v3_sub(J + 3 * 2, J + 3 * 1, a);
        double c2 = hs__v3_dot(a, b) / (hs__v3_norm(a) * hs__v3_norm(b));
        printf("thumb-index angle: phalanges %.1f deg, metacarpal %.1f deg\n", acos(ca) * 57.29578, acos(c2) * 57.29578);
    }
    printf("signed volume %.1f cm^3\n", hs__mesh_signed_volume(t.nv, t.verts, t.nf, t.faces) * 1e6);
    if (hs__write_obj(argv[1], t.nv, t.verts, t.nf, t.faces) != HS_OK) {
        fprintf(stderr, "%s\n", hs_last_error());
        return 1;
    }
    FILE *fp = fopen(argv[2], "w");
    if (!fp) return 1;
    for (int j = 0; j < HS_NUM_JOINTS; j++)
        fprintf(fp, "%.9g %.9g %.9g\n", t.joints[3 * j], t.joints[3 * j + 1], t.joints[3 * j + 2]);
    fclose(fp);
    if (argc > 3) {
        /* colour by dominant joint's digit */
        static const double pal[6][3] = {{0.8, 0.8, 0.8}, {0.9, 0.2, 0.2}, {0.2, 0.8, 0.2}, {0.2, 0.3, 0.9},
                                         {0.9, 0.8, 0.1}, {0.8, 0.2, 0.8}};
        double *col = malloc(sizeof(double) * 3 * t.nv);
        for (int i = 0; i < t.nv; i++) {
            int j = t.skin_joint[4 * i];
            int d = j == 0 ? 0 : (j <= 4 ? 1 : 1 + (j - 5) / 5 + 1);
            double shade = 0.5 + 0.5 * t.skin_weight[4 * i];
            for (int k = 0; k < 3; k++) col[3 * i + k] = pal[d][k] * shade;
        }
        hs__write_ply(argv[3], t.nv, t.verts, col, t.nf, t.faces);
        free(col);
    }
    free(val);
    free(lim);
    hs__template_free(&t);
    return 0;
}
