/*
 * cli_template.c — `handshape template`: build the standard rigged template
 * hand, describe it, and write its control mesh (and joints) to files.
 */
#include "cli.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void help(FILE *f) {
    fprintf(f,
            "usage: handshape template [--out MESH.obj|MESH.ply] [--joints JOINTS.txt]\n"
            "                          [--pose PRESET]\n\n"
            "Builds the standard rigged right-hand template (the model with K = 1) and prints\n"
            "its size and proportions. --out writes the control mesh (metres, +Y towards the\n"
            "fingers, +Z dorsal); --joints writes one line per joint: name x y z parent.\n"
            "--pose writes the mesh and joints posed (linear blend skinning) instead of at rest,\n"
            "in one of the library's pose presets:");
    for (int i = 0; hs_pose_preset_name(i); i++) fprintf(f, " %s", hs_pose_preset_name(i));
    fprintf(f, "\n");
}

int cli_template(int argc, char **argv) {
    const char *out = NULL, *joints_path = NULL, *pose = NULL;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) { help(stdout); return 0; }
        else if (!strcmp(argv[i], "--out") && i + 1 < argc) out = argv[++i];
        else if (!strcmp(argv[i], "--joints") && i + 1 < argc) joints_path = argv[++i];
        else if (!strcmp(argv[i], "--pose") && i + 1 < argc) pose = argv[++i];
        else { fprintf(stderr, "handshape template: unexpected argument '%s'\n\n", argv[i]); help(stderr); return 2; }
    }
    hs_model *m = NULL;
    hs_status st = hs_model_create_template(&m);
    if (st != HS_OK) return cli_fail("building the template", st);
    int nv = hs_model_num_vertices(m), nf = hs_model_num_faces(m), nj = hs_model_num_joints(m);
    double *v = malloc(sizeof(double) * 3 * (size_t)nv), j[3 * HS_NUM_JOINTS];
    int32_t *f = malloc(sizeof(int32_t) * 3 * (size_t)nf);
    int rc = 0;
    if (!v || !f) { fprintf(stderr, "handshape template: out of memory\n"); rc = 1; goto done; }
    if ((st = hs_model_get_basis(m, 0, v, 3 * (size_t)nv, j, 3 * HS_NUM_JOINTS)) != HS_OK ||
        (st = hs_model_get_faces(m, f, 3 * (size_t)nf)) != HS_OK) {
        rc = cli_fail("reading the template", st);
        goto done;
    }
    /* Proportions are measured on the limit surface (what the model is),
     * not on the control mesh, which lies slightly outside it. */
    hs_surface *srf = NULL;
    size_t ns = 0;
    const int density = 4;
    double *sp = NULL;
    int32_t *sf = NULL;
    double *sab = NULL;
    if ((st = hs_surface_create(m, &srf)) != HS_OK) { rc = cli_fail("building the limit surface", st); goto done; }
    hs_surface_sample(srf, v, 3 * (size_t)nv, density, 0, NULL, NULL, NULL, NULL, &ns);
    sp = malloc(sizeof(double) * 3 * ns);
    sf = malloc(sizeof(int32_t) * ns);
    sab = malloc(sizeof(double) * 2 * ns);
    if (!sp || !sf || !sab ||
        (st = hs_surface_sample(srf, v, 3 * (size_t)nv, density, ns, sf, sab, sp, NULL, &ns)) != HS_OK) {
        rc = sp && sf && sab ? cli_fail("sampling the limit surface", st) : 1;
        hs_surface_destroy(srf);
        free(sp); free(sf); free(sab);
        goto done;
    }
    hs_surface_destroy(srf);
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    int ip = hs_joint_index("index-finger-phalanx-proximal"), pp = hs_joint_index("pinky-finger-phalanx-proximal");
    double y_mcp = 0.5 * (j[3 * ip + 1] + j[3 * pp + 1]), x_lo = INFINITY, x_hi = -INFINITY;
    double x_min = j[3 * ip] - 0.02, x_max = j[3 * pp] + 0.02; /* keep the thumb out of the palm width */
    for (size_t i = 0; i < ns; i++) {
        const double *q = &sp[3 * i];
        for (int e = 0; e < 3; e++) { lo[e] = fmin(lo[e], q[e]); hi[e] = fmax(hi[e], q[e]); }
        if (fabs(q[1] - y_mcp) < 0.003 && q[0] > x_min && q[0] < x_max) {
            x_lo = fmin(x_lo, q[0]);
            x_hi = fmax(x_hi, q[0]);
        }
    }
    free(sp); free(sf); free(sab);
    if (pose) {
        double theta[64] = {0}, beta[1] = {1};
        if (hs_model_num_pose_dofs(m) > 64) { fprintf(stderr, "handshape template: too many pose DOFs\n"); rc = 1; goto done; }
        if (hs_model_pose_preset(m, pose, theta, (size_t)hs_model_num_pose_dofs(m)) != HS_OK) {
            fprintf(stderr, "handshape template: %s\n", hs_last_error());
            rc = 2;
            goto done;
        }
        if ((st = hs_model_pose(m, beta, 1, theta, (size_t)hs_model_num_pose_dofs(m), v, 3 * (size_t)nv, j,
                                3 * HS_NUM_JOINTS)) != HS_OK) {
            rc = cli_fail("posing the template", st);
            goto done;
        }
    }
    printf("template hand (right): %d vertices, %d triangles, %d joints, %d pose DOFs\n", nv, nf, nj,
           hs_model_num_pose_dofs(m));
    printf("  measured on the Loop limit surface (%zu samples):\n", ns);
    printf("    hand length, wrist joint to middle fingertip: %.1f cm\n", 100 * (hi[1] - j[1]));
    printf("    palm breadth at the knuckles:                 %.1f cm\n", 100 * (x_hi - x_lo));
    printf("    bounding box:                                 %.1f x %.1f x %.1f cm\n",
           100 * (hi[0] - lo[0]), 100 * (hi[1] - lo[1]), 100 * (hi[2] - lo[2]));
    if (pose) printf("  posed: %s\n", pose);
    if (out) {
        if ((st = hs_mesh_write(out, v, 3 * (size_t)nv, f, 3 * (size_t)nf)) != HS_OK) {
            rc = cli_fail("writing the mesh", st);
            goto done;
        }
        printf("  wrote %s\n", out);
    }
    if (joints_path) {
        /* atomic like the library's writers: temp file, then rename */
        char tmp[4096];
        snprintf(tmp, sizeof tmp, "%s.tmp", joints_path);
        FILE *jf = fopen(tmp, "w");
        if (!jf) { fprintf(stderr, "handshape template: cannot write %s\n", tmp); rc = 1; goto done; }
        for (int i = 0; i < HS_NUM_JOINTS; i++)
            fprintf(jf, "%s %.9g %.9g %.9g %d\n", hs_joint_name(i), j[3 * i], j[3 * i + 1], j[3 * i + 2],
                    hs_joint_parent(i));
        if (fclose(jf) != 0 || rename(tmp, joints_path) != 0) {
            fprintf(stderr, "handshape template: writing %s failed\n", joints_path);
            remove(tmp);
            rc = 1;
            goto done;
        }
        printf("  wrote %s\n", joints_path);
    }
done:
    free(v);
    free(f);
    hs_model_destroy(m);
    return rc;
}
