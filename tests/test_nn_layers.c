/* tests/test_nn_layers.c — kernel twins, dropout, parameters and init, operators, outputs, Adam.
 *
 * Every optimised kernel (GEMM, linear, transposed SpMM) against its plain-loop twin; invariants
 * of the layers and of the parameter table (the reference's parameter counts, PyTorch's init
 * rules); the spectral aggregation's normalisation; a hand-computed Adam/AdamW step.
 * Shape legend: n rows, C channels, nv vertices, nf faces, K eigenpairs.
 */
#include "test_nn_util.h"
#include "core/rng.h"
#include "nn/act.h"
#include "nn/groupnorm.h"
#include "nn/adam.h"
#include "nn/diffnet.h"
#include "nn/gemm.h"
#include "nn/linear.h"

#ifdef _OPENMP
#include <omp.h>
#endif
#include <math.h>
#include <stdlib.h>
#include <string.h>

/* float build: products of <= 40 terms of |x| <= 1 differ by a few ulps of the sum's scale */
#define KTOL (PN_REAL_IS_DOUBLE ? 1e-13 : 1e-5)

static pn_real *rnd(long n, pn_rng *r) {
    pn_real *x = pn_malloc_array((size_t)n + 1, sizeof *x);
    for (long i = 0; i < n; i++) x[i] = (pn_real)pn_rng_range(r, -1, 1);
    return x;
}

PN_TEST(nn, gemm_vs_naive) {
    pn_rng r;
    pn_rng_init(&r, 1);
    const int M = 7, N = 5, Kd = 9, pad = 3;
    for (int ta = 0; ta < 2; ta++)
        for (int tb = 0; tb < 2; tb++) {
            int lda = (ta ? M : Kd) + pad, ldb = (tb ? Kd : N) + pad, ldc = N + pad;
            pn_real *A = rnd((long)(ta ? Kd : M) * lda, &r),
                    *B = rnd((long)(tb ? N : Kd) * ldb, &r);
            pn_real *C1 = rnd((long)M * ldc, &r),
                    *C2 = pn_malloc_array((size_t)M * ldc, sizeof *C2);
            memcpy(C2, C1, (size_t)M * ldc * sizeof *C2);
            pn_nn_gemm(ta, tb, M, N, Kd, (pn_real)0.7, A, lda, B, ldb, (pn_real)-0.3, C1, ldc);
            pn_nn_gemm_naive(ta, tb, M, N, Kd, (pn_real)0.7, A, lda, B, ldb, (pn_real)-0.3, C2,
                             ldc);
            double *w = pn_real_to_double(C2, (long)M * ldc);
            pn_check_close_real(t, "gemm", C1, w, (long)M * ldc, KTOL, KTOL);
            pn_free(w);
            pn_free(A);
            pn_free(B);
            pn_free(C1);
            pn_free(C2);
        }
}

/* beta = 0 overwrites C without reading it (BLAS's rule; src/nn/gemm.c relies on the library
 * for it): C full of NaN on the shapes this model's GEMMs take (rows: a tile, the hand's faces;
 * columns: 9 .. 3C; depth: 1 .. 3C and a whole mesh for the weight gradients), on the calling
 * thread and inside an OpenMP parallel region (one library thread each), against the naive twin */
PN_TEST(nn, gemm_beta0_ignores_c) {
    pn_rng r;
    pn_rng_init(&r, 11);
    static const int dims[][3] = {{1, 1, 1},     {16, 9, 128}, {400, 128, 384}, {1574, 128, 128},
                                  {128, 384, 800}, {7, 5, 1},  {800, 128, 64},  {33, 129, 17},
                                  {1574, 9, 256}};
    for (size_t d = 0; d < sizeof dims / sizeof *dims; d++)
        for (int ta = 0; ta < 2; ta++)
            for (int tb = 0; tb < 2; tb++)
                for (int par = 0; par < 2; par++) {
                    const int M = dims[d][0], N = dims[d][1], Kd = dims[d][2];
                    const int lda = ta ? M : Kd, ldb = tb ? Kd : N, ldc = N + 1;
                    pn_real *A = rnd((long)M * Kd, &r), *B = rnd((long)Kd * N, &r);
                    pn_real *C1 = pn_malloc_array((size_t)M * ldc, sizeof *C1),
                            *C2 = pn_malloc_array((size_t)M * ldc, sizeof *C2);
                    for (long i = 0; i < (long)M * ldc; i++) C1[i] = C2[i] = (pn_real)NAN;
                    if (par) {
#pragma omp parallel num_threads(2)
                        {
#ifdef _OPENMP
                            if (omp_get_thread_num() == 0)
#endif
                                pn_nn_gemm(ta, tb, M, N, Kd, 1, A, lda, B, ldb, 0, C1, ldc);
                        }
                    } else {
                        pn_nn_gemm(ta, tb, M, N, Kd, (pn_real)-0.5, A, lda, B, ldb, 0, C1, ldc);
                    }
                    pn_nn_gemm_naive(ta, tb, M, N, Kd, par ? 1 : (pn_real)-0.5, A, lda, B, ldb,
                                     0, C2, ldc);
                    for (int i = 0; i < M; i++) /* the padding column stays NaN: skip it */
                        C1[(long)i * ldc + N] = C2[(long)i * ldc + N] = 0;
                    double *w = pn_real_to_double(C2, (long)M * ldc);
                    /* |terms| <= 1, <= 800 of them: a float sum is off by ~sqrt(K) ulps */
                    pn_check_close_real(t, "gemm beta=0", C1, w, (long)M * ldc,
                                        PN_REAL_IS_DOUBLE ? 1e-12 : 1e-4,
                                        PN_REAL_IS_DOUBLE ? 1e-12 : 1e-4);
                    pn_free(w);
                    pn_free(A);
                    pn_free(B);
                    pn_free(C1);
                    pn_free(C2);
                }
}

