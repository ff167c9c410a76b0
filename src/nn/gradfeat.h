/* src/nn/gradfeat.h — spatial gradient features (DiffusionNet SpatialGradientFeatures).
 *
 * Input: the tangent gradient of every channel, u = gradX x, v = gradY x (nv x C each).
 * With rotations (the default): a complex-linear map of the channels, in nn.Linear's row-vector
 * convention (A(z) = z A^T):
 *   b_re = u A_re^T - v A_im^T,   b_im = v A_re^T + u A_im^T
 * Without rotations (one real A): b_re = u A^T, b_im = v A^T.
 * Output g = tanh(u . b_re + v . b_im) (element-wise), nv x C: the per-channel dot product of the
 * gradient with its transformed copy, invariant to the rotation of the tangent frames.
 * Backward: docs/math.md "Spatial gradient features".
 * Shape legend: n vertices, C channels; A_re, A_im, A: C x C (out x in, bias-free).
 */
#ifndef PN_NN_GRADFEAT_H
#define PN_NN_GRADFEAT_H

#include "core/pn.h"

/* g, bre, bim: n x C outputs (bre/bim saved for backward).  u, v: n x C.
 * Are: C x C.  Aim: C x C, or NULL for the variant without rotations (then Are is A).
 * Runs on the calling thread (its GEMMs threaded as OpenBLAS threads them there). */
void pn_gradfeat_forward(pn_real *g, pn_real *bre, pn_real *bim, const pn_real *u, const pn_real *v,
                         const pn_real *Are, const pn_real *Aim, int n, int C);
/* Accumulates du, dv (n x C) and dAre, dAim (C x C; dAim ignored without rotations); any of
 * them may be NULL.  g is the forward output.  scratch: 2 x n x C. */
void pn_gradfeat_backward(pn_real *du, pn_real *dv, pn_real *dAre, pn_real *dAim, const pn_real *dg,
                          const pn_real *g, const pn_real *bre, const pn_real *bim,
                          const pn_real *u, const pn_real *v, const pn_real *Are,
                          const pn_real *Aim, int n, int C, pn_real *scratch);

/* The same backward in two parts, for callers that run rows on their own threads (the
 * DiffusionNet block): _rows writes du, dv (n x C, overwritten) and the products dbre, dbim
 * (n x C, written: dbre = dp . u, dbim = dp . v with dp = dg (1 - g^2)) of n rows on the calling
 * thread; _weights then accumulates dAre, dAim (dAim ignored when NULL) from them over all rows.
 * Together they give what pn_gradfeat_backward gives from du = dv = 0. */
void pn_gradfeat_backward_rows(pn_real *du, pn_real *dv, pn_real *dbre, pn_real *dbim,
                               const pn_real *dg, const pn_real *g, const pn_real *bre,
                               const pn_real *bim, const pn_real *u, const pn_real *v,
                               const pn_real *Are, const pn_real *Aim, int n, int C);
void pn_gradfeat_backward_weights(pn_real *dAre, pn_real *dAim, const pn_real *dbre,
                                  const pn_real *dbim, const pn_real *u, const pn_real *v, int n,
                                  int C);

#endif
