/* src/model/model_decode.c — inference with a trained model: source encodings, target codes,
 * the decode of a per-face code field into Jacobians and vertices (model.h "inference").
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

/* ---- inference ------------------------------------------------------------------------------ */

void pn_model_source_free(pn_model_source *s) {
    if (!s) return;
    pn_free(s->f);
    pn_free(s->zX);
    pn_free(s->J0);
    pn_free(s->P0);
    memset(s, 0, sizeof *s);
}

pn_status pn_model_encode_source(const pn_model *M, pn_model_ws *ws, const pn_model_mesh *src,
                                 pn_model_source *out) {
    pn_status s;
    memset(out, 0, sizeof *out);
    if ((s = pn_model_ws_reserve(ws, M, src)) != PN_OK) return s;
    const int nf = src->nn.nf, l = M->cfg.latent;
    out->nf = nf;
    out->l = out->r = l;
    out->f = pn_malloc_array((size_t)nf * l, sizeof *out->f);
    out->zX = pn_malloc_array((size_t)l, sizeof *out->zX);
    out->J0 = pn_malloc_array((size_t)nf * 9, sizeof *out->J0);
    const int dnet = M->cfg.decoder == PN_DECODER_DIFFUSIONNET;
    out->W = dnet ? 0 : M->dims[1];   /* the DiffusionNet decoder has no per-face first layer */
    out->P0 = dnet ? NULL : pn_malloc_array((size_t)nf * out->W, sizeof *out->P0);
    if (!out->f || !out->zX || !out->J0 || (!dnet && !out->P0)) {
        pn_model_source_free(out);
        return PN_ERR_NOMEM;
    }
    if (M->cfg.features == PN_FEATURES_GEOMETRY) pn_variant_geometry_features(src, out->f, l);
    else pn_diffnet_forward(&M->enc, M->P.data, &ws->wsF, src->x, &src->nn, NULL, out->f);
    pn_diffnet_forward(&M->enc_def, M->P.data, &ws->wsDX, src->x, &src->nn, NULL, out->zX);
    if (!pn_model_all_finite(out->f, (long)nf * l) || !pn_model_all_finite(out->zX, l)) {
        pn_model_source_free(out);
        return PN_FAIL(PN_ERR_NUMERIC, "model: non-finite source encoding");
    }
    if (dnet) {
        pn_model_decoder_diffnet_forward(M, ws, src, out->f, NULL, 0, NULL);    /* J0 = I + D(f, 0) */
    } else {
        pn_model_decoder_first_source(M, out->f, nf, out->P0);                  /* P0 = f W0f^T + b0 */
        memcpy(ws->xhat[0], out->P0, (size_t)nf * out->W * sizeof *out->P0);
        pn_model_decoder_forward(M, ws, nf, NULL, NULL, NULL);                   /* J0 = I + D(f, 0) */
    }
    memcpy(out->J0, ws->J, 9L * nf * sizeof *out->J0);
    return PN_OK;
}

pn_status pn_model_encode_code(const pn_model *M, pn_model_ws *ws, const pn_model_source *s,
                               const pn_model_mesh *tgt, pn_real *z) {
    pn_status st = pn_diffnet_ws_reserve(&ws->wsDY, &M->enc_def, tgt->nn.nv, tgt->nn.nf,
                                         tgt->nn.K);
    if (st != PN_OK) return st;
    pn_diffnet_forward(&M->enc_def, M->P.data, &ws->wsDY, tgt->x, &tgt->nn, NULL, z);
    pn_model_code_from_encodings(z, s->zX, s->r, M->cfg.code_scale);   /* z = g (Enc_D(Y) - zX) */
    if (!pn_model_all_finite(z, s->r)) return PN_FAIL(PN_ERR_NUMERIC, "model: non-finite target code");
    return PN_OK;
}

/* J (nf x 9) = the DiffusionNet decoder's Jacobians: not per-face, so it runs on every face (J0
 * when the whole code field is zero). */