PN_TEST(nn, linear_vs_naive) {
    pn_rng r;
    pn_rng_init(&r, 2);
    const int n = 11, in = 13, out = 6;
    pn_real *x = rnd((long)n * in, &r), *W = rnd((long)out * in, &r), *b = rnd(out, &r);
    pn_real *dy = rnd((long)n * out, &r);
    pn_real y1[11 * 6], y2[11 * 6], dx1[11 * 13] = {0}, dx2[11 * 13] = {0};
    pn_real dW1[6 * 13] = {0}, dW2[6 * 13] = {0}, db1[6] = {0}, db2[6] = {0};
    for (int pass = 0; pass < 2; pass++) { /* twice: backward accumulates */
        pn_linear_forward(y1, x, W, pass ? NULL : b, n, in, out);
        pn_linear_forward_naive(y2, x, W, pass ? NULL : b, n, in, out);
        pn_linear_backward(dx1, dW1, db1, dy, x, W, n, in, out);
        pn_linear_backward_naive(dx2, dW2, db2, dy, x, W, n, in, out);
    }
    double *w;
    w = pn_real_to_double(y2, n * out);
    pn_check_close_real(t, "y", y1, w, n * out, KTOL, KTOL);
    pn_free(w);
    w = pn_real_to_double(dx2, n * in);
    pn_check_close_real(t, "dx", dx1, w, n * in, KTOL, KTOL);
    pn_free(w);
    w = pn_real_to_double(dW2, out * in);
    pn_check_close_real(t, "dW", dW1, w, out * in, KTOL, KTOL);
    pn_free(w);
    w = pn_real_to_double(db2, out);
    pn_check_close_real(t, "db", db1, w, out, KTOL, KTOL);
    pn_free(w);
    pn_free(x);
    pn_free(W);
    pn_free(b);
    pn_free(dy);
}

PN_TEST(nn, spmm_transpose_vs_scatter) {
    pn_nn_ops ops;
    CHECK_OK(t, pn_test_random_ops(&ops, 30, 10, 4, 5, 3));
    pn_rng r;
    pn_rng_init(&r, 3);
    const int C = 7;
    pn_real *X = rnd(30L * C, &r), *Y1 = rnd(30L * C, &r),
            *Y2 = pn_malloc_array(30 * C, sizeof *Y2);
    memcpy(Y2, Y1, 30 * C * sizeof *Y2);
    pn_nn_spmm(&ops.gxT, X, Y1, C, 1);
    pn_nn_spmm_t_naive(&ops.gx, X, Y2, C);
    double *w = pn_real_to_double(Y2, 30L * C);
    pn_check_close_real(t, "gradX^T X", Y1, w, 30L * C, KTOL, KTOL);
    pn_free(w);
    pn_free(X);
    pn_free(Y1);
    pn_free(Y2);
    pn_nn_ops_free(&ops);
}

/* The paired products on the union pattern against the single ones: U = gradX X, V = gradY X
 * row range by row range, and Y += gradX^T DU + gradY^T DV, with gradX and gradY on different
 * patterns (gradY misses entries of gradX and has its own). */
PN_TEST(nn, spmm2_vs_spmm) {
    enum { NV = 30, C = 7 };
    pn_rng r;
    pn_rng_init(&r, 4);
    int ri[3 * NV], ci[3 * NV], rj[3 * NV], cj[3 * NV];
    double vx[3 * NV], vy[3 * NV];
    int nx = 0, ny = 0;
    for (int i = 0; i < NV; i++)
        for (int d = 0; d < 3; d++) {
            const int j = (i + 1 + 7 * d + (int)pn_rng_below(&r, 5)) % NV;
            if (d < 2) { ri[nx] = i; ci[nx] = j; vx[nx++] = pn_rng_range(&r, -1, 1); }
            if (d > 0) { rj[ny] = i; cj[ny] = j; vy[ny++] = pn_rng_range(&r, -1, 1); }
        }
    pn_csr GX = {0}, GY = {0};
    CHECK_OK(t, pn_csr_from_triplets(&GX, NV, NV, nx, ri, ci, vx));
    CHECK_OK(t, pn_csr_from_triplets(&GY, NV, NV, ny, rj, cj, vy));
    double ev[2] = {0, 1}, E[2 * NV] = {0}, m[NV];
    for (int i = 0; i < NV; i++) m[i] = 1;
    pn_nn_ops o;
    CHECK_OK(t, pn_nn_ops_init(&o, NV, 2, ev, E, m, &GX, &GY, 0, NULL, NULL));
    CHECK(t, o.gxy.nnz >= o.gx.nnz && o.gxy.nnz >= o.gy.nnz &&
                 o.gxy.nnz <= o.gx.nnz + o.gy.nnz,
          "union pattern: %ld entries for %ld and %ld", o.gxy.nnz, o.gx.nnz, o.gy.nnz);
    pn_real *X = rnd((long)NV * C, &r), *U = rnd((long)NV * C, &r), *V = rnd((long)NV * C, &r);
    pn_real *U1 = pn_malloc_array((size_t)NV * C, sizeof *U1),
            *V1 = pn_malloc_array((size_t)NV * C, sizeof *V1);
    pn_nn_spmm2_rows(&o.gxy, X, U, V, C, 0, 11); /* two ranges: [0, 11), [11, NV) */
    pn_nn_spmm2_rows(&o.gxy, X, U, V, C, 11, NV);
    pn_nn_spmm(&o.gx, X, U1, C, 0);
    pn_nn_spmm(&o.gy, X, V1, C, 0);
    double *w = pn_real_to_double(U1, (long)NV * C);
    pn_check_close_real(t, "gradX X", U, w, (long)NV * C, KTOL, KTOL);
    pn_free(w);
    w = pn_real_to_double(V1, (long)NV * C);
    pn_check_close_real(t, "gradY X", V, w, (long)NV * C, KTOL, KTOL);
    pn_free(w);
    pn_real *Y = rnd((long)NV * C, &r), *Y1 = pn_malloc_array((size_t)NV * C, sizeof *Y1);
    memcpy(Y1, Y, (size_t)NV * C * sizeof *Y);
    pn_nn_spmm2_acc(&o.gxyT, U1, V1, Y, C);
    pn_nn_spmm_t_naive(&o.gx, U1, Y1, C);
    pn_nn_spmm_t_naive(&o.gy, V1, Y1, C);
    w = pn_real_to_double(Y1, (long)NV * C);
    pn_check_close_real(t, "gradX^T DU + gradY^T DV", Y, w, (long)NV * C, KTOL, KTOL);
    pn_free(w);
    pn_free(X);
    pn_free(U);
    pn_free(V);
    pn_free(U1);
    pn_free(V1);
    pn_free(Y);
    pn_free(Y1);
    pn_nn_ops_free(&o);
    pn_csr_free(&GX);
    pn_csr_free(&GY);
}

