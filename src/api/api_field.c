/* src/api/api_field.c — feature fields, decoding and statistics of codes (include/pandas.h).
 * The builders call the same kernels as pn_edit_partial / pn_edit_mix (edit/edit.h), so a field
 * built here decodes to the same bytes as the editing commands. */
#include "api/api.h"

#include <math.h>
#include <string.h>

pandas_status pandas_field_new(const pandas_source *S, pandas_field **out) {
    API_NEED(out, "pandas_field_new");
    *out = NULL;
    API_NEED(S, "pandas_field_new");
    pandas_field *F = pn_calloc(1, sizeof *F);
    if (!F) return PANDAS_ERR_NOMEM;
    F->S = S;
    F->nf = S->X.nf;
    F->nv = S->X.nv;
    F->r = S->e.r;
    F->Z = pn_calloc((size_t)F->nf * (size_t)F->r, sizeof *F->Z);
    F->w = pn_calloc((size_t)F->nv, sizeof *F->w);
    if (!F->Z || !F->w) {
        pandas_field_free(F);
        return PANDAS_ERR_NOMEM;
    }
    *out = F;
    return PANDAS_OK;
}

void pandas_field_free(pandas_field *F) {
    if (!F) return;
    pn_free(F->Z);
    pn_free(F->w);
    pn_free(F->part_mask);
    pn_free(F->part_code);
    pn_free(F->part_has_mask);
    pn_free(F->taken);
    pn_free(F);
}

float *pandas_field_data(pandas_field *F) { return F ? F->Z : NULL; }

void pandas_field_set_anchor(pandas_field *F, const double *w) {
    if (!F) return;
    F->anchored = w != NULL;
    if (w) memcpy(F->w, w, sizeof *F->w * (size_t)F->nv);
}

void pandas_field_set_frame(pandas_field *F, pandas_frame frame) {
    if (F) F->frame = frame == PANDAS_FRAME_WORLD ? PANDAS_FRAME_WORLD : PANDAS_FRAME_PARENT;
}

/* Room for n regions; 0 (and no regions recorded) when out of memory: the field then decodes in
 * the world frame, which pandas_decode reports. */
static int reserve_parts(pandas_field *F, int n) {
    F->n_parts = 0;
    if (n <= F->cap_parts) return 1;
    pn_free(F->part_mask);
    pn_free(F->part_code);
    pn_free(F->part_has_mask);
    F->cap_parts = 0;
    F->part_mask = pn_malloc_array((size_t)n * (size_t)F->nf, sizeof *F->part_mask);
    F->part_code = pn_malloc_array((size_t)n * (size_t)F->r, sizeof *F->part_code);
    F->part_has_mask = pn_malloc_array((size_t)n, sizeof *F->part_has_mask);
    if (!F->taken) F->taken = pn_malloc_array((size_t)F->nf, sizeof *F->taken);
    if (!F->part_mask || !F->part_code || !F->part_has_mask || !F->taken) return 0;
    F->cap_parts = n;
    return 1;
}

/* Records region j: mask m (NULL = everywhere) with code z. */
static void record_part(pandas_field *F, int j, const double *m, const float *z) {
    F->part_has_mask[j] = m != NULL;
    if (m) memcpy(F->part_mask + (long)j * F->nf, m, sizeof *m * (size_t)F->nf);
    memcpy(F->part_code + (long)j * F->r, z, sizeof *z * (size_t)F->r);
}

/* The anchor of a set of masks: the region none of them covers (edit/edit.h). */
static void anchor_masks(pandas_field *F, const double *const *masks, int n) {
    F->anchored = pn_edit_anchor_weights(&F->S->X, masks, n, F->w);
}

void pandas_field_deform(pandas_field *F, const float *z) {
    if (!F || !z) return;
    pn_edit_field_lerp(F->Z, F->nf, F->r, NULL, z, 1.0, NULL);
    F->anchored = 0;
    F->n_parts = 0;
}

void pandas_field_partial(pandas_field *F, const float *zA, const float *zB, double alpha,
                          const double *mask) {
    if (!F || !zB) return;
    pn_edit_field_lerp(F->Z, F->nf, F->r, zA, zB, alpha, mask);
    F->n_parts = 0;
    F->is_mix = 0;
    if (!mask) {
        F->anchored = 0;
        return;
    }
    anchor_masks(F, &mask, 1);
    if (!reserve_parts(F, 1)) return;
    record_part(F, 0, mask, zB);
    pn_edit_field_lerp(F->part_code, 1, F->r, zA, zB, alpha, NULL);   /* zA + alpha (zB - zA) */
    F->n_parts = 1;
}

void pandas_field_mix(pandas_field *F, int n, const float *const *codes,
                      const double *const *masks) {
    if (!F || n < 0 || (n > 0 && (!codes || !masks))) return;
    memset(F->Z, 0, sizeof *F->Z * (size_t)F->nf * (size_t)F->r);
    for (int j = 0; j < n; j++) pn_edit_field_add(F->Z, F->nf, F->r, codes[j], 1.0, masks[j]);
    anchor_masks(F, masks, n);
    F->is_mix = 1;
    if (n == 0 || !reserve_parts(F, n)) return;
    for (int j = 0; j < n; j++) record_part(F, j, masks[j], codes[j]);
    for (int t = 0; t < F->nf; t++) {
        double sum = 0;
        for (int j = 0; j < n; j++) sum += masks[j] ? masks[j][t] : 1.0;
        F->taken[t] = sum;
    }
    F->n_parts = n;
}

