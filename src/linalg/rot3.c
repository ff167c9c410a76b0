/* src/linalg/rot3.c — polar rotation and rotation powers of 3x3 matrices (linalg/rot3.h). */
#include "linalg/rot3.h"

#include <lapacke.h>
#include <math.h>
#include <string.h>

static void identity(double R[9]) {
    static const double eye[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    memcpy(R, eye, sizeof eye);
}

static double det3(const double R[9]) {
    return R[0] * (R[4] * R[8] - R[5] * R[7]) - R[1] * (R[3] * R[8] - R[5] * R[6]) +
           R[2] * (R[3] * R[7] - R[4] * R[6]);
}

/* SVD route: every case, including det(A) <= 0. */
static pn_status polar_by_svd(const double A[9], double R[9]) {
    double S[9], s[3], U[9], Vt[9], superb[2];
    memcpy(S, A, sizeof S);
    lapack_int info = LAPACKE_dgesvd(LAPACK_ROW_MAJOR, 'A', 'A', 3, 3, S, 3, s, U, 3, Vt, 3, superb);
    if (info != 0) return PN_FAIL(PN_ERR_NUMERIC, "rot3: 3x3 SVD failed (info %d)", (int)info);
    for (int pass = 0; pass < 2; pass++) {
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) {
                double a = 0;
                for (int k = 0; k < 3; k++) a += U[3 * i + k] * Vt[3 * k + j];   /* U V^T */
                R[3 * i + j] = a;
            }
        if (det3(R) >= 0) break;
        for (int k = 0; k < 3; k++) U[3 * k + 2] = -U[3 * k + 2];   /* smallest singular pair */
    }
    return PN_OK;
}

/* Scaled Newton iteration X <- (g X + X^-T / g) / 2, g = sqrt(|X^-1|_F / |X|_F) (Higham), which
 * converges quadratically to the orthogonal polar factor when det(A) > 0: 1 when it did. */
static int polar_by_newton(const double A[9], double R[9]) {
    double X[9];
    memcpy(X, A, sizeof X);
    for (int it = 0; it < 40; it++) {
        const double d = det3(X);
        if (!(d > 0)) return 0;
        double C[9];   /* X^-T = cofactor(X) / det(X) */
        C[0] = (X[4] * X[8] - X[5] * X[7]) / d;
        C[1] = (X[5] * X[6] - X[3] * X[8]) / d;
        C[2] = (X[3] * X[7] - X[4] * X[6]) / d;
        C[3] = (X[2] * X[7] - X[1] * X[8]) / d;
        C[4] = (X[0] * X[8] - X[2] * X[6]) / d;
        C[5] = (X[1] * X[6] - X[0] * X[7]) / d;
        C[6] = (X[1] * X[5] - X[2] * X[4]) / d;
        C[7] = (X[2] * X[3] - X[0] * X[5]) / d;
        C[8] = (X[0] * X[4] - X[1] * X[3]) / d;
        double nx = 0, nc = 0;
        for (int k = 0; k < 9; k++) nx += X[k] * X[k], nc += C[k] * C[k];
        const double g = sqrt(sqrt(nc / nx));
        double change = 0;
        for (int k = 0; k < 9; k++) {
            const double v = 0.5 * (g * X[k] + C[k] / g);
            change += (v - X[k]) * (v - X[k]);
            X[k] = v;
        }
        if (change <= 1e-28) {   /* |X| = sqrt(3) at the fixed point */
            memcpy(R, X, sizeof X);
            return 1;
        }
    }
    return 0;
}

pn_status pn_rot3_polar(const double A[9], double R[9]) {
    identity(R);
    for (int k = 0; k < 9; k++)
        if (!isfinite(A[k])) return PN_FAIL(PN_ERR_NUMERIC, "rot3: non-finite matrix entry");
    if (polar_by_newton(A, R)) return PN_OK;
    return polar_by_svd(A, R);
}

void pn_rot3_power(const double R[9], double s, double Q[9]) {
    double c = 0.5 * (R[0] + R[4] + R[8] - 1);
    c = c > 1 ? 1 : c < -1 ? -1 : c;
    double th = acos(c);
    /* axis: the skew part (2 sin th) a, or near th = pi the largest column of R + I */
    double a[3] = {R[7] - R[5], R[2] - R[6], R[3] - R[1]};
    double n = sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
    if (th > 3.0 && n < 1e-6) {
        int best = 0;
        double bn = -1;
        for (int j = 0; j < 3; j++) {
            double col[3] = {R[j] + (j == 0), R[3 + j] + (j == 1), R[6 + j] + (j == 2)};
            double cn = col[0] * col[0] + col[1] * col[1] + col[2] * col[2];
            if (cn > bn) { bn = cn; best = j; }
        }
        a[0] = R[best] + (best == 0);
        a[1] = R[3 + best] + (best == 1);
        a[2] = R[6 + best] + (best == 2);
        n = sqrt(bn);
    }
    identity(Q);
    if (n == 0 || th == 0 || s == 0) return;
    for (int k = 0; k < 3; k++) a[k] /= n;
    double t = s * th, st = sin(t), ct = 1 - cos(t);
    double K[9] = {0, -a[2], a[1], a[2], 0, -a[0], -a[1], a[0], 0}, K2[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            double v = 0;
            for (int k = 0; k < 3; k++) v += K[3 * i + k] * K[3 * k + j];
            K2[3 * i + j] = v;
        }
    for (int k = 0; k < 9; k++) Q[k] += st * K[k] + ct * K2[k];
}
