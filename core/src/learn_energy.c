/*
 * learn_energy.c — the data term of the learning and fitting energy: per-frame
 * caches of the posed mesh and its derivatives, and each point's residual
 * with its Jacobians (learn_problem.h has the notation).
 */
#include "learn_problem.h"

#include "ik.h"
#include "skeleton.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

hs_status hs__lp_alloc_caches(hs__lp *lp) {
    lp->cache = hs__calloc((size_t)lp->F, sizeof(hs__frame_cache), "frame caches");
    if (!lp->cache) return HS_ERR_NO_MEMORY;
    size_t nv = (size_t)lp->nv;
    for (int f = 0; f < lp->F; f++) {
        hs__frame_cache *c = &lp->cache[f];
        c->P = hs__alloc(3 * nv, sizeof(double), "posed vertices");
        c->M = hs__alloc(9 * nv, sizeof(double), "vertex Jacobians");
        c->Jt = hs__alloc(3 * (size_t)lp->ndof * nv, sizeof(double), "pose Jacobians");
        c->Sx = hs__alloc(12 * nv, sizeof(double), "bone transforms");
        c->D = hs__alloc(9 * HS__MAX_VJ * nv, sizeof(double), "joint Jacobians");
        if (!c->P || !c->M || !c->Jt || !c->Sx || !c->D) {
            hs__lp_free_caches(lp);
            return HS_ERR_NO_MEMORY;
        }
    }
    return HS_OK;
}

void hs__lp_free_caches(hs__lp *lp) {
    if (!lp->cache) return;
    for (int f = 0; f < lp->F; f++) {
        hs__frame_cache *c = &lp->cache[f];
        free(c->P); free(c->M); free(c->Jt); free(c->Sx); free(c->D);
    }
    free(lp->cache);
    lp->cache = NULL;
}

static bool on_path(int j, int m) { /* m is j or an ancestor of j */
    for (; j >= 0; j = hs__joint_parent[j])
        if (j == m) return true;
    return false;
}

hs_status hs__lp_vertex_joints(hs__lp *lp) {
    const hs_model *m = lp->model;
    lp->vj_count = hs__calloc((size_t)lp->nv, sizeof(int32_t), "vertex joint counts");
    lp->vj = hs__calloc((size_t)lp->nv * HS__MAX_VJ, sizeof(int32_t), "vertex joints");
    if (!lp->vj_count || !lp->vj) return HS_ERR_NO_MEMORY;
    for (int v = 0; v < lp->nv; v++) {
        bool used[HS_NUM_JOINTS] = {false};
        for (int s = 0; s < HS_MAX_INFLUENCES; s++)
            for (int j = m->skin_j[HS_MAX_INFLUENCES * v + s]; j >= 0; j = hs__joint_parent[j]) used[j] = true;
        int n = 0;
        for (int j = 0; j < HS_NUM_JOINTS; j++)
            if (used[j]) {
                if (n == HS__MAX_VJ)
                    return hs__error(HS_ERR_INTERNAL, "vertex %d depends on more than %d joints", v, HS__MAX_VJ);
                lp->vj[HS__MAX_VJ * v + n++] = j;
            }
        lp->vj_count[v] = n;
    }
    return HS_OK;
}

/* neutral position of vertex i for coefficients b (K) */
static inline void neutral_vertex(const hs__lp *lp, const double *b, int i, double *x) {
    const int K = lp->K;
    const double *blk = lp->V + (size_t)i * 3 * K;
    x[0] = x[1] = x[2] = 0;
    for (int k = 0; k < K; k++) {
        x[0] += b[k] * blk[3 * k];
        x[1] += b[k] * blk[3 * k + 1];
        x[2] += b[k] * blk[3 * k + 2];
    }
}

/* vertex i's skin weights as the frames are posed with them: lp->W's, or
 * with normalize_w normalized into wn as the model stores them */
