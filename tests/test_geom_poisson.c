/* tests/test_geom_poisson.c — the Poisson system: the mesh's own Jacobians reproduce it (after
 * centring), a deformed mesh's Jacobians reproduce the deformed mesh, exact adjoint, batching,
 * several components and isolated vertices, non-finite input refused.
 * Shape legend: nv, nf; B batch; J B x nf x 9; U B x nv x 3. */
#include "test_util.h"

#include "core/rng.h"
#include "geom/face_grad.h"
#include "geom/poisson.h"
#include "geom/primitives.h"
#include "mesh/mesh.h"

#include <math.h>
#include <string.h>

/* want = X - mean(X) per component of P */
static void centred(const pn_poisson *P, const double *X, double *want) {
    double mean[3 * 64] = {0};
    PN_ASSERT(P->ncomp <= 64);
    for (int v = 0; v < P->nv; v++)
        for (int i = 0; i < 3; i++)
            mean[3 * P->comp[v] + i] += X[3 * v + i] / P->comp_size[P->comp[v]];
    for (int v = 0; v < P->nv; v++)
        for (int i = 0; i < 3; i++) want[3 * v + i] = X[3 * v + i] - mean[3 * P->comp[v] + i];
}

/* J of field Y, solve, compare with centred Y. */
static void reproduce(pn_test_ctx *t, const pn_mesh *m, const double *Y, const char *what) {
    pn_poisson P;
    CHECK_OK(t, pn_poisson_init(&P, m));
    if (!P.dblarea) return;
    double *J = pn_malloc_array(9 * (size_t)m->nf, sizeof *J),
           *U = pn_malloc_array(3 * (size_t)m->nv, sizeof *U);
    double *W = pn_malloc_array(3 * (size_t)m->nv, sizeof *W);
    pn_face_jacobians(&P.G, Y, J);
    CHECK_OK(t, pn_poisson_solve(&P, J, U, 1));
    centred(&P, Y, W);
    double scale = 0;
    for (int k = 0; k < 3 * m->nv; k++) scale = fmax(scale, fabs(W[k]));
    check_close(t, what, U, W, 3L * m->nv, 0, 1e-9 * scale);
    pn_free(J);
    pn_free(U);
    pn_free(W);
    pn_poisson_free(&P);
}

PN_TEST(geom, poisson_reproduces_mesh) {
    pn_mesh m;
    CHECK_OK(t, pn_icosphere(&m, 3, 1.0));
    reproduce(t, &m, m.V, "icosphere from its own Jacobians");
    /* a smooth non-rigid deformation of the same connectivity */
    double *Y = pn_malloc_array(3 * (size_t)m.nv, sizeof *Y);
    for (int v = 0; v < m.nv; v++) {
        const double *x = m.V + 3 * v;
        Y[3 * v] = 1.3 * x[0] + 0.2 * x[1] * x[1];
        Y[3 * v + 1] = x[1] + 0.3 * sin(2 * x[2]);
        Y[3 * v + 2] = 0.8 * x[2] + 0.1 * x[0] * x[1] + 5;
    }
    reproduce(t, &m, Y, "deformed icosphere from its Jacobians");
    pn_free(Y);
    /* identity Jacobians (unrestricted) give the same as the mesh's own (implicit restriction) */
    pn_poisson P;
    CHECK_OK(t, pn_poisson_init(&P, &m));
    double *J = pn_calloc(9 * (size_t)m.nf, sizeof *J),
           *U = pn_malloc_array(3 * (size_t)m.nv, sizeof *U);
    double *W = pn_malloc_array(3 * (size_t)m.nv, sizeof *W);
    for (int f = 0; f < m.nf; f++) J[9 * f] = J[9 * f + 4] = J[9 * f + 8] = 1;
    CHECK_OK(t, pn_poisson_solve(&P, J, U, 1));
    centred(&P, m.V, W);
    check_close(t, "J = I reproduces the mesh", U, W, 3L * m.nv, 0, 1e-9);
    pn_free(J);
    pn_free(U);
    pn_free(W);
    pn_poisson_free(&P);
    pn_mesh_free(&m);
    const char *p = pn_test_shared_data(t, "mh_hand/templates/h01_rest.ply");
    if (!p) return;
    CHECK_OK(t, pn_mesh_read(&m, p));
    reproduce(t, &m, m.V, "mh_hand (open disc) from its own Jacobians");
    pn_mesh_free(&m);
}

