/* src/linalg/chol.c — CHOLMOD wrapper: factor once (AMD ordering), solve many column blocks.
 *
 * A = L L^T (or L D L^T when CHOLMOD picks the simplicial method); X = A^{-1} B by
 * cholmod_solve(CHOLMOD_A).  Shape legend: n order; C right-hand-side columns, column-major.
 */
#include "linalg/chol.h"

#include <cholmod.h>
#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

typedef struct chol_impl {
    cholmod_common c;
    cholmod_factor *L;
    cholmod_dense *X, *Y, *E; /* cholmod_solve2 result and workspaces, reused across solves */
    pthread_mutex_t mu;
} chol_impl;

/* CHOLMOD's error handler: record its message as our last error (warnings too: NOT_POSDEF is a
 * warning, and the caller turns it into a failure). */
static void chol_error_handler(int status, const char *file, int line, const char *message) {
    pn_fail_at(file, line, status == CHOLMOD_OUT_OF_MEMORY ? PN_ERR_NOMEM : PN_ERR_NUMERIC,
               "cholmod: %s (status %d)", message, status);
}

void pn_chol_free(pn_chol *ch) {
    if (!ch) return;
    chol_impl *im = ch->impl;
    if (im) {
        cholmod_free_factor(&im->L, &im->c);
        cholmod_free_dense(&im->X, &im->c);
        cholmod_free_dense(&im->Y, &im->c);
        cholmod_free_dense(&im->E, &im->c);
        cholmod_finish(&im->c);
        pthread_mutex_destroy(&im->mu);
        pn_free(im);
    }
    memset(ch, 0, sizeof *ch);
}

pn_status pn_chol_factor(pn_chol *ch, const pn_csr *A) {
    PN_ASSERT(A && A->rows == A->cols);
    memset(ch, 0, sizeof *ch);
    const int n = A->rows;
    chol_impl *im = pn_calloc(1, sizeof *im);
    if (!im) return PN_ERR_NOMEM;
    pthread_mutex_init(&im->mu, NULL);
    ch->impl = im;
    ch->n = n;
    cholmod_start(&im->c);
    im->c.print = 0; /* only the CLI prints */
    im->c.error_handler = chol_error_handler;
    im->c.nmethods = 1; /* AMD only: deterministic, no METIS */
    im->c.method[0].ordering = CHOLMOD_AMD;
    im->c.postorder = 1;
    im->c.final_ll = 1;
    /* simplicial LL^T: faster to factor and (1-column) solve than supernodal at mesh sizes */
    if (n <= PN_CHOL_SIMPLICIAL_MAX_N)
        im->c.supernodal = CHOLMOD_SIMPLICIAL; /* LL^T: a non-positive pivot is an error */

    /* Lower triangle in CSC = upper triangle of the CSR rows (A symmetric): column i holds the
     * entries (i, j >= i) of CSR row i, stored as rows j. */
    long nnz = 0;
    for (int i = 0; i < n; i++)
        for (long k = A->rowptr[i]; k < A->rowptr[i + 1]; k++) nnz += A->col[k] >= i;
    pn_status s = PN_OK;
    cholmod_sparse *S =
        cholmod_allocate_sparse((size_t)n, (size_t)n, (size_t)nnz, 1, 1, -1, CHOLMOD_REAL, &im->c);
    if (!S) {
        s = PN_FAIL(PN_ERR_NOMEM, "cholmod: cannot allocate a %d x %d matrix", n, n);
        goto fail;
    }
    int *Sp = S->p, *Si = S->i;
    double *Sx = S->x;
    long q = 0;
    for (int i = 0; i < n; i++) {
        Sp[i] = (int)q;
        for (long k = A->rowptr[i]; k < A->rowptr[i + 1]; k++)
            if (A->col[k] >= i) {
                Si[q] = A->col[k];
                Sx[q] = A->val[k];
                q++;
            }
    }
    Sp[n] = (int)q;

    im->L = cholmod_analyze(S, &im->c);
    if (!im->L || im->c.status < 0) {
        s = PN_FAIL(PN_ERR_NUMERIC, "cholmod_analyze failed on a %d x %d matrix (status %d)", n, n,
                    im->c.status);
        goto fail;
    }
    int ok = cholmod_factorize(S, im->L, &im->c);
    /* Not positive definite is reported by status (and L->minor), with ok == TRUE. */
    if (!ok || im->c.status == CHOLMOD_NOT_POSDEF || im->L->minor < (size_t)n) {
        s = PN_FAIL(PN_ERR_NUMERIC, "cholmod: matrix not positive definite at column %d of %d",
                    (int)im->L->minor, n);
        goto fail;
    }
    if (im->c.status < 0) {
        s = PN_FAIL(PN_ERR_NUMERIC, "cholmod_factorize failed (status %d)", im->c.status);
        goto fail;
    }
    cholmod_free_sparse(&S, &im->c);
    ch->factor_nnz = (long)im->c.lnz;
    ch->flops = im->c.fl;
    ch->supernodal = im->L->is_super;
    return PN_OK;
fail:
    if (S) cholmod_free_sparse(&S, &im->c);
    pn_chol_free(ch);
    return s;
}

pn_status pn_chol_solve(const pn_chol *ch, double *X, int C) {
    PN_ASSERT(ch && ch->impl && C >= 0);
    if (C == 0 || ch->n == 0) return PN_OK;
    chol_impl *im = ch->impl;
    cholmod_dense B;
    memset(&B, 0, sizeof B);
    B.nrow = B.d = (size_t)ch->n;
    B.ncol = (size_t)C;
    B.nzmax = (size_t)ch->n * (size_t)C;
    B.x = X;
    B.xtype = CHOLMOD_REAL;
    B.dtype = CHOLMOD_DOUBLE;
    pthread_mutex_lock(&im->mu);
    /* cholmod_solve2 reuses X, Y, E when their sizes fit: no allocation per solve */
    int ok = cholmod_solve2(CHOLMOD_A, im->L, &B, NULL, &im->X, NULL, &im->Y, &im->E, &im->c);
    if (!ok || !im->X) {
        pthread_mutex_unlock(&im->mu);
        return PN_FAIL(PN_ERR_NOMEM, "cholmod_solve2 failed for %d columns of order %d", C, ch->n);
    }
    memcpy(X, im->X->x, B.nzmax * sizeof *X);
    pthread_mutex_unlock(&im->mu);
    for (size_t k = 0; k < B.nzmax; k++)
        if (!isfinite(X[k]))
            return PN_FAIL(PN_ERR_NUMERIC, "cholmod_solve: non-finite solution at row %d column %d",
                           (int)(k % (size_t)ch->n), (int)(k / (size_t)ch->n));
    return PN_OK;
}
