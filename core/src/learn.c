/*
 * learn.c — learning a hand shape model from many subjects' partial scans
 * (and the baselines it is compared with), and fitting a model to new frames.
 *
 * Joint learning (the paper's method), in stages, the last one joint:
 *  1. pose fit: every frame's pose and correspondences on the template;
 *  2. subject fit: each subject's own neutral mesh and skeleton (a free,
 *     smooth deformation of the template) with its frames' poses;
 *  3. PCA over the subjects' shapes gives a starting basis (mean + K-1
 *     modes) and each subject's beta: this is where the PCA baseline stops;
 *  4. joint fit: bases V_k, L_k, skinning weights, every beta, every pose and
 *     every correspondence together, with re-anchoring between rounds.
 */
#include "learn.h"
#include "learn_jobs.h"

#include "linalg.h"
#include "skeleton.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* o: the caller's options (a struct of any earlier size) with defaults.
 * Returns 1 if the smoothness was left to the library (0: chosen from the
 * data's noise, stage 2b of hs__learn_frames). */
static int options_defaults(const hs_learn_options *in, hs_learn_options *o) {
    memset(o, 0, sizeof *o);
    if (in) memcpy(o, in, in->size < sizeof *o ? in->size : sizeof *o);
    o->size = sizeof *o;
    if (o->components == 0) o->components = 6;
    if (o->max_points == 0) o->max_points = 1000;
    if (o->iterations == 0) o->iterations = 10;
    if (o->rounds == 0) o->rounds = 1; /* the joint stage stopped early generalizes better (docs/learning.md) */
    /* 2.5 mm, about twice the default sensor's axial noise: at 5 mm the
     * learned shapes followed the noise and flying points more (validation
     * subjects, joint model 1.343 -> 1.310 mm, docs/learning.md) */
    if (o->robust_scale == 0) o->robust_scale = 0.0025;
    if (o->threads == 0) o->threads = 2;
    const int auto_smooth = o->smoothness == 0;
    if (auto_smooth) o->smoothness = 1;
    return auto_smooth;
}

static hs_status check_options(const hs_learn_options *o, const char *fn) {
    if (o->components < 1 || o->components > HS__MAX_COMPONENTS)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: components = %d is outside [1, %d]", fn, o->components,
                         HS__MAX_COMPONENTS);
    if (o->method < HS_LEARN_JOINT || o->method > HS_LEARN_TEMPLATE)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: method = %d is not an hs_learn_method", fn, o->method);
    if (o->max_points < 10 || o->max_points > 100000)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: max_points = %d is outside [10, 100000]", fn, o->max_points);
    if (o->iterations < 1 || o->iterations > 1000 || o->rounds < 1 || o->rounds > 100)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: iterations = %d / rounds = %d out of range", fn, o->iterations,
                         o->rounds);
    if (!(o->robust_scale >= 0 && o->robust_scale < 1))
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: robust_scale = %g m is outside [0, 1)", fn, o->robust_scale);
    if (!(o->smoothness > 0 && o->smoothness < 1e6))
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: smoothness = %g is outside (0, 1e6)", fn, o->smoothness);
    if (o->threads < 1 || o->threads > 64)
        return hs__error(HS_ERR_OUT_OF_RANGE, "%s: threads = %d is outside [1, 64]", fn, o->threads);
    return HS_OK;
}

/* Noise-adaptive regularization (stage 2b of hs__learn_frames): the
 * completed subjects' median point residual is judged against
 * HS__REF_RESIDUAL (learn.h); the squared ratio above which the weights are
 * scaled, and its cap. */
#define HS__LEARN_NOISE_RERUN 1.5
#define HS__LEARN_NOISE_MAX 16.0

/* The first pass (stage 1 and the first subject completions) runs with the
 * robust kernel this many times wider than robust_scale; the completions
 * after re-posing and the joint stage use robust_scale itself. Why: from
 * the template's start, real shape differences look like outliers to a
 * tight kernel (docs/learning.md, "The robust kernel"). */
#ifndef HS__LEARN_WIDE_KERNEL
#define HS__LEARN_WIDE_KERNEL 2.0
#endif

/* A view of one subject's frames (they are contiguous in d). */
typedef struct subject_view {
    hs__frames d;
    int f0;
    size_t n0;
} subject_view;

static hs_status subject_frames(const hs__frames *all, int s, const double *theta, int ndof, subject_view *v) {
    memset(v, 0, sizeof *v);
    int f0 = -1, f1 = -1;
    for (int f = 0; f < all->F; f++)
        if (all->frame_subject[f] == s) { if (f0 < 0) f0 = f; f1 = f + 1; }
    if (f0 < 0) return hs__error(HS_ERR_INVALID_ARGUMENT, "subject %d has no frames", s);
    v->f0 = f0;
    v->n0 = all->frame_first[f0];
    v->d.S = 1;
    v->d.F = f1 - f0;
    v->d.N = all->frame_first[f1] - v->n0;
    v->d.x = all->x + 3 * v->n0;
    v->d.frame_subject = hs__calloc((size_t)v->d.F, sizeof(int32_t), "subject frames");
    v->d.frame = hs__alloc(v->d.N, sizeof(int32_t), "subject point frames");
    v->d.theta0 = hs__alloc((size_t)v->d.F * ndof, sizeof(double), "subject poses");
    v->d.frame_first = hs__alloc((size_t)v->d.F + 1, sizeof(size_t), "subject frame offsets");
    if (!v->d.frame_subject || !v->d.frame || !v->d.theta0 || !v->d.frame_first) return HS_ERR_NO_MEMORY;
    for (size_t n = 0; n < v->d.N; n++) v->d.frame[n] = all->frame[v->n0 + n] - f0;
    for (int f = 0; f <= v->d.F; f++) v->d.frame_first[f] = all->frame_first[f0 + f] - v->n0;
    memcpy(v->d.theta0, theta + (size_t)f0 * ndof, sizeof(double) * (size_t)v->d.F * ndof);
    v->d.mirrored = all->mirrored ? all->mirrored + f0 : NULL; /* borrowed */
    v->d.kp = all->kp ? all->kp + (size_t)f0 * 3 * HS_NUM_JOINTS : NULL;
    v->d.kp_present = all->kp_present ? all->kp_present + (size_t)f0 * HS_NUM_JOINTS : NULL;
    v->d.one_view = all->one_view ? all->one_view + f0 : NULL;
    return HS_OK;
}