PN_TEST(geom, poisson_adjoint_batch) {
    pn_mesh m;
    CHECK_OK(t, pn_grid_patch(&m, 9, 7, 2.0, 1.5));
    for (int v = 0; v < m.nv; v++) m.V[3 * v + 2] = 0.3 * sin(3 * m.V[3 * v]) * m.V[3 * v + 1];
    pn_poisson P;
    CHECK_OK(t, pn_poisson_init(&P, &m));
    const int B = 3, nf = m.nf, nv = m.nv;
    double *J = pn_malloc_array((size_t)B * nf * 9, sizeof *J),
           *U = pn_malloc_array((size_t)B * nv * 3, sizeof *U);
    double *dU = pn_malloc_array((size_t)B * nv * 3, sizeof *dU),
           *dJ = pn_calloc((size_t)B * nf * 9, sizeof *dJ);
    double *U1 = pn_malloc_array((size_t)nv * 3, sizeof *U1);
    pn_rng r;
    pn_rng_init(&r, 77);
    for (int k = 0; k < B * nf * 9; k++) J[k] = pn_rng_normal(&r);
    for (int k = 0; k < B * nv * 3; k++) dU[k] = pn_rng_normal(&r);
    CHECK_OK(t, pn_poisson_solve(&P, J, U, B));
    CHECK_OK(t, pn_poisson_solve_adjoint(&P, dU, dJ, B));
    /* <S J, dU> = <J, S^T dU> */
    double lhs = 0, rhs = 0, mag = 0;
    for (int k = 0; k < B * nv * 3; k++) {
        lhs += U[k] * dU[k];
        mag += fabs(U[k] * dU[k]);
    }
    for (int k = 0; k < B * nf * 9; k++) rhs += J[k] * dJ[k];
    CHECK(t, fabs(lhs - rhs) <= 1e-12 * mag, "adjoint: <SJ, dU> = %.17g, <J, S^T dU> = %.17g", lhs,
          rhs);
    pn_test_note_error(t, "adjoint mismatch (relative)", fabs(lhs - rhs) / mag);
    /* batched = one field at a time */
    for (int b = 0; b < B; b++) {
        CHECK_OK(t, pn_poisson_solve(&P, J + (size_t)b * nf * 9, U1, 1));
        check_close(t, "batched solve = single solve", U + (size_t)b * nv * 3, U1, 3L * nv, 1e-12,
                    1e-12);
    }
    /* adjoint accumulates (+=) */
    double *dJ2 = pn_malloc_array((size_t)B * nf * 9, sizeof *dJ2);
    memcpy(dJ2, dJ, (size_t)B * nf * 9 * sizeof *dJ2);
    CHECK_OK(t, pn_poisson_solve_adjoint(&P, dU, dJ2, B));
    for (int k = 0; k < B * nf * 9; k++) dJ[k] *= 2;
    check_close(t, "adjoint accumulates", dJ2, dJ, (long)B * nf * 9, 1e-13, 1e-13);
    /* adjoint gradients are tangent: dJ_f n_f = 0 */
    double worst = 0;
    for (int f = 0; f < nf; f++) {
        double nn[3] = {0};
        const int32_t *F = m.F + 3 * f;
        double e1[3], e2[3];
        for (int d = 0; d < 3; d++) {
            e1[d] = m.V[3 * F[1] + d] - m.V[3 * F[0] + d];
            e2[d] = m.V[3 * F[2] + d] - m.V[3 * F[0] + d];
        }
        nn[0] = e1[1] * e2[2] - e1[2] * e2[1];
        nn[1] = e1[2] * e2[0] - e1[0] * e2[2];
        nn[2] = e1[0] * e2[1] - e1[1] * e2[0];
        for (int i = 0; i < 3; i++)
            worst = fmax(worst, fabs(dJ[9 * f + 3 * i] * nn[0] + dJ[9 * f + 3 * i + 1] * nn[1] +
                                     dJ[9 * f + 3 * i + 2] * nn[2]));
    }
    CHECK(t, worst < 1e-12, "dJ_f n_f = 0 (%g)", worst);
    /* code-parity variant: pinned vertex 0 stays 0, equals the centred solve up to a
     * translation, and its adjoint is exact too */
    double *Up = pn_malloc_array((size_t)B * nv * 3, sizeof *Up),
           *dJp = pn_calloc((size_t)B * nf * 9, sizeof *dJp);
    CHECK_OK(t, pn_poisson_solve_pinned(&P, J, Up, B));
    CHECK_OK(t, pn_poisson_solve_pinned_adjoint(&P, dU, dJp, B));
    CHECK(t, Up[0] == 0 && Up[1] == 0 && Up[2] == 0, "pinned: U_0 = 0");
    double worst_tr = 0;
    for (int v = 0; v < nv; v++)
        for (int i = 0; i < 3; i++)
            worst_tr = fmax(worst_tr, fabs((Up[3 * v + i] - Up[i]) - (U[3 * v + i] - U[i])));
    CHECK(t, worst_tr < 1e-12, "pinned = centred + translation (%g)", worst_tr);
    lhs = rhs = mag = 0;
    for (int k = 0; k < B * nv * 3; k++) {
        lhs += Up[k] * dU[k];
        mag += fabs(Up[k] * dU[k]);
    }
    for (int k = 0; k < B * nf * 9; k++) rhs += J[k] * dJp[k];
    CHECK(t, fabs(lhs - rhs) <= 1e-12 * mag, "pinned adjoint: %.17g vs %.17g", lhs, rhs);
    pn_free(Up);
    pn_free(dJp);
    /* non-finite input refused */
    J[5] = NAN;
    CHECK_FAILS(t, pn_poisson_solve(&P, J, U, 1), PN_ERR_NUMERIC, "non-finite");
    pn_free(J);
    pn_free(U);
    pn_free(dU);
    pn_free(dJ);
    pn_free(dJ2);
    pn_free(U1);
    pn_poisson_free(&P);
    pn_poisson_free(&P);
    pn_mesh_free(&m);
}

