/* tests/test_edit_transplant.c — the transplant of a same-mesh pose's Jacobians into a mask
 * (edit/transplant.h), on analytic cases: a pose that differs only inside the mask comes back
 * exactly; m = 0 gives X, no mask gives Y at X's centroid; a rigid turn of the whole mesh moves a
 * masked cap with its surroundings in the parent frame (so nothing moves), and not in the world
 * frame; a target of another mesh is refused with a message. */
#include "test_util.h"
#include "edit/transplant.h"
#include "core/npy.h"
#include "geom/primitives.h"

#include <stdio.h>
#include <stdlib.h>

#include <math.h>
#include <string.h>

static double max_abs_diff(const double *A, const double *B, long n) {
    double m = 0;
    for (long k = 0; k < n; k++) m = fmax(m, fabs(A[k] - B[k]));
    return m;
}

/* V = R (V - c) + c for every vertex with y > ymin (all when ymin = -inf); R about z. */
static void turn_above(pn_mesh *Y, double ymin, double angle, const double c[3]) {
    const double cs = cos(angle), sn = sin(angle);
    for (int v = 0; v < Y->nv; v++) {
        double *p = Y->V + 3L * v;
        if (!(p[1] > ymin)) continue;
        double x = p[0] - c[0], y = p[1] - c[1];
        p[0] = c[0] + cs * x - sn * y;
        p[1] = c[1] + sn * x + cs * y;
    }
}

PN_TEST(edit, transplant_analytic_cases) {
    pn_mesh X, Y, Z;
    CHECK_OK(t, pn_uv_ellipsoid(&X, 16, 14, 0.6, 1.0, 0.4, 0.3));
    pn_operators op;
    pn_operators_opts oo;
    pn_operators_opts_default(&oo);
    oo.K = 8;
    CHECK_OK(t, pn_operators_init(&op, &X, &oo));
    CHECK_OK(t, pn_mesh_copy(&Y, &X));
    const long n3 = 3L * X.nv;
    double *m = pn_malloc_array((size_t)X.nf, sizeof *m), *V = pn_malloc_array((size_t)n3, sizeof *V);
    /* a cap above y = 0.5 turned by 0.4 rad about a point on it; the mask: every face with a
     * moved vertex, so that Y's Jacobians differ from X's only inside it */
    const double c[3] = {0, 0.5, 0};
    turn_above(&Y, 0.5, 0.4, c);
    int nm = 0;
    for (int f = 0; f < X.nf; f++) {
        m[f] = 0;
        for (int k = 0; k < 3; k++) m[f] = fmax(m[f], X.V[3L * X.F[3L * f + k] + 1] > 0.5 ? 1.0 : 0.0);
        nm += m[f] > 0;
    }
    CHECK(t, nm > 10 && nm < X.nf / 2, "%d of %d faces masked", nm, X.nf);
    for (int fr = 0; fr < 2; fr++) {
        CHECK_OK(t, pn_edit_transplant(&X, &op, &Y, m, 1.0, (pn_edit_frame)fr, V));
        double e = max_abs_diff(V, Y.V, n3);
        CHECK(t, e < 1e-9, "frame %d: a pose that differs inside the mask only: |V - Y| %.2e", fr, e);
    }
    /* m = 0: X; alpha = 0: X */
    double *zero = pn_calloc((size_t)X.nf, sizeof *zero);
    CHECK_OK(t, pn_edit_transplant(&X, &op, &Y, zero, 1.0, PN_EDIT_FRAME_PARENT, V));
    CHECK(t, max_abs_diff(V, X.V, n3) < 1e-9, "m = 0 gives X (%.2e)", max_abs_diff(V, X.V, n3));
    CHECK_OK(t, pn_edit_transplant(&X, &op, &Y, m, 0.0, PN_EDIT_FRAME_PARENT, V));
    CHECK(t, max_abs_diff(V, X.V, n3) < 1e-9, "alpha = 0 gives X (%.2e)", max_abs_diff(V, X.V, n3));
    /* no mask: Y, placed at X's centroid (the cap moved, so Y's centroid is elsewhere) */
    CHECK_OK(t, pn_edit_transplant(&X, &op, &Y, NULL, 1.0, PN_EDIT_FRAME_PARENT, V));
    double cx[3] = {0}, cy[3] = {0};
    for (int v = 0; v < X.nv; v++)
        for (int k = 0; k < 3; k++) { cx[k] += X.V[3L * v + k] / X.nv; cy[k] += Y.V[3L * v + k] / X.nv; }
    double e = 0;
    for (int v = 0; v < X.nv; v++)
        for (int k = 0; k < 3; k++) e = fmax(e, fabs(V[3L * v + k] - (Y.V[3L * v + k] - cy[k] + cx[k])));
    CHECK(t, e < 1e-9 && fabs(cy[0] - cx[0]) > 1e-3, "no mask: Y at X's centroid (%.2e)", e);
    /* the whole mesh turned rigidly: in the parent frame the cap turns with its surroundings,
     * which stay, so nothing moves; in the world frame the cap alone turns */
    CHECK_OK(t, pn_mesh_copy(&Z, &X));
    const double o[3] = {0, 0, 0};
    turn_above(&Z, -HUGE_VAL, 0.5, o);
    CHECK_OK(t, pn_edit_transplant(&X, &op, &Z, m, 1.0, PN_EDIT_FRAME_PARENT, V));
    double ep = max_abs_diff(V, X.V, n3);
    CHECK_OK(t, pn_edit_transplant(&X, &op, &Z, m, 1.0, PN_EDIT_FRAME_WORLD, V));
    double ew = max_abs_diff(V, X.V, n3);
    CHECK(t, ep < 1e-6 && ew > 0.05, "rigid turn: parent frame moves %.2e (expected 0), world %.3f",
          ep, ew);
    /* another mesh */
    pn_mesh W;
    CHECK_OK(t, pn_uv_ellipsoid(&W, 12, 10, 0.6, 1.0, 0.4, 0.3));
    memcpy(V, X.V, (size_t)n3 * sizeof *V);
    CHECK_FAILS(t, pn_edit_transplant(&X, &op, &W, m, 1.0, PN_EDIT_FRAME_PARENT, V),
                PN_ERR_INVALID, "a transplant needs a pose of the source mesh itself");
    CHECK(t, max_abs_diff(V, X.V, n3) == 0, "V unchanged on an error");
    int32_t keep = Y.F[3 * 5 + 1];
    Y.F[3 * 5 + 1] = Y.F[3 * 5 + 2];
    Y.F[3 * 5 + 2] = keep;
    CHECK_FAILS(t, pn_edit_transplant(&X, &op, &Y, m, 1.0, PN_EDIT_FRAME_PARENT, V),
                PN_ERR_INVALID, "face 5 of the target is");
    pn_mesh_free(&W);
    pn_mesh_free(&Z);
    pn_free(zero);
    pn_free(m);
    pn_free(V);
    pn_mesh_free(&Y);
    pn_operators_free(&op);
    pn_mesh_free(&X);
}

