/*
 * solver_ceres.cpp — the adapter over Ceres Solver: turns an hs__lp (the
 * learning / fitting energy as C data, learn_problem.h) into a Ceres problem
 * and solves it with Levenberg-Marquardt, correspondences eliminated by a
 * Schur complement. All maths of the data term is in learn_energy.c; the
 * regularizers here are linear terms with constant Jacobians.
 *
 * No Ceres type crosses the C interface (learn_solver.h); every exception
 * is caught; inputs are checked before Ceres could CHECK-abort on them.
 */
#include "learn_solver.h"

#include "skeleton.h"

#include <ceres/ceres.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <memory>
#include <thread>
#include <vector>

/* CG steps per LM iteration of iterative Schur (learning): the implicit Schur
 * products are half of the joint stage's time; 20 learns the standard problem
 * in 263 s instead of 311 s (30) with models as good on held-out subjects
 * (docs/learning.md). */
#ifndef HS__CG_ITERATIONS
#define HS__CG_ITERATIONS 20
#endif

namespace {

/* (a, b) of a correspondence, kept inside its triangle: the walk across
 * edges happens between solves (re-anchoring), since a residual's parameter
 * blocks (the face's control points) are fixed while Ceres runs. */
class TriangleManifold : public ceres::Manifold {
  public:
    int AmbientSize() const override { return 2; }
    int TangentSize() const override { return 2; }
    bool Plus(const double *x, const double *d, double *y) const override {
        double a = x[0] + d[0], b = x[1] + d[1];
        if (a < 0) a = 0;
        if (b < 0) b = 0;
        double s = a + b;
        if (s > 1) { a /= s; b /= s; }
        y[0] = a;
        y[1] = b;
        return true;
    }
    bool PlusJacobian(const double *, double *J) const override {
        J[0] = 1; J[1] = 0; J[2] = 0; J[3] = 1;
        return true;
    }
    bool Minus(const double *y, const double *x, double *d) const override {
        d[0] = y[0] - x[0];
        d[1] = y[1] - x[1];
        return true;
    }
    bool MinusJacobian(const double *, double *J) const override {
        J[0] = 1; J[1] = 0; J[2] = 0; J[3] = 1;
        return true;
    }
};

/* The pose of a frame as several parameter blocks: the global DOFs, then
 * one block per finger chain (the DOFs of the joints below each child of the
 * wrist). A point's residual depends only on the chains its stencil's
 * vertices are skinned to, so it carries those blocks alone: a fingertip
 * sees 6 + 4 pose parameters instead of 32, which makes the Schur
 * complement's per-point outer products several times cheaper. Used for
 * small problems with the model fixed (dense Schur); the iterative Schur of
 * learning keeps one block per frame for its block-Jacobi preconditioner. */
struct ThetaLayout {
    int ng = 1;
    int start[HS_NUM_JOINTS + 1] = {0}, size[HS_NUM_JOINTS + 1] = {0};
    uint32_t joint_mask[HS_NUM_JOINTS] = {0}; /* groups the joint's transform depends on */

