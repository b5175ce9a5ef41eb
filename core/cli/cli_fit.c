/*
 * cli_fit.c — `handshape fit MODEL.hsm SCAN.json... --out HAND.glb`: fit a
 * new user's shape and poses from one or more frames, write the personalized
 * rigged hand, a JSON report and, on request, each frame's posed mesh.
 */
#include "cli.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void help(FILE *f) {
    fprintf(f,
            "usage: handshape fit (MODEL.hsm | --template) SCAN.json... --out HAND.glb\n"
            "                     [--report REPORT.json] [--meshes PREFIX] [--level L] [--animation]\n"
            "                     [--points N] [--iterations I]\n\n"
            "Personalizes the model to one user from the given frames (their sidecars): one\n"
            "shape beta for all, one pose per frame, from each frame's rough initialization.\n"
            "  --out HAND.glb     the personalized rigged hand (glTF; .glb or .gltf)\n"
            "  --report R.json    beta, poses, the keypoints' and each frame's residuals (mm) as JSON\n"
            "  --meshes PREFIX    each frame's posed fitted mesh as PREFIX_<i>.ply, in the\n"
            "                     scan's camera coordinates\n"
            "  --level L          subdivision level of the exported mesh (default 2)\n"
            "  --animation        add the preview animation to the glTF\n"
            "  --points N         points per frame (default 1000; up to ~3000 fit more closely,\n"
            "                     at ~3x the time)\n"
            "  --iterations I     solver iterations per round (default 1; at most 28 rounds, 48 when the\n"
            "                     keypoints are reweighed for their noise)\n");
}