static inline const double *skin_weights(const hs__lp *lp, int i, double *wn) {
    const double *w = &lp->W[HS_MAX_INFLUENCES * i];
    if (!lp->normalize_w) return w;
    hs__skin_normalize(w, wn);
    return wn;
}

void hs__lp_prepare_frames(hs__lp *lp, int f0, int f1, bool jacobians) {
    const hs_model *m = lp->model;
    const int K = lp->K, nd = lp->ndof;
    for (int f = f0; f < f1; f++) {
        hs__frame_cache *c = &lp->cache[f];
        const double *b = lp->beta + (size_t)lp->frame_subject[f] * K;
        const double *th = lp->theta + (size_t)f * nd;
        for (int q = 0; q < HS_NUM_JOINTS * 3; q++) {
            double acc = 0;
            for (int k = 0; k < K; k++) acc += b[k] * lp->L[(size_t)(q / 3) * 3 * K + 3 * k + q % 3];
            c->L[q] = acc;
        }
        hs__fk fk;
        hs__fk_compute(m, c->L, th, &fk);
        /* per joint, the joint DOFs on its path to the root (nd <= 64): a
         * slot's column loop visits only those */
        uint64_t on_path_dofs[HS_NUM_JOINTS] = {0};
        if (jacobians)
            for (int d = 0; d < nd; d++) {
                if (m->dofs[d].kind != HS__DOF_JOINT) continue;
                for (int j = 0; j < HS_NUM_JOINTS; j++)
                    if (on_path(j, m->dofs[d].joint)) on_path_dofs[j] |= (uint64_t)1 << d;
            }
        /* -[.]x J_l for the global rotation columns */
        for (int i = 0; i < lp->nv; i++) {
            const int32_t *js = &m->skin_j[HS_MAX_INFLUENCES * i];
            double wn[HS_MAX_INFLUENCES];
            const double *ws = skin_weights(lp, i, wn);
            double x[3], S[HS_MAX_INFLUENCES][3], p[3] = {0, 0, 0}, Mi[9] = {0};
            neutral_vertex(lp, b, i, x);
            for (int s = 0; s < HS_MAX_INFLUENCES; s++) {
                const double *B = &fk.B[9 * js[s]];
                double r[3];
                hs__v3_sub(x, &c->L[3 * js[s]], r);
                hs__m3_mul_v(B, r, S[s]);
                hs__v3_add(S[s], &fk.g[3 * js[s]], S[s]);
                for (int e = 0; e < 3; e++) p[e] += ws[s] * S[s][e];
                for (int e = 0; e < 9; e++) Mi[e] += ws[s] * B[e];
            }
            memcpy(&c->P[3 * i], p, sizeof p);
            memcpy(&c->M[9 * i], Mi, sizeof Mi);
            if (!jacobians) continue;
            if (lp->need_sx) memcpy(&c->Sx[12 * i], S, sizeof S);
            /* dP/dtheta */
            double *J = &c->Jt[(size_t)3 * nd * i];
            memset(J, 0, sizeof(double) * 3 * (size_t)nd);
            double q[3];
            hs__v3_sub(p, th, q);
            double Kq[9] = {0, q[2], -q[1], -q[2], 0, q[0], q[1], -q[0], 0}, KJ[9];
            hs__m3_mul(Kq, fk.Jl, KJ);
            for (int d = 0; d < nd; d++) {
                const hs__dof *dof = &m->dofs[d];
                if (dof->kind == HS__DOF_TRANSLATION) J[dof->axis * nd + d] = 1;
                else if (dof->kind == HS__DOF_ROTATION)
                    for (int e = 0; e < 3; e++) J[e * nd + d] = KJ[3 * e + dof->axis];
            }
            for (int s = 0; s < HS_MAX_INFLUENCES; s++) {
                if (ws[s] == 0.0) continue;
                for (uint64_t bits = on_path_dofs[js[s]]; bits; bits &= bits - 1) {
                    const int d = __builtin_ctzll(bits);
                    const double *u = &fk.axis[3 * d], *g = &fk.g[3 * m->dofs[d].joint];
                    double rel[3], t[3];
                    hs__v3_sub(S[s], g, rel);
                    hs__v3_cross(u, rel, t);
                    for (int e = 0; e < 3; e++) J[e * nd + d] += ws[s] * t[e];
                }
            }
            if (!lp->need_dL) continue;
            /* dP/dL_m = sum over slots whose path holds m of w (B_parent(m) - B_m) */
            double *D = &c->D[(size_t)9 * HS__MAX_VJ * i];
            for (int qj = 0; qj < lp->vj_count[i]; qj++) {
                int mj = lp->vj[HS__MAX_VJ * i + qj], pm = hs__joint_parent[mj];
                double wsum = 0;
                for (int s = 0; s < HS_MAX_INFLUENCES; s++)
                    if (ws[s] != 0.0 && on_path(js[s], mj)) wsum += ws[s];
                double *Dm = D + 9 * qj;
                for (int e = 0; e < 9; e++)
                    Dm[e] = wsum * ((pm >= 0 ? fk.B[9 * pm + e] : 0.0) - fk.B[9 * mj + e]);
            }
        }
    }
}

