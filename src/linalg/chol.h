/* src/linalg/chol.h — sparse Cholesky of a symmetric positive-definite matrix (CHOLMOD wrapper).
 *
 * A = L L^T (simplicial up to PN_CHOL_SIMPLICIAL_MAX_N, else CHOLMOD's choice; AMD ordering),
 * factorised once, then solved against many right-hand sides.  Shape legend: n = order of A; C =
 * number of right-hand-side columns; dense blocks are column-major n x C (column c contiguous),
 * which is CHOLMOD's layout.
 *
 * Errors: CHOLMOD's error handler is routed into PN_FAIL, and after cholmod_factorize the
 * Common's status is checked as well as the return value (CHOLMOD reports "not positive
 * definite" with a TRUE return and status CHOLMOD_NOT_POSDEF).  Solves check their result for
 * non-finite values.  Concurrent pn_chol_solve calls on one factor are safe: they are serialised
 * by a mutex inside the factor (batch the right-hand sides instead for speed).
 */
#ifndef PN_LINALG_CHOL_H
#define PN_LINALG_CHOL_H

#include "core/pn.h"
#include "linalg/sparse.h"

/* Up to this order the simplicial method is used (measured faster to factor and to solve with
 * one to a few columns for mesh Laplacians up to ~10^4 unknowns); above, CHOLMOD chooses. */
#define PN_CHOL_SIMPLICIAL_MAX_N 50000

typedef struct pn_chol {
    int n;           /* order of A */
    long factor_nnz; /* stored entries of the factor L (fill) */
    double flops;    /* flops of the numeric factorisation (CHOLMOD's count) */
    int supernodal;  /* 1 when CHOLMOD chose the supernodal method */
    void *impl;      /* opaque: CHOLMOD common, factor, mutex (owned) */
} pn_chol;

/* Factorises the symmetric matrix A (n x n CSR; only the upper triangle, j >= i, is read, so a
 * full symmetric matrix can be passed as is).  On failure: PN_ERR_NUMERIC "not positive
 * definite at column k of n" (or CHOLMOD's own message), PN_ERR_NOMEM; *ch is left zeroed.
 * Free with pn_chol_free. */
pn_status pn_chol_factor(pn_chol *ch, const pn_csr *A);

/* X = A^{-1} B for C columns, in place.  X: n x C column-major (B on entry, X on exit).
 * Fails (PN_ERR_NUMERIC) when the solution has a non-finite entry; X is then unspecified. */
pn_status pn_chol_solve(const pn_chol *ch, double *X, int C);

/* Releases the factor; accepts NULL and zeroed structs, idempotent. */
void pn_chol_free(pn_chol *ch);

#endif
