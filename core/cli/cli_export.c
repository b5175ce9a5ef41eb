/*
 * cli_export.c — `handshape export`: a personalized rigged hand (or the model
 * for inspection) as glTF 2.0 (.glb / .gltf), through hs_export_hand /
 * hs_export_model.
 */
#include "cli.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void help(FILE *f) {
    fprintf(f,
            "usage: handshape export (MODEL.hsm | --template) --out HAND.glb|HAND.gltf\n"
            "                        [--beta b1,b2,...] [--level L] [--animation] [--morphs]\n"
            "                        [--model-modes]\n\n"
            "Writes the personalized hand of shape beta (default: the mean, 1,0,...,0) as a\n"
            "rigged, skinned glTF 2.0 file: the neutral mesh refined by L Loop subdivision\n"
            "levels (0..4, default 2) on the limit surface, 25 WebXR-named joints, a skin.\n"
            "The format follows the extension: .glb (binary) or .gltf (one JSON file with\n"
            "the buffer embedded).\n\n"
            "  --template      use the built-in template hand (K = 1) instead of a model file\n"
            "  --beta LIST     K comma-separated shape coefficients (beta_1 is normally 1)\n"
            "  --level L       subdivision levels, 0 (the control mesh at its limit) .. 4\n"
            "  --animation     add a 3 s preview animation: open -> fist -> spread -> open\n"
            "  --morphs        add the shape modes as morph targets (+-3 sigma)\n"
            "  --model-modes   export the model for inspection instead: the mean hand with\n"
            "                  every mode as morph targets mode_k_+3sigma / mode_k_-3sigma\n\n"
            "Frame: glTF (x, y, z) = model (x, z, -y): palm down, fingers along -Z, back\n"
            "of the hand +Y, metres.\n");
}

/* Parse "a,b,c" into at most cap doubles; returns the count or -1. */
static int parse_list(const char *s, double *v, int cap) {
    int n = 0;
    const char *p = s;
    while (*p) {
        if (n >= cap) return -1;
        char *end;
        errno = 0;
        double x = strtod(p, &end);
        if (end == p || errno || !isfinite(x)) return -1;
        v[n++] = x;
        if (*end == ',') p = end + 1;
        else if (*end == '\0') p = end;
        else return -1;
    }
    return n;
}

int cli_export(int argc, char **argv) {
    const char *model_path = NULL, *out = NULL, *beta_s = NULL;
    int use_template = 0, level = 2, animation = 0, morphs = 0, model_modes = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) { help(stdout); return 0; }
        else if (!strcmp(a, "--out") && i + 1 < argc) out = argv[++i];
        else if (!strcmp(a, "--beta") && i + 1 < argc) beta_s = argv[++i];
        else if (!strcmp(a, "--level") && i + 1 < argc) {
            char *end;
            long l = strtol(argv[++i], &end, 10);
            if (*end || end == argv[i] || l < 0 || l > HS_EXPORT_MAX_LEVEL) {
                fprintf(stderr, "handshape export: --level '%s': want an integer 0..%d\n", argv[i],
                        HS_EXPORT_MAX_LEVEL);
                return 2;
            }
            level = (int)l;
        } else if (!strcmp(a, "--animation")) animation = 1;
        else if (!strcmp(a, "--morphs")) morphs = 1;
        else if (!strcmp(a, "--model-modes")) model_modes = 1;
        else if (!strcmp(a, "--template")) use_template = 1;
        else if (a[0] != '-' && !model_path) model_path = a;
        else { fprintf(stderr, "handshape export: unexpected argument '%s'\n\n", a); help(stderr); return 2; }
    }
    if (!out || (!model_path && !use_template) || (model_path && use_template)) {
        fprintf(stderr, "handshape export: give one model (MODEL.hsm or --template) and --out\n\n");
        help(stderr);
        return 2;
    }
    hs_model *m = NULL;
    hs_status st = use_template ? hs_model_create_template(&m) : hs_model_load(model_path, &m);
    if (st != HS_OK) return cli_fail(use_template ? "building the template" : model_path, st);
    int K = hs_model_num_components(m), rc = 0;
    double *beta = calloc((size_t)K + 1, sizeof *beta);
    if (!beta) { fprintf(stderr, "handshape export: out of memory\n"); hs_model_destroy(m); return 1; }
    beta[0] = 1;
    if (beta_s) {
        int n = parse_list(beta_s, beta, K + 1);
        if (n != K) {
            fprintf(stderr, "handshape export: --beta '%s': want %d finite comma-separated values (K = %d)\n",
                    beta_s, K, K);
            rc = 2;
            goto done;
        }
    }
    hs_export_options opt = {0};
    opt.size = sizeof opt;
    opt.level = level == 0 ? HS_EXPORT_LEVEL_CONTROL : level;
    opt.animation = animation;
    opt.morph_targets = morphs;
    st = model_modes ? hs_export_model(m, &opt, out) : hs_export_hand(m, beta, (size_t)K, &opt, out);
    if (st != HS_OK) { rc = cli_fail("export", st); goto done; }
    printf("wrote %s: %s, K = %d, level %d%s%s\n", out, model_modes ? "model (mean + modes)" : "personalized hand",
           K, level, animation ? ", animation" : "", (morphs || model_modes) && K > 1 ? ", morph targets" : "");
done:
    free(beta);
    hs_model_destroy(m);
    return rc;
}
