/* src/model/variants.h — the ablation variants of the PaNDaS model (pn_model_config.features,
 * .decoder, .arap_loss), as kernels that model.c calls at its function boundaries.  Each
 * backward is derived in docs/math.md ("Model variants") and checked by finite differences in
 * the double build (tests/test_model.c, model/gradient_check_*).
 *
 * Shape legend: nv, nf of the source; l = latent; J nf x 9 (row-major 3x3 per face, rows = output
 * coordinates); U nv x 3.
 */
#ifndef PN_MODEL_VARIANTS_H
#define PN_MODEL_VARIANTS_H

#include "model/model.h"

/* Number of fixed geometry features per face of the global-code variant. */
#define PN_GEOMETRY_FEATURES 7

/* Fixed per-face features of X (global-code variant), written into f (nf x l; l >= 7): the face
 * centroid relative to X's area-weighted centroid divided by X's RMS radius (3), the unit face
 * normal (3), the face area divided by the mean face area (1), then zeros.  The zero columns meet
 * decoder weights that never receive a gradient, so the decoder sees exactly 7 + r inputs. */
void pn_variant_geometry_features(const pn_model_mesh *src, pn_real *f, int l);

/* Vertex positions from the decoder output, by the configured decoder (D = J - I):
 *   jacobians      U = Poisson(J)                         (geom/poisson.h, centred)
 *   (diffusionnet: Jacobians, solved like jacobians)
 *   displacements  U = centre(X + delta), delta_v = sum_{t ni v} A_t D_t[corner of v] /
 *                  sum_{t ni v} A_t, where D_t's row k (3 numbers) is the displacement of the
 *                  face's corner k; centred per connected component like the Poisson output.
 * Errors: those of pn_poisson_solve. */
pn_status pn_variant_solve(const pn_model *M, const pn_model_mesh *src, const double *J, double *U);
/* dJ (nf x 9) += the adjoint of pn_variant_solve applied to dU (nv x 3). */
pn_status pn_variant_solve_adjoint(const pn_model *M, const pn_model_mesh *src, const double *dU,
                                   double *dJ);

/* DiffusionNet decoder (`--decoder diffusionnet`): the network that replaces the per-face MLP.
 * A DiffusionNet on X (nn/diffnet.h), C_in = l + r, C_width = dec_width, n_block = dec_layers,
 * C_out = 9, gradient rotations on, dropout 0 (the MLP decoder has none), outputs at faces (the
 * mean of each face's 3 corners), never pointwise (the --encoder choice is about the encoders).
 * Its tensors are decoder.first_lin.*, decoder.block_<i>.*, decoder.last_lin.* (last_lin zeroed
 * at init, so an untrained model returns X like the MLP decoder). */
pn_diffnet_config pn_variant_decoder_diffnet_config(const pn_model_config *c);

/* w (nv, written) = W_v = sum of the areas of each vertex's faces (1 for a vertex without area). */
void pn_vertex_area_sums(const pn_mesh *X, const double *area, double *w);

/* The DiffusionNet decoder's per-vertex input: the area-weighted mean, over the faces around each
 * vertex, of the per-face field [f_t, Z_t],
 *   x_v = (1 / W_v) sum_{t ni v} A_t [f_t, Z_t]     (w: W_v from pn_vertex_area_sums, nv),
 * written into x (nv x (l + r)).  f: nf x l.  Z: nf x r per-face codes, or (z_per_face = 0) one
 * r-vector z on every face (training), or NULL for the zero code. */
void pn_variant_decoder_input(const pn_model_mesh *src, const double *w, const pn_real *f, int l,
                              const pn_real *Z, int z_per_face, int r, pn_real *x);
/* Adjoint of pn_variant_decoder_input for a code z shared by all faces: from dx (nv x (l + r))
 * accumulates df (nf x l) += dL/df and dz (r) += dL/dz. */
void pn_variant_decoder_input_adjoint(const pn_model_mesh *src, const double *w, const pn_real *dx,
                                      int l, int r, pn_real *df, pn_real *dz);

/* ARAP term (1/nf) sum_t |A_t - Q_t|_F^2 with A_t = J_t [b1_t b2_t] (3 x 2, the face basis of X)
 * and Q_t = A_t (A_t^T A_t)^{-1/2} the closest matrix with orthonormal columns, which equals
 * (1/nf) sum_t sum_i (sigma_i - 1)^2 over the two singular values.  Adds weight * its gradient
 * 2 (A_t - Q_t) [b1 b2]^T / nf to dJ (dJ NULL: value only).  Returns the term. */
double pn_variant_arap_term(const pn_operators *op, const double *J, double *dJ, double weight,
                            int nf);

/* "learned"/"geometry", "jacobians"/"displacements"/"diffusionnet" (metadata values and option
 * names). */
const char *pn_features_name(pn_features_kind k);
const char *pn_decoder_name(pn_decoder_kind k);
const char *pn_encoder_name(pn_encoder_kind k);   /* "diffusionnet" / "mlp" */

#endif