int hs__lp_unique_stencil(int raw, const int32_t *sidx, int32_t *map, int32_t *idx) {
    int count = 0;
    for (int q = 0; q < raw; q++) {
        int u = 0;
        while (u < count && idx[u] != sidx[q]) u++;
        if (u == count) idx[count++] = sidx[q];
        map[q] = u;
    }
    return count;
}

int hs__lp_point_joints(const hs__lp *lp, int count, const int32_t *idx, int32_t *joints) {
    bool used[HS_NUM_JOINTS] = {false};
    for (int c = 0; c < count; c++)
        for (int q = 0; q < lp->vj_count[idx[c]]; q++) used[lp->vj[HS__MAX_VJ * idx[c] + q]] = true;
    int n = 0;
    for (int j = 0; j < HS_NUM_JOINTS; j++)
        if (used[j]) joints[n++] = j;
    return n;
}

/* ---- the stencil memo ---------------------------------------------------- */

struct hs__stencil_memo {
    int stride;     /* unique stencil entries per slot */
    int32_t *face;  /* N: the slot's face, -1 empty */
    double *ab;     /* 2N */
    double *w;      /* N * 3 * stride: w, wa, wb of the unique vertices */
};

int hs__lp_enable_stencil_memo(hs__lp *lp, size_t max_bytes) {
    if (lp->memo) return 1;
    const int stride = hs__limit_max_stencil(lp->surf->lim);
    const size_t per = sizeof(int32_t) + 2 * sizeof(double) + 3 * (size_t)stride * sizeof(double);
    if (lp->N == 0 || stride < 1 || per > max_bytes / lp->N) return 0;
    struct hs__stencil_memo *m = calloc(1, sizeof *m);
    if (!m) return 0;
    m->stride = stride;
    m->face = malloc(sizeof(int32_t) * lp->N);
    m->ab = malloc(sizeof(double) * 2 * lp->N);
    m->w = malloc(sizeof(double) * 3 * (size_t)stride * lp->N);
    if (!m->face || !m->ab || !m->w) {
        free(m->face); free(m->ab); free(m->w); free(m);
        return 0;
    }
    for (size_t n = 0; n < lp->N; n++) m->face[n] = -1;
    lp->memo = m;
    return 1;
}

void hs__lp_free_stencil_memo(hs__lp *lp) {
    if (!lp->memo) return;
    free(lp->memo->face); free(lp->memo->ab); free(lp->memo->w); free(lp->memo);
    lp->memo = NULL;
}

