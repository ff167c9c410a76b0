/* src/nn/gemm.h — dense matrix products of the network in pn_real (oneDNN sgemm, OpenBLAS
 * dgemm).
 *
 * C = alpha * op(A) op(B) + beta * C, every matrix row-major, op(X) = X or X^T.
 * Shape legend: op(A) is M x Kd, op(B) is Kd x N, C is M x N; lda/ldb/ldc are row strides
 * (A is M x Kd stored with stride lda when not transposed, Kd x M when transposed).
 * pn_nn_gemm calls oneDNN's dnnl_sgemm in the float build and OpenBLAS's cblas_dgemm in the
 * double build (gemm.c says why);
 * pn_nn_gemm_naive is its plain-loop twin (accumulates in double) used by the tests.
 */
#ifndef PN_NN_GEMM_H
#define PN_NN_GEMM_H

#include "core/pn.h"

void pn_nn_gemm(int transA, int transB, int M, int N, int Kd, pn_real alpha, const pn_real *A,
                int lda, const pn_real *B, int ldb, pn_real beta, pn_real *C, int ldc);
void pn_nn_gemm_naive(int transA, int transB, int M, int N, int Kd, pn_real alpha, const pn_real *A,
                      int lda, const pn_real *B, int ldb, pn_real beta, pn_real *C, int ldc);

#endif
