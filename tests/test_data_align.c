/* tests/test_data_align.c — Procrustes alignment (linalg/procrustes.h) and `pandas import flat
 * --align procrustes` (issue 26) on analytic cases: a pose built as R X + t comes back as X (R
 * recovered as R^T), a mirrored X is turned by the best proper rotation (for an axis-aligned
 * ellipsoid mirrored in x: the half turn about y, never the mirror), and the import writes
 * aligned targets (orientation kept) while --align none writes them as they are. */
#include "test_util.h"

#include "core/fileio.h"
#include "geom/primitives.h"
#include "linalg/procrustes.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* R = rotation by angle a about the unit axis u (Rodrigues). */
static void rotation(const double u[3], double a, double R[9]) {
    const double K[9] = {0, -u[2], u[1], u[2], 0, -u[0], -u[1], u[0], 0}, c = cos(a), s = sin(a);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            double kk = 0;
            for (int q = 0; q < 3; q++) kk += K[3 * i + q] * K[3 * q + j];
            R[3 * i + j] = (i == j) + s * K[3 * i + j] + (1 - c) * kk;
        }
}

static double det3(const double R[9]) {
    return R[0] * (R[4] * R[8] - R[5] * R[7]) - R[1] * (R[3] * R[8] - R[5] * R[6]) +
           R[2] * (R[3] * R[7] - R[4] * R[6]);
}

/* Signed volume of a closed mesh (positive for outward faces). */
static double signed_volume(const pn_mesh *m) {
    double v = 0;
    for (int f = 0; f < m->nf; f++) {
        const double *a = m->V + 3 * m->F[3 * f], *b = m->V + 3 * m->F[3 * f + 1],
                     *c = m->V + 3 * m->F[3 * f + 2];
        v += (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) +
              a[2] * (b[0] * c[1] - b[1] * c[0])) / 6;
    }
    return v;
}

static const double T0[3] = {0.4, -1.25, 2.0};

/* Y = R X + T0 (R = 1.1 rad about (1, 2, 3)/|.|), into the caller's V (nv x 3); R out. */
static void moved(const pn_mesh *X, double *V, double R[9]) {
    const double n = sqrt(14.0), u[3] = {1 / n, 2 / n, 3 / n};
    rotation(u, 1.1, R);
    pn_procrustes_apply(R, T0, X->V, X->nv, V);
}

PN_TEST(data, procrustes_recovers_rigid_motion) {
    pn_mesh X;
    CHECK_OK(t, pn_uv_ellipsoid(&X, 16, 10, 1.0, 0.7, 0.5, 0.3));
    for (int v = 0; v < X.nv; v++) X.V[3 * v] += 0.2;   /* centroid off the origin */
    double *Y = pn_malloc_array((size_t)X.nv * 3, sizeof *Y), R0[9], R[9], tr[3];
    moved(&X, Y, R0);
    CHECK_OK(t, pn_procrustes_fit(X.V, Y, X.nv, R, tr));
    double R0t[9];
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) R0t[3 * i + j] = R0[3 * j + i];
    check_close(t, "fitted rotation = R0^T", R, R0t, 9, 0, 1e-12);
    pn_procrustes_apply(R, tr, Y, X.nv, Y);
    check_close(t, "aligned R X + t = X", Y, X.V, 3L * X.nv, 0, 1e-12);
    /* mirrored in x: the axis-aligned, symmetric ellipsoid (no twist) has a diagonal covariance
     * diag(cxx, cyy, czz); A = diag(-cxx, cyy, czz), and the best proper rotation flips the
     * smallest singular pair: with cxx > cyy > czz, R = diag(-1, 1, -1), the half turn about y */
    pn_mesh E;
    CHECK_OK(t, pn_uv_ellipsoid(&E, 16, 10, 1.0, 0.7, 0.5, 0.0));
    double c[3] = {0, 0, 0};
    for (int v = 0; v < E.nv; v++)
        for (int i = 0; i < 3; i++) c[i] += E.V[3 * v + i] * E.V[3 * v + i];
    CHECK(t, c[0] > c[1] && c[1] > c[2], "covariance order %g %g %g", c[0], c[1], c[2]);
    double *M = pn_malloc_array((size_t)E.nv * 3, sizeof *M);
    for (int v = 0; v < E.nv; v++)
        for (int i = 0; i < 3; i++) M[3 * v + i] = (i == 0 ? -1 : 1) * E.V[3 * v + i];
    CHECK_OK(t, pn_procrustes_fit(E.V, M, E.nv, R, tr));
    const double half_turn[9] = {-1, 0, 0, 0, 1, 0, 0, 0, -1};
    check_close(t, "mirror: the half turn about y, not the mirror", R, half_turn, 9, 0, 1e-12);
    double d = det3(R), one = 1;
    check_close(t, "det R", &d, &one, 1, 0, 1e-12);
    /* a single point: identity and the translation onto it */
    const double p[3] = {1, 2, 3}, q[3] = {-1, 0, 5};
    CHECK_OK(t, pn_procrustes_fit(p, q, 1, R, tr));
    const double eye[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1}, dq[3] = {2, 2, -2};
    check_close(t, "one point: R = I", R, eye, 9, 0, 0);
    check_close(t, "one point: t = p - q", tr, dq, 3, 0, 1e-15);
    Y[4] = NAN;
    CHECK_FAILS(t, pn_procrustes_fit(X.V, Y, X.nv, R, tr), PN_ERR_NUMERIC, "point 1");
    pn_free(Y);
    pn_free(M);
    pn_mesh_free(&X);
    pn_mesh_free(&E);
}

