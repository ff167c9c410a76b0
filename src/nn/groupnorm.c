/* src/nn/groupnorm.c — GroupNorm forward/backward per row (see groupnorm.h for the math).
 *
 * Shape legend: n rows, C channels, G groups, Cg = C / G.  Sums are accumulated in double.
 */
#include "nn/groupnorm.h"
#include "nn/act.h"

#ifdef _OPENMP
#include <omp.h>
#endif

#include <math.h>
#include <string.h>

/* Means mu[k] and reciprocal standard deviations r[k] = 1 / sqrt(var + eps) (biased variance)
 * of ng consecutive groups of Cg values, x[k Cg .. (k + 1) Cg): the statistics shared by the
 * plain and the fused forward.  A block of rows is one run of groups (rows are contiguous).
 * Each group's double sums run in eight partial sums (one SIMD register) added pairwise; the
 * groups are independent, so the passes over a block overlap their latencies (sum, square root,
 * division) instead of waiting for each group's chain in turn — one group at a time, that chain
 * was most of the layer's time. */
static void group_moments(const pn_real *x, int ng, int Cg, double eps, double *mu, double *r) {
    for (int k = 0; k < ng; k++) {
        const pn_real *xk = x + (long)k * Cg;
        double s[8] = {0, 0, 0, 0, 0, 0, 0, 0};
        int c = 0;
        for (; c + 8 <= Cg; c += 8)
            for (int j = 0; j < 8; j++) s[j] += xk[c + j];
        for (int j = 0; c < Cg; c++, j++) s[j] += xk[c];
        mu[k] = (((s[0] + s[4]) + (s[2] + s[6])) + ((s[1] + s[5]) + (s[3] + s[7]))) / Cg;
    }
    for (int k = 0; k < ng; k++) {
        const pn_real *xk = x + (long)k * Cg;
        const double m = mu[k];
        double q[8] = {0, 0, 0, 0, 0, 0, 0, 0};
        int c = 0;
        for (; c + 8 <= Cg; c += 8)
            for (int j = 0; j < 8; j++) {
                const double d = xk[c + j] - m;
                q[j] += d * d;
            }
        for (int j = 0; c < Cg; c++, j++) {
            const double d = xk[c] - m;
            q[j] += d * d;
        }
        r[k] = (((q[0] + q[4]) + (q[2] + q[6])) + ((q[1] + q[5]) + (q[3] + q[7]))) / Cg;
    }
    for (int k = 0; k < ng; k++) r[k] = 1.0 / sqrt(r[k] + eps);
}

/* Groups whose statistics one block of the forward computes before normalising them. */
#define GN_BLOCK_GROUPS 64

void pn_groupnorm_forward(pn_real *y, pn_real *xhat, pn_real *rstd, const pn_real *x,
                          const pn_real *gamma, const pn_real *beta, int n, int C, int G,
                          double eps) {
    PN_ASSERT(G > 0 && C % G == 0);
    const int Cg = C / G;
    double mu[GN_BLOCK_GROUPS], r[GN_BLOCK_GROUPS];
    for (int i = 0; i < n; i++) {
        for (int g0 = 0; g0 < G; g0 += GN_BLOCK_GROUPS) {
            const int ng = G - g0 < GN_BLOCK_GROUPS ? G - g0 : GN_BLOCK_GROUPS;
            group_moments(x + (long)i * C + (long)g0 * Cg, ng, Cg, eps, mu, r);
            for (int k = 0; k < ng; k++) {
                const int g = g0 + k;
                const long o = (long)i * C + (long)g * Cg;
                rstd[(long)i * G + g] = (pn_real)r[k];
                for (int c = 0; c < Cg; c++) {
                    const int ch = g * Cg + c;
                    const pn_real xh = (pn_real)((x[o + c] - mu[k]) * r[k]);
                    xhat[o + c] = xh;
                    y[o + c] = gamma[ch] * xh + beta[ch];
                }
            }
        }
    }
}

void pn_groupnorm_backward(pn_real *dx, pn_real *dgamma, pn_real *dbeta, const pn_real *dy,
                           const pn_real *xhat, const pn_real *rstd, const pn_real *gamma, int n,
                           int C, int G) {
    const int Cg = C / G;
    for (int i = 0; i < n; i++) {
        const pn_real *dyr = dy + (long)i * C, *xh = xhat + (long)i * C;
        if (dgamma)
            for (int c = 0; c < C; c++) dgamma[c] += dyr[c] * xh[c];
        if (dbeta)
            for (int c = 0; c < C; c++) dbeta[c] += dyr[c];
        if (!dx) continue;
        for (int g = 0; g < G; g++) {
            const int c0 = g * Cg;
            double m1 = 0, m2 = 0; /* mean(gh), mean(gh * xhat) */
            for (int c = c0; c < c0 + Cg; c++) {
                double gh = (double)dyr[c] * gamma[c];
                m1 += gh;
                m2 += gh * xh[c];
            }
            m1 /= Cg;
            m2 /= Cg;
            const double r = rstd[(long)i * G + g];
            for (int c = c0; c < c0 + Cg; c++) {
                double gh = (double)dyr[c] * gamma[c];
                dx[(long)i * C + c] += (pn_real)(r * (gh - m1 - xh[c] * m2));
            }
        }
    }
}

