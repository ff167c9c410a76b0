/* tests/test_edit_anchor.c — `deform --anchor` / `interp --anchor` (issue 26), end to end (needs
 * PN_PANDAS, which `make test` sets).
 *
 * The analytic case: a model whose decoder ignores its input (last layer weights 0, bias R - I
 * with R the 90-degree turn about the z axis, entries exact in float; zero_exact off) decodes
 * every code to J = R on every face, so the Poisson solve returns R X up to a translation.  The
 * source X is an icosphere turned so that vertex a is on the z axis (its antipode b too),
 * then stretched on the side x > 0 so that its centroid is off the axis.  The true rigid motion
 * x -> R x keeps a and b in place: with --anchor vertices:{a, b} the output must be R X (every
 * vertex, to round-off) and a, b exactly X's; with the centroid anchor (the default) they move
 * by about the centroid's distance to the axis, so the test can fail.  Then: a mask anchor equals
 * the vertex set of its faces, flags / weights / index lists agree, --anchor centroid is the
 * default bit for bit, summary.json records the anchor, and bad files fail naming the file. */
#include "test_util.h"

#include "core/fileio.h"
#include "core/npy.h"
#include "geom/primitives.h"
#include "model/model_io.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static const double R90[9] = {0, -1, 0, 1, 0, 0, 0, 0, 1};   /* 90 degrees about z */

/* m.safetensors: a model whose every decode is J = R90 on every face. */
static void write_rigid_model(pn_test_ctx *t, const char *dir) {
    pn_model_config c = pn_model_config_default();
    c.width = 8; c.n_block = 1; c.k_eig = 10; c.latent = 8; c.dec_width = 16; c.dec_layers = 2;
    c.dropout = 0;
    c.zero_exact = 0;
    pn_model M;
    CHECK_OK(t, pn_model_init(&M, &c, 3));
    const int last = M.n_lin - 1;
    for (long i = 0; i < 9L * M.dims[last]; i++) M.P.data[M.dec_w[last] + i] = 0;
    for (int k = 0; k < 9; k++)
        M.P.data[M.dec_b[last] + k] = (pn_real)(R90[k] - (k % 4 == 0 ? 1.0 : 0.0));
    pn_ckpt_meta meta = {0};
    CHECK_OK(t, pn_model_config_to_meta(&c, &meta));
    char p[1200];
    snprintf(p, sizeof p, "%s/m.safetensors", dir);
    CHECK_OK(t, pn_model_save(&M, p, &meta));
    pn_ckpt_meta_free(&meta);
    pn_model_free(&M);
}

/* X: an icosphere with vertex 0 turned onto +z, stretched by 2 in x where x > 0; *b = the index
 * of vertex 0's antipode (also on the z axis).  Written to dir/x.ply (and y.ply = X + 0.1 in y,
 * any target: the decoder ignores it). */
