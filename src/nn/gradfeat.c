/* src/nn/gradfeat.c — gradient features g = tanh(u.b_re + v.b_im) with the complex A_re/A_im map.
 *
 * Shape legend: n vertices, C channels (see gradfeat.h).  Four GEMMs forward (8 n C^2 FLOP),
 * eight backward.
 */
#include "nn/gradfeat.h"
#include "core/simd.h"
#include "nn/act.h"
#include "nn/gemm.h"

#include <math.h>

PN_SIMD_CLONES
void pn_gradfeat_forward(pn_real *g, pn_real *bre, pn_real *bim, const pn_real *u, const pn_real *v,
                         const pn_real *Are, const pn_real *Aim, int n, int C) {
    pn_nn_gemm(0, 1, n, C, C, 1, u, C, Are, C, 0, bre, C); /* b_re = u Are^T */
    pn_nn_gemm(0, 1, n, C, C, 1, v, C, Are, C, 0, bim, C); /* b_im = v Are^T */
    if (Aim) {
        pn_nn_gemm(0, 1, n, C, C, -1, v, C, Aim, C, 1, bre, C); /* b_re -= v Aim^T */
        pn_nn_gemm(0, 1, n, C, C, 1, u, C, Aim, C, 1, bim, C);  /* b_im += u Aim^T */
    }
    /* on the calling thread: the DiffusionNet block calls this on tiles of rows, one tile per
     * OpenMP thread (a nested "parallel for simd" there ran as a scalar loop) */
    const long N = (long)n * C;
#pragma omp simd
    for (long i = 0; i < N; i++) g[i] = pn_tanh_real(u[i] * bre[i] + v[i] * bim[i]);
}

void pn_gradfeat_backward(pn_real *du, pn_real *dv, pn_real *dAre, pn_real *dAim, const pn_real *dg,
                          const pn_real *g, const pn_real *bre, const pn_real *bim,
                          const pn_real *u, const pn_real *v, const pn_real *Are,
                          const pn_real *Aim, int n, int C, pn_real *scratch) {
    const long N = (long)n * C;
    pn_real *dbre = scratch, *dbim = scratch + N;
#pragma omp parallel for simd schedule(static) if (N > 65536)
    for (long i = 0; i < N; i++) {
        const pn_real dp = dg[i] * (1 - g[i] * g[i]); /* d(pre-tanh) */
        dbre[i] = dp * u[i];
        dbim[i] = dp * v[i];
        if (du) du[i] += dp * bre[i];
        if (dv) dv[i] += dp * bim[i];
    }
    /* b_re = u Are^T - v Aim^T ; b_im = v Are^T + u Aim^T  (without rotations: Aim = 0) */
    if (du) pn_nn_gemm(0, 0, n, C, C, 1, dbre, C, Are, C, 1, du, C); /* du += dbre Are */
    if (dv) pn_nn_gemm(0, 0, n, C, C, 1, dbim, C, Are, C, 1, dv, C); /* dv += dbim Are */
    if (dAre) {
        pn_nn_gemm(1, 0, C, C, n, 1, dbre, C, u, C, 1, dAre, C); /* dAre += dbre^T u */
        pn_nn_gemm(1, 0, C, C, n, 1, dbim, C, v, C, 1, dAre, C); /* dAre += dbim^T v */
    }
    if (Aim) {
        if (du) pn_nn_gemm(0, 0, n, C, C, 1, dbim, C, Aim, C, 1, du, C);  /* du += dbim Aim */
        if (dv) pn_nn_gemm(0, 0, n, C, C, -1, dbre, C, Aim, C, 1, dv, C); /* dv -= dbre Aim */
        if (dAim) {
            pn_nn_gemm(1, 0, C, C, n, 1, dbim, C, u, C, 1, dAim, C);  /* dAim += dbim^T u */
            pn_nn_gemm(1, 0, C, C, n, -1, dbre, C, v, C, 1, dAim, C); /* dAim -= dbre^T v */
        }
    }
}

PN_SIMD_CLONES
void pn_gradfeat_backward_rows(pn_real *du, pn_real *dv, pn_real *dbre, pn_real *dbim,
                               const pn_real *dg, const pn_real *g, const pn_real *bre,
                               const pn_real *bim, const pn_real *u, const pn_real *v,
                               const pn_real *Are, const pn_real *Aim, int n, int C) {
    const long N = (long)n * C;
#pragma omp simd
    for (long i = 0; i < N; i++) {
        const pn_real dp = dg[i] * (1 - g[i] * g[i]); /* d(pre-tanh) */
        dbre[i] = dp * u[i];
        dbim[i] = dp * v[i];
        du[i] = dp * bre[i];
        dv[i] = dp * bim[i];
    }
    pn_nn_gemm(0, 0, n, C, C, 1, dbre, C, Are, C, 1, du, C); /* du += dbre Are */
    pn_nn_gemm(0, 0, n, C, C, 1, dbim, C, Are, C, 1, dv, C); /* dv += dbim Are */
    if (Aim) {
        pn_nn_gemm(0, 0, n, C, C, 1, dbim, C, Aim, C, 1, du, C);  /* du += dbim Aim */
        pn_nn_gemm(0, 0, n, C, C, -1, dbre, C, Aim, C, 1, dv, C); /* dv -= dbre Aim */
    }
}

void pn_gradfeat_backward_weights(pn_real *dAre, pn_real *dAim, const pn_real *dbre,
                                  const pn_real *dbim, const pn_real *u, const pn_real *v, int n,
                                  int C) {
    pn_nn_gemm(1, 0, C, C, n, 1, dbre, C, u, C, 1, dAre, C); /* dAre += dbre^T u */
    pn_nn_gemm(1, 0, C, C, n, 1, dbim, C, v, C, 1, dAre, C); /* dAre += dbim^T v */
    if (dAim) {
        pn_nn_gemm(1, 0, C, C, n, 1, dbim, C, u, C, 1, dAim, C);  /* dAim += dbim^T u */
        pn_nn_gemm(1, 0, C, C, n, -1, dbre, C, v, C, 1, dAim, C); /* dAim -= dbre^T v */
    }
}
