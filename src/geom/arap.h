/* src/geom/arap.h — as-rigid-as-possible surface deformation (Sorkine & Alexa 2007).
 *
 * Energy, with cotangent weights w_ij = max(w_min, 1/2 (cot a_ij + cot b_ij)) (geom/cotan.h;
 * w_min = 1e-4 x the mean positive weight: negative weights of obtuse pairs are clamped so that the
 * system stays positive definite and every edge keeps a little stiffness):
 *   E(V, R) = sum_i sum_{j in N(i)} w_ij |(V_i - V_j) - R_i (X_i - X_j)|^2
 * minimised over the free vertices V_i (the constrained ones are held at their targets) and the
 * per-vertex rotations R_i, alternating
 *   local   R_i = argmin over rotations: S_i = sum_j w_ij (X_i - X_j)(V_i - V_j)^T = U S W^T
 *           (LAPACK dgesvd), R_i = W U^T, with the sign of U's last column flipped when
 *           det(W U^T) < 0;
 *   global  L_ff V_f = b_f - L_fc V_c, b_i = sum_j w_ij/2 (R_i + R_j)(X_i - X_j), L the weighted
 *           graph Laplacian, factorised once (CHOLMOD, linalg/chol.h) for the free vertices.
 * The start is the global step with every R_i = I (Laplacian editing of the constraints).  It
 * stops after max_iter local/global rounds or when the relative energy decrease of a round is
 * below tol.  Every connected component needs at least one constrained vertex (else the system
 * is singular: PN_ERR_INVALID naming the component's first vertex).
 *
 * Shape legend: nv vertices; X, target, V nv x 3 row-major double; constrained nv bytes.
 */
#ifndef PN_GEOM_ARAP_H
#define PN_GEOM_ARAP_H

#include "mesh/mesh.h"

typedef struct pn_arap_opts {
    int    max_iter;   /* local/global rounds (default 50) */
    double tol;        /* relative energy decrease to stop at (default 1e-6) */
} pn_arap_opts;
void pn_arap_opts_default(pn_arap_opts *o);

typedef struct pn_arap_info {
    int    iterations;    /* rounds run */
    double energy;        /* E at the end */
    int    converged;     /* 1 when the tolerance was met before max_iter */
} pn_arap_info;

/* V (nv x 3, written) = the ARAP deformation of mesh X (rest positions X->V) with the vertices
 * where constrained[v] != 0 at target[v] (target nv x 3; only those rows are read).  info may be
 * NULL.  Errors: PN_ERR_INVALID (no constrained vertex in a component), PN_ERR_NUMERIC (factor or
 * solve), PN_ERR_NOMEM. */
pn_status pn_arap_deform(const pn_mesh *X, const uint8_t *constrained, const double *target,
                         const pn_arap_opts *o, double *V, pn_arap_info *info);

#endif