PN_TEST(nn, dropout) {
    enum { N = 20000 };
    pn_real *x = pn_malloc_array(N, sizeof *x), *y = pn_malloc_array(N, sizeof *y);
    pn_real *y2 = pn_malloc_array(N, sizeof *y2), *dx = pn_calloc(N, sizeof *dx);
    uint8_t *k = pn_malloc(N), *k2 = pn_malloc(N);
    for (int i = 0; i < N; i++) x[i] = (pn_real)(1 + i % 7);
    pn_dropout_forward(y, k, x, N, 0.5, NULL); /* eval: identity */
    int same = 1;
    for (int i = 0; i < N; i++) same &= y[i] == x[i] && k[i] == 1;
    CHECK(t, same, "eval-mode dropout is not the identity");
    pn_rng r;
    pn_rng_init(&r, 5);
    pn_dropout_forward(y, k, x, N, 0.5, &r);
    long kept = 0;
    int scaled = 1;
    for (int i = 0; i < N; i++) {
        kept += k[i];
        scaled &= k[i] ? y[i] == 2 * x[i] : y[i] == 0;
    }
    /* Binomial(20000, 0.5): sd 71; 5 sd */
    CHECK(t, labs(kept - N / 2) < 355, "kept %ld of %d with p = 0.5", kept, N);
    CHECK(t, scaled, "kept elements not scaled by 1/(1-p) or dropped ones not zero");
    pn_rng_init(&r, 5);
    pn_dropout_forward(y2, k2, x, N, 0.5, &r);
    CHECK(t, memcmp(k, k2, N) == 0, "same seed gave another mask");
    pn_dropout_backward(dx, x, k, N, 0.5);
    int bw = 1;
    for (int i = 0; i < N; i++) bw &= dx[i] == (k[i] ? 2 * x[i] : 0);
    CHECK(t, bw, "dropout backward is not keep/(1-p) * dy");
    pn_free(x);
    pn_free(y);
    pn_free(y2);
    pn_free(dx);
    pn_free(k);
    pn_free(k2);
}

/* The mask on the threaded path (> 64 Ki elements): the rate p, neighbours independent (lanes of
 * one value and across values), the same bytes at 1 and 2 threads, a fresh mask per call. */
PN_TEST(nn, dropout_mask_threads) {
    enum { N = 200003 };
    const double p = 0.3;
    uint8_t *k1 = pn_malloc(N), *k2 = pn_malloc(N), *k3 = pn_malloc(N);
    pn_rng r;
#ifdef _OPENMP
    const int threads = omp_get_max_threads();
    omp_set_num_threads(1);
#endif
    pn_rng_init(&r, 9);
    pn_dropout_mask(k1, N, p, &r);
#ifdef _OPENMP
    omp_set_num_threads(2);
#endif
    pn_rng_init(&r, 9);
    pn_dropout_mask(k2, N, p, &r);
    pn_dropout_mask(k3, N, p, &r);
#ifdef _OPENMP
    omp_set_num_threads(threads);
#endif
    CHECK(t, memcmp(k1, k2, N) == 0, "the mask differs between 1 and 2 threads");
    long kept = 0, same_next = 0, same_call = 0;
    for (long i = 0; i < N; i++) {
        kept += k2[i];
        if (i + 1 < N) same_next += k2[i] == k2[i + 1];
        same_call += k2[i] == k3[i];
    }
    /* Binomial(N, 0.7): sd 205; pairs agree with probability p^2 + (1-p)^2 = 0.58, sd 221; 5 sd */
    const double q = p * p + (1 - p) * (1 - p);
    CHECK(t, fabs(kept - (1 - p) * N) < 5 * sqrt(N * p * (1 - p)), "kept %ld of %d with p = %g",
          kept, N, p);
    CHECK(t, fabs(same_next - q * (N - 1)) < 5 * sqrt(N * q * (1 - q)),
          "neighbours agree %ld times of %d (expected %.0f)", same_next, N - 1, q * (N - 1));
    CHECK(t, fabs(same_call - q * N) < 5 * sqrt(N * q * (1 - q)),
          "two masks agree %ld times of %d (expected %.0f)", same_call, N, q * N);
    pn_free(k1);
    pn_free(k2);
    pn_free(k3);
}

/* The fused GroupNorm + ReLU + dropout kernel against the three unfused layers, forward and
 * backward, with and without dropout, on enough rows to take the threaded path. */
