/* src/geom/tangent_grad.h — DiffusionNet's tangent gradient operators gradX, gradY (§2.6).
 *
 * For vertex i with frame (bX_i, bY_i, n_i) and 1-ring neighbours j_1..j_d (the off-diagonal
 * pattern of the cotan Laplacian), the edge coordinates e_k = ((x_jk - x_i).bX_i,
 * (x_jk - x_i).bY_i) form E (d x 2); the least-squares tangent gradient of a vertex scalar u is
 *     g_i = (E^T E + reg I_2)^{-1} E^T (u_N - u_i 1),       reg = 1e-5 (absolute, as the reference)
 * so with c = (E^T E + reg I)^{-1} E^T (2 x d): gradX[i, j_k] = c[0, k], gradY[i, j_k] = c[1, k],
 * gradX[i, i] = -sum_k c[0, k], gradY[i, i] = -sum_k c[1, k].  Rows have d + 1 entries.
 * Isolated vertices (d = 0) get an all-zero row (the diagonal stored as 0).
 * Shape legend: nv vertices; frames nv x 9 (rows bX, bY, n).
 */
#ifndef PN_GEOM_TANGENT_GRAD_H
#define PN_GEOM_TANGENT_GRAD_H

#include "mesh/mesh.h"
#include "linalg/sparse.h"

/* gradX, gradY: nv x nv CSR (allocated here).  pattern: nv x nv (its off-diagonal entries are the
 * neighbour sets; normally the cotan Laplacian).  Fails only for memory; both outputs zeroed. */
pn_status pn_tangent_grad(pn_csr *gradX, pn_csr *gradY, const pn_mesh *m, const pn_csr *pattern,
                          const double *frames, double reg);

#endif
