/* src/nn/act.h — element-wise layers: ReLU, tanh, dropout (torch.nn semantics).
 *
 * Shape legend: n = number of elements (any row-major tensor, flattened).
 *   relu:    y = max(x, 0)                       dx += dy * [y > 0]
 *   tanh:    y = tanh(x)                         dx += dy * (1 - y^2)
 *   dropout: y = x * keep / (1 - p), keep ~ Bernoulli(1 - p) in training; y = x in eval
 *                                                dx += dy * keep / (1 - p)
 * Forward functions may run in place (y == x).  Backward functions accumulate into dx and take
 * the forward *output* y (ReLU, tanh) or the keep mask (dropout) as the saved value.
 */
#ifndef PN_NN_ACT_H
#define PN_NN_ACT_H

#include "core/pn.h"
#include "core/rng.h"

#include <math.h>

/* tanh of one pn_real.  Double build: libm tanh.  Float build: a [13/6] odd/even rational
 * minimax approximation on [-7.905, 7.905] (the one Eigen uses for float; clamped outside, x
 * itself below 4e-4), max abs error 4e-7 against libm (tested), branch-free so that the loops
 * using it vectorise — libm's scalar tanhf was 15 % of a DiffusionNet step. */
static inline pn_real pn_tanh_real(pn_real x) {
#if PN_REAL_IS_DOUBLE
    return tanh(x);
#else
    const float c = 7.90531110763549805f;
    const float xc = x > c ? c : (x < -c ? -c : x), x2 = xc * xc;
    float p = -2.76076847742355e-16f;
    p = p * x2 + 2.00018790482477e-13f;
    p = p * x2 + -8.60467152213735e-11f;
    p = p * x2 + 5.12229709037114e-08f;
    p = p * x2 + 1.48572235717979e-05f;
    p = p * x2 + 6.37261928875436e-04f;
    p = p * x2 + 4.89352455891786e-03f;
    float q = 1.19825839466702e-06f;
    q = q * x2 + 1.18534705686654e-04f;
    q = q * x2 + 2.26843463243900e-03f;
    q = q * x2 + 4.89352518554385e-03f;
    const float r = p * xc / q;
    return (x < 4e-4f && x > -4e-4f) ? x : r;
#endif
}

void pn_relu_forward(pn_real *y, const pn_real *x, long n);
void pn_relu_backward(pn_real *dx, const pn_real *dy, const pn_real *y, long n);
void pn_tanh_forward(pn_real *y, const pn_real *x, long n);
/* libm twin of pn_tanh_forward (tests). */
void pn_tanh_forward_naive(pn_real *y, const pn_real *x, long n);
void pn_tanh_backward(pn_real *dx, const pn_real *dy, const pn_real *y, long n);

/* Dropout with probability p in [0, 1).  rng == NULL means eval mode: y = x and keep[] = 1.
 * keep: n bytes (1 = kept), written.  A mask takes one pn_rng_u64 from rng as its key; element
 * i is then the 16-bit lane i % 4 of the (i / 4 + 1)-th splitmix64 value from that key, kept
 * when it is >= round(p 2^16) (p realised to 1.5e-5).  A given seed gives the same mask, at any
 * thread count (the mask is computed on the OpenMP threads above 64 Ki elements). */
void pn_dropout_forward(pn_real *y, uint8_t *keep, const pn_real *x, long n, double p, pn_rng *rng);
/* keep (n bytes) = the dropout mask pn_dropout_forward draws (same stream of rng draws): 1 with
 * probability 1 - p.  rng required, 0 <= p < 1. */
void pn_dropout_mask(uint8_t *keep, long n, double p, pn_rng *rng);
void pn_dropout_backward(pn_real *dx, const pn_real *dy, const uint8_t *keep, long n, double p);

#endif
