/* src/linalg/procrustes.c — rigid alignment of corresponding point sets (linalg/procrustes.h). */
#include "linalg/procrustes.h"
#include "linalg/rot3.h"

#include <math.h>
#include <string.h>

pn_status pn_procrustes_fit(const double *X, const double *Y, int n, double R[9], double t[3]) {
    static const double eye[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    memcpy(R, eye, sizeof eye);
    t[0] = t[1] = t[2] = 0;
    double cx[3] = {0, 0, 0}, cy[3] = {0, 0, 0}, A[9] = {0};
    for (long k = 0; k < 3L * n; k++)
        if (!isfinite(X[k]) || !isfinite(Y[k]))
            return PN_FAIL(PN_ERR_NUMERIC, "procrustes: point %ld has a non-finite coordinate",
                           k / 3);
    for (int v = 0; v < n; v++)
        for (int i = 0; i < 3; i++) cx[i] += X[3 * v + i] / n, cy[i] += Y[3 * v + i] / n;
    for (int v = 0; v < n; v++)
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++)
                A[3 * i + j] += (X[3 * v + i] - cx[i]) * (Y[3 * v + j] - cy[j]);
    double norm = 0;
    for (int k = 0; k < 9; k++) norm += A[k] * A[k];
    norm = sqrt(norm);
    if (norm > 0) {
        for (int k = 0; k < 9; k++) A[k] /= norm;   /* the polar factor does not depend on scale */
        pn_status s = pn_rot3_polar(A, R);
        if (s != PN_OK) return s;
    }
    for (int i = 0; i < 3; i++)
        t[i] = cx[i] - (R[3 * i] * cy[0] + R[3 * i + 1] * cy[1] + R[3 * i + 2] * cy[2]);
    return PN_OK;
}

void pn_procrustes_apply(const double R[9], const double t[3], const double *Y, int n, double *V) {
    for (int v = 0; v < n; v++) {
        const double y[3] = {Y[3 * v], Y[3 * v + 1], Y[3 * v + 2]};
        for (int i = 0; i < 3; i++)
            V[3 * v + i] = R[3 * i] * y[0] + R[3 * i + 1] * y[1] + R[3 * i + 2] * y[2] + t[i];
    }
}
