/*
 * bench_fit.c — personalizing a model to a new user: hs_fit_frames on 2
 * frames x 1000 points of unseen synthetic subjects, one thread (issue 5's
 * figure: <= 200 ms with K = 6), with the mean true-surface error of each fit
 * so that speed is never bought with accuracy unnoticed.
 *
 *   build/bench_fit [--model M.hsm] [--data DIR] [--subjects 3] [--frames 2] [--reps 5]
 *                   [--iterations I] [--threads T] [--first-subject 1000]
 * Without --model, a K = 6 model is learned once (joint, 10 subjects x 3
 * frames) into DIR/model_k6.hsm; test subjects are synthesized into DIR/test
 * (first subject 1000, never used for learning; another --first-subject in
 * another DIR gives a validation set for tuning). DIR defaults to
 * /tmp/hs_bench_fit.
 */
#include "bench_util.h"
#include "bench_truth.h"
#include "handshape.h"
#include "ik.h"
#include "model.h"
#include "pose.h"

#include <jansson.h>
#include <math.h>
#include <sys/stat.h>

/* CPU time of the process: with threads = 1 it tells the work apart from
 * waiting for a busy machine's other jobs */
static double cpu_now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static int exists(const char *p) {
    struct stat st;
    return stat(p, &st) == 0;
}

static void die(const char *what) {
    fprintf(stderr, "bench_fit: %s: %s\n", what, hs_last_error());
    exit(1);
}

static void synth(const char *dir, int subjects, int frames, int first) {
    if (exists(dir)) return;
    hs_synth_options o;
    memset(&o, 0, sizeof o);
    o.size = sizeof o;
    o.seed = 1;
    o.subjects = subjects;
    o.frames_per_subject = frames;
    o.first_subject = first;
    if (hs_synth_dataset(dir, &o, NULL, NULL) != HS_OK) die(dir);
}

/* IK from a frame's noisy keypoints with the mean shape (hs_model_fit_keypoints' default sigma). */
static int ik_pose(const hs_model *m, const char *json_path, double *theta) {
    hs_scan *scan = NULL;
    hs_scan_options so;
    memset(&so, 0, sizeof so);
    so.size = sizeof so;
    so.max_points = 100;
    if (hs_scan_load(json_path, &so, &scan) != HS_OK) return 0;
    double kp[75], beta[HS__MAX_COMPONENTS] = {1};
    int32_t present[25];
    int ok = hs_scan_get_keypoints(scan, kp, 75, present, 25) == HS_OK &&
             hs_model_fit_keypoints(m, beta, (size_t)m->K, kp, 75, present, 25, 0, theta, (size_t)m->ndof,
                                    NULL) == HS_OK;
    hs_scan_destroy(scan);
    return ok;
}

/* IK with the subject's true skeleton (ground_truth.neutral_joints): what
 * the keypoints' noise alone costs, the mean skeleton's mismatch aside. */
static int ik_pose_true_skeleton(const hs_model *m, const char *json_path, double *theta) {
    json_t *root = json_load_file(json_path, 0, NULL);
    json_t *nj = json_object_get(json_object_get(root, "ground_truth"), "neutral_joints");
    double L[75];
    int ok = json_is_object(nj);
    for (int j = 0; ok && j < 25; j++) {
        json_t *v = json_object_get(nj, hs_joint_name(j));
        ok = json_is_array(v) && json_array_size(v) == 3;
        for (int c = 0; ok && c < 3; c++) L[3 * j + c] = json_number_value(json_array_get(v, (size_t)c));
    }
    json_decref(root);
    hs_scan *scan = NULL;
    hs_scan_options so;
    memset(&so, 0, sizeof so);
    so.size = sizeof so;
    so.max_points = 100;
    if (!ok || hs_scan_load(json_path, &so, &scan) != HS_OK) return 0;
    double kp[75];
    int32_t present[25];
    hs__ik_result r;
    ok = hs_scan_get_keypoints(scan, kp, 75, present, 25) == HS_OK &&
         hs__ik_solve(m, L, kp, present, hs__ik_default_sigma(m), theta, &r) == HS_OK;
    hs_scan_destroy(scan);
    return ok;
}

