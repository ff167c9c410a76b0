/* src/nn/act.c — ReLU, tanh and dropout, forward and backward (see act.h for the math).
 *
 * Shape legend: n elements.
 */
#include "nn/act.h"
#include "core/simd.h"

#include <math.h>

void pn_relu_forward(pn_real *y, const pn_real *x, long n) {
    for (long i = 0; i < n; i++) y[i] = x[i] > 0 ? x[i] : 0;
}

void pn_relu_backward(pn_real *dx, const pn_real *dy, const pn_real *y, long n) {
    for (long i = 0; i < n; i++)
        if (y[i] > 0) dx[i] += dy[i];
}

PN_SIMD_CLONES
void pn_tanh_forward(pn_real *y, const pn_real *x, long n) {
#pragma omp simd
    for (long i = 0; i < n; i++) y[i] = pn_tanh_real(x[i]);
}

void pn_tanh_forward_naive(pn_real *y, const pn_real *x, long n) {
    for (long i = 0; i < n; i++) y[i] = (pn_real)tanh((double)x[i]);
}

void pn_tanh_backward(pn_real *dx, const pn_real *dy, const pn_real *y, long n) {
    for (long i = 0; i < n; i++) dx[i] += dy[i] * (1 - y[i] * y[i]);
}

PN_SIMD_CLONES
void pn_dropout_forward(pn_real *y, uint8_t *keep, const pn_real *x, long n, double p,
                        pn_rng *rng) {
    PN_ASSERT(p >= 0 && p < 1);
    if (!rng || p == 0) {
        for (long i = 0; i < n; i++) {
            y[i] = x[i];
            keep[i] = 1;
        }
        return;
    }
    const pn_real scale = (pn_real)(1.0 / (1.0 - p));
    pn_dropout_mask(keep, n, p, rng);
#pragma omp simd
    for (long i = 0; i < n; i++) y[i] = keep[i] ? x[i] * scale : 0;
}

void pn_dropout_mask(uint8_t *keep, long n, double p, pn_rng *rng) {
    const uint32_t thr = (uint32_t)(p * 65536.0 + 0.5);   /* keep when a 16-bit draw >= p 2^16 */
    /* one draw from the stream keys the mask; its values are then the splitmix64 sequence from
     * that key (four 16-bit draws per value), counter-based, so quads of the mask are computed
     * independently: on the OpenMP threads above 64 Ki values, the same bytes at any count */
    const uint64_t key = pn_rng_u64(rng);
    const long nq = (n + 3) / 4;
#pragma omp parallel for schedule(static) if (n > 65536)
    for (long q = 0; q < nq; q++) {
        uint64_t z = key + (uint64_t)(q + 1) * 0x9e3779b97f4a7c15ull;
        z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
        z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
        z ^= z >> 31;
        const long i = 4 * q;
        for (long j = i; j < i + 4 && j < n; j++, z >>= 16) keep[j] = (uint32_t)(z & 0xffff) >= thr;
    }
}

void pn_dropout_backward(pn_real *dx, const pn_real *dy, const uint8_t *keep, long n, double p) {
    const pn_real scale = (pn_real)(1.0 / (1.0 - p));
    for (long i = 0; i < n; i++)
        if (keep[i]) dx[i] += dy[i] * scale;
}
