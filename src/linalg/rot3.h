/* src/linalg/rot3.h — 3x3 rotations: the rotation factor of a polar decomposition, and the power
 * of a rotation (ARAP's local step, the parent frame of partial edits).
 * Matrices are 9 doubles, row-major; outputs are written, inputs are not changed. */
#ifndef PN_LINALG_ROT3_H
#define PN_LINALG_ROT3_H

#include "core/pn.h"

/* R = U V^T for the SVD A = U S V^T, with the last column of U negated when det(U V^T) < 0, so
 * R is a proper rotation: the rotation closest to A in the Frobenius norm.  Computed by Higham's
 * scaled Newton iteration when det(A) > 0 (a few hundred flops; converged to round-off), else by
 * LAPACK dgesvd.  Errors: PN_ERR_NUMERIC for a non-finite A or a failed SVD; R is the identity
 * then. */
pn_status pn_rot3_polar(const double A[9], double R[9]);

/* Q = R^s for a rotation R and a real s: the same axis, s times the angle (Rodrigues' formula;
 * the angle is taken in [0, pi]).  s = 0 gives the identity, s = 1 gives R (to round-off). */
void pn_rot3_power(const double R[9], double s, double Q[9]);

#endif
