/* src/edit/session.c — an editing context opened from files (model, source mesh, cached
 * operators), target codes from files, masks from files, results written as PLY.
 * Shapes: see session.h.
 */
#include "edit/session.h"
#include "model/model_io.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void pn_edit_session_free(pn_edit_session *s) {
    if (!s) return;
    if (s->open) {
        pn_edit_free(&s->e);
        pn_operators_free(&s->op);
        pn_mesh_free(&s->X);
        pn_model_free(&s->M);
    }
    memset(s, 0, sizeof *s);
}

pn_status pn_edit_operators(const pn_model *M, const pn_mesh *m, int poisson,
                            const char *cache_dir, pn_operators *op) {
    pn_operators_opts oo;
    pn_operators_opts_default(&oo);
    oo.K = M->cfg.k_eig;
    oo.poisson = poisson;
    return pn_operators_load_or_build(op, m, &oo, cache_dir, NULL);
}

pn_status pn_edit_session_operators(const pn_edit_session *s, const pn_mesh *m, int poisson,
                                    pn_operators *op) {
    return pn_edit_operators(&s->M, m, poisson, s->cache[0] ? s->cache : NULL, op);
}

pn_status pn_edit_session_open(pn_edit_session *s, const char *model_path, const char *source_path,
                               const char *cache_dir) {
    return pn_edit_session_open_in(s, model_path, source_path, cache_dir, NULL);
}

/* Says on stderr what the mesh at path has that its user should know (duplicate faces,
 * non-manifold edges, isolated vertices, zero-area faces, vertices far out), unless PANDAS_QUIET
 * is set: the edit goes on (the operators tolerate them; an input they cannot take fails there
 * with its own message). */
static void mesh_warnings(const pn_mesh *m, const char *path) {
    char buf[320];
    if (getenv("PANDAS_QUIET") || pn_mesh_warning_text(m, buf, sizeof buf) <= 0) return;
    fprintf(stderr, "pandas: warning: %s: %s (pandas info mesh %s)\n", path, buf, path);
}

pn_status pn_edit_session_open_in(pn_edit_session *s, const char *model_path,
                                  const char *source_path, const char *cache_dir,
                                  const pn_frame_opts *fo) {
    memset(s, 0, sizeof *s);
    s->fo = fo ? *fo : (pn_frame_opts)PN_FRAME_OPTS_DEFAULT;
    pn_status st;
    if (!cache_dir) {
        if ((st = pn_operators_cache_dir_default(s->cache, sizeof s->cache)) != PN_OK) return st;
    } else {
        snprintf(s->cache, sizeof s->cache, "%s", cache_dir);
    }
    pn_ckpt_meta meta = {0};
    if ((st = pn_model_load(&s->M, model_path, &meta)) != PN_OK) return st;
    st = pn_model_frame_from_meta(&meta, model_path, &s->frame);
    pn_ckpt_meta_free(&meta);
    if (st == PN_OK && (st = pn_mesh_read(&s->X, source_path)) == PN_OK) {
        mesh_warnings(&s->X, source_path);
        pn_frame_to_model(&s->X, &s->fo);
        if ((st = pn_model_frame_check(&s->frame, &s->X, source_path, &s->fo, 1)) != PN_OK)
            pn_mesh_free(&s->X);
    }
    if (st != PN_OK) {
        pn_model_free(&s->M);
        return st;
    }
    if ((st = pn_edit_session_operators(s, &s->X, 1, &s->op)) != PN_OK) {
        pn_error_prefix("%s: ", source_path);
        pn_mesh_free(&s->X);
        pn_model_free(&s->M);
        return st;
    }
    if ((st = pn_edit_init(&s->e, &s->M, &s->X, &s->op)) != PN_OK) {
        pn_error_prefix("%s: ", source_path);
        pn_operators_free(&s->op);
        pn_mesh_free(&s->X);
        pn_model_free(&s->M);
        return st;
    }
    s->open = 1;
    return PN_OK;
}