    void build(const hs__lp *lp, bool split) {
        const int nd = lp->ndof;
        ng = 1;
        start[0] = 0;
        size[0] = nd;
        for (int j = 0; j < HS_NUM_JOINTS; j++) joint_mask[j] = 1u;
        if (!split) return;
        /* chain of a joint: the wrist's child it descends from (-1: wrist) */
        int chain[HS_NUM_JOINTS];
        for (int j = 0; j < HS_NUM_JOINTS; j++) {
            int c = j;
            while (c >= 0 && hs__joint_parent[c] != 0 && hs__joint_parent[c] >= 0) c = hs__joint_parent[c];
            chain[j] = (j == 0 || c < 0) ? -1 : c;
        }
        int group_of_dof[HS__MAX_DOFS], chain_group[HS_NUM_JOINTS];
        for (int j = 0; j < HS_NUM_JOINTS; j++) chain_group[j] = -1;
        int g = 0, n = 0;
        start[0] = 0;
        for (int d = 0; d < nd; d++) {
            int jd = lp->model->dofs[d].joint;
            int c = jd < 0 ? -1 : chain[jd];
            int want = c < 0 ? 0 : chain_group[c];
            if (c >= 0 && want < 0) { /* a new chain starts here */
                size[g] = d - start[g];
                g++;
                start[g] = d;
                chain_group[c] = want = g;
            }
            if (want != g) { ng = 1; size[0] = nd; return; } /* not contiguous: keep one block */
            group_of_dof[d] = g;
            n++;
        }
        size[g] = nd - start[g];
        ng = g + 1;
        if (ng > 32) { ng = 1; size[0] = nd; return; }
        for (int j = 0; j < HS_NUM_JOINTS; j++) {
            uint32_t m = 1u;
            for (int d = 0; d < nd; d++) {
                int jd = lp->model->dofs[d].joint;
                if (jd < 0) continue;
                for (int a = j; a >= 0; a = hs__joint_parent[a])
                    if (a == jd) { m |= 1u << group_of_dof[d]; break; }
            }
            joint_mask[j] = m;
        }
        (void)n;
    }
    uint32_t mask_of(const std::vector<int32_t> &joints) const {
        uint32_t m = 1u;
        for (int32_t j : joints) m |= joint_mask[j];
        return ng == 1 ? 1u : m;
    }
};

/* One data point: r = w (x - S(u; P)). Parameter blocks, in order:
 * ab (2), the theta blocks of its chains (ThetaLayout), beta (K-1, if
 * K > 1), then, unless the model is
 * fixed (fitting), V blocks of the stencil's vertices (3K each), L blocks of
 * their joints (3K each), W blocks of the stencil's vertices (4 each). With
 * the model fixed those blocks are left out altogether rather than set
 * constant: a fit's residuals then carry 3 blocks instead of ~40. */
class DataCost : public ceres::CostFunction {
  public:
    DataCost(const hs__lp *lp, size_t n, int raw, const int32_t *sidx, bool model_blocks, const ThetaLayout &tl)
        : lp_(lp), n_(n), model_blocks_(model_blocks), tl_(tl) {
        map_.resize((size_t)raw);
        idx_.resize((size_t)raw);
        count_ = hs__lp_unique_stencil(raw, sidx, map_.data(), idx_.data());
        idx_.resize((size_t)count_);
        const int count = count_;
        const int32_t *idx = idx_.data();
        joints_.resize(HS_NUM_JOINTS);
        nj_ = hs__lp_point_joints(lp, count, idx, joints_.data());
        joints_.resize((size_t)nj_);
        set_num_residuals(3);
        auto *sizes = mutable_parameter_block_sizes();
        sizes->push_back(2);
        const uint32_t mask = tl.mask_of(joints_);
        for (int g = 0; g < tl.ng; g++)
            if (mask & (1u << g)) {
                groups_.push_back(g);
                sizes->push_back(tl.size[g]);
            }
        if (lp->K > 1) sizes->push_back(lp->K - 1);
        if (!model_blocks) return;
        for (int c = 0; c < count; c++) sizes->push_back(3 * lp->K);
        for (int q = 0; q < nj_; q++) sizes->push_back(3 * lp->K);
        for (int c = 0; c < count; c++) sizes->push_back(4);
    }
    const std::vector<int32_t> &joints() const { return joints_; }
    const std::vector<int32_t> &vertices() const { return idx_; }
    const std::vector<int> &groups() const { return groups_; }

    bool Evaluate(double const *const *params, double *r, double **J) const override {
        const int K = lp_->K, nd = lp_->ndof, ngr = (int)groups_.size();
        int off = 1 + ngr + (K > 1 ? 1 : 0);
        bool anyT = false;
        for (int q = 0; J && q < ngr; q++) anyT |= J[1 + q] != nullptr;
        double Jfull[3 * HS__MAX_DOFS];
        double *Jab = J ? J[0] : nullptr, *Jth = anyT ? Jfull : nullptr, *Jb = (J && K > 1) ? J[1 + ngr] : nullptr;
        double *JV[HS__LIMIT_MAX_CV], *JL[HS_NUM_JOINTS], *JW[HS__LIMIT_MAX_CV];
        bool anyV = false, anyL = false, anyW = false;
        for (int c = 0; model_blocks_ && c < count_; c++) { JV[c] = J ? J[off + c] : nullptr; anyV |= JV[c] != nullptr; }
        for (int q = 0; model_blocks_ && q < nj_; q++) { JL[q] = J ? J[off + count_ + q] : nullptr; anyL |= JL[q] != nullptr; }
        for (int c = 0; model_blocks_ && c < count_; c++) {
            JW[c] = J ? J[off + count_ + nj_ + c] : nullptr;
            anyW |= JW[c] != nullptr;
        }
        hs__lp_data_residual(lp_, n_, params[0], map_.data(), count_, idx_.data(), nj_, joints_.data(), r, Jab, Jth, Jb,
                             anyV ? JV : nullptr, anyL ? JL : nullptr, anyW ? JW : nullptr);
        if (anyT) /* the columns of this point's chains, block by block */
            for (int q = 0; q < ngr; q++) {
                double *Jq = J[1 + q];
                if (!Jq) continue;
                const int g0 = tl_.start[groups_[(size_t)q]], gs = tl_.size[groups_[(size_t)q]];
                for (int e = 0; e < 3; e++) std::memcpy(Jq + e * gs, Jfull + e * nd + g0, sizeof(double) * (size_t)gs);
            }
        return std::isfinite(r[0]) && std::isfinite(r[1]) && std::isfinite(r[2]);
    }

