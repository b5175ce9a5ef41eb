/*
 * solver_small.c — Levenberg-Marquardt in C for small problems with the
 * model fixed (personalizing a user from a few frames): the unknowns are a
 * few poses, one beta and every point's correspondence. The energy is
 * exactly the one solver_ceres.cpp builds (robust data term, joint limits,
 * pose prior, beta prior), and the step is the same damped Gauss-Newton
 * step with the correspondences eliminated by a Schur complement; what is
 * different is the cost of an iteration. Ceres' general eliminator pays
 * ~16 k instructions per point for its dynamic block sizes, locks and
 * bookkeeping; here a point's Jacobian is packed to the pose columns it
 * actually depends on (the chains of the bones its stencil is skinned to:
 * ~10-20 of 32 + beta) and folded into one small dense reduced matrix, so an
 * iteration over 2 x 1000 points costs a few milliseconds (bench_fit,
 * docs/benchmarks.md). hs__lp_solve picks this solver or Ceres.
 *
 * Conventions follow Ceres' so that both minimize the same function with
 * the same step rule: cost = 1/2 sum rho(|r|^2) + 1/2 |priors|^2 (joint
 * limits; the pose prior, learned and dense or per DOF; beta) with
 * rho the Cauchy kernel of scale robust_scale * w_data; the robust kernel
 * scales residual and Jacobian by sqrt(rho') (Ceres' corrector when
 * rho'' < 0, which holds for Cauchy); damping mu * clamp(diag(J^T J),
 * 1e-6, 1e32) with mu = 1 / radius, radius from 1e4, updated by the step
 * quality; a step is taken when it achieves >= 1e-3 of the predicted
 * decrease; (a, b) steps are clamped into the triangle like
 * TriangleManifold.
 */
#include "learn_solver.h"

#include "linalg.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* F * ndof + S * (K - 1) unknowns besides the correspondences, at most */
#define SMALL_MAX_F 320

typedef struct {
    /* per point, for its current face (rebuilt when a step walks it into
     * another face) */
    int32_t *map, *idx, *joints; /* its slot of the pool */
    int raw, count, nj;
} pt_info;

/* The workspace lives as long as its problem (lp->small_ws, freed by
 * hs__lp_free_state): a fit solves the same problem ~30 times (its rounds),
 * and fresh buffers of a few MiB per solve came from mmap each time, their
 * first touch a page fault: 161 k faults, 20 % of a fit's time in the kernel
 * (perf). Sized once for the largest system the problem can pose (beta
 * free); each solve uses its own nf and mf within that. */
struct hs__small_ws {
    hs__lp *lp;
    unsigned free;
    int nf;          /* unknowns of the reduced system */
    int mf;          /* most f columns one point can touch */
    pt_info *pt;     /* N */
    int32_t *pool;   /* the map / idx / joints lists: a slot of `slot` entries per point */
    size_t slot;
    int32_t *face0;  /* N: faces before a step (to go back on rejection) */
    /* per point: packed Jacobians and residual (robust-scaled) */
    double *Je;      /* N * 6 */
    double *Jf;      /* N * 3 * mf */
    int32_t *gi;     /* N * mf: global column of each packed f column */
    int32_t *m;      /* N: packed f columns */
    double *r;       /* N * 3 */
    double *Ai;      /* N * 4: inverse of the damped 2x2 block */
    double *B;       /* N * 2 * mf: Je^T Jf */
    double *ge;      /* N * 2 */
    double *de;      /* N * 2: the step of (a, b) */
    /* reduced system */
    double *H;       /* nf * nf (JfJf minus the eliminated part, + priors) */
    double *g;       /* nf: reduced gradient */
    double *gfull;   /* nf: unreduced gradient (f part) */
    double *Df;      /* nf: diag(J^T J) of the f unknowns */
    double *df;      /* nf: the step */
    double *x0;      /* nf + 2N: saved unknowns for a rejected step */
    double *Jpose;   /* 2 ndof x ndof: one frame's pose-term Jacobian */
    double *Jkt, *Jkb; /* 75 x ndof, 75 x (K - 1): one frame's keypoint-term Jacobians */
    double *Hd, *gd; /* nf * nf, nf: the damped, reduced system of a step */
};
typedef struct hs__small_ws small_ws;

