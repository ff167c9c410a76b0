/* src/model/model_decoder.c — the per-face MLP decoder of the PaNDaS model: its first layer split
 * over [f, z], the forward on row ranges, its backward, the DiffusionNet decoder variant's calls,
 * and the exact zero code's zero-code pass (model_impl.h; derivations: docs/math.md "PaNDaS
 * model: backward" steps 4, 5 and 8).
 */
#include "model/model_impl.h"
#include "core/vec3.h"
#include "model/variants.h"
#include "nn/act.h"
#include "nn/gemm.h"
#include "nn/groupnorm.h"
#include "nn/linear.h"

#include <limits.h>
#ifdef _OPENMP
#include <omp.h>
#endif
#include <math.h>
#include <stdio.h>
#include <string.h>

#define GN_EPS 1e-5

/* ---- decoder -------------------------------------------------------------------------------- */

/* The first layer splits over field = [f_t, Z_t]: lin0_t = (f_t W0f^T + b0) + Z_t W0z^T with
 * W0f = W0[:, :l], W0z = W0[:, l:].  P0 = f W0f^T + b0 depends on the source only (computed once
 * per step, or once per source for inference); a training target's code z is the same on every
 * face, so its part is one vector z W0z^T added to every row.  The decoder's backward is then
 * summed over the targets on the f side (dP0) and reduced to column sums on the z side. */

/* P (nf x W1, written) = f W0f^T + b0. */
void pn_model_decoder_first_source(const pn_model *M, const pn_real *f, int nf, pn_real *P) {
    const pn_real *th = M->P.data;
    const int l = M->cfg.latent, W1 = M->dims[1];
    for (int t = 0; t < nf; t++) memcpy(P + (long)t * W1, th + M->dec_b[0], (size_t)W1 * sizeof *P);
    pn_nn_gemm(0, 1, nf, W1, l, 1, f, l, th + M->dec_w[0], 2 * l, 1, P, W1);
}

/* zw (W1, written) = W0z z. */
void pn_model_decoder_first_code(const pn_model *M, const pn_real *z, pn_real *zw) {
    const pn_real *W0 = M->P.data + M->dec_w[0];
    const int l = M->cfg.latent, W1 = M->dims[1];
    for (int o = 0; o < W1; o++) {
        double acc = 0;
        for (int c = 0; c < l; c++) acc += (double)W0[(long)o * 2 * l + l + c] * z[c];
        zw[o] = (pn_real)acc;
    }
}

/* The decoder's scratch buffers (nf_cap x w each): owned, or the start of wsF's scratch (resolved
 * at every use: the scratch may have been regrown since pn_model_ws_reserve). */
static void decoder_buffers(const pn_model *M, pn_model_ws *ws, pn_real **a, pn_real **b,
                            pn_real **c) {
    if (ws->ga) {
        *a = ws->ga; *b = ws->gb; *c = ws->gc;
        return;
    }
    const long n = (long)ws->nf_cap * (M->cfg.dec_width > 9 ? M->cfg.dec_width : 9);
    PN_ASSERT(ws->wsF.scratch && ws->wsF.scratch_cap >= 3 * n);
    *a = ws->wsF.scratch; *b = *a + n; *c = *b + n;
}

/* J (n x 9, double) = I + o (o: n x 9, the decoder's output; rows of J = output coordinates). */
static void jacobians_of_output(const pn_real *o, double *J, int n) {
#pragma omp parallel for schedule(static) if (n > 8192)
    for (long k = 0; k < 9L * n; k++) J[k] = (double)o[k] + ((k % 9) % 4 == 0 ? 1.0 : 0.0);
}

/* Given xhat[0] (n x W1) = lin0, or its source part when Z (n x l, the rows' codes) is not NULL
 * (lin0 = P0 + Z W0z^T, added here), or, when P0 (nf x W1) is not NULL too, neither: row q of
 * xhat[0] is then copied here from P0 row face[q] (face: n indices): the rest of the decoder,
 * J = I + D(field) (n x 9, double).  Hidden layers: fused GroupNorm + ReLU (xhat normalised in
 * place; the ReLU output, the next layer's input, is transient and rebuilt by the backward).
 * The rows are split into one
 * range per OpenMP thread, each range through all the layers on its thread (OpenBLAS runs one
 * thread inside a parallel region): one fork/join per decode instead of one per GEMM and per
 * GroupNorm pass.  (Ranges of at most 256 rows, several per thread, were slower: mh_body decode
 * 4.62 against 4.34 ms.)  Rows are independent, so the split changes no result beyond the GEMM's
 * own blocking. */
