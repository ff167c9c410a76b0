/* src/nn/groupnorm.h — GroupNorm over the channels of one row (torch.nn.GroupNorm on [N, C]).
 *
 * Shape legend: n rows (faces), C channels, G groups of Cg = C / G consecutive channels.
 * For each row i and group g:  mu = mean_c x,  var = mean_c (x - mu)^2 (biased),
 *   xhat = (x - mu) * rstd with rstd = 1 / sqrt(var + eps),   y = gamma_c * xhat + beta_c.
 * Statistics are per row (never shared across rows), so train and eval are identical.
 * Backward (docs/math.md "GroupNorm"), with gh = dy * gamma over the Cg channels of a group:
 *   dx = rstd * (gh - mean(gh) - xhat * mean(gh * xhat)),  dgamma += sum_i dy xhat,  dbeta += sum_i
 * dy.
 */
#ifndef PN_NN_GROUPNORM_H
#define PN_NN_GROUPNORM_H

#include "core/pn.h"
#include "core/rng.h"

/* x, y, xhat: n x C.  rstd: n x G (saved).  gamma, beta: C.  y may alias x (xhat is separate). */
void pn_groupnorm_forward(pn_real *y, pn_real *xhat, pn_real *rstd, const pn_real *x,
                          const pn_real *gamma, const pn_real *beta, int n, int C, int G,
                          double eps);
/* Accumulates dx (n x C, may be NULL), dgamma, dbeta (C, may be NULL). */
void pn_groupnorm_backward(pn_real *dx, pn_real *dgamma, pn_real *dbeta, const pn_real *dy,
                           const pn_real *xhat, const pn_real *rstd, const pn_real *gamma, int n,
                           int C, int G);

/* Fused GroupNorm + ReLU + dropout, one pass over the rows (the decoder's layer after its GEMM):
 *   xhat, rstd as pn_groupnorm_forward;  y = relu(gamma xhat + beta) * keep / (1 - p).
 * x (n x C) may alias xhat (normalised in place: the GEMM output buffer becomes xhat).  keep
 * (n x C bytes): written when rng != NULL and p > 0 (the mask pn_dropout_mask draws), else not
 * touched (may be NULL): no dropout.  Row blocks run on OpenMP threads; results do not depend on
 * the thread count.  Equal to pn_groupnorm_forward, pn_relu_forward and pn_dropout_forward in
 * sequence. */
void pn_groupnorm_relu_forward(pn_real *y, pn_real *xhat, pn_real *rstd, const pn_real *x,
                               const pn_real *gamma, const pn_real *beta, uint8_t *keep, double p,
                               pn_rng *rng, int n, int C, int G, double eps);
/* y (n x C, written) = relu(gamma xhat + beta) * keep / (1 - p): the forward's output rebuilt
 * from the saved xhat (keep NULL: no dropout), so that the output need not be stored. */
void pn_groupnorm_relu_output(pn_real *y, const pn_real *xhat, const pn_real *gamma,
                              const pn_real *beta, const uint8_t *keep, double p, int n, int C);
/* Backward of the fused forward: dx (n x C) WRITTEN (not accumulated; may alias dy), dgamma and
 * dbeta (C) accumulated.  The ReLU mask is recomputed from xhat, gamma, beta (a = gamma xhat +
 * beta > 0); keep / p as given to the forward (keep NULL: no dropout). */
void pn_groupnorm_relu_backward(pn_real *dx, pn_real *dgamma, pn_real *dbeta, const pn_real *dy,
                                const pn_real *xhat, const pn_real *rstd, const pn_real *gamma,
                                const pn_real *beta, const uint8_t *keep, double p, int n, int C,
                                int G);

#endif
