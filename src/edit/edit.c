/* src/edit/edit.c — the editing context (cached source encodings, D(f, 0)), decoding (the masked
 * parts in their frame) and the operations over the context's field (edit/field.c).
 *
 * Residual decoding: V = X + (D(f,Z) - D(f,0)) + t with t the anchor translation of edit.h; since
 * the anchor is a translation per component, D(f,Z) and D(f,0) may each carry any anchor: the
 * difference is re-anchored here.  Shapes: see edit.h.
 */
#include "edit/edit.h"

#include <math.h>
#include <string.h>

void pn_edit_free(pn_edit *e) {
    if (!e) return;
    pn_model_mesh_free(&e->mm);
    pn_model_ws_free(&e->ws);
    pn_model_source_free(&e->src);
    pn_free(e->V0);
    pn_edit_field_free(&e->field);
    pn_free(e->D);
    pn_free(e->acc);
    pn_free(e->area);
    pn_free(e->J);
    pn_free(e->Jfull);
    pn_free(e->Zb);
    memset(e, 0, sizeof *e);
}

static pn_status check_ops(const pn_model *M, const pn_mesh *m, const pn_operators *op,
                           const char *what, int need_poisson) {
    if (op->nv != m->nv || op->nf != m->nf)
        return PN_FAIL(PN_ERR_INVALID, "%s has %d vertices and %d faces, its operators %d and %d",
                       what, m->nv, m->nf, op->nv, op->nf);
    if (op->K < M->cfg.k_eig)
        return PN_FAIL(PN_ERR_INVALID, "%s: the operators have %d eigenpairs, the model was "
                       "trained with k_eig = %d (rebuild them with K = %d)", what, op->K,
                       M->cfg.k_eig, M->cfg.k_eig);
    if (need_poisson && !op->poisson.comp)
        return PN_FAIL(PN_ERR_INVALID, "%s: the operators have no Poisson system", what);
    return PN_OK;
}

static void face_areas(const pn_mesh *X, double *area) {
    for (int t = 0; t < X->nf; t++) {
        const double *a = X->V + 3L * X->F[3L * t], *b = X->V + 3L * X->F[3L * t + 1],
                     *c = X->V + 3L * X->F[3L * t + 2];
        double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
        double v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
        double n[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2],
                       u[0] * v[1] - u[1] * v[0]};
        area[t] = 0.5 * sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    }
}

pn_status pn_edit_init(pn_edit *e, pn_model *M, const pn_mesh *X, const pn_operators *op) {
    pn_status s;
    memset(e, 0, sizeof *e);
    if ((s = check_ops(M, X, op, "source", 1)) != PN_OK) return s;
    e->M = M;
    e->X = X;
    e->op = op;
    e->nv = X->nv;
    e->nf = X->nf;
    e->r = M->cfg.latent;
    PN_TRY(pn_model_mesh_init(&e->mm, M, X, op));
    double t0 = pn_now();
    PN_TRY(pn_model_encode_source(M, &e->ws, &e->mm, &e->src));
    e->t_encode = pn_now() - t0;
    e->V0 = pn_malloc_array((size_t)e->nv * 3, sizeof *e->V0);
    e->D = pn_malloc_array((size_t)e->nv * 3, sizeof *e->D);
    PN_TRY(pn_edit_field_init(&e->field, e->nv, e->nf, e->r));
    e->acc = pn_malloc_array(8 * (size_t)op->poisson.ncomp, sizeof *e->acc);
    e->frame = PN_EDIT_FRAME_PARENT;
    e->area = pn_malloc_array((size_t)e->nf, sizeof *e->area);
    e->J = pn_malloc_array((size_t)e->nf * 9, sizeof *e->J);
    e->Jfull = pn_malloc_array((size_t)e->nf * 9, sizeof *e->Jfull);
    e->Zb = pn_calloc((size_t)e->nf * (size_t)e->r, sizeof *e->Zb);
    if (!e->V0 || !e->D || !e->acc || !e->area || !e->J || !e->Jfull || !e->Zb) {
        s = PN_ERR_NOMEM;
        goto fail;
    }
    face_areas(X, e->area);
    /* the field is zero until a builder writes it: D(f, 0) */
    PN_TRY(pn_model_decode(M, &e->ws, &e->mm, &e->src, e->field.Z, NULL, e->V0, NULL));
    return PN_OK;
fail:
    pn_edit_free(e);
    return s;
}

pn_status pn_edit_code_with(const pn_edit *e, pn_model *M, pn_model_ws *ws, const pn_mesh *Y,
                            const pn_operators *opY, pn_real *z) {
    pn_status s;
    if ((s = check_ops(M, Y, opY, "target", 0)) != PN_OK) return s;
    if (M->cfg.latent != e->r)
        return PN_FAIL(PN_ERR_INVALID, "model has latent %d, the editing source %d", M->cfg.latent,
                       e->r);
    pn_model_mesh mY;
    if ((s = pn_model_mesh_init(&mY, M, Y, opY)) != PN_OK) return s;
    pn_model_mesh_align_signs(&mY, &e->mm);
    s = pn_model_encode_code(M, ws, &e->src, &mY, z);
    pn_model_mesh_free(&mY);
    return s;
}

