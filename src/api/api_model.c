/* src/api/api_model.c — models, sources and codes (include/pandas.h). */
#include "api/api.h"
#include "edit/session.h"
#include "model/model_io.h"

#include <stdio.h>
#include <string.h>

/* ---- models ------------------------------------------------------------------------------- */

/* The file of a model named in pandas_model_open: returned as it is, since pn_model_load
 * resolves shipped model names ("hand", "body") itself (pn_model_resolve, model/model_io.h). */
static const char *model_file(const char *path_or_name) { return path_or_name; }

pandas_status pandas_model_open(const char *path_or_name, pandas_model **out) {
    API_NEED(out, "pandas_model_open");
    *out = NULL;
    API_NEED(path_or_name, "pandas_model_open");
    pandas_model *h = pn_calloc(1, sizeof *h);
    if (!h) return PANDAS_ERR_NOMEM;
    pn_status s = pn_model_load(&h->M, model_file(path_or_name), NULL);
    if (s != PN_OK) {
        pn_free(h);
        return api_status(s);
    }
    *out = h;
    return PANDAS_OK;
}

void pandas_model_free(pandas_model *M) {
    if (!M) return;
    pn_model_free(&M->M);
    pn_free(M);
}

int pandas_model_latent(const pandas_model *M) { return M ? M->M.cfg.latent : 0; }
int pandas_model_k_eig(const pandas_model *M) { return M ? M->M.cfg.k_eig : 0; }

pandas_status pandas_model_set_cache(pandas_model *M, const char *cache_dir) {
    API_NEED(M, "pandas_model_set_cache");
    if (cache_dir && strlen(cache_dir) >= sizeof M->cache)
        return api_status(PN_FAIL(PN_ERR_INVALID, "pandas_model_set_cache: folder name of %zu "
                                  "bytes, at most %d", strlen(cache_dir), API_CACHE_MAX - 1));
    M->cache_mode = !cache_dir ? 0 : cache_dir[0] ? 1 : 2;
    snprintf(M->cache, sizeof M->cache, "%s", cache_dir ? cache_dir : "");
    return PANDAS_OK;
}

pn_status api_cache_dir(const pandas_model *M, char *buf, size_t n, const char **dir) {
    *dir = M->cache_mode == 1 ? M->cache : NULL;
    if (M->cache_mode != 0) return PN_OK;
    pn_status s = pn_operators_cache_dir_default(buf, n);
    if (s == PN_OK) *dir = buf;
    return s;
}

pn_status api_operators(const pandas_model *M, const pn_mesh *m, int poisson, pn_operators *op) {
    char buf[API_CACHE_MAX];
    const char *dir;
    pn_status s = api_cache_dir(M, buf, sizeof buf, &dir);
    return s != PN_OK ? s : pn_edit_operators(&M->M, m, poisson, dir, op);
}

/* ---- sources ------------------------------------------------------------------------------ */

pandas_status pandas_source_new(pandas_model *M, const pandas_mesh *X, pandas_source **out) {
    API_NEED(out, "pandas_source_new");
    *out = NULL;
    API_NEED(M, "pandas_source_new");
    API_NEED(X, "pandas_source_new");
    pandas_source *S = pn_calloc(1, sizeof *S);
    if (!S) return PANDAS_ERR_NOMEM;
    S->model = M;
    pn_status s = pn_mesh_copy(&S->X, &X->m);
    if (s == PN_OK && (s = api_operators(M, &S->X, 1, &S->op)) == PN_OK &&
        (s = pn_edit_init(&S->e, &M->M, &S->X, &S->op)) != PN_OK)
        pn_operators_free(&S->op);
    if (s != PN_OK) {
        pn_mesh_free(&S->X);
        pn_free(S);
        return api_status(s);
    }
    S->view.m = S->X;
    *out = S;
    return PANDAS_OK;
}

void pandas_source_free(pandas_source *S) {
    if (!S) return;
    pn_edit_free(&S->e);
    pn_operators_free(&S->op);
    pn_mesh_free(&S->X);
    pn_free(S);
}

const pandas_mesh *pandas_source_mesh(const pandas_source *S) { return S ? &S->view : NULL; }

pandas_status pandas_code(pandas_source *S, const pandas_mesh *Y, float *z) {
    API_NEED(S, "pandas_code");
    API_NEED(Y, "pandas_code");
    API_NEED(z, "pandas_code");
    pn_operators op;
    pn_status s = api_operators(S->model, &Y->m, 0, &op);
    if (s != PN_OK) return api_status(s);
    s = pn_edit_code(&S->e, &Y->m, &op, z);
    pn_operators_free(&op);
    return api_status(s);
}

pandas_status pandas_source_write(const pandas_source *S, const double *V, const double *mask,
                                  const char *path) {
    API_NEED(S, "pandas_source_write");
    API_NEED(V, "pandas_source_write");
    API_NEED(path, "pandas_source_write");
    return api_status(pn_edit_write_result(&S->X, V, mask, path));
}