void pn_model_decoder_forward(const pn_model *M, pn_model_ws *ws, int n, const pn_real *Z,
                            const pn_real *P0, const int *face) {
    const pn_real *th = M->P.data;
    pn_real *ga, *gb, *gc;
    decoder_buffers(M, ws, &ga, &gb, &gc);
    pn_real *bufs[2] = {ga, gb};
    const int G = M->cfg.dec_groups;
    const int nth = pn_row_range_threads();
    const int rows = ((n + nth - 1) / nth + 15) / 16 * 16;   /* a multiple of 16 rows a range */
    const int ntile = n > 0 ? (n + rows - 1) / rows : 0;
#pragma omp parallel for schedule(static) if (ntile > 1)
    for (int q = 0; q < ntile; q++) {
        const long r0 = (long)q * rows;
        const int m = n - r0 < rows ? (int)(n - r0) : rows;
        if (Z) {   /* lin0 = P0 + Z W0z^T (W0z = W0[:, l:]) */
            const int l = M->cfg.latent, W1 = M->dims[1];
            for (int k = 0; P0 && k < m; k++)   /* the rows' source part */
                memcpy(ws->xhat[0] + (r0 + k) * W1, P0 + (long)face[r0 + k] * W1,
                       (size_t)W1 * sizeof *P0);
            pn_nn_gemm(0, 1, m, W1, l, 1, Z + r0 * l, l, th + M->dec_w[0] + l, 2 * l, 1,
                       ws->xhat[0] + r0 * W1, W1);
        }
        for (int i = 0; i < M->n_lin - 1; i++) {
            const int a = M->dims[i + 1], b = M->dims[i + 2];
            pn_real *act = bufs[i & 1] + r0 * a, *xh = ws->xhat[i] + r0 * a;
            pn_groupnorm_relu_forward(act, xh, ws->rstd[i] + r0 * G, xh, th + M->gn_w[i],
                                      th + M->gn_b[i], NULL, 0, NULL, m, a, G, GN_EPS);
            pn_real *out = i + 1 == M->n_lin - 1 ? ws->o9 + r0 * 9 : ws->xhat[i + 1] + r0 * b;
            pn_linear_forward(out, act, th + M->dec_w[i + 1], th + M->dec_b[i + 1], m, a, b);
        }
        jacobians_of_output(ws->o9 + r0 * 9, ws->J + r0 * 9, m);
    }
}

/* The DiffusionNet decoder (variants.h) on the source, for the field [f, Z] (Z: nf x l per face,
 * or z_per_face = 0: one code z on every face, or NULL: zero): J (nf x 9) = I + D(field).  Keeps
 * its activations in ws->wsDec for pn_model_decoder_diffnet_backward.  rng: dropout stream (its dropout
 * is 0; NULL = eval). */
void pn_model_decoder_diffnet_forward(const pn_model *M, pn_model_ws *ws, const pn_model_mesh *src,
                                      const pn_real *f, const pn_real *Z, int z_per_face,
                                      pn_rng *rng) {
    const int l = M->cfg.latent;
    pn_vertex_area_sums(src->mesh, src->op->face_area, ws->dec_vw);
    pn_variant_decoder_input(src, ws->dec_vw, f, l, Z, z_per_face, l, ws->dec_x);
    pn_diffnet_forward(&M->dec_net, M->P.data, &ws->wsDec, ws->dec_x, &src->nn, rng, ws->o9);
    jacobians_of_output(ws->o9, ws->J, src->nn.nf);
}

/* From dJ (nf x 9) after pn_model_decoder_diffnet_forward with one code z: accumulates the network's
 * gradients, df (nf x l, ws->df) += dL/df, and writes dz (l, ws->dz) = dL/dz. */
