/* tests/test_linalg_chol.c — CHOLMOD wrapper: residual of multi-column solves, symmetry of the
 * inverse (adjoint consistency), and the not-positive-definite report (status, not return value).
 * Shape legend: n order, C columns (column-major n x C). */
#include "test_util.h"

#include "core/rng.h"
#include "linalg/chol.h"

#include <math.h>
#include <string.h>

/* 2D grid Laplacian (n = g*g) + shift * I, as CSR. */
static pn_status grid_matrix(pn_csr *A, int g, double shift) {
    const int n = g * g;
    int ri[5 * 400], ci[5 * 400];
    double v[5 * 400];
    PN_ASSERT(n <= 400);
    long t = 0;
    for (int y = 0; y < g; y++)
        for (int x = 0; x < g; x++) {
            int i = y * g + x;
            double d = shift;
            const int nb[4][2] = {{x - 1, y}, {x + 1, y}, {x, y - 1}, {x, y + 1}};
            for (int k = 0; k < 4; k++) {
                if (nb[k][0] < 0 || nb[k][0] >= g || nb[k][1] < 0 || nb[k][1] >= g) continue;
                ri[t] = i;
                ci[t] = nb[k][1] * g + nb[k][0];
                v[t++] = -1;
                d += 1;
            }
            ri[t] = i;
            ci[t] = i;
            v[t++] = d;
        }
    return pn_csr_from_triplets(A, n, n, t, ri, ci, v);
}

PN_TEST(linalg, chol_solve) {
    pn_csr A;
    CHECK_OK(t, grid_matrix(&A, 15, 1e-3));
    pn_chol ch;
    CHECK_OK(t, pn_chol_factor(&ch, &A));
    CHECK(t, ch.n == 225 && ch.factor_nnz >= A.nnz / 2, "factor of order %d, fill %ld", ch.n,
          ch.factor_nnz);
    const int n = A.rows, C = 4;
    double B[225 * 4], X[225 * 4], AX[225];
    pn_rng r;
    pn_rng_init(&r, 3);
    for (int k = 0; k < n * C; k++) B[k] = pn_rng_normal(&r);
    memcpy(X, B, sizeof B);
    CHECK_OK(t, pn_chol_solve(&ch, X, C));
    double worst = 0, anorm = 0;
    for (long k = 0; k < A.nnz; k++) anorm = fmax(anorm, fabs(A.val[k]));
    for (int c = 0; c < C; c++) {
        pn_csr_matvec(&A, X + c * n, AX);
        double rn = 0, xn = 0;
        for (int i = 0; i < n; i++) {
            rn = fmax(rn, fabs(AX[i] - B[c * n + i]));
            xn = fmax(xn, fabs(X[c * n + i]));
        }
        worst = fmax(worst, rn / (anorm * xn));
    }
    CHECK(t, worst < 1e-13, "relative residual |b - Ax| / (|A| |x|) = %g", worst);
    pn_test_note_error(t, "chol residual", worst);
    /* <A^-1 b, c> = <b, A^-1 c> */
    double b1[225], c1[225], Ab[225], Ac[225];
    for (int i = 0; i < n; i++) {
        b1[i] = Ab[i] = pn_rng_normal(&r);
        c1[i] = Ac[i] = pn_rng_normal(&r);
    }
    CHECK_OK(t, pn_chol_solve(&ch, Ab, 1));
    CHECK_OK(t, pn_chol_solve(&ch, Ac, 1));
    double l = 0, rr = 0, sc = 0;
    for (int i = 0; i < n; i++) {
        l += Ab[i] * c1[i];
        rr += b1[i] * Ac[i];
        sc += fabs(Ab[i] * c1[i]);
    }
    CHECK(t, fabs(l - rr) <= 1e-13 * sc, "adjoint consistency %.17g vs %.17g", l, rr);
    pn_chol_free(&ch);
    pn_chol_free(&ch); /* idempotent */
    pn_csr_free(&A);
}

PN_TEST(linalg, chol_not_posdef) {
    pn_csr A;
    CHECK_OK(t, grid_matrix(&A, 6, -0.5)); /* Laplacian - 0.5 I: indefinite */
    pn_chol ch;
    CHECK_FAILS(t, pn_chol_factor(&ch, &A), PN_ERR_NUMERIC, "not positive definite at column");
    CHECK(t, ch.impl == NULL && ch.n == 0, "failed factor left zeroed");
    pn_csr_free(&A);
    CHECK_OK(t, grid_matrix(&A, 6, 0.0)); /* singular (Neumann Laplacian) */
    pn_status s = pn_chol_factor(&ch, &A);
    CHECK(t, s == PN_ERR_NUMERIC, "singular matrix refused (%s: %s)", pn_status_str(s),
          pn_last_error());
    pn_chol_free(&ch);
    pn_csr_free(&A);
}
