/*
 * learn_state.c — owning set-up of a learning / fitting problem and the
 * steps its stages share (learn_state.h).
 */
#include "learn_state.h"

#include "closest.h"
#include "topology.h"

#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

/* The skin weights' pull to the template's (learn_weights), per unit of
 * weight in metres: 1 makes a change of 0.1 cost as much as 100 mm of one
 * data point's residual. Standard problem, held out 3000-3019 / 5000-5039,
 * posed mm: 0.1 / 0.3 / 1 / 3: 1.509 / 1.497, 1.393 / 1.387, 1.373 /
 * 1.322, 1.364 / 1.331; the template's weights, not learned: 1.326 / 1.331
 * (docs/learning.md, "Skin weights"). */
#ifndef HS__W_SKIN_TEMPLATE
#define HS__W_SKIN_TEMPLATE 1.0
#endif

/* Re-anchoring looks points farther than this up again (metres; learn_problem.h,
 * corr_fallback). Held-out subjects 1000-1019 from 2 frames, the session-16
 * models, PCA / joint (measured with a k-d tree look-up of every far point):
 * 1.405 / 1.388 mm without; 6 mm: 1.357 / 1.312; 4 mm: 1.328 / 1.286;
 * 2.5 mm: 1.303 / 1.261; 1.5 mm: 1.299 / 1.257 at 15 % more fit time
 * (docs/learning.md). */
#ifndef HS__CORR_FALLBACK
#define HS__CORR_FALLBACK 0.0025
#endif
/* A point looked up in vain is looked up again once its walk is this much
 * farther (metres). */
#ifndef HS__CORR_RETRY
#define HS__CORR_RETRY 0.0005
#endif
/* trim_back (learn_problem.h): the cosine between the surface's outward
 * normal and the view ray past which a one-view frame's point is on the far
 * side. A little past the silhouette (0), for the pose and shape errors of
 * a fit in progress. Validation subjects, standard models, PCA / joint
 * posed mm: 3000-3019 untrimmed 1.194 / 1.119, -0.1: 1.130 / 1.036, 0:
 * 1.122 / 1.031, 0.1: 1.119 / 1.034; 5000-5039 untrimmed 1.150 / 1.109, 0:
 * 1.105 / 1.069, 0.1: 1.098 / 1.068 (docs/learning.md). */
#ifndef HS__TRIM_BACK
#define HS__TRIM_BACK 0.1
#endif

void hs__lp_default_weights(hs__lp *lp) {
    /* Residuals are scaled to millimetres (w_data = 1000 per metre): a
     * regularizer weight of 1000 makes 1 mm of its quantity cost as much as
     * 1 mm of one data point's residual. */
    lp->w_data = 1000.0;
    /* Cauchy kernel at 5 mm in fits (learning sets its own, hs_learn_options):
     * forearm and flying points barely pull */
    lp->robust_scale = 0.005;
    lp->trim_boundary = 1;      /* points beyond the wrist opening weigh nothing (learn_problem.h) */
    lp->trim_back = HS__TRIM_BACK; /* ... nor those on the far side of a one-view frame's surface */
    lp->corr_fallback = HS__CORR_FALLBACK; /* far correspondences looked up again (learn_problem.h) */
    /* shape regularizers: tuned on the synthetic benchmark (10 subjects x
     * 3 frames, held-out subjects): 10x weaker or 3x stronger generalized worse */
    lp->w_lap = 1000.0 * 30.0;  /* the mean keeps the template's local shape */
    lp->w_abs = 1000.0 * 0.05;  /* ... and, weakly, its place (fixes the gauge) */
    lp->w_smooth = 1000.0 * 30.0; /* shape modes are smooth on the mesh */
    lp->w_bone = 1000.0 * 2.0;  /* joints follow the mesh around them */
    lp->w_beta = 3.0;           /* beta ~ N(0, 1) per mode */
    lp->w_center = 3.0;         /* the mean is the mean: sum over subjects of beta ~ 0 */
    lp->w_limit = 1000.0 * 0.3; /* 0.1 rad past a limit costs 30 mm */
    lp->w_pose = 3.0;           /* a weak prior towards mid-range */
    lp->w_wsum = 1000.0 * 0.1;
    lp->w_wsmooth = 1000.0 * 0.2; /* weights change slowly over the skin */
    lp->w_wtmpl = 1000.0 * HS__W_SKIN_TEMPLATE; /* and stay near the template's */
}