int cli_fit(int argc, char **argv) {
    const char *model_path = NULL, *out = NULL, *report = NULL, *meshes = NULL;
    int use_template = 0, level = 0, animation = 0;
    hs_fit_options fo;
    memset(&fo, 0, sizeof fo);
    fo.size = sizeof fo;
    const char **scans = calloc((size_t)argc, sizeof(char *));
    size_t ns = 0;
    if (!scans) return 1;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) { help(stdout); free(scans); return 0; }
        else if (!strcmp(a, "--out") && v) { out = v; i++; }
        else if (!strcmp(a, "--report") && v) { report = v; i++; }
        else if (!strcmp(a, "--meshes") && v) { meshes = v; i++; }
        else if (!strcmp(a, "--level") && v) { level = atoi(v); i++; }
        else if (!strcmp(a, "--points") && v) { fo.max_points = atoi(v); i++; }
        else if (!strcmp(a, "--iterations") && v) { fo.iterations = atoi(v); i++; }
        else if (!strcmp(a, "--animation")) animation = 1;
        else if (!strcmp(a, "--template")) use_template = 1;
        else if (a[0] != '-' && !model_path && !use_template) model_path = a;
        else if (a[0] != '-') scans[ns++] = a;
        else { fprintf(stderr, "handshape fit: unexpected argument '%s'\n\n", a); help(stderr); free(scans); return 2; }
    }
    if ((!model_path && !use_template) || ns == 0 || !out) {
        fprintf(stderr, "handshape fit: %s is missing\n\n",
                !model_path && !use_template ? "the model (MODEL.hsm or --template)"
                : ns == 0                    ? "a scan (SCAN.json)"
                                             : "--out HAND.glb");
        help(stderr);
        free(scans);
        return 2;
    }
    hs_model *m = NULL;
    hs_status st = use_template ? hs_model_create_template(&m) : hs_model_load(model_path, &m);
    if (st != HS_OK) { free(scans); return cli_fail("loading the model", st); }
    hs_fit *fit = NULL;
    int rc = 0;
    st = hs_fit_frames(m, scans, ns, &fo, NULL, NULL, &fit);
    if (st != HS_OK) { rc = cli_fail("fitting", st); goto done; }
    int K = hs_model_num_components(m), nv = hs_model_num_vertices(m), nf = hs_model_num_faces(m);
    double *beta = malloc(sizeof(double) * (size_t)K);
    if (!beta) { rc = 1; goto done; }
    hs_fit_get_beta(fit, beta, (size_t)K);
    printf("fitted %zu frame%s with %s (K = %d)\n", ns, ns > 1 ? "s" : "", use_template ? "the template" : model_path, K);
    printf("  beta:");
    for (int k = 0; k < K; k++) printf(" %.3f", beta[k]);
    printf("\n");
    double kp_rms, kp_factor;
    int kp_n;
    hs_fit_get_keypoint_error(fit, &kp_rms, &kp_n, &kp_factor);
    if (kp_n > 0) {
        printf("  keypoints: %d, %.1f mm RMS from the fitted joints", kp_n, 1e3 * kp_rms);
        if (kp_factor < 1) printf(" (noisier than expected: weighed x%.2f, poses refitted)", kp_factor);
        else if (kp_factor > 1) printf(" (more precise than expected: weighed x%.2f, poses refitted)", kp_factor);
        printf("\n");
    }
    for (int i = 0; i < hs_fit_num_frames(fit); i++) {
        double mean, med, p95;
        size_t np;
        hs_fit_get_frame_error(fit, i, &mean, &med, &p95, &np);
        printf("  frame %d: %zu points, scan to fit mean %.2f mm, median %.2f mm, 95th %.2f mm  (%s)\n", i, np,
               1e3 * mean, 1e3 * med, 1e3 * p95, scans[i]);
        size_t used, wrist, far;
        if (hs_fit_get_frame_use(fit, i, &used, &wrist, &far, &mean, &med, &p95) == HS_OK && used < np) {
            printf("           the %zu it used: mean %.2f mm, median %.2f mm, 95th %.2f mm; set aside:", used,
                   1e3 * mean, 1e3 * med, 1e3 * p95);
            if (wrist) printf(" %zu beyond the wrist (forearm)%s", wrist, far ? "," : "");
            if (far) printf(" %zu on the far side (hidden from the camera)", far);
            printf("\n");
        }
        double kw[25];
        int lost = 0;
        if (hs_fit_get_keypoint_weights(fit, i, kw, 25, &lost) == HS_OK && lost > 0) {
            printf("           %d keypoint%s distrusted (far from the fitted joints, weighed down):", lost,
                   lost > 1 ? "s" : "");
            for (int j = 0, first = 1; j < 25; j++)
                if (kw[j] > 0 && kw[j] < 0.5) { printf("%s %s", first ? "" : ",", hs_joint_name(j)); first = 0; }
            printf("\n");
        }
        int restarted = 0;
        if (hs_fit_get_frame_restarted(fit, i, &restarted) == HS_OK && restarted)
            printf("           its pose fit was stuck with the hand turned (scan unexplained): refitted from "
                   "another start\n");
        if (hs_fit_true_surface_error(fit, m, i, &mean, &med, &p95) == HS_OK)
            printf("           true surface to fit (ground truth): mean %.2f mm, median %.2f mm, 95th %.2f mm\n",
                   1e3 * mean, 1e3 * med, 1e3 * p95);
    }
    hs_export_options eo;
    memset(&eo, 0, sizeof eo);
    eo.size = sizeof eo;
    eo.level = level;
    eo.animation = animation;
    if ((st = hs_export_hand(m, beta, (size_t)K, &eo, out)) != HS_OK) rc = cli_fail("exporting the hand", st);
    else printf("  wrote %s\n", out);
    free(beta);
    if (rc == 0 && report) {
        if ((st = hs_fit_write_report(fit, m, report)) != HS_OK) rc = cli_fail("writing the report", st);
        else printf("  wrote %s\n", report);
    }
    if (rc == 0 && meshes) {
        double *V = malloc(sizeof(double) * 3 * (size_t)nv);
        int32_t *F = malloc(sizeof(int32_t) * 3 * (size_t)nf);
        if (!V || !F) rc = 1;
        else hs_model_get_faces(m, F, 3 * (size_t)nf);
        for (int i = 0; rc == 0 && i < hs_fit_num_frames(fit); i++) {
            int mirrored = 0;
            hs_fit_get_posed_mesh(fit, i, V, 3 * (size_t)nv, &mirrored);
            if (mirrored) /* a mirrored hand winds the other way: keep normals outward */
                for (int f = 0; f < nf; f++) { int32_t t = F[3 * f + 1]; F[3 * f + 1] = F[3 * f + 2]; F[3 * f + 2] = t; }
            char path[4096];
            snprintf(path, sizeof path, "%s_%d.ply", meshes, i);
            if ((st = hs_mesh_write(path, V, 3 * (size_t)nv, F, 3 * (size_t)nf)) != HS_OK) rc = cli_fail("writing a mesh", st);
            else printf("  wrote %s\n", path);
            if (mirrored)
                for (int f = 0; f < nf; f++) { int32_t t = F[3 * f + 1]; F[3 * f + 1] = F[3 * f + 2]; F[3 * f + 2] = t; }
        }
        free(V);
        free(F);
    }
done:
    hs_fit_destroy(fit);
    hs_model_destroy(m);
    free(scans);
    return rc;
}
