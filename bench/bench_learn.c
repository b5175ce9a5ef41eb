/*
 * bench_learn.c — learning on a synthetic population, then personalizing
 * held-out subjects: time, peak memory, and errors (point-to-surface of the
 * test scans, and true surface to fit), for the joint fit and the baselines.
 *
 *   build/bench_learn [--data DIR] [--subjects 20] [--frames 5] [--points 1000]
 *                     [--components 6] [--method joint|pca|template|all]
 *                     [--test-subjects 5] [--test-frames 2] [--rounds R] [--iterations I]
 *                     [--clean] [--full] [--no-forearm] [--learn-weights] [--smoothness X] [--shape-prior X]
 *                     [--robust-scale M] [--skin-smoothing P] [--model-skin-smoothing P]
 *                     [--models MDIR] [--train-first 0] [--test-first 1000] [--oracle | --oracle-span] [--oracle-ref pca|joint]
 *                     [--view-spread DEG] [--factored-shapes DETAIL] [--oracle-population P]
 * Data is synthesized into DIR/train_* and DIR/test_* if not there yet.
 * --models MDIR: each learned model is saved as MDIR/<method>_k<K>.hsm, and
 * one already there is loaded instead of learned (to evaluate fitting
 * changes on the same models; no learning time is reported for it).
 * --train-first: index of the first training subject (0), for another
 * training set of the same population (e.g. 100, 200: below the test
 * subjects' 1000); give each its own --models MDIR.
 * --test-first: index of the first held-out subject (1000; the fits' weights
 * were chosen on subjects from 3000, a validation set).
 * --oracle: what bounds the comparison (see oracle() and testset_models()).
 * --oracle-population P: a K-mode PCA of P other subjects' own shapes
 * (population_model()), fitted like the rest.
 */
#include "bench_util.h"
#include "bench_truth.h"
#include "evaluate.h"
#include "learn.h"
#include "synth.h"

#include <sys/resource.h>
#include <sys/stat.h>

static double g_shape_prior = HS__FIT_SHAPE_PRIOR; /* --shape-prior: multiplier of the beta prior's weight in
                                                       fitting (the library's fits: HS__FIT_SHAPE_PRIOR) */
static double g_fit_tol = 0;       /* --fit-tolerance: function tolerance of the fits (0: default) */
static int g_fit_iters = HS__FIT_ITERATIONS; /* --fit-iterations (hs_fit_frames's default) */

static long peak_rss_mb(void) {
    struct rusage ru;
    getrusage(RUSAGE_SELF, &ru);
    return ru.ru_maxrss / 1024;
}

static int exists(const char *p) {
    struct stat st;
    return stat(p, &st) == 0;
}

static double g_noise = 0, g_kp_noise = 0; /* --noise, --keypoint-noise of the synthesized data (0: defaults) */
static int g_kp_outliers = 0;                /* --keypoint-outliers: percent of gross keypoint errors */
static int g_skin_smoothing = 0;             /* --skin-smoothing: passes over the true hands' skin weights */
static int g_model_skin = 0;                 /* --model-skin-smoothing: the same passes over a loaded model's */

/* --model-skin-smoothing P: a loaded model's skin weights smoothed as the
 * synthesizer's skin_smoothing smooths the true hands' (P passes of
 * neighbour averaging over the control mesh's face edges, all 25 joints),
 * then kept on the model's 4 joint slots per vertex and renormalized. What
 * a model with the synthetic truth's skinning, as far as its slots hold it,
 * would fit: a diagnostic of what learn_weights could find. */
static void smooth_model_weights(hs_model *m, int passes) {
    const size_t nv = (size_t)m->nv, J = HS_NUM_JOINTS;
    double *w = calloc(nv * J, sizeof *w);
    if (!w) { fprintf(stderr, "out of memory\n"); exit(1); }
    for (size_t v = 0; v < nv; v++)
        for (int s = 0; s < HS_MAX_INFLUENCES; s++)
            w[v * J + (size_t)m->skin_j[HS_MAX_INFLUENCES * v + s]] += m->skin_w[HS_MAX_INFLUENCES * v + s];
    if (hs__synth_smooth_weights(m->nv, m->nf, m->faces, passes, J, w) != HS_OK) {
        fprintf(stderr, "%s\n", hs_last_error());
        exit(1);
    }
    double kept = 0;
    for (size_t v = 0; v < nv; v++) {
        double *mw = &m->skin_w[HS_MAX_INFLUENCES * v];
        for (int s = 0; s < HS_MAX_INFLUENCES; s++) {
            mw[s] = mw[s] > 0 ? w[v * J + (size_t)m->skin_j[HS_MAX_INFLUENCES * v + s]] : 0.0;
            kept += mw[s] / (double)nv;
        }
        hs__skin_normalize(mw, mw);
    }
    printf("  model skin weights smoothed %d passes; the model's slots hold %.1f %% of the smoothed weight\n", passes,
           100 * kept);
    free(w);
}
static int g_per_frame = 0;                  /* --per-frame: a FRAME line per fitted test frame */
static double g_view_spread = 0;             /* --view-spread: the training subjects' views (degrees); the
                                                held-out ones are seen from anywhere as always */

static double g_factored = -1;              /* --factored-shapes: the detail of a factored population
                                                (training and held-out alike; < 0: the default one) */
static char g_pop_tag[32] = "";              /* "_fs<detail>" in the data folders' names with it */