void hs__lp_free_state(hs__lp *lp) {
    hs__lp_free_caches(lp);
    hs__lp_free_stencil_memo(lp);
    hs__solve_small_release(lp);
    free(lp->face); free(lp->ab); free(lp->unknowns);
    lp->unknowns = lp->cscale = NULL;
    if (lp->point_weight == lp->trim_weight) lp->point_weight = NULL;
    free(lp->trim_weight);
    lp->trim_weight = NULL;
    free(lp->vj_count); free(lp->vj);
    free(lp->kp_wt);
    lp->kp_wt = NULL;
    free(lp->corr_tried);
    lp->corr_tried = NULL;
    lp->face = NULL; lp->ab = NULL; lp->V = lp->L = lp->W = lp->beta = lp->theta = NULL;
    lp->vj_count = lp->vj = NULL;
}

hs_status hs__lp_setup(hs__lp *lp, const hs_model *tmpl, const hs_surface *surf, const hs__tables *t,
                       const hs__frames *d, int K, const double *V, const double *L, const double *W,
                       const double *beta) {
    memset(lp, 0, sizeof *lp);
    const int nv = tmpl->nv, nd = tmpl->ndof;
    lp->model = tmpl;
    lp->surf = surf;
    lp->K = K; lp->nv = nv; lp->nf = tmpl->nf; lp->ndof = nd;
    lp->S = d->S; lp->F = d->F;
    lp->frame_subject = d->frame_subject;
    lp->N = d->N; lp->x = d->x; lp->frame = d->frame;
    lp->T = t->T; lp->lapT = t->lapT; lp->nbr_off = t->nbr_off; lp->nbr = t->nbr;
    lp->jr_off = t->jr_off; lp->jr_idx = t->jr_idx; lp->jr_w = t->jr_w; lp->jr_o = t->jr_o;
    lp->W_tmpl = tmpl->skin_w; lp->pose_mu = t->pose_mu; lp->pose_sigma = t->pose_sigma;
    lp->kp = d->kp; lp->kp_present = d->kp_present; /* weighed only where w_kp > 0 */
    lp->one_view = d->one_view;
    lp->edges = t->edges; lp->n_edges = t->n_edges;
    hs__lp_default_weights(lp);
    lp->face = hs__calloc(d->N, sizeof(int32_t), "correspondence faces");
    lp->ab = hs__calloc(2 * d->N, sizeof(double), "correspondences");
    /* The solver's unknowns but the correspondences, in one allocation in a
     * fixed order. Why: Ceres orders the parameter blocks of an elimination
     * group by their addresses, and that order sets the rounding of every
     * step; with separate allocations it followed the heap's layout, which
     * the scan-loading threads change from run to run, so the same data
     * and options learned a different model each time. */
    const size_t n_theta = (size_t)d->F * nd, n_beta = (size_t)d->S * K, n_V = (size_t)nv * 3 * K,
                 n_W = (size_t)nv * 4, n_L = (size_t)HS_NUM_JOINTS * 3 * K;
    lp->unknowns = hs__calloc(n_theta + n_beta + n_V + n_W + n_L + (size_t)K, sizeof(double), "unknowns");
    if (!lp->face || !lp->ab || !lp->unknowns) {
        hs__lp_free_state(lp);
        return HS_ERR_NO_MEMORY;
    }
    lp->theta = lp->unknowns;
    lp->beta = lp->theta + n_theta;
    lp->V = lp->beta + n_beta;
    lp->W = lp->V + n_V;
    lp->L = lp->W + n_W;
    lp->cscale = lp->L + n_L;
    for (int k = 0; k < K; k++) {
        for (int i = 0; i < nv; i++)
            for (int e = 0; e < 3; e++) lp->V[(size_t)i * 3 * K + 3 * k + e] = V[(size_t)k * 3 * nv + 3 * i + e];
        for (int m = 0; m < HS_NUM_JOINTS; m++)
            for (int e = 0; e < 3; e++) lp->L[(size_t)m * 3 * K + 3 * k + e] = L[(size_t)k * 75 + 3 * m + e];
    }
    memcpy(lp->W, W, sizeof(double) * 4 * (size_t)nv);
    lp->cscale[0] = 1.0;
    lp->cscale0 = 1.0;
    lp->need_dL = lp->need_sx = 1;
    for (int s = 0; s < d->S; s++) {
        if (beta) memcpy(lp->beta + (size_t)s * K, beta + (size_t)s * K, sizeof(double) * K);
        lp->beta[(size_t)s * K] = 1.0;
    }
    memcpy(lp->theta, d->theta0, sizeof(double) * (size_t)d->F * nd);
    hs_status st = hs__lp_vertex_joints(lp);
    if (st == HS_OK) st = hs__lp_alloc_caches(lp);
    if (st != HS_OK) { hs__lp_free_state(lp); return st; }
    hs__lp_prepare_frames(lp, 0, lp->F, false);
    return HS_OK;
}