static void write_source(pn_test_ctx *t, const char *dir, pn_mesh *X, int *b) {
    CHECK_OK(t, pn_icosphere(X, 2, 1.0));
    const double *u = X->V;   /* unit vector of vertex 0 -> e_z by Rodrigues' rotation */
    double ax[3] = {u[1], -u[0], 0}, s = sqrt(ax[0] * ax[0] + ax[1] * ax[1]), c = u[2];
    if (s > 1e-15) { ax[0] /= s; ax[1] /= s; }
    for (int v = 0; v < X->nv; v++) {
        double *p = X->V + 3 * v, k_x_p[3] = {ax[1] * p[2], -ax[0] * p[2], ax[0] * p[1] - ax[1] * p[0]};
        double kd = ax[0] * p[0] + ax[1] * p[1], q[3];
        for (int i = 0; i < 3; i++) q[i] = p[i] * c + k_x_p[i] * s + ax[i] * kd * (1 - c);
        memcpy(p, q, sizeof q);
    }
    *b = -1;
    double best = INFINITY;
    for (int v = 1; v < X->nv; v++) {
        double d = 0;
        for (int i = 0; i < 3; i++) d += (X->V[3 * v + i] + X->V[i]) * (X->V[3 * v + i] + X->V[i]);
        if (d < best) best = d, *b = v;
    }
    CHECK(t, best < 1e-20 && fabs(X->V[0]) < 1e-12 && fabs(X->V[1]) < 1e-12,
          "vertex 0 on the z axis with an antipode (%g)", best);
    for (int v = 0; v < X->nv; v++)
        if (X->V[3 * v] > 0) X->V[3 * v] *= 2;
    char p[1200];
    snprintf(p, sizeof p, "%s/x.ply", dir);
    CHECK_OK(t, pn_mesh_write(X, p, NULL, NULL));
    pn_mesh Y;
    CHECK_OK(t, pn_mesh_copy(&Y, X));
    for (int v = 0; v < Y.nv; v++) Y.V[3 * v + 1] += 0.1 * Y.V[3 * v + 2] * Y.V[3 * v + 2];
    snprintf(p, sizeof p, "%s/y.ply", dir);
    CHECK_OK(t, pn_mesh_write(&Y, p, NULL, NULL));
    pn_mesh_free(&Y);
    pn_mesh_free(X);
    snprintf(p, sizeof p, "%s/x.ply", dir);
    CHECK_OK(t, pn_mesh_read(X, p));   /* as the command reads it (float32 coordinates) */
}

static int pandas(pn_test_ctx *t, const char *dir, const char *args, char *out, size_t n) {
    char line[8000];
    snprintf(line, sizeof line, "cd '%s' && %s %s", dir, getenv("PN_PANDAS"), args);
    return pn_test_run(t, line, out, n);
}

static int read_out(pn_test_ctx *t, const char *dir, const char *name, pn_mesh *m) {
    char p[1200];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    return CHECK(t, pn_mesh_read(m, p) == PN_OK, "read %s: %s", p, pn_last_error());
}

/* Largest |A_v - B_v| over all vertices (whole = 1) or over vertices a and b. */
static double max_dist(const double *A, const double *B, int nv, int whole, int a, int b) {
    double d = 0;
    for (int v = 0; v < nv; v++) {
        if (!whole && v != a && v != b) continue;
        double e = 0;
        for (int i = 0; i < 3; i++) e += (A[3 * v + i] - B[3 * v + i]) * (A[3 * v + i] - B[3 * v + i]);
        d = fmax(d, sqrt(e));
    }
    return d;
}

static int same_files(pn_test_ctx *t, const char *dir, const char *f1, const char *f2) {
    char p1[1200], p2[1200];
    snprintf(p1, sizeof p1, "%s/%s", dir, f1);
    snprintf(p2, sizeof p2, "%s/%s", dir, f2);
    unsigned char *a = NULL, *b = NULL;
    size_t na = 0, nb = 0;
    int same = pn_read_file(p1, 1 << 26, &a, &na) == PN_OK &&
               pn_read_file(p2, 1 << 26, &b, &nb) == PN_OK && na == nb && !memcmp(a, b, na);
    pn_free(a);
    pn_free(b);
    return same;
}

