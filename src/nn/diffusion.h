/* src/nn/diffusion.h — learned-time spectral diffusion (DiffusionNet LearnedTimeDiffusion).
 *
 *   S  = Phi^T (m . x)              K x C   (projection on the eigenbasis, mass-weighted)
 *   S' = exp(-lambda_k t_c) * S     K x C   (t clamped at >= 1e-8, as the reference does)
 *   y  = Phi S'                     nv x C
 * Backward (docs/math.md "Spectral diffusion"): dS' = Phi^T dy,  dx += diag(m) Phi (E . dS'),
 *   dt_c += sum_k dS'_kc * (-lambda_k) * S'_kc   (E = exp(-lambda t); the gradient flows to t as
 *   to the clamped value, which is what the reference's in-place clamp amounts to).
 * The forward and the backward read t as max(t, 1e-8) and never write it.
 * Shape legend: nv vertices, K eigenpairs, C channels.
 */
#ifndef PN_NN_DIFFUSION_H
#define PN_NN_DIFFUSION_H

#include "nn/nnops.h"

#define PN_DIFFUSION_TIME_MIN 1e-8

/* Overwrites t[c] with max(t[c], 1e-8), the reference's in-place projection.  The forward and
 * backward below only read t (as max(t, 1e-8)); the owner of the parameters applies this after
 * it changes them (model.h pn_model_clamp_diffusion_times: on init, load, each optimiser step). */
void pn_diffusion_clamp_times(pn_real *t, int C);

/* y: nv x C (overwritten, must not alias x).  spec: 2 x K x C saved for backward (S then S').
 * x: nv x C.  t: C (used as max(t, 1e-8)). */
void pn_diffusion_forward(pn_real *y, pn_real *spec, const pn_real *x, const pn_real *t,
                          const pn_nn_ops *ops, int C);
/* Accumulates dx (nv x C, may be NULL) and dt (C, may be NULL).  scratch: K x C. */
void pn_diffusion_backward(pn_real *dx, pn_real *dt, const pn_real *dy, const pn_real *spec,
                           const pn_real *t, const pn_nn_ops *ops, int C, pn_real *scratch);

#endif