static int theta_col(const small_ws *w, int f, int d) { return f * w->lp->ndof + d; }
static int beta_col(const small_ws *w, int s, int k) { /* k >= 1 */
    const hs__lp *lp = w->lp;
    return lp->F * lp->ndof + s * (lp->K - 1) + (k - 1);
}

int hs__solve_small_applies(const hs__lp *lp, unsigned free) {
    if (free & (HS__FREE_BASIS | HS__FREE_JOINTS | HS__FREE_WEIGHTS)) return 0;
    if (!(free & HS__FREE_THETA)) return 0; /* correspondences alone: leave it to Ceres */
    const long nf = (long)lp->F * lp->ndof + ((free & HS__FREE_BETA) ? (long)lp->S * (lp->K - 1) : 0);
    return nf <= SMALL_MAX_F;
}

static void ws_free(small_ws *w) {
    if (!w) return;
    free(w->pt); free(w->pool); free(w->face0); free(w->Je); free(w->Jf); free(w->gi); free(w->m); free(w->r);
    free(w->Ai); free(w->B); free(w->ge); free(w->de); free(w->H); free(w->g); free(w->gfull);
    free(w->Df); free(w->df); free(w->x0); free(w->Jpose); free(w->Jkt); free(w->Jkb); free(w->Hd); free(w->gd);
    free(w);
}

void hs__solve_small_release(hs__lp *lp) {
    ws_free(lp->small_ws);
    lp->small_ws = NULL;
}

/* Point n's stencil lists for its current face. */
static void pt_build(small_ws *w, size_t n) {
    const hs__lp *lp = w->lp;
    pt_info *q = &w->pt[n];
    const int32_t *cv = hs__limit_face_points(lp->surf->lim, lp->face[n], &q->raw);
    int32_t *p = w->pool + w->slot * n;
    q->map = p;
    q->idx = p + q->raw;
    q->count = hs__lp_unique_stencil(q->raw, cv, q->map, q->idx);
    q->joints = q->idx + q->count;
    q->nj = hs__lp_point_joints(lp, q->count, q->idx, q->joints);
}

/* The problem's workspace for a solve of the unknowns `free`, allocated on
 * its first solve (a problem's sizes are fixed at hs__lp_setup, which
 * starts without one); every point's stencil lists rebuilt (its face may
 * have changed since the last solve). */