PN_TEST(nn, groupnorm_relu_fused_vs_unfused) {
    enum { N = 700, C = 128, G = 4 };
    const long NC = (long)N * C;
    pn_real *x = pn_malloc_array(NC, sizeof *x), *dy = pn_malloc_array(NC, sizeof *dy);
    pn_real *y1 = pn_malloc_array(NC, sizeof *y1), *xh1 = pn_malloc_array(NC, sizeof *xh1);
    pn_real *a1 = pn_malloc_array(NC, sizeof *a1), *y2 = pn_malloc_array(NC, sizeof *y2);
    pn_real *xh2 = pn_malloc_array(NC, sizeof *xh2), *y3 = pn_malloc_array(NC, sizeof *y3);
    pn_real *rs1 = pn_malloc_array((size_t)N * G, sizeof *rs1);
    pn_real *rs2 = pn_malloc_array((size_t)N * G, sizeof *rs2);
    pn_real *d1 = pn_calloc(NC, sizeof *d1), *d2 = pn_calloc(NC, sizeof *d2);
    pn_real *t1 = pn_calloc(NC, sizeof *t1);
    uint8_t *k1 = pn_malloc(NC), *k2 = pn_malloc(NC);
    pn_real gam[C], bet[C];
    pn_rng r;
    pn_rng_init(&r, 21);
    for (long i = 0; i < NC; i++) {
        x[i] = (pn_real)pn_rng_range(&r, -2, 3);
        dy[i] = (pn_real)pn_rng_range(&r, -1, 1);
    }
    for (int c = 0; c < C; c++) {
        gam[c] = (pn_real)pn_rng_range(&r, 0.5, 1.5);
        bet[c] = (pn_real)pn_rng_range(&r, -0.5, 0.5);
    }
    for (int drop = 0; drop < 2; drop++) {
        const double p = drop ? 0.5 : 0;
        pn_rng ra, rb;
        pn_rng_init(&ra, 9);
        pn_rng_init(&rb, 9);
        /* unfused: GN, ReLU, dropout; backward: dropout, ReLU, GN */
        pn_groupnorm_forward(a1, xh1, rs1, x, gam, bet, N, C, G, 1e-5);
        pn_relu_forward(a1, a1, NC);
        pn_dropout_forward(y1, k1, a1, NC, p, drop ? &ra : NULL);
        memset(t1, 0, (size_t)NC * sizeof *t1);
        memset(d1, 0, (size_t)NC * sizeof *d1);
        pn_real g1[C] = {0}, b1[C] = {0}, g2[C] = {0}, b2[C] = {0};
        pn_dropout_backward(t1, dy, k1, NC, p);
        memset(y3, 0, (size_t)NC * sizeof *y3);
        pn_relu_backward(y3, t1, a1, NC);
        pn_groupnorm_backward(d1, g1, b1, y3, xh1, rs1, gam, N, C, G);
        /* fused, in place (x copied into xh2 first, as the decoder does) */
        memcpy(xh2, x, (size_t)NC * sizeof *x);
        pn_groupnorm_relu_forward(y2, xh2, rs2, xh2, gam, bet, drop ? k2 : NULL, p,
                                  drop ? &rb : NULL, N, C, G, 1e-5);
        pn_groupnorm_relu_output(y3, xh2, gam, bet, drop ? k2 : NULL, p, N, C);
        memcpy(d2, dy, (size_t)NC * sizeof *dy);   /* dx may alias dy */
        pn_groupnorm_relu_backward(d2, g2, b2, d2, xh2, rs2, gam, bet, drop ? k2 : NULL, p, N, C,
                                   G);
        double ey = 0, er = 0, ex = 0, eg = 0, sx = 0, sg = 0;
        for (long i = 0; i < NC; i++) {
            ey = fmax(ey, fabs((double)y1[i] - y2[i]));
            er = fmax(er, fabs((double)y2[i] - y3[i]));
            ex = fmax(ex, fabs((double)d1[i] - d2[i]));
            sx = fmax(sx, fabs((double)d1[i]));
        }
        for (int c = 0; c < C; c++) {
            eg = fmax(eg, fmax(fabs((double)g1[c] - g2[c]), fabs((double)b1[c] - b2[c])));
            sg = fmax(sg, fmax(fabs((double)g1[c]), fabs((double)b1[c])));
        }
        CHECK(t, !drop || memcmp(k1, k2, (size_t)NC) == 0, "dropout masks differ");
        CHECK(t, ey <= 1e-5, "dropout %d: fused forward differs by %g", drop, ey);
        CHECK(t, er == 0, "dropout %d: rebuilt output differs from the forward's by %g", drop, er);
        CHECK(t, ex <= 1e-5 * sx, "dropout %d: fused dx differs by %g (scale %g)", drop, ex, sx);
        CHECK(t, eg <= 1e-4 * sg, "dropout %d: fused dgamma/dbeta differ by %g (scale %g)", drop, eg,
              sg);
        CHECK(t, sx > 0 && sg > 0, "degenerate case: zero gradients");
    }
    pn_free(x); pn_free(dy); pn_free(y1); pn_free(xh1); pn_free(a1); pn_free(y2); pn_free(xh2);
    pn_free(y3); pn_free(rs1); pn_free(rs2); pn_free(d1); pn_free(d2); pn_free(t1); pn_free(k1);
    pn_free(k2);
}

PN_TEST(nn, parameter_counts) {
    /* reference-spec §3.7: DiffusionNet(3 -> 64, C 128, 4 blocks) = 469,568; block = 115,200 */
    pn_params P = {0};
    pn_diffnet net;
    pn_diffnet_config c = pn_diffnet_config_default(3, 64);
    CHECK_OK(t, pn_diffnet_init(&net, &c, &P, "encoder."));
    CHECK(t, net.n_params == 469568, "DiffusionNet(3->64) has %ld parameters", net.n_params);
    CHECK(t, net.blk[1].t - net.blk[0].t == 115200, "block has %ld parameters",
          net.blk[1].t - net.blk[0].t);
    CHECK(t, pn_params_find(&P, "encoder.block_3.gradient_features.A_im.weight") != NULL,
          "A_im name");
    CHECK(t, pn_params_find(&P, "encoder.block_0.mlp.miniMLP_mlp_layer_002.bias") != NULL,
          "mlp name");
    const pn_param_tensor *w =
        pn_params_find(&P, "encoder.block_0.mlp.miniMLP_mlp_layer_000.weight");
    CHECK(t, w && w->shape[0] == 128 && w->shape[1] == 384, "mlp layer 0 is out x in = 128 x 384");
    pn_diffnet net2;
    pn_diffnet_config c2 = pn_diffnet_config_default(6, 64);
    c2.outputs_at = PN_OUTPUTS_AT_SPECTRAL; /* + Lin(256 -> 64) = 16,448 */
    CHECK_OK(t, pn_diffnet_init(&net2, &c2, &P, "encoder_def."));
    CHECK(t, net2.n_params == 469568 + 3 * 128 + 16448, "spectral C_in 6 net: %ld", net2.n_params);
    CHECK(t, P.total == net.n_params + net2.n_params, "total %ld", P.total);
    pn_diffnet net3;
    CHECK_FAILS(t, pn_diffnet_init(&net3, &c, &P, "encoder."), PN_ERR_INVALID, "registered twice");
    c.n_block = 0;
    CHECK_FAILS(t, pn_diffnet_init(&net3, &c, &P, "x."), PN_ERR_INVALID, "n_block 0");
    pn_params_free(&P);
}

