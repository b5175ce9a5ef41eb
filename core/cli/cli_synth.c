/*
 * cli_synth.c — `handshape synth`: generate a synthetic population of depth
 * scans with ground truth (hs_synth_dataset).
 */
#define _POSIX_C_SOURCE 200809L
#include "cli.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static void help(FILE *f) {
    fprintf(f,
            "usage: handshape synth OUT_FOLDER [--subjects N] [--frames F] [--seed S] [--clean] [--full]\n"
            "                       [--noise X] [--keypoint-noise M] [--keypoint-outliers P]\n"
            "                       [--first-subject I] [--left P] [--skin-smoothing P]\n"
            "                       [--view-spread DEG] [--factored-shapes DETAIL] [--no-forearm] [--no-wall]\n\n"
            "Writes a synthetic dataset: OUT_FOLDER/subject_XXX/frame_YY.json + .png (16-bit depth, mm)\n"
            "with ground truth (true pose, keypoints, the posed true surface frame_YY_true.ply, the\n"
            "subject's neutral_true.ply and shape parameters).\n\n"
            "  --subjects N        subjects (default 20; 1..10000)\n"
            "  --frames F          frames per subject (default 5; 1..1000)\n"
            "  --seed S            random seed (default 1); the same seed gives identical files\n"
            "  --clean             no sensor noise, dropouts or flying pixels (1 mm quantization only)\n"
            "  --full              complete data: a PLY point cloud over the whole true surface per frame\n"
            "  --noise X           axial noise multiplier (default 1 = Kinect-class)\n"
            "  --keypoint-noise M  sigma of the init keypoints, metres (default 0.010; 0 = exact)\n"
            "  --keypoint-outliers P  percent of init keypoints moved 30-60 mm off, as by a\n"
            "                      tracker that loses a finger (default 0)\n"
            "  --first-subject I   index of the first subject (test populations apart from training)\n"
            "  --left P            percent of left-hand subjects (default 0)\n"
            "  --skin-smoothing P  passes of neighbour averaging of the true hands' skinning weights\n"
            "                      (default 0: the template's; 0..50): hands that bend more softly\n"
            "                      across their joints, for learning with --learn-weights\n"
            "  --view-spread DEG   azimuths about the finger axis each subject is seen from (default\n"
            "                      360: any; > 0): with less, each subject has a side of its own\n"
            "                      (palm, back, a side) and its other side is never seen\n"
            "  --factored-shapes DETAIL  shapes from six shared factors (breadth, thickness, palm and\n"
            "                      finger length, knuckles, fingertips) and the hand length, each bone's\n"
            "                      own deviation scaled by DETAIL (0..1; 0: none) instead of ~150 shape\n"
            "                      parameters drawn on their own\n"
            "  --no-forearm        do not render the forearm\n"
            "  --no-wall           empty background instead of a wall at 1.0-1.5 m\n");
}

static int parse_int(const char *s, const char *opt, int *out) {
    char *end;
    errno = 0;
    long v = strtol(s, &end, 10);
    if (errno || end == s || *end || v < -2147483647L || v > 2147483647L) {
        fprintf(stderr, "handshape synth: %s expects an integer, got '%s'\n", opt, s);
        return 0;
    }
    *out = (int)v;
    return 1;
}

static int parse_double(const char *s, const char *opt, double *out) {
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    if (errno || end == s || *end) {
        fprintf(stderr, "handshape synth: %s expects a number, got '%s'\n", opt, s);
        return 0;
    }
    *out = v;
    return 1;
}

typedef struct prog { int last_pct; int tty; } prog;

static int on_progress(void *user, const hs_progress *pr) {
    prog *p = user;
    int step = pr->step, total = pr->total;
    const char *what = pr->what;
    int pct = total > 0 ? (int)(100.0 * step / total) : 100;
    if (pct != p->last_pct || step == total) {
        fprintf(stderr, "%s  synth: %3d%%  %d/%d  %-32s%s", p->tty ? "\r" : "", pct, step, total, what,
                p->tty ? "" : "\n");
        if (p->tty && step == total) fputc('\n', stderr);
        fflush(stderr);
        p->last_pct = pct;
    }
    return 0;
}

