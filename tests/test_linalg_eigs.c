/* tests/test_linalg_eigs.c — generalised eigenpairs: sphere spectrum l(l+1) with multiplicities
 * 1, 3, 5, 7; residual and M-orthonormality; dense and ARPACK agree (values and sign-fixed
 * vectors); determinism; failures reported, never wrong vectors.  Shape legend: n, K. */
#include "test_util.h"

#include "core/rng.h"
#include "geom/cotan.h"
#include "geom/primitives.h"
#include "linalg/eigs.h"

#include <math.h>
#include <string.h>

static pn_status mesh_LM(const pn_mesh *m, pn_csr *L, double **mass) {
    pn_status s = pn_cotan_laplacian(L, m);
    if (s != PN_OK) return s;
    *mass = pn_malloc_array((size_t)m->nv, sizeof **mass);
    if (!*mass) return PN_ERR_NOMEM;
    return pn_lumped_mass(m, 1e-8, *mass);
}

PN_TEST(linalg, eigs_sphere_spectrum) {
    pn_mesh m;
    CHECK_OK(t, pn_icosphere(&m, 4, 1.0)); /* 2562 vertices: ARPACK path */
    pn_csr L;
    double *mass = NULL;
    CHECK_OK(t, mesh_LM(&m, &L, &mass));
    pn_eigs E;
    pn_eigs_opts o;
    pn_eigs_opts_default(&o);
    o.K = 16;
    CHECK_OK(t, pn_eigs_smallest(&E, &L, mass, &o));
    CHECK(t, E.method == PN_EIGS_ARPACK, "ARPACK used for n = %d", m.nv);
    /* l(l+1) with multiplicity 2l+1: 0 | 2 2 2 | 6 x5 | 12 x7 */
    double want[16];
    int k = 0;
    for (int l = 0; l <= 3; l++)
        for (int q = 0; q < 2 * l + 1; q++) want[k++] = l * (l + 1);
    check_close(t, "sphere eigenvalues vs l(l+1)", E.evals, want, 16, 5e-3, 1e-9);
    /* multiplicities: within a cluster the spread is far below the gap to the next cluster */
    int start[4] = {0, 1, 4, 9}, len[4] = {1, 3, 5, 7};
    for (int c = 1; c < 4; c++) {
        double lo = E.evals[start[c]], hi = E.evals[start[c] + len[c] - 1];
        CHECK(t, (hi - lo) < 0.02 * lo, "cluster l = %d spread %g", c, hi - lo);
    }
    CHECK(t, E.max_residual < 1e-10, "residual %g", E.max_residual);
    CHECK(t, E.max_orth_error < 1e-10, "M-orthonormality %g", E.max_orth_error);
    pn_test_note_error(t, "residual", E.max_residual);
    /* phi_0 constant, positive, = 1 / sqrt(sum M) */
    double sm = 0, worst = 0;
    for (int i = 0; i < m.nv; i++) sm += mass[i];
    for (int i = 0; i < m.nv; i++)
        worst = fmax(worst, fabs(E.evecs[(size_t)i * 16] * sqrt(sm) - 1));
    CHECK(t, worst < 1e-8, "phi_0 = +1/sqrt(area): max rel dev %g", worst);
    pn_eigs_free(&E);
    pn_csr_free(&L);
    pn_free(mass);
    pn_mesh_free(&m);
}