  private:
    const hs__lp *lp_;
    size_t n_;
    bool model_blocks_;
    const ThetaLayout &tl_;
    int count_, nj_;
    std::vector<int32_t> map_, idx_, joints_;
    std::vector<int> groups_;
};

/* A residual that is linear in its blocks: r = A x + c, with constant A given
 * per block (row-major, num_residuals x block size). */
class LinearCost : public ceres::CostFunction {
  public:
    LinearCost(int nres, std::vector<int> sizes, std::vector<std::vector<double>> A, std::vector<double> c)
        : A_(std::move(A)), c_(std::move(c)) {
        set_num_residuals(nres);
        *mutable_parameter_block_sizes() = std::move(sizes);
    }
    bool Evaluate(double const *const *params, double *r, double **J) const override {
        const int nres = num_residuals();
        const auto &sizes = parameter_block_sizes();
        for (int i = 0; i < nres; i++) r[i] = c_[(size_t)i];
        for (size_t b = 0; b < sizes.size(); b++) {
            const int sz = sizes[b];
            const double *A = A_[b].data(), *x = params[b];
            for (int i = 0; i < nres; i++) {
                double acc = 0;
                for (int j = 0; j < sz; j++) acc += A[i * sz + j] * x[j];
                r[i] += acc;
            }
            if (J && J[b]) std::memcpy(J[b], A, sizeof(double) * (size_t)nres * (size_t)sz);
        }
        return true;
    }

  private:
    std::vector<std::vector<double>> A_;
    std::vector<double> c_;
};

/* Joint limits (a soft penalty outside [lower, upper]) and the pose prior on
 * the joint DOFs of one frame: 2 residuals per joint DOF. */
class PoseCost : public ceres::CostFunction {
  public:
    PoseCost(const hs__lp *lp, const ThetaLayout &tl) : lp_(lp), tl_(tl) {
        set_num_residuals(2 * lp->ndof);
        for (int g = 0; g < tl.ng; g++) mutable_parameter_block_sizes()->push_back(tl.size[g]);
    }
    bool Evaluate(double const *const *params, double *r, double **J) const override {
        const int nd = lp_->ndof;
        double th[HS__MAX_DOFS];
        for (int g = 0; g < tl_.ng; g++) std::memcpy(th + tl_.start[g], params[g], sizeof(double) * (size_t)tl_.size[g]);
        /* the full 2nd x nd Jacobian (learn_energy.c), split into the blocks */
        std::vector<double> Jf(J ? 2 * (size_t)nd * (size_t)nd : 0);
        hs__lp_pose_residuals(lp_, th, r, J ? Jf.data() : nullptr);
        if (J)
            for (int g = 0; g < tl_.ng; g++) {
                if (!J[g]) continue;
                const int g0 = tl_.start[g], gs = tl_.size[g];
                for (int row = 0; row < 2 * nd; row++)
                    std::memcpy(J[g] + (size_t)row * gs, Jf.data() + (size_t)row * nd + g0, sizeof(double) * (size_t)gs);
            }
        return true;
    }

