/* src/geom/face_grad.h — per-face gradient operator G, face Jacobians, local face bases.
 *
 * Reference-spec §5.1–5.2 (libigl grad, local_basis).  Face f = (a, b, c), N = (x_b - x_a) x
 * (x_c - x_a), 2A_f = |N|, nh = N / |N|; hat-function gradients (in the face plane)
 *     grad phi_a = nh x (x_c - x_b) / 2A_f,  grad phi_b = nh x (x_a - x_c) / 2A_f,
 *     grad phi_c = nh x (x_b - x_a) / 2A_f            (they sum to 0).
 * G is 3nf x nv in libigl's BLOCKED layout: row d*nf + f holds component d in {x,y,z} of
 * grad phi_v at column v, for the three vertices of f (9 nf stored entries).  Degenerate faces
 * (pn_face_is_degenerate) get zero rows (entries stored as 0) and 2A_f = 0, so nothing
 * downstream sees inf/NaN.
 * Jacobian of a vertex field U (nv x 3) on face f: J_f[i][j] = sum_{v in f} U[v][i] (grad phi_v)_j
 * (rows = output coordinates, as docs/design.md §1); J_f = I on every face when U = V.
 * Local basis: b1 = normalize(x_b - x_a), b3 = nh, b2 = b3 x b1 (right-handed, b1 x b2 = b3).
 * Restriction: J^R_f = J_f [b1 b2] (3 x 2).
 * Shape legend: nv, nf counts; J nf x 9 (row-major 3x3 per face); basis nf x 9 (rows b1, b2, b3);
 * JR nf x 6 (row-major 3x2 per face).
 */
#ifndef PN_GEOM_FACE_GRAD_H
#define PN_GEOM_FACE_GRAD_H

#include "mesh/mesh.h"
#include "linalg/sparse.h"

/* G: 3nf x nv CSR (allocated here); dblarea: nf (caller-allocated, may be NULL), 2A_f or 0 for
 * degenerate faces.  Fails only for memory (G zeroed). */
pn_status pn_face_grad(pn_csr *G, double *dblarea, const pn_mesh *m);

/* J: nf x 9 (overwritten) from U: nv x 3, with G from pn_face_grad (nf = G->rows / 3). */
void pn_face_jacobians(const pn_csr *G, const double *U, double *J);

/* basis: nf x 9 (caller-allocated).  Degenerate faces get the identity basis. */
void pn_face_local_basis(const pn_mesh *m, double *basis);

/* JR: nf x 6 (overwritten) = J_f [b1 b2] for every face. */
void pn_jacobian_restrict(const double *J, const double *basis, int nf, double *JR);

#endif