PN_TEST(data, import_flat_align_procrustes) {
    if (!getenv("PN_PANDAS")) {
        pn_test_skip(t, "PN_PANDAS not set (make test sets it)");
        return;
    }
    char dir[1024], p[1200], line[4000], out[16384];
    snprintf(dir, sizeof dir, "%s", pn_test_tmpdir(t));
    pn_mesh X, Y;
    CHECK_OK(t, pn_uv_ellipsoid(&X, 16, 10, 1.0, 0.7, 0.5, 0.3));
    CHECK_OK(t, pn_mesh_copy(&Y, &X));
    double R0[9];
    snprintf(p, sizeof p, "%s/tpl", dir);
    CHECK_OK(t, pn_mkdir_p(p));
    snprintf(p, sizeof p, "%s/tgt", dir);
    CHECK_OK(t, pn_mkdir_p(p));
    snprintf(p, sizeof p, "%s/tpl/s01_rest.ply", dir);
    CHECK_OK(t, pn_mesh_write(&X, p, NULL, NULL));
    pn_mesh_free(&X);
    CHECK_OK(t, pn_mesh_read(&X, p));   /* float32, as the import reads it */
    moved(&X, Y.V, R0);
    snprintf(p, sizeof p, "%s/tgt/s01_turned.ply", dir);
    CHECK_OK(t, pn_mesh_write(&Y, p, NULL, NULL));
    for (int v = 0; v < Y.nv; v++)
        for (int i = 0; i < 3; i++) Y.V[3 * v + i] = (i == 0 ? -1 : 1) * X.V[3 * v + i] + T0[i];
    snprintf(p, sizeof p, "%s/tgt/s01_mirrored.ply", dir);
    CHECK_OK(t, pn_mesh_write(&Y, p, NULL, NULL));
    pn_mesh_free(&Y);
    snprintf(line, sizeof line, "cd '%s' && %s import flat tpl tgt --out a --align procrustes && "
             "%s import flat tpl tgt --out n", dir, getenv("PN_PANDAS"), getenv("PN_PANDAS"));
    int rc = pn_test_run(t, line, out, sizeof out);
    CHECK(t, rc == 0 && strstr(out, "--align procrustes: 2 targets aligned") &&
          strstr(out, "largest rotation 180 deg"), "import (rc %d):\n%s", rc, out);   /* mirror */
    pn_mesh A;
    snprintf(p, sizeof p, "%s/a/poses/s01_turned.ply", dir);
    if (CHECK(t, pn_mesh_read(&A, p) == PN_OK, "read %s", p)) {
        check_close(t, "imported R X + t aligned = X", A.V, X.V, 3L * X.nv, 0, 2e-6);
        pn_mesh_free(&A);
    }
    snprintf(p, sizeof p, "%s/a/poses/s01_mirrored.ply", dir);
    if (CHECK(t, pn_mesh_read(&A, p) == PN_OK, "read %s", p)) {
        double vx = signed_volume(&X), va = signed_volume(&A), e = 0;
        for (long k = 0; k < 3L * X.nv; k++) e = fmax(e, fabs(A.V[k] - X.V[k]));
        CHECK(t, vx > 0 && va < 0 && fabs(va + vx) < 1e-5 * vx && e > 0.5,
              "the mirrored target stays mirrored (volume %g, X %g; max diff to X %g)", va, vx, e);
        pn_mesh_free(&A);
    }
    pn_mesh S, N;   /* --align none (the default): the target as it was written */
    snprintf(p, sizeof p, "%s/tgt/s01_turned.ply", dir);
    CHECK_OK(t, pn_mesh_read(&S, p));
    snprintf(p, sizeof p, "%s/n/poses/s01_turned.ply", dir);
    if (CHECK(t, pn_mesh_read(&N, p) == PN_OK, "read %s", p)) {
        check_close(t, "no --align: the target as it is", N.V, S.V, 3L * S.nv, 0, 0);
        pn_mesh_free(&N);
    }
    pn_mesh_free(&S);
    snprintf(line, sizeof line, "cd '%s' && %s import flat tpl tgt --out b --align rigid", dir,
             getenv("PN_PANDAS"));
    rc = pn_test_run(t, line, out, sizeof out);
    CHECK(t, rc == 2 && strstr(out, "--align"), "bad --align (rc %d):\n%s", rc, out);
    pn_mesh_free(&X);
}