static void synth(const char *dir, int subjects, int frames, int first, int clean, int full, int no_forearm,
                  double view_spread) {
    if (exists(dir)) return;
    hs_synth_options o;
    memset(&o, 0, sizeof o);
    o.size = sizeof o;
    o.seed = 1;
    o.subjects = subjects;
    o.frames_per_subject = frames;
    o.first_subject = first;
    o.clean = clean;
    o.full_visibility = full;
    o.no_forearm = no_forearm;
    o.depth_noise = g_noise;
    o.keypoint_noise = g_kp_noise;
    o.keypoint_outlier_percent = g_kp_outliers;
    o.skin_smoothing = g_skin_smoothing;
    o.view_spread_deg = view_spread;
    if (g_factored >= 0) {
        o.factored_shapes = 1;
        o.shape_detail = g_factored;
    }
    double t0 = bench_now();
    if (hs_synth_dataset(dir, &o, NULL, NULL) != HS_OK) {
        fprintf(stderr, "synth %s: %s\n", dir, hs_last_error());
        exit(1);
    }
    printf("synthesized %s: %d subjects x %d frames in %.1f s\n", dir, subjects, frames, bench_now() - t0);
}

static int progress(void *user, const hs_progress *p) {
    (void)user;
    static const char *last = NULL;
    if (p->stage != last || p->step == 0)
        fprintf(stderr, "  [%.1fs] %s\n", p->elapsed, p->stage);
    last = p->stage;
    return 0;
}

/* Distances pooled over the test subjects' fits, metres. */
typedef struct eval_acc {
    double *pe, *te, *ne; /* scan to fit, true surface to fit, true neutral to fitted neutral */
    size_t npe, nte, nne;
    double t_fit;
    int subjects;
    double joint_sum; /* |L(beta) - true neutral joint|, summed */
    int joint_n;
    double bias_sum; /* signed distance of the true neutral surface to the fitted neutral, summed */
    size_t bias_n;
} eval_acc;

/* The distances of the true neutral surface g to the neutral shape V into
 * dist (g->n), from one signed query: their signed sum is returned and
 * added to *sum (their count to *n); > 0 where the true surface lies
 * outside, so a mean > 0 says the shape is too thin. */
static double neutral_distances(const hs_surface *surf, const double *V, size_t nv3, const hs__cloud *g,
                                double *dist, double *sum, size_t *n) {
    double t = 0;
    if (hs__surface_signed_distances(surf, V, nv3, g->xyz, g->n, dist) != HS_OK) {
        fprintf(stderr, "distances: %s\n", hs_last_error());
        exit(1);
    }
    for (size_t q = 0; q < g->n; q++) {
        t += dist[q];
        dist[q] = fabs(dist[q]);
    }
    *sum += t;
    *n += g->n;
    return t;
}

/* Fit the model to test subjects s0 .. s1-1 (their first frames) and pool
 * the distances into acc. */
