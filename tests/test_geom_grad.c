/* tests/test_geom_grad.c — tangent gradients (gradX/gradY) and the face gradient G: exact on
 * linear functions; Jacobians of the identity field; local bases.  Shape legend: nv, nf. */
#include "test_util.h"

#include "core/rng.h"
#include "geom/cotan.h"
#include "geom/face_grad.h"
#include "geom/frames.h"
#include "geom/primitives.h"
#include "geom/tangent_grad.h"
#include "mesh/mesh.h"

#include <math.h>
#include <string.h>

/* Tangent gradient of u = a.x on a planar patch (frames = identity): expect (a_x, a_y) at every
 * vertex, interior and boundary, exactly when reg = 0. */
static void tangent_case(pn_test_ctx *t, double size, double reg, double tol, const char *what) {
    pn_mesh m;
    CHECK_OK(t, pn_grid_patch(&m, 6, 5, size, 0.8 * size));
    pn_rng r;
    pn_rng_init(&r, 9);
    for (int v = 0; v < m.nv; v++) { /* in-plane jitter: irregular, still planar */
        m.V[3 * v] += 0.05 * size * (pn_rng_uniform(&r) - 0.5);
        m.V[3 * v + 1] += 0.05 * size * (pn_rng_uniform(&r) - 0.5);
    }
    double *N = pn_malloc_array((size_t)m.nv * 3, sizeof *N),
           *Fr = pn_malloc_array((size_t)m.nv * 9, sizeof *Fr);
    double *u = pn_malloc_array((size_t)m.nv, sizeof *u),
           *gx = pn_malloc_array((size_t)m.nv, sizeof *gx);
    double *gy = pn_malloc_array((size_t)m.nv, sizeof *gy),
           *wx = pn_malloc_array((size_t)m.nv, sizeof *wx);
    double *wy = pn_malloc_array((size_t)m.nv, sizeof *wy);
    pn_vertex_normals(&m, N);
    pn_vertex_frames(N, m.nv, Fr);
    pn_csr L, GX, GY;
    CHECK_OK(t, pn_cotan_laplacian(&L, &m));
    CHECK_OK(t, pn_tangent_grad(&GX, &GY, &m, &L, Fr, reg));
    const double a[3] = {0.7, -1.3, 0.4};
    for (int v = 0; v < m.nv; v++) {
        u[v] = a[0] * m.V[3 * v] + a[1] * m.V[3 * v + 1] + a[2] * m.V[3 * v + 2] + 2.5;
        /* expected: (a.bX / |bX|^2, a.bY / |bY|^2) — the reference's frames have |bX| =
         * 1/(1 + 1e-6), and the least squares works in those (slightly scaled) coordinates */
        const double *f = Fr + 9 * v;
        const double lx = f[0] * f[0] + f[1] * f[1] + f[2] * f[2],
                     ly = f[3] * f[3] + f[4] * f[4] + f[5] * f[5];
        wx[v] = (a[0] * f[0] + a[1] * f[1] + a[2] * f[2]) / lx;
        wy[v] = (a[0] * f[3] + a[1] * f[4] + a[2] * f[5]) / ly;
    }
    pn_csr_matvec(&GX, u, gx);
    pn_csr_matvec(&GY, u, gy);
    check_close(t, what, gx, wx, m.nv, tol, tol);
    check_close(t, what, gy, wy, m.nv, tol, tol);
    CHECK(t, GX.nnz == L.nnz, "gradX pattern = 1-ring + diagonal (%ld vs %ld)", GX.nnz, L.nnz);
    pn_csr_free(&L);
    pn_csr_free(&GX);
    pn_csr_free(&GY);
    pn_free(N);
    pn_free(Fr);
    pn_free(u);
    pn_free(gx);
    pn_free(gy);
    pn_free(wx);
    pn_free(wy);
    pn_mesh_free(&m);
}

PN_TEST(geom, tangent_grad_linear) {
    tangent_case(t, 1.0, 0.0, 1e-12, "tangent gradient of a linear function, reg 0");
    /* the reference's absolute reg 1e-5 biases by ~reg / |E^T E|: tiny at metre-scale edges */
    tangent_case(t, 100.0, 1e-5, 1e-7, "tangent gradient, reg 1e-5, large patch");
}