static hs_status ws_get(hs__lp *lp, unsigned free, small_ws **out) {
    const int K = lp->K, nd = lp->ndof;
    small_ws *w = lp->small_ws;
    if (!w) {
        w = hs__calloc(1, sizeof *w, "fit solver");
        if (!w) return HS_ERR_NO_MEMORY;
        /* sized for beta free, the largest system */
        const size_t N = lp->N, mf = (size_t)nd + (K > 1 ? K - 1 : 0);
        const size_t nf = (size_t)lp->F * nd + (K > 1 ? (size_t)lp->S * (K - 1) : 0);
        w->pt = hs__alloc(N, sizeof(pt_info), "fit solver");
        /* lists: per point at most a face's control points (map), as many
         * unique vertices, and 25 joints; any face's, since points walk */
        w->slot = 2 * (size_t)(lp->surf->max_cv > 0 ? lp->surf->max_cv : 1) + HS_NUM_JOINTS;
        w->pool = hs__alloc(N, w->slot * sizeof(int32_t), "fit solver");
        w->face0 = hs__alloc(N, sizeof(int32_t), "fit solver");
        w->Je = hs__alloc(N, 6 * sizeof(double), "fit solver");
        w->Jf = hs__alloc(N * 3, mf * sizeof(double), "fit solver");
        w->gi = hs__alloc(N, mf * sizeof(int32_t), "fit solver");
        w->m = hs__alloc(N, sizeof(int32_t), "fit solver");
        w->r = hs__alloc(N, 3 * sizeof(double), "fit solver");
        w->Ai = hs__alloc(N, 4 * sizeof(double), "fit solver");
        w->B = hs__alloc(N * 2, mf * sizeof(double), "fit solver");
        w->ge = hs__alloc(N, 2 * sizeof(double), "fit solver");
        w->de = hs__alloc(N, 2 * sizeof(double), "fit solver");
        w->H = hs__alloc(nf * nf, sizeof(double), "fit solver");
        w->g = hs__alloc(nf, sizeof(double), "fit solver");
        w->gfull = hs__alloc(nf, sizeof(double), "fit solver");
        w->Df = hs__alloc(nf, sizeof(double), "fit solver");
        w->df = hs__alloc(nf, sizeof(double), "fit solver");
        w->x0 = hs__alloc(nf + 2 * N, sizeof(double), "fit solver");
        w->Jpose = hs__alloc(2 * (size_t)nd * nd, sizeof(double), "fit solver");
        w->Jkt = hs__alloc(3 * HS_NUM_JOINTS * (size_t)nd, sizeof(double), "fit solver");
        w->Jkb = hs__alloc(3 * HS_NUM_JOINTS * (size_t)(K > 1 ? K - 1 : 1), sizeof(double), "fit solver");
        w->Hd = hs__alloc(nf * nf, sizeof(double), "fit solver");
        w->gd = hs__alloc(nf, sizeof(double), "fit solver");
        lp->small_ws = w;
        if (!w->pt || !w->pool || !w->face0 || !w->Je || !w->Jf || !w->gi || !w->m || !w->r || !w->Ai || !w->B ||
            !w->ge || !w->de || !w->H || !w->g || !w->gfull || !w->Df || !w->df || !w->x0 || !w->Jpose || !w->Jkt ||
            !w->Jkb || !w->Hd || !w->gd) {
            hs__solve_small_release(lp);
            return HS_ERR_NO_MEMORY;
        }
    }
    w->lp = lp;
    w->free = free;
    const int beta_free = (free & HS__FREE_BETA) && K > 1;
    w->nf = lp->F * nd + (beta_free ? lp->S * (K - 1) : 0);
    w->mf = nd + (beta_free ? K - 1 : 0);
    for (size_t n = 0; n < lp->N; n++) pt_build(w, n);
    *out = w;
    return HS_OK;
}

/* The unknowns f (poses, free betas) as one vector and back. */
static void get_f(const small_ws *w, double *x) {
    const hs__lp *lp = w->lp;
    memcpy(x, lp->theta, sizeof(double) * (size_t)lp->F * lp->ndof);
    if (w->nf > lp->F * lp->ndof)
        for (int s = 0; s < lp->S; s++)
            for (int k = 1; k < lp->K; k++) x[beta_col(w, s, k)] = lp->beta[(size_t)s * lp->K + k];
}
static void set_f(small_ws *w, const double *x) {
    hs__lp *lp = w->lp;
    memcpy(lp->theta, x, sizeof(double) * (size_t)lp->F * lp->ndof);
    if (w->nf > lp->F * lp->ndof)
        for (int s = 0; s < lp->S; s++)
            for (int k = 1; k < lp->K; k++) lp->beta[(size_t)s * lp->K + k] = x[beta_col(w, s, k)];
}

static double robust(const hs__lp *lp, double s, double *sqrt_rho1) {
    const double a = lp->robust_scale * lp->w_data;
    if (!(a > 0)) { *sqrt_rho1 = 1; return s; }
    const double a2 = a * a, t = 1 + s / a2;
    *sqrt_rho1 = sqrt(1 / t);
    return a2 * log(t);
}

