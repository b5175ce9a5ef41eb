/*
 * learn_problem.h — the learning (and fitting) energy as plain C data: the
 * unknowns, the data points and their surface correspondences, the
 * regularizer tables, and the per-frame caches the residuals read. The Ceres
 * adapter (solver_ceres.cpp) turns it into a Ceres problem; every piece of
 * maths is here and in learn_energy.c, in C.
 *
 * Energy (docs/learning.md):
 *   E = sum_n rho(|x_n - S(u_n; P(theta_f(n); V(beta_s(n)), L(beta_s(n))))|^2)
 *     + basis smoothness  sum_{k>=2,i} w_smooth^2 |Lap V_k[i] - c_k Lap T[i]|^2  (c: free scales)
 *     + mean shape        sum_i w_lap^2 |Lap V_1[i] - c_1 Lap T[i]|^2 + w_abs^2 |V_1[i] - c_1 T[i]|^2
 *     + bones             sum_{k,m} w_bone^2 |L_k[m] - sum_i c_mi V_k[i] - [k=1] o_m|^2
 *     + beta prior        sum_{s,k>=2} w_beta^2 beta_sk^2 + w_center^2 (sum_s beta_sk)^2
 *     + pose              sum_{f,d} w_limit^2 viol_fd^2 + w_pose^2 ((theta_fd - mu_d) / sigma_d)^2
 *     + skin weights      sum_i w_sum^2 (sum_s W_is - 1)^2 + w_wsmooth^2 sum_edges |W_i - W_j|^2
 *                         + w_wtmpl^2 |W_i - W^T_i|^2,  W >= 0 (bounds)
 * Unknowns: V_k, L_k (k = 1..K), W, beta_s (beta_s1 = 1), theta_f, u_n.
 */
#ifndef HS_LEARN_PROBLEM_H
#define HS_LEARN_PROBLEM_H

#include "model.h"
#include "pose.h"
#include "surface.h"

