/* src/nn/groupnorm.c — GroupNorm forward/backward per row (see groupnorm.h for the math).
 *
 * Shape legend: n rows, C channels, G groups, Cg = C / G.  Sums are accumulated in double.
 */
#include "nn/groupnorm.h"

#include <math.h>

void pn_groupnorm_forward(pn_real *y, pn_real *xhat, pn_real *rstd, const pn_real *x,
                          const pn_real *gamma, const pn_real *beta, int n, int C, int G,
                          double eps) {
    PN_ASSERT(G > 0 && C % G == 0);
    const int Cg = C / G;
    for (int i = 0; i < n; i++) {
        for (int g = 0; g < G; g++) {
            const long o = (long)i * C + (long)g * Cg;
            double mu = 0, var = 0;
            for (int c = 0; c < Cg; c++) mu += x[o + c];
            mu /= Cg;
            for (int c = 0; c < Cg; c++) {
                double d = x[o + c] - mu;
                var += d * d;
            }
            var /= Cg;
            const double r = 1.0 / sqrt(var + eps);
            rstd[(long)i * G + g] = (pn_real)r;
            for (int c = 0; c < Cg; c++) {
                const int ch = g * Cg + c;
                const pn_real xh = (pn_real)((x[o + c] - mu) * r);
                xhat[o + c] = xh;
                y[o + c] = gamma[ch] * xh + beta[ch];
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