  private:
    const hs__lp *lp_;
    const ThetaLayout &tl_;
};

/* The sidecar's rough keypoints of one frame (learn_energy.c): 75
 * residuals over the frame's theta blocks and, for K > 1, its subject's
 * beta; L(beta) comes from the frame cache (the evaluation callback's). */
class KeypointCost : public ceres::CostFunction {
  public:
    /* blocks: the frame's pose groups, its subject's beta (K > 1), and with
     * joints the 25 joint blocks L_1..L_K of the joint basis */
    KeypointCost(const hs__lp *lp, const ThetaLayout &tl, int f, bool joints)
        : lp_(lp), tl_(tl), f_(f), joints_(joints) {
        set_num_residuals(3 * HS_NUM_JOINTS);
        for (int g = 0; g < tl.ng; g++) mutable_parameter_block_sizes()->push_back(tl.size[g]);
        if (lp->K > 1) mutable_parameter_block_sizes()->push_back(lp->K - 1);
        if (joints)
            for (int m = 0; m < HS_NUM_JOINTS; m++) mutable_parameter_block_sizes()->push_back(3 * lp->K);
    }
    bool Evaluate(double const *const *params, double *r, double **J) const override {
        const int nd = lp_->ndof, K = lp_->K, nr = 3 * HS_NUM_JOINTS;
        double th[HS__MAX_DOFS];
        for (int g = 0; g < tl_.ng; g++) std::memcpy(th + tl_.start[g], params[g], sizeof(double) * (size_t)tl_.size[g]);
        const bool want_beta = J && K > 1 && J[tl_.ng];
        const int l0 = tl_.ng + (K > 1 ? 1 : 0); /* the first joint block */
        bool want_L = false;
        for (int m = 0; J && joints_ && m < HS_NUM_JOINTS; m++) want_L = want_L || J[l0 + m];
        std::vector<double> Jt(J ? (size_t)nr * nd : 0), Jb(want_beta ? (size_t)nr * (K - 1) : 0),
            JL(want_L ? (size_t)nr * nr : 0);
        hs__lp_keypoint_residuals(lp_, f_, th, r, J ? Jt.data() : nullptr, want_beta ? Jb.data() : nullptr,
                                  want_L ? JL.data() : nullptr);
        if (!J) return true;
        for (int g = 0; g < tl_.ng; g++) {
            if (!J[g]) continue;
            const int g0 = tl_.start[g], gs = tl_.size[g];
            for (int row = 0; row < nr; row++)
                std::memcpy(J[g] + (size_t)row * gs, Jt.data() + (size_t)row * nd + g0, sizeof(double) * (size_t)gs);
        }
        if (want_beta) std::memcpy(J[tl_.ng], Jb.data(), sizeof(double) * Jb.size());
        if (want_L) { /* L(beta_s)[m] = sum_k beta_sk L_k[m]: joint m's block is (L_1[m], .., L_K[m]) */
            const double *beta = lp_->beta + (size_t)lp_->frame_subject[f_] * K;
            for (int m = 0; m < HS_NUM_JOINTS; m++) {
                double *Jm = J[l0 + m];
                if (!Jm) continue;
                for (int row = 0; row < nr; row++)
                    for (int k = 0; k < K; k++)
                        for (int c = 0; c < 3; c++)
                            Jm[(size_t)row * 3 * K + 3 * k + c] = JL[(size_t)row * nr + 3 * m + c] * beta[k];
            }
        }
        return true;
    }

  private:
    const hs__lp *lp_;
    const ThetaLayout &tl_;
    int f_;
    bool joints_;
};

class Callback : public ceres::EvaluationCallback {
  public:
    Callback(hs__lp *lp, int threads) : lp_(lp), threads_(threads) {}
    void PrepareForEvaluation(bool jacobians, bool new_point) override {
        if (!new_point && (!jacobians || have_jacobians_)) return;
        const int F = lp_->F, T = std::max(1, std::min(threads_, F));
        if (T == 1) hs__lp_prepare_frames(lp_, 0, F, jacobians);
        else {
            std::vector<std::thread> pool;
            for (int t = 0; t < T; t++)
                pool.emplace_back([=] { hs__lp_prepare_frames(lp_, F * t / T, F * (t + 1) / T, jacobians); });
            for (auto &th : pool) th.join();
        }
        have_jacobians_ = jacobians;
    }

  private:
    hs__lp *lp_;
    int threads_;
    bool have_jacobians_ = false;
};

class Progress : public ceres::IterationCallback {
  public:
    Progress(const hs__solve_config *cfg) : cfg_(cfg), t0_(std::chrono::steady_clock::now()) {}
    ceres::CallbackReturnType operator()(const ceres::IterationSummary &s) override {
        last_cost = s.cost;
        iterations = s.iteration;
        if (!cfg_->progress) return ceres::SOLVER_CONTINUE;
        double el = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
        if (cfg_->progress(cfg_->user, s.iteration, s.cost, el)) {
            cancelled = true;
            return ceres::SOLVER_ABORT;
        }
        return ceres::SOLVER_CONTINUE;
    }
    bool cancelled = false;
    double last_cost = 0;
    int iterations = 0;