static void evaluate_into(const hs_model *model, const hs_dataset *test, int s0, int s1, int frames, int points,
                          eval_acc *acc) {
    double *pe = acc->pe, *te = acc->te, *ne = acc->ne;
    size_t npe = acc->npe, nte = acc->nte, nne = acc->nne;
    double t_fit = acc->t_fit;
    hs_surface *surf = NULL;
    hs_surface_create(model, &surf);
    for (int s = s0; s < s1 && s < hs_dataset_num_subjects(test); s++) {
        acc->subjects++;
        hs__frames d;
        hs__frames_alloc(&d, frames, model->ndof);
        d.S = 1;
        for (int f = 0; f < frames && f < hs_dataset_num_frames(test, s); f++)
            /* initialized like hs_fit_frames: IK on the fitted model (its skeleton and pose prior) */
            if (hs__frames_add_file(&d, model, hs_dataset_frame_path(test, s, f), 0, points) != HS_OK) {
                fprintf(stderr, "load: %s\n", hs_last_error());
                exit(1);
            }
        hs__run run = {NULL, NULL, bench_now(), 0, 1, 1, g_fit_tol, 0, 0};
        hs__fit_result res = {0};
        double t0 = bench_now();
        if (hs__fit_frames(model, &d, &run, g_fit_iters, g_shape_prior, &res) != HS_OK) { fprintf(stderr, "fit: %s\n", hs_last_error()); exit(1); }
        t_fit += bench_now() - t0;
        /* data points to the fitted surface */
        pe = realloc(pe, sizeof(double) * (npe + d.N));
        for (int f = 0; f < d.F; f++) {
            size_t n0 = d.frame_first[f], n1 = d.frame_first[f + 1];
            hs__surface_distances(surf, res.P + (size_t)f * 3 * model->nv, 3 * (size_t)model->nv, d.x + 3 * n0,
                                  n1 - n0, pe + npe);
            npe += n1 - n0;
            hs__cloud gt;
            size_t nte0 = nte;
            if (hs__true_surface_points(hs_dataset_frame_path(test, s, f), &gt) == HS_OK) {
                te = realloc(te, sizeof(double) * (nte + gt.n));
                hs__surface_distances(surf, res.P + (size_t)f * 3 * model->nv, 3 * (size_t)model->nv, gt.xyz, gt.n,
                                      te + nte);
                nte += gt.n;
                hs__cloud_free(&gt);
            }
            if (g_per_frame) { /* which frames carry the mean: a wrong basin shows as a high scan residual */
                double sm, smd, sp, tm = 0, tmd = 0, tp = 0;
                size_t ns = n1 - n0;
                double *tmp = malloc(sizeof(double) * (ns + (nte - nte0) + 1));
                memcpy(tmp, pe + npe - ns, sizeof(double) * ns);
                hs__stats(tmp, ns, &sm, &smd, &sp);
                if (nte > nte0) {
                    memcpy(tmp, te + nte0, sizeof(double) * (nte - nte0));
                    hs__stats(tmp, nte - nte0, &tm, &tmd, &tp);
                }
                free(tmp);
                printf("FRAME %s scan_mean=%.4f scan_median=%.4f posed_mean=%.4f restarted=%d\n",
                       hs_dataset_frame_path(test, s, f), 1e3 * sm, 1e3 * smd, 1e3 * tm,
                       res.restarted ? res.restarted[f] : 0);
            }
        }
        /* the personalized shape alone, pose aside: the true neutral surface
         * to the fitted neutral V(beta) (both in the model frame) */
        double Lt[3 * HS_NUM_JOINTS], Lf[3 * HS_NUM_JOINTS];
        if (true_neutral_joints(hs_dataset_frame_path(test, s, 0), Lt)) {
            hs__shape_eval(model, res.beta, NULL, Lf);
            for (int j = 0; j < HS_NUM_JOINTS; j++) {
                double dx = Lf[3 * j] - Lt[3 * j], dy = Lf[3 * j + 1] - Lt[3 * j + 1], dz = Lf[3 * j + 2] - Lt[3 * j + 2];
                acc->joint_sum += sqrt(dx * dx + dy * dy + dz * dz);
                acc->joint_n++;
            }
        }
        hs__cloud gn;
        if (hs__ground_truth_points(hs_dataset_frame_path(test, s, 0), "neutral_surface", &gn) == HS_OK) {
            double *Vn = malloc(sizeof(double) * 3 * model->nv);
            hs__shape_eval(model, res.beta, Vn, NULL);
            ne = realloc(ne, sizeof(double) * (nne + gn.n));
            double bias = neutral_distances(surf, Vn, 3 * (size_t)model->nv, &gn, ne + nne, &acc->bias_sum,
                                            &acc->bias_n);
            if (g_per_frame) {
                double sum = 0;
                for (size_t q = 0; q < gn.n; q++) sum += ne[nne + q];
                printf("SUBJECT %d neutral_mean=%.4f neutral_bias=%.4f beta", s, gn.n ? 1e3 * sum / (double)gn.n : 0.0,
                       gn.n ? 1e3 * bias / (double)gn.n : 0.0);
                for (int k = 1; k < model->K; k++) printf(" %.3f", res.beta[k]);
                printf("\n");
            }
            nne += gn.n;
            free(Vn);
            hs__cloud_free(&gn);
        }
        hs__fit_result_free(&res);
        hs__frames_free(&d);
    }
    hs_surface_destroy(surf);
    acc->pe = pe; acc->te = te; acc->ne = ne;
    acc->npe = npe; acc->nte = nte; acc->nne = nne;
    acc->t_fit = t_fit;
}

/* Print the pooled errors (mm) and free them. */
static void report(eval_acc *acc, int K, int frames, const char *label) {
    double *pe = acc->pe, *te = acc->te, *ne = acc->ne;
    size_t npe = acc->npe, nte = acc->nte, nne = acc->nne;
    double t_fit = acc->t_fit;
    int subjects = acc->subjects > 0 ? acc->subjects : 1;
    double bias = acc->bias_n ? 1e3 * acc->bias_sum / (double)acc->bias_n : 0.0;
    double m1, md1, p1, m2, md2, p2, m3, md3, p3;
    hs__stats(pe, npe, &m1, &md1, &p1);
    hs__stats(te, nte, &m2, &md2, &p2);
    hs__stats(ne, nne, &m3, &md3, &p3);
    printf("  %-9s scans->fit  mean %6.3f  median %6.3f  p95 %6.3f mm | true surface->fit  mean %6.3f  median %6.3f"
           "  p95 %6.3f mm | neutral shape  mean %6.3f  median %6.3f  p95 %6.3f mm | fit %.0f ms/subject\n",
           label, 1e3 * m1, 1e3 * md1, 1e3 * p1, 1e3 * m2, 1e3 * md2, 1e3 * p2, 1e3 * m3, 1e3 * md3, 1e3 * p3,
           1e3 * t_fit / subjects);
    /* one machine-readable line for tools/experiments_report.py */
    printf("RESULT method=%s K=%d test_frames=%d scan_mean=%.4f scan_median=%.4f scan_p95=%.4f posed_mean=%.4f "
           "posed_median=%.4f posed_p95=%.4f neutral_mean=%.4f neutral_median=%.4f neutral_p95=%.4f fit_ms=%.1f "
           "neutral_bias=%.4f\n",
           label, K, frames, 1e3 * m1, 1e3 * md1, 1e3 * p1, 1e3 * m2, 1e3 * md2, 1e3 * p2, 1e3 * m3, 1e3 * md3,
           1e3 * p3, 1e3 * t_fit / subjects, bias);
    if (acc->bias_n)
        printf("  %-9s neutral shape's bias: the true surface lies %+.3f mm outside the fit on average "
               "(> 0: the fitted hand is too thin)\n", label, bias);
    if (acc->joint_n)
        printf("  %-9s skeleton L(beta) to the true neutral joints: mean %.3f mm\n", label,
               1e3 * acc->joint_sum / acc->joint_n);
    free(pe); free(te); free(ne);
    memset(acc, 0, sizeof *acc);
}

