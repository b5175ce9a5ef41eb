/*
 * pose.h — shape evaluation, forward kinematics and linear blend skinning,
 * with their analytic derivatives.
 *
 * Notation (docs/architecture.md §Pose): joint i has rest location L_i and a
 * posed rotation B_i (rest world frame -> posed world frame) and position
 * g_i. A neutral vertex x skinned to joint i goes to S_i(x) = B_i (x - L_i) + g_i
 * and the posed vertex is p = sum_s w_s S_{i_s}(x). FK: B_wrist = R(omega),
 * g_wrist = t; for a child c of p: g_c = g_p + B_p (L_c - L_p), and
 * B_c = B_p R(a_1, th_1) R(a_2, th_2) ... over c's DOFs, a_d = the DOF's axis
 * in the rest frame. Every derivative follows from this:
 *   dS_i/dth_d = u_d x (S_i - g_j)     (i in the subtree of d's joint j,
 *                                        u_d = the posed axis)
 *   dp/dt = I,  dp/domega = -[p - t]x J_l(omega)
 *   dp/dx = sum_s w_s B_{i_s}
 *   dS_i/dL_m = B_parent(m) - B_m       (m on the path wrist..i; B_parent(wrist) = 0)
 *   dp/dw_s = S_{i_s}(x)
 */
#ifndef HS_POSE_H
#define HS_POSE_H

#include "model.h"

#ifdef __cplusplus
extern "C" {
#endif

#define HS__MAX_DOFS 64

typedef struct hs__fk {
    double B[HS_NUM_JOINTS * 9];   /* posed rotations, row-major */
    double g[HS_NUM_JOINTS * 3];   /* posed joint positions */
    double axis[HS__MAX_DOFS * 3]; /* posed world axis of each joint DOF */
    double Jl[9];                  /* left Jacobian of the global rotation vector */
} hs__fk;

/* V = sum_k beta_k V_k (3*nv), L = sum_k beta_k L_k (75); either may be NULL. */
void hs__shape_eval(const hs_model *m, const double *beta, double *V, double *L);
/* Forward kinematics for rest joint locations L and pose theta. */
void hs__fk_compute(const hs_model *m, const double *L, const double *theta, hs__fk *fk);
/* The same from a DOF table and rest frames alone (no mesh): what a scan
 * with only an init pose uses to place the hand for segmentation. */
void hs__fk_compute_skeleton(const hs__dof *dofs, int ndof, const double *frames, const double *L,
                             const double *theta, hs__fk *fk);

/* Skin all vertices of V (3*nv) into P (3*nv). */
void hs__lbs(const hs_model *m, const hs__fk *fk, const double *V, const double *L, double *P);
/* Skin one vertex v whose neutral position is x. */
void hs__lbs_vertex(const hs_model *m, const hs__fk *fk, const double *L, int v, const double *x,
                    double *p);

/* Jacobians of one posed vertex (3 rows, row-major):
 * theta: 3 x ndof; neutral position x: 3x3; joint locations: 3 x 75;
 * skinning weights (the vertex's HS_MAX_INFLUENCES slots): 3 x 4;
 * beta: 3 x K (given V_k and L_k through the model's basis). */
void hs__lbs_jac_theta(const hs_model *m, const hs__fk *fk, const double *L, const double *theta,
                       int v, const double *x, double *J);
void hs__lbs_jac_vertex(const hs_model *m, const hs__fk *fk, int v, double *J);
void hs__lbs_jac_joints(const hs_model *m, const hs__fk *fk, int v, double *J);
void hs__lbs_jac_weights(const hs_model *m, const hs__fk *fk, const double *L, int v,
                         const double *x, double *J);
void hs__lbs_jac_beta(const hs_model *m, const hs__fk *fk, int v, double *J);

/* Jacobians of the posed position g_j of joint j (3 rows, row-major):
 * theta: 3 x ndof; the rest joint locations L: 3 x 75 (NULL to skip):
 * dg_j/dL_q = [q != wrist] B_parent(q) - [q != j] B_q for q on the path
 * wrist..j, 0 elsewhere. */
void hs__fk_joint_jacobians(const hs_model *m, const hs__fk *fk, const double *theta, int j, double *J_theta,
                            double *J_L);
/* theta (m->ndof values) of a named preset (pose_preset.c), clamped to the
 * DOF limits, global DOFs 0; 0 if the name is unknown (theta untouched). */
int hs__pose_preset(const hs_model *m, const char *name, double *theta);

/* Rotation matrix of a rotation vector, and the left Jacobian of SO(3). */
void hs__rotvec_to_matrix(const double *w, double *R);
void hs__rotvec_left_jacobian(const double *w, double *J);

#ifdef __cplusplus
}
#endif
#endif