/* counts solver iterations (progress calls of the fit stages) */
static int count_iterations(void *user, const hs_progress *p) {
    if (strstr(p->stage, "fit")) ++*(int *)user;
    return 0;
}

int main(int argc, char **argv) {
    const char *model_path = NULL, *data = "/tmp/hs_bench_fit";
    int subjects = 3, frames = 2, reps = 5, iterations = 0, threads = 1, first = 1000;
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--model") && i + 1 < argc) model_path = argv[++i];
        else if (!strcmp(argv[i], "--data") && i + 1 < argc) data = argv[++i];
        else if (!strcmp(argv[i], "--subjects") && i + 1 < argc) subjects = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--frames") && i + 1 < argc) frames = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--reps") && i + 1 < argc) reps = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--iterations") && i + 1 < argc) iterations = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--threads") && i + 1 < argc) threads = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--first-subject") && i + 1 < argc) first = atoi(argv[++i]);
        else { fprintf(stderr, "usage: see the comment at the top of bench/bench_fit.c\n"); return 2; }
    }
    if (reps < 1) reps = 1;
    bench_print_machine("bench_fit");
    mkdir(data, 0755);
    char path[600], train[600], test[600];
    snprintf(train, sizeof train, "%s/train", data);
    snprintf(test, sizeof test, "%s/test", data);
    if (!model_path) {
        snprintf(path, sizeof path, "%s/model_k6.hsm", data);
        model_path = path;
        if (!exists(path)) {
            synth(train, 10, 3, 0);
            hs_dataset *ds = NULL;
            if (hs_dataset_open(train, &ds) != HS_OK) die(train);
            hs_learn_options lo;
            memset(&lo, 0, sizeof lo);
            lo.size = sizeof lo;
            lo.components = 6;
            hs_model *m = NULL;
            double t0 = bench_now();
            if (hs_learn(ds, &lo, NULL, NULL, &m) != HS_OK) die("learn");
            printf("  learned %s in %.0f s\n", path, bench_now() - t0);
            if (hs_model_save(m, path) != HS_OK) die(path);
            hs_model_destroy(m);
            hs_dataset_destroy(ds);
        }
    }
    synth(test, subjects, frames, first);
    hs_model *model = NULL;
    if (hs_model_load(model_path, &model) != HS_OK) die(model_path);
    hs_dataset *ds = NULL;
    if (hs_dataset_open(test, &ds) != HS_OK) die(test);
    printf("  model %s (K = %d), %d unseen subjects x %d frames, 1000 points per frame, %d thread(s)\n", model_path,
           hs_model_num_components(model), subjects, frames, threads);

    hs_fit_options fo;
    memset(&fo, 0, sizeof fo);
    fo.size = sizeof fo;
    fo.iterations = iterations;
    fo.threads = threads;
    double *all = malloc(sizeof(double) * (size_t)reps * (size_t)subjects), err_sum = 0;
    double *allc = malloc(sizeof(double) * (size_t)reps * (size_t)subjects);
    /* the same model without its pose prior, for the IK comparison */
    hs_model *generic = NULL;
    {
        hs__model_parts p = {.nv = model->nv, .nf = model->nf, .K = model->K, .ndof = model->ndof,
                             .faces = model->faces, .basis_v = model->basis_v, .basis_l = model->basis_l,
                             .skin_j = model->skin_j, .skin_w = model->skin_w, .dofs = model->dofs,
                             .beta_sigma = model->beta_sigma, .frames = model->frames};
        if (hs__model_create(&p, &generic) != HS_OK) die("model copy");
    }
    double ik_sum = 0, ikg_sum = 0, fit_sum = 0, ikt_sum = 0;
    int ik_n = 0, ikg_n = 0, fit_n = 0, ikt_n = 0;
    int nall = 0;
    for (int s = 0; s < subjects && s < hs_dataset_num_subjects(ds); s++) {
        const char *fr[16];
        int nf = 0;
        for (int f = 0; f < frames && f < hs_dataset_num_frames(ds, s) && nf < 16; f++)
            fr[nf++] = hs_dataset_frame_path(ds, s, f);
        double *t = malloc(sizeof(double) * (size_t)reps), *tc = malloc(sizeof(double) * (size_t)reps), err = 0;
        int iters = 0;
        for (int r = 0; r < reps; r++) {
            hs_fit *fit = NULL;
            double t0 = bench_now(), c0 = cpu_now();
            if (hs_fit_frames(model, fr, (size_t)nf, &fo, r == 0 ? count_iterations : NULL, &iters, &fit) != HS_OK)
                die("fit");
            t[r] = bench_now() - t0;
            tc[r] = cpu_now() - c0;
            all[nall] = t[r];
            allc[nall++] = tc[r];
            if (r == 0) {
                for (int f = 0; f < nf; f++) {
                    double mean, med, p95;
                    if (hs_fit_true_surface_error(fit, model, f, &mean, &med, &p95) != HS_OK) die("true surface error");
                    err += mean / nf;
                    double gt[HS__MAX_DOFS], th[HS__MAX_DOFS];
                    if (!true_pose(fr[f], gt, model->ndof)) continue;
                    if (hs_fit_get_pose(fit, f, th, HS__MAX_DOFS) == HS_OK) angle_error(model, th, gt, &fit_sum, &fit_n);
                    if (ik_pose(model, fr[f], th)) angle_error(model, th, gt, &ik_sum, &ik_n);
                    if (ik_pose(generic, fr[f], th)) angle_error(model, th, gt, &ikg_sum, &ikg_n);
                    if (ik_pose_true_skeleton(model, fr[f], th)) angle_error(model, th, gt, &ikt_sum, &ikt_n);
                }
            }
            hs_fit_destroy(fit);
        }
        err_sum += err;
        char what[160];
        snprintf(what, sizeof what, "subject %d: hs_fit_frames, %d frames, %d iterations (true surface %.2f mm)", s, nf,
                 iters, 1e3 * err);
        bench_report(what, bench_median(t, reps), 1, "fits", 0.200, "<= 200 ms");
        printf("  %-48s %12.1f ms CPU\n", "", 1e3 * bench_median(tc, reps));
        free(t);
        free(tc);
    }
    char what[160];
    snprintf(what, sizeof what, "all subjects: hs_fit_frames (mean true surface %.2f mm)", 1e3 * err_sum / subjects);
    bench_report(what, bench_median(all, nall), 1, "fits", 0.200, "<= 200 ms");
    printf("  %-48s %12.1f ms CPU (median; wall time is the figure, CPU time shows a busy machine)\n", "",
           1e3 * bench_median(allc, nall));
    free(all);
    free(allc);
    const double deg = 180 / 3.14159265358979;
    if (ik_n && ikg_n && fit_n)
        printf("  pose, mean |joint angle error| against the truth (twists aside): IK from the 10 mm keypoints %.2f deg"
               " (%s; generic mid-range prior: %.2f deg), after the fit %.2f deg\n",
               deg * ik_sum / ik_n, hs_model_pose_prior_dofs(model) ? "the model's learned pose prior" : "no learned prior",
               deg * ikg_sum / ikg_n, deg * fit_sum / fit_n);
    if (ikt_n)
        printf("  IK with the subject's true skeleton instead of the model's mean (oracle): %.2f deg\n",
               deg * ikt_sum / ikt_n);
    hs_model_destroy(generic);
    hs_dataset_destroy(ds);
    hs_model_destroy(model);
    return 0;
}