/* The priors are rows r(x) over a few unknowns, linearized at the current
 * point (columns and values of the row's gradient): the pose terms
 * (hs__lp_pose_residuals, shared with the Ceres adapter: joint limits, the
 * learned or generic pose prior), the keypoint terms
 * (hs__lp_keypoint_residuals, likewise), the beta prior and the subjects'
 * centring. One enumeration serves the cost, the normal equations
 * and the model decrease, so they cannot disagree. Columns ascend in a row. */
#define ROW_CAP (HS__MAX_DOFS + HS__MAX_COMPONENTS) /* a keypoint row: a frame's pose and its subject's beta */
typedef struct {
    int n;
    int32_t col[ROW_CAP];
    double val[ROW_CAP];
} prior_row;

typedef void (*row_fn)(small_ws *w, double r, const prior_row *row, void *ctx);

/* Start a row with the non-zero entries of Jq (ndof values, frame f's pose). */
static void row_theta(const small_ws *w, int f, const double *Jq, prior_row *row) {
    row->n = 0;
    for (int d = 0; d < w->lp->ndof; d++)
        if (Jq[d] != 0.0) {
            row->col[row->n] = theta_col(w, f, d);
            row->val[row->n++] = Jq[d];
        }
}

static void for_each_prior_row(small_ws *w, row_fn fn, void *ctx) {
    hs__lp *lp = w->lp;
    const int nd = lp->ndof, K = lp->K;
    prior_row row;
    if (w->free & HS__FREE_THETA)
        for (int f = 0; f < lp->F; f++) {
            double r[2 * HS__MAX_DOFS];
            hs__lp_pose_residuals(lp, lp->theta + (size_t)f * nd, r, w->Jpose);
            for (int q = 0; q < 2 * nd; q++) { /* the row's non-zero columns, ascending */
                row_theta(w, f, w->Jpose + (size_t)q * nd, &row);
                if (row.n) fn(w, r[q], &row, ctx); /* a row without columns has r = 0 */
            }
        }
    const int beta_free = w->nf > lp->F * nd;
    if ((w->free & HS__FREE_THETA) && lp->w_kp > 0 && lp->kp)
        for (int f = 0; f < lp->F; f++) {
            double r[3 * HS_NUM_JOINTS];
            if (!hs__lp_keypoint_residuals(lp, f, lp->theta + (size_t)f * nd, r, w->Jkt, beta_free ? w->Jkb : NULL, NULL))
                continue;
            const int s = lp->frame_subject[f];
            for (int q = 0; q < 3 * HS_NUM_JOINTS; q++) {
                row_theta(w, f, w->Jkt + (size_t)q * nd, &row);
                for (int k = 1; beta_free && k < K; k++) { /* beta columns come after every theta column */
                    const double v = w->Jkb[(size_t)q * (K - 1) + (k - 1)];
                    if (v == 0.0) continue;
                    row.col[row.n] = beta_col(w, s, k);
                    row.val[row.n++] = v;
                }
                if (row.n) fn(w, r[q], &row, ctx);
            }
        }
    if (beta_free) {
        for (int s = 0; s < lp->S; s++)
            for (int k = 1; k < K; k++) {
                row.n = 1;
                row.col[0] = beta_col(w, s, k);
                row.val[0] = lp->w_beta;
                fn(w, lp->w_beta * lp->beta[(size_t)s * K + k], &row, ctx);
            }
        if (lp->S > 1 && lp->w_center > 0 && lp->S <= 64)
            for (int k = 1; k < K; k++) {
                double sum = 0;
                row.n = lp->S;
                for (int s = 0; s < lp->S; s++) {
                    sum += lp->beta[(size_t)s * K + k];
                    row.col[s] = beta_col(w, s, k);
                    row.val[s] = lp->w_center;
                }
                fn(w, lp->w_center * sum, &row, ctx);
            }
    }
}

typedef struct { double cost; int with_jacobians; } cost_ctx;