PN_TEST(nn, init_rules) {
    pn_params P = {0};
    long a, b, z, o;
    int s1[2] = {200, 50}, s2[1] = {200}, s3[1] = {7};
    CHECK_OK(t, pn_params_add(&P, "w", 2, s1, PN_PARAM_INIT_UNIFORM, 50, &a));
    CHECK_OK(t, pn_params_add(&P, "b", 1, s2, PN_PARAM_INIT_UNIFORM, 50, &b));
    CHECK_OK(t, pn_params_add(&P, "t", 1, s3, PN_PARAM_INIT_ZEROS, 0, &z));
    CHECK_OK(t, pn_params_add(&P, "gamma", 1, s3, PN_PARAM_INIT_ONES, 0, &o));
    CHECK_OK(t, pn_params_alloc(&P));
    pn_params_init_values(&P, 42);
    const double bound = 1 / sqrt(50.0);
    double mx = 0, m2 = 0;
    for (long i = 0; i < 10000; i++) {
        mx = fmax(mx, fabs(P.data[a + i]));
        m2 += P.data[a + i] * P.data[a + i];
    }
    CHECK(t, mx <= bound && mx > 0.99 * bound, "max |w| %g, bound %g", mx, bound);
    /* U(-c, c) has variance c^2/3; 10000 draws: relative sd of the estimate ~ 0.9 % */
    CHECK(t, fabs(m2 / 10000 / (bound * bound / 3) - 1) < 0.05, "var %g", m2 / 10000);
    int zo = 1;
    for (int i = 0; i < 7; i++) zo &= P.data[z + i] == 0 && P.data[o + i] == 1;
    CHECK(t, zo, "zeros/ones init");
    pn_real w0 = P.data[a], b0 = P.data[b];
    pn_params_init_values(&P, 42);
    CHECK(t, P.data[a] == w0 && P.data[b] == b0, "same seed, other values");
    pn_params_init_values(&P, 43);
    CHECK(t, P.data[a] != w0, "another seed, same values");
    /* gradient helpers */
    for (long i = 0; i < P.total; i++) P.grad[i] = 1;
    double nrm = pn_params_grad_norm(&P);
    CHECK(t, fabs(nrm - sqrt((double)P.total)) < 1e-9 * nrm, "grad norm %g", nrm);
    double before = pn_params_clip_grad_norm(&P, 2.0);
    CHECK(t, before == nrm && fabs(pn_params_grad_norm(&P) - 2.0) < 1e-5, "clipped norm %g",
          pn_params_grad_norm(&P));
    pn_params_clip_grad_norm(&P, 100.0);
    CHECK(t, fabs(pn_params_grad_norm(&P) - 2.0) < 1e-5, "clip above the norm changed it");
    pn_params_zero_grad(&P);
    CHECK(t, pn_params_grad_norm(&P) == 0, "zero_grad");
    pn_params_free(&P);
}

PN_TEST(nn, ops_validation) {
    double evals[2] = {0, 1}, evecs[6] = {1, 0, 1, 0, 1, 0}, mass[3] = {1, 1, 1};
    int ri[3] = {0, 1, 2}, ci[3] = {1, 2, 0};
    double v[3] = {1, 1, 1};
    pn_csr G = {0}, G2 = {0};
    CHECK_OK(t, pn_csr_from_triplets(&G, 3, 3, 3, ri, ci, v));
    CHECK_OK(t, pn_csr_from_triplets(&G2, 2, 3, 2, ri, ci, v));
    int32_t F[3] = {0, 1, 3};
    double fa[1] = {1};
    pn_nn_ops o;
    CHECK_FAILS(t, pn_nn_ops_init(&o, 3, 2, evals, evecs, mass, &G, &G, 1, F, fa), PN_ERR_INVALID,
                "face 0: vertex index 3 out of range [0, 3)");
    mass[1] = 0;
    CHECK_FAILS(t, pn_nn_ops_init(&o, 3, 2, evals, evecs, mass, &G, &G, 0, NULL, NULL),
                PN_ERR_INVALID, "mass of vertex 1");
    mass[1] = 1;
    CHECK_FAILS(t, pn_nn_ops_init(&o, 3, 2, evals, evecs, mass, &G2, &G, 0, NULL, NULL),
                PN_ERR_INVALID, "gradX is 2x3");
    double evals4[4] = {0, 1, 2, 3}, evecs12[12] = {0};
    CHECK_FAILS(t, pn_nn_ops_init(&o, 3, 4, evals4, evecs12, mass, &G, &G, 0, NULL, NULL),
                PN_ERR_INVALID, "4 eigenpairs for 3 vertices");
    F[2] = 2;
    CHECK_OK(t, pn_nn_ops_init(&o, 3, 2, evals, evecs, mass, &G, &G, 1, F, fa));
    CHECK(t, o.mass_sum == 3 && o.area_sum == 1 && o.gxT.nnz == 3, "ops sums");
    /* gradX, gradY on one pattern (here the same matrix), and the faces around each vertex */
    CHECK(t, o.gxy.nnz == 3 && o.gxyT.nnz == 3, "pair pattern nnz %ld / %ld", o.gxy.nnz,
          o.gxyT.nnz);
    CHECK(t, o.vf_ptr[0] == 0 && o.vf_ptr[1] == 1 && o.vf_ptr[2] == 2 && o.vf_ptr[3] == 3 &&
                 o.vf_face[0] == 0 && o.vf_face[1] == 0 && o.vf_face[2] == 0,
          "vertex -> face lists of one triangle");
    pn_nn_ops_free(&o);
    pn_nn_ops_free(&o); /* idempotent */
    pn_csr_free(&G);
    pn_csr_free(&G2);
}

/* Spectral aggregation with a constant first eigenvector: p_1 must be the area-weighted mean of
 * the face outputs (reference-spec §4.3: e~^1 = sqrt(sum m) Phi_1 = 1). */