void hs__lp_get_basis(const hs__lp *lp, double *V, double *L) {
    const int K = lp->K, nv = lp->nv;
    for (int k = 0; k < K; k++) {
        if (V)
            for (int i = 0; i < nv; i++)
                for (int e = 0; e < 3; e++) V[(size_t)k * 3 * nv + 3 * i + e] = lp->V[(size_t)i * 3 * K + 3 * k + e];
        if (L)
            for (int m = 0; m < HS_NUM_JOINTS; m++)
                for (int e = 0; e < 3; e++) L[(size_t)k * 75 + 3 * m + e] = lp->L[(size_t)m * 3 * K + 3 * k + e];
    }
}

/* ---- one frame's problem ----------------------------------------------- */

static size_t first_point(const hs__lp *lp, int f);

hs_status hs__lp_frame_problem(const hs__lp *lp, int f, hs__lp *sub) {
    static const int32_t subject0 = 0;
    const size_t n0 = first_point(lp, f), n = first_point(lp, f + 1) - n0;
    const int K = lp->K, nd = lp->ndof;
    /* everything lp has set (weights, priors, tables, shared shape), then
     * what is frame f's or sub's own */
    *sub = *lp;
    sub->S = 1; sub->F = 1;
    sub->frame_subject = &subject0;
    sub->N = n;
    sub->x = lp->x + 3 * n0;
    sub->point_weight = lp->point_weight && lp->point_weight != lp->trim_weight ? lp->point_weight + n0 : NULL;
    sub->trim_weight = NULL; sub->num_trimmed = 0;
    sub->corr_tried = NULL;
    sub->kp = lp->kp ? lp->kp + (size_t)f * 3 * HS_NUM_JOINTS : NULL;
    sub->kp_present = lp->kp_present ? lp->kp_present + (size_t)f * HS_NUM_JOINTS : NULL;
    sub->kp_wt = NULL;
    sub->one_view = lp->one_view ? lp->one_view + f : NULL;
    sub->vj_count = sub->vj = NULL;
    sub->cache = NULL; sub->memo = NULL; sub->small_ws = NULL;
    int32_t *frame = hs__calloc(n ? n : 1, sizeof(int32_t), "frame points"); /* all frame 0 */
    sub->frame = frame;
    sub->face = hs__alloc(n ? n : 1, sizeof(int32_t), "correspondence faces");
    sub->ab = hs__alloc(2 * (n ? n : 1), sizeof(double), "correspondences");
    sub->unknowns = hs__alloc((size_t)nd + (size_t)K, sizeof(double), "unknowns");
    if (!frame || !sub->face || !sub->ab || !sub->unknowns) {
        hs__lp_free_frame_problem(sub);
        return HS_ERR_NO_MEMORY;
    }
    sub->theta = sub->unknowns;
    sub->beta = sub->theta + nd;
    memcpy(sub->theta, lp->theta + (size_t)f * nd, sizeof(double) * (size_t)nd);
    memcpy(sub->beta, lp->beta + (size_t)lp->frame_subject[f] * K, sizeof(double) * (size_t)K);
    memcpy(sub->face, lp->face + n0, sizeof(int32_t) * n);
    memcpy(sub->ab, lp->ab + 2 * n0, sizeof(double) * 2 * n);
    hs_status st = hs__lp_vertex_joints(sub);
    if (st == HS_OK) st = hs__lp_alloc_caches(sub);
    if (st != HS_OK) {
        hs__lp_free_frame_problem(sub);
        return st;
    }
    if (lp->memo) hs__lp_enable_stencil_memo(sub, (size_t)64 << 20); /* as lp: the same result, faster */
    hs__lp_prepare_frames(sub, 0, 1, false);
    return HS_OK;
}