static void add_row(small_ws *w, double r, const prior_row *row, void *ctx) {
    cost_ctx *c = ctx;
    c->cost += 0.5 * r * r;
    if (!c->with_jacobians) return;
    for (int a = 0; a < row->n; a++) {
        const int ca = row->col[a];
        const double va = row->val[a];
        w->g[ca] += va * r;
        w->gfull[ca] += va * r;
        w->Df[ca] += va * va;
        double *Hrow = &w->H[(size_t)ca * w->nf];
        for (int b = 0; b <= a; b++) Hrow[row->col[b]] += va * row->val[b]; /* lower triangle */
    }
}

/* The priors' cost (1/2 |r|^2); with Jacobians, their terms of H, g, Df. */
static double priors(small_ws *w, int with_jacobians) {
    cost_ctx c = {0, with_jacobians};
    for_each_prior_row(w, add_row, &c);
    return c.cost;
}

/* Cost at the current unknowns; with Jacobians, also the packed per-point
 * Jacobians and the undamped pieces of the normal equations (H, g, Df). */
static double evaluate(small_ws *w, int with_jacobians) {
    hs__lp *lp = w->lp;
    const int nd = lp->ndof, K = lp->K, mf = w->mf;
    const int beta_free = w->nf > lp->F * nd;
    hs__lp_prepare_frames(lp, 0, lp->F, with_jacobians != 0);
    if (with_jacobians) {
        memset(w->H, 0, sizeof(double) * (size_t)w->nf * w->nf);
        memset(w->g, 0, sizeof(double) * (size_t)w->nf);
        memset(w->gfull, 0, sizeof(double) * (size_t)w->nf);
        memset(w->Df, 0, sizeof(double) * (size_t)w->nf);
    }
    double cost = 0;
    double r[3], Jab[6], Jth[3 * HS__MAX_DOFS], Jb[3 * 64];
    for (size_t n = 0; n < lp->N; n++) {
        const pt_info *q = &w->pt[n];
        const int f = lp->frame[n], s = lp->frame_subject[f];
        hs__lp_data_residual(lp, n, &lp->ab[2 * n], q->map, q->count, q->idx, q->nj, q->joints, r,
                             with_jacobians ? Jab : NULL, with_jacobians ? Jth : NULL,
                             with_jacobians && beta_free ? Jb : NULL, NULL, NULL, NULL);
        const double sq = r[0] * r[0] + r[1] * r[1] + r[2] * r[2];
        double sc;
        cost += 0.5 * robust(lp, sq, &sc);
        if (!with_jacobians) continue;
        double *rr = &w->r[3 * n], *Je = &w->Je[6 * n], *Jf = &w->Jf[(size_t)3 * mf * n];
        int32_t *gi = &w->gi[(size_t)mf * n];
        for (int e = 0; e < 3; e++) rr[e] = sc * r[e];
        for (int e = 0; e < 6; e++) Je[e] = sc * Jab[e];
        /* pack the columns this point depends on */
        int m = 0;
        if (w->free & HS__FREE_THETA)
            for (int d = 0; d < nd; d++) {
                if (Jth[d] == 0.0 && Jth[nd + d] == 0.0 && Jth[2 * nd + d] == 0.0) continue;
                gi[m] = theta_col(w, f, d);
                for (int e = 0; e < 3; e++) Jf[e * mf + m] = sc * Jth[e * nd + d];
                m++;
            }
        if (beta_free)
            for (int k = 1; k < K; k++) {
                gi[m] = beta_col(w, s, k);
                for (int e = 0; e < 3; e++) Jf[e * mf + m] = sc * Jb[e * (K - 1) + (k - 1)];
                m++;
            }
        w->m[n] = m;
        /* the f x f block and gradient of this point */
        for (int i = 0; i < m; i++) {
            const double a0 = Jf[i], a1 = Jf[mf + i], a2 = Jf[2 * mf + i];
            double *Hrow = &w->H[(size_t)gi[i] * w->nf];
            for (int j = 0; j <= i; j++) Hrow[gi[j]] += a0 * Jf[j] + a1 * Jf[mf + j] + a2 * Jf[2 * mf + j];
            const double gv = a0 * rr[0] + a1 * rr[1] + a2 * rr[2];
            w->g[gi[i]] += gv;
            w->gfull[gi[i]] += gv;
            w->Df[gi[i]] += a0 * a0 + a1 * a1 + a2 * a2;
        }
    }
    cost += priors(w, with_jacobians);
    return cost;
}