PN_TEST(edit, cli_anchor_rigid) {
    if (!getenv("PN_PANDAS")) {
        pn_test_skip(t, "PN_PANDAS not set (make test sets it)");
        return;
    }
    char dir[1024], out[65536], args[4000], p[1200];
    snprintf(dir, sizeof dir, "%s", pn_test_tmpdir(t));
    pn_mesh X;
    int b;
    write_rigid_model(t, dir);
    write_source(t, dir, &X, &b);
    const int nv = X.nv;
    double *T = pn_malloc_array((size_t)nv * 3, sizeof *T);   /* the truth R X */
    for (int v = 0; v < nv; v++)
        for (int i = 0; i < 3; i++)
            T[3 * v + i] = R90[3 * i] * X.V[3 * v] + R90[3 * i + 1] * X.V[3 * v + 1] +
                           R90[3 * i + 2] * X.V[3 * v + 2];
    snprintf(p, sizeof p, "%s/ab.txt", dir);
    char txt[64];
    snprintf(txt, sizeof txt, "# the axis\n0, %d\n", b);
    pn_test_write_file(t, p, txt, strlen(txt));
    const char *C = "--model m.safetensors --source x.ply --target y.ply --cache cache --quiet";
    int rc;
    snprintf(args, sizeof args, "deform %s --out c.ply && %s deform %s --out c2.ply --anchor "
             "centroid && %s deform %s --out v.ply --anchor vertices:ab.txt && %s interp %s "
             "--plain --steps 2 --anchor vertices:ab.txt --out iv && %s interp %s --plain --steps "
             "3 --endpoints kept --anchor vertices:ab.txt --out ik", C, getenv("PN_PANDAS"), C,
             getenv("PN_PANDAS"), C, getenv("PN_PANDAS"), C, getenv("PN_PANDAS"), C);
    rc = pandas(t, dir, args, out, sizeof out);
    pn_mesh V;
    if (CHECK(t, rc == 0, "deform/interp --anchor (rc %d):\n%s", rc, out)) {
        CHECK(t, same_files(t, dir, "c.ply", "c2.ply"), "--anchor centroid is not the default");
        if (read_out(t, dir, "c.ply", &V)) {   /* the centroid anchor moves the axis */
            double d = max_dist(V.V, X.V, nv, 0, 0, b);
            CHECK(t, d > 0.1, "centroid anchor: the axis vertices moved only %g", d);
            pn_mesh_free(&V);
        }
        if (read_out(t, dir, "v.ply", &V)) {
            double d = max_dist(V.V, X.V, nv, 0, 0, b), e = max_dist(V.V, T, nv, 1, 0, 0);
            CHECK(t, d <= 1e-6, "vertex anchor: the fixed vertices moved by %g", d);
            CHECK(t, e <= 1e-5, "vertex anchor: output differs from R X by %g", e);
            pn_test_note_error(t, "fixed vertices", d);
            pn_mesh_free(&V);
        }
        if (read_out(t, dir, "iv/interp_001.ply", &V)) {
            double d = max_dist(V.V, X.V, nv, 0, 0, b);
            CHECK(t, d <= 1e-6, "interp --anchor: the fixed vertices moved by %g", d);
            pn_mesh_free(&V);
        }
        pn_mesh K0 = {0}, K2 = {0}, Y;   /* kept endpoints: X and Y exactly, whatever the anchor */
        snprintf(p, sizeof p, "%s/y.ply", dir);
        if (read_out(t, dir, "ik/interp_000.ply", &K0) && read_out(t, dir, "ik/interp_002.ply", &K2)
            && CHECK(t, pn_mesh_read(&Y, p) == PN_OK, "read y.ply")) {
            double d0 = max_dist(K0.V, X.V, nv, 1, 0, 0), d2 = max_dist(K2.V, Y.V, nv, 1, 0, 0);
            CHECK(t, d0 <= 1e-6 && d2 <= 1e-6, "--endpoints kept --anchor: |step 0 - X| %g, "
                  "|step 2 - Y| %g", d0, d2);
            pn_mesh_free(&Y);
        }
        pn_mesh_free(&K0);
        pn_mesh_free(&K2);
        unsigned char *js = NULL;
        size_t jn = 0;
        snprintf(p, sizeof p, "%s/iv/summary.json", dir);
        CHECK_OK(t, pn_read_file(p, 1 << 20, &js, &jn));
        CHECK(t, js && strstr((char *)js, "\"anchor\":\t\"vertices:ab.txt\"") &&
              strstr((char *)js, "\"anchor_vertices\":\t2"), "summary anchor:\n%s", js);
        pn_free(js);
    }
    /* the same set as .npy index list, as per-vertex flags (uint8) and as float weights: the same
     * weights, the same file */
    int64_t idx[2] = {0, b}, shape[1] = {2};
    uint8_t *fl = pn_calloc((size_t)nv, 1);
    double *wt = pn_calloc((size_t)nv, sizeof *wt);
    fl[0] = fl[b] = 1;
    wt[0] = wt[b] = 1;
    snprintf(p, sizeof p, "%s/ab.npy", dir);
    CHECK_OK(t, pn_npy_write(p, PN_NPY_INT64, idx, 1, shape));
    shape[0] = nv;
    snprintf(p, sizeof p, "%s/abf.npy", dir);
    CHECK_OK(t, pn_npy_write(p, PN_NPY_UINT8, fl, 1, shape));
    snprintf(p, sizeof p, "%s/abw.npy", dir);
    CHECK_OK(t, pn_npy_write(p, PN_NPY_FLOAT64, wt, 1, shape));
    /* a face mask: the faces around vertex 0; and the vertex list of those faces */
    uint8_t *fm = pn_calloc((size_t)X.nf, 1);
    memset(fl, 0, (size_t)nv);
    char list[4096] = "";
    for (int f = 0; f < X.nf; f++)
        for (int c = 0; c < 3; c++) fm[f] |= X.F[3 * f + c] == 0;
    for (int f = 0; f < X.nf; f++)
        for (int c = 0; fm[f] && c < 3; c++) fl[X.F[3 * f + c]] = 1;
    for (int v = 0; v < nv; v++)
        if (fl[v]) snprintf(list + strlen(list), sizeof list - strlen(list), "%d ", v);
    snprintf(p, sizeof p, "%s/ring.txt", dir);
    pn_test_write_file(t, p, list, strlen(list));
    shape[0] = X.nf;
    snprintf(p, sizeof p, "%s/fan.npy", dir);
    CHECK_OK(t, pn_npy_write(p, PN_NPY_UINT8, fm, 1, shape));
    snprintf(args, sizeof args, "deform %s --out n.ply --anchor vertices:ab.npy && %s deform %s "
             "--out f.ply --anchor vertices:abf.npy && %s deform %s --out w.ply --anchor "
             "vertices:abw.npy && %s deform %s --out m.ply --anchor mask:fan.npy && %s deform %s "
             "--out r.ply --anchor vertices:ring.txt", C, getenv("PN_PANDAS"), C,
             getenv("PN_PANDAS"), C, getenv("PN_PANDAS"), C, getenv("PN_PANDAS"), C);
    rc = pandas(t, dir, args, out, sizeof out);
    if (CHECK(t, rc == 0, "anchor files (rc %d):\n%s", rc, out)) {
        CHECK(t, same_files(t, dir, "v.ply", "n.ply") && same_files(t, dir, "v.ply", "f.ply") &&
              same_files(t, dir, "v.ply", "w.ply"), "text, .npy list, flags and weights differ");
        CHECK(t, same_files(t, dir, "m.ply", "r.ply"), "a mask anchor is not its faces' vertices");
        CHECK(t, !same_files(t, dir, "m.ply", "v.ply"), "the ring anchor equals the axis anchor");
    }
    pn_free(fl);
    pn_free(wt);
    pn_free(fm);
    pn_free(T);
    pn_mesh_free(&X);
}

