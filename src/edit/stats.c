/* src/edit/stats.c — mean and principal modes of a collection of codes (docs/design.md §7).
 *
 * C = [z^j - z-bar] (n x r) = U S W^T (LAPACK dgesvd); mode k is row k of W^T with standard
 * deviation sigma_k = S_k / sqrt(n - 1).  Shapes: codes n x r row-major; modes k x r.
 */
#include "edit/edit.h"

#include <lapacke.h>
#include <math.h>
#include <string.h>

void pn_edit_stats_free(pn_edit_stats *st) {
    if (!st) return;
    pn_free(st->mean);
    pn_free(st->sigma);
    pn_free(st->modes);
    memset(st, 0, sizeof *st);
}

pn_status pn_edit_stats_compute(pn_edit_stats *st, const pn_real *codes, int n, int r) {
    PN_ASSERT(n >= 1 && r >= 1);
    memset(st, 0, sizeof *st);
    st->n = n;
    st->r = r;
    int kmax = n - 1 < r ? n - 1 : r;
    st->mean = pn_calloc((size_t)r, sizeof *st->mean);
    st->sigma = pn_calloc((size_t)(kmax > 0 ? kmax : 1), sizeof *st->sigma);
    st->modes = pn_calloc((size_t)(kmax > 0 ? kmax : 1) * (size_t)r, sizeof *st->modes);
    double *C = pn_malloc_array((size_t)n * (size_t)r, sizeof *C);
    double *S = pn_malloc_array((size_t)(n < r ? n : r) + 1, sizeof *S);
    double *VT = pn_malloc_array((size_t)r * (size_t)r, sizeof *VT);
    double *sup = pn_malloc_array((size_t)(n < r ? n : r) + 1, sizeof *sup);
    pn_status s = PN_OK;
    if (!st->mean || !st->sigma || !st->modes || !C || !S || !VT || !sup) {
        s = PN_ERR_NOMEM;
        goto done;
    }
    for (int j = 0; j < n; j++)
        for (int k = 0; k < r; k++) st->mean[k] += (double)codes[(long)j * r + k] / n;
    if (kmax > 0) {
        for (int j = 0; j < n; j++)
            for (int k = 0; k < r; k++)
                C[(long)j * r + k] = (double)codes[(long)j * r + k] - st->mean[k];
        lapack_int info = LAPACKE_dgesvd(LAPACK_ROW_MAJOR, 'N', 'S', n, r, C, r, S, NULL, 1,
                                         VT, r, sup);
        if (info != 0) {
            s = PN_FAIL(PN_ERR_NUMERIC, "PCA of %d codes: LAPACK dgesvd failed (info %d)", n,
                        (int)info);
            goto done;
        }
        st->k = kmax;
        for (int k = 0; k < kmax; k++) {
            st->sigma[k] = S[k] / sqrt((double)(n - 1));
            st->total_var += st->sigma[k] * st->sigma[k];
            double *u = st->modes + (long)k * r;
            memcpy(u, VT + (long)k * r, (size_t)r * sizeof *u);
            int am = 0;
            for (int i = 1; i < r; i++)
                if (fabs(u[i]) > fabs(u[am])) am = i;
            if (u[am] < 0)
                for (int i = 0; i < r; i++) u[i] = -u[i];
        }
    }
done:
    pn_free(C);
    pn_free(S);
    pn_free(VT);
    pn_free(sup);
    if (s != PN_OK) pn_edit_stats_free(st);
    return s;
}

void pn_edit_stats_sample(const pn_edit_stats *st, int k, double c, pn_real *z) {
    PN_ASSERT(k < st->k);
    for (int i = 0; i < st->r; i++)
        z[i] = (pn_real)(st->mean[i] + (k >= 0 ? c * st->sigma[k] * st->modes[(long)k * st->r + i]
                                               : 0.0));
}