void hs__lp_free_frame_problem(hs__lp *sub) {
    /* V, L, W and the scales are lp's; theta and beta are sub's unknowns */
    sub->V = sub->L = sub->W = sub->cscale = NULL;
    free((void *)sub->frame);
    sub->frame = NULL;
    hs__lp_free_state(sub);
}

void hs__lp_commit_frame_problem(const hs__lp *sub, hs__lp *lp, int f) {
    const size_t n0 = first_point(lp, f);
    memcpy(lp->theta + (size_t)f * lp->ndof, sub->theta, sizeof(double) * (size_t)lp->ndof);
    memcpy(lp->face + n0, sub->face, sizeof(int32_t) * sub->N);
    memcpy(lp->ab + 2 * n0, sub->ab, sizeof(double) * 2 * sub->N);
}

/* ---- per-frame work on two threads ------------------------------------ */

typedef struct job {
    hs__lp *lp;
    int f0, f1;
    int init; /* 1: k-d tree start, 0: refine only */
    hs_status st;
} job;

static size_t first_point(const hs__lp *lp, int f) {
    /* points are stored frame by frame: binary search for the first of f */
    size_t lo = 0, hi = lp->N;
    while (lo < hi) {
        size_t mid = (lo + hi) / 2;
        if (lp->frame[mid] < f) lo = mid + 1;
        else hi = mid;
    }
    return lo;
}

/* Is (a, b) on a boundary edge of face f (within 1e-9)? Edge 0 is b = 0,
 * edge 1 a + b = 1, edge 2 a = 0 (topology.h). */
static int on_boundary(const hs__topology *t, int32_t f, const double *ab) {
    const int32_t *adj = t->adj + 3 * (size_t)f;
    return (adj[0] < 0 && ab[1] <= 1e-9) || (adj[1] < 0 && ab[0] + ab[1] >= 1 - 1e-9) ||
           (adj[2] < 0 && ab[0] <= 1e-9);
}

/* Frame points n0..n1 whose walk ended farther than corr_fallback (dist,
 * per point, 0 for those not to look up), looked up again: a new walk from
 * the face of the posed mesh P whose centroid is nearest, kept if it ends
 * closer; a look-up in vain is remembered in corr_tried. Without the buffer
 * the walked correspondences stand (still valid). */