void pn_model_decoder_diffnet_backward(pn_model *M, pn_model_ws *ws, const pn_model_mesh *src) {
    const int nv = src->nn.nv, nf = src->nn.nf, l = M->cfg.latent;
    for (long k = 0; k < 9L * nf; k++) ws->dec_do[k] = (pn_real)ws->dJ[k];  /* J = I + o */
    memset(ws->dec_dx, 0, (size_t)nv * 2 * l * sizeof *ws->dec_dx);
    pn_diffnet_backward(&M->dec_net, M->P.data, M->P.grad, &ws->wsDec, ws->dec_do, &src->nn,
                        ws->dec_dx);
    memset(ws->dz, 0, (size_t)l * sizeof *ws->dz);
    pn_variant_decoder_input_adjoint(src, ws->dec_vw, ws->dec_dx, l, l, ws->df, ws->dz);
}

/* From dJ (n x 9): accumulates the gradients of decoder layers 1 .. n_lin-1 and of the GroupNorms,
 * and returns d lin0 (n x W1, in a scratch buffer of ws) for the first layer's split backward. */
pn_real *pn_model_decoder_backward(pn_model *M, pn_model_ws *ws, int n) {
    const pn_real *th = M->P.data;
    pn_real *g = M->P.grad;
    pn_real *cur, *other, *act;
    decoder_buffers(M, ws, &cur, &other, &act);
    for (long k = 0; k < 9L * n; k++) cur[k] = (pn_real)ws->dJ[k];     /* J = I + o */
    for (int i = M->n_lin - 1; i >= 1; i--) {
        const int a = M->dims[i], b = M->dims[i + 1];
        pn_groupnorm_relu_output(act, ws->xhat[i - 1], th + M->gn_w[i - 1], th + M->gn_b[i - 1],
                                 NULL, 0, n, a);                        /* act_{i-1}, rebuilt */
        pn_linear_backward(NULL, g + M->dec_w[i], g + M->dec_b[i], cur, act, NULL, n, a, b);
        pn_nn_gemm(0, 0, n, a, b, 1, cur, b, th + M->dec_w[i], a, 0, other, a); /* d act */
        pn_groupnorm_relu_backward(other, g + M->gn_w[i - 1], g + M->gn_b[i - 1], other,
                                   ws->xhat[i - 1], ws->rstd[i - 1], th + M->gn_w[i - 1],
                                   th + M->gn_b[i - 1], NULL, 0, n, a,
                                   M->cfg.dec_groups);                  /* act = relu(GN(lin)) */
        pn_real *t = cur; cur = other; other = t;
    }
    return cur;
}

/* Exchanges the decoder's activation buffers with the zero-code pass's (zero_exact models). */
static void swap_zero_pass(const pn_model *M, pn_model_ws *ws) {
    for (int i = 0; i < M->n_lin - 1; i++) {
        pn_real *t = ws->xhat[i]; ws->xhat[i] = ws->xhat0[i]; ws->xhat0[i] = t;
        t = ws->rstd[i]; ws->rstd[i] = ws->rstd0[i]; ws->rstd0[i] = t;
    }
}

/* The zero-code pass of a step (zero_exact): o0 = D(f, 0) on every face from P0, with its
 * activations kept in xhat0/rstd0 for pn_model_zero_pass_backward; dJ0 = 0. */
void pn_model_zero_pass_forward(const pn_model *M, pn_model_ws *ws, int nf) {
    swap_zero_pass(M, ws);
    memcpy(ws->xhat[0], ws->P0, (size_t)nf * M->dims[1] * sizeof *ws->P0);
    pn_model_decoder_forward(M, ws, nf, NULL, NULL, NULL);
    memcpy(ws->o0, ws->o9, 9L * nf * sizeof *ws->o0);
    swap_zero_pass(M, ws);
    memset(ws->dJ0, 0, 9L * nf * sizeof *ws->dJ0);
}

/* The zero-code pass's backward from dJ0: the decoder's gradients, and dP0 += d lin0 (the code
 * part of layer 0 has no gradient: z = 0). */
void pn_model_zero_pass_backward(pn_model *M, pn_model_ws *ws, int nf) {
    const int W1 = M->dims[1];
    double *dJ = ws->dJ;
    swap_zero_pass(M, ws);
    ws->dJ = ws->dJ0;
    const pn_real *dlin0 = pn_model_decoder_backward(M, ws, nf);
    ws->dJ = dJ;
    swap_zero_pass(M, ws);
    for (long k = 0; k < (long)nf * W1; k++) ws->dP0[k] += dlin0[k];
}