static void subject_view_free(subject_view *v) {
    free(v->d.frame_subject); free(v->d.frame); free(v->d.theta0); free(v->d.frame_first);
}

/* PCA over subjects: X is S x D (row per subject). Writes the mean and K-1
 * modes scaled to one standard deviation over the subjects into basis
 * (K x D), and beta (S x K, beta_s1 = 1, unit variance per mode). */
static hs_status pca(int S, size_t D, const double *X, int K, double *basis, double *beta) {
    double *mean = basis;
    memset(basis, 0, sizeof(double) * (size_t)K * D);
    for (int s = 0; s < S; s++)
        for (size_t i = 0; i < D; i++) mean[i] += X[(size_t)s * D + i] / S;
    double *G = hs__calloc((size_t)S * S, sizeof(double), "Gram matrix");
    double *U = hs__alloc((size_t)S * S, sizeof(double), "eigenvectors");
    double *ev = hs__alloc((size_t)S, sizeof(double), "eigenvalues");
    if (!G || !U || !ev) { free(G); free(U); free(ev); return HS_ERR_NO_MEMORY; }
    for (int a = 0; a < S; a++)
        for (int b = a; b < S; b++) {
            double acc = 0;
            for (size_t i = 0; i < D; i++)
                acc += (X[(size_t)a * D + i] - mean[i]) * (X[(size_t)b * D + i] - mean[i]);
            G[a * S + b] = G[b * S + a] = acc;
        }
    hs__sym_eigen(S, G, ev, U);
    for (int s = 0; s < S; s++) {
        beta[(size_t)s * K] = 1.0;
        for (int k = 1; k < K; k++) beta[(size_t)s * K + k] = 0.0;
    }
    for (int k = 1; k < K && k - 1 < S - 1; k++) {
        double lam = ev[k - 1];
        if (!(lam > 1e-18)) break; /* fewer real modes than asked: the rest stay zero */
        /* direction e = Y^T u / sqrt(lam); sigma = sqrt(lam / S); mode = sigma e */
        double scale = sqrt(lam / S) / sqrt(lam);
        double *Bk = basis + (size_t)k * D;
        for (int s = 0; s < S; s++) {
            double u = U[s * S + (k - 1)];
            for (size_t i = 0; i < D; i++) Bk[i] += scale * u * (X[(size_t)s * D + i] - mean[i]);
            beta[(size_t)s * K + k] = sqrt((double)S) * u;
        }
    }
    free(G); free(U); free(ev);
    return HS_OK;
}

/* Weight of a learned pose prior in fits (cost 1/2 w^2 Mahalanobis^2 next to
 * data residuals in mm), chosen on a validation set of unseen subjects (not
 * the test subjects): held-out error 1.53 / 1.55 / 1.58 / 1.61 mm for w = 4 /
 * 6 / 8 / 10, and higher below 4 and above 12 (docs/learning.md). */
#ifndef HS__W_POSE_LEARNED
#define HS__W_POSE_LEARNED 6.0
#endif
/* Weight of the sidecar's rough keypoints in fits and learning, per metre: residual
 * w_kp (g_j - k_j) next to data residuals in mm, i.e. keypoints with an
 * error of ~1000 / w_kp mm at the data term's scale. Chosen on the
 * validation subjects (docs/learning.md). */
#ifndef HS__W_KEYPOINTS
#define HS__W_KEYPOINTS 300.0
#endif

/* Keypoints noisier or more precise than the synthetic tracker's (10 mm
 * per axis), where HS__W_KEYPOINTS was chosen. There a converged pose fit
 * leaves them HS__KP_REF_RMS from its joints (RMS in 3-D over the
 * validation subjects' frames, the tracker's noise alone being 17.3 mm).
 * When the measured spread is outside HS__KP_BAND of that, the weight is
 * scaled by reference / measured (a residual's weight goes as one over its
 * spread), within [HS__KP_FACTOR_MIN, HS__KP_FACTOR_MAX]. The band is
 * about 3 standard errors of a 2-frame estimate (150 coordinates), so
 * keypoints like the default ones keep the tuned weight, and their fits
 * are unchanged. docs/learning.md has the figures. */
#define HS__KP_REF_RMS 0.0175
#define HS__KP_BAND 1.25
#define HS__KP_FACTOR_MIN 0.125
#define HS__KP_FACTOR_MAX 2.0
/* Gross keypoint errors (a tracker that loses a finger) are weighed down
 * beyond this many times the median keypoint distance (kp_robust). */
#ifndef HS__KP_ROBUST
#define HS__KP_ROBUST 2.0
#endif
#ifndef HS__LEARN_KP_ROBUST
#define HS__LEARN_KP_ROBUST 3.0
#endif

/* The factor for lp's keypoint weight from its keypoints' spread at the
 * current poses (1: keep the weight). Too few keypoints to tell (< 10)
 * keep the weight. */
static double keypoint_weight_factor(hs__lp *lp) {
    int n = 0;
    if (hs__lp_update_keypoint_weights(lp) != HS_OK) return 1;
    const double rms = hs__lp_keypoint_rms_weighted(lp, &n);
    if (n < 10 || !(rms > 0)) return 1;
    const double f = HS__KP_REF_RMS / rms;
    if (f > 1 / HS__KP_BAND && f < HS__KP_BAND) return 1;
    return f < HS__KP_FACTOR_MIN ? HS__KP_FACTOR_MIN : f > HS__KP_FACTOR_MAX ? HS__KP_FACTOR_MAX : f;
}

/* The joint stage's basis smoothness and mean-shape Laplacian weights, times
 * the completions' (both scaled by the smoothness). Chosen on the validation
 * subjects 3000-3019 (fits from 2 frames, with the bone weight sqrt(S)):
 * x1 / 1.5 / 2 / 3 / 4.5: 1.414 / 1.392 / 1.385 / 1.413 / 1.414 mm; x2 held on
 * subjects 5000-5039 (1.514 -> 1.441 mm) and 9000-9099 (1.517 -> 1.467),
 * neutral shapes 1.291 -> 1.256 and 1.317 -> 1.289 mm. The weights were last
 * set under an earlier schedule (before re-posing and the learned pose
 * prior). The bones' per-subject argument (sqrt(S), ~4.5 here) is the x4.5
 * row: the modes need less smoothing than each subject's free shape. */
#ifndef HS__JOINT_SHAPE_WEIGHT
#define HS__JOINT_SHAPE_WEIGHT 2.0
#endif