/* What the learned model makes of the subjects it was learned from, whose
 * scans it saw only in part: each training subject's shape V(beta_s) to
 * its true neutral surface, and each training frame posed with its learned
 * theta_f to the frame's true (complete) surface; mm. No fit: beta and
 * theta are learning's own (hs__learn_report). */
static void train_errors(const hs_model *model, const hs_dataset *train, int F, const double *beta,
                         const double *theta, const char *label) {
    hs_surface *surf = NULL;
    if (hs_surface_create(model, &surf) != HS_OK) { fprintf(stderr, "surface: %s\n", hs_last_error()); exit(1); }
    const int K = model->K, nd = model->ndof, S = hs_dataset_num_subjects(train);
    const size_t nv3 = 3 * (size_t)model->nv;
    double *V = malloc(sizeof(double) * nv3), *P = malloc(sizeof(double) * nv3), b[HS__MAX_COMPONENTS];
    double *ne = NULL, *te = NULL, bias = 0;
    size_t nne = 0, nte = 0, nb = 0;
    for (int s = 0, f = 0; s < S; s++) {
        memcpy(b, beta + (size_t)s * K, sizeof(double) * K);
        b[0] = 1.0; /* (the mean's coefficient) */
        hs__cloud g;
        if (hs__ground_truth_points(hs_dataset_frame_path(train, s, 0), "neutral_surface", &g) == HS_OK) {
            hs__shape_eval(model, b, V, NULL);
            ne = realloc(ne, sizeof(double) * (nne + g.n));
            neutral_distances(surf, V, nv3, &g, ne + nne, &bias, &nb);
            nne += g.n;
            hs__cloud_free(&g);
        }
        for (int q = 0; q < hs_dataset_num_frames(train, s) && f < F; q++, f++) {
            if (hs__true_surface_points(hs_dataset_frame_path(train, s, q), &g) != HS_OK) continue;
            if (hs_model_pose(model, b, (size_t)K, theta + (size_t)f * nd, (size_t)nd, P, nv3, NULL, 0) == HS_OK) {
                te = realloc(te, sizeof(double) * (nte + g.n));
                hs__surface_distances(surf, P, nv3, g.xyz, g.n, te + nte);
                nte += g.n;
            }
            hs__cloud_free(&g);
        }
    }
    double m1, md1, p1, m2, md2, p2;
    hs__stats(te, nte, &m1, &md1, &p1);
    hs__stats(ne, nne, &m2, &md2, &p2);
    printf("  %-9s training subjects, learned shapes and poses (no fit): posed true surface mean %.3f mm, "
           "neutral shape mean %.3f mm, bias %+.3f mm\n", label, 1e3 * m1, 1e3 * m2, nb ? 1e3 * bias / nb : 0.0);
    printf("TRAIN method=%s K=%d posed_mean=%.4f posed_median=%.4f posed_p95=%.4f neutral_mean=%.4f "
           "neutral_median=%.4f neutral_p95=%.4f neutral_bias=%.4f\n", label, K, 1e3 * m1, 1e3 * md1, 1e3 * p1,
           1e3 * m2, 1e3 * md2, 1e3 * p2, nb ? 1e3 * bias / nb : 0.0);
    free(V); free(P); free(ne); free(te);
    hs_surface_destroy(surf);
}

/* Fit the model to each test subject's first frames; error stats in mm. */
static void evaluate(const hs_model *model, const hs_dataset *test, int subjects, int frames, int points,
                     const char *label) {
    eval_acc acc = {0};
    evaluate_into(model, test, 0, subjects, frames, points, &acc);
    report(&acc, model->K, frames, label);
}

/* A one-shape model (K = 1): neutral mesh V and skeleton L, everything else
 * (topology, skin, joint frames, pose prior) from ref. */
static hs_model *shape_model(const hs_model *ref, const double *V, const double *L) {
    hs__model_parts p = {.nv = ref->nv, .nf = ref->nf, .K = 1, .ndof = ref->ndof, .faces = ref->faces,
                         .basis_v = V, .basis_l = L, .skin_j = ref->skin_j, .skin_w = ref->skin_w,
                         .dofs = ref->dofs, .frames = ref->frames, .pose_n = ref->pose_n,
                         .pose_mean = ref->pose_mean, .pose_cov = ref->pose_cov};
    hs_model *m = NULL;
    if (hs__model_create(&p, &m) != HS_OK) {
        fprintf(stderr, "oracle model: %s\n", hs_last_error());
        exit(1);
    }
    return m;
}

/* A model learned with the library's defaults but for method and K (the
 * oracles' models); exits on failure. */
static hs_model *learn_default(const hs_model *tmpl, const hs__frames *d, hs_learn_method method, int K,
                               const char *what) {
    hs_learn_options o;
    memset(&o, 0, sizeof o);
    o.size = sizeof o;
    o.components = K;
    o.method = method;
    hs__run run = {NULL, NULL, bench_now(), 0, 1, 2, 0, 0, 0};
    hs__learn_report rep;
    memset(&rep, 0, sizeof rep);
    hs_model *m = NULL;
    if (hs__learn_frames(tmpl, d, &o, &run, &m, &rep) != HS_OK) {
        fprintf(stderr, "oracle learn %s: %s\n", what, hs_last_error());
        exit(1);
    }
    free(rep.theta);
    free(rep.beta);
    return m;
}

