/* src/api/api_core.c — version, status and errors, threads, meshes (include/pandas.h). */
#include "api/api.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

const char *pandas_version(void) { return PANDAS_VERSION_STRING; }
const char *pandas_status_string(pandas_status s) { return pn_status_str((pn_status)s); }
const char *pandas_last_error(void) { return pn_last_error(); }
void pandas_set_threads(int n) { pn_set_threads(n); }

pandas_status api_null(const char *fn, const char *what) {
    return api_status(PN_FAIL(PN_ERR_INVALID, "%s: %s is NULL", fn, what));
}

/* ---- meshes ------------------------------------------------------------------------------- */

static pandas_status mesh_wrap(pn_mesh *m, pandas_mesh **out) {
    pandas_mesh *h = pn_calloc(1, sizeof *h);
    if (!h) {
        pn_mesh_free(m);
        return PANDAS_ERR_NOMEM;
    }
    h->m = *m;
    *out = h;
    return PANDAS_OK;
}

pandas_status pandas_mesh_read(const char *path, pandas_mesh **out) {
    API_NEED(out, "pandas_mesh_read");
    *out = NULL;
    API_NEED(path, "pandas_mesh_read");
    pn_mesh m;
    pn_status s = pn_mesh_read(&m, path);
    return s != PN_OK ? api_status(s) : mesh_wrap(&m, out);
}

pandas_status pandas_mesh_new(int nv, int nf, const double *V, const int32_t *F,
                              pandas_mesh **out) {
    API_NEED(out, "pandas_mesh_new");
    *out = NULL;
    API_NEED(V, "pandas_mesh_new");
    API_NEED(F, "pandas_mesh_new");
    if (nv < 1 || nf < 1)
        return api_status(PN_FAIL(PN_ERR_INVALID, "pandas_mesh_new: %d vertices and %d faces "
                                  "(at least one of each needed)", nv, nf));
    pn_mesh m = {0};
    pn_status s = pn_mesh_alloc(&m, nv, nf, 0);
    if (s != PN_OK) return api_status(s);
    memcpy(m.V, V, sizeof(double) * 3 * (size_t)nv);
    memcpy(m.F, F, sizeof(int32_t) * 3 * (size_t)nf);
    if (pn_mesh_validate(&m, "pandas_mesh_new") != PN_OK) {   /* arguments, not a file */
        pn_mesh_free(&m);
        return PANDAS_ERR_INVALID;
    }
    return mesh_wrap(&m, out);
}

void pandas_mesh_free(pandas_mesh *m) {
    if (!m) return;
    pn_mesh_free(&m->m);
    pn_free(m);
}

int pandas_mesh_nv(const pandas_mesh *m) { return m ? m->m.nv : 0; }
int pandas_mesh_nf(const pandas_mesh *m) { return m ? m->m.nf : 0; }
const double *pandas_mesh_vertices(const pandas_mesh *m) { return m ? m->m.V : NULL; }
const int32_t *pandas_mesh_faces(const pandas_mesh *m) { return m ? m->m.F : NULL; }

pandas_status pandas_mesh_set_vertices(pandas_mesh *m, const double *V) {
    API_NEED(m, "pandas_mesh_set_vertices");
    API_NEED(V, "pandas_mesh_set_vertices");
    for (long i = 0; i < 3L * m->m.nv; i++)
        if (!isfinite(V[i]))
            return api_status(PN_FAIL(PN_ERR_INVALID, "pandas_mesh_set_vertices: vertex %ld: "
                                      "coordinate %c is not finite", i / 3, "xyz"[i % 3]));
    memcpy(m->m.V, V, sizeof(double) * 3 * (size_t)m->m.nv);
    return PANDAS_OK;
}

pandas_status pandas_mesh_write(const pandas_mesh *m, const char *path, const uint8_t *vcolor) {
    API_NEED(m, "pandas_mesh_write");
    API_NEED(path, "pandas_mesh_write");
    return api_status(pn_mesh_write(&m->m, path, vcolor, NULL));
}

pandas_status pandas_mesh_prepare(const pandas_mesh *m, int k_eig, const char *cache_dir,
                                  int *loaded) {
    API_NEED(m, "pandas_mesh_prepare");
    char buf[API_CACHE_MAX];
    pn_status s = PN_OK;
    if (cache_dir && !cache_dir[0])
        return api_status(PN_FAIL(PN_ERR_INVALID, "pandas_mesh_prepare: an empty cache folder "
                                  "keeps nothing (pass NULL for the default folder)"));
    if (!cache_dir && (s = pn_operators_cache_dir_default(buf, sizeof buf)) != PN_OK)
        return api_status(s);
    pn_operators_opts oo;
    pn_operators_opts_default(&oo);
    oo.K = k_eig;
    pn_operators op;
    int got = 0;
    s = pn_operators_load_or_build(&op, &m->m, &oo, cache_dir ? cache_dir : buf, &got);
    if (s == PN_OK) pn_operators_free(&op);
    if (loaded) *loaded = s == PN_OK && got;
    return api_status(s);
}
