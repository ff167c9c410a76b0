/* src/linalg/sparse.h — compressed sparse row matrices (double) built from triplets.
 *
 * Shape legend: rows x cols; nnz stored entries.  Column indices within a row are sorted and
 * unique (duplicates of the triplet input are summed).  Row-major dense operands (n x C) are
 * "n rows of C contiguous values".  CHOLMOD wants CSC: the CSR of A is the CSC of A^T, so a
 * symmetric matrix's CSR arrays can be handed to CHOLMOD as they are.
 */
#ifndef PN_LINALG_SPARSE_H
#define PN_LINALG_SPARSE_H

#include "core/pn.h"

typedef struct pn_csr {
    int     rows, cols;
    long    nnz;
    long   *rowptr;   /* rows + 1 */
    int    *col;      /* nnz */
    double *val;      /* nnz */
} pn_csr;

/* Builds A (rows x cols) from nnz triplets (ri[k], ci[k], v[k]); duplicates are summed, explicit
 * zeros kept.  Indices out of range are a programmer error (asserted).  A is overwritten (not
 * freed first); free with pn_csr_free. */
pn_status pn_csr_from_triplets(pn_csr *A, int rows, int cols, long nnz, const int *ri,
                               const int *ci, const double *v);
void pn_csr_free(pn_csr *A);
pn_status pn_csr_copy(pn_csr *dst, const pn_csr *src);
/* At = A^T (new matrix). */
pn_status pn_csr_transpose(pn_csr *At, const pn_csr *A);

/* y = A x.            x: cols, y: rows (overwritten). */
void pn_csr_matvec(const pn_csr *A, const double *x, double *y);
/* y = A^T x.          x: rows, y: cols (overwritten). */
void pn_csr_matvec_t(const pn_csr *A, const double *x, double *y);
/* Y = A X.            X: cols x C row-major, Y: rows x C row-major (overwritten). */
void pn_csr_matmat(const pn_csr *A, const double *X, double *Y, int C);
/* Value of A(i, j) (0 when not stored); O(log row length). */
double pn_csr_get(const pn_csr *A, int i, int j);

#endif
