/* src/model/model_io.c — pn_model_config <-> checkpoint metadata; load / save a model. */
#include "model/model_io.h"
#include "model/variants.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

typedef enum { F_INT, F_DBL, F_AGG, F_LOSS, F_FEAT, F_DEC, F_ENC } ftype;
/* optional: a key older checkpoints lack; missing means the paper's default */
typedef struct { const char *key; ftype type; size_t off; int optional; } field;
#define FLD(name, t) {"config." #name, t, offsetof(pn_model_config, name), 0}
#define OPT(name, t) {"config." #name, t, offsetof(pn_model_config, name), 1}
static const field fields[] = {
    FLD(input_normals, F_INT), FLD(width, F_INT),       FLD(n_block, F_INT),
    FLD(k_eig, F_INT),         FLD(latent, F_INT),      FLD(aggregation, F_AGG),
    FLD(spectral_s, F_INT),    FLD(dec_width, F_INT),   FLD(dec_layers, F_INT),
    FLD(dec_groups, F_INT),    FLD(dropout, F_DBL),     FLD(normal_loss, F_DBL),
    FLD(loss, F_LOSS),         OPT(features, F_FEAT),   OPT(decoder, F_DEC),
    OPT(arap_loss, F_DBL),     OPT(encoder, F_ENC),     OPT(zero_exact, F_INT),
    OPT(code_scale, F_DBL),
};
#undef OPT
#undef FLD
static const int n_fields = (int)(sizeof fields / sizeof fields[0]);

pn_status pn_model_config_to_meta(const pn_model_config *c, pn_ckpt_meta *meta) {
    pn_status s = PN_OK;
    for (int i = 0; i < n_fields && s == PN_OK; i++) {
        const char *p = (const char *)c + fields[i].off;
        /* a key newer than the paper's model is written only when it is not the default, so
         * that checkpoints of the paper's configuration keep their bytes */
        if (fields[i].off == offsetof(pn_model_config, zero_exact) && !c->zero_exact) continue;
        if (fields[i].off == offsetof(pn_model_config, code_scale) && c->code_scale == 1) continue;
        switch (fields[i].type) {
        case F_INT: s = pn_ckpt_meta_set_int(meta, fields[i].key, *(const int *)p); break;
        case F_DBL: s = pn_ckpt_meta_set_double(meta, fields[i].key, *(const double *)p); break;
        case F_AGG:
            s = pn_ckpt_meta_set(meta, fields[i].key,
                                 *(const pn_aggregation *)p == PN_AGG_SPECTRAL ? "spectral" : "mean");
            break;
        case F_LOSS:
            s = pn_ckpt_meta_set(meta, fields[i].key,
                                 *(const pn_loss_kind *)p == PN_LOSS_MSE_VERTEX ? "mse-vertex"
                                                                                 : "mse-coord");
            break;
        case F_FEAT:
            s = pn_ckpt_meta_set(meta, fields[i].key, pn_features_name(*(const pn_features_kind *)p));
            break;
        case F_DEC:
            s = pn_ckpt_meta_set(meta, fields[i].key, pn_decoder_name(*(const pn_decoder_kind *)p));
            break;
        case F_ENC:
            s = pn_ckpt_meta_set(meta, fields[i].key, pn_encoder_name(*(const pn_encoder_kind *)p));
            break;
        }
    }
    return s;
}

pn_status pn_model_config_from_meta(pn_model_config *c, const pn_ckpt_meta *meta,
                                    const char *path) {
    *c = pn_model_config_default();
    for (int i = 0; i < n_fields; i++) {
        const char *v = pn_ckpt_meta_get(meta, fields[i].key);
        char *p = (char *)c + fields[i].off, *end;
        if (!v && fields[i].optional) continue;
        if (!v)
            return PN_FAIL(PN_ERR_FORMAT, "%s: not a PaNDaS checkpoint (metadata lacks '%s')", path,
                           fields[i].key);
        errno = 0;
        switch (fields[i].type) {
        case F_INT: {
            long x = strtol(v, &end, 10);
            if (errno || *end || end == v || x < -1000000 || x > 1000000) goto bad;
            *(int *)p = (int)x;
            break;
        }
        case F_DBL: {
            double x = strtod(v, &end);
            if (errno || *end || end == v) goto bad;
            *(double *)p = x;
            break;
        }
        case F_AGG:
            if (!strcmp(v, "spectral")) *(pn_aggregation *)p = PN_AGG_SPECTRAL;
            else if (!strcmp(v, "mean")) *(pn_aggregation *)p = PN_AGG_MEAN;
            else goto bad;
            break;
        case F_LOSS:
            if (!strcmp(v, "mse-vertex")) *(pn_loss_kind *)p = PN_LOSS_MSE_VERTEX;
            else if (!strcmp(v, "mse-coord")) *(pn_loss_kind *)p = PN_LOSS_MSE_COORD;
            else goto bad;
            break;
        case F_FEAT:
            if (!strcmp(v, "learned")) *(pn_features_kind *)p = PN_FEATURES_LEARNED;
            else if (!strcmp(v, "geometry")) *(pn_features_kind *)p = PN_FEATURES_GEOMETRY;
            else goto bad;
            break;
        case F_DEC:
            if (!strcmp(v, "jacobians")) *(pn_decoder_kind *)p = PN_DECODER_JACOBIANS;
            else if (!strcmp(v, "displacements")) *(pn_decoder_kind *)p = PN_DECODER_DISPLACEMENTS;
            else if (!strcmp(v, "diffusionnet")) *(pn_decoder_kind *)p = PN_DECODER_DIFFUSIONNET;
            else goto bad;
            break;
        case F_ENC:
            if (!strcmp(v, "diffusionnet")) *(pn_encoder_kind *)p = PN_ENCODER_DIFFUSIONNET;
            else if (!strcmp(v, "mlp")) *(pn_encoder_kind *)p = PN_ENCODER_MLP;
            else goto bad;
            break;
        }
        continue;
    bad:
        return PN_FAIL(PN_ERR_FORMAT, "%s: metadata '%s' has the bad value '%s'", path,
                       fields[i].key, v);
    }
    pn_status s = pn_model_config_check(c);
    if (s != PN_OK) pn_error_prefix("%s: ", path);
    return s;
}

