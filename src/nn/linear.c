/* src/nn/linear.c — y = x W^T + b and its backward, through pn_nn_gemm (and naive twins).
 *
 * Shapes: x n x in, W out x in, b out, y n x out (see linear.h).
 */
#include "nn/linear.h"
#include "core/simd.h"
#include "nn/gemm.h"

#include <string.h>

void pn_linear_forward(pn_real *y, const pn_real *x, const pn_real *W, const pn_real *b, int n,
                       int in, int out) {
    PN_ASSERT(y != x);
    pn_real beta = 0;
    if (b) {
        for (int i = 0; i < n; i++) memcpy(y + (long)i * out, b, (size_t)out * sizeof *b);
        beta = 1;
    }
    pn_nn_gemm(0, 1, n, out, in, 1, x, in, W, in, beta, y, out); /* y (+)= x W^T */
}

PN_SIMD_CLONES
void pn_linear_backward(pn_real *dx, pn_real *dW, pn_real *db, const pn_real *dy, const pn_real *x,
                        const pn_real *W, int n, int in, int out) {
    if (dx) pn_nn_gemm(0, 0, n, in, out, 1, dy, out, W, in, 1, dx, in); /* dx += dy W */
    if (dW) pn_nn_gemm(1, 0, out, in, n, 1, dy, out, x, in, 1, dW, in); /* dW += dy^T x */
    if (db) { /* column sums, row by row (the same order of additions per column) */
        for (int i = 0; i < n; i++) {
            const pn_real *r = dy + (long)i * out;
#pragma omp simd
            for (int j = 0; j < out; j++) db[j] += r[j];
        }
    }
}

void pn_linear_forward_naive(pn_real *y, const pn_real *x, const pn_real *W, const pn_real *b,
                             int n, int in, int out) {
    for (int i = 0; i < n; i++) {
        for (int o = 0; o < out; o++) {
            double acc = b ? b[o] : 0.0;
            for (int k = 0; k < in; k++) acc += (double)x[(long)i * in + k] * W[(long)o * in + k];
            y[(long)i * out + o] = (pn_real)acc;
        }
    }
}

void pn_linear_backward_naive(pn_real *dx, pn_real *dW, pn_real *db, const pn_real *dy,
                              const pn_real *x, const pn_real *W, int n, int in, int out) {
    for (int i = 0; i < n; i++) {
        for (int o = 0; o < out; o++) {
            pn_real g = dy[(long)i * out + o];
            if (db) db[o] += g;
            for (int k = 0; k < in; k++) {
                if (dx) dx[(long)i * in + k] += g * W[(long)o * in + k];
                if (dW) dW[(long)o * in + k] += g * x[(long)i * in + k];
            }
        }
    }
}
