/* src/linalg/procrustes.h — rigid (Procrustes) alignment of two corresponding point sets:
 * rotation and translation, no scale (Kabsch), with the reflection guard, as the paper aligns
 * MANO poses (`pandas import flat --align procrustes`, src/data/export.c).
 *
 * For points x_v, y_v (v < n, rows of X and Y, n x 3 row-major doubles) the fit is
 *   (R, t) = argmin over proper rotations R (det R = +1) and t of  sum_v |R y_v + t - x_v|^2:
 *   t = mean x - R mean y, and R maximises tr(R^T A), A = sum_v (x_v - mean x)(y_v - mean y)^T,
 *   i.e. R is the rotation closest to A: U V^T for A = U S V^T, with the last column of U negated
 *   when det(U V^T) < 0 (the reflection guard: a mirrored Y is turned, never mirrored back).
 * R is computed by pn_rot3_polar (linalg/rot3.h: LAPACK dgesvd, or Higham's iteration when
 * det A > 0) on A scaled to unit Frobenius norm.  R 9 doubles row-major, t 3 doubles.
 */
#ifndef PN_LINALG_PROCRUSTES_H
#define PN_LINALG_PROCRUSTES_H

#include "core/pn.h"

/* R, t (written) = the rigid motion that best maps Y onto X (above); n >= 1.  When A = 0 (n = 1,
 * or every centred point zero) R is the identity.  Errors: PN_ERR_NUMERIC for a non-finite
 * coordinate (R the identity, t zero then). */
pn_status pn_procrustes_fit(const double *X, const double *Y, int n, double R[9], double t[3]);

/* V (n x 3, written; may alias Y) = R y_v + t for every row y_v of Y. */
void pn_procrustes_apply(const double R[9], const double t[3], const double *Y, int n, double *V);

#endif
