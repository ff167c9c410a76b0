/* src/nn/gemm.c — pn_real GEMM, and its naive twin.
 *
 * C = alpha op(A) op(B) + beta C (row-major).  Shapes: see gemm.h.  beta = 0 overwrites C
 * without reading it (NaNs in an uninitialised C do not propagate), as BLAS specifies.
 * float: oneDNN's dnnl_sgemm (docs/perf-log.md "Which GEMM library": 1.6-2.2x OpenBLAS's SGEMM on
 * this model's shapes at 2 threads, same AVX-512 ISA; tools/gemm-libs.sh).  oneDNN picks its ISA
 * from the CPU (OPENBLAS_CORETYPE does not apply to it; ONEDNN_MAX_CPU_ISA does) and runs one
 * thread inside an OpenMP parallel region, as OpenBLAS does.  double (the finite-difference test
 * build): OpenBLAS's cblas_dgemm; oneDNN has no double GEMM.
 */
#include "nn/gemm.h"
#if PN_REAL_IS_DOUBLE
#include <cblas.h>
#else
#include <oneapi/dnnl/dnnl.h>
#endif

void pn_nn_gemm(int transA, int transB, int M, int N, int Kd, pn_real alpha, const pn_real *A,
                int lda, const pn_real *B, int ldb, pn_real beta, pn_real *C, int ldc) {
    if (M <= 0 || N <= 0) return;
    if (Kd <= 0) { /* BLAS scales C by beta; do it here for the degenerate case */
        for (int i = 0; i < M; i++)
            for (int j = 0; j < N; j++)
                C[(long)i * ldc + j] = beta == 0 ? 0 : beta * C[(long)i * ldc + j];
        return;
    }
#if PN_REAL_IS_DOUBLE
    enum CBLAS_TRANSPOSE ta = transA ? CblasTrans : CblasNoTrans;
    enum CBLAS_TRANSPOSE tb = transB ? CblasTrans : CblasNoTrans;
    cblas_dgemm(CblasRowMajor, ta, tb, M, N, Kd, alpha, A, lda, B, ldb, beta, C, ldc);
#else
    /* beta = 0: oneDNN's kernels have a beta = 0 variant that writes C without reading it (also
     * when it splits K and sums partial products); tests/test_nn_layers.c "gemm_beta0_ignores_c"
     * checks it with NaN in C on this model's shapes, in and outside a parallel region.  A
     * memset before every such call had cost 4.6 % of a training step. */
    dnnl_status_t st = dnnl_sgemm(transA ? 'T' : 'N', transB ? 'T' : 'N', M, N, Kd, alpha, A, lda,
                                  B, ldb, beta, C, ldc);
    PN_ASSERT(st == dnnl_success);   /* only invalid shapes fail: a bug of the caller */
    (void)st;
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