PN_TEST(geom, poisson_components_isolated) {
    /* two spheres far apart + an isolated vertex + a degenerate face: pinned per component */
    pn_mesh a;
    CHECK_OK(t, pn_icosphere(&a, 1, 1.0));
    pn_mesh m;
    CHECK_OK(t, pn_mesh_alloc(&m, 2 * a.nv + 1, 2 * a.nf + 1, 0));
    for (int v = 0; v < a.nv; v++)
        for (int d = 0; d < 3; d++) {
            m.V[3 * v + d] = a.V[3 * v + d];
            m.V[3 * (a.nv + v) + d] = 2 * a.V[3 * v + d] + (d == 0 ? 10 : 0);
        }
    m.V[3 * (2 * a.nv)] = -7;
    for (int k = 0; k < 3 * a.nf; k++) {
        m.F[k] = a.F[k];
        m.F[3 * a.nf + k] = a.F[k] + a.nv;
    }
    int32_t *Fd = m.F + 6 * a.nf;
    Fd[0] = 0;
    Fd[1] = 0;
    Fd[2] = 1; /* degenerate */
    pn_poisson P;
    CHECK_OK(t, pn_poisson_init(&P, &m));
    CHECK(t, P.ncomp == 3, "components: 2 spheres + 1 isolated vertex (got %d)", P.ncomp);
    CHECK(t, P.free_index[0] < 0 && P.free_index[a.nv] < 0 && P.free_index[2 * a.nv] < 0,
          "lowest vertex of each component pinned");
    reproduce(t, &m, m.V, "two components, each centred");
    double *J = pn_calloc(9 * (size_t)m.nf, sizeof *J),
           *U = pn_malloc_array(3 * (size_t)m.nv, sizeof *U);
    for (int f = 0; f < m.nf; f++) J[9 * f] = J[9 * f + 4] = J[9 * f + 8] = 1;
    CHECK_OK(t, pn_poisson_solve(&P, J, U, 1));
    int finite = 1;
    for (int k = 0; k < 3 * m.nv; k++) finite &= isfinite(U[k]);
    CHECK(t, finite, "no NaN with degenerate face + isolated vertex");
    check_close(t, "isolated vertex -> 0", U + 3 * (2 * a.nv), ((double[]){0, 0, 0}), 3, 0, 0);
    pn_free(J);
    pn_free(U);
    pn_poisson_free(&P);
    pn_mesh_free(&m);
    pn_mesh_free(&a);
}
