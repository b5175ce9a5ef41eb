/*
 * learn_solver.h — minimize the energy of an hs__lp over the unknowns a
 * config frees: the Ceres adapter (solver_ceres.cpp) and, for small fits,
 * a dense Schur-complement Levenberg-Marquardt in C (solver_small.c).
 */
#ifndef HS_LEARN_SOLVER_H
#define HS_LEARN_SOLVER_H

#include "learn_problem.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct hs__solve_config {
    unsigned free;         /* HS__FREE_* flags */
    int max_iterations;
    int threads;
    double function_tolerance; /* 0: 1e-7 */
    /* Levenberg-Marquardt's starting trust-region radius (0: 1e4, Ceres'
     * default); a stage's rounds pass each other the radius they ended
     * with, so a round does not spend its first iterations on rejected
     * steps to find the damping the last round had already found */
    double initial_radius;
    /* Walking correspondences (the small solver): a correspondence step
     * that leaves its triangle walks on into the neighbours
     * (hs__surface_walk1) instead of stopping at the edge. Ceres cannot
     * change a residual's parameter blocks during a solve: it stops at the
     * edge (TriangleManifold) and the walk happens between solves
     * (hs__lp_reanchor). 0: stop at the edge in both. */
    int walk;
    /* called after each iteration; non-zero cancels (HS_ERR_CANCELLED) */
    int (*progress)(void *user, int iteration, double cost, double elapsed);
    void *user;
} hs__solve_config;

typedef struct hs__solve_report {
    double initial_cost, final_cost, seconds;
    double final_radius; /* the trust-region radius at the end */
    int iterations;
    char message[256];
} hs__solve_report;

/* Solve in place: the unknowns of lp hold the result (also on cancel: the
 * last accepted iterate). */
hs_status hs__solve(hs__lp *lp, const hs__solve_config *cfg, hs__solve_report *rep);

/* The same energy and step rule in C for small problems with the model fixed
 * (solver_small.c): a few poses and betas plus the correspondences. */
int hs__solve_small_applies(const hs__lp *lp, unsigned free);
hs_status hs__solve_small(hs__lp *lp, const hs__solve_config *cfg, hs__solve_report *rep);
/* Free the workspace hs__solve_small keeps in lp (hs__lp_free_state does). */
void hs__solve_small_release(hs__lp *lp);

/* hs__solve_small where it applies, else hs__solve (Ceres). */
hs_status hs__lp_solve(hs__lp *lp, const hs__solve_config *cfg, hs__solve_report *rep);

#ifdef __cplusplus
}
#endif
#endif