/* ---- fused GroupNorm + ReLU + dropout -------------------------------------------------------- */

void pn_groupnorm_relu_forward(pn_real *y, pn_real *xhat, pn_real *rstd, const pn_real *x,
                               const pn_real *gamma, const pn_real *beta, uint8_t *keep, double p,
                               pn_rng *rng, int n, int C, int G, double eps) {
    PN_ASSERT(G > 0 && C % G == 0);
    const int Cg = C / G;
    const int drop = rng && p > 0;
    if (drop) pn_dropout_mask(keep, (long)n * C, p, rng); /* serial: one stream */
    const pn_real scale = drop ? (pn_real)(1.0 / (1.0 - p)) : 1;
    /* blocks of rows: the statistics of all their groups first, then the normalising pass */
    const int rows = G < GN_BLOCK_GROUPS ? GN_BLOCK_GROUPS / G : 1;
    const int nblk = (n + rows - 1) / rows;
#pragma omp parallel for schedule(static) if ((long)n * C > 65536)
    for (int q = 0; q < nblk; q++) {
        const int i0 = q * rows, nr = n - i0 < rows ? n - i0 : rows;
        for (int g0 = 0; g0 < nr * G; g0 += GN_BLOCK_GROUPS) {   /* groups of the block */
            const int ng = nr * G - g0 < GN_BLOCK_GROUPS ? nr * G - g0 : GN_BLOCK_GROUPS;
            double mu[GN_BLOCK_GROUPS], r[GN_BLOCK_GROUPS];
            group_moments(x + (long)i0 * C + (long)g0 * Cg, ng, Cg, eps, mu, r);
            for (int k = 0; k < ng; k++) {
                const long gi = (long)i0 * G + g0 + k;       /* group index over all rows */
                const long o = gi * Cg;
                const int g = (int)(gi % G);
                rstd[gi] = (pn_real)r[k];
                const pn_real *ga = gamma + (long)g * Cg, *be = beta + (long)g * Cg;
                const double m = mu[k], rk = r[k];
                if (drop) {
                    const uint8_t *kp = keep + o;
#pragma omp simd
                    for (int c = 0; c < Cg; c++) {
                        const pn_real xh = (pn_real)((x[o + c] - m) * rk);
                        const pn_real a = ga[c] * xh + be[c];
                        xhat[o + c] = xh; /* may be x[o + c] itself: read above */
                        y[o + c] = a > 0 && kp[c] ? a * scale : 0;
                    }
                } else {
#pragma omp simd
                    for (int c = 0; c < Cg; c++) {
                        const pn_real xh = (pn_real)((x[o + c] - m) * rk);
                        const pn_real a = ga[c] * xh + be[c];
                        xhat[o + c] = xh;
                        y[o + c] = a > 0 ? a : 0;
                    }
                }
            }
        }
    }
}

void pn_groupnorm_relu_output(pn_real *y, const pn_real *xhat, const pn_real *gamma,
                              const pn_real *beta, const uint8_t *keep, double p, int n, int C) {
    const pn_real scale = keep ? (pn_real)(1.0 / (1.0 - p)) : 1;
#pragma omp parallel for schedule(static) if ((long)n * C > 65536)
    for (int i = 0; i < n; i++) {
        const long o = (long)i * C;
        const pn_real *xr = xhat + o;
        pn_real *yr = y + o;
        if (keep) {
            const uint8_t *kr = keep + o;
#pragma omp simd
            for (int c = 0; c < C; c++) {
                const pn_real a = gamma[c] * xr[c] + beta[c];
                yr[c] = a > 0 && kr[c] ? a * scale : 0;
            }
        } else {
#pragma omp simd
            for (int c = 0; c < C; c++) {
                const pn_real a = gamma[c] * xr[c] + beta[c];
                yr[c] = a > 0 ? a : 0;
            }
        }
    }
}

