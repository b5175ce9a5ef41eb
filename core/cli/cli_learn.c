/*
 * cli_learn.c — `handshape learn DATASET --out MODEL.hsm`: learn a shape
 * model from a dataset folder, with a progress bar, and save it.
 */
#include "cli.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static void help(FILE *f) {
    fprintf(f,
            "usage: handshape learn DATASET --out MODEL.hsm [--components K] [--method joint|pca|template]\n"
            "                       [--points N] [--iterations I] [--rounds R] [--robust-scale M]\n"
            "                       [--learn-weights] [--smoothness X] [--threads T]\n\n"
            "Learns a hand shape model from DATASET (one sub-folder per subject, each with\n"
            "depth frames NAME.json + NAME.png, or PLY point clouds) and writes it to MODEL.hsm.\n"
            "  --components K    shape components including the mean (default 6)\n"
            "  --method M        joint (default, the paper's joint fit), pca (each subject\n"
            "                    completed separately, then PCA), template (template + scale)\n"
            "  --points N        points per frame after preprocessing (default 1000)\n"
            "  --iterations I    solver iterations per round (default 10)\n"
            "  --rounds R        rounds of the joint fit, re-anchoring between (default 1)\n"
            "  --robust-scale M  scale of the robust kernel, metres (default 0.0025)\n"
            "  --learn-weights   learn the skinning weights too (default: the template's)\n"
            "  --smoothness X    scale of the shape regularizers (default: from the scans'\n"
            "                    noise, 1 for a Kinect-class sensor)\n"
            "  --threads T       worker threads (default 2)\n");
}

typedef struct bar { int tty; char stage[64]; double last; } bar;

static int on_progress(void *user, const hs_progress *p) {
    bar *b = user;
    int new_stage = strcmp(b->stage, p->stage) != 0;
    if (new_stage || p->elapsed - b->last > 0.2 || p->step == p->total) {
        int width = 30, fill = p->total > 0 ? (int)(width * (double)p->step / p->total) : 0;
        if (fill > width) fill = width;
        char bars[64];
        for (int i = 0; i < width; i++) bars[i] = i < fill ? '#' : '.';
        bars[width] = 0;
        if (b->tty && b->stage[0] && new_stage) fputc('\n', stderr); /* keep the finished stage's line */
        if (b->tty)
            fprintf(stderr, "\r  [%s] %-22s stage %d/%d  %4d/%-4d cost %-11.5g %6.1fs", bars, p->stage,
                    p->stage_index + 1, p->num_stages, p->step, p->total, p->cost, p->elapsed);
        else if (new_stage)
            fprintf(stderr, "  %6.1fs  stage %d/%d: %s\n", p->elapsed, p->stage_index + 1, p->num_stages, p->stage);
        snprintf(b->stage, sizeof b->stage, "%s", p->stage);
        b->last = p->elapsed;
        fflush(stderr);
    }
    return 0;
}

int cli_learn(int argc, char **argv) {
    const char *data = NULL, *out = NULL;
    hs_learn_options o;
    memset(&o, 0, sizeof o);
    o.size = sizeof o;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) { help(stdout); return 0; }
        else if (!strcmp(a, "--out") && v) { out = v; i++; }
        else if (!strcmp(a, "--components") && v) { o.components = atoi(v); i++; }
        else if (!strcmp(a, "--points") && v) { o.max_points = atoi(v); i++; }
        else if (!strcmp(a, "--iterations") && v) { o.iterations = atoi(v); i++; }
        else if (!strcmp(a, "--rounds") && v) { o.rounds = atoi(v); i++; }
        else if (!strcmp(a, "--robust-scale") && v) { o.robust_scale = atof(v); i++; }
        else if (!strcmp(a, "--threads") && v) { o.threads = atoi(v); i++; }
        else if (!strcmp(a, "--learn-weights")) o.learn_weights = 1;
        else if (!strcmp(a, "--smoothness") && v) { o.smoothness = atof(v); i++; }
        else if (!strcmp(a, "--method") && v) {
            i++;
            if (!strcmp(v, "joint")) o.method = HS_LEARN_JOINT;
            else if (!strcmp(v, "pca")) o.method = HS_LEARN_PCA;
            else if (!strcmp(v, "template")) o.method = HS_LEARN_TEMPLATE;
            else { fprintf(stderr, "handshape learn: unknown method '%s' (joint, pca, template)\n", v); return 2; }
        } else if (a[0] != '-' && !data) data = a;
        else { fprintf(stderr, "handshape learn: unexpected argument '%s'\n\n", a); help(stderr); return 2; }
    }
    if (!data || !out) {
        fprintf(stderr, "handshape learn: %s is missing\n\n", !data ? "the DATASET folder" : "--out MODEL.hsm");
        help(stderr);
        return 2;
    }
    hs_dataset *ds = NULL;
    hs_status st = hs_dataset_open(data, &ds);
    if (st != HS_OK) return cli_fail("opening the dataset", st);
    int frames = 0;
    for (int s = 0; s < hs_dataset_num_subjects(ds); s++) frames += hs_dataset_num_frames(ds, s);
    printf("learning from %s: %d subjects, %d frames\n", data, hs_dataset_num_subjects(ds), frames);
    bar b = {isatty(2), "", -1};
    hs_model *m = NULL;
    st = hs_learn(ds, &o, on_progress, &b, &m);
    if (b.tty) fputc('\n', stderr);
    hs_dataset_destroy(ds);
    if (st != HS_OK) return cli_fail("learning", st);
    st = hs_model_save(m, out);
    if (st != HS_OK) { hs_model_destroy(m); return cli_fail("saving the model", st); }
    printf("wrote %s (K = %d)\n%s\n", out, hs_model_num_components(m), hs_model_metadata(m));
    hs_model_destroy(m);
    return 0;
}