/* One bad --anchor: exit status want and the message holding needle. */
static void bad_anchor(pn_test_ctx *t, const char *dir, const char *extra, int want,
                       const char *needle) {
    char args[2000], out[8192];
    snprintf(args, sizeof args, "deform --model m.safetensors --source x.ply --target y.ply "
             "--cache cache --out o.ply %s", extra);
    int rc = pandas(t, dir, args, out, sizeof out);
    CHECK(t, rc == want && strstr(out, needle), "%s: exit %d (want %d), message:\n%s\n(want '%s')",
          extra, rc, want, out, needle);
}

PN_TEST(edit, cli_anchor_errors) {
    if (!getenv("PN_PANDAS")) {
        pn_test_skip(t, "PN_PANDAS not set (make test sets it)");
        return;
    }
    char dir[1024], p[1200];
    snprintf(dir, sizeof dir, "%s", pn_test_tmpdir(t));
    pn_mesh X;
    int b;
    write_rigid_model(t, dir);
    write_source(t, dir, &X, &b);
    char txt[64];
    snprintf(txt, sizeof txt, "3 %d\n", X.nv);
    pn_test_write_file(t, pn_test_tmp_path(t, "range.txt"), txt, strlen(txt));
    pn_test_write_file(t, pn_test_tmp_path(t, "twice.txt"), "4 7 4\n", 6);
    pn_test_write_file(t, pn_test_tmp_path(t, "word.txt"), "4\nwrist\n", 8);
    pn_test_write_file(t, pn_test_tmp_path(t, "none.txt"), "# nothing\n", 10);
    int64_t shape[1] = {X.nv - 1};
    uint8_t *fl = pn_calloc((size_t)X.nv, 1);
    double *w = pn_calloc((size_t)X.nv, sizeof *w);
    fl[2] = 1;
    snprintf(p, sizeof p, "%s/short.npy", dir);
    CHECK_OK(t, pn_npy_write(p, PN_NPY_BOOL, fl, 1, shape));
    w[5] = 1.5;
    shape[0] = X.nv;
    snprintf(p, sizeof p, "%s/heavy.npy", dir);
    CHECK_OK(t, pn_npy_write(p, PN_NPY_FLOAT64, w, 1, shape));
    w[5] = 0.25;
    shape[0] = X.nv - 3;
    snprintf(p, sizeof p, "%s/soft_short.npy", dir);
    CHECK_OK(t, pn_npy_write(p, PN_NPY_FLOAT64, w, 1, shape));
    bad_anchor(t, dir, "--anchor vertices:range.txt", 1, "range.txt: element 1: vertex index");
    bad_anchor(t, dir, "--anchor vertices:range.txt", 1, "out of range");
    bad_anchor(t, dir, "--anchor vertices:twice.txt", 1, "twice.txt: element 2: vertex index 4 listed twice");
    bad_anchor(t, dir, "--anchor vertices:word.txt", 1, "word.txt: line 2: 'wrist' is not a vertex index");
    bad_anchor(t, dir, "--anchor vertices:none.txt", 1, "none.txt: the anchor selects no vertex");
    bad_anchor(t, dir, "--anchor vertices:short.npy", 1, "short.npy: a 0/1 vertex set of");
    bad_anchor(t, dir, "--anchor vertices:heavy.npy", 1, "heavy.npy: vertex 5 has weight 1.5");
    bad_anchor(t, dir, "--anchor vertices:soft_short.npy", 1, "soft_short.npy:");
    bad_anchor(t, dir, "--anchor vertices:missing.txt", 1, "missing.txt");
    bad_anchor(t, dir, "--anchor vertices:x.ply", 1, "x.ply: a painted mesh is a mask");
    bad_anchor(t, dir, "--anchor mask:short.npy", 1, "short.npy");
    bad_anchor(t, dir, "--anchor wrist", 2, "--anchor wrist: give centroid, vertices:FILE or mask:FILE");
    bad_anchor(t, dir, "--anchor vertices:", 2, "--anchor vertices:");
    bad_anchor(t, dir, "--anchor vertices:none.txt --mask short.npy", 2, "--anchor is for the full path");
    bad_anchor(t, dir, "--anchor vertices:o.ply", 2, "--anchor");
    pn_free(fl);
    pn_free(w);
    pn_mesh_free(&X);
}