/* (learn.h) */
hs_status hs__pca_basis(int S, int nv, const double *X, int K, double *basis, double *beta, double *V,
                        double *L) {
    const size_t nv3 = 3 * (size_t)nv, D = nv3 + 75;
    HS_TRY(pca(S, D, X, K, basis, beta));
    for (int k = 0; k < K; k++) {
        memcpy(V + (size_t)k * nv3, basis + (size_t)k * D, sizeof(double) * nv3);
        memcpy(L + (size_t)k * 75, basis + (size_t)k * D + nv3, sizeof(double) * 75);
    }
    return HS_OK;
}

/* "Complete each subject": the template at the subject's size (scale, S
 * values), deformed freely under the Laplacian regularizer together with
 * its frames' poses and correspondences, from theta / face / ab (in: the
 * start, out: the result). Writes each subject's shape into X (S x D). The
 * subjects are independent problems: they run as jobs on the run's threads
 * (learn_jobs.h), each writing only its own frames, points and row of X. */
typedef struct complete_ctx {
    const hs_model *tmpl;
    hs_surface *surf;
    const hs__tables *t;
    const hs__frames *d;
    const hs_learn_options *o;
    const double *scale;
    double *theta, *ab, *X;
    int32_t *face;
    unsigned pose_free;
    double w_kp;    /* the keypoints' weight (keypoint_weight_factor) */
    double robust_scale; /* the data term's Cauchy scale (the first pass's is wider) */
    double *median; /* S: each subject's median point residual, or NULL: not wanted */
    int far_trim;   /* 1: the far side's points are trimmed (learn_problem.h; not in the first pass) */
} complete_ctx;

static hs_status complete_one(void *user, int s, hs__run *run) {
    const complete_ctx *c = user;
    const hs_model *tmpl = c->tmpl;
    const int nv = tmpl->nv, nd = tmpl->ndof;
    const size_t D = 3 * (size_t)nv + 75, nv3 = 3 * (size_t)nv;
    subject_view v;
    hs_status st = subject_frames(c->d, s, c->theta, nd, &v);
    hs__lp ls;
    memset(&ls, 0, sizeof ls);
    double *Vs = hs__alloc(nv3, sizeof(double), "subject start"), Ls[75];
    if (!Vs && st == HS_OK) st = HS_ERR_NO_MEMORY;
    if (st == HS_OK) {
        for (size_t q = 0; q < nv3; q++) Vs[q] = c->scale[s] * tmpl->basis_v[q];
        for (int q = 0; q < 75; q++) Ls[q] = c->scale[s] * tmpl->basis_l[q];
        st = hs__lp_setup(&ls, tmpl, c->surf, c->t, &v.d, 1, Vs, Ls, tmpl->skin_w, NULL);
        if (st == HS_OK) ls.cscale[0] = ls.cscale0 = c->scale[s];
    }
    free(Vs);
    if (st == HS_OK) {
        ls.robust_scale = c->robust_scale;
        if (!c->far_trim) ls.one_view = NULL; /* the first pass keeps every point (why: at lp0) */
        ls.w_lap *= c->o->smoothness;
        ls.w_kp = c->w_kp; /* evidence of the subject's joints (why: at the joint fit) */
        ls.kp_robust = HS__LEARN_KP_ROBUST;
        memcpy(ls.face, c->face + v.n0, sizeof(int32_t) * v.d.N);
        memcpy(ls.ab, c->ab + 2 * v.n0, sizeof(double) * 2 * v.d.N);
        char name[64];
        snprintf(name, sizeof name, "subject fit %d/%d", s + 1, c->d->S);
        st = hs__lp_stage(&ls, c->pose_free | HS__FREE_CORR | HS__FREE_BASIS | HS__FREE_JOINTS, 2,
                          c->o->iterations, name, run);
    }
    if (st == HS_OK && c->median) {
        double mean, p95;
        hs__lp_point_errors(&ls, &mean, &c->median[s], &p95); /* (it re-anchors) */
    }
    if (st == HS_OK) {
        hs__lp_get_basis(&ls, c->X + (size_t)s * D, c->X + (size_t)s * D + nv3);
        memcpy(c->theta + (size_t)v.f0 * nd, ls.theta, sizeof(double) * (size_t)v.d.F * nd);
        memcpy(c->face + v.n0, ls.face, sizeof(int32_t) * v.d.N);
        memcpy(c->ab + 2 * v.n0, ls.ab, sizeof(double) * 2 * v.d.N);
    }
    hs__lp_free_state(&ls);
    subject_view_free(&v);
    return st;
}

static hs_status complete_subjects(const hs_model *tmpl, hs_surface *surf, const hs__tables *t,
                                   const hs__frames *d, const hs_learn_options *o, const double *scale,
                                   double *theta, int32_t *face, double *ab, double *X, unsigned pose_free,
                                   double w_kp, double robust_scale, int far_trim, hs__run *run,
                                   double *residual) {
    const int S = d->S;
    double *median = NULL;
    if (residual && !(median = hs__calloc((size_t)S, sizeof(double), "subject residuals"))) return HS_ERR_NO_MEMORY;
    complete_ctx c = {tmpl, surf, t, d, o, scale, theta, ab, X, face, pose_free, w_kp, robust_scale, median, far_trim};
    hs_status st = hs__run_jobs(S, 1, complete_one, &c, run);
    if (residual) {
        double sum = 0;
        for (int s = 0; s < S; s++) sum += median[s]; /* in subject order: the same sum at any thread count */
        *residual = S > 0 ? sum / S : 0;
    }
    free(median);
    return st;
}

/* Re-express a jointly learned basis in PCA's form: the PCA of the subjects'
 * jointly fitted shapes [V(beta_s); L(beta_s)], which lie in its span, so
 * the span and every training shape stay as they are. Fits put beta ~ N(0,
 * I) on each mode, but the joint stage leaves the modes' scale to the
 * balance of basis smoothness against the beta prior (V_k -> c V_k, beta_k
 * -> beta_k / c explain the data alike) and lets the coefficients correlate:
 * its subjects' spread came out 1.3-1.6 per mode, so the prior held unseen
 * hands ~2x too tightly (fits barely notice, the data pin beta: validation
 * subjects 1.492 -> 1.491 mm). Now the modes are orthogonal, ordered by the
 * variance they explain, and +-1 is the training spread, as for PCA. X: S x
 * D scratch; beta (S x K) receives the new coefficients. */
