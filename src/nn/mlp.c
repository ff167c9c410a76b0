/* src/nn/mlp.c — MiniMLP forward/backward as a chain of linear, ReLU and dropout layers.
 *
 * Shape legend: n rows, L layers, dims[i] widths (see mlp.h).
 */
#include "nn/mlp.h"
#include "core/simd.h"
#include "nn/act.h"
#include "nn/linear.h"

#include <string.h>

PN_SIMD_CLONES
void pn_mlp_forward(pn_real *y, pn_mlp_cache *c, const pn_real *x, const pn_real *const *W,
                    const pn_real *const *b, const int *dims, int L, int n, double p, pn_rng *rng) {
    PN_ASSERT(L >= 1 && L <= PN_MLP_MAX_LAYERS);
    c->p_used = rng ? p : 0;
    const pn_real *in = x;
    for (int i = 0; i < L; i++) {
        if (i == L - 1) {
            pn_linear_forward(y, in, W[i], b[i], n, dims[i], dims[i + 1]);
            break;
        }
        const long N = (long)n * dims[i + 1];
        pn_real *d = c->drop[i];
        pn_linear_forward(d, in, W[i], b[i], n, dims[i], dims[i + 1]);
        if (rng && c->p_used > 0) { /* relu, then dropout (mask drawn as pn_dropout_forward) */
            const pn_real scale = (pn_real)(1.0 / (1.0 - c->p_used));
            uint8_t *k = c->keep[i];
            pn_dropout_mask(k, N, c->p_used, rng);
#pragma omp simd
            for (long j = 0; j < N; j++) d[j] = k[j] && d[j] > 0 ? d[j] * scale : 0;
        } else {
            pn_relu_forward(d, d, N);
            memset(c->keep[i], 1, (size_t)N);
        }
        in = d;
    }
}

PN_SIMD_CLONES
void pn_mlp_backward(pn_real *dx, pn_real *const *dW, pn_real *const *db, const pn_real *dy,
                     const pn_mlp_cache *c, const pn_real *x, const pn_real *const *W,
                     const int *dims, int L, int n, pn_real *scratch) {
    int maxd = 1;
    for (int i = 1; i < L; i++)
        if (dims[i] > maxd) maxd = dims[i];
    pn_real *buf[2] = {scratch, scratch + (long)n * maxd};
    const pn_real *g = dy; /* gradient w.r.t. the output of layer i */
    for (int i = L - 1; i >= 0; i--) {
        const pn_real *in = i == 0 ? x : c->drop[i - 1];
        if (i == 0) {
            pn_linear_backward(dx, dW[0], db[0], g, in, W[0], n, dims[0], dims[1]);
            break;
        }
        pn_real *d = buf[i & 1];
        const long N = (long)n * dims[i];
        memset(d, 0, (size_t)N * sizeof *d);
        pn_linear_backward(d, dW[i], db[i], g, in, W[i], n, dims[i], dims[i + 1]);
        /* through dropout (keep / (1 - p)) and ReLU ([act > 0] = [drop > 0] where kept) */
        const pn_real scale = (pn_real)(1.0 / (1.0 - c->p_used));
        const pn_real *a = c->drop[i - 1];
        const uint8_t *k = c->keep[i - 1];
#pragma omp simd
        for (long j = 0; j < N; j++) d[j] = (k[j] && a[j] > 0) ? d[j] * scale : 0;
        g = d;
    }
}