PN_TEST(nn, spectral_first_mode_is_area_mean) {
    pn_nn_ops ops;
    CHECK_OK(t, pn_test_random_ops(&ops, 12, 15, 4, 3, 9));
    for (int v = 0; v < ops.nv; v++) ops.evecs[(long)v * ops.K] = (pn_real)(1 / sqrt(ops.mass_sum));
    pn_params P = {0};
    pn_diffnet net;
    pn_diffnet_config c = pn_diffnet_config_default(3, 5);
    c.C_width = 8;
    c.n_block = 1;
    c.outputs_at = PN_OUTPUTS_AT_SPECTRAL;
    c.spectral_s = 3;
    CHECK_OK(t, pn_diffnet_init(&net, &c, &P, ""));
    CHECK_OK(t, pn_params_alloc(&P));
    pn_params_init_values(&P, 1);
    pn_diffnet_ws ws = {0};
    CHECK_OK(t, pn_diffnet_ws_reserve(&ws, &net, ops.nv, ops.nf, ops.K));
    pn_rng r;
    pn_rng_init(&r, 2);
    pn_real *x = rnd(ops.nv * 3L, &r), out[5];
    pn_diffnet_forward(&net, P.data, &ws, x, &ops, NULL, out);
    double want[5], got[5];
    for (int k = 0; k < 5; k++) {
        double acc = 0;
        for (int f = 0; f < ops.nf; f++) acc += (double)ops.farea[f] * ws.yf[(long)f * 5 + k];
        want[k] = acc / ops.area_sum;
        got[k] = ws.P[k];
    }
    check_close(t, "p_1 vs area-weighted mean", got, want, 5, KTOL, KTOL);
    /* and z = Lin(P): recompute with the naive linear */
    pn_real z[5];
    pn_linear_forward_naive(z, ws.P, P.data + net.agg_w, P.data + net.agg_b, 1, 15, 5);
    double *zw = pn_real_to_double(z, 5);
    pn_check_close_real(t, "z = Lin(P)", out, zw, 5, KTOL, KTOL);
    pn_free(zw);
    pn_free(x);
    pn_diffnet_ws_free(&ws);
    pn_params_free(&P);
    pn_nn_ops_free(&ops);
}

/* Outputs at faces / global mean agree with the vertex outputs of the same weights, and a
 * workspace reserved for a larger mesh gives the same results (reserve only grows). */
PN_TEST(nn, outputs_consistent_and_ws_reuse) {
    pn_nn_ops ops, big;
    CHECK_OK(t, pn_test_random_ops(&ops, 10, 14, 4, 3, 21));
    CHECK_OK(t, pn_test_random_ops(&big, 40, 60, 6, 3, 22));
    pn_params P = {0};
    pn_diffnet nv_net, nf_net, ng_net;
    pn_diffnet_config c = pn_diffnet_config_default(6, 4);
    c.C_width = 8;
    c.n_block = 2;
    CHECK_OK(t, pn_diffnet_init(&nv_net, &c, &P, ""));
    CHECK_OK(t, pn_params_alloc(&P));
    pn_params_init_values(&P, 3);
    nf_net = nv_net;
    nf_net.cfg.outputs_at = PN_OUTPUTS_AT_FACES;
    ng_net = nv_net;
    ng_net.cfg.outputs_at = PN_OUTPUTS_AT_GLOBAL_MEAN;
    pn_diffnet_ws ws = {0}, wsb = {0};
    CHECK_OK(t, pn_diffnet_ws_reserve(&ws, &nv_net, ops.nv, ops.nf, ops.K));
    pn_rng r;
    pn_rng_init(&r, 4);
    pn_real *x = rnd(ops.nv * 6L, &r), yv[40], yf[56], yg[4], yv2[40];
    pn_diffnet_forward(&nv_net, P.data, &ws, x, &ops, NULL, yv);
    pn_diffnet_ws_free(&ws);
    CHECK_OK(t, pn_diffnet_ws_reserve(&ws, &nf_net, ops.nv, ops.nf, ops.K));
    pn_diffnet_forward(&nf_net, P.data, &ws, x, &ops, NULL, yf);
    pn_diffnet_ws_free(&ws);
    CHECK_OK(t, pn_diffnet_ws_reserve(&ws, &ng_net, ops.nv, ops.nf, ops.K));
    pn_diffnet_forward(&ng_net, P.data, &ws, x, &ops, NULL, yg);
    double wf[56], wg[4] = {0}, gf[56], gg[4];
    for (int f = 0; f < ops.nf; f++)
        for (int k = 0; k < 4; k++) {
            wf[f * 4 + k] = ((double)yv[ops.F[3 * f] * 4 + k] + yv[ops.F[3 * f + 1] * 4 + k] +
                             yv[ops.F[3 * f + 2] * 4 + k]) /
                            3;
            gf[f * 4 + k] = yf[f * 4 + k];
        }
    for (int v = 0; v < ops.nv; v++)
        for (int k = 0; k < 4; k++) wg[k] += ops.mass[v] * (double)yv[v * 4 + k] / ops.mass_sum;
    for (int k = 0; k < 4; k++) gg[k] = yg[k];
    check_close(t, "faces = corner mean", gf, wf, 56, KTOL, KTOL);
    check_close(t, "global mean = mass-weighted mean", gg, wg, 4, KTOL, KTOL);
    CHECK_OK(t, pn_diffnet_ws_reserve(&wsb, &nv_net, big.nv, big.nf, big.K));
    pn_real *arena = wsb.arena;
    CHECK_OK(t, pn_diffnet_ws_reserve(&wsb, &nv_net, ops.nv, ops.nf, ops.K));
    CHECK(t, wsb.arena == arena && wsb.nv_cap == 40, "reserve shrank or reallocated");
    pn_diffnet_forward(&nv_net, P.data, &wsb, x, &ops, NULL, yv2);
    CHECK(t, memcmp(yv, yv2, sizeof yv) == 0, "a larger workspace changed the result");
    pn_free(x);
    pn_diffnet_ws_free(&ws);
    pn_diffnet_ws_free(&wsb);
    pn_params_free(&P);
    pn_nn_ops_free(&ops);
    pn_nn_ops_free(&big);
}

/* A block that keeps x_d, u, v, g, one that rebuilds them in the backward and one that rebuilds
 * b_re, b_im too (rebuild_b) give the same outputs and gradients bit for bit (training, with
 * dropout; spatial and pointwise blocks), and the workspace keeps them exactly up to its byte
 * bound. */