void pn_groupnorm_relu_backward(pn_real *dx, pn_real *dgamma, pn_real *dbeta, const pn_real *dy,
                                const pn_real *xhat, const pn_real *rstd, const pn_real *gamma,
                                const pn_real *beta, const uint8_t *keep, double p, int n, int C,
                                int G) {
    const int Cg = C / G;
    const pn_real scale = keep ? (pn_real)(1.0 / (1.0 - p)) : 1;
    /* per-thread partial sums of dgamma, dbeta, added in thread order (deterministic for a given
     * thread count) */
    int nth = 1;
#ifdef _OPENMP
    if ((long)n * C > 65536) nth = omp_get_max_threads();
#endif
    if (nth > 16) nth = 16;
    double part[16 * 2 * 256];
    const int use_part = C <= 256;
    if (use_part) memset(part, 0, sizeof(double) * 2 * (size_t)C * (size_t)nth);
#pragma omp parallel num_threads(nth) if (nth > 1)
    {
        int tid = 0;
#ifdef _OPENMP
        tid = omp_get_thread_num();
#endif
        double *pg = part + (long)tid * 2 * C, *pb = pg + C;
#pragma omp for schedule(static)
        for (int i = 0; i < n; i++) {
            const long o = (long)i * C;
            pn_real gl[256]; /* dy through dropout and ReLU (C <= 256 on this path) */
            pn_real *gh = use_part ? gl : NULL;
            if (gh) { /* C <= 256: every loop below is a SIMD loop over the channels */
                const pn_real *xr = xhat + o, *dyr = dy + o;
                const uint8_t *kr = keep ? keep + o : NULL;
                if (kr) {
#pragma omp simd
                    for (int c = 0; c < C; c++) {
                        const pn_real a = gamma[c] * xr[c] + beta[c];
                        gh[c] = a > 0 && kr[c] ? dyr[c] * scale : 0; /* d gn */
                    }
                } else {
#pragma omp simd
                    for (int c = 0; c < C; c++) {
                        const pn_real a = gamma[c] * xr[c] + beta[c];
                        gh[c] = a > 0 ? dyr[c] * scale : 0;
                    }
                }
#pragma omp simd
                for (int c = 0; c < C; c++) {
                    pg[c] += (double)gh[c] * xr[c];
                    pb[c] += gh[c];
                }
                for (int g = 0; g < G; g++) {
                    const int c0 = g * Cg;
                    double m1 = 0, m2 = 0; /* mean(gh gamma), mean(gh gamma xhat) */
#pragma omp simd reduction(+ : m1, m2)
                    for (int c = c0; c < c0 + Cg; c++) {
                        const double q = (double)gh[c] * gamma[c];
                        m1 += q;
                        m2 += q * xr[c];
                    }
                    m1 /= Cg;
                    m2 /= Cg;
                    const double r = rstd[(long)i * G + g];
                    pn_real *dxr = dx + o; /* may be dy: dy of this row is spent (in gh) */
#pragma omp simd
                    for (int c = c0; c < c0 + Cg; c++)
                        dxr[c] = (pn_real)(r * ((double)gh[c] * gamma[c] - m1 - xr[c] * m2));
                }
                continue;
            }
            for (int g = 0; g < G; g++) {
                const int c0 = g * Cg;
                double m1 = 0, m2 = 0; /* mean(gh gamma), mean(gh gamma xhat) */
                for (int c = c0; c < c0 + Cg; c++) {
                    const pn_real a = gamma[c] * xhat[o + c] + beta[c];
                    const pn_real d =
                        a > 0 && (!keep || keep[o + c]) ? dy[o + c] * scale : 0; /* d gn */
                    if (gh) {
                        gh[c] = d;
                        pg[c] += (double)d * xhat[o + c];
                        pb[c] += d;
                    } else {
#pragma omp critical(pn_gn_relu_params)
                        {
                            if (dgamma) dgamma[c] += d * xhat[o + c];
                            if (dbeta) dbeta[c] += d;
                        }
                    }
                    const double q = (double)d * gamma[c];
                    m1 += q;
                    m2 += q * xhat[o + c];
                }
                m1 /= Cg;
                m2 /= Cg;
                const double r = rstd[(long)i * G + g];
                for (int c = c0; c < c0 + Cg; c++) {
                    const pn_real a = gamma[c] * xhat[o + c] + beta[c];
                    const pn_real d = gh ? gh[c]
                                         : a > 0 && (!keep || keep[o + c]) ? dy[o + c] * scale : 0;
                    dx[o + c] = (pn_real)(r * ((double)d * gamma[c] - m1 - xhat[o + c] * m2));
                }
            }
        }
    }
    if (use_part)
        for (int t = 0; t < nth; t++)
            for (int c = 0; c < C; c++) {
                if (dgamma) dgamma[c] += (pn_real)part[(long)t * 2 * C + c];
                if (dbeta) dbeta[c] += (pn_real)part[(long)t * 2 * C + C + c];
            }
}
