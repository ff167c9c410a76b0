/* tests/test_geom_cotan.c — cotan Laplacian, lumped mass, normals and frames: analytic cases and
 * invariants (symmetry, L 1 = 0, x^T L x >= 0, sum M = area, scaling, degenerate input).
 * Shape legend: nv, nf; V nv x 3; F nf x 3. */
#include "test_util.h"

#include "core/rng.h"
#include "geom/cotan.h"
#include "geom/frames.h"
#include "geom/primitives.h"
#include "mesh/mesh.h"

#include <math.h>
#include <string.h>

static double total_area(const pn_mesh *m) {
    double a = 0;
    for (int f = 0; f < m->nf; f++) a += pn_face_area_of(m, f);
    return a;
}

/* Checks symmetry, L 1 = 0, x^T L x >= 0 (random x), sum M = area (1 + eps). */
static void check_invariants(pn_test_ctx *t, const pn_mesh *m, const char *what) {
    pn_csr L;
    CHECK_OK(t, pn_cotan_laplacian(&L, m));
    double *mass = pn_malloc_array((size_t)m->nv, sizeof *mass);
    double *x = pn_malloc_array((size_t)m->nv, sizeof *x),
           *y = pn_malloc_array((size_t)m->nv, sizeof *y);
    CHECK_OK(t, pn_lumped_mass(m, 1e-8, mass));
    double asym = 0, lmax = 0;
    for (int i = 0; i < m->nv; i++)
        for (long k = L.rowptr[i]; k < L.rowptr[i + 1]; k++) {
            asym = fmax(asym, fabs(L.val[k] - pn_csr_get(&L, L.col[k], i)));
            lmax = fmax(lmax, fabs(L.val[k]));
        }
    CHECK(t, asym <= 1e-14 * lmax, "%s: L not symmetric (%g)", what, asym);
    for (int i = 0; i < m->nv; i++) x[i] = 1;
    pn_csr_matvec(&L, x, y);
    double r1 = 0;
    for (int i = 0; i < m->nv; i++) r1 = fmax(r1, fabs(y[i]));
    CHECK(t, r1 <= 1e-13 * lmax, "%s: |L 1| = %g", what, r1);
    pn_rng rng;
    pn_rng_init(&rng, 11);
    double worst = 0;
    for (int trial = 0; trial < 5; trial++) {
        double xx = 0, q = 0;
        for (int i = 0; i < m->nv; i++) {
            x[i] = pn_rng_normal(&rng);
            xx += x[i] * x[i];
        }
        pn_csr_matvec(&L, x, y);
        for (int i = 0; i < m->nv; i++) q += x[i] * y[i];
        worst = fmin(worst, q / xx);
    }
    CHECK(t, worst >= -1e-12 * lmax, "%s: x^T L x / x^T x = %g < 0", what, worst);
    double sm = 0;
    for (int i = 0; i < m->nv; i++) sm += mass[i];
    double area = total_area(m);
    check_close(t, "sum M = area (1 + eps)", &sm, &(double){area * (1 + 1e-8)}, 1, 1e-13, 0);
    pn_csr_free(&L);
    pn_free(mass);
    pn_free(x);
    pn_free(y);
}

PN_TEST(geom, cotan_invariants) {
    pn_mesh m;
    CHECK_OK(t, pn_icosphere(&m, 2, 1.0));
    pn_rng rng; /* jitter so the mesh is irregular (some obtuse angles) */
    pn_rng_init(&rng, 5);
    for (int k = 0; k < 3 * m.nv; k++) m.V[k] *= 1 + 0.15 * (pn_rng_uniform(&rng) - 0.5);
    check_invariants(t, &m, "jittered icosphere");
    pn_mesh_free(&m);
    CHECK_OK(t, pn_grid_patch(&m, 7, 5, 2.0, 1.3));
    check_invariants(t, &m, "grid patch (boundary)");
    pn_mesh_free(&m);
    const char *p = pn_test_shared_data(t, "mh_hand/templates/h01_rest.ply");
    if (!p) return;
    CHECK_OK(t, pn_mesh_read(&m, p));
    check_invariants(t, &m, "mh_hand h01");
    pn_mesh_free(&m);
}

