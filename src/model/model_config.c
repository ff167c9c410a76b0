/* src/model/model_config.c — the model's configuration: the defaults (the paper's model), the
 * public code's settings, and the range check (model.h).
 */
#include "model/model.h"
#include "model/variants.h"

#include <math.h>
#include <string.h>

pn_model_config pn_model_config_default(void) {
    pn_model_config c;
    memset(&c, 0, sizeof c);
    c.input_normals = 1;
    c.width = 128;
    c.n_block = 4;
    c.k_eig = 64;
    c.latent = 64;
    c.aggregation = PN_AGG_SPECTRAL;
    c.spectral_s = 4;
    c.dec_width = 128;
    c.dec_layers = 4;
    c.dec_groups = 4;
    c.dropout = 0.5;
    c.normal_loss = 1e-5;
    c.loss = PN_LOSS_MSE_VERTEX;
    c.code_scale = 1.0;
    return c;
}

pn_model_config pn_model_config_reference_code(void) {
    pn_model_config c = pn_model_config_default();
    c.input_normals = 0;
    c.aggregation = PN_AGG_MEAN;
    c.normal_loss = 0;
    c.loss = PN_LOSS_MSE_COORD;
    return c;
}

pn_status pn_model_config_check(const pn_model_config *c) {
#define NEED(cond, ...) if (!(cond)) return PN_FAIL(PN_ERR_INVALID, __VA_ARGS__)
    NEED(c->width >= 1 && c->width <= 4096, "model: width %d not in [1, 4096]", c->width);
    NEED(c->n_block >= 1 && c->n_block <= PN_DIFFNET_MAX_BLOCKS, "model: blocks %d not in [1, %d]",
         c->n_block, PN_DIFFNET_MAX_BLOCKS);
    NEED(c->latent >= 1 && c->latent <= 4096, "model: latent %d not in [1, 4096]", c->latent);
    NEED(c->k_eig >= 1, "model: k-eig %d must be >= 1", c->k_eig);
    NEED(c->aggregation == PN_AGG_SPECTRAL || c->aggregation == PN_AGG_MEAN,
         "model: unknown aggregation %d", (int)c->aggregation);
    NEED(c->aggregation != PN_AGG_SPECTRAL || (c->spectral_s >= 1 && c->spectral_s <= c->k_eig),
         "model: spectral s %d not in [1, k-eig = %d]", c->spectral_s, c->k_eig);
    NEED(c->dec_layers >= 1 && c->dec_layers < PN_MODEL_MAX_DEC, "model: decoder layers %d not in "
         "[1, %d]", c->dec_layers, PN_MODEL_MAX_DEC - 1);
    NEED(c->dec_groups >= 1 && c->dec_width % c->dec_groups == 0, "model: decoder width %d is not "
         "a multiple of its %d GroupNorm groups", c->dec_width, c->dec_groups);
    NEED(c->dropout >= 0 && c->dropout < 1, "model: dropout %g not in [0, 1)", c->dropout);
    NEED(c->normal_loss >= 0 && isfinite(c->normal_loss), "model: normal-loss weight %g must be "
         ">= 0", c->normal_loss);
    NEED(c->loss == PN_LOSS_MSE_VERTEX || c->loss == PN_LOSS_MSE_COORD, "model: unknown loss %d",
         (int)c->loss);
    NEED(c->features == PN_FEATURES_LEARNED || c->features == PN_FEATURES_GEOMETRY,
         "model: unknown features %d", (int)c->features);
    NEED(c->features != PN_FEATURES_GEOMETRY || c->latent >= PN_GEOMETRY_FEATURES,
         "model: geometry features need latent >= %d (got %d)", PN_GEOMETRY_FEATURES, c->latent);
    NEED(c->decoder == PN_DECODER_JACOBIANS || c->decoder == PN_DECODER_DISPLACEMENTS ||
         c->decoder == PN_DECODER_DIFFUSIONNET, "model: unknown decoder %d", (int)c->decoder);
    NEED(c->encoder == PN_ENCODER_DIFFUSIONNET || c->encoder == PN_ENCODER_MLP,
         "model: unknown encoder %d", (int)c->encoder);
    NEED(c->arap_loss >= 0 && isfinite(c->arap_loss), "model: ARAP-term weight %g must be >= 0",
         c->arap_loss);
    NEED(c->decoder != PN_DECODER_DISPLACEMENTS || (c->normal_loss == 0 && c->arap_loss == 0),
         "model: the displacement decoder has no Jacobians: it needs normal-loss 0 and arap-loss 0");
    NEED(c->code_scale > 0 && c->code_scale <= 1e6, "model: code_scale %g is not in (0, 1e6]",
         c->code_scale);
    NEED(c->zero_exact == 0 || c->zero_exact == 1, "model: zero_exact %d is not 0 or 1",
         c->zero_exact);
    NEED(!c->zero_exact || c->decoder == PN_DECODER_JACOBIANS,
         "model: the exact zero code needs the per-face Jacobian decoder (not %s)",
         pn_decoder_name(c->decoder));
#undef NEED
    return PN_OK;
}
