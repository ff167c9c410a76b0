/* src/nn/mlp.h — MiniMLP: Linear -> ReLU -> [Dropout] -> Linear -> ... -> Linear (DiffusionNet).
 *
 * Layer i (0..L-1) maps dims[i] -> dims[i+1].  Layers 0..L-2 are followed by ReLU; dropout sits
 * before every linear layer except the first (i.e. after each ReLU) when p > 0 and training
 * (rng != NULL); the last layer has no activation.  This is DiffusionNet's MiniMLP with
 * dropout=True (p = 0.5) or dropout=False (p = 0).
 * Shape legend: n rows, L layers, dims L+1 widths; W[i]: dims[i+1] x dims[i], b[i]: dims[i+1].
 */
#ifndef PN_NN_MLP_H
#define PN_NN_MLP_H

#include "core/pn.h"
#include "core/rng.h"

#define PN_MLP_MAX_LAYERS 8

/* Saved activations of one forward (buffers owned by the caller, e.g. a workspace):
 * for hidden layer i < L-1: drop[i] (dropout output relu(a) keep / (1 - p), the input of layer
 * i+1), n x dims[i+1]; keep[i] n x dims[i+1] bytes.  The ReLU output itself is not stored: the
 * backward's ReLU mask is drop > 0 where kept.  p_used is set by the forward. */
typedef struct pn_mlp_cache {
    pn_real *drop[PN_MLP_MAX_LAYERS];
    uint8_t *keep[PN_MLP_MAX_LAYERS];
    double p_used;
} pn_mlp_cache;

/* y: n x dims[L] (overwritten).  x: n x dims[0].  rng == NULL: eval (no dropout). */
void pn_mlp_forward(pn_real *y, pn_mlp_cache *c, const pn_real *x, const pn_real *const *W,
                    const pn_real *const *b, const int *dims, int L, int n, double p, pn_rng *rng);
/* Accumulates dx (n x dims[0], may be NULL), dW[i], db[i].  scratch: 2 x n x max(dims[1..L-1]). */
void pn_mlp_backward(pn_real *dx, pn_real *const *dW, pn_real *const *db, const pn_real *dy,
                     const pn_mlp_cache *c, const pn_real *x, const pn_real *const *W,
                     const int *dims, int L, int n, pn_real *scratch);

#endif