void hs__lp_data_residual(const hs__lp *lp, size_t n, const double *ab, const int32_t *map, int count,
                          const int32_t *idx, int nj, const int32_t *joints, double *r, double *J_ab,
                          double *J_theta, double *J_beta, double **J_V, double **J_L, double **J_W) {
    const int K = lp->K, nd = lp->ndof, f = lp->frame[n];
    const hs__frame_cache *c = &lp->cache[f];
    const double *b = lp->beta + (size_t)lp->frame_subject[f] * K;
    const double pw = lp->w_data * (lp->point_weight ? lp->point_weight[n] : 1.0);
    int32_t sidx[HS__LIMIT_MAX_CV];
    double rw[HS__LIMIT_MAX_CV], rwa[HS__LIMIT_MAX_CV], rwb[HS__LIMIT_MAX_CV];
    double w[HS__LIMIT_MAX_CV], wa[HS__LIMIT_MAX_CV], wb[HS__LIMIT_MAX_CV];
    /* A face's stencil always has the same control points in the same order;
     * a point may appear more than once (Bfr near boundaries), so entries are
     * summed into the residual's unique vertices through map. */
    struct hs__stencil_memo *memo = lp->memo;
    double *slot = memo && count <= memo->stride ? memo->w + (size_t)3 * memo->stride * n : NULL;
    if (slot && memo->face[n] == lp->face[n] && memo->ab[2 * n] == ab[0] && memo->ab[2 * n + 1] == ab[1]) {
        memcpy(w, slot, sizeof(double) * (size_t)count);
        memcpy(wa, slot + memo->stride, sizeof(double) * (size_t)count);
        memcpy(wb, slot + 2 * memo->stride, sizeof(double) * (size_t)count);
    } else {
        memset(w, 0, sizeof(double) * (size_t)count);
        memset(wa, 0, sizeof(double) * (size_t)count);
        memset(wb, 0, sizeof(double) * (size_t)count);
        int raw = hs__limit_stencil(lp->surf->lim, lp->face[n], ab[0], ab[1], sidx, rw, rwa, rwb);
        for (int q = 0; q < raw; q++) {
            w[map[q]] += rw[q];
            wa[map[q]] += rwa[q];
            wb[map[q]] += rwb[q];
        }
        if (slot) {
            memcpy(slot, w, sizeof(double) * (size_t)count);
            memcpy(slot + memo->stride, wa, sizeof(double) * (size_t)count);
            memcpy(slot + 2 * memo->stride, wb, sizeof(double) * (size_t)count);
            memo->face[n] = lp->face[n];
            memo->ab[2 * n] = ab[0];
            memo->ab[2 * n + 1] = ab[1];
        }
    }
    double S[3] = {0, 0, 0}, Sa[3] = {0, 0, 0}, Sb[3] = {0, 0, 0};
    for (int q = 0; q < count; q++) {
        const double *P = &c->P[3 * idx[q]];
        for (int e = 0; e < 3; e++) { S[e] += w[q] * P[e]; Sa[e] += wa[q] * P[e]; Sb[e] += wb[q] * P[e]; }
    }
    const double *x = &lp->x[3 * n];
    for (int e = 0; e < 3; e++) r[e] = pw * (x[e] - S[e]);
    if (J_ab)
        for (int e = 0; e < 3; e++) { J_ab[2 * e] = -pw * Sa[e]; J_ab[2 * e + 1] = -pw * Sb[e]; }
    if (J_theta) {
        memset(J_theta, 0, sizeof(double) * 3 * (size_t)nd);
        for (int q = 0; q < count; q++) {
            const double *Jq = &c->Jt[(size_t)3 * nd * idx[q]], s = -pw * w[q];
            for (int e = 0; e < 3 * nd; e++) J_theta[e] += s * Jq[e];
        }
    }
    if (J_V)
        for (int q = 0; q < count; q++) {
            if (!J_V[q]) continue;
            const double *Mi = &c->M[9 * idx[q]];
            for (int rr = 0; rr < 3; rr++)
                for (int k = 0; k < K; k++)
                    for (int cc = 0; cc < 3; cc++) J_V[q][rr * 3 * K + 3 * k + cc] = -pw * w[q] * b[k] * Mi[3 * rr + cc];
        }
    /* sum_q w_q D_{q,m} for each joint m of the point, shared by the L and beta Jacobians */
    double DL[HS_NUM_JOINTS][9];
    if (J_L || J_beta) {
        memset(DL, 0, sizeof(double) * 9 * (size_t)nj);
        for (int q = 0; q < count; q++) {
            int i = idx[q];
            const double *D = &c->D[(size_t)9 * HS__MAX_VJ * i];
            int jq = 0;
            for (int t = 0; t < lp->vj_count[i]; t++) {
                int mj = lp->vj[HS__MAX_VJ * i + t];
                while (joints[jq] != mj) jq++; /* both lists are sorted */
                for (int e = 0; e < 9; e++) DL[jq][e] += w[q] * D[9 * t + e];
            }
        }
    }
    if (J_L)
        for (int q = 0; q < nj; q++) {
            if (!J_L[q]) continue;
            for (int rr = 0; rr < 3; rr++)
                for (int k = 0; k < K; k++)
                    for (int cc = 0; cc < 3; cc++) J_L[q][rr * 3 * K + 3 * k + cc] = -pw * b[k] * DL[q][3 * rr + cc];
        }
    if (J_beta && K > 1) {
        memset(J_beta, 0, sizeof(double) * 3 * (size_t)(K - 1));
        for (int k = 1; k < K; k++) {
            double acc[3] = {0, 0, 0};
            for (int q = 0; q < count; q++) {
                const double *Mi = &c->M[9 * idx[q]], *Vk = lp->V + (size_t)idx[q] * 3 * K + 3 * k;
                double t[3];
                hs__m3_mul_v(Mi, Vk, t);
                for (int e = 0; e < 3; e++) acc[e] += w[q] * t[e];
            }
            for (int q = 0; q < nj; q++) {
                const double *Lk = lp->L + (size_t)joints[q] * 3 * K + 3 * k;
                double t[3];
                hs__m3_mul_v(DL[q], Lk, t);
                for (int e = 0; e < 3; e++) acc[e] += t[e];
            }
            for (int e = 0; e < 3; e++) J_beta[e * (K - 1) + (k - 1)] = -pw * acc[e];
        }
    }
    if (J_W)
        for (int q = 0; q < count; q++) {
            if (!J_W[q]) continue;
            const double *Sq = &c->Sx[12 * idx[q]];
            if (!lp->normalize_w) {
                for (int rr = 0; rr < 3; rr++)
                    for (int s = 0; s < HS_MAX_INFLUENCES; s++) J_W[q][rr * 4 + s] = -pw * w[q] * Sq[3 * s + rr];
                continue;
            }
            /* P = sum_s w_s S_s / sum_s w_s: dP/dw_s = (S_s - P) / sum_s w_s */
            const double *Wq = &lp->W[HS_MAX_INFLUENCES * (size_t)idx[q]], *Pq = &c->P[3 * (size_t)idx[q]];
            double sum = 0;
            for (int s = 0; s < HS_MAX_INFLUENCES; s++) sum += Wq[s];
            const double g = sum > 0 ? -pw * w[q] / sum : 0.0;
            for (int rr = 0; rr < 3; rr++)
                for (int s = 0; s < HS_MAX_INFLUENCES; s++) J_W[q][rr * 4 + s] = g * (Sq[3 * s + rr] - Pq[rr]);
        }
}