/* Eliminate the correspondences from the damped system (mu), into the
 * lower triangle of w->H (a copy: Hd) and w->g (gd). */
static void eliminate(small_ws *w, double mu, double *Hd, double *gd) {
    hs__lp *lp = w->lp;
    const int nf = w->nf, mf = w->mf;
    memcpy(Hd, w->H, sizeof(double) * (size_t)nf * nf);
    memcpy(gd, w->g, sizeof(double) * (size_t)nf);
    for (int c = 0; c < nf; c++) {
        double d = w->Df[c] < 1e-6 ? 1e-6 : (w->Df[c] > 1e32 ? 1e32 : w->Df[c]);
        Hd[(size_t)c * nf + c] += mu * d;
    }
    const int corr = (w->free & HS__FREE_CORR) != 0;
    for (size_t n = 0; corr && n < lp->N; n++) {
        const double *Je = &w->Je[6 * n], *Jf = &w->Jf[(size_t)3 * mf * n], *rr = &w->r[3 * n];
        const int32_t *gi = &w->gi[(size_t)mf * n];
        const int m = w->m[n];
        /* A = Je^T Je + mu D_e (2 x 2); Je row-major 3 x 2 */
        double a00 = Je[0] * Je[0] + Je[2] * Je[2] + Je[4] * Je[4];
        double a01 = Je[0] * Je[1] + Je[2] * Je[3] + Je[4] * Je[5];
        double a11 = Je[1] * Je[1] + Je[3] * Je[3] + Je[5] * Je[5];
        a00 += mu * (a00 < 1e-6 ? 1e-6 : a00);
        a11 += mu * (a11 < 1e-6 ? 1e-6 : a11);
        double det = a00 * a11 - a01 * a01;
        if (!(det > 0)) det = 1e-300;
        double *Ai = &w->Ai[4 * n];
        Ai[0] = a11 / det; Ai[1] = -a01 / det; Ai[2] = -a01 / det; Ai[3] = a00 / det;
        double *ge = &w->ge[2 * n], *B = &w->B[(size_t)2 * mf * n];
        ge[0] = Je[0] * rr[0] + Je[2] * rr[1] + Je[4] * rr[2];
        ge[1] = Je[1] * rr[0] + Je[3] * rr[1] + Je[5] * rr[2];
        for (int i = 0; i < m; i++) {
            B[i] = Je[0] * Jf[i] + Je[2] * Jf[mf + i] + Je[4] * Jf[2 * mf + i];
            B[mf + i] = Je[1] * Jf[i] + Je[3] * Jf[mf + i] + Je[5] * Jf[2 * mf + i];
        }
        /* Hd -= B^T Ai B, gd -= B^T Ai ge */
        const double t0 = Ai[0] * ge[0] + Ai[1] * ge[1], t1 = Ai[2] * ge[0] + Ai[3] * ge[1];
        for (int i = 0; i < m; i++) {
            const double c0 = Ai[0] * B[i] + Ai[2] * B[mf + i], c1 = Ai[1] * B[i] + Ai[3] * B[mf + i];
            double *Hrow = &Hd[(size_t)gi[i] * nf];
            for (int j = 0; j <= i; j++) Hrow[gi[j]] -= c0 * B[j] + c1 * B[mf + j];
            gd[gi[i]] -= B[i] * t0 + B[mf + i] * t1;
        }
    }
}

/* Decrease of the linearized data cost for the step (df, de):
 * -(r.v + 1/2 |v|^2) per point with v = J d. */
