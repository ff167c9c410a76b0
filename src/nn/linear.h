/* src/nn/linear.h — fully connected layer y = x W^T + b (torch.nn.Linear).
 *
 * Shape legend: n rows (vertices, faces or samples), in / out features.
 *   x: n x in   W: out x in (PyTorch's layout)   b: out or NULL   y: n x out   (row-major)
 * Backward:  dx += dy W,   dW += dy^T x,   db += colsum(dy)   (docs/math.md "Linear").
 */
#ifndef PN_NN_LINEAR_H
#define PN_NN_LINEAR_H

#include "core/pn.h"

/* y = x W^T + b (y overwritten).  y must not alias x. */
void pn_linear_forward(pn_real *y, const pn_real *x, const pn_real *W, const pn_real *b, int n,
                       int in, int out);
/* Accumulates (+=) the gradients; dx and db may be NULL (not wanted). */
void pn_linear_backward(pn_real *dx, pn_real *dW, pn_real *db, const pn_real *dy, const pn_real *x,
                        const pn_real *W, int n, int in, int out);
/* Plain-loop twins of the two functions above (same contracts), for the tests. */
void pn_linear_forward_naive(pn_real *y, const pn_real *x, const pn_real *W, const pn_real *b,
                             int n, int in, int out);
void pn_linear_backward_naive(pn_real *dx, pn_real *dW, pn_real *db, const pn_real *dy,
                              const pn_real *x, const pn_real *W, int n, int in, int out);

#endif
