/* src/nn/diffnet_meta.c — a DiffusionNet configuration as checkpoint metadata and back
 * (diffnet.h: pn_diffnet_config_to_meta, pn_diffnet_config_from_meta, pn_outputs_at_name).
 */
#include "nn/diffnet.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static const char *const outputs_names[4] = {"vertices", "faces", "global_mean", "spectral"};

const char *pn_outputs_at_name(pn_outputs_at at) {
    return at >= 0 && at <= PN_OUTPUTS_AT_SPECTRAL ? outputs_names[at] : "?";
}

pn_status pn_diffnet_config_to_meta(const pn_diffnet_config *cfg, const char *prefix,
                                    pn_ckpt_meta *meta) {
    char k[160];
    pn_status s;
#define PUT_INT(name, v)                                                                           \
    do {                                                                                           \
        snprintf(k, sizeof k, "%s" name, prefix);                                                  \
        if ((s = pn_ckpt_meta_set_int(meta, k, (v))) != PN_OK) return s;                           \
    } while (0)
    PUT_INT("C_in", cfg->C_in);
    PUT_INT("C_width", cfg->C_width);
    PUT_INT("C_out", cfg->C_out);
    PUT_INT("n_block", cfg->n_block);
    PUT_INT("with_gradient_rotations", cfg->with_gradient_rotations ? 1 : 0);
    PUT_INT("spectral_s", cfg->spectral_s);
#undef PUT_INT
    snprintf(k, sizeof k, "%sdropout", prefix);
    if ((s = pn_ckpt_meta_set_double(meta, k, cfg->dropout_p)) != PN_OK) return s;
    snprintf(k, sizeof k, "%soutputs_at", prefix);
    return pn_ckpt_meta_set(meta, k, pn_outputs_at_name(cfg->outputs_at));
}

static pn_status meta_num(const pn_ckpt_meta *m, const char *prefix, const char *name, double *v) {
    char k[160];
    snprintf(k, sizeof k, "%s%s", prefix, name);
    const char *s = pn_ckpt_meta_get(m, k);
    if (!s) return PN_FAIL(PN_ERR_FORMAT, "checkpoint metadata: %s missing", k);
    char *end;
    *v = strtod(s, &end);
    if (end == s || *end)
        return PN_FAIL(PN_ERR_FORMAT, "checkpoint metadata: %s = '%s' is not a number", k, s);
    return PN_OK;
}

pn_status pn_diffnet_config_from_meta(pn_diffnet_config *cfg, const char *prefix,
                                      const pn_ckpt_meta *meta) {
    double v[7];
    static const char *const keys[7] = {
        "C_in", "C_width", "C_out", "n_block", "with_gradient_rotations", "spectral_s", "dropout"};
    for (int i = 0; i < 7; i++) {
        pn_status s = meta_num(meta, prefix, keys[i], &v[i]);
        if (s != PN_OK) return s;
    }
    char k[160];
    snprintf(k, sizeof k, "%soutputs_at", prefix);
    const char *at = pn_ckpt_meta_get(meta, k);
    int a = -1;
    for (int i = 0; at && i < 4; i++)
        if (strcmp(at, outputs_names[i]) == 0) a = i;
    if (a < 0)
        return PN_FAIL(PN_ERR_FORMAT,
                       "checkpoint metadata: %s = '%s' is not one of "
                       "vertices, faces, global_mean, spectral",
                       k, at ? at : "(missing)");
    memset(cfg, 0, sizeof *cfg);
    cfg->C_in = (int)v[0];
    cfg->C_width = (int)v[1];
    cfg->C_out = (int)v[2];
    cfg->n_block = (int)v[3];
    cfg->with_gradient_rotations = v[4] != 0;
    cfg->spectral_s = (int)v[5];
    cfg->dropout_p = v[6];
    cfg->outputs_at = (pn_outputs_at)a;
    return PN_OK;
}
