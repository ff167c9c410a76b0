/* src/nn/gemm.c — pn_real GEMM through CBLAS, and its naive twin.
 *
 * C = alpha op(A) op(B) + beta C (row-major).  Shapes: see gemm.h.  beta = 0 overwrites C
 * without reading it (NaNs in an uninitialised C do not propagate), as BLAS specifies.
 */
#include "nn/gemm.h"

#include <cblas.h>

void pn_nn_gemm(int transA, int transB, int M, int N, int Kd, pn_real alpha, const pn_real *A,
                int lda, const pn_real *B, int ldb, pn_real beta, pn_real *C, int ldc) {
    if (M <= 0 || N <= 0) return;
    if (Kd <= 0) { /* BLAS scales C by beta; do it here for the degenerate case */
        for (int i = 0; i < M; i++)
            for (int j = 0; j < N; j++)
                C[(long)i * ldc + j] = beta == 0 ? 0 : beta * C[(long)i * ldc + j];
        return;
    }
    enum CBLAS_TRANSPOSE ta = transA ? CblasTrans : CblasNoTrans;
    enum CBLAS_TRANSPOSE tb = transB ? CblasTrans : CblasNoTrans;
#if PN_REAL_IS_DOUBLE
    cblas_dgemm(CblasRowMajor, ta, tb, M, N, Kd, alpha, A, lda, B, ldb, beta, C, ldc);
#else
    cblas_sgemm(CblasRowMajor, ta, tb, M, N, Kd, alpha, A, lda, B, ldb, beta, C, ldc);
#endif
}

void pn_nn_gemm_naive(int transA, int transB, int M, int N, int Kd, pn_real alpha, const pn_real *A,
                      int lda, const pn_real *B, int ldb, pn_real beta, pn_real *C, int ldc) {
    for (int i = 0; i < M; i++) {
        for (int j = 0; j < N; j++) {
            double acc = 0;
            for (int k = 0; k < Kd; k++) {
                double a = transA ? A[(long)k * lda + i] : A[(long)i * lda + k];
                double b = transB ? B[(long)j * ldb + k] : B[(long)k * ldb + j];
                acc += a * b;
            }
            pn_real *c = &C[(long)i * ldc + j];
            *c = (pn_real)(alpha * acc + (beta == 0 ? 0.0 : (double)beta * *c));
        }
    }
}