static void look_up_far(hs__lp *lp, const double *P, size_t n0, size_t n1, const double *dist) {
    const int nf = lp->surf->nf;
    const int32_t *tri = lp->surf->topo->faces;
    double *cen = hs__alloc((size_t)nf * 3, sizeof(double), "re-anchoring");
    if (!cen) return;
    for (int t = 0; t < nf; t++)
        for (int e = 0; e < 3; e++)
            cen[3 * t + e] = (P[3 * tri[3 * t] + e] + P[3 * tri[3 * t + 1] + e] + P[3 * tri[3 * t + 2] + e]) / 3;
    for (size_t n = n0; n < n1; n++) {
        const double dn = dist[n - n0];
        if (dn <= lp->corr_fallback) continue;
        const double *xn = lp->x + 3 * n;
        int32_t face = 0;
        double best = HUGE_VAL;
        for (int t = 0; t < nf; t++) {
            const double dx = cen[3 * t] - xn[0], dy = cen[3 * t + 1] - xn[1], dz = cen[3 * t + 2] - xn[2];
            const double d2 = dx * dx + dy * dy + dz * dz;
            if (d2 < best) { best = d2; face = t; }
        }
        double ab[2] = {1.0 / 3, 1.0 / 3};
        const double dq = hs__closest_refine(lp->surf, P, xn, &face, ab, 10, NULL);
        if (dq < dn) {
            lp->face[n] = face;
            lp->ab[2 * n] = ab[0];
            lp->ab[2 * n + 1] = ab[1];
        }
        if (lp->corr_tried) lp->corr_tried[n] = dq < dn ? 0 : dn;
    }
    free(cen);
}

static void *corr_job(void *arg) {
    job *jb = arg;
    hs__lp *lp = jb->lp;
    jb->st = HS_OK;
    for (int f = jb->f0; f < jb->f1; f++) {
        const double *P = lp->cache[f].P;
        size_t n0 = first_point(lp, f), n1 = first_point(lp, f + 1);
        if (jb->init) {
            hs_closest *cl = NULL;
            const int density = lp->init_density > 0 ? lp->init_density : 4;
            hs_status st = hs_closest_create(lp->surf, P, 3 * (size_t)lp->nv, density, &cl);
            if (st != HS_OK) { jb->st = st; return NULL; }
            st = hs_closest_query(cl, n1 - n0, lp->x + 3 * n0, 1, lp->face + n0, lp->ab + 2 * n0, NULL, NULL);
            hs_closest_destroy(cl);
            if (st != HS_OK) { jb->st = st; return NULL; }
        } else {
            const int iters = lp->reanchor_iters > 0 ? lp->reanchor_iters : 4;
            double *dist = lp->corr_fallback > 0 ? hs__alloc(n1 - n0 + 1, sizeof(double), "re-anchoring") : NULL;
            size_t far = 0;
            for (size_t n = n0; n < n1; n++) {
                double dn = hs__closest_refine(lp->surf, P, lp->x + 3 * n, &lp->face[n], &lp->ab[2 * n], iters, NULL);
                if (!dist) continue;
                /* not looked up: a point walked to the wrist opening (the
                 * forearm's, far by right), or one looked up before at about
                 * this distance in vain */
                if (on_boundary(lp->surf->topo, lp->face[n], &lp->ab[2 * n]) ||
                    (lp->corr_tried && lp->corr_tried[n] > 0 && dn < lp->corr_tried[n] + HS__CORR_RETRY))
                    dn = 0;
                far += (dist[n - n0] = dn) > lp->corr_fallback;
            }
            if (far) look_up_far(lp, P, n0, n1, dist);
            free(dist);
        }
    }
    return NULL;
}

static hs_status run_frames(hs__lp *lp, int init, int threads) {
    int T = threads < 1 ? 1 : (threads > 8 ? 8 : threads);
    if (T > lp->F) T = lp->F;
    job jobs[8];
    pthread_t tid[8];
    for (int t = 0; t < T; t++) jobs[t] = (job){lp, lp->F * t / T, lp->F * (t + 1) / T, init, HS_OK};
    int started = 0;
    for (int t = 1; t < T; t++)
        if (pthread_create(&tid[t], NULL, corr_job, &jobs[t]) == 0) started |= 1 << t;
        else corr_job(&jobs[t]); /* no thread: do it here */
    corr_job(&jobs[0]);
    for (int t = 1; t < T; t++)
        if (started & (1 << t)) pthread_join(tid[t], NULL);
    for (int t = 0; t < T; t++)
        if (jobs[t].st != HS_OK) return jobs[t].st;
    return HS_OK;
}