/* --oracle, after the per-subject rows: the best a K-component model could
 * be expected to do, short of each subject's own shape. The PCA baseline and
 * the joint fit, each with K components, learned from `set`: the test
 * subjects' own 6 clean, complete frames each (the frames' poses seed from
 * subject and frame, so the two test poses are among them, seen whole), then
 * fitted to the test frames as every model is. A model learned from other
 * subjects should not be expected to beat these. */
static void testset_models(const hs__frames *set, int K, const hs_model *tmpl, const hs_dataset *test, int subjects,
                           int frames, int points) {
    const hs_learn_method methods[2] = {HS_LEARN_PCA, HS_LEARN_JOINT};
    const char *labels[2] = {"testset_pca", "testset_joint"};
    for (int i = 0; i < 2; i++) {
        double t0 = bench_now();
        hs_model *m = learn_default(tmpl, set, methods[i], K, labels[i]);
        printf("%s: K = %d learned from the test subjects' complete, clean frames in %.1f s\n", labels[i], m->K,
               bench_now() - t0);
        evaluate(m, test, subjects, frames, points, labels[i]);
        hs_model_destroy(m);
    }
}

/* Test subject `index`'s 6 clean, complete frames (synthesized into
 * data/oracle_subject<index>_f6 once, that folder's name into dir), opened
 * and loaded at 2000 points per frame with `model`'s rest pose; exits on
 * failure. */
static void oracle_subject(const char *data, int index, const hs_model *model, char *dir, size_t dir_size,
                           hs_dataset **ds, hs__frames *d) {
    snprintf(dir, dir_size, "%s/oracle_subject%d_f6%s", data, index, g_pop_tag);
    synth(dir, 1, 6, index, 1, 1, 0, 0);
    *ds = NULL;
    if (hs_dataset_open(dir, ds) != HS_OK || hs__frames_load_dataset(*ds, model, 2000, NULL, NULL, bench_now(), d) != HS_OK) {
        fprintf(stderr, "oracle %s: %s\n", dir, hs_last_error());
        exit(1);
    }
}

/* --oracle: what a shape model that is already right would reach. For each
 * test subject, from 6 clean, complete frames of that subject alone:
 *  - beta*: ref fitted to them; its V(beta*), L(beta*) are then held in the
 *    test fit (what ref's span does when beta is known);
 *  - own shape (unless span_only): the subject's own neutral mesh and
 *    skeleton, the PCA learner with K = 1 on those frames (the subject
 *    completed from full data).
 * Both take ref's skin and learned pose prior and are fitted to the test
 * frames as every model is: what the own shape leaves is the error of poses
 * from the partial views, which no shape model removes. */
static void oracle(const char *data, const hs_model *ref, const hs_model *tmpl, const hs_dataset *test, int subjects,
                   int first, int frames, int points, int span_only) {
    eval_acc acc_own = {0}, acc_span = {0};
    double *V = malloc(sizeof(double) * 3 * (size_t)ref->nv), L[3 * HS_NUM_JOINTS];
    if (subjects > hs_dataset_num_subjects(test)) subjects = hs_dataset_num_subjects(test);
    hs__frames set = {0}; /* every subject's 6 frames, for testset_models */
    if (!span_only && hs__frames_alloc(&set, 6 * subjects, tmpl->ndof) != HS_OK) {
        fprintf(stderr, "oracle: %s\n", hs_last_error());
        exit(1);
    }
    for (int s = 0; s < subjects; s++) {
        char dir[1024];
        hs_dataset *ds = NULL;
        hs__frames d;
        hs__fit_result res = {0};
        hs__run run = {NULL, NULL, bench_now(), 0, 1, 1, 0, 0, 0};
        oracle_subject(data, first + s, ref, dir, sizeof dir, &ds, &d);
        if (hs__fit_frames(ref, &d, &run, HS__FIT_ITERATIONS, 1.0, &res) != HS_OK) {
            fprintf(stderr, "oracle %s: %s\n", dir, hs_last_error());
            exit(1);
        }
        hs__shape_eval(ref, res.beta, V, L);
        hs_model *m = shape_model(ref, V, L);
        evaluate_into(m, test, s, s + 1, frames, points, &acc_span);
        hs_model_destroy(m);
        hs__fit_result_free(&res);
        hs__frames_free(&d);
        if (!span_only) {
            if (hs__frames_load_dataset(ds, tmpl, 2000, NULL, NULL, bench_now(), &d) != HS_OK) {
                fprintf(stderr, "oracle %s: %s\n", dir, hs_last_error());
                exit(1);
            }
            hs_model *own = learn_default(tmpl, &d, HS_LEARN_PCA, 1, dir);
            for (int f = 0; f < hs_dataset_num_frames(ds, 0); f++)
                if (hs__frames_add_file(&set, tmpl, hs_dataset_frame_path(ds, 0, f), s, points) != HS_OK) {
                    fprintf(stderr, "oracle %s: %s\n", dir, hs_last_error());
                    exit(1);
                }
            set.S = s + 1;
            m = shape_model(ref, own->basis_v, own->basis_l);
            evaluate_into(m, test, s, s + 1, frames, points, &acc_own);
            hs_model_destroy(m);
            hs_model_destroy(own);
            hs__frames_free(&d);
        }
        hs_dataset_destroy(ds);
    }
    free(V);
    report(&acc_span, ref->K, frames, "beta*");
    if (!span_only) {
        report(&acc_own, 1, frames, "oracle");
        testset_models(&set, ref->K, tmpl, test, subjects, frames, points);
        hs__frames_free(&set);
    }
}