pn_status pn_edit_session_code(pn_edit_session *s, const char *target_path, pn_real *z) {
    pn_mesh Y;
    pn_operators op;
    pn_status st = pn_mesh_read(&Y, target_path);
    if (st != PN_OK) return st;
    mesh_warnings(&Y, target_path);
    pn_frame_to_model(&Y, &s->fo);
    if ((st = pn_model_frame_check(&s->frame, &Y, target_path, &s->fo, 0)) != PN_OK) {
        pn_mesh_free(&Y);
        return st;
    }
    if ((st = pn_edit_session_operators(s, &Y, 0, &op)) == PN_OK) {
        st = pn_edit_code(&s->e, &Y, &op, z);
        pn_operators_free(&op);
    }
    if (st != PN_OK) pn_error_prefix("%s: ", target_path);
    pn_mesh_free(&Y);
    return st;
}

pn_status pn_edit_mask_load(const pn_mesh *X, const char *path, int vertex, pn_mask_rule rule,
                            double soft_width, double *m) {
    pn_status st = pn_mask_read(path, X, vertex, rule, NULL, 16, m);
    if (st != PN_OK) return st;
    if ((st = pn_mask_check(m, X->nf, path, 0)) != PN_OK) return st;
    if (soft_width > 0) st = pn_mask_soften(X, m, soft_width, m);
    return st;
}

pn_status pn_edit_session_mask(const pn_edit_session *s, const char *path, int vertex,
                               pn_mask_rule rule, double soft_width, double *m) {
    return pn_edit_mask_load(&s->X, path, vertex, rule, soft_width, m);
}

void pn_edit_mask_colors(const pn_mesh *X, const double *m, uint8_t *rgb) {
    static const double base[3] = {205, 200, 190}, on[3] = {213, 94, 0};
    /* rgb[3v] first holds the largest weight of v's faces, quantised to 0..255 */
    for (int v = 0; v < X->nv; v++) rgb[3 * v] = 0;
    if (m)
        for (int t = 0; t < X->nf; t++) {
            double x = m[t] < 0 ? 0 : m[t] > 1 ? 1 : m[t];
            uint8_t q = (uint8_t)(255 * x + 0.5);
            for (int c = 0; c < 3; c++) {
                int v = X->F[3 * t + c];
                if (q > rgb[3 * v]) rgb[3 * v] = q;
            }
        }
    for (int v = 0; v < X->nv; v++) {
        double a = rgb[3 * v] / 255.0;
        for (int c = 0; c < 3; c++) rgb[3 * v + c] = (uint8_t)(base[c] + a * (on[c] - base[c]) + 0.5);
    }
}

pn_status pn_edit_session_write(const pn_edit_session *s, const double *V, const double *m,
                                const char *path) {
    if (s->fo.scale == 1.0 && !s->fo.up_z) return pn_edit_write_result(&s->X, V, m, path);
    double *W = pn_malloc_array((size_t)s->X.nv * 3, sizeof *W);   /* back in the input's frame */
    if (!W) return PN_FAIL(PN_ERR_NOMEM, "out of memory");
    memcpy(W, V, (size_t)s->X.nv * 3 * sizeof *W);
    pn_frame_to_input(W, s->X.nv, &s->fo);
    pn_status st = pn_edit_write_result(&s->X, W, m, path);
    pn_free(W);
    return st;
}

pn_status pn_edit_write_result(const pn_mesh *X, const double *V, const double *m,
                               const char *path) {
    pn_mesh out = *X;   /* shallow: same faces, new positions */
    out.V = (double *)V;
    out.vcolor = NULL;
    uint8_t *rgb = NULL;
    if (m) {
        rgb = pn_malloc_array((size_t)X->nv * 3, 1);
        if (!rgb) return PN_ERR_NOMEM;
        pn_edit_mask_colors(X, m, rgb);
    }
    pn_status st = pn_mesh_write(&out, path, rgb, NULL);
    pn_free(rgb);
    return st;
}