static hs_status pca_form(int K, int nv, int S, double *V, double *L, double *beta, double *X, double *basis) {
    const size_t nv3 = 3 * (size_t)nv, D = nv3 + 75;
    for (int s = 0; s < S; s++) {
        double *x = X + (size_t)s * D;
        memset(x, 0, sizeof(double) * D);
        for (int k = 0; k < K; k++) {
            const double b = k == 0 ? 1.0 : beta[(size_t)s * K + k];
            for (size_t q = 0; q < nv3; q++) x[q] += b * V[(size_t)k * nv3 + q];
            for (int q = 0; q < 75; q++) x[nv3 + q] += b * L[(size_t)k * 75 + q];
        }
    }
    return hs__pca_basis(S, nv, X, K, basis, beta, V, L);
}

/* Build the output model from a problem's unknowns. */
/* theta: the training frames' fitted poses (F x ndof), for the pose prior. */
static hs_status make_model(const hs_model *tmpl, int K, const double *V, const double *L, const double *W,
                            const double *beta, int S, const double *theta, int F, const char *meta,
                            hs_model **out) {
    const int nv = tmpl->nv, pn = tmpl->ndof - 6;
    double *w = hs__alloc((size_t)nv * 4, sizeof(double), "skin weights");
    double *sig = hs__calloc((size_t)K, sizeof(double), "beta sigma");
    double *pmean = hs__alloc((size_t)pn + 1, sizeof(double), "pose prior");
    double *pcov = hs__alloc((size_t)pn * pn + 1, sizeof(double), "pose prior");
    if (!w || !sig || !pmean || !pcov) { free(w); free(sig); free(pmean); free(pcov); return HS_ERR_NO_MEMORY; }
    if (pn > 0) hs__pose_prior_from_poses(theta, F, tmpl->ndof, pmean, pcov);
    for (int i = 0; i < nv; i++) { /* clamp and renormalize: exact partition of unity */
        for (int s = 0; s < 4; s++) {
            const double x = W[4 * i + s];
            w[4 * i + s] = x < 0 ? 0 : (x > 1 ? 1 : x);
        }
        hs__skin_normalize(&w[4 * i], &w[4 * i]);
    }
    for (int k = 1; k < K; k++) {
        double m = 0, q = 0;
        for (int s = 0; s < S; s++) m += beta[(size_t)s * K + k] / S;
        for (int s = 0; s < S; s++) q += (beta[(size_t)s * K + k] - m) * (beta[(size_t)s * K + k] - m) / S;
        sig[k] = sqrt(q);
    }
    hs__model_parts p = {.nv = nv, .nf = tmpl->nf, .K = K, .ndof = tmpl->ndof, .faces = tmpl->faces,
                         .basis_v = V, .basis_l = L, .skin_j = tmpl->skin_j, .skin_w = w, .dofs = tmpl->dofs,
                         .beta_sigma = sig, .metadata = meta, .frames = tmpl->frames,
                         .pose_n = F >= 2 ? pn : 0, .pose_mean = pmean, .pose_cov = pcov};
    hs_status st = hs__model_create(&p, out);
    free(pmean);
    free(pcov);
    free(w); free(sig);
    return st;
}

/* The template baseline: K = 2 with V_2 = V_1, L_2 = L_1, so beta_2 is a
 * global scale about the wrist (V = (1 + beta_2) V_1). */
static hs_status template_model(const hs_model *tmpl, const char *meta, hs_model **out) {
    size_t nv3 = 3 * (size_t)tmpl->nv;
    double *V = hs__alloc(2 * nv3, sizeof(double), "basis"), L[150];
    if (!V) return HS_ERR_NO_MEMORY;
    memcpy(V, tmpl->basis_v, nv3 * sizeof(double));
    memcpy(V + nv3, tmpl->basis_v, nv3 * sizeof(double));
    memcpy(L, tmpl->basis_l, 75 * sizeof(double));
    memcpy(L + 75, tmpl->basis_l, 75 * sizeof(double));
    double beta[2] = {1, 0}, sig[2] = {0, 0.1}; /* adult hand lengths vary about 10 % */
    hs__model_parts p = {.nv = tmpl->nv, .nf = tmpl->nf, .K = 2, .ndof = tmpl->ndof, .faces = tmpl->faces,
                         .basis_v = V, .basis_l = L, .skin_j = tmpl->skin_j, .skin_w = tmpl->skin_w,
                         .dofs = tmpl->dofs, .beta_sigma = sig, .metadata = meta, .frames = tmpl->frames};
    (void)beta;
    hs_status st = hs__model_create(&p, out);
    free(V);
    return st;
}

/* Re-pose the training frames with the model learned so far (the PCA basis
 * and the pose prior of the current poses), each subject's frames fitted as
 * a new user's are: learned pose prior and keypoints. Why: "complete each
 * subject" frees the shape and the poses together, and a free shape absorbs
 * pose (a fingertip bent in the rest mesh instead of at its joint), so its
 * poses stay where the template's generic prior left them: 7.9 deg mean
 * error against the truth, 16 deg at the distal joints. The pose prior
 * learned from them is then broad and off-centre, and every shape was
 * completed under the wrong poses. Re-posed (2 passes, the second under the
 * first's prior) 4.2 -> 3.8 deg; the subjects are then completed again with
 * these poses held (a free pose drifts back: 6.7 deg), and PCA'd again.
 * Validation subjects 3000-3019, PCA: 1.46 -> 1.40 mm; IK 5.2 -> 4.8 deg. */
typedef struct repose_ctx {
    const hs_model *m;
    const hs__frames *d;
    double *theta;
} repose_ctx;

static hs_status repose_one(void *user, int s, hs__run *run) {
    const repose_ctx *c = user;
    const int nd = c->m->ndof;
    subject_view v;
    hs__fit_result res;
    memset(&res, 0, sizeof res);
    hs_status st = subject_frames(c->d, s, c->theta, nd, &v);
    if (st == HS_OK) st = hs__fit_frames(c->m, &v.d, run, HS__FIT_ITERATIONS, 1.0, &res);
    if (st == HS_OK) memcpy(c->theta + (size_t)v.f0 * nd, res.theta, sizeof(double) * (size_t)v.d.F * nd);
    hs__fit_result_free(&res);
    subject_view_free(&v);
    return st;
}