/* --oracle-population P: the best K-dimensional linear span of the
 * population itself, as far as this bench can tell. P subjects from seed
 * `first` (disjoint from training, test and validation sets) are each
 * completed from 6 clean, complete frames (their own shapes, as oracle()
 * makes them), and the PCA of those P shapes, mean and K-1 modes of unit
 * spread, becomes a model with ref's skin and pose prior. With P >> 20
 * this is close to the population's own principal subspace: what no model
 * learned from 20 subjects' scans should be expected to beat when it is
 * fitted to the test frames as every model is. Saved as
 * MDIR/population<P>_k<K>.hsm (so --oracle-span --oracle-ref
 * population<P> gives its span with each test subject's beta*). */
static hs_model *population_model(const char *data, const hs_model *ref, const hs_model *tmpl, int P, int first,
                                  int K) {
    const int nv = ref->nv;
    const size_t nv3 = 3 * (size_t)nv, D = nv3 + 3 * HS_NUM_JOINTS;
    double *X = malloc(sizeof(double) * (size_t)P * D), *B = malloc(sizeof(double) * (size_t)K * D);
    double *beta = malloc(sizeof(double) * (size_t)P * K), *V = malloc(sizeof(double) * (size_t)K * nv3);
    double *L = malloc(sizeof(double) * (size_t)K * 3 * HS_NUM_JOINTS), *sig = calloc((size_t)K, sizeof(double));
    if (!X || !B || !beta || !V || !L || !sig || K > P) {
        fprintf(stderr, "population: out of memory, or K = %d > P = %d\n", K, P);
        exit(1);
    }
    const double t0 = bench_now();
    for (int p = 0; p < P; p++) {
        hs_dataset *ds = NULL;
        hs__frames d;
        char dir[1024];
        oracle_subject(data, first + p, tmpl, dir, sizeof dir, &ds, &d);
        hs_model *own = learn_default(tmpl, &d, HS_LEARN_PCA, 1, "population");
        memcpy(X + (size_t)p * D, own->basis_v, sizeof(double) * nv3);
        memcpy(X + (size_t)p * D + nv3, own->basis_l, sizeof(double) * 3 * HS_NUM_JOINTS);
        hs_model_destroy(own);
        hs__frames_free(&d);
        hs_dataset_destroy(ds);
        if ((p + 1) % 10 == 0) fprintf(stderr, "population: %d / %d shapes, %.0f s\n", p + 1, P, bench_now() - t0);
    }
    if (hs__pca_basis(P, nv, X, K, B, beta, V, L) != HS_OK) {
        fprintf(stderr, "population: %s\n", hs_last_error());
        exit(1);
    }
    /* the share of the shapes' variance the K-1 modes hold: mode k holds
     * lambda_k = P |B_k|^2 (B_k = sqrt(lambda_k / P) e_k) */
    double total = 0, kept = 0;
    for (int p = 0; p < P; p++)
        for (size_t i = 0; i < D; i++) total += (X[(size_t)p * D + i] - B[i]) * (X[(size_t)p * D + i] - B[i]);
    for (int k = 1; k < K; k++) {
        double q = 0; /* beta's spread over the subjects: 1, or 0 for a mode past the data's rank */
        for (size_t i = 0; i < D; i++) kept += P * B[(size_t)k * D + i] * B[(size_t)k * D + i];
        for (int p = 0; p < P; p++) q += beta[(size_t)p * K + k] * beta[(size_t)p * K + k] / P;
        sig[k] = sqrt(q);
    }
    printf("population: PCA of %d subjects' own shapes in %.0f s; %d modes hold %.1f %% of their variance\n", P,
           bench_now() - t0, K - 1, total > 0 ? 100 * kept / total : 0);
    hs__model_parts mp = {.nv = nv, .nf = ref->nf, .K = K, .ndof = ref->ndof, .faces = ref->faces,
                          .basis_v = V, .basis_l = L, .skin_j = ref->skin_j, .skin_w = ref->skin_w,
                          .dofs = ref->dofs, .beta_sigma = sig, .frames = ref->frames, .pose_n = ref->pose_n,
                          .pose_mean = ref->pose_mean, .pose_cov = ref->pose_cov};
    hs_model *m = NULL;
    if (hs__model_create(&mp, &m) != HS_OK) {
        fprintf(stderr, "population model: %s\n", hs_last_error());
        exit(1);
    }
    free(X); free(B); free(beta); free(V); free(L); free(sig);
    return m;
}

