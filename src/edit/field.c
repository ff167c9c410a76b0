/* src/edit/field.c — the feature field of an edit (edit.h "the field of an edit"): the
 * field-algebra kernels, the builders that own the masked-part rules (anchor, parts, their codes,
 * a mix's taken faces), and its decode.  Shapes: see edit.h.
 */
#include "edit/edit.h"

#include <string.h>

void pn_edit_field_lerp(pn_real *Z, int nf, int r, const pn_real *zA, const pn_real *zB,
                        double alpha, const double *m) {
    for (int t = 0; t < nf; t++) {
        double a = alpha * (m ? m[t] : 1.0);
        pn_real *row = Z + (long)t * r;
        for (int k = 0; k < r; k++) {
            double za = zA ? (double)zA[k] : 0.0;
            row[k] = (pn_real)(a == 0 ? za : a == 1 ? (double)zB[k] : za + a * ((double)zB[k] - za));
        }
    }
}

void pn_edit_field_add(pn_real *Z, int nf, int r, const pn_real *z, double c, const double *m) {
    for (int t = 0; t < nf; t++) {
        double a = c * (m ? m[t] : 1.0);
        if (a == 0) continue;
        pn_real *row = Z + (long)t * r;
        for (int k = 0; k < r; k++) row[k] = (pn_real)((double)row[k] + a * (double)z[k]);
    }
}

int pn_edit_anchor_weights(const pn_mesh *X, const double *const *masks, int n_masks, double *w) {
    for (int v = 0; v < X->nv; v++) w[v] = 1.0;
    for (int t = 0; t < X->nf; t++) {
        double s = 0;
        for (int j = 0; j < n_masks; j++) s += masks[j] ? masks[j][t] : 1.0;
        double wt = 1.0 - (s > 1 ? 1 : s < 0 ? 0 : s);
        for (int c = 0; c < 3; c++) {
            int v = X->F[3 * t + c];
            if (wt < w[v]) w[v] = wt;
        }
    }
    for (int v = 0; v < X->nv; v++)
        if (w[v] > 0) return 1;
    return 0;
}

/* ---- the field object ------------------------------------------------------------------------ */

void pn_edit_field_free(pn_edit_field *f) {
    if (!f) return;
    pn_free(f->Z);
    pn_free(f->w);
    pn_free(f->part_mask);
    pn_free(f->part_code);
    pn_free(f->part_has_mask);
    pn_free(f->taken);
    memset(f, 0, sizeof *f);
}

pn_status pn_edit_field_init(pn_edit_field *f, int nv, int nf, int r) {
    memset(f, 0, sizeof *f);
    f->nv = nv;
    f->nf = nf;
    f->r = r;
    f->Z = pn_calloc((size_t)nf * (size_t)r, sizeof *f->Z);
    f->w = pn_calloc((size_t)nv, sizeof *f->w);
    f->taken = pn_malloc_array((size_t)nf, sizeof *f->taken);
    if (!f->Z || !f->w || !f->taken) {
        pn_edit_field_free(f);
        return PN_FAIL(PN_ERR_NOMEM, "out of memory for a field of %d faces", nf);
    }
    return PN_OK;
}

void pn_edit_field_set_anchor(pn_edit_field *f, const double *w) {
    f->anchored = w != NULL;
    if (w) memcpy(f->w, w, sizeof *f->w * (size_t)f->nv);
}

/* Room for n regions, none recorded yet; PN_ERR_NOMEM (the field has no parts then). */
static pn_status reserve_parts(pn_edit_field *f, int n) {
    f->n_parts = 0;
    if (n <= f->cap_parts) return PN_OK;
    pn_free(f->part_mask);
    pn_free(f->part_code);
    pn_free(f->part_has_mask);
    f->cap_parts = 0;
    f->part_mask = pn_malloc_array((size_t)n * (size_t)f->nf, sizeof *f->part_mask);
    f->part_code = pn_malloc_array((size_t)n * (size_t)f->r, sizeof *f->part_code);
    f->part_has_mask = pn_malloc_array((size_t)n, sizeof *f->part_has_mask);
    if (!f->part_mask || !f->part_code || !f->part_has_mask)
        return PN_FAIL(PN_ERR_NOMEM, "out of memory for %d masked regions", n);
    f->cap_parts = n;
    return PN_OK;
}