#ifndef PN_MODELS_DIR
#define PN_MODELS_DIR "/usr/local/share/pandas/models"
#endif

static int file_exists(const char *path) {
    struct stat st;
    return stat(path, &st) == 0 && S_ISREG(st.st_mode);
}

pn_status pn_model_resolve(const char *name, char *buf, size_t n) {
    size_t len = strlen(name);
    const char *ext = ".safetensors";
    if (file_exists(name) || strchr(name, '/') ||
        (len >= strlen(ext) && !strcmp(name + len - strlen(ext), ext)) || !len) {
        if (len + 1 > n) return PN_FAIL(PN_ERR_INVALID, "%s: path too long", name);
        memcpy(buf, name, len + 1);
        return PN_OK;
    }
    const char *env = getenv("PANDAS_MODELS");
    const char *dirs[3] = {env && *env ? env : NULL, PN_MODELS_DIR, NULL};
#ifdef PN_SOURCE_DIR
    dirs[2] = PN_SOURCE_DIR "/models";
#endif
    for (int i = 0; i < 3; i++) {
        if (!dirs[i]) continue;
        int k = snprintf(buf, n, "%s/%s%s", dirs[i], name, ext);
        if (k < 0 || (size_t)k >= n) return PN_FAIL(PN_ERR_INVALID, "%s: path too long", dirs[i]);
        if (file_exists(buf)) return PN_OK;
    }
    return PN_FAIL(PN_ERR_IO, PN_PARAM("model") " %s: no such file, and no shipped model %s%s in "
                   "$PANDAS_MODELS (%s), %s or %s", name, name, ext, env && *env ? env : "unset",
                   PN_MODELS_DIR, dirs[2] ? dirs[2] : "(no source tree)");
}

pn_status pn_model_load(pn_model *M, const char *name, pn_ckpt_meta *meta_out) {
    pn_ckpt_meta meta = {0};
    pn_model_config cfg;
    pn_status s;
    char path[4096];
    memset(M, 0, sizeof *M);
    if (meta_out) memset(meta_out, 0, sizeof *meta_out);
    if ((s = pn_model_resolve(name, path, sizeof path)) != PN_OK) return s;
    if ((s = pn_checkpoint_read_meta(path, &meta)) != PN_OK) return s;
    if ((s = pn_model_config_from_meta(&cfg, &meta, path)) != PN_OK) goto done;
    /* every parameter takes at least 4 bytes (F32) of the file: metadata that describes a
     * bigger model is refused before allocating for it */
    struct stat st;
    memset(&st, 0, sizeof st);
    long max_params = stat(path, &st) == 0 ? (long)(st.st_size / 4) : 0;
    if ((s = pn_model_init_at_most(M, &cfg, 0, max_params)) != PN_OK) {
        if (s == PN_ERR_FORMAT)
            pn_error_prefix("%s: the metadata does not match the file (%lld bytes): ", path,
                            (long long)st.st_size);
        goto done;
    }
    if ((s = pn_checkpoint_read(path, &M->P, NULL)) != PN_OK) { pn_model_free(M); goto done; }
    for (int i = 0; i < M->P.n; i++) {   /* NaN weights are the file's fault, not a mesh's */
        const pn_param_tensor *t = &M->P.t[i];
        long bad = 0;
        for (long k = 0; k < t->numel; k++) bad += !isfinite((double)M->P.data[t->offset + k]);
        if (bad) {
            s = PN_FAIL(PN_ERR_FORMAT, "%s: tensor %s holds %ld non-finite values (NaN or Inf) of "
                        "%ld: the model is corrupt (or saved from a diverged training)", path,
                        t->name, bad, t->numel);
            pn_model_free(M);
            goto done;
        }
    }
    pn_model_clamp_diffusion_times(M);   /* a file may hold times below the bound (model.h) */
done:
    if (s == PN_OK && meta_out) *meta_out = meta;
    else pn_ckpt_meta_free(&meta);
    return s;
}

pn_status pn_model_save(const pn_model *M, const char *path, const pn_ckpt_meta *meta) {
    return pn_checkpoint_write(path, &M->P, meta);
}