int main(int argc, char **argv) {
    const char *data = "/tmp/hs_bench_data", *method = "all", *models_dir = NULL;
    int S = 20, F = 5, N = 1000, K = 6, TS = 5, TF = 2, TFIRST = 1000, TRFIRST = 0, rounds = 0, iters = 0, clean = 0, full = 0, nofa = 0, learnw = 0;
    double smooth = 0, robust = 0;
    int oracle_mode = 0, population = 0;
    const char *oracle_ref = "pca";
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--data") && i + 1 < argc) data = argv[++i];
        else if (!strcmp(argv[i], "--subjects") && i + 1 < argc) S = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--frames") && i + 1 < argc) F = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--points") && i + 1 < argc) N = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--components") && i + 1 < argc) K = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--method") && i + 1 < argc) method = argv[++i];
        else if (!strcmp(argv[i], "--test-subjects") && i + 1 < argc) TS = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--test-first") && i + 1 < argc) TFIRST = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--train-first") && i + 1 < argc) TRFIRST = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--test-frames") && i + 1 < argc) TF = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--rounds") && i + 1 < argc) rounds = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--iterations") && i + 1 < argc) iters = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--clean")) clean = 1;
        else if (!strcmp(argv[i], "--full")) full = 1;
        else if (!strcmp(argv[i], "--no-forearm")) nofa = 1;
        else if (!strcmp(argv[i], "--learn-weights")) learnw = 1;
        else if (!strcmp(argv[i], "--shape-prior") && i + 1 < argc) g_shape_prior = atof(argv[++i]);
        else if (!strcmp(argv[i], "--fit-tolerance") && i + 1 < argc) g_fit_tol = atof(argv[++i]);
        else if (!strcmp(argv[i], "--noise") && i + 1 < argc) g_noise = atof(argv[++i]);
        else if (!strcmp(argv[i], "--keypoint-noise") && i + 1 < argc) g_kp_noise = atof(argv[++i]);
        else if (!strcmp(argv[i], "--keypoint-outliers") && i + 1 < argc) g_kp_outliers = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--skin-smoothing") && i + 1 < argc) g_skin_smoothing = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--model-skin-smoothing") && i + 1 < argc) g_model_skin = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--fit-iterations") && i + 1 < argc) g_fit_iters = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--smoothness") && i + 1 < argc) smooth = atof(argv[++i]);
        else if (!strcmp(argv[i], "--robust-scale") && i + 1 < argc) robust = atof(argv[++i]);
        else if (!strcmp(argv[i], "--models") && i + 1 < argc) models_dir = argv[++i];
        else if (!strcmp(argv[i], "--per-frame")) g_per_frame = 1;
        else if (!strcmp(argv[i], "--view-spread") && i + 1 < argc) g_view_spread = atof(argv[++i]);
        else if (!strcmp(argv[i], "--factored-shapes") && i + 1 < argc) g_factored = atof(argv[++i]);
        else if (!strcmp(argv[i], "--oracle")) oracle_mode = 1;
        else if (!strcmp(argv[i], "--oracle-span")) oracle_mode = 2;
        else if (!strcmp(argv[i], "--oracle-ref") && i + 1 < argc) oracle_ref = argv[++i];
        else if (!strcmp(argv[i], "--oracle-population") && i + 1 < argc) population = atoi(argv[++i]);
        else { fprintf(stderr, "unknown argument %s\n", argv[i]); return 2; }
    }
    if (TRFIRST < 0 || (TRFIRST < TFIRST + TS && TFIRST < TRFIRST + S)) {
        fprintf(stderr, "--train-first %d: training subjects %d-%d overlap the held-out %d-%d\n", TRFIRST, TRFIRST,
                TRFIRST + S - 1, TFIRST, TFIRST + TS - 1);
        return 2;
    }
    bench_print_machine("bench_learn");
    mkdir(data, 0755);
    char train[1024], test[1024];
    char tag[128] = "", part[48];
    if (nofa) strcat(tag, "_noarm");
    if (g_noise > 0) { snprintf(part, sizeof part, "_n%g", g_noise); strcat(tag, part); }
    if (g_kp_noise != 0) { snprintf(part, sizeof part, "_kp%g", g_kp_noise); strcat(tag, part); }
    if (g_kp_outliers != 0) { snprintf(part, sizeof part, "_kpo%d", g_kp_outliers); strcat(tag, part); }
    if (g_skin_smoothing != 0) { snprintf(part, sizeof part, "_skin%d", g_skin_smoothing); strcat(tag, part); }
    if (g_factored >= 0) {
        snprintf(g_pop_tag, sizeof g_pop_tag, "_fs%g", g_factored);
        strcat(tag, g_pop_tag);
    }
    char vs_tag[32] = "";
    if (g_view_spread > 0 && g_view_spread < 360) snprintf(vs_tag, sizeof vs_tag, "_vs%g", g_view_spread);
    char train_tag[32] = "";
    if (TRFIRST != 0) snprintf(train_tag, sizeof train_tag, "_from%d", TRFIRST); /* another training set */
    snprintf(train, sizeof train, "%s/train_s%d_f%d%s%s%s%s%s", data, S, F, clean ? "_clean" : "", full ? "_full" : "",
             tag, vs_tag, train_tag);
    char first_tag[32] = "";
    if (TFIRST != 1000) snprintf(first_tag, sizeof first_tag, "_from%d", TFIRST); /* e.g. a validation set */
    snprintf(test, sizeof test, "%s/test_s%d_f%d%s%s%s%s", data, TS, TF, clean ? "_clean" : "", full ? "_full" : "", tag,
             first_tag);
    synth(train, S, F, TRFIRST, clean, full, nofa, g_view_spread);
    synth(test, TS, TF, TFIRST, clean, full, nofa, 0);
    hs_dataset *dtr = NULL, *dte = NULL;
    if (hs_dataset_open(train, &dtr) != HS_OK || hs_dataset_open(test, &dte) != HS_OK) {
        fprintf(stderr, "dataset: %s\n", hs_last_error());
        return 1;
    }
    hs_model *tmpl = NULL;
    hs_model_create_template(&tmpl);
    double t0 = bench_now();
    hs__frames d;
    if (hs__frames_load_dataset(dtr, tmpl, N, NULL, NULL, t0, &d) != HS_OK) {
        fprintf(stderr, "load: %s\n", hs_last_error());
        return 1;
    }
    printf("training data: %d subjects, %d frames, %zu points, loaded in %.2f s\n", d.S, d.F, d.N, bench_now() - t0);
    const char *methods[3] = {"template", "pca", "joint"};
    for (int mth = 0; mth < 3; mth++) {
        if (strcmp(method, "all") && strcmp(method, methods[mth])) continue;
        hs_learn_options o;
        memset(&o, 0, sizeof o);
        o.size = sizeof o;
        o.components = K;
        o.method = mth == 0 ? HS_LEARN_TEMPLATE : mth == 1 ? HS_LEARN_PCA : HS_LEARN_JOINT;
        o.rounds = rounds;
        o.iterations = iters;
        o.learn_weights = learnw;
        o.smoothness = smooth;
        o.robust_scale = robust; /* metres, learning's Cauchy scale (0: the library's default); fits keep theirs */
        hs__run run = {progress, NULL, bench_now(), 0, 1, 2, 0, 0, 0};
        hs_model *model = NULL;
        hs__learn_report rep;
        memset(&rep, 0, sizeof rep);
        char mpath[700] = "";
        if (models_dir) {
            mkdir(models_dir, 0755);
            snprintf(mpath, sizeof mpath, "%s/%s_k%d.hsm", models_dir, methods[mth], K);
            if (exists(mpath)) {
                if (hs_model_load(mpath, &model) != HS_OK) { fprintf(stderr, "%s\n", hs_last_error()); return 1; }
                printf("%s: K = %d loaded from %s (not learned here)\n", methods[mth], model->K, mpath);
                if (g_model_skin > 0) smooth_model_weights(model, g_model_skin);
                evaluate(model, dte, TS, TF, N, methods[mth]);
                hs_model_destroy(model);
                continue;
            }
        }
        t0 = bench_now();
        if (hs__learn_frames(tmpl, &d, &o, &run, &model, &rep) != HS_OK) {
            fprintf(stderr, "learn %s: %s\n", methods[mth], hs_last_error());
            return 1;
        }
        double t_learn = bench_now() - t0;
        printf("LEARN method=%s K=%d subjects=%d frames=%d points=%zu seconds=%.1f peak_mib=%ld\n", methods[mth],
               model->K, d.S, d.F, d.N, t_learn, peak_rss_mb());
        printf("%s: K = %d learned in %.1f s, peak memory %ld MiB", methods[mth], model->K, t_learn, peak_rss_mb());
        if (mth == 2) printf(", training points to model: mean %.3f mm (template %.3f mm)", 1e3 * rep.train_error,
                             1e3 * rep.template_error);
        printf("\n");
        if (rep.theta) { /* the training frames' final poses against the truth */
            double sum = 0, gt[HS__MAX_DOFS];
            int cnt = 0, f = 0;
            for (int s = 0; s < hs_dataset_num_subjects(dtr); s++)
                for (int q = 0; q < hs_dataset_num_frames(dtr, s) && f < d.F; q++, f++)
                    if (true_pose(hs_dataset_frame_path(dtr, s, q), gt, tmpl->ndof))
                        angle_error(tmpl, rep.theta + (size_t)f * tmpl->ndof, gt, &sum, &cnt);
            if (cnt) printf("  training poses, mean |joint angle error| against the truth (twists aside): %.2f deg\n",
                            sum / cnt * 180 / 3.14159265358979);
            if (rep.beta) train_errors(model, dtr, d.F, rep.beta, rep.theta, methods[mth]);
            free(rep.theta);
        }
        free(rep.beta);
        if (mpath[0] && hs_model_save(model, mpath) != HS_OK) fprintf(stderr, "%s\n", hs_last_error());
        evaluate(model, dte, TS, TF, N, methods[mth]);
        hs_model_destroy(model);
    }
    if (oracle_mode) {
        char rpath[700];
        hs_model *ref = NULL;
        snprintf(rpath, sizeof rpath, "%s/%s_k%d.hsm", models_dir ? models_dir : ".", oracle_ref, K);
        if (!models_dir || hs_model_load(rpath, &ref) != HS_OK) {
            fprintf(stderr, "--oracle takes its reference model from --models DIR (%s_k%d.hsm): %s\n", oracle_ref, K,
                    models_dir ? hs_last_error() : "no --models");
            return 1;
        }
        oracle(data, ref, tmpl, dte, TS, TFIRST, TF, N, oracle_mode == 2);
        hs_model_destroy(ref);
    }
    if (population > 0) {
        char rpath[700], label[32];
        hs_model *ref = NULL;
        snprintf(rpath, sizeof rpath, "%s/joint_k%d.hsm", models_dir ? models_dir : ".", K);
        if (!models_dir || hs_model_load(rpath, &ref) != HS_OK) {
            fprintf(stderr, "--oracle-population takes skin and pose prior from --models DIR (joint_k%d.hsm): %s\n", K,
                    models_dir ? hs_last_error() : "no --models");
            return 1;
        }
        hs_model *pm = population_model(data, ref, tmpl, population, 20000, K);
        snprintf(label, sizeof label, "population%d", population);
        snprintf(rpath, sizeof rpath, "%s/%s_k%d.hsm", models_dir, label, K);
        if (hs_model_save(pm, rpath) != HS_OK) fprintf(stderr, "%s\n", hs_last_error());
        evaluate(pm, dte, TS, TF, N, label);
        hs_model_destroy(pm);
        hs_model_destroy(ref);
    }
    hs__frames_free(&d);
    hs_model_destroy(tmpl);
    hs_dataset_destroy(dtr);
    hs_dataset_destroy(dte);
    return 0;
}