static void jacobians_diffnet(const pn_model *M, pn_model_ws *ws, const pn_model_mesh *src,
                              const pn_model_source *s, const pn_real *Z, double *J) {
    const int nf = src->nn.nf;
    int nz = !s->J0;
    for (long k = 0; k < (long)nf * s->l && !nz; k++) nz = Z[k] != 0;
    if (nz) {
        pn_model_decoder_diffnet_forward(M, ws, src, s->f, Z, 1, NULL);
        memcpy(J, ws->J, 9L * nf * sizeof *J);
    } else {
        memcpy(J, s->J0, 9L * nf * sizeof *J);
    }
}

pn_status pn_model_field_jacobians(const pn_model *M, pn_model_ws *ws, const pn_model_mesh *src,
                                   const pn_model_source *s, const pn_real *Z, double *J) {
    pn_status st;
    if ((st = pn_model_ws_reserve(ws, M, src)) != PN_OK) return st;
    const int nf = src->nn.nf, l = s->l;
    PN_ASSERT(s->nf == nf);
    if (M->cfg.decoder == PN_DECODER_DIFFUSIONNET) {
        jacobians_diffnet(M, ws, src, s, Z, J);
        return PN_OK;
    }
    /* the decoder on the faces with a non-zero code only (gathered in order), J0 elsewhere:
     * lin0 = P0_t + Z_t W0z^T on those faces */
    PN_ASSERT(s->P0 && s->W == M->dims[1]);
    int *act = ws->active, na = 0;
    for (int t = 0; t < nf; t++) {
        const pn_real *z = Z + (long)t * l;
        int nz = !s->J0;
        for (int c = 0; c < l && !nz; c++) nz = z[c] != 0;
        if (!nz) continue;
        memcpy(ws->field + (long)na * l, z, (size_t)l * sizeof(pn_real));
        act[na++] = t;   /* (its P0 row: copied by pn_model_decoder_forward) */
    }
    if (M->cfg.zero_exact) {   /* J = I + D(f, Z) - D(f, 0): the identity where Z_t = 0 */
        for (long k = 0; k < 9L * nf; k++) J[k] = (k % 9) % 4 == 0 ? 1.0 : 0.0;
    } else if (s->J0) {
        memcpy(J, s->J0, 9L * nf * sizeof *J);
    }
    if (na > 0) {
        pn_model_decoder_forward(M, ws, na, ws->field, s->P0, act);   /* lin0 = P0 + Z W0z^T, layers */
        for (int q = 0; q < na; q++) memcpy(J + 9L * act[q], ws->J + 9L * q, 9 * sizeof *J);
        if (M->cfg.zero_exact)   /* (J0 = I + D(f, 0) in double, as ws->J) */
            for (int q = 0; q < na; q++)
                for (int k = 0; k < 9; k++)
                    J[9L * act[q] + k] -= s->J0[9L * act[q] + k] - ((k % 4) == 0 ? 1.0 : 0.0);
    }
    return PN_OK;
}

pn_status pn_model_vertices_from_jacobians(const pn_model *M, pn_model_ws *ws,
                                           const pn_model_mesh *src, const double *J,
                                           const double *w, double *V) {
    pn_status st;
    if ((st = pn_model_ws_reserve(ws, M, src)) != PN_OK) return st;
    const int nv = src->nn.nv;
    if ((st = pn_variant_solve(M, src, J, ws->U)) != PN_OK) return st;
    memcpy(V, ws->U, 3L * nv * sizeof *V);
    pn_poisson_anchor(&src->op->poisson, src->mesh->V, w, V, ws->cacc);   /* 8 ncomp <= 6 nv */
    return PN_OK;
}

pn_status pn_model_decode(const pn_model *M, pn_model_ws *ws, const pn_model_mesh *src,
                          const pn_model_source *s, const pn_real *Z, const double *w, double *V,
                          double *J_out) {
    pn_status st;
    if ((st = pn_model_ws_reserve(ws, M, src)) != PN_OK) return st;
    double *J = ws->Jfield;   /* the full field of Jacobians */
    if ((st = pn_model_field_jacobians(M, ws, src, s, Z, J)) != PN_OK) return st;
    if (J_out) memcpy(J_out, J, 9L * src->nn.nf * sizeof *J_out);
    return pn_model_vertices_from_jacobians(M, ws, src, J, w, V);
}