static double model_decrease(const small_ws *w) {
    const hs__lp *lp = w->lp;
    const int mf = w->mf;
    double dec = 0;
    for (size_t n = 0; n < lp->N; n++) {
        const double *Je = &w->Je[6 * n], *Jf = &w->Jf[(size_t)3 * mf * n], *rr = &w->r[3 * n], *de = &w->de[2 * n];
        const int32_t *gi = &w->gi[(size_t)mf * n];
        double v[3];
        for (int e = 0; e < 3; e++) {
            double acc = Je[2 * e] * de[0] + Je[2 * e + 1] * de[1];
            for (int i = 0; i < w->m[n]; i++) acc += Jf[e * mf + i] * w->df[gi[i]];
            v[e] = acc;
        }
        dec -= rr[0] * v[0] + rr[1] * v[1] + rr[2] * v[2] + 0.5 * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    }
    return dec;
}

static void decrease_row(small_ws *w, double r, const prior_row *row, void *ctx) {
    double jd = 0;
    for (int a = 0; a < row->n; a++) jd += row->val[a] * w->df[row->col[a]];
    *(double *)ctx -= r * jd + 0.5 * jd * jd;
}

/* The priors' share of the model decrease: -(r.(J d) + 1/2 |J d|^2). */
static double prior_decrease(small_ws *w) {
    double dec = 0;
    for_each_prior_row(w, decrease_row, &dec);
    return dec;
}