int cli_synth(int argc, char **argv) {
    hs_synth_options o;
    memset(&o, 0, sizeof o);
    o.size = sizeof o;
    const char *out = NULL;
    double kpn = -2;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int has = i + 1 < argc;
        if (!strcmp(a, "--help") || !strcmp(a, "-h")) { help(stdout); return 0; }
        else if (!strcmp(a, "--clean")) o.clean = 1;
        else if (!strcmp(a, "--full")) o.full_visibility = 1;
        else if (!strcmp(a, "--no-forearm")) o.no_forearm = 1;
        else if (!strcmp(a, "--no-wall")) o.no_wall = 1;
        else if (!strcmp(a, "--subjects") && has) {
            if (!parse_int(argv[++i], a, &o.subjects)) return 2;
            if (o.subjects <= 0) { fprintf(stderr, "handshape synth: --subjects must be 1..10000, got %d\n", o.subjects); return 2; }
        } else if (!strcmp(a, "--frames") && has) {
            if (!parse_int(argv[++i], a, &o.frames_per_subject)) return 2;
            if (o.frames_per_subject <= 0) { fprintf(stderr, "handshape synth: --frames must be 1..1000, got %d\n", o.frames_per_subject); return 2; }
        } else if (!strcmp(a, "--seed") && has) {
            char *end;
            errno = 0;
            unsigned long long s = strtoull(argv[++i], &end, 10);
            if (errno || *end || end == argv[i] || argv[i][0] == '-') { fprintf(stderr, "handshape synth: --seed expects a non-negative integer, got '%s'\n", argv[i]); return 2; }
            o.seed = (uint64_t)s;
        } else if (!strcmp(a, "--noise") && has) {
            if (!parse_double(argv[++i], a, &o.depth_noise)) return 2;
            if (o.depth_noise <= 0) { fprintf(stderr, "handshape synth: --noise must be > 0 (use --clean for no noise), got %g\n", o.depth_noise); return 2; }
        } else if (!strcmp(a, "--keypoint-noise") && has) {
            if (!parse_double(argv[++i], a, &kpn)) return 2;
            if (kpn < 0) { fprintf(stderr, "handshape synth: --keypoint-noise must be >= 0, got %g\n", kpn); return 2; }
        } else if (!strcmp(a, "--keypoint-outliers") && has) {
            if (!parse_int(argv[++i], a, &o.keypoint_outlier_percent)) return 2;
            if (o.keypoint_outlier_percent < 0 || o.keypoint_outlier_percent > 100) {
                fprintf(stderr, "handshape synth: --keypoint-outliers must be 0..100 (percent), got %d\n",
                        o.keypoint_outlier_percent);
                return 2;
            }
        } else if (!strcmp(a, "--skin-smoothing") && has) {
            if (!parse_int(argv[++i], a, &o.skin_smoothing)) return 2;
            if (o.skin_smoothing < 0 || o.skin_smoothing > 50) {
                fprintf(stderr, "handshape synth: --skin-smoothing must be 0..50 (passes), got %d\n", o.skin_smoothing);
                return 2;
            }
        } else if (!strcmp(a, "--view-spread") && has) {
            if (!parse_double(argv[++i], a, &o.view_spread_deg)) return 2;
            if (!(o.view_spread_deg > 0 && o.view_spread_deg <= 360)) {
                fprintf(stderr, "handshape synth: --view-spread must be in (0, 360] (degrees), got %g\n",
                        o.view_spread_deg);
                return 2;
            }
        } else if (!strcmp(a, "--factored-shapes") && has) {
            if (!parse_double(argv[++i], a, &o.shape_detail)) return 2;
            if (!(o.shape_detail >= 0 && o.shape_detail <= 1)) {
                fprintf(stderr, "handshape synth: --factored-shapes must be in [0, 1] (the detail), got %g\n",
                        o.shape_detail);
                return 2;
            }
            o.factored_shapes = 1;
        } else if (!strcmp(a, "--first-subject") && has) {
            if (!parse_int(argv[++i], a, &o.first_subject)) return 2;
        } else if (!strcmp(a, "--left") && has) {
            if (!parse_int(argv[++i], a, &o.left_fraction_percent)) return 2;
        } else if (a[0] != '-' && !out) out = a;
        else { fprintf(stderr, "handshape synth: unexpected argument '%s'\n\n", a); help(stderr); return 2; }
    }
    if (!out) { fprintf(stderr, "handshape synth: OUT_FOLDER is missing\n\n"); help(stderr); return 2; }
    if (kpn != -2) o.keypoint_noise = kpn == 0 ? -1 : kpn; /* 0 on the command line: exact keypoints */
    prog p = {-1, 0};
    p.tty = isatty(2);
    hs_status st = hs_synth_dataset(out, &o, on_progress, &p);
    if (st != HS_OK) return cli_fail("synth", st);
    /* summary: count the points of every frame by loading it as the learner would */
    hs_dataset *ds = NULL;
    if ((st = hs_dataset_open(out, &ds)) != HS_OK) return cli_fail("reading the dataset back", st);
    int ns = hs_dataset_num_subjects(ds), nfr = 0;
    double raw = 0, kept = 0;
    for (int s = 0; s < ns; s++)
        for (int f = 0; f < hs_dataset_num_frames(ds, s); f++) {
            hs_scan *sc = NULL;
            if (hs_scan_load(hs_dataset_frame_path(ds, s, f), NULL, &sc) != HS_OK) continue;
            hs_scan_info info;
            if (hs_scan_get_info(sc, &info) == HS_OK) { raw += (double)info.num_raw_points; kept += (double)info.num_points; nfr++; }
            hs_scan_destroy(sc);
        }
    printf("synth: %d subjects x %d frames -> %s\n", ns, ns ? hs_dataset_num_frames(ds, 0) : 0, out);
    printf("  %s, seed %llu, first subject %d\n",
           o.full_visibility ? "complete-visibility point clouds" : (o.clean ? "clean depth images" : "noisy depth images"),
           (unsigned long long)(o.seed ? o.seed : 1), o.first_subject);
    if (nfr)
        printf("  per frame on average: %.0f raw points (valid pixels / PLY vertices), %.0f after preprocessing\n",
               raw / nfr, kept / nfr);
    hs_dataset_destroy(ds);
    return 0;
}