  private:
    const hs__solve_config *cfg_;
    std::chrono::steady_clock::time_point t0_;
};

hs_status solve(hs__lp *lp, const hs__solve_config *cfg, hs__solve_report *rep) {
    const int K = lp->K, nv = lp->nv, nd = lp->ndof;
    const unsigned fr = cfg->free;
    Callback cb(lp, cfg->threads);
    ceres::Problem::Options po;
    po.evaluation_callback = &cb;
    po.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
    po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(po);
    TriangleManifold tri;
    std::unique_ptr<ceres::LossFunction> loss;
    if (lp->robust_scale > 0) loss.reset(new ceres::CauchyLoss(lp->robust_scale * lp->w_data));

    const bool model_fixed = (fr & (HS__FREE_BASIS | HS__FREE_JOINTS | HS__FREE_WEIGHTS)) == 0;
    /* big problems go to iterative Schur (below), whose block-Jacobi
     * preconditioner wants each frame's pose as one block */
    const bool big = !model_fixed || lp->F > 4;
    ThetaLayout tl;
    tl.build(lp, model_fixed && !big);
    auto Vblk = [&](int i) { return lp->V + (size_t)i * 3 * K; };
    auto Lblk = [&](int m) { return lp->L + (size_t)m * 3 * K; };
    auto Wblk = [&](int i) { return lp->W + (size_t)i * 4; };
    auto Bblk = [&](int s) { return lp->beta + (size_t)s * K + 1; };
    auto Tblk = [&](int f, int g) { return lp->theta + (size_t)f * nd + tl.start[g]; };

    lp->need_dL = (fr & (HS__FREE_BETA | HS__FREE_JOINTS)) != 0;
    lp->need_sx = (fr & HS__FREE_WEIGHTS) != 0;
    /* ---- data term ---- */
    const bool model_free = (fr & (HS__FREE_BASIS | HS__FREE_JOINTS | HS__FREE_WEIGHTS)) != 0;
    std::vector<double *> blocks;
    for (size_t n = 0; n < lp->N; n++) {
        int f = lp->frame[n], s = lp->frame_subject[f];
        /* the face's control points, in the order of its stencils (no evaluation needed) */
        int raw = 0;
        const int32_t *cv = hs__limit_face_points(lp->surf->lim, lp->face[n], &raw);
        auto *cost = new DataCost(lp, n, raw, cv, model_free, tl);
        blocks.clear();
        blocks.push_back(&lp->ab[2 * n]);
        for (int g : cost->groups()) blocks.push_back(Tblk(f, g));
        if (K > 1) blocks.push_back(Bblk(s));
        if (model_free) {
            for (int32_t v : cost->vertices()) blocks.push_back(Vblk(v));
            for (int32_t m : cost->joints()) blocks.push_back(Lblk(m));
            for (int32_t v : cost->vertices()) blocks.push_back(Wblk(v));
        }
        problem.AddResidualBlock(cost, loss.get(), blocks);
        problem.SetManifold(&lp->ab[2 * n], &tri);
        if (!(fr & HS__FREE_CORR)) problem.SetParameterBlockConstant(&lp->ab[2 * n]);
    }

    /* ---- regularizers, only on what is free ---- */
    if (fr & HS__FREE_BASIS) {
        /* Per vertex i and component k: w (Lap V_k[i] - c_k Lap T[i]), and for
         * the mean w_abs (V_1[i] - c_1 T[i]). The scales c (one per
         * component, a shared block) let a component be the template's own
         * shape at another size for free: Laplacian coordinates are not
         * scale invariant, and hand size is the largest variation of all. */
        const int R = 3 * K + 3;
        for (int i = 0; i < nv; i++) {
            int deg = lp->nbr_off[i + 1] - lp->nbr_off[i];
            std::vector<int> sizes(1 + (size_t)deg, 3 * K);
            sizes.push_back(K);
            std::vector<std::vector<double>> A(2 + (size_t)deg, std::vector<double>((size_t)R * 3 * K, 0.0));
            A.back().assign((size_t)R * K, 0.0);
            std::vector<double> c((size_t)R, 0.0);
            std::vector<double *> bl{Vblk(i)};
            for (int t = 0; t < deg; t++) bl.push_back(Vblk(lp->nbr[lp->nbr_off[i] + t]));
            bl.push_back(lp->cscale);
            std::vector<double> &Ac = A.back();
            for (int k = 0; k < K; k++) {
                double wk = k == 0 ? lp->w_lap : lp->w_smooth;
                for (int e = 0; e < 3; e++) {
                    int row = 3 * k + e;
                    A[0][(size_t)row * 3 * K + 3 * k + e] = wk;
                    for (int t = 0; t < deg; t++) A[1 + (size_t)t][(size_t)row * 3 * K + 3 * k + e] = -wk / deg;
                    Ac[(size_t)row * K + k] = -wk * lp->lapT[3 * i + e];
                }
            }
            for (int e = 0; e < 3; e++) { /* the mean stays near the (scaled) template: the gauge */
                A[0][(size_t)(3 * K + e) * 3 * K + e] = lp->w_abs;
                Ac[(size_t)(3 * K + e) * K + 0] = -lp->w_abs * lp->T[3 * i + e];
            }
            problem.AddResidualBlock(new LinearCost(R, sizes, A, c), nullptr, bl);
        }
        /* the mean's scale stays near where the stage started it (1, or a
         * subject's fitted size): with the modes it would otherwise trade
         * size back and forth */
        std::vector<std::vector<double>> A1(1, std::vector<double>((size_t)K, 0.0));
        A1[0][0] = lp->w_abs;
        problem.AddResidualBlock(new LinearCost(1, {K}, A1, std::vector<double>{-lp->w_abs * lp->cscale0}), nullptr,
                                 lp->cscale);
    }
    if (fr & (HS__FREE_BASIS | HS__FREE_JOINTS)) {
        for (int m = 0; m < HS_NUM_JOINTS; m++) {
            int n0 = lp->jr_off[m], n1 = lp->jr_off[m + 1];
            std::vector<int> sizes(1 + (size_t)(n1 - n0), 3 * K);
            std::vector<std::vector<double>> A(sizes.size(), std::vector<double>((size_t)9 * K * K, 0.0));
            std::vector<double> c((size_t)3 * K, 0.0);
            std::vector<double *> bl{Lblk(m)};
            for (int t = n0; t < n1; t++) bl.push_back(Vblk(lp->jr_idx[t]));
            for (int k = 0; k < K; k++)
                for (int e = 0; e < 3; e++) {
                    int row = 3 * k + e;
                    A[0][(size_t)row * 3 * K + 3 * k + e] = lp->w_bone;
                    for (int t = n0; t < n1; t++)
                        A[1 + (size_t)(t - n0)][(size_t)row * 3 * K + 3 * k + e] = -lp->w_bone * lp->jr_w[t];
                    if (k == 0) c[(size_t)row] = -lp->w_bone * lp->jr_o[3 * m + e];
                }
            problem.AddResidualBlock(new LinearCost(3 * K, sizes, A, c), nullptr, bl);
        }
    }
    if ((fr & HS__FREE_BETA) && K > 1) {
        for (int s = 0; s < lp->S; s++) {
            std::vector<std::vector<double>> A(1, std::vector<double>((size_t)(K - 1) * (K - 1), 0.0));
            for (int k = 0; k < K - 1; k++) A[0][(size_t)k * (K - 1) + k] = lp->w_beta;
            problem.AddResidualBlock(new LinearCost(K - 1, {K - 1}, A, std::vector<double>((size_t)K - 1, 0.0)),
                                     nullptr, Bblk(s));
        }
        if (lp->S > 1 && lp->w_center > 0) {
            std::vector<int> sizes((size_t)lp->S, K - 1);
            std::vector<std::vector<double>> A((size_t)lp->S, std::vector<double>((size_t)(K - 1) * (K - 1), 0.0));
            std::vector<double *> bl;
            for (int s = 0; s < lp->S; s++) {
                bl.push_back(Bblk(s));
                for (int k = 0; k < K - 1; k++) A[(size_t)s][(size_t)k * (K - 1) + k] = lp->w_center;
            }
            problem.AddResidualBlock(new LinearCost(K - 1, sizes, A, std::vector<double>((size_t)K - 1, 0.0)),
                                     nullptr, bl);
        }
    }
    if (fr & HS__FREE_THETA)
        for (int f = 0; f < lp->F; f++) {
            std::vector<double *> bl;
            for (int g = 0; g < tl.ng; g++) bl.push_back(Tblk(f, g));
            problem.AddResidualBlock(new PoseCost(lp, tl), nullptr, bl);
        }
    if ((fr & (HS__FREE_THETA | HS__FREE_BETA | HS__FREE_JOINTS)) && lp->w_kp > 0 && lp->kp) {
        /* the keypoints depend on the pose, beta and the joint basis (not on
         * the mesh): with free joints they are evidence of where the
         * joints are */
        const bool joints = (fr & HS__FREE_JOINTS) != 0;
        for (int f = 0; f < lp->F; f++) {
            bool any = false;
            for (int j = 0; j < HS_NUM_JOINTS; j++) any = any || lp->kp_present[(size_t)f * HS_NUM_JOINTS + j];
            if (!any) continue;
            std::vector<double *> bl;
            for (int g = 0; g < tl.ng; g++) bl.push_back(Tblk(f, g));
            if (K > 1) bl.push_back(Bblk(lp->frame_subject[f]));
            if (joints)
                for (int m = 0; m < HS_NUM_JOINTS; m++) bl.push_back(Lblk(m));
            problem.AddResidualBlock(new KeypointCost(lp, tl, f, joints), nullptr, bl);
        }
    }
    if (fr & HS__FREE_WEIGHTS) {
        for (int i = 0; i < nv; i++) {
            std::vector<std::vector<double>> A(1, std::vector<double>(20, 0.0));
            std::vector<double> c(5, 0.0);
            for (int s = 0; s < 4; s++) {
                A[0][(size_t)s] = lp->w_wsum;
                A[0][(size_t)(1 + s) * 4 + s] = lp->w_wtmpl;
                c[1 + (size_t)s] = -lp->w_wtmpl * lp->W_tmpl[4 * i + s];
            }
            c[0] = -lp->w_wsum;
            problem.AddResidualBlock(new LinearCost(5, {4}, A, c), nullptr, Wblk(i));
        }
        const int32_t *sj = lp->model->skin_j;
        for (size_t e = 0; e < lp->n_edges; e++) {
            int a = lp->edges[2 * e], b = lp->edges[2 * e + 1];
            /* rows: each joint that a or b is skinned to (with weight possible) */
            std::vector<int> js;
            for (int s = 0; s < 4; s++) { js.push_back(sj[4 * a + s]); js.push_back(sj[4 * b + s]); }
            std::sort(js.begin(), js.end());
            js.erase(std::unique(js.begin(), js.end()), js.end());
            int R = (int)js.size();
            std::vector<std::vector<double>> A(2, std::vector<double>((size_t)R * 4, 0.0));
            for (int r = 0; r < R; r++)
                for (int s = 0; s < 4; s++) {
                    if (sj[4 * a + s] == js[(size_t)r]) A[0][(size_t)r * 4 + s] = lp->w_wsmooth;
                    if (sj[4 * b + s] == js[(size_t)r]) A[1][(size_t)r * 4 + s] = -lp->w_wsmooth;
                }
            problem.AddResidualBlock(new LinearCost(R, {4, 4}, A, std::vector<double>((size_t)R, 0.0)), nullptr,
                                     std::vector<double *>{Wblk(a), Wblk(b)});
        }
    }

    /* ---- what is constant ---- */
    for (int f = 0; f < lp->F; f++)
        for (int g = 0; g < tl.ng; g++)
            if (!(fr & HS__FREE_THETA) && problem.HasParameterBlock(Tblk(f, g)))
                problem.SetParameterBlockConstant(Tblk(f, g));
    if (K > 1)
        for (int s = 0; s < lp->S; s++)
            if (problem.HasParameterBlock(Bblk(s)) && !(fr & HS__FREE_BETA)) problem.SetParameterBlockConstant(Bblk(s));
    for (int i = 0; i < nv; i++) {
        if (problem.HasParameterBlock(Vblk(i)) && !(fr & HS__FREE_BASIS)) problem.SetParameterBlockConstant(Vblk(i));
        if (problem.HasParameterBlock(Wblk(i))) {
            if (!(fr & HS__FREE_WEIGHTS)) problem.SetParameterBlockConstant(Wblk(i));
            else
                for (int s = 0; s < 4; s++) {
                    problem.SetParameterLowerBound(Wblk(i), s, 0.0);
                    problem.SetParameterUpperBound(Wblk(i), s, 1.0);
                }
        }
    }
    for (int m = 0; m < HS_NUM_JOINTS; m++)
        if (problem.HasParameterBlock(Lblk(m)) && !(fr & HS__FREE_JOINTS)) problem.SetParameterBlockConstant(Lblk(m));

    /* ---- solve ---- */
    ceres::Solver::Options so;
    so.minimizer_type = ceres::TRUST_REGION;
    so.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
    so.max_num_iterations = cfg->max_iterations;
    /* Ceres itself on one thread; the threads are the evaluation
     * callback's (posing every frame's mesh) and the re-anchoring's. Why:
     * Ceres' threads sum the gradient and the Schur complement in the order
     * they happen to run, so learning gave a different model on every run;
     * on one thread it is reproducible at any `threads`, and on the
     * standard problem faster too (2 Ceres threads: 168-171 s, 1: 137-154
     * s, bench_learn on 2 cores; its eliminator's locking costs more than
     * the second thread brings). */
    so.num_threads = 1;
    so.minimizer_progress_to_stdout = false;
    so.logging_type = ceres::SILENT;
    so.function_tolerance = cfg->function_tolerance > 0 ? cfg->function_tolerance : 1e-7;
    so.parameter_tolerance = 1e-10;
    so.gradient_tolerance = 1e-12;
    if (fr & HS__FREE_CORR) {
        auto *ord = new ceres::ParameterBlockOrdering;
        for (size_t n = 0; n < lp->N; n++) ord->AddElementToGroup(&lp->ab[2 * n], 0);
        for (int f = 0; f < lp->F; f++)
            for (int g = 0; g < tl.ng; g++)
                if (problem.HasParameterBlock(Tblk(f, g))) ord->AddElementToGroup(Tblk(f, g), 1);
        if (K > 1)
            for (int s = 0; s < lp->S; s++)
                if (problem.HasParameterBlock(Bblk(s))) ord->AddElementToGroup(Bblk(s), 1);
        for (int i = 0; i < nv; i++) {
            if (problem.HasParameterBlock(Vblk(i))) ord->AddElementToGroup(Vblk(i), 1);
            if (problem.HasParameterBlock(Wblk(i))) ord->AddElementToGroup(Wblk(i), 1);
        }
        for (int m = 0; m < HS_NUM_JOINTS; m++)
            if (problem.HasParameterBlock(Lblk(m))) ord->AddElementToGroup(Lblk(m), 1);
        if (problem.HasParameterBlock(lp->cscale)) ord->AddElementToGroup(lp->cscale, 1);
        so.linear_solver_ordering.reset(ord);
        so.linear_solver_type = big ? ceres::ITERATIVE_SCHUR : ceres::DENSE_SCHUR;
        so.preconditioner_type = ceres::SCHUR_JACOBI;
        /* An inexact step (bounded conjugate gradients on the implicit
         * reduced system) is enough for Levenberg-Marquardt to progress, and
         * bounds the cost of an iteration. */
        so.max_linear_solver_iterations = HS__CG_ITERATIONS;
    } else {
        so.linear_solver_type = big ? ceres::SPARSE_NORMAL_CHOLESKY : ceres::DENSE_QR;
    }
    so.initial_trust_region_radius = cfg->initial_radius > 0 ? cfg->initial_radius : 1e4;
    Progress prog(cfg);
    so.callbacks.push_back(&prog);
    so.update_state_every_iteration = false;
    std::string why;
    if (!so.IsValid(&why)) return hs__error(HS_ERR_INTERNAL, "solver options: %s", why.c_str());
    ceres::Solver::Summary sum;
    ceres::Solve(so, &problem, &sum);
    if (rep) {
        rep->initial_cost = sum.initial_cost;
        rep->final_cost = sum.final_cost;
        rep->iterations = (int)sum.iterations.size();
        rep->final_radius = sum.iterations.empty() ? so.initial_trust_region_radius
                                                   : sum.iterations.back().trust_region_radius;
        rep->seconds = sum.total_time_in_seconds;
        std::snprintf(rep->message, sizeof rep->message, "%s", sum.message.c_str());
    }
    if (prog.cancelled) return hs__error(HS_ERR_CANCELLED, "solve cancelled by the progress callback");
    if (sum.termination_type == ceres::FAILURE)
        return hs__error(HS_ERR_NUMERIC, "solver failed: %s", sum.message.c_str());
    /* the user blocks hold the final point (Ceres copies it back); the
     * caches must match it for whoever reads them next */
    hs__lp_prepare_frames(lp, 0, lp->F, false);
    return HS_OK;
}

} // namespace

extern "C" hs_status hs__solve(hs__lp *lp, const hs__solve_config *cfg, hs__solve_report *rep) {
    if (!lp || !cfg || !lp->cache) return hs__error(HS_ERR_INTERNAL, "hs__solve: incomplete problem");
    if (lp->ndof > HS__MAX_DOFS || lp->K < 1 || lp->N == 0)
        return hs__error(HS_ERR_INVALID_ARGUMENT, "hs__solve: nothing to solve (N = %zu, K = %d)", lp->N, lp->K);
    try {
        return solve(lp, cfg, rep);
    } catch (const std::bad_alloc &) {
        return hs__error(HS_ERR_NO_MEMORY, "the solver ran out of memory (%zu points, K = %d)", lp->N, lp->K);
    } catch (const std::exception &e) {
        return hs__error(HS_ERR_INTERNAL, "solver: %s", e.what());
    } catch (...) {
        return hs__error(HS_ERR_INTERNAL, "solver: unknown exception");
    }
}
