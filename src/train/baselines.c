/* src/train/baselines.c — linear interpolation and localized ARAP (see baselines.h). */
#include "train/baselines.h"
#include "edit/mask.h"

#include <math.h>
#include <string.h>

void pn_baseline_linear(double *V, const double *A, const double *B, int n, double t) {
    for (long c = 0; c < 3L * n; c++) V[c] = (1 - t) * A[c] + t * B[c];
}

/* See baselines.h; the rule is documented in docs/metrics.md. */
pn_status pn_baseline_arap_partial(const pn_mesh *X, const pn_mesh *Y, const double *m, double *V,
                                   int *n_handle, pn_arap_info *info) {
    const int nv = X->nv;
    uint8_t *in = pn_calloc((size_t)nv, 1), *out = pn_calloc((size_t)nv, 1);
    uint8_t *border = pn_calloc((size_t)nv, 1), *con = pn_calloc((size_t)nv, 1);
    double *dist = pn_malloc_array((size_t)nv, sizeof *dist), *tgt = NULL;
    int *order = pn_malloc_array((size_t)nv, sizeof *order);
    pn_status s = PN_OK;
    if (!in || !out || !border || !con || !dist || !order) { s = PN_ERR_NOMEM; goto done; }
    for (int t = 0; t < X->nf; t++)
        for (int k = 0; k < 3; k++) {
            if (m[t] >= 0.5) in[X->F[3 * t + k]] = 1;
            else out[X->F[3 * t + k]] = 1;
        }
    int nin = 0;
    for (int v = 0; v < nv; v++) {
        border[v] = in[v] && out[v];
        nin += in[v];
    }
    if ((s = pn_edit_edge_distances(X, border, dist)) != PN_OK) goto done;
    int n = 0;
    for (int v = 0; v < nv; v++)
        if (in[v]) order[n++] = v;
    /* partial selection sort of the top 10 % (n is at most a few thousand) */
    int nh = nin / 10 > 0 ? nin / 10 : 1;
    for (int a = 0; a < nh && a < n; a++) {
        int best = a;
        for (int b = a + 1; b < n; b++) {
            double db = isfinite(dist[order[b]]) ? dist[order[b]] : -1;
            double dbest = isfinite(dist[order[best]]) ? dist[order[best]] : -1;
            if (db > dbest) best = b;
        }
        int tmp = order[a]; order[a] = order[best]; order[best] = tmp;
        con[order[a]] = 1;
    }
    tgt = pn_malloc_array((size_t)nv * 3, sizeof *tgt);
    if (!tgt) { s = PN_ERR_NOMEM; goto done; }
    for (int v = 0; v < nv; v++) {
        const double *src = con[v] ? Y->V : X->V;
        if (!in[v]) con[v] = 1;
        for (int k = 0; k < 3; k++) tgt[3 * v + k] = src[3 * v + k];
    }
    memcpy(V, X->V, (size_t)nv * 3 * sizeof *V);
    pn_arap_opts ao;
    pn_arap_opts_default(&ao);
    if (n_handle) *n_handle = nh < n ? nh : n;
    s = pn_arap_deform(X, con, tgt, &ao, V, info);
done:
    pn_free(in); pn_free(out); pn_free(border); pn_free(con); pn_free(dist); pn_free(order);
    pn_free(tgt);
    return s;
}

