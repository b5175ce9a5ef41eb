/*
 * cli_info.c — `handshape info MODEL.hsm`: describe a model file: format and
 * writer versions, sizes, beta sigma per component, the pose prior, the mean shape's
 * bounding box and hand length (on the Loop limit surface), and metadata.
 */
#include "cli.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void help(FILE *f) {
    fprintf(f,
            "usage: handshape info MODEL.hsm\n\n"
            "Loads a model file (validating it) and prints its format version, the library\n"
            "version that wrote it, K, vertex / face / joint / pose DOF counts, the spread\n"
            "(sigma) of each shape coefficient, the bounding box and hand length (wrist joint\n"
            "to the farthest point along +Y) of the mean shape on its limit surface, and the\n"
            "training metadata. Exits 1 if the file cannot be loaded.\n");
}

/* The two version fields of the documented header (docs/formats.md): bytes
 * 8..11 format version, 12..15 writer library version, little-endian. Only
 * read after hs_model_load accepted the file. */
static int header_versions(const char *path, unsigned *format, unsigned *writer) {
    unsigned char h[16];
    FILE *f = fopen(path, "rb");
    if (!f) return 0;
    size_t got = fread(h, 1, sizeof h, f);
    fclose(f);
    if (got != sizeof h) return 0;
    *format = h[8] | h[9] << 8 | h[10] << 16 | (unsigned)h[11] << 24;
    *writer = h[12] | h[13] << 8 | h[14] << 16 | (unsigned)h[15] << 24;
    return 1;
}

int cli_info(int argc, char **argv) {
    const char *path = NULL;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) { help(stdout); return 0; }
        if (argv[i][0] == '-' || path) {
            fprintf(stderr, "handshape info: unexpected argument '%s'\n\n", argv[i]);
            help(stderr);
            return 2;
        }
        path = argv[i];
    }
    if (!path) { fprintf(stderr, "handshape info: MODEL.hsm is missing\n\n"); help(stderr); return 2; }
    hs_model *m = NULL;
    hs_status st = hs_model_load(path, &m);
    if (st != HS_OK) return cli_fail("loading the model", st);
    int rc = 0, nv = hs_model_num_vertices(m), K = hs_model_num_components(m);
    double *v = malloc(sizeof(double) * 3 * (size_t)nv), *sigma = malloc(sizeof(double) * (size_t)K);
    double j[3 * HS_NUM_JOINTS], *sp = NULL;
    hs_surface *srf = NULL;
    if (!v || !sigma) { fprintf(stderr, "handshape info: out of memory\n"); rc = 1; goto done; }
    if ((st = hs_model_get_basis(m, 0, v, 3 * (size_t)nv, j, 3 * HS_NUM_JOINTS)) != HS_OK ||
        (st = hs_model_get_beta_sigma(m, sigma, (size_t)K)) != HS_OK) {
        rc = cli_fail("reading the model", st);
        goto done;
    }
    unsigned fv = 0, wv = 0;
    header_versions(path, &fv, &wv);
    printf("%s: handshape model, format version %u, written by library %u.%u.%u\n", path, fv, wv / 10000,
           wv / 100 % 100, wv % 100);
    printf("  K = %d shape components\n", K);
    printf("  %d vertices, %d triangles, %d joints, %d pose DOFs\n", nv, hs_model_num_faces(m),
           hs_model_num_joints(m), hs_model_num_pose_dofs(m));
    printf("  beta sigma:");
    for (int k = 0; k < K; k++) printf(" %.6g", sigma[k]);
    printf("\n");
    /* The mean shape, measured on its limit surface (what the model is). */
    size_t ns = 0;
    const int density = 4;
    if ((st = hs_surface_create(m, &srf)) != HS_OK) { rc = cli_fail("building the limit surface", st); goto done; }
    hs_surface_sample(srf, v, 3 * (size_t)nv, density, 0, NULL, NULL, NULL, NULL, &ns);
    sp = malloc(sizeof(double) * 3 * (ns ? ns : 1));
    int32_t *sf = malloc(sizeof(int32_t) * (ns ? ns : 1));
    double *sab = malloc(sizeof(double) * 2 * (ns ? ns : 1));
    if (!sp || !sf || !sab) {
        free(sf); free(sab);
        fprintf(stderr, "handshape info: out of memory\n");
        rc = 1;
        goto done;
    }
    st = hs_surface_sample(srf, v, 3 * (size_t)nv, density, ns, sf, sab, sp, NULL, &ns);
    free(sf); free(sab);
    if (st != HS_OK) { rc = cli_fail("sampling the limit surface", st); goto done; }
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (size_t i = 0; i < ns; i++)
        for (int e = 0; e < 3; e++) { lo[e] = fmin(lo[e], sp[3 * i + e]); hi[e] = fmax(hi[e], sp[3 * i + e]); }
    printf("  mean shape (limit surface, %zu samples):\n", ns);
    printf("    bounding box: %.1f x %.1f x %.1f cm, from (%.1f, %.1f, %.1f) to (%.1f, %.1f, %.1f) cm\n",
           100 * (hi[0] - lo[0]), 100 * (hi[1] - lo[1]), 100 * (hi[2] - lo[2]), 100 * lo[0], 100 * lo[1],
           100 * lo[2], 100 * hi[0], 100 * hi[1], 100 * hi[2]);
    printf("    hand length, wrist joint to middle fingertip: %.1f cm\n", 100 * (hi[1] - j[1]));
    int pn = hs_model_pose_prior_dofs(m);
    if (pn > 0) {
        double *pm = malloc(sizeof(double) * (size_t)pn), *pc = malloc(sizeof(double) * (size_t)pn * pn);
        if (pm && pc && hs_model_get_pose_prior(m, pm, (size_t)pn, pc, (size_t)pn * pn) == HS_OK) {
            double sd_lo = INFINITY, sd_hi = 0;
            for (int i = 0; i < pn; i++) {
                double sd = sqrt(pc[(size_t)i * pn + i]) * 180 / 3.14159265358979;
                sd_lo = fmin(sd_lo, sd);
                sd_hi = fmax(sd_hi, sd);
            }
            printf("  pose prior: learned, %d joint DOFs, standard deviations %.1f to %.1f degrees\n", pn, sd_lo,
                   sd_hi);
        }
        free(pm);
        free(pc);
    } else {
        printf("  pose prior: none (fits use the generic mid-range prior)\n");
    }
    const char *meta = hs_model_metadata(m);
    printf("  metadata: %s\n", meta[0] ? meta : "(none)");
done:
    hs_surface_destroy(srf);
    free(sp);
    free(v);
    free(sigma);
    hs_model_destroy(m);
    return rc;
}
