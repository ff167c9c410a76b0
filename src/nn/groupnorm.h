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

/* x, y, xhat: n x C.  rstd: n x G (saved).  gamma, beta: C.  y may alias x (xhat is separate). */
void pn_groupnorm_forward(pn_real *y, pn_real *xhat, pn_real *rstd, const pn_real *x,
                          const pn_real *gamma, const pn_real *beta, int n, int C, int G,
                          double eps);
/* Accumulates dx (n x C, may be NULL), dgamma, dbeta (C, may be NULL). */
void pn_groupnorm_backward(pn_real *dx, pn_real *dgamma, pn_real *dbeta, const pn_real *dy,
                           const pn_real *xhat, const pn_real *rstd, const pn_real *gamma, int n,
                           int C, int G);

#endif
