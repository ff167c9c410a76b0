/* src/geom/face_grad.c — face gradient operator G (blocked 3nf x nv), Jacobians, local bases.
 *
 * grad phi_a = n x (x_c - x_b)/2A, grad phi_b = n x (x_a - x_c)/2A, grad phi_c = n x (x_b -
 * x_a)/2A; J_f[i][j] = sum_v U[v][i] (grad phi_v)_j; b1 = (x_b - x_a)/|.|, b3 = n, b2 = b3 x b1.
 * Shape legend: nv, nf; G 3nf x nv; J nf x 9; basis nf x 9; JR nf x 6.
 */
#include "geom/face_grad.h"
#include "core/vec3.h"

#include "geom/frames.h"

#include <math.h>
#include <string.h>

pn_status pn_face_grad(pn_csr *G, double *dblarea, const pn_mesh *m) {
    memset(G, 0, sizeof *G);
    const int nf = m->nf;
    const long cap = 9 * (long)nf;
    int *ri = pn_malloc_array((size_t)cap, sizeof *ri),
        *ci = pn_malloc_array((size_t)cap, sizeof *ci);
    double *val = pn_malloc_array((size_t)cap, sizeof *val);
    pn_status s = PN_ERR_NOMEM;
    if (!ri || !ci || !val) goto done;
    long t = 0;
    for (int f = 0; f < nf; f++) {
        const int32_t *F = m->F + 3 * (size_t)f;
        const double *x[3] = {m->V + 3 * (size_t)F[0], m->V + 3 * (size_t)F[1],
                              m->V + 3 * (size_t)F[2]};
        double g[3][3] = {{0}};
        double da = 0;
        if (!pn_face_is_degenerate(m, f)) {
            double e1[3], e2[3], N[3];
            for (int d = 0; d < 3; d++) {
                e1[d] = x[1][d] - x[0][d];
                e2[d] = x[2][d] - x[0][d];
            }
            pn_vec3_cross(e1, e2, N);
            da = sqrt(N[0] * N[0] + N[1] * N[1] + N[2] * N[2]);
            double nh[3] = {N[0] / da, N[1] / da, N[2] / da};
            for (int k = 0; k < 3; k++) { /* opposite edge x_{k+2} - x_{k+1} */
                const double *p = x[(k + 1) % 3], *q = x[(k + 2) % 3];
                double e[3] = {q[0] - p[0], q[1] - p[1], q[2] - p[2]};
                pn_vec3_cross(nh, e, g[k]);
                for (int d = 0; d < 3; d++) g[k][d] /= da;
            }
        }
        if (dblarea) dblarea[f] = da;
        for (int d = 0; d < 3; d++)
            for (int k = 0; k < 3; k++) {
                ri[t] = d * nf + f;
                ci[t] = F[k];
                val[t] = g[k][d];
                t++;
            }
    }
    s = pn_csr_from_triplets(G, 3 * nf, m->nv, t, ri, ci, val);
done:
    pn_free(ri);
    pn_free(ci);
    pn_free(val);
    return s;
}

void pn_face_jacobians(const pn_csr *G, const double *U, double *J) {
    const int nf = G->rows / 3;
    for (int f = 0; f < nf; f++)
        for (int j = 0; j < 3; j++) {
            const int r = j * nf + f;
            double acc[3] = {0, 0, 0};
            for (long k = G->rowptr[r]; k < G->rowptr[r + 1]; k++) {
                const double *u = U + 3 * (size_t)G->col[k];
                for (int i = 0; i < 3; i++) acc[i] += u[i] * G->val[k];
            }
            for (int i = 0; i < 3; i++) J[9 * (size_t)f + 3 * i + j] = acc[i];
        }
}

void pn_face_local_basis(const pn_mesh *m, double *basis) {
    for (int f = 0; f < m->nf; f++) {
        double *B = basis + 9 * (size_t)f;
        if (pn_face_is_degenerate(m, f)) {
            memset(B, 0, 9 * sizeof *B);
            B[0] = B[4] = B[8] = 1;
            continue;
        }
        const int32_t *F = m->F + 3 * (size_t)f;
        const double *a = m->V + 3 * (size_t)F[0], *b = m->V + 3 * (size_t)F[1],
                     *c = m->V + 3 * (size_t)F[2];
        double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
        double e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
        double n[3];
        pn_vec3_cross(e1, e2, n);
        double l1 = sqrt(e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]);
        double ln = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
        for (int d = 0; d < 3; d++) {
            B[d] = e1[d] / l1;
            B[6 + d] = n[d] / ln;
        }
        pn_vec3_cross(B + 6, B, B + 3); /* b2 = b3 x b1 */
    }
}

void pn_jacobian_restrict(const double *J, const double *basis, int nf, double *JR) {
    for (int f = 0; f < nf; f++) {
        const double *A = J + 9 * (size_t)f, *B = basis + 9 * (size_t)f;
        double *R = JR + 6 * (size_t)f;
        for (int i = 0; i < 3; i++)
            for (int c = 0; c < 2; c++)
                R[2 * i + c] =
                    A[3 * i] * B[3 * c] + A[3 * i + 1] * B[3 * c + 1] + A[3 * i + 2] * B[3 * c + 2];
    }
}
