/* src/api/api_field.c — feature fields, decoding and statistics of codes (include/pandas.h).
 * A pandas_field is the edit layer's field (pn_edit_field, edit/edit.h) on a source: the same
 * builders and decode as pn_edit_partial / pn_edit_mix, so a field built here decodes to the same
 * bytes as the editing commands and the server. */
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
    pn_status s = pn_edit_field_init(&F->f, S->X.nv, S->X.nf, S->e.r);
    if (s != PN_OK) {
        pn_free(F);
        return api_status(s);
    }
    *out = F;
    return PANDAS_OK;
}

void pandas_field_free(pandas_field *F) {
    if (!F) return;
    pn_edit_field_free(&F->f);
    pn_free(F);
}

float *pandas_field_data(pandas_field *F) { return F ? F->f.Z : NULL; }

void pandas_field_set_anchor(pandas_field *F, const double *w) {
    if (F) pn_edit_field_set_anchor(&F->f, w);
}

void pandas_field_set_frame(pandas_field *F, pandas_frame frame) {
    if (F) F->frame = frame == PANDAS_FRAME_WORLD ? PANDAS_FRAME_WORLD : PANDAS_FRAME_PARENT;
}

/* The builders are the edit layer's (edit/field.c); out of memory for the masked regions leaves
 * the field without parts, decoded in the world frame. */
void pandas_field_deform(pandas_field *F, const float *z) {
    if (F && z) pn_edit_field_deform(&F->f, z);
}

void pandas_field_partial(pandas_field *F, const float *zA, const float *zB, double alpha,
                          const double *mask) {
    if (F && zB) (void)pn_edit_field_partial(&F->f, &F->S->X, zA, zB, alpha, mask);
}

void pandas_field_mix(pandas_field *F, int n, const float *const *codes,
                      const double *const *masks) {
    if (!F || n < 0 || (n > 0 && (!codes || !masks))) return;
    (void)pn_edit_field_mix(&F->f, &F->S->X, n, codes, masks);
}

pandas_status pandas_field_transfer(pandas_field *F, pandas_source *B, const pandas_mesh *Y,
                                    double alpha, const double *mask) {
    API_NEED(F, "pandas_field_transfer");
    API_NEED(B, "pandas_field_transfer");
    if (B->e.r != F->f.r)
        return api_status(PN_FAIL(PN_ERR_INVALID, "pandas_field_transfer: the pose's source has "
                                  "codes of %d, this field %d (different models)", B->e.r, F->f.r));
    float *z = pn_malloc_array((size_t)F->f.r, sizeof *z);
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
                                  "source (%d faces; this source has %d)", F->f.nf, S->X.nf));
    if (mode != PANDAS_RESIDUAL && mode != PANDAS_PLAIN)
        return api_status(PN_FAIL(PN_ERR_INVALID, "pandas_decode: unknown mode %d", (int)mode));
    for (long i = 0; i < (long)F->f.nf * F->f.r; i++)
        if (!isfinite(F->f.Z[i]))
            return api_status(PN_FAIL(PN_ERR_NUMERIC, "pandas_decode: face %ld has a non-finite "
                                      "code value", i / F->f.r));
    return api_status(pn_edit_field_decode(&S->e, &F->f, F->frame == PANDAS_FRAME_WORLD ?
                                           PN_EDIT_FRAME_WORLD : PN_EDIT_FRAME_PARENT,
                                           mode == PANDAS_PLAIN ? PN_EDIT_PLAIN : PN_EDIT_RESIDUAL,
                                           V));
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