static hs_status repose_frames(const hs_model *tmpl, int K, const double *Vb, const double *Lb, const double *beta,
                               const hs__frames *d, double *theta, hs__run *run) {
    hs_model *m = NULL;
    HS_TRY(make_model(tmpl, K, Vb, Lb, tmpl->skin_w, beta, d->S, theta, d->F, NULL, &m));
    run->nested = 1;
    repose_ctx c = {m, d, theta};
    /* (each subject's fit is a pose stage and, for K > 1, a shape stage) */
    hs_status st = hs__run_jobs(d->S, K > 1 ? 2 : 1, repose_one, &c, run);
    run->nested = 0;
    hs_model_destroy(m);
    return st;
}

hs_status hs__learn_frames(const hs_model *tmpl, const hs__frames *d, const hs_learn_options *opt, hs__run *run,
                           hs_model **out, hs__learn_report *rep) {
    hs_learn_options o;
    const int auto_smooth = options_defaults(opt, &o);
    HS_TRY(check_options(&o, "hs_learn"));
    const double wide_scale = HS__LEARN_WIDE_KERNEL * o.robust_scale; /* the first pass's kernel */
    if (rep) memset(rep, 0, sizeof *rep);
    char meta[512];
    const char *mname = o.method == HS_LEARN_JOINT ? "joint" : o.method == HS_LEARN_PCA ? "pca" : "template";
    if (o.method == HS_LEARN_TEMPLATE) {
        snprintf(meta, sizeof meta, "{\"method\": \"template\", \"subjects\": %d, \"frames\": %d}", d->S, d->F);
        return template_model(tmpl, meta, out);
    }
    const int K = o.components, nv = tmpl->nv, nd = tmpl->ndof, S = d->S;
    run->threads = o.threads;
    run->num_stages = 3 + S + (o.method == HS_LEARN_JOINT) + HS__LEARN_REPOSE_PASSES * 2 * S +
                      (HS__LEARN_REPOSE_PASSES > 0) * (S + 1);
    run->stage_index = 0;
    hs__tables t;
    HS_TRY(hs__tables_build(tmpl, &t));
    hs_surface *surf = NULL;
    hs__lp lp0;
    memset(&lp0, 0, sizeof lp0);
    double *X = NULL, *basis = NULL, *beta = NULL, *theta = NULL, *Vb = NULL, *Lb = NULL, *scale = NULL;
    int32_t *face = NULL;
    double *ab = NULL;
    const size_t D = 3 * (size_t)nv + 75;
    hs_status st = hs_surface_create(tmpl, &surf);
    if (st != HS_OK) goto done;

    /* 1. poses on the template, then with each subject's size: the template
     * baseline's model (K = 2, V_2 = V_1, a global scale). Hand size is the
     * largest variation; fitted first, the free shapes of stage 2 start
     * close and the robust kernel does not discount the size signal. */
    {
        size_t nv3 = 3 * (size_t)nv;
        double *V2 = hs__alloc(2 * nv3, sizeof(double), "scaled template"), L2[150];
        if (!V2) { st = HS_ERR_NO_MEMORY; goto done; }
        memcpy(V2, tmpl->basis_v, nv3 * sizeof(double));
        memcpy(V2 + nv3, tmpl->basis_v, nv3 * sizeof(double));
        memcpy(L2, tmpl->basis_l, 75 * sizeof(double));
        memcpy(L2 + 75, tmpl->basis_l, 75 * sizeof(double));
        st = hs__lp_setup(&lp0, tmpl, surf, &t, d, 2, V2, L2, tmpl->skin_w, NULL);
        free(V2);
        if (st != HS_OK) goto done;
    }
    lp0.robust_scale = wide_scale;
    /* The first pass, from the rough initial poses, keeps the points on the
     * far side: where a keypoint error misplaced a finger, its points may
     * match the far side and are all that pulls it back. Trimming starts
     * with the re-posing fits. (Validation subjects, joint model, posed mm:
     * trimmed from the first pass 1.031 / 1.051 on 3000-3019 / 5000-5039,
     * from re-posing 1.003 / 1.055; 20 % keypoint outliers, test subjects,
     * PCA / joint 1.340 / 1.296 against 1.312 / 1.231.) */
    lp0.one_view = NULL;
    lp0.w_beta = 1.0; /* a size prior of +-100 %: the data decides */
    /* the sidecars' keypoints weigh in from the start, as in fits: under the
     * template's generic pose prior they keep the fingers the surface data
     * barely pin near where the tracker saw them (training poses 8.5 -> 7.9
     * deg from the truth, points to the posed template 3.76 -> 2.25 mm) */
    lp0.w_kp = HS__W_KEYPOINTS;
    lp0.kp_robust = HS__LEARN_KP_ROBUST;
    if ((st = hs__lp_init_correspondences(&lp0, o.threads)) != HS_OK) goto done;
    if ((st = hs__lp_stage(&lp0, HS__FREE_THETA | HS__FREE_CORR, 1, 8, "pose fit", run)) != HS_OK) goto done;
    if (rep) hs__lp_point_errors(&lp0, &rep->template_error, &rep->template_median, &rep->template_p95);
    if ((st = hs__lp_stage(&lp0, HS__FREE_THETA | HS__FREE_BETA | HS__FREE_CORR, 2, 8, "size fit", run)) != HS_OK)
        goto done;
    /* keypoints of another noise than the tuned weight's weigh in as much as
     * they tell in the subject completions (keypoint_weight_factor; the
     * completions free the poses again, the re-posing fits measure their
     * own noise, the joint stage keeps the tuned weight). 20 mm keypoints,
     * PCA baseline, held-out subjects 3000-3019 / 5000-5039, posed mm:
     * 1.877 / 2.042 -> 1.843 / 2.017 (docs/learning.md). */
    const double w_kp = HS__W_KEYPOINTS * keypoint_weight_factor(&lp0);

    /* 2. each subject's own shape */
    X = hs__alloc((size_t)S * D, sizeof(double), "subject shapes");
    theta = hs__alloc((size_t)d->F * nd, sizeof(double), "poses");
    face = hs__alloc(d->N, sizeof(int32_t), "faces");
    ab = hs__alloc(2 * d->N, sizeof(double), "coordinates");
    scale = hs__alloc((size_t)S, sizeof(double), "subject sizes");
    if (!X || !theta || !face || !ab || !scale) { st = HS_ERR_NO_MEMORY; goto done; }
    memcpy(theta, lp0.theta, sizeof(double) * (size_t)d->F * nd);
    memcpy(face, lp0.face, sizeof(int32_t) * d->N);
    memcpy(ab, lp0.ab, sizeof(double) * 2 * d->N);
    for (int q = 0; q < S; q++) scale[q] = 1.0 + lp0.beta[(size_t)q * 2 + 1];
    double residual = 0;
    if ((st = complete_subjects(tmpl, surf, &t, d, &o, scale, theta, face, ab, X, HS__FREE_THETA, w_kp, wide_scale, 0,
                                run, &residual)) !=
        HS_OK)
        goto done;
    /* 2b. regularization for the data's noise. The shape weights were tuned
     * at the synthetic sensor's default noise, where the completed subjects
     * leave a median point residual of HS__REF_RESIDUAL; residuals are
     * in units of length, not of their noise, so with noisier scans the
     * data outweigh the priors by the square of the noise ratio and the
     * free shapes follow the noise (twice the noise: both learned models
     * fell behind the template). With the smoothness left to the library
     * the shape regularizers are scaled by that square, when it matters
     * (> HS__LEARN_NOISE_RERUN), and the subjects completed again. */
    const double ratio = residual / HS__REF_RESIDUAL;
    if (auto_smooth && ratio * ratio > HS__LEARN_NOISE_RERUN) {
        o.smoothness *= ratio * ratio > HS__LEARN_NOISE_MAX ? HS__LEARN_NOISE_MAX : ratio * ratio;
        run->num_stages += S;
        memcpy(theta, lp0.theta, sizeof(double) * (size_t)d->F * nd);
        memcpy(face, lp0.face, sizeof(int32_t) * d->N);
        memcpy(ab, lp0.ab, sizeof(double) * 2 * d->N);
        if ((st = complete_subjects(tmpl, surf, &t, d, &o, scale, theta, face, ab, X, HS__FREE_THETA, w_kp,
                                    wide_scale, 0, run, NULL)) !=
            HS_OK)
            goto done;
    }

    /* 3. PCA over subjects */
    basis = hs__alloc((size_t)K * D, sizeof(double), "basis");
    beta = hs__alloc((size_t)S * K, sizeof(double), "beta");
    Vb = hs__alloc((size_t)K * 3 * nv, sizeof(double), "vertex basis");
    Lb = hs__alloc((size_t)K * 75, sizeof(double), "joint basis");
    if (!basis || !beta || !Vb || !Lb) { st = HS_ERR_NO_MEMORY; goto done; }
    if ((st = hs__pca_basis(S, nv, X, K, basis, beta, Vb, Lb)) != HS_OK) goto done;
    run->stage_index++;
    /* 3b. re-pose, complete, PCA again (see repose_frames) */
    for (int pass = 0; pass < HS__LEARN_REPOSE_PASSES; pass++)
        if ((st = repose_frames(tmpl, K, Vb, Lb, beta, d, theta, run)) != HS_OK) goto done;
    if (HS__LEARN_REPOSE_PASSES > 0) {
        if ((st = complete_subjects(tmpl, surf, &t, d, &o, scale, theta, face, ab, X, 0, w_kp, o.robust_scale, 1,
                                    run, NULL)) != HS_OK)
            goto done;
        if ((st = hs__pca_basis(S, nv, X, K, basis, beta, Vb, Lb)) != HS_OK) goto done;
        run->stage_index++;
    }
    if (rep) {
        rep->theta = hs__alloc((size_t)d->F * nd, sizeof(double), "training poses");
        if (rep->theta) memcpy(rep->theta, theta, sizeof(double) * (size_t)d->F * nd);
        rep->beta = hs__alloc((size_t)S * K, sizeof(double), "training shapes");
        if (rep->beta) memcpy(rep->beta, beta, sizeof(double) * (size_t)S * K);
    }

    if (o.method == HS_LEARN_PCA) {
        snprintf(meta, sizeof meta, "{\"method\": \"%s\", \"components\": %d, \"subjects\": %d, \"frames\": %d, "
                 "\"points\": %zu, \"residual_mm\": %.3f, \"smoothness\": %.3g}", mname, K, S, d->F, d->N,
                 1e3 * residual, o.smoothness);
        st = make_model(tmpl, K, Vb, Lb, tmpl->skin_w, beta, S, theta, d->F, meta, out);
        goto done;
    }

    /* 4. the joint fit of everything */
    {
        hs__frames dj = *d;
        dj.theta0 = theta;
        hs__lp lp;
        st = hs__lp_setup(&lp, tmpl, surf, &t, &dj, K, Vb, Lb, tmpl->skin_w, beta);
        if (st != HS_OK) goto done;
        lp.robust_scale = o.robust_scale;
        lp.w_smooth *= HS__JOINT_SHAPE_WEIGHT * o.smoothness;
        lp.w_lap *= HS__JOINT_SHAPE_WEIGHT * o.smoothness;
        /* The bone term with each subject's weight: a subject's completion
         * (step 2) holds its joints to its mesh with w_bone; summed over the
         * subjects that is sum_s |sum_k beta_sk r_k|^2 ~ S sum_k |r_k|^2 for
         * coefficients of unit spread (r_k: mode k's bone residual), so per
         * mode the weight is sqrt(S) w_bone. With w_bone alone the data,
         * pooled over S subjects, pulled the modes' joints off their meshes:
         * validation subjects' L(beta) 5.15 mm from the true joints against
         * the PCA baseline's 4.71 (w_bone x 0.25 / 4: 6.29 / 4.67 mm, fits
         * 1.463 / 1.413 mm against 1.442). */
        lp.w_bone *= sqrt((double)S);
        /* The frames' keypoints weigh in as in fits (and in the completions),
         * with the joint basis free: they are the only direct evidence of
         * where the joints are, and the fits pull L(beta) to them. Held-out
         * subjects 3000-3019 / 5000-5039 / 9000-9099, joint model 1.385 /
         * 1.441 / 1.467 -> 1.362 / 1.432 / 1.449 mm (PCA baseline, its
         * completions with them: 1.405 / 1.423 / 1.453 -> 1.394 / 1.422 /
         * 1.448); training poses 3.83 -> 3.47 deg from the truth. */
        /* at the tuned weight whatever their noise (not w_kp): here the
         * keypoints of all frames inform one joint basis and their noise
         * averages out. 20 mm keypoints, held-out subjects 3000-3019 /
         * 5000-5039, posed mm: 1.811 / 2.028 against 1.823 / 2.070 with
         * w_kp (docs/learning.md). */
        lp.w_kp = HS__W_KEYPOINTS;
        lp.kp_robust = HS__LEARN_KP_ROBUST;
        memcpy(lp.face, face, sizeof(int32_t) * d->N);
        memcpy(lp.ab, ab, sizeof(double) * 2 * d->N);
        unsigned fr = HS__FREE_THETA | HS__FREE_BETA | HS__FREE_BASIS | HS__FREE_JOINTS | HS__FREE_CORR;
        if (o.learn_weights) {
            fr |= HS__FREE_WEIGHTS;
            lp.normalize_w = 1; /* posed as the model will store them */
        }
        /* poses held by the pose prior learned so far (the re-posed frames'):
         * with the generic one the free basis absorbs pose again (training
         * poses 3.9 -> 4.9 deg from the truth; held: 3.9 deg; held-out
         * fits alike, validation subjects 1.43 / 1.44 mm) */
        hs_model *pm = NULL;
        st = make_model(tmpl, K, Vb, Lb, tmpl->skin_w, beta, S, theta, d->F, NULL, &pm);
        if (st == HS_OK && pm->pose_n == nd - 6) {
            lp.pose_prior_n = pm->pose_n;
            lp.pose_prior_mean = pm->pose_mean;
            lp.pose_prior_whiten = pm->pose_whiten;
            lp.w_pose_learned = HS__W_POSE_LEARNED;
        }
        if (st == HS_OK) st = hs__lp_stage(&lp, fr, o.rounds, o.iterations, "joint fit", run);
        if (st == HS_OK) {
            if (rep) hs__lp_point_errors(&lp, &rep->train_error, &rep->train_median, &rep->train_p95);
            if (rep && rep->theta) memcpy(rep->theta, lp.theta, sizeof(double) * (size_t)d->F * nd);
            hs__lp_get_basis(&lp, Vb, Lb);
            st = pca_form(K, nv, S, Vb, Lb, lp.beta, X, basis);
            if (st == HS_OK && rep && rep->beta) memcpy(rep->beta, lp.beta, sizeof(double) * (size_t)S * K);
        }
        if (st == HS_OK) {
            /* (no timing here: the same data and options give the same file) */
            snprintf(meta, sizeof meta, "{\"method\": \"%s\", \"components\": %d, \"subjects\": %d, \"frames\": %d, "
                     "\"points\": %zu, \"residual_mm\": %.3f, \"smoothness\": %.3g}", mname, K, S, d->F, d->N,
                     1e3 * residual, o.smoothness);
            st = make_model(tmpl, K, Vb, Lb, lp.W, lp.beta, S, lp.theta, d->F, meta, out);
        }
        hs__lp_free_state(&lp);
        hs_model_destroy(pm);
    }
done:
    hs__lp_free_state(&lp0);
    hs_surface_destroy(surf);
    hs__tables_free(&t);
    free(X); free(basis); free(beta); free(theta); free(face); free(ab); free(Vb); free(Lb); free(scale);
    return st;
}