pn_status pn_edit_code(pn_edit *e, const pn_mesh *Y, const pn_operators *opY, pn_real *z) {
    return pn_edit_code_with(e, e->M, &e->ws, Y, opY, z);
}

/* V = X + (e->D - V0), then the anchor of w (a zero difference keeps X bit for bit). */
static void residual_vertices(pn_edit *e, const double *w, double *V) {
    const double *X = e->X->V;
    for (long i = 0; i < 3L * e->nv; i++) {
        double d = e->D[i] - e->V0[i];
        V[i] = d == 0 ? X[i] : X[i] + d;
    }
    int moved = 0;
    for (long i = 0; i < 3L * e->nv && !moved; i++) moved = V[i] != X[i];
    if (moved) pn_poisson_anchor(&e->op->poisson, X, w, V, e->acc);
}

pn_status pn_edit_decode(pn_edit *e, const pn_real *Z, const double *w, pn_edit_mode mode,
                         double *V) {
    pn_status s;
    double t0 = pn_now();
    if (mode == PN_EDIT_PLAIN) {
        s = pn_model_decode(e->M, &e->ws, &e->mm, &e->src, Z, w, V, NULL);
        e->t_decode = pn_now() - t0;
        return s;
    }
    if ((s = pn_model_decode(e->M, &e->ws, &e->mm, &e->src, Z, NULL, e->D, NULL)) != PN_OK)
        return s;
    residual_vertices(e, w, V);
    e->t_decode = pn_now() - t0;
    return PN_OK;
}

/* e->J: the parts of mask m turned into their parent frame, code z (edit/frame.h). */
static pn_status parent_frame_of_mask(pn_edit *e, const double *m, const pn_real *z,
                                      const double *taken) {
    pn_frame_parts p;
    pn_status s = pn_frame_parts_build(e->X, m, taken, &p);
    if (s != PN_OK || p.n == 0 || p.band_at[p.n] == 0) goto done;   /* no part has a band */
    /* the MLP decoder is per-face: the code on the band faces is enough; the DiffusionNet
     * decoder mixes faces, so it gets the full deformation */
    const int everywhere = e->M->cfg.decoder == PN_DECODER_DIFFUSIONNET;
    const size_t row = (size_t)e->r * sizeof *e->Zb;
    memset(e->Zb, 0, row * (size_t)e->nf);
    if (everywhere)
        for (int t = 0; t < e->nf; t++) memcpy(e->Zb + (long)t * e->r, z, row);
    else
        for (int q = 0; q < p.band_at[p.n]; q++) memcpy(e->Zb + (long)p.band[q] * e->r, z, row);
    if ((s = pn_model_field_jacobians(e->M, &e->ws, &e->mm, &e->src, e->Zb, e->Jfull)) != PN_OK)
        goto done;
    s = pn_frame_apply_parent(&p, m, e->Jfull, e->area, e->J);
done:
    pn_frame_parts_free(&p);
    return s;
}

pn_status pn_edit_decode_parts(pn_edit *e, pn_edit_frame frame, const pn_real *Z, int n,
                               const double *const *masks, const pn_real *const *codes,
                               const double *taken, const double *w, pn_edit_mode mode,
                               double *V) {
    int any = 0;
    for (int j = 0; j < n; j++) any |= masks[j] != NULL;
    if (frame == PN_EDIT_FRAME_WORLD || !any) return pn_edit_decode(e, Z, w, mode, V);
    pn_status s;
    double t0 = pn_now();
    if ((s = pn_model_field_jacobians(e->M, &e->ws, &e->mm, &e->src, Z, e->J)) != PN_OK)
        return s;
    for (int j = 0; j < n; j++)
        if (masks[j] && (s = parent_frame_of_mask(e, masks[j], codes[j], taken)) != PN_OK)
            return s;
    if (mode == PN_EDIT_PLAIN) {
        s = pn_model_vertices_from_jacobians(e->M, &e->ws, &e->mm, e->J, w, V);
    } else {
        s = pn_model_vertices_from_jacobians(e->M, &e->ws, &e->mm, e->J, NULL, e->D);
        if (s == PN_OK) residual_vertices(e, w, V);
    }
    e->t_decode = pn_now() - t0;
    return s;
}

pn_status pn_edit_deform(pn_edit *e, const pn_real *z, pn_edit_mode mode, double *V) {
    pn_edit_field_deform(&e->field, z);
    return pn_edit_field_decode(e, &e->field, e->frame, mode, V);
}

pn_status pn_edit_partial(pn_edit *e, const pn_real *zA, const pn_real *zB, double alpha,
                          const double *m, pn_edit_mode mode, double *V) {
    pn_status s = pn_edit_field_partial(&e->field, e->X, zA, zB, alpha, m);
    return s != PN_OK ? s : pn_edit_field_decode(e, &e->field, e->frame, mode, V);
}

pn_status pn_edit_mix(pn_edit *e, int n, const pn_real *const *codes, const double *const *masks,
                      pn_edit_mode mode, double *V) {
    pn_status s = pn_edit_field_mix(&e->field, e->X, n, codes, masks);
    return s != PN_OK ? s : pn_edit_field_decode(e, &e->field, e->frame, mode, V);
}
