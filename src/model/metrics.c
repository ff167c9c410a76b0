/* src/model/metrics.c — Hausdorff and Chamfer distances between vertex sets (brute force). */
#include "model/metrics.h"

#include <math.h>

/* out[i] = min_j |A_i - B_j|^2 */
static void nearest_sq(const double *A, int na, const double *B, int nb, double *out_max,
                       double *out_sum) {
    double mx = 0, sum = 0;
#pragma omp parallel for reduction(max : mx) reduction(+ : sum) schedule(static)
    for (int i = 0; i < na; i++) {
        double best = INFINITY;
        const double *a = A + 3 * (long)i;
        for (int j = 0; j < nb; j++) {
            const double *b = B + 3 * (long)j;
            double x = a[0] - b[0], y = a[1] - b[1], z = a[2] - b[2], d = x * x + y * y + z * z;
            if (d < best) best = d;
        }
        if (best > mx) mx = best;
        sum += best;
    }
    *out_max = mx;
    *out_sum = sum;
}

double pn_hausdorff_distance(const double *A, int na, const double *B, int nb) {
    double m1, m2, s;
    nearest_sq(A, na, B, nb, &m1, &s);
    nearest_sq(B, nb, A, na, &m2, &s);
    return sqrt(m1 > m2 ? m1 : m2);
}

double pn_chamfer_distance(const double *A, int na, const double *B, int nb) {
    double m, s1, s2;
    nearest_sq(A, na, B, nb, &m, &s1);
    nearest_sq(B, nb, A, na, &m, &s2);
    return s1 / na + s2 / nb;
}

double pn_mse_vertex(const double *A, const double *B, int n, int centre) {
    double ma[3] = {0, 0, 0}, mb[3] = {0, 0, 0}, sq = 0;
    if (n <= 0) return NAN;
    if (centre)
        for (int v = 0; v < n; v++)
            for (int k = 0; k < 3; k++) { ma[k] += A[3 * v + k] / n; mb[k] += B[3 * v + k] / n; }
    for (int v = 0; v < n; v++)
        for (int k = 0; k < 3; k++) {
            double d = (A[3 * v + k] - ma[k]) - (B[3 * v + k] - mb[k]);
            sq += d * d;
        }
    return sq / n;
}

void pn_mse_vertex_split(const double *A, const double *B, int n, const uint8_t *sel, double *in,
                         double *out) {
    double s[2] = {0, 0};
    long c[2] = {0, 0};
    for (int v = 0; v < n; v++) {
        int k = sel[v] ? 0 : 1;
        for (int a = 0; a < 3; a++) {
            double d = A[3 * v + a] - B[3 * v + a];
            s[k] += d * d;
        }
        c[k]++;
    }
    *in = c[0] ? s[0] / c[0] : NAN;
    *out = c[1] ? s[1] / c[1] : NAN;
}

static void tri_normal(const double *P, const int32_t *f, double n[3], double *area) {
    const double *a = P + 3 * f[0], *b = P + 3 * f[1], *c = P + 3 * f[2];
    double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, w[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    n[0] = u[1] * w[2] - u[2] * w[1];
    n[1] = u[2] * w[0] - u[0] * w[2];
    n[2] = u[0] * w[1] - u[1] * w[0];
    double l = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    *area = 0.5 * l;
    if (l > 0) for (int k = 0; k < 3; k++) n[k] /= l;
}

pn_distortion pn_mesh_distortion(const double *A, const double *B, const int32_t *F, int nf,
                                 const uint8_t *sel) {
    pn_distortion d = {0, 0, 0};
    double se = 0, sa = 0, sn = 0;
    long ne = 0, na = 0;
    for (int t = 0; t < nf; t++) {
        if (sel && !sel[t]) continue;
        const int32_t *f = F + 3 * t;
        for (int k = 0; k < 3; k++) {
            const double *a0 = A + 3 * f[k], *a1 = A + 3 * f[(k + 1) % 3];
            const double *b0 = B + 3 * f[k], *b1 = B + 3 * f[(k + 1) % 3];
            double la = 0, lb = 0;
            for (int q = 0; q < 3; q++) {
                la += (a1[q] - a0[q]) * (a1[q] - a0[q]);
                lb += (b1[q] - b0[q]) * (b1[q] - b0[q]);
            }
            if (lb > 0) { se += fabs(sqrt(la / lb) - 1); ne++; }
        }
        double nA[3], nB[3], aA, aB;
        tri_normal(A, f, nA, &aA);
        tri_normal(B, f, nB, &aB);
        if (aB > 0) {
            sa += fabs(aA / aB - 1);
            double c = nA[0] * nB[0] + nA[1] * nB[1] + nA[2] * nB[2];
            c = c > 1 ? 1 : c < -1 ? -1 : c;
            sn += acos(c) * 180.0 / M_PI;
            na++;
        }
    }
    d.edge = ne ? se / ne : NAN;
    d.area = na ? sa / na : NAN;
    d.normal_deg = na ? sn / na : NAN;
    return d;
}