/* Newton iterations per closest-point walk at a fit's re-anchorings: the
 * steps walk the correspondences too, so 2 suffice (40 fresh subjects: 1.55
 * mm with 2 or 4; instructions per fit 1.77 G -> 1.50 G, callgrind). */
#ifndef HS__FIT_REANCHOR_ITERS
#define HS__FIT_REANCHOR_ITERS 2
#endif
/* A fit's stage ends early when a round lowers the cost by less than this
 * fraction: on 40 fresh subjects (5000-5039) the same error (1.55 mm) with
 * 24 instead of 28 solver iterations; 1e-3 gave 1.56 mm. */
#ifndef HS__FIT_STAGE_TOLERANCE
#define HS__FIT_STAGE_TOLERANCE 3e-4
#endif
/* Rounds (one step each) of a fit's pose stage, at most: the stage
 * tolerance ends it before 20 (30: within 0.01 mm). 6 stopped it before
 * it had converged. Held-out subjects 3000-3019 / 5000-5039 / 9000-9099,
 * posed mm, 6 -> 20 rounds, the models relearned (their re-posing fits have
 * the same rounds): template 1.743 / 1.850 / 1.985 -> 1.565 / 1.652 /
 * 1.817, PCA 1.394 / 1.422 / 1.448 -> 1.389 / 1.413 / 1.432, joint 1.362 /
 * 1.432 / 1.449 -> 1.347 / 1.416 / 1.425. A fit takes 16 % more
 * instructions (callgrind, bench_fit). */