#ifdef __cplusplus
extern "C" {
#endif

#define HS__MAX_VJ 12 /* joints a vertex's posed position depends on (its influences' paths) */

/* What a frame's residuals read, recomputed at each evaluation point. */
typedef struct hs__frame_cache {
    double *P;  /* 3*nv posed vertices */
    double *M;  /* 9*nv: dP_i/dx_i = sum_s w_is B_{j_is} */
    double *Jt; /* 3*ndof*nv: dP_i/dtheta (row-major 3 x ndof per vertex), when Jacobians are needed */
    double *Sx; /* 12*nv: S_{j_is}(x_i) for the 4 influence slots (3 per slot) */
    double *D;  /* 9*HS__MAX_VJ*nv: dP_i/dL_m for the vertex's joints (vj lists) */
    double L[HS_NUM_JOINTS * 3]; /* L(beta_s) */
} hs__frame_cache;

/* Which unknowns a solve may change. */
enum {
    HS__FREE_THETA = 1,
    HS__FREE_BETA = 2,
    HS__FREE_BASIS = 4,   /* V_k */
    HS__FREE_JOINTS = 8,  /* L_k */
    HS__FREE_WEIGHTS = 16,
    HS__FREE_CORR = 32
};

typedef struct hs__lp {
    const hs_model *model; /* topology, DOF table, template skinning sparsity */
    const hs_surface *surf;
    int K, nv, nf, ndof;
    int S, F;
    const int32_t *frame_subject; /* F */

    /* data: N points, each with a frame and a correspondence */
    size_t N;
    const double *x;      /* 3N */
    const int32_t *frame; /* N */
    int32_t *face;        /* N: the correspondence's face (fixed during one solve) */
    double *ab;           /* 2N: its coordinates (unknowns) */
    const double *point_weight; /* N or NULL: per-point data weights (1 by default) */
    /* Points beyond the model's open boundary (the wrist opening): a point
     * whose closest surface point lies on a boundary edge is not explained
     * by the model (a scan's forearm past the wrist cut). With
     * trim_boundary set, hs__lp_reanchor gives such points weight 0 in
     * trim_weight (owned; point_weight then points to it); their residual,
     * tangential to the surface at the rim, is also what a Gauss-Newton step
     * cannot realize (it would move the correspondence off the surface). */
    int trim_boundary;
    /* Points matched to the surface's far side. A depth camera sees only
     * surface that faces it, so a frame point of a one_view frame whose
     * correspondence lies where the posed surface's outward normal n faces
     * away from the camera at the origin, n . x > trim_back |n| |x|, is a
     * wrong match: noise or a pose error carried it through a thin finger.
     * Its pull would draw the hidden side in, thinning the hand and tilting
     * the finger. hs__lp_reanchor gives such points weight 0 (with
     * trim_boundary's trim_weight) until a later re-anchoring brings them
     * back to the near side. one_view: per frame, NULL: no frame is trimmed
     * (docs/learning.md, "Points on the far side"). */
    const int8_t *one_view;
    double trim_back;
    /* Newton iterations of each re-anchoring's closest-point walk (0: 4) */
    int reanchor_iters;
    /* Re-anchoring: a point whose walked correspondence is farther than this
     * (metres) is looked up again, a new walk from the face of its frame's
     * posed mesh whose centroid is nearest, and moved there if that ends
     * closer (0: never). Walking finds the local closest point, and after a
     * pose step that can be on the wrong side of a finger or on its
     * neighbour, where the robust kernel then lets the point pull nothing
     * (docs/learning.md, "Correspondences looked up again"). */
    double corr_fallback;
    /* per point: the walked distance at which the last look-up found
     * nothing closer (0: none since), so a point that is far by right (noise,
     * a flying pixel) is looked up again only once its walk gets farther
     * (owned; NULL until the first re-anchoring) */
    double *corr_tried;
    double *trim_weight;
    size_t num_trimmed;

    /* unknowns, in solver-friendly layouts */
    double *V;     /* nv * 3K: vertex i's block is V_1[i], V_2[i], ..., V_K[i] */
    double *L;     /* 25 * 3K: joint m's block likewise */
    double *W;     /* nv * 4: skin weights (the model's joint slots) */
    double *beta;  /* S * K: beta[s*K] == 1 (the mean), the rest free */
    double *theta; /* F * ndof */
    double *unknowns; /* owns theta, beta, V, W, L and cscale (one allocation, learn_state.c) */
    double *cscale; /* K: the template-shape scale of each component in the shape regularizers */
    double cscale0; /* where the mean's scale c_1 is held (weakly) */

    /* regularizer tables (learn.c builds them from the template) */
    const double *T;       /* 3*nv template vertices */
    const double *lapT;    /* 3*nv uniform Laplacian of the template */
    const int32_t *nbr_off, *nbr; /* CSR vertex neighbours (nv + 1 offsets) */
    const int32_t *jr_off, *jr_idx; /* CSR joint regressor: joint m ~ sum c V[idx] + o_m */
    const double *jr_w;
    const double *jr_o; /* 75 */
    const double *W_tmpl; /* nv * 4 */
    const double *pose_mu, *pose_sigma; /* ndof: the pose prior (joint DOFs only) */
    /* a learned pose prior (the fitted model's, hs_model.pose_*) replacing
     * the one above when pose_prior_n == ndof - 6: residuals
     * w_pose_learned * W (theta_joint - mean), W lower triangular */
    int pose_prior_n;
    const double *pose_prior_mean, *pose_prior_whiten;
    double w_pose_learned;
    /* the frames' rough keypoints (F * 75, F * 25 flags; NULL: none) and
     * their weight: residuals w_kp (g_j(theta_f, L(beta_s)) - k_fj) for each
     * given joint j; 0 turns the term off */
    const double *kp;
    const int8_t *kp_present;
    double w_kp;
    /* > 0: a tracker's gross errors (a lost finger) are weighed down
     * (ik.h, hs__kp_robust_threshold with this factor), the weights kp_wt
     * (F * 25, owned; NULL: all 1) recomputed at each round of a stage that
     * frees the poses. 0: least squares. */
    double kp_robust;
    double *kp_wt;
    const int32_t *edges; size_t n_edges; /* unique mesh edges (2 per edge), for weight smoothness */

    /* vertex joint lists: the joints a vertex's posed position depends on */
    int32_t *vj_count; /* nv */
    int32_t *vj;       /* nv * HS__MAX_VJ */

    /* weights of the terms */
    double robust_scale; /* metres: Cauchy kernel scale of the data term (0: plain least squares) */
    double w_data, w_smooth, w_lap, w_abs, w_bone, w_beta, w_center, w_limit, w_pose;
    double w_wsum, w_wsmooth, w_wtmpl;

    hs__frame_cache *cache; /* F */
    /* what the caches hold besides P, M and dP/dtheta when Jacobians are
     * asked for: dP/dL (for the L and beta Jacobians) and S_j(x) (for the
     * skin weights). 1 after set-up; the solver narrows them per stage. */
    int need_dL, need_sx;
    /* 1: frames are posed with each vertex's weights divided by their sum,
     * as the model stores them (make_model, learn.c). Set where the weights
     * are free: a soft sum-to-one term alone let learning trade a few per
     * cent of sum for data (a vertex skinned to 0.97 is drawn 3 % towards
     * the origin), which the model's renormalized weights then undid. */
    int normalize_w;
    /* sampling density of the k-d tree that starts the correspondences
     * (hs_closest_create: density^2 samples per face; 0: 4). Walking
     * refines them anyway, so fits (few frames, time-critical) use 1. */
    int init_density;
    /* optional memo of each point's last stencil (NULL: none). Levenberg-
     * Marquardt evaluates an accepted step's point twice (its cost, then its
     * Jacobians): the second stencil comes from here. Owned by the problem
     * (hs__lp_enable_stencil_memo); each point's slot is touched only by its
     * own residual, so parallel evaluation is safe. */
    struct hs__stencil_memo *memo;
    /* the small solver's workspace, kept from one solve of this problem to
     * the next (solver_small.c; NULL until its first solve, freed by
     * hs__lp_free_state) */
    struct hs__small_ws *small_ws;
} hs__lp;

/* Give the problem a stencil memo if it costs at most max_bytes (returns 1
 * if it has one). */
int hs__lp_enable_stencil_memo(hs__lp *lp, size_t max_bytes);
void hs__lp_free_stencil_memo(hs__lp *lp);

/* Allocate / free the per-frame caches of a problem. */
hs_status hs__lp_alloc_caches(hs__lp *lp);
void hs__lp_free_caches(hs__lp *lp);
/* Fill vj_count / vj from the model's skinning (allocates). */
hs_status hs__lp_vertex_joints(hs__lp *lp);
/* Recompute frame caches at the current unknowns (frames [f0, f1)); with
 * jacobians, also dP/dtheta, S_j(x) and dP/dL. Thread-safe across disjoint
 * frame ranges. */
void hs__lp_prepare_frames(hs__lp *lp, int f0, int f1, bool jacobians);

/* The data residual of point n at coordinate (a, b) of its face:
 * r = w (x - S) (3 values). The face's raw stencil (hs__limit_stencil) maps
 * through map[raw entry] to the unique vertices idx[0..count)
 * (hs__lp_unique_stencil). Jacobian outputs (each NULL to skip) are
 * row-major with 3 rows:
 *   J_ab: 3 x 2; J_theta: 3 x ndof; J_beta: 3 x (K-1);
 *   J_V[c]: 3 x 3K for vertex idx[c]; J_L[q]: 3 x 3K for the q-th joint of
 *   `joints`; J_W[c]: 3 x 4 for vertex idx[c].
 * joints / nj: the union of the vertices' joint lists (hs__lp_point_joints). */
void hs__lp_data_residual(const hs__lp *lp, size_t n, const double *ab, const int32_t *map, int count,
                          const int32_t *idx, int nj, const int32_t *joints, double *r, double *J_ab,
                          double *J_theta, double *J_beta, double **J_V, double **J_L, double **J_W);
/* The pose terms of one frame at theta (ndof values): residuals 2d (the
 * soft joint limit of DOF d) and 2d + 1 (its pose prior: the learned one's
 * row d - 6 when lp has one, else the generic per-DOF prior), 0 for the 6
 * global DOFs; J (2 ndof x ndof, row-major, may be NULL) their Jacobian.
 * One definition for both solvers. */
void hs__lp_pose_residuals(const hs__lp *lp, const double *theta, double *r, double *J);
/* The keypoint terms of frame f at theta (ndof values) and the frame's
 * cached L(beta_s): 75 residuals, 3 per joint (0 for a joint the sidecar
 * does not give, or when lp->w_kp is 0); J_theta (75 x ndof), J_beta
 * (75 x (K - 1), the free components) and J_L (75 x 75: with respect to
 * the rest joints L(beta_s) themselves, for learning the joint basis) their
 * Jacobians, each may be NULL. Returns the number of joints with residuals.
 * One definition for both solvers. */
int hs__lp_keypoint_residuals(const hs__lp *lp, int f, const double *theta, double *r, double *J_theta,
                              double *J_beta, double *J_L);
/* Root mean square distance |g_j - k_j| of the present keypoints over all
 * frames at the current unknowns (m; 0 when there are none or w_kp is 0),
 * and how many there are (count, may be NULL). */
double hs__lp_keypoint_rms(const hs__lp *lp, int *count);
/* The same, each keypoint weighed by kp_wt (the spread of those the robust
 * weights trust; = hs__lp_keypoint_rms without them). */
double hs__lp_keypoint_rms_weighted(const hs__lp *lp, int *count);
/* Recomputes kp_wt from the distances at the current unknowns (nothing when
 * kp_robust is 0). Returns HS_ERR_NO_MEMORY if kp_wt cannot be allocated. */
hs_status hs__lp_update_keypoint_weights(hs__lp *lp);

/* Unique vertices of a raw stencil (raw entries sidx): fills map (raw) and
 * idx, returns the unique count. */
int hs__lp_unique_stencil(int raw, const int32_t *sidx, int32_t *map, int32_t *idx);
/* The union of the joint lists of a stencil's vertices, sorted (returns nj). */
int hs__lp_point_joints(const hs__lp *lp, int count, const int32_t *idx, int32_t *joints);

#ifdef __cplusplus
}
#endif
#endif