void hs__lp_pose_residuals(const hs__lp *lp, const double *th, double *r, double *J) {
    const int nd = lp->ndof;
    const int learned = lp->pose_prior_n == nd - 6 && lp->pose_prior_n > 0;
    if (J) memset(J, 0, sizeof(double) * 2 * (size_t)nd * (size_t)nd);
    for (int d = 0; d < nd; d++) {
        r[2 * d] = r[2 * d + 1] = 0;
        if (d < 6) continue; /* the global DOFs are free */
        const hs__dof *q = &lp->model->dofs[d];
        const double v = th[d], viol = v > q->upper ? v - q->upper : (v < q->lower ? v - q->lower : 0.0);
        r[2 * d] = lp->w_limit * viol;
        if (J) J[(size_t)(2 * d) * nd + d] = viol != 0.0 ? lp->w_limit : 0.0;
        if (learned) { /* row d - 6 of the whitened residual (lower triangular) */
            const int n = lp->pose_prior_n, i = d - 6;
            const double *W = lp->pose_prior_whiten, *mu = lp->pose_prior_mean, wl = lp->w_pose_learned;
            double acc = 0;
            for (int j = 0; j <= i; j++) {
                acc += W[i * n + j] * (th[6 + j] - mu[j]);
                if (J) J[(size_t)(2 * d + 1) * nd + 6 + j] = wl * W[i * n + j];
            }
            r[2 * d + 1] = wl * acc;
        } else {
            r[2 * d + 1] = lp->w_pose * (v - lp->pose_mu[d]) / lp->pose_sigma[d];
            if (J) J[(size_t)(2 * d + 1) * nd + d] = lp->w_pose / lp->pose_sigma[d];
        }
    }
}