PN_TEST(nn, kept_activations_equal_rebuilt) {
    pn_nn_ops ops;
    CHECK_OK(t, pn_test_random_ops(&ops, 12, 16, 4, 3, 61));
    for (int pw = 0; pw < 2; pw++) {
        pn_params P = {0};
        pn_diffnet net;
        pn_diffnet_config c = pn_diffnet_config_default(3, 4);
        c.C_width = 8;
        c.n_block = 2;
        c.pointwise = pw;
        CHECK_OK(t, pn_diffnet_init(&net, &c, &P, ""));
        CHECK_OK(t, pn_params_alloc(&P));
        pn_params_init_values(&P, 12);
        pn_rng r;
        pn_rng_init(&r, 13);
        pn_real *x = rnd(ops.nv * 3L, &r), *dout = rnd(ops.nv * 4L, &r), out[3][48];
        pn_real *grad[3], *dx[3];
        const long bytes = 4L * ops.nv * c.C_width * (long)sizeof(pn_real); /* one block's */
        const long lim[3] = {bytes, bytes - 1, bytes - 1}; /* keeps, rebuilds, and b too */
        for (int k = 0; k < 3; k++) {
            pn_diffnet_ws ws = {0};
            ws.keep_max_bytes = lim[k];
            ws.rebuild_b = k == 2;
            CHECK_OK(t, pn_diffnet_ws_reserve(&ws, &net, ops.nv, ops.nf, ops.K));
            CHECK(t, ws.keeps == !k && (ws.blk[0].xd != NULL) == !k,
                  "keep_max_bytes %ld: keeps %d", lim[k], ws.keeps);
            CHECK(t, ws.keeps_b == (k < 2) && (ws.blk[1].bre != NULL) == (k < 2),
                  "rebuild_b %d: keeps_b %d", ws.rebuild_b, ws.keeps_b);
            pn_rng d;
            pn_rng_init(&d, 14);
            pn_diffnet_forward(&net, P.data, &ws, x, &ops, &d, out[k]);
            pn_params_zero_grad(&P);
            dx[k] = pn_calloc(ops.nv * 3L, sizeof *dx[k]);
            pn_diffnet_backward(&net, P.data, P.grad, &ws, dout, &ops, dx[k]);
            grad[k] = pn_malloc_array((size_t)P.total, sizeof *grad[k]);
            memcpy(grad[k], P.grad, (size_t)P.total * sizeof *P.grad);
            pn_diffnet_ws_free(&ws);
        }
        for (int k = 1; k < 3; k++) {
            CHECK(t, memcmp(out[0], out[k], (size_t)ops.nv * 4 * sizeof **out) == 0,
                  "pointwise %d, way %d: outputs differ", pw, k);
            CHECK(t, memcmp(grad[0], grad[k], (size_t)P.total * sizeof *grad[0]) == 0,
                  "pointwise %d, way %d: parameter gradients differ", pw, k);
            CHECK(t, memcmp(dx[0], dx[k], ops.nv * 3L * sizeof *dx[0]) == 0,
                  "pointwise %d, way %d: input gradients differ", pw, k);
        }
        for (int k = 0; k < 3; k++) {
            pn_free(grad[k]);
            pn_free(dx[k]);
        }
        pn_free(x);
        pn_free(dout);
        pn_params_free(&P);
    }
    pn_nn_ops_free(&ops);
}

/* First Adam step by hand: m = (1-b1) g, v = (1-b2) g^2, bias-corrected m^ = g, v^ = g^2, so
 * x1 = x0 - lr g / (|g| + eps); AdamW first scales x0 by (1 - lr wd); Adam adds wd x0 to g. */
PN_TEST(nn, adam_first_step_by_hand) {
    pn_real x[3] = {1, -2, 0.5}, g[3] = {0.5, 0.25, -4};
    const double lr = 0.1, eps = 1e-3, wd = 0.2;
    for (int mode = 0; mode < 3; mode++) {
        pn_adam a;
        CHECK_OK(t, pn_adam_init(&a, 3, lr, 0.9, 0.999, eps, mode ? wd : 0, mode == 2));
        pn_real y[3] = {x[0], x[1], x[2]};
        pn_adam_step(&a, y, g);
        double want[3], got[3];
        for (int i = 0; i < 3; i++) {
            double gi = g[i] + (mode == 1 ? wd * x[i] : 0);
            double x0 = mode == 2 ? x[i] * (1 - lr * wd) : x[i];
            want[i] = x0 - lr * gi / (fabs(gi) + eps);
            got[i] = y[i];
        }
        check_close(t,
                    mode == 0   ? "adam"
                    : mode == 1 ? "adam l2"
                                : "adamw",
                    got, want, 3, PN_REAL_IS_DOUBLE ? 1e-13 : 1e-6, 1e-7);
        pn_adam_free(&a);
    }
    pn_adam a;
    CHECK_FAILS(t, pn_adam_init(&a, 3, 0.1, 1.0, 0.999, 1e-8, 0, 0), PN_ERR_INVALID, "betas");
}

/* The float build's rational tanh against libm (its naive twin), over the whole range. */
PN_TEST(nn, tanh_fast_vs_libm) {
    enum { N = 200001 };
    pn_real *x = pn_malloc_array(N, sizeof *x), *y = pn_malloc_array(N, sizeof *y);
    pn_real *y2 = pn_malloc_array(N, sizeof *y2);
    for (int i = 0; i < N; i++) x[i] = (pn_real)(-12.0 + 24.0 * i / (N - 1));
    x[N / 2] = (pn_real)1e-5;
    pn_tanh_forward(y, x, N);
    pn_tanh_forward_naive(y2, x, N);
    double *w = pn_real_to_double(y2, N);
    /* documented bound 4e-7 (about 7 float ulps at |y| ~ 1); exact in the double build */
    pn_check_close_real(t, "tanh", y, w, N, 0, PN_REAL_IS_DOUBLE ? 0 : 5e-7);
    int odd = 1, bounded = 1;
    for (int i = 0; i < N; i++) {
        odd &= y[i] == -y[N - 1 - i] || i == N / 2 || N - 1 - i == N / 2;
        bounded &= y[i] >= -1 && y[i] <= 1;
    }
    CHECK(t, odd && bounded, "tanh not odd or not in [-1, 1]");
    pn_free(w);
    pn_free(x);
    pn_free(y);
    pn_free(y2);
}