#ifndef HS__FIT_POSE_ROUNDS
#define HS__FIT_POSE_ROUNDS 20
#endif
#ifndef HS__FIT_SHAPE_ROUNDS
#define HS__FIT_SHAPE_ROUNDS 8
#endif

hs_status hs__fit_frames(const hs_model *model, const hs__frames *d, hs__run *run, int iterations,
                         double shape_prior, hs__fit_result *res) {
    const int K = model->K, nd = model->ndof;
    const double tol0 = run->stage_tolerance; /* the fit's own below, the caller's after */
    hs__tables t;
    HS_TRY(hs__tables_build(model, &t));
    hs_surface *surf = NULL;
    hs__lp lp;
    memset(&lp, 0, sizeof lp);
    hs_status st = hs_surface_create(model, &surf);
    double *beta0 = NULL;
    if (st == HS_OK) {
        beta0 = hs__calloc((size_t)d->S * K, sizeof(double), "beta");
        if (!beta0) st = HS_ERR_NO_MEMORY;
    }
    if (st == HS_OK) st = hs__lp_setup(&lp, model, surf, &t, d, K, model->basis_v, model->basis_l, model->skin_w, beta0);
    if (st == HS_OK) {
        /* the shape prior: beta_k ~ N(0, 1) per mode (the model's modes are
         * scaled to the training spread), weighted by shape_prior */
        lp.w_beta *= shape_prior > 0 ? shape_prior : 1.0;
        if (model->pose_n == model->ndof - 6 && model->pose_n > 0) {
            lp.pose_prior_n = model->pose_n;
            lp.pose_prior_mean = model->pose_mean;
            lp.pose_prior_whiten = model->pose_whiten;
            lp.w_pose_learned = HS__W_POSE_LEARNED;
        }
        lp.w_kp = HS__W_KEYPOINTS;
        lp.kp_robust = HS__KP_ROBUST;
        lp.reanchor_iters = HS__FIT_REANCHOR_ITERS;
        run->stage_tolerance = HS__FIT_STAGE_TOLERANCE;
        if (!run->nested) {
            run->num_stages = 2;
            run->stage_index = 0;
        }
        lp.init_density = 1;
        hs__lp_enable_stencil_memo(&lp, (size_t)64 << 20); /* an optimization: without it, the same result */
        st = hs__lp_init_correspondences(&lp, run->threads);
    }
    /* (inside learning, the stages say they are its re-posing) */
    const char *pose_name = run->nested ? "re-posing: pose fit" : "pose fit";
    const char *shape_name = run->nested ? "re-posing: shape fit" : "shape fit";
    if (st == HS_OK) st = hs__lp_stage(&lp, HS__FREE_THETA | HS__FREE_CORR, HS__FIT_POSE_ROUNDS, iterations, pose_name, run);
    /* keypoints of another noise than the tuned weight's: reweighed, and
     * the poses fitted again with them (keypoint_weight_factor) */
    double kp_factor = 1;
    if (st == HS_OK && (kp_factor = keypoint_weight_factor(&lp)) != 1) {
        lp.w_kp *= kp_factor;
        if (!run->nested) run->num_stages++;
        st = hs__lp_stage(&lp, HS__FREE_THETA | HS__FREE_CORR, HS__FIT_POSE_ROUNDS, iterations,
                          run->nested ? "re-posing: pose fit, keypoints reweighed" : "pose fit, keypoints reweighed",
                          run);
    }
    /* a frame left in a wrong basin (the whole hand turned) would bend beta
     * in the shape stage: fitted again from other starts first */
    int8_t *restarted = NULL;
    if (st == HS_OK && res) {
        restarted = hs__calloc((size_t)d->F, 1, "restart flags");
        if (!restarted) st = HS_ERR_NO_MEMORY;
    }
    if (st == HS_OK)
        st = hs__fit_restart_stuck_frames(&lp, d, run, HS__FIT_POSE_ROUNDS, iterations,
                                          run->nested ? "re-posing: pose fit, another start" : "pose fit, another start",
                                          restarted);
    if (st == HS_OK && K > 1)
        st = hs__lp_stage(&lp, HS__FREE_THETA | HS__FREE_BETA | HS__FREE_CORR, HS__FIT_SHAPE_ROUNDS, iterations,
                          shape_name, run);
    if (st == HS_OK && res) {
        res->kp_factor = kp_factor;
        res->restarted = restarted;
        restarted = NULL;
        res->kp_rms = hs__lp_keypoint_rms(&lp, &res->kp_count);
        /* the weights at the fitted poses: what the fit trusted in the end */
        st = hs__lp_update_keypoint_weights(&lp);
        res->kp_wt = hs__alloc((size_t)d->F * HS_NUM_JOINTS, sizeof(double), "keypoint weights");
        if (res->kp_wt)
            for (size_t q = 0; q < (size_t)d->F * HS_NUM_JOINTS; q++)
                res->kp_wt[q] = !d->kp_present[q] ? 0.0 : lp.kp_wt ? lp.kp_wt[q] : 1.0;
        hs__lp_point_errors(&lp, &res->mean, &res->median, &res->p95);
        res->beta = hs__alloc((size_t)d->S * K, sizeof(double), "fitted beta");
        res->theta = hs__alloc((size_t)d->F * nd, sizeof(double), "fitted poses");
        res->P = hs__alloc((size_t)d->F * 3 * model->nv, sizeof(double), "fitted meshes");
        res->frame_stats = hs__alloc((size_t)d->F * 3, sizeof(double), "fit statistics");
        res->frame_points = hs__alloc((size_t)d->F, sizeof(size_t), "fit point counts");
        res->frame_used_stats = hs__alloc((size_t)d->F * 3, sizeof(double), "fit statistics");
        res->frame_use = hs__alloc((size_t)d->F * 3, sizeof(size_t), "fit point counts");
        if (!res->beta || !res->theta || !res->P || !res->frame_stats || !res->frame_points || !res->kp_wt ||
            !res->frame_used_stats || !res->frame_use)
            st = HS_ERR_NO_MEMORY;
        else {
            for (int f = 0; f < d->F; f++)
                hs__lp_frame_use(&lp, f, res->frame_stats + 3 * f, &res->frame_points[f],
                                 res->frame_used_stats + 3 * f, res->frame_use + 3 * f);
            memcpy(res->beta, lp.beta, sizeof(double) * (size_t)d->S * K);
            memcpy(res->theta, lp.theta, sizeof(double) * (size_t)d->F * nd);
            for (int f = 0; f < d->F; f++)
                memcpy(res->P + (size_t)f * 3 * model->nv, lp.cache[f].P, sizeof(double) * 3 * (size_t)model->nv);
        }
    }
    free(restarted);
    hs__lp_free_state(&lp);
    if (st == HS_OK && res) res->surf = surf; /* kept: evaluating the fit needs the same surface */
    else hs_surface_destroy(surf);
    hs__tables_free(&t);
    free(beta0);
    run->stage_tolerance = tol0;
    return st;
}