int hs__lp_keypoint_residuals(const hs__lp *lp, int f, const double *th, double *r, double *J_theta,
                              double *J_beta, double *J_L) {
    const int nd = lp->ndof, K = lp->K, nc = 3 * HS_NUM_JOINTS;
    memset(r, 0, sizeof(double) * nc);
    if (J_theta) memset(J_theta, 0, sizeof(double) * (size_t)nc * nd);
    if (J_beta && K > 1) memset(J_beta, 0, sizeof(double) * (size_t)nc * (K - 1));
    if (J_L) memset(J_L, 0, sizeof(double) * (size_t)nc * nc);
    if (!lp->kp || !lp->kp_present || !(lp->w_kp > 0)) return 0;
    const int8_t *present = lp->kp_present + (size_t)f * HS_NUM_JOINTS;
    const double *k = lp->kp + (size_t)f * nc, *L = lp->cache[f].L;
    const double *wt = lp->kp_wt ? lp->kp_wt + (size_t)f * HS_NUM_JOINTS : NULL; /* robust weights */
    hs__fk fk;
    hs__fk_compute(lp->model, L, th, &fk);
    int used = 0;
    double Jt[3 * HS__MAX_DOFS], JL[3 * 3 * HS_NUM_JOINTS];
    const int want_L = J_L || (J_beta && K > 1); /* (beta's Jacobian goes through L's) */
    for (int j = 0; j < HS_NUM_JOINTS; j++) {
        if (!present[j]) continue;
        used++;
        const double w = wt ? lp->w_kp * sqrt(wt[j]) : lp->w_kp;
        for (int c = 0; c < 3; c++) r[3 * j + c] = w * (fk.g[3 * j + c] - k[3 * j + c]);
        if (!J_theta && !want_L) continue;
        hs__fk_joint_jacobians(lp->model, &fk, th, j, Jt, want_L ? JL : NULL);
        if (J_L)
            for (int c = 0; c < 3; c++)
                for (int q = 0; q < nc; q++) J_L[(size_t)(3 * j + c) * nc + q] = w * JL[c * nc + q];
        if (J_theta)
            for (int c = 0; c < 3; c++)
                for (int d = 0; d < nd; d++) J_theta[(size_t)(3 * j + c) * nd + d] = w * Jt[c * nd + d];
        if (J_beta && K > 1) /* dg/dbeta_k = dg/dL . L_k (the lp's layout: joint q's block L_1..L_K) */
            for (int c = 0; c < 3; c++)
                for (int kk = 1; kk < K; kk++) {
                    double acc = 0;
                    for (int q = 0; q < HS_NUM_JOINTS; q++) {
                        const double *Lq = lp->L + (size_t)q * 3 * K + 3 * kk, *row = JL + c * nc + 3 * q;
                        acc += row[0] * Lq[0] + row[1] * Lq[1] + row[2] * Lq[2];
                    }
                    J_beta[(size_t)(3 * j + c) * (K - 1) + (kk - 1)] = w * acc;
                }
    }
    return used;
}