PN_TEST(geom, face_grad_linear) {
    /* a curved mesh: G u = projection of a onto each face plane, for u = a.x */
    pn_mesh m;
    CHECK_OK(t, pn_icosphere(&m, 2, 1.5));
    pn_csr G;
    double *dA = pn_malloc_array((size_t)m.nf, sizeof *dA);
    CHECK_OK(t, pn_face_grad(&G, dA, &m));
    CHECK(t, G.rows == 3 * m.nf && G.cols == m.nv && G.nnz == 9L * m.nf,
          "G is 3nf x nv with 9 nf entries");
    double *u = pn_malloc_array((size_t)m.nv, sizeof *u),
           *g = pn_malloc_array(3 * (size_t)m.nf, sizeof *g);
    double *w = pn_malloc_array(3 * (size_t)m.nf, sizeof *w);
    const double a[3] = {0.3, 2.0, -1.1};
    for (int v = 0; v < m.nv; v++)
        u[v] = a[0] * m.V[3 * v] + a[1] * m.V[3 * v + 1] + a[2] * m.V[3 * v + 2] - 4;
    pn_csr_matvec(&G, u, g);
    double *B = pn_malloc_array(9 * (size_t)m.nf, sizeof *B);
    pn_face_local_basis(&m, B);
    double worst_basis = 0;
    for (int f = 0; f < m.nf; f++) {
        const double *n = B + 9 * f + 6;
        double an = a[0] * n[0] + a[1] * n[1] + a[2] * n[2];
        for (int d = 0; d < 3; d++) w[d * m.nf + f] = a[d] - an * n[d]; /* blocked layout */
        check_close(t, "2A_f", &dA[f], &(double){2 * pn_face_area_of(&m, f)}, 1, 1e-13, 0);
        for (int p = 0; p < 3; p++)
            for (int q = 0; q < 3; q++) {
                const double *bp = B + 9 * f + 3 * p, *bq = B + 9 * f + 3 * q;
                worst_basis = fmax(worst_basis,
                                   fabs(bp[0] * bq[0] + bp[1] * bq[1] + bp[2] * bq[2] - (p == q)));
            }
        const double *b1 = B + 9 * f, *b2 = b1 + 3; /* b1 x b2 = b3 */
        double c[3] = {b1[1] * b2[2] - b1[2] * b2[1], b1[2] * b2[0] - b1[0] * b2[2],
                       b1[0] * b2[1] - b1[1] * b2[0]};
        for (int d = 0; d < 3; d++) worst_basis = fmax(worst_basis, fabs(c[d] - n[d]));
    }
    check_close(t, "G (a.x) = in-plane part of a on every face", g, w, 3L * m.nf, 1e-12, 1e-12);
    CHECK(t, worst_basis < 1e-14, "local bases orthonormal, right-handed: %g", worst_basis);
    /* Jacobians of U = V: J_f = I - n n^T; restricted: J_f [b1 b2] = [b1 b2] */
    double *J = pn_malloc_array(9 * (size_t)m.nf, sizeof *J),
           *Jw = pn_malloc_array(9 * (size_t)m.nf, sizeof *Jw);
    double *JR = pn_malloc_array(6 * (size_t)m.nf, sizeof *JR),
           *JRw = pn_malloc_array(6 * (size_t)m.nf, sizeof *JRw);
    pn_face_jacobians(&G, m.V, J);
    for (int f = 0; f < m.nf; f++) {
        const double *n = B + 9 * f + 6;
        for (int i = 0; i < 3; i++) {
            for (int j = 0; j < 3; j++) Jw[9 * f + 3 * i + j] = (i == j) - n[i] * n[j];
            JRw[6 * f + 2 * i] = B[9 * f + i];
            JRw[6 * f + 2 * i + 1] = B[9 * f + 3 + i];
        }
    }
    check_close(t, "J(V) = I - n n^T", J, Jw, 9L * m.nf, 1e-12, 1e-12);
    pn_jacobian_restrict(J, B, m.nf, JR);
    check_close(t, "J(V) [b1 b2] = [b1 b2]", JR, JRw, 6L * m.nf, 1e-12, 1e-12);
    pn_free(u);
    pn_free(g);
    pn_free(w);
    pn_free(B);
    pn_free(dA);
    pn_free(J);
    pn_free(Jw);
    pn_free(JR);
    pn_free(JRw);
    pn_csr_free(&G);
    pn_mesh_free(&m);
}

PN_TEST(geom, face_grad_planar_exact) {
    /* planar patch: gradient of a linear function exact (x, y components; z = 0) on every face */
    pn_mesh m;
    CHECK_OK(t, pn_grid_patch(&m, 5, 4, 3.0, 2.0));
    pn_csr G;
    CHECK_OK(t, pn_face_grad(&G, NULL, &m));
    double u[20], g[3 * 24], w[3 * 24];
    for (int v = 0; v < m.nv; v++) u[v] = 1.5 * m.V[3 * v] - 0.25 * m.V[3 * v + 1] + 7;
    pn_csr_matvec(&G, u, g);
    for (int f = 0; f < m.nf; f++) {
        w[f] = 1.5;
        w[m.nf + f] = -0.25;
        w[2 * m.nf + f] = 0;
    }
    check_close(t, "planar face gradient", g, w, 3L * m.nf, 1e-13, 1e-13);
    pn_csr_free(&G);
    pn_mesh_free(&m);
}
