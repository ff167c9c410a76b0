/* src/model/model_impl.h — what model.c (set-up, workspace, losses, training step),
 * model_decoder.c (the decoder and the zero-code pass) and model_decode.c (inference) share;
 * internal to src/model, not part of model.h.  Shapes as in model.h's legend.
 */
#ifndef PN_MODEL_IMPL_H
#define PN_MODEL_IMPL_H

#include "model/model.h"

/* Grows ws's per-mesh arrays (and the networks' workspaces) to src's sizes; keeps them when
 * they are large enough.  PN_ERR_NOMEM names the sizes. */
pn_status pn_model_ws_reserve(pn_model_ws *ws, const pn_model *M, const pn_model_mesh *src);
/* 1 when the n values are all finite. */
int pn_model_all_finite(const pn_real *x, long n);

/* P (nf x W1, written) = f W0f^T + b0: the decoder's first layer on the source features. */
void pn_model_decoder_first_source(const pn_model *M, const pn_real *f, int nf, pn_real *P);
/* zw (W1, written) = W0z z: the first layer on one code. */
void pn_model_decoder_first_code(const pn_model *M, const pn_real *z, pn_real *zw);
/* The rest of the decoder from ws->xhat[0] (see model_decoder.c): ws->J (n x 9) = I + D. */
void pn_model_decoder_forward(const pn_model *M, pn_model_ws *ws, int n, const pn_real *Z,
                              const pn_real *P0, const int *face);
/* The DiffusionNet decoder (variants.h) on the field [f, Z]: ws->J = I + D(field). */
void pn_model_decoder_diffnet_forward(const pn_model *M, pn_model_ws *ws, const pn_model_mesh *src,
                                      const pn_real *f, const pn_real *Z, int z_per_face,
                                      pn_rng *rng);
/* Its backward from ws->dJ: network gradients, ws->df +=, ws->dz =. */
void pn_model_decoder_diffnet_backward(pn_model *M, pn_model_ws *ws, const pn_model_mesh *src);
/* From ws->dJ (n x 9): layers 1.. and GroupNorm gradients; returns d lin0 (n x W1, scratch). */
pn_real *pn_model_decoder_backward(pn_model *M, pn_model_ws *ws, int n);
/* The exact zero code's pass of a step: ws->o0 = D(f, 0) from ws->P0, activations kept in
 * xhat0/rstd0, ws->dJ0 = 0; and its backward from ws->dJ0 into the gradients and ws->dP0. */
void pn_model_zero_pass_forward(const pn_model *M, pn_model_ws *ws, int nf);
void pn_model_zero_pass_backward(pn_model *M, pn_model_ws *ws, int nf);

/* z = g (zY - zX) in place of zY, l values (g = the model's code gain, config.code_scale; g = 1
 * subtracts only): the code of training (model.c) and of decoding (model_decode.c). */
static inline void pn_model_code_from_encodings(pn_real *zY, const pn_real *zX, int l, double g) {
    for (int c = 0; c < l; c++) zY[c] = g == 1 ? zY[c] - zX[c] : (pn_real)g * (zY[c] - zX[c]);
}

#endif