/* `pandas transplant` end to end: the cap example above through files (PLY, a .npy face mask),
 * then a target of another mesh (exit 1, the file named) and a missing --mask (exit 2). */
PN_TEST(edit, transplant_command) {
    if (!getenv("PN_PANDAS")) {
        pn_test_skip(t, "PN_PANDAS not set (make test sets it)");
        return;
    }
    pn_mesh X, Y, W;
    CHECK_OK(t, pn_uv_ellipsoid(&X, 16, 14, 0.6, 1.0, 0.4, 0.3));
    CHECK_OK(t, pn_uv_ellipsoid(&W, 12, 10, 0.6, 1.0, 0.4, 0.3));
    CHECK_OK(t, pn_mesh_copy(&Y, &X));
    const double c[3] = {0, 0.5, 0};
    turn_above(&Y, 0.5, 0.4, c);
    double *m = pn_malloc_array((size_t)X.nf, sizeof *m);
    for (int f = 0; f < X.nf; f++) {
        m[f] = 0;
        for (int k = 0; k < 3; k++) m[f] = fmax(m[f], X.V[3L * X.F[3L * f + k] + 1] > 0.5 ? 1.0 : 0.0);
    }
    const char *dir = pn_test_tmpdir(t);
    char px[1200], py[1200], pw[1200], pm[1200], line[8000], out[8192];
    snprintf(px, sizeof px, "%s/x.ply", dir);
    snprintf(py, sizeof py, "%s/y.ply", dir);
    snprintf(pw, sizeof pw, "%s/w.ply", dir);
    snprintf(pm, sizeof pm, "%s/cap.npy", dir);
    CHECK_OK(t, pn_mesh_write(&X, px, NULL, NULL));
    CHECK_OK(t, pn_mesh_write(&Y, py, NULL, NULL));
    CHECK_OK(t, pn_mesh_write(&W, pw, NULL, NULL));
    CHECK_OK(t, pn_npy_write(pm, PN_NPY_FLOAT64, m, 1, (int64_t[]){X.nf}));
    snprintf(line, sizeof line, "cd '%s' && %s transplant --source x.ply --target y.ply --mask "
             "cap.npy --reference y.ply --cache '' --out res/", dir, getenv("PN_PANDAS"));
    int rc = pn_test_run(t, line, out, sizeof out);
    CHECK(t, rc == 0 && strstr(out, "against the reference"), "transplant: exit %d\n%s", rc, out);
    pn_mesh R;
    char pr[1300];
    snprintf(pr, sizeof pr, "%s/res/transplant.ply", dir);
    if (CHECK(t, pn_mesh_read(&R, pr) == PN_OK, "read %s: %s", pr, pn_last_error())) {
        double e = max_abs_diff(R.V, Y.V, 3L * X.nv);
        CHECK(t, R.nv == X.nv && e < 1e-5, "the file equals Y to the precision of PLY (%.2e)", e);
        pn_mesh_free(&R);
    }
    snprintf(pr, sizeof pr, "%s/res/summary.json", dir);
    FILE *f = fopen(pr, "r");
    CHECK(t, f != NULL, "summary.json written");
    if (f) fclose(f);
    snprintf(line, sizeof line, "cd '%s' && %s transplant --source x.ply --target w.ply --mask "
             "cap.npy --cache '' --out bad.ply", dir, getenv("PN_PANDAS"));
    rc = pn_test_run(t, line, out, sizeof out);
    CHECK(t, rc == 1 && strstr(out, "w.ply") && strstr(out, "pose of the source mesh itself"),
          "another mesh: exit %d\n%s", rc, out);
    snprintf(pr, sizeof pr, "%s/bad.ply", dir);
    f = fopen(pr, "r");
    CHECK(t, f == NULL, "nothing written on an error");
    if (f) fclose(f);
    snprintf(line, sizeof line, "cd '%s' && %s transplant --source x.ply --target y.ply --out z.ply",
             dir, getenv("PN_PANDAS"));
    rc = pn_test_run(t, line, out, sizeof out);
    CHECK(t, rc == 2 && strstr(out, "--mask"), "no --mask: exit %d\n%s", rc, out);
    pn_free(m);
    pn_mesh_free(&W);
    pn_mesh_free(&Y);
    pn_mesh_free(&X);
}
