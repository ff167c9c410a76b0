/* src/geom/cotan.h — cotangent Laplacian (weak, positive semi-definite) and lumped mass.
 *
 * Reference-spec §2.4 (b).  For each face corner k with opposite edge (i, j):
 *     w = 1/2 cot(angle at k) = 1/2 (e_ki . e_kj) / |e_ki x e_kj|,
 * added to L_ii and L_jj and subtracted from L_ij and L_ji.  Hence
 *     SIGN CONVENTION: L is positive semi-definite, L_ij = -1/2 (cot a_ij + cot b_ij) for an edge,
 *     L_ii = -sum_{j != i} L_ij, so L 1 = 0 and x^T L x = 1/2 sum_edges (cot a + cot b)(x_i -
 * x_j)^2
 *     >= 0 on Delaunay meshes (negative cotangents are not clamped, as in the reference).
 * Boundary edges get one cotangent (natural Neumann).  L has units of 1 (scale-invariant).
 * Degenerate faces (pn_face_is_degenerate) are skipped; the reference instead adds 1e-10 to the
 * denominator, which is not scale-invariant.  Every face edge appears in the pattern of L, with
 * an explicit 0 when its weight is 0 (so the pattern is the 1-ring, used by pn_tangent_grad).
 *
 * Lumped barycentric mass: m_i = (1/3) sum_{f ni i} A_f + eps * mean_j(1/3 sum A) (eps 1e-8 in
 * DiffusionNet, 1e-12 in the PaNDaS code); units of area.  sum_i m_i = area (1 + eps).
 * Shape legend: nv vertices, nf faces.
 */
#ifndef PN_GEOM_COTAN_H
#define PN_GEOM_COTAN_H

#include "mesh/mesh.h"
#include "linalg/sparse.h"

/* L: nv x nv CSR (allocated here; free with pn_csr_free).  Fails only for memory. */
pn_status pn_cotan_laplacian(pn_csr *L, const pn_mesh *m);

/* mass: nv (caller-allocated).  Isolated vertices get eps * mean only (positive as long as the
 * mesh has a non-degenerate face).  Fails with PN_ERR_INVALID when the total area is zero. */
pn_status pn_lumped_mass(const pn_mesh *m, double eps, double *mass);

#endif