PN_TEST(geom, cotan_analytic) {
    /* right isosceles triangle: cot 90 = 0 (edge 1-2), cot 45 = 1 (edges 0-1, 0-2) */
    pn_mesh m;
    CHECK_OK(t, pn_mesh_alloc(&m, 3, 1, 0));
    const double V[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    memcpy(m.V, V, sizeof V);
    m.F[0] = 0;
    m.F[1] = 1;
    m.F[2] = 2;
    pn_csr L;
    CHECK_OK(t, pn_cotan_laplacian(&L, &m));
    const double want[9] = {1, -0.5, -0.5, -0.5, 0.5, 0, -0.5, 0, 0.5};
    double got[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) got[3 * i + j] = pn_csr_get(&L, i, j);
    check_close(t, "right triangle L", got, want, 9, 0, 1e-15);
    CHECK(t, L.nnz == 9, "pattern keeps the zero-weight edge: nnz %ld", L.nnz);
    double mass[3];
    CHECK_OK(t, pn_lumped_mass(&m, 0, mass));
    check_close(t, "right triangle mass", mass, ((double[]){1.0 / 6, 1.0 / 6, 1.0 / 6}), 3, 1e-15,
                0);
    pn_csr_free(&L);
    pn_mesh_free(&m);

    /* regular tetrahedron: all angles 60 deg, L_ij = -1/sqrt(3), L_ii = sqrt(3) */
    CHECK_OK(t, pn_tetrahedron(&m));
    CHECK_OK(t, pn_cotan_laplacian(&L, &m));
    double g16[16], w16[16];
    for (int i = 0; i < 4; i++)
        for (int j = 0; j < 4; j++) {
            g16[4 * i + j] = pn_csr_get(&L, i, j);
            w16[4 * i + j] = i == j ? sqrt(3.0) : -1 / sqrt(3.0);
        }
    check_close(t, "tetrahedron L", g16, w16, 16, 1e-14, 0);
    double m4[4], area = 4 * sqrt(3.0) / 4 * 8; /* 4 faces of edge sqrt(8) */
    CHECK_OK(t, pn_lumped_mass(&m, 0, m4));
    check_close(t, "tetrahedron mass", m4, ((double[]){area / 4, area / 4, area / 4, area / 4}), 4,
                1e-14, 0);
    pn_csr_free(&L);
    pn_mesh_free(&m);
}

PN_TEST(geom, cotan_scaling) {
    pn_mesh a, b;
    CHECK_OK(t, pn_icosphere(&a, 2, 1.0));
    CHECK_OK(t, pn_mesh_copy(&b, &a));
    const double s = 3.7;
    for (int k = 0; k < 3 * b.nv; k++) b.V[k] = b.V[k] * s + 0.25; /* scale + translate */
    pn_csr La, Lb;
    CHECK_OK(t, pn_cotan_laplacian(&La, &a));
    CHECK_OK(t, pn_cotan_laplacian(&Lb, &b));
    CHECK(t, La.nnz == Lb.nnz, "same pattern");
    check_close(t, "L(sV) = L(V)", Lb.val, La.val, La.nnz, 1e-12, 1e-13);
    double *ma = pn_malloc_array((size_t)a.nv, sizeof *ma),
           *mb = pn_malloc_array((size_t)a.nv, sizeof *mb);
    CHECK_OK(t, pn_lumped_mass(&a, 1e-8, ma));
    CHECK_OK(t, pn_lumped_mass(&b, 1e-8, mb));
    for (int i = 0; i < a.nv; i++) ma[i] *= s * s;
    check_close(t, "M(sV) = s^2 M(V)", mb, ma, a.nv, 1e-12, 0);
    pn_free(ma);
    pn_free(mb);
    pn_csr_free(&La);
    pn_csr_free(&Lb);
    pn_mesh_free(&a);
    pn_mesh_free(&b);
}

PN_TEST(geom, normals_frames) {
    pn_mesh m;
    CHECK_OK(t, pn_icosphere(&m, 3, 2.0));
    double *N = pn_malloc_array((size_t)m.nv * 3, sizeof *N),
           *Fr = pn_malloc_array((size_t)m.nv * 9, sizeof *Fr);
    pn_vertex_normals(&m, N);
    pn_vertex_frames(N, m.nv, Fr);
    double worst_radial = 0, worst_orth = 0;
    for (int v = 0; v < m.nv; v++) {
        const double *x = m.V + 3 * v, *n = N + 3 * v, *f = Fr + 9 * v;
        double dot = (x[0] * n[0] + x[1] * n[1] + x[2] * n[2]) / 2.0;
        worst_radial = fmax(worst_radial, 1 - dot);
        for (int a = 0; a < 3; a++)
            for (int b = 0; b < 3; b++) {
                double d =
                    f[3 * a] * f[3 * b] + f[3 * a + 1] * f[3 * b + 1] + f[3 * a + 2] * f[3 * b + 2];
                worst_orth = fmax(worst_orth, fabs(d - (a == b)));
            }
        /* right-handed: bX x bY = n */
        double c[3] = {f[1] * f[5] - f[2] * f[4], f[2] * f[3] - f[0] * f[5],
                       f[0] * f[4] - f[1] * f[3]};
        for (int d = 0; d < 3; d++) worst_orth = fmax(worst_orth, fabs(c[d] - f[6 + d]));
    }
    CHECK(t, worst_radial < 1e-3, "icosphere vertex normals radial: 1 - cos = %g", worst_radial);
    CHECK(t, worst_orth < 1e-5, "frames orthonormal and right-handed to the reference's 1e-6: %g",
          worst_orth);
    pn_test_note_error(t, "frame orthonormality", worst_orth);
    /* reference formula cases: n = x axis -> candidate (0,1,0); n = z -> bX = x, bY = y */
    double nx[3] = {1, 0, 0}, nz[3] = {0, 0, 1}, f9[9];
    pn_vertex_frames(nx, 1, f9);
    double s6 = 1 / (1 + 1e-6);
    check_close(t, "frame of n = x", f9, ((double[]){0, s6, 0, 0, 0, s6, 1, 0, 0}), 9, 1e-15,
                1e-15);
    pn_vertex_frames(nz, 1, f9);
    check_close(t, "frame of n = z", f9, ((double[]){s6, 0, 0, 0, s6, 0, 0, 0, 1}), 9, 1e-15,
                1e-15);
    /* face normals: c / (|c| + 1e-6) */
    double *FN = pn_malloc_array((size_t)m.nf * 3, sizeof *FN);
    pn_face_normals(&m, FN);
    double worst = 0;
    for (int f = 0; f < m.nf; f++) {
        double A = pn_face_area_of(&m, f),
               l = sqrt(FN[3 * f] * FN[3 * f] + FN[3 * f + 1] * FN[3 * f + 1] +
                        FN[3 * f + 2] * FN[3 * f + 2]);
        worst = fmax(worst, fabs(l - 2 * A / (2 * A + 1e-6)));
    }
    CHECK(t, worst < 1e-14, "face normal length = |c| / (|c| + 1e-6): %g", worst);
    pn_free(N);
    pn_free(Fr);
    pn_free(FN);
    pn_mesh_free(&m);
}

PN_TEST(geom, degenerate_input) {
    /* a grid patch plus: a face with a repeated index, a collinear face, an isolated vertex */
    pn_mesh g, m;
    CHECK_OK(t, pn_grid_patch(&g, 4, 4, 1, 1));
    CHECK_OK(t, pn_mesh_alloc(&m, g.nv + 2, g.nf + 2, 0));
    memcpy(m.V, g.V, (size_t)g.nv * 3 * sizeof *m.V);
    memcpy(m.F, g.F, (size_t)g.nf * 3 * sizeof *m.F);
    double *xnew = m.V + 3 * g.nv;
    xnew[0] = 0.5;
    xnew[1] = 0;
    xnew[2] = 0; /* on the segment 0-1: collinear face */
    xnew[3] = 5;
    xnew[4] = 5;
    xnew[5] = 5; /* isolated vertex */
    int32_t *Fd = m.F + 3 * g.nf;
    Fd[0] = 0;
    Fd[1] = 1;
    Fd[2] = g.nv; /* collinear */
    Fd[3] = 2;
    Fd[4] = 2;
    Fd[5] = 3; /* repeated index */
    CHECK(t, pn_face_is_degenerate(&m, g.nf) && pn_face_is_degenerate(&m, g.nf + 1),
          "degenerate detected");
    CHECK(t, !pn_face_is_degenerate(&m, 0), "regular face not degenerate");
    pn_csr L;
    CHECK_OK(t, pn_cotan_laplacian(&L, &m));
    int finite = 1;
    for (long k = 0; k < L.nnz; k++) finite &= isfinite(L.val[k]);
    CHECK(t, finite, "L finite with degenerate faces");
    pn_csr Lg;
    CHECK_OK(t, pn_cotan_laplacian(&Lg, &g));
    double maxdiff = 0;
    for (int i = 0; i < g.nv; i++)
        for (int j = 0; j < g.nv; j++)
            maxdiff = fmax(maxdiff, fabs(pn_csr_get(&L, i, j) - pn_csr_get(&Lg, i, j)));
    CHECK(t, maxdiff == 0, "degenerate faces add nothing to L (%g)", maxdiff);
    double *mass = pn_malloc_array((size_t)m.nv, sizeof *mass);
    CHECK_OK(t, pn_lumped_mass(&m, 1e-8, mass));
    CHECK(t, mass[g.nv + 1] > 0 && mass[g.nv + 1] < 1e-8, "isolated vertex: eps-only mass %g",
          mass[g.nv + 1]);
    double *N = pn_malloc_array((size_t)m.nv * 3, sizeof *N);
    pn_vertex_normals(&m, N);
    check_close(t, "isolated vertex normal fallback", N + 3 * (g.nv + 1), ((double[]){0, 0, 1}), 3,
                0, 0);
    pn_free(mass);
    pn_free(N);
    pn_csr_free(&L);
    pn_csr_free(&Lg);
    /* all faces degenerate: a clear error */
    pn_mesh z;
    CHECK_OK(t, pn_mesh_alloc(&z, 3, 1, 0));
    z.F[0] = 0;
    z.F[1] = 1;
    z.F[2] = 2; /* all at the origin */
    double mz[3];
    CHECK_FAILS(t, pn_lumped_mass(&z, 1e-8, mz), PN_ERR_INVALID, "zero total area");
    pn_mesh_free(&z);
    pn_mesh_free(&g);
    pn_mesh_free(&m);
}