pandas_status pandas_field_transfer(pandas_field *F, pandas_source *B, const pandas_mesh *Y,
                                    double alpha, const double *mask) {
    API_NEED(F, "pandas_field_transfer");
    API_NEED(B, "pandas_field_transfer");
    if (B->e.r != F->r)
        return api_status(PN_FAIL(PN_ERR_INVALID, "pandas_field_transfer: the pose's source has "
                                  "codes of %d, this field %d (different models)", B->e.r, F->r));
    float *z = pn_malloc_array((size_t)F->r, sizeof *z);
    if (!z) return PANDAS_ERR_NOMEM;
    pandas_status s = pandas_code(B, Y, z);
    if (s == PANDAS_OK) pandas_field_partial(F, NULL, z, alpha, mask);
    pn_free(z);
    return s;
}

/* ---- decoding ----------------------------------------------------------------------------- */

pandas_status pandas_decode(pandas_source *S, const pandas_field *F, pandas_decode_mode mode,
                            double *V) {
    API_NEED(S, "pandas_decode");
    API_NEED(F, "pandas_decode");
    API_NEED(V, "pandas_decode");
    if (F->S != S)
        return api_status(PN_FAIL(PN_ERR_INVALID, "pandas_decode: the field was made for another "
                                  "source (%d faces; this source has %d)", F->nf, S->X.nf));
    if (mode != PANDAS_RESIDUAL && mode != PANDAS_PLAIN)
        return api_status(PN_FAIL(PN_ERR_INVALID, "pandas_decode: unknown mode %d", (int)mode));
    for (long i = 0; i < (long)F->nf * F->r; i++)
        if (!isfinite(F->Z[i]))
            return api_status(PN_FAIL(PN_ERR_NUMERIC, "pandas_decode: face %ld has a non-finite "
                                      "code value", i / F->r));
    pn_edit_mode m = mode == PANDAS_PLAIN ? PN_EDIT_PLAIN : PN_EDIT_RESIDUAL;
    const double *w = F->anchored ? F->w : NULL;
    if (F->frame == PANDAS_FRAME_WORLD || F->n_parts == 0)
        return api_status(pn_edit_decode(&S->e, F->Z, w, m, V));
    enum { ON_STACK = 16 };
    const double *ms_stack[ON_STACK];
    const pn_real *zs_stack[ON_STACK];
    const double **ms = F->n_parts <= ON_STACK ? ms_stack : pn_malloc_array((size_t)F->n_parts, sizeof *ms);
    const pn_real **zs = F->n_parts <= ON_STACK ? zs_stack : pn_malloc_array((size_t)F->n_parts, sizeof *zs);
    pn_status st = PN_ERR_NOMEM;
    if (ms && zs) {
        for (int j = 0; j < F->n_parts; j++) {
            ms[j] = F->part_has_mask[j] ? F->part_mask + (long)j * F->nf : NULL;
            zs[j] = F->part_code + (long)j * F->r;
        }
        S->e.frame = PN_EDIT_FRAME_PARENT;
        st = pn_edit_decode_parts(&S->e, F->Z, F->n_parts, ms, zs, F->is_mix ? F->taken : NULL,
                                  w, m, V);
    }
    if (ms != ms_stack) pn_free(ms);
    if (zs != zs_stack) pn_free(zs);
    return api_status(st);
}

/* ---- statistics --------------------------------------------------------------------------- */

pandas_status pandas_stats_new(int n, int r, const float *codes, pandas_stats **out) {
    API_NEED(out, "pandas_stats_new");
    *out = NULL;
    API_NEED(codes, "pandas_stats_new");
    if (n < 1 || r < 1)
        return api_status(PN_FAIL(PN_ERR_INVALID, "pandas_stats_new: %d codes of %d (at least one "
                                  "code of one value needed)", n, r));
    pandas_stats *h = pn_calloc(1, sizeof *h);
    if (!h) return PANDAS_ERR_NOMEM;
    pn_status s = pn_edit_stats_compute(&h->st, codes, n, r);
    if (s != PN_OK) {
        pn_free(h);
        return api_status(s);
    }
    *out = h;
    return PANDAS_OK;
}

void pandas_stats_free(pandas_stats *st) {
    if (!st) return;
    pn_edit_stats_free(&st->st);
    pn_free(st);
}

int pandas_stats_modes(const pandas_stats *st) { return st ? st->st.k : 0; }

double pandas_stats_sigma(const pandas_stats *st, int k) {
    return st && k >= 0 && k < st->st.k ? st->st.sigma[k] : NAN;
}

pandas_status pandas_stats_sample(const pandas_stats *st, int k, double c, float *z) {
    API_NEED(st, "pandas_stats_sample");
    API_NEED(z, "pandas_stats_sample");
    if (k >= st->st.k)
        return api_status(PN_FAIL(PN_ERR_INVALID, "pandas_stats_sample: mode %d of %d", k,
                                  st->st.k));
    pn_edit_stats_sample(&st->st, k, c, z);
    return PANDAS_OK;
}