hs_status hs__lp_init_correspondences(hs__lp *lp, int threads) {
    hs__lp_prepare_frames(lp, 0, lp->F, false);
    return run_frames(lp, 1, threads);
}

/* Whether point n of a one-view frame is matched to the far side of its
 * frame's posed surface (learn_problem.h, trim_back). */
static int far_side(const hs__lp *lp, size_t n) {
    const int f = lp->frame[n];
    if (!lp->one_view || !lp->one_view[f]) return 0;
    double p[3], da[3], db[3], nrm[3];
    hs__surface_eval1(lp->surf, lp->cache[f].P, lp->face[n], lp->ab[2 * n], lp->ab[2 * n + 1], p, da, db);
    hs__v3_cross(da, db, nrm);
    const double *x = lp->x + 3 * n;
    return hs__v3_dot(nrm, x) > lp->trim_back * hs__v3_norm(nrm) * hs__v3_norm(x);
}

/* Why point n weighs nothing, or that it weighs in: the wrist opening's
 * test first, so a point there counts there whatever its side. */
enum { KEPT = 0, BEYOND_WRIST = 1, FAR_SIDE = 2 }; /* also the order of hs__lp_frame_use's use[] */
static int set_aside(const hs__lp *lp, size_t n) {
    if (lp->trim_boundary && on_boundary(lp->surf->topo, lp->face[n], &lp->ab[2 * n])) return BEYOND_WRIST;
    return far_side(lp, n) ? FAR_SIDE : KEPT;
}

static void trim_points(hs__lp *lp) {
    if ((!lp->trim_boundary && !lp->one_view) || lp->N == 0) return;
    if (!lp->trim_weight) {
        if (lp->point_weight) return; /* the caller's weights rule */
        lp->trim_weight = hs__alloc(lp->N, sizeof(double), "point weights");
        if (!lp->trim_weight) return; /* without trimming the fit is still valid */
        lp->point_weight = lp->trim_weight;
    }
    size_t trimmed = 0;
    for (size_t n = 0; n < lp->N; n++) {
        const int out = set_aside(lp, n) != KEPT;
        lp->trim_weight[n] = out ? 0.0 : 1.0;
        trimmed += (size_t)out;
    }
    lp->num_trimmed = trimmed;
}

void hs__lp_reanchor(hs__lp *lp, int threads) {
    hs__lp_prepare_frames(lp, 0, lp->F, false);
    if (lp->corr_fallback > 0 && !lp->corr_tried) /* (without it every far point is looked up each time) */
        lp->corr_tried = hs__calloc(lp->N ? lp->N : 1, sizeof(double), "re-anchoring");
    run_frames(lp, 0, threads); /* refine-only jobs cannot fail */
    trim_points(lp);
}

/* ---- stages -------------------------------------------------------------- */

typedef struct stage_ctx {
    hs__run *run;
    const char *name;
    int round, rounds, iters;
} stage_ctx;

static int on_iteration(void *user, int iteration, double cost, double elapsed) {
    (void)elapsed;
    stage_ctx *c = user;
    if (!c->run->progress) return 0;
    hs_progress p = {c->name, c->run->stage_index, c->run->num_stages, c->round * c->iters + iteration,
                     c->rounds * c->iters, cost, hs__now() - c->run->t0, ""};
    return c->run->progress(c->run->user, &p);
}

