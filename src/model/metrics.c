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