void hs__fit_result_free(hs__fit_result *r) {
    hs_surface_destroy(r->surf);
    free(r->beta); free(r->theta); free(r->P); free(r->frame_stats); free(r->frame_points);
    free(r->frame_used_stats); free(r->frame_use); free(r->kp_wt); free(r->restarted);
    memset(r, 0, sizeof *r);
}

hs_status hs_learn(const hs_dataset *ds, const hs_learn_options *opt, hs_progress_fn progress, void *user,
                   hs_model **out) {
    const char *fn = "hs_learn";
    HS_TRY(hs__check_ptr(ds, fn, "dataset"));
    HS_TRY(hs__check_ptr(out, fn, "out"));
    if (opt && opt->size < sizeof(uint32_t) * 2)
        return hs__error(HS_ERR_INVALID_ARGUMENT, "%s: options.size = %u is too small", fn, opt->size);
    hs_learn_options o;
    options_defaults(opt, &o);
    HS_TRY(check_options(&o, fn));
    hs_model *tmpl = NULL;
    HS_TRY(hs_model_create_template(&tmpl));
    hs__run run = {progress, user, hs__now(), 0, 1, o.threads, 0, 0, 0};
    hs__frames d;
    hs_status st = hs__frames_load_dataset(ds, tmpl, o.max_points, progress, user, run.t0, &d);
    if (st == HS_OK) {
        if (d.S < 2 && o.method != HS_LEARN_TEMPLATE)
            st = hs__error(HS_ERR_INVALID_ARGUMENT, "%s: learning needs at least 2 subjects, the dataset has %d", fn, d.S);
        else
            st = hs__learn_frames(tmpl, &d, &o, &run, out, NULL);
        hs__frames_free(&d);
    }
    hs_model_destroy(tmpl);
    if (st == HS_OK) hs__clear_error();
    return st;
}