hs_status hs__solve_small(hs__lp *lp, const hs__solve_config *cfg, hs__solve_report *rep) {
    const double t0 = hs__now();
    small_ws *w;
    const unsigned fr = cfg->free;
    lp->need_dL = (fr & HS__FREE_BETA) != 0;
    lp->need_sx = 0;
    HS_TRY(ws_get(lp, fr, &w));
    const int nf = w->nf;
    const size_t N = lp->N;
    double *Hd = w->Hd, *gd = w->gd;
    const double tol = cfg->function_tolerance > 0 ? cfg->function_tolerance : 1e-7;
    double radius = cfg->initial_radius > 0 ? cfg->initial_radius : 1e4, decrease_factor = 2;
    double cost = evaluate(w, 1);
    const double initial = cost;
    int it = 0, cancelled = 0;
    hs_status st = HS_OK;
    if (!isfinite(cost)) st = hs__error(HS_ERR_NUMERIC, "fit: the initial cost is not finite");
    if (st == HS_OK && cfg->progress && cfg->progress(cfg->user, 0, cost, hs__now() - t0)) cancelled = 1;
    while (st == HS_OK && !cancelled && it < cfg->max_iterations) {
        it++;
        const double mu = 1 / radius;
        eliminate(w, mu, Hd, gd);
        int ok = hs__cholesky(Hd, nf); /* only the lower triangle was filled */
        double new_cost = HUGE_VAL, rho = -1;
        if (ok) {
            for (int c = 0; c < nf; c++) w->df[c] = -gd[c];
            hs__cholesky_solve(Hd, nf, w->df);
            /* back-substitute the correspondences: de = -Ai (ge + B df) */
            const int mf = w->mf;
            for (size_t n = 0; n < N; n++) {
                double *de = &w->de[2 * n];
                if (!(fr & HS__FREE_CORR)) { de[0] = de[1] = 0; continue; }
                const double *B = &w->B[(size_t)2 * mf * n], *Ai = &w->Ai[4 * n], *ge = &w->ge[2 * n];
                const int32_t *gi = &w->gi[(size_t)mf * n];
                double b0 = ge[0], b1 = ge[1];
                for (int i = 0; i < w->m[n]; i++) { b0 += B[i] * w->df[gi[i]]; b1 += B[mf + i] * w->df[gi[i]]; }
                de[0] = -(Ai[0] * b0 + Ai[1] * b1);
                de[1] = -(Ai[2] * b0 + Ai[3] * b1);
            }
            const double pred = model_decrease(w) + prior_decrease(w);
            /* try the step (keep the current point to go back to) */
            get_f(w, w->x0);
            memcpy(w->x0 + nf, lp->ab, sizeof(double) * 2 * N);
            memcpy(w->face0, lp->face, sizeof(int32_t) * N);
            double *x1 = gd; /* gd is free again */
            for (int c = 0; c < nf; c++) x1[c] = w->x0[c] + w->df[c];
            set_f(w, x1);
            for (size_t n = 0; n < N; n++) {
                double a = lp->ab[2 * n] + w->de[2 * n], b = lp->ab[2 * n + 1] + w->de[2 * n + 1];
                if (cfg->walk && (a < 0 || b < 0 || a + b > 1)) {
                    /* walk on over the current surface (the caches still
                     * hold the linearization point's posed meshes) */
                    double u[2] = {lp->ab[2 * n], lp->ab[2 * n + 1]}, step[2] = {w->de[2 * n], w->de[2 * n + 1]};
                    int32_t fc = lp->face[n];
                    hs__surface_walk1(lp->surf, lp->cache[lp->frame[n]].P, &fc, u, step, NULL);
                    lp->ab[2 * n] = u[0];
                    lp->ab[2 * n + 1] = u[1];
                    if (fc != lp->face[n]) {
                        lp->face[n] = fc;
                        pt_build(w, n);
                    }
                    continue;
                }
                /* TriangleManifold's Plus: stop at the edge */
                if (a < 0) a = 0;
                if (b < 0) b = 0;
                const double sum = a + b;
                if (sum > 1) { a /= sum; b /= sum; }
                lp->ab[2 * n] = a;
                lp->ab[2 * n + 1] = b;
            }
            new_cost = evaluate(w, 0);
            rho = pred > 0 && isfinite(new_cost) ? (cost - new_cost) / pred : -1;
        }
        if (ok && rho > 1e-3) { /* accepted */
            const double change = cost - new_cost;
            /* the Jacobians at the new point only if another iteration
             * follows (a fit's rounds are often a single iteration) */
            cost = it < cfg->max_iterations && change > tol * new_cost ? evaluate(w, 1) : new_cost;
            const double t = 2 * rho - 1;
            double f = 1 - t * t * t;
            radius = radius / (f > 1.0 / 3 ? f : 1.0 / 3);
            if (radius > 1e16) radius = 1e16;
            decrease_factor = 2;
            if (cfg->progress && cfg->progress(cfg->user, it, cost, hs__now() - t0)) cancelled = 1;
            if (change <= tol * cost) break;
        } else {
            if (ok) { /* back to where we were */
                set_f(w, w->x0);
                memcpy(lp->ab, w->x0 + nf, sizeof(double) * 2 * N);
                for (size_t n = 0; n < N; n++)
                    if (lp->face[n] != w->face0[n]) {
                        lp->face[n] = w->face0[n];
                        pt_build(w, n);
                    }
            }
            radius /= decrease_factor;
            decrease_factor *= 2;
            if (cfg->progress && cfg->progress(cfg->user, it, cost, hs__now() - t0)) cancelled = 1;
            if (radius < 1e-32) break;
        }
    }
    /* the caches must match the final unknowns for whoever reads them next */
    hs__lp_prepare_frames(lp, 0, lp->F, false);
    if (rep) {
        rep->initial_cost = initial;
        rep->final_cost = cost;
        rep->final_radius = radius;
        rep->iterations = it + 1; /* like Ceres: iteration 0 is the start */
        rep->seconds = hs__now() - t0;
        snprintf(rep->message, sizeof rep->message, "small LM: %d iterations", it);
    }
    if (st == HS_OK && cancelled) st = hs__error(HS_ERR_CANCELLED, "solve cancelled by the progress callback");
    return st;
}

hs_status hs__lp_solve(hs__lp *lp, const hs__solve_config *cfg, hs__solve_report *rep) {
    if (hs__solve_small_applies(lp, cfg->free)) return hs__solve_small(lp, cfg, rep);
    return hs__solve(lp, cfg, rep);
}
