/* src/nn/diffusion.c — spectral diffusion y = Phi exp(-lambda t) Phi^T (m . x) and its backward.
 *
 * Shape legend: nv vertices, K eigenpairs, C channels (see diffusion.h).  The two dense products
 * are GEMMs with the precomputed diag(m) Phi (nnops.h).
 */
#include "nn/diffusion.h"
#include "nn/gemm.h"

#include <math.h>

void pn_diffusion_clamp_times(pn_real *t, int C) {
    for (int c = 0; c < C; c++)
        if (!(t[c] >= (pn_real)PN_DIFFUSION_TIME_MIN)) t[c] = (pn_real)PN_DIFFUSION_TIME_MIN;
}

static inline double teff(pn_real t) {
    return t >= (pn_real)PN_DIFFUSION_TIME_MIN ? (double)t : (double)(pn_real)PN_DIFFUSION_TIME_MIN;
}

void pn_diffusion_forward(pn_real *y, pn_real *spec, const pn_real *x, const pn_real *t,
                          const pn_nn_ops *ops, int C) {
    const int nv = ops->nv, K = ops->K;
    pn_real *S = spec, *Sd = spec + (long)K * C;
    PN_ASSERT(y != x);
    pn_nn_gemm(1, 0, K, C, nv, 1, ops->evecs_m, K, x, C, 0, S, C); /* S = (m Phi)^T x */
#pragma omp parallel for schedule(static) if ((long)K * C > 4096)
    for (int k = 0; k < K; k++)
        for (int c = 0; c < C; c++) /* S' = E . S (K C exponentials) */
            Sd[(long)k * C + c] =
                (pn_real)(exp(-(double)ops->evals[k] * teff(t[c])) * S[(long)k * C + c]);
    pn_nn_gemm(0, 0, nv, C, K, 1, ops->evecs, K, Sd, C, 0, y, C); /* y = Phi S' */
}

void pn_diffusion_backward(pn_real *dx, pn_real *dt, const pn_real *dy, const pn_real *spec,
                           const pn_real *t, const pn_nn_ops *ops, int C, pn_real *scratch) {
    const int nv = ops->nv, K = ops->K;
    const pn_real *Sd = spec + (long)K * C;
    pn_real *dSd = scratch;
    pn_nn_gemm(1, 0, K, C, nv, 1, ops->evecs, K, dy, C, 0, dSd, C); /* dS' = Phi^T dy */
    if (dt) {
        for (int c = 0; c < C; c++) {
            double acc = 0;
            for (int k = 0; k < K; k++) /* dS'/dt_c = -lambda_k S'_kc */
                acc -= (double)ops->evals[k] * Sd[(long)k * C + c] * dSd[(long)k * C + c];
            dt[c] += (pn_real)acc;
        }
    }
    if (dx) {
#pragma omp parallel for schedule(static) if ((long)K * C > 4096)
        for (int k = 0; k < K; k++)
            for (int c = 0; c < C; c++) /* dS = E . dS' */
                dSd[(long)k * C + c] *= (pn_real)exp(-(double)ops->evals[k] * teff(t[c]));
        pn_nn_gemm(0, 0, nv, C, K, 1, ops->evecs_m, K, dSd, C, 1, dx, C); /* dx += m Phi dS */
    }
}