/* Distances |g_j - k_j| of frame f's keypoints at the current unknowns
 * into e (25; 0 for absent ones); returns how many are present. */
static int keypoint_distances(const hs__lp *lp, int f, double *e) {
    const int8_t *present = lp->kp_present + (size_t)f * HS_NUM_JOINTS;
    const double *k = lp->kp + (size_t)f * 3 * HS_NUM_JOINTS;
    hs__fk fk;
    hs__fk_compute(lp->model, lp->cache[f].L, lp->theta + (size_t)f * lp->ndof, &fk);
    int used = 0;
    for (int j = 0; j < HS_NUM_JOINTS; j++) {
        e[j] = 0;
        if (!present[j]) continue;
        double r[3];
        hs__v3_sub(&fk.g[3 * j], &k[3 * j], r);
        e[j] = hs__v3_norm(r);
        used++;
    }
    return used;
}

static double keypoint_rms(const hs__lp *lp, int weighted, int *count) {
    double sum = 0, wsum = 0, e[HS_NUM_JOINTS];
    int n = 0;
    if (lp->w_kp > 0 && lp->kp && lp->kp_present)
        for (int f = 0; f < lp->F; f++) {
            if (!keypoint_distances(lp, f, e)) continue;
            for (int j = 0; j < HS_NUM_JOINTS; j++) {
                if (!lp->kp_present[(size_t)f * HS_NUM_JOINTS + j]) continue;
                const double w = weighted && lp->kp_wt ? lp->kp_wt[(size_t)f * HS_NUM_JOINTS + j] : 1.0;
                sum += w * e[j] * e[j];
                wsum += w;
                n++;
            }
        }
    if (count) *count = n;
    return wsum > 0 ? sqrt(sum / wsum) : 0;
}

double hs__lp_keypoint_rms(const hs__lp *lp, int *count) { return keypoint_rms(lp, 0, count); }
double hs__lp_keypoint_rms_weighted(const hs__lp *lp, int *count) { return keypoint_rms(lp, 1, count); }

hs_status hs__lp_update_keypoint_weights(hs__lp *lp) {
    if (!(lp->kp_robust > 0) || !(lp->w_kp > 0) || !lp->kp || !lp->kp_present) return HS_OK;
    const size_t nk = (size_t)lp->F * HS_NUM_JOINTS;
    if (!lp->kp_wt && !(lp->kp_wt = hs__alloc(nk, sizeof(double), "keypoint weights"))) return HS_ERR_NO_MEMORY;
    double *all = hs__alloc(nk, sizeof(double), "keypoint distances");
    if (!all) return HS_ERR_NO_MEMORY;
    size_t n = 0;
    for (int f = 0; f < lp->F; f++) {
        double *e = lp->kp_wt + (size_t)f * HS_NUM_JOINTS; /* the distances first, in place */
        keypoint_distances(lp, f, e);
        for (int j = 0; j < HS_NUM_JOINTS; j++)
            if (lp->kp_present[(size_t)f * HS_NUM_JOINTS + j]) all[n++] = e[j];
    }
    const double c = hs__kp_robust_threshold(all, n, lp->kp_robust);
    free(all);
    for (size_t q = 0; q < nk; q++) lp->kp_wt[q] = hs__kp_robust_weight(lp->kp_wt[q], c);
    return HS_OK;
}