PN_TEST(nn, align_eigenvector_signs) {
    pn_nn_ops a, b;
    CHECK_OK(t, pn_test_random_ops(&a, 20, 10, 5, 3, 31));
    CHECK_OK(t, pn_test_random_ops(&b, 20, 10, 5, 3, 31)); /* the same operators */
    for (int v = 0; v < 20; v++) {                         /* flip vectors 1 and 3 of b */
        b.evecs[v * 5 + 1] = -b.evecs[v * 5 + 1];
        b.evecs_m[v * 5 + 1] = -b.evecs_m[v * 5 + 1];
        b.evecs[v * 5 + 3] = -b.evecs[v * 5 + 3];
        b.evecs_m[v * 5 + 3] = -b.evecs_m[v * 5 + 3];
    }
    CHECK(t, pn_nn_ops_align_signs(&b, &a) == 2, "expected 2 flips");
    CHECK(t,
          memcmp(a.evecs, b.evecs, 100 * sizeof *a.evecs) == 0 &&
              memcmp(a.evecs_m, b.evecs_m, 100 * sizeof *a.evecs_m) == 0,
          "aligned vectors differ from the reference");
    CHECK(t, pn_nn_ops_align_signs(&b, &a) == 0, "aligning twice flipped again");
    pn_nn_ops_free(&a);
    pn_nn_ops_free(&b);
}

/* Backward accumulates: two samples' backward passes add up (gradient accumulation), and
 * pn_params_scale_grad(1/2) turns the sum into the mean. */
PN_TEST(nn, backward_accumulates) {
    pn_nn_ops ops;
    CHECK_OK(t, pn_test_random_ops(&ops, 10, 12, 4, 3, 41));
    pn_params P = {0};
    pn_diffnet net;
    pn_diffnet_config c = pn_diffnet_config_default(3, 4);
    c.C_width = 8;
    c.n_block = 2;
    c.outputs_at = PN_OUTPUTS_AT_SPECTRAL;
    c.spectral_s = 2;
    CHECK_OK(t, pn_diffnet_init(&net, &c, &P, ""));
    CHECK_OK(t, pn_params_alloc(&P));
    pn_params_init_values(&P, 8);
    pn_diffnet_ws ws = {0};
    CHECK_OK(t, pn_diffnet_ws_reserve(&ws, &net, ops.nv, ops.nf, ops.K));
    pn_rng r;
    pn_rng_init(&r, 9);
    pn_real *x = rnd(30, &r), out[4], dout[4] = {0.3f, -1, 0.5f, 2};
    pn_diffnet_forward(&net, P.data, &ws, x, &ops, NULL, out);
    pn_params_zero_grad(&P);
    pn_diffnet_backward(&net, P.data, P.grad, &ws, dout, &ops, NULL);
    double *once = pn_real_to_double(P.grad, P.total);
    pn_diffnet_backward(&net, P.data, P.grad, &ws, dout, &ops, NULL);
    pn_params_scale_grad(&P, 0.5);
    pn_check_close_real(t, "(g + g) / 2", P.grad, once, P.total, KTOL, KTOL);
    double nz = 0;
    for (long i = 0; i < P.total; i++) nz += once[i] != 0;
    CHECK(t, nz > 0.5 * P.total,
          "(sanity: the comparison is not vacuous) only %g of %ld gradients non-zero", nz, P.total);
    pn_free(once);
    pn_free(x);
    pn_diffnet_ws_free(&ws);
    pn_params_free(&P);
    pn_nn_ops_free(&ops);
}

/* Allocation failure injection (CSparse style): fail the n-th allocation of each constructor for
 * every n until it succeeds; each failure must return PN_ERR_NOMEM and leak nothing (the runner
 * checks the live-block count at the end). */
PN_TEST(nn, allocation_failures) {
    pn_nn_ops ops;
    CHECK_OK(t, pn_test_random_ops(&ops, 12, 10, 4, 3, 51));
    pn_diffnet_config c = pn_diffnet_config_default(3, 4);
    c.C_width = 8;
    c.n_block = 2;
    c.outputs_at = PN_OUTPUTS_AT_SPECTRAL;
    c.spectral_s = 2;
    int failures = 0, bad = 0;
    for (long n = 1; n < 200; n++) { /* layout + alloc + workspace */
        pn_params P = {0};
        pn_diffnet net;
        pn_diffnet_ws ws = {0};
        pn_alloc_fail_after(n);
        pn_status s = pn_diffnet_init(&net, &c, &P, "enc.");
        if (s == PN_OK) s = pn_params_alloc(&P);
        if (s == PN_OK) s = pn_diffnet_ws_reserve(&ws, &net, ops.nv, ops.nf, ops.K);
        pn_alloc_fail_after(0);
        pn_diffnet_ws_free(&ws);
        pn_params_free(&P);
        if (s == PN_OK) break;
        failures++;
        bad += s != PN_ERR_NOMEM;
    }
    CHECK(t, failures > 3 && bad == 0, "%d injected failures, %d not reported as NOMEM", failures,
          bad);
    pn_csr G = {0};
    int ri[2] = {0, 1}, ci[2] = {1, 0};
    double v[2] = {1, 2}, ev[2] = {0, 1}, E[4] = {1, 0, 1, 0}, m[2] = {1, 1};
    CHECK_OK(t, pn_csr_from_triplets(&G, 2, 2, 2, ri, ci, v));
    failures = bad = 0;
    for (long n = 1; n < 100; n++) { /* operators */
        pn_nn_ops o;
        pn_alloc_fail_after(n);
        pn_status s = pn_nn_ops_init(&o, 2, 2, ev, E, m, &G, &G, 0, NULL, NULL);
        pn_alloc_fail_after(0);
        pn_nn_ops_free(&o);
        if (s == PN_OK) break;
        failures++;
        bad += s != PN_ERR_NOMEM;
    }
    CHECK(t, failures > 3 && bad == 0, "ops: %d injected failures, %d not NOMEM", failures, bad);
    pn_csr_free(&G);
    pn_nn_ops_free(&ops);
}
