/* src/linalg/sparse.c — CSR from triplets (counting sort by row, then per-row sort + merge). */
#include "linalg/sparse.h"

#include <stdlib.h>
#include <string.h>

void pn_csr_free(pn_csr *A) {
    if (!A) return;
    pn_free(A->rowptr);
    pn_free(A->col);
    pn_free(A->val);
    memset(A, 0, sizeof *A);
}

static pn_status csr_alloc(pn_csr *A, int rows, int cols, long nnz) {
    memset(A, 0, sizeof *A);
    A->rows = rows;
    A->cols = cols;
    A->nnz = nnz;
    A->rowptr = pn_calloc((size_t)rows + 1, sizeof *A->rowptr);
    A->col = pn_malloc_array((size_t)nnz, sizeof *A->col);
    A->val = pn_malloc_array((size_t)nnz, sizeof *A->val);
    if (!A->rowptr || !A->col || !A->val) { pn_csr_free(A); return PN_ERR_NOMEM; }
    return PN_OK;
}

typedef struct { int c; double v; } colval;
static int by_col(const void *a, const void *b) {
    int x = ((const colval *)a)->c, y = ((const colval *)b)->c;
    return (x > y) - (x < y);
}

pn_status pn_csr_from_triplets(pn_csr *A, int rows, int cols, long nnz, const int *ri,
                               const int *ci, const double *v) {
    pn_status s;
    pn_csr T;
    if ((s = csr_alloc(&T, rows, cols, nnz)) != PN_OK) { memset(A, 0, sizeof *A); return s; }
    for (long k = 0; k < nnz; k++) {
        PN_ASSERT(ri[k] >= 0 && ri[k] < rows && ci[k] >= 0 && ci[k] < cols);
        T.rowptr[ri[k] + 1]++;
    }
    for (int i = 0; i < rows; i++) T.rowptr[i + 1] += T.rowptr[i];
    long *next = pn_malloc_array((size_t)rows + 1, sizeof *next);
    colval *buf = pn_malloc_array((size_t)nnz + 1, sizeof *buf);
    if (!next || !buf) { pn_free(next); pn_free(buf); pn_csr_free(&T); return PN_ERR_NOMEM; }
    memcpy(next, T.rowptr, ((size_t)rows + 1) * sizeof *next);
    for (long k = 0; k < nnz; k++) {
        long p = next[ri[k]]++;
        buf[p].c = ci[k];
        buf[p].v = v[k];
    }
    /* sort each row by column and merge duplicates, compacting in place */
    long out = 0;
    for (int i = 0; i < rows; i++) {
        long a = T.rowptr[i], b = T.rowptr[i + 1];
        qsort(buf + a, (size_t)(b - a), sizeof *buf, by_col);
        T.rowptr[i] = out;
        for (long p = a; p < b; p++) {
            if (out > T.rowptr[i] && T.col[out - 1] == buf[p].c) T.val[out - 1] += buf[p].v;
            else { T.col[out] = buf[p].c; T.val[out] = buf[p].v; out++; }
        }
    }
    T.rowptr[rows] = out;
    T.nnz = out;
    pn_free(next);
    pn_free(buf);
    *A = T;
    return PN_OK;
}

pn_status pn_csr_copy(pn_csr *dst, const pn_csr *src) {
    pn_status s = csr_alloc(dst, src->rows, src->cols, src->nnz);
    if (s != PN_OK) return s;
    memcpy(dst->rowptr, src->rowptr, ((size_t)src->rows + 1) * sizeof *src->rowptr);
    memcpy(dst->col, src->col, (size_t)src->nnz * sizeof *src->col);
    memcpy(dst->val, src->val, (size_t)src->nnz * sizeof *src->val);
    return PN_OK;
}

pn_status pn_csr_transpose(pn_csr *At, const pn_csr *A) {
    pn_status s = csr_alloc(At, A->cols, A->rows, A->nnz);
    if (s != PN_OK) return s;
    for (long k = 0; k < A->nnz; k++) At->rowptr[A->col[k] + 1]++;
    for (int j = 0; j < A->cols; j++) At->rowptr[j + 1] += At->rowptr[j];
    long *next = pn_malloc_array((size_t)A->cols + 1, sizeof *next);
    if (!next) { pn_csr_free(At); return PN_ERR_NOMEM; }
    memcpy(next, At->rowptr, ((size_t)A->cols + 1) * sizeof *next);
    for (int i = 0; i < A->rows; i++)   /* rows visited in order: columns of At come out sorted */
        for (long k = A->rowptr[i]; k < A->rowptr[i + 1]; k++) {
            long p = next[A->col[k]]++;
            At->col[p] = i;
            At->val[p] = A->val[k];
        }
    pn_free(next);
    return PN_OK;
}

void pn_csr_matvec(const pn_csr *A, const double *x, double *y) {
    for (int i = 0; i < A->rows; i++) {
        double acc = 0;
        for (long k = A->rowptr[i]; k < A->rowptr[i + 1]; k++) acc += A->val[k] * x[A->col[k]];
        y[i] = acc;
    }
}

void pn_csr_matvec_t(const pn_csr *A, const double *x, double *y) {
    memset(y, 0, (size_t)A->cols * sizeof *y);
    for (int i = 0; i < A->rows; i++)
        for (long k = A->rowptr[i]; k < A->rowptr[i + 1]; k++) y[A->col[k]] += A->val[k] * x[i];
}

void pn_csr_matmat(const pn_csr *A, const double *X, double *Y, int C) {
    for (int i = 0; i < A->rows; i++) {
        double *y = Y + (size_t)i * C;
        memset(y, 0, (size_t)C * sizeof *y);
        for (long k = A->rowptr[i]; k < A->rowptr[i + 1]; k++) {
            const double *x = X + (size_t)A->col[k] * C;
            double a = A->val[k];
            for (int c = 0; c < C; c++) y[c] += a * x[c];
        }
    }
}

double pn_csr_get(const pn_csr *A, int i, int j) {
    long lo = A->rowptr[i], hi = A->rowptr[i + 1];
    while (lo < hi) {
        long mid = (lo + hi) / 2;
        if (A->col[mid] < j) lo = mid + 1;
        else hi = mid;
    }
    return (lo < A->rowptr[i + 1] && A->col[lo] == j) ? A->val[lo] : 0.0;
}