PN_TEST(linalg, eigs_dense_vs_arpack) {
    /* a jittered sphere (simple spectrum), 642 vertices: both methods, same sign-fixed vectors */
    pn_mesh m;
    CHECK_OK(t, pn_icosphere(&m, 3, 1.0));
    pn_rng r;
    pn_rng_init(&r, 21);
    for (int k = 0; k < 3 * m.nv; k++) m.V[k] *= 1 + 0.1 * (pn_rng_uniform(&r) - 0.5);
    pn_csr L;
    double *mass = NULL;
    CHECK_OK(t, mesh_LM(&m, &L, &mass));
    pn_eigs A, D, A2;
    pn_eigs_opts o;
    pn_eigs_opts_default(&o);
    o.K = 20;
    o.method = PN_EIGS_ARPACK;
    CHECK_OK(t, pn_eigs_smallest(&A, &L, mass, &o));
    CHECK_OK(t, pn_eigs_smallest(&A2, &L, mass, &o));
    o.method = PN_EIGS_DENSE;
    CHECK_OK(t, pn_eigs_smallest(&D, &L, mass, &o));
    check_close(t, "ARPACK vs dense eigenvalues", A.evals, D.evals, 20, 1e-9, 1e-9);
    check_close(t, "ARPACK vs dense eigenvectors (sign convention)", A.evecs, D.evecs,
                (long)m.nv * 20, 0, 1e-7);
    CHECK(t,
          !memcmp(A.evecs, A2.evecs, (size_t)m.nv * 20 * sizeof *A.evecs) &&
              !memcmp(A.evals, A2.evals, 20 * sizeof *A.evals),
          "ARPACK twice: bitwise identical");
    CHECK(t, D.max_residual < 1e-10 && D.max_orth_error < 1e-10, "dense residual %g orth %g",
          D.max_residual, D.max_orth_error);
    for (int k = 1; k < 20; k++) { /* the sign rule: largest |entry| positive */
        int imax = 0;
        for (int i = 1; i < m.nv; i++)
            if (fabs(A.evecs[(size_t)i * 20 + k]) > fabs(A.evecs[(size_t)imax * 20 + k])) imax = i;
        CHECK(t, A.evecs[(size_t)imax * 20 + k] > 0, "vector %d: largest entry positive", k);
    }
    pn_eigs_free(&A);
    pn_eigs_free(&A2);
    pn_eigs_free(&D);
    pn_csr_free(&L);
    pn_free(mass);
    pn_mesh_free(&m);
}

PN_TEST(linalg, eigs_failures) {
    pn_mesh m;
    CHECK_OK(t, pn_icosphere(&m, 2, 1.0)); /* 162 vertices */
    pn_csr L;
    double *mass = NULL;
    CHECK_OK(t, mesh_LM(&m, &L, &mass));
    pn_eigs E;
    pn_eigs_opts o;
    pn_eigs_opts_default(&o);
    o.K = 200;
    CHECK_FAILS(t, pn_eigs_smallest(&E, &L, mass, &o), PN_ERR_INVALID, "K = 200");
    o.K = 8;
    o.method = PN_EIGS_ARPACK;
    double keep = mass[5];
    mass[5] = 0;
    CHECK_FAILS(t, pn_eigs_smallest(&E, &L, mass, &o), PN_ERR_INVALID, "mass[5]");
    mass[5] = keep;
    /* negated L: L - sigma M is never positive definite -> all attempts fail, clear error */
    for (long k = 0; k < L.nnz; k++) L.val[k] = -L.val[k];
    CHECK_FAILS(t, pn_eigs_smallest(&E, &L, mass, &o), PN_ERR_NUMERIC, "after 5 attempts");
    CHECK(t, E.evals == NULL && E.evecs == NULL, "nothing returned on failure");
    for (long k = 0; k < L.nnz; k++) L.val[k] = -L.val[k];
    /* non-convergence: one restart is not enough for 8 pairs from a 20-vector basis */
    o.max_restarts = 1;
    CHECK_FAILS(t, pn_eigs_smallest(&E, &L, mass, &o), PN_ERR_NUMERIC,
                "maximum number of iterations");
    CHECK(t, E.evals == NULL && E.evecs == NULL, "nothing returned on non-convergence");
    o.max_restarts = 0;
    CHECK_OK(t, pn_eigs_smallest(&E, &L, mass, &o));
    pn_eigs_free(&E);
    L.val[0] = NAN;
    CHECK_FAILS(t, pn_eigs_smallest(&E, &L, mass, &o), PN_ERR_NUMERIC, NULL);
    pn_csr_free(&L);
    pn_free(mass);
    pn_mesh_free(&m);
}