hs_status hs__lp_stage(hs__lp *lp, unsigned free, int rounds, int iters, const char *name, hs__run *run) {
    stage_ctx ctx = {run, name, 0, rounds, iters};
    hs__solve_config cfg = {free, iters, run->threads, run->function_tolerance > 0 ? run->function_tolerance : 1e-6,
                            0, 1, on_iteration, &ctx};
    double last = HUGE_VAL;
    for (int r = 0; r < rounds; r++) {
        ctx.round = r;
        if (free & HS__FREE_CORR) hs__lp_reanchor(lp, run->threads);
        if (lp->kp_robust > 0 && (free & HS__FREE_THETA)) HS_TRY(hs__lp_update_keypoint_weights(lp));
        hs__solve_report rep;
        HS_TRY(hs__lp_solve(lp, &cfg, &rep));
        cfg.initial_radius = rep.final_radius < 1e4 ? rep.final_radius : 1e4; /* the next round starts where this one ended */
        /* a stage whose round (re-anchoring and an accepted step) no longer
         * lowers the cost by stage_tolerance of it is done; a round whose
         * step was rejected only shrank the trust region: go on */
        if (run->stage_tolerance > 0 && rep.final_cost < rep.initial_cost &&
            last - rep.final_cost < run->stage_tolerance * rep.final_cost)
            break;
        last = rep.final_cost;
    }
    if (free & HS__FREE_CORR) hs__lp_reanchor(lp, run->threads);
    run->stage_index++;
    return HS_OK;
}

static int cmp_double(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return x < y ? -1 : x > y;
}

void hs__stats(double *v, size_t n, double *mean, double *median, double *p95) {
    if (n == 0) { *mean = *median = *p95 = 0; return; }
    double s = 0;
    for (size_t i = 0; i < n; i++) s += v[i];
    qsort(v, n, sizeof(double), cmp_double);
    *mean = s / (double)n;
    *median = v[n / 2];
    *p95 = v[(size_t)(0.95 * (double)(n - 1))];
}

/* Distances of points [n0, n1) to their frames' current surfaces. */
static void distances(const hs__lp *lp, size_t n0, size_t n1, double *e) {
    for (size_t n = n0; n < n1; n++) {
        double p[3], r[3];
        hs__surface_eval1(lp->surf, lp->cache[lp->frame[n]].P, lp->face[n], lp->ab[2 * n], lp->ab[2 * n + 1], p,
                          NULL, NULL);
        hs__v3_sub(&lp->x[3 * n], p, r);
        e[n - n0] = hs__v3_norm(r);
    }
}

void hs__lp_point_errors(hs__lp *lp, double *mean, double *median, double *p95) {
    hs__lp_reanchor(lp, 2);
    double *e = malloc(sizeof(double) * (lp->N ? lp->N : 1));
    if (!e) { *mean = *median = *p95 = NAN; return; }
    distances(lp, 0, lp->N, e);
    hs__stats(e, lp->N, mean, median, p95);
    free(e);
}

void hs__lp_frame_errors(const hs__lp *lp, int f, double *mean, double *median, double *p95, size_t *count) {
    size_t n0 = first_point(lp, f), n1 = first_point(lp, f + 1);
    *count = n1 - n0;
    double *e = malloc(sizeof(double) * (n1 > n0 ? n1 - n0 : 1));
    if (!e) { *mean = *median = *p95 = NAN; return; }
    distances(lp, n0, n1, e);
    hs__stats(e, n1 - n0, mean, median, p95);
    free(e);
}

void hs__lp_frame_use(const hs__lp *lp, int f, double all[3], size_t *count, double used[3], size_t use[3]) {
    size_t n0 = first_point(lp, f), n1 = first_point(lp, f + 1), n = n1 - n0, k = 0;
    *count = n;
    use[0] = use[1] = use[2] = 0;
    /* one pass of distances for both: all points in e, the used ones after them */
    double *e = malloc(sizeof(double) * (n ? 2 * n : 1));
    if (!e) { all[0] = all[1] = all[2] = used[0] = used[1] = used[2] = NAN; return; }
    distances(lp, n0, n1, e);
    for (size_t i = 0; i < n; i++) {
        const int why = set_aside(lp, n0 + i); /* trim_points' rule */
        if (why == KEPT) e[n + k++] = e[i];
        else use[why]++;
    }
    use[KEPT] = k;
    hs__stats(e + n, k, &used[0], &used[1], &used[2]);
    hs__stats(e, n, &all[0], &all[1], &all[2]);
    free(e);
}