/* Records region j: mask m (NULL = everywhere) with code z. */
static void record_part(pn_edit_field *f, int j, const double *m, const pn_real *z) {
    f->part_has_mask[j] = m != NULL;
    if (m) memcpy(f->part_mask + (long)j * f->nf, m, sizeof *m * (size_t)f->nf);
    memcpy(f->part_code + (long)j * f->r, z, sizeof *z * (size_t)f->r);
}

void pn_edit_field_deform(pn_edit_field *f, const pn_real *z) {
    pn_edit_field_lerp(f->Z, f->nf, f->r, NULL, z, 1.0, NULL);
    f->anchored = 0;
    f->n_parts = 0;
    f->is_mix = 0;
}

pn_status pn_edit_field_partial(pn_edit_field *f, const pn_mesh *X, const pn_real *zA,
                                const pn_real *zB, double alpha, const double *m) {
    pn_edit_field_lerp(f->Z, f->nf, f->r, zA, zB, alpha, m);
    f->n_parts = 0;
    f->is_mix = 0;
    if (!m) {
        f->anchored = 0;
        return PN_OK;
    }
    f->anchored = pn_edit_anchor_weights(X, &m, 1, f->w);
    pn_status s = reserve_parts(f, 1);
    if (s != PN_OK) return s;
    f->part_has_mask[0] = 1;
    memcpy(f->part_mask, m, sizeof *m * (size_t)f->nf);
    pn_edit_field_lerp(f->part_code, 1, f->r, zA, zB, alpha, NULL);   /* zA + alpha (zB - zA) */
    f->n_parts = 1;
    return PN_OK;
}

pn_status pn_edit_field_mix(pn_edit_field *f, const pn_mesh *X, int n,
                            const pn_real *const *codes, const double *const *masks) {
    memset(f->Z, 0, sizeof *f->Z * (size_t)f->nf * (size_t)f->r);
    for (int j = 0; j < n; j++) pn_edit_field_add(f->Z, f->nf, f->r, codes[j], 1.0, masks[j]);
    f->anchored = pn_edit_anchor_weights(X, masks, n, f->w);
    f->is_mix = 1;
    f->n_parts = 0;
    if (n == 0) return PN_OK;
    pn_status s = reserve_parts(f, n);
    if (s != PN_OK) return s;
    for (int j = 0; j < n; j++) record_part(f, j, masks[j], codes[j]);
    for (int t = 0; t < f->nf; t++) {
        double sum = 0;
        for (int j = 0; j < n; j++) sum += masks[j] ? masks[j][t] : 1.0;
        f->taken[t] = sum;
    }
    f->n_parts = n;
    return PN_OK;
}

pn_status pn_edit_field_decode(pn_edit *e, const pn_edit_field *f, pn_edit_frame frame,
                               pn_edit_mode mode, double *V) {
    if (f->nf != e->nf || f->nv != e->nv || f->r != e->r)
        return PN_FAIL(PN_ERR_INVALID, "a field of %d faces and codes of %d decoded on a source "
                       "of %d faces and codes of %d", f->nf, f->r, e->nf, e->r);
    const double *w = f->anchored ? f->w : NULL;
    if (frame == PN_EDIT_FRAME_WORLD || f->n_parts == 0) return pn_edit_decode(e, f->Z, w, mode, V);
    enum { ON_STACK = 16 };
    const double *ms_stack[ON_STACK];
    const pn_real *zs_stack[ON_STACK];
    const int n = f->n_parts;
    const double **ms = n <= ON_STACK ? ms_stack : pn_malloc_array((size_t)n, sizeof *ms);
    const pn_real **zs = n <= ON_STACK ? zs_stack : pn_malloc_array((size_t)n, sizeof *zs);
    pn_status s = PN_ERR_NOMEM;
    if (ms && zs) {
        for (int j = 0; j < n; j++) {
            ms[j] = f->part_has_mask[j] ? f->part_mask + (long)j * f->nf : NULL;
            zs[j] = f->part_code + (long)j * f->r;
        }
        s = pn_edit_decode_parts(e, frame, f->Z, n, ms, zs, f->is_mix ? f->taken : NULL, w, mode,
                                 V);
    } else {
        s = PN_FAIL(PN_ERR_NOMEM, "out of memory for %d masked regions", n);
    }
    if (ms != ms_stack) pn_free(ms);
    if (zs != zs_stack) pn_free(zs);
    return s;
}
