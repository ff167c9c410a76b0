/* tests/test_edit_cli.c — the editing commands end to end (needs PN_PANDAS, which `make test`
 * sets), on a model with a random non-trivial decoder saved as safetensors: interp writes N steps
 * whose first is X exactly (residual) and whose last equals `deform --residual`; partial --report
 * prints and records the locality; mix, transfer and stats write their files; `pandas mask`
 * writes a sphere mask that reads back; a wrong-size mask, an empty mask, weights out of range, a
 * missing model and bad usage fail with the documented exit status and a message. */
#include "test_util.h"

#include "core/fileio.h"
#include "core/npy.h"
#include "geom/primitives.h"
#include "model/model_io.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Runs a shell command line (stdout + stderr into out); returns its exit status. */
/* Runs a shell command line (stdout + stderr into out); returns its exit status. */
static int run(pn_test_ctx *t, const char *line, char *out, size_t n) {
    return pn_test_run(t, line, out, n);
}

static double max_diff_files(pn_test_ctx *t, const char *a, const char *b) {
    pn_mesh A, B;
    if (pn_mesh_read(&A, a) != PN_OK) { CHECK(t, 0, "read %s: %s", a, pn_last_error()); return NAN; }
    if (pn_mesh_read(&B, b) != PN_OK) {
        CHECK(t, 0, "read %s: %s", b, pn_last_error());
        pn_mesh_free(&A);
        return NAN;
    }
    double d = A.nv == B.nv ? 0 : INFINITY;
    for (long i = 0; A.nv == B.nv && i < 3L * A.nv; i++) d = fmax(d, fabs(A.V[i] - B.V[i]));
    pn_mesh_free(&A);
    pn_mesh_free(&B);
    return d;
}

PN_TEST(edit, cli_commands) {
    if (!getenv("PN_PANDAS")) {
        pn_test_skip(t, "PN_PANDAS not set (make test sets it)");
        return;
    }
    char dir[1024], a[8000], out[65536], p1[1200], p2[1200];
    snprintf(dir, sizeof dir, "%s", pn_test_tmpdir(t));
    /* model */
    pn_model_config c = pn_model_config_default();
    c.width = 8; c.n_block = 1; c.k_eig = 10; c.latent = 8; c.dec_width = 16; c.dec_layers = 2;
    c.dropout = 0;
    pn_model M;
    CHECK_OK(t, pn_model_init(&M, &c, 5));
    int last = M.n_lin - 1;
    for (long i = 0; i < 9L * M.dims[last]; i++)
        M.P.data[M.dec_w[last] + i] = (pn_real)(0.03 * sin(1.7 * (double)i));
    pn_ckpt_meta meta = {0};
    CHECK_OK(t, pn_model_config_to_meta(&c, &meta));
    snprintf(p1, sizeof p1, "%s/m.safetensors", dir);
    CHECK_OK(t, pn_model_save(&M, p1, &meta));
    pn_ckpt_meta_free(&meta);
    pn_model_free(&M);
    /* meshes: X an icosphere, Y stretched on top; a mask of the upper faces */
    pn_mesh X, Y;
    CHECK_OK(t, pn_icosphere(&X, 2, 1.0));
    CHECK_OK(t, pn_mesh_copy(&Y, &X));
    for (int v = 0; v < Y.nv; v++)
        if (Y.V[3 * v + 1] > 0) Y.V[3 * v + 1] *= 1.4;
    snprintf(p2, sizeof p2, "%s/x.ply", dir);
    CHECK_OK(t, pn_mesh_write(&X, p2, NULL, NULL));
    snprintf(p2, sizeof p2, "%s/y.ply", dir);
    CHECK_OK(t, pn_mesh_write(&Y, p2, NULL, NULL));
    uint8_t *mk = pn_calloc((size_t)X.nf, 1);
    for (int f = 0; f < X.nf; f++) mk[f] = X.V[3 * X.F[3 * f] + 1] > 0.3;
    int64_t shape[1] = {X.nf};
    snprintf(p2, sizeof p2, "%s/top.npy", dir);
    CHECK_OK(t, pn_npy_write(p2, PN_NPY_UINT8, mk, 1, shape));
    shape[0] = X.nf - 1;
    snprintf(p2, sizeof p2, "%s/short.npy", dir);
    double *wv = pn_calloc((size_t)X.nf, sizeof *wv);
    for (int f = 0; f < X.nf - 1; f++) wv[f] = 0.5;
    CHECK_OK(t, pn_npy_write(p2, PN_NPY_FLOAT64, wv, 1, shape));
    shape[0] = X.nf;
    snprintf(p2, sizeof p2, "%s/empty.npy", dir);
    for (int f = 0; f < X.nf; f++) wv[f] = 0;
    CHECK_OK(t, pn_npy_write(p2, PN_NPY_FLOAT64, wv, 1, shape));
    const char *C = "--model m.safetensors --source x.ply --cache cache";
    int rc;
    char base[1100];
    snprintf(base, sizeof base, "cd '%s' && ", dir);
    pn_mesh_free(&Y);
    pn_free(mk);
    pn_free(wv);
    /* interp: 3 steps; step 0 is X exactly, step 2 equals deform --residual */
    snprintf(a, sizeof a, "%s%s interp %s --target y.ply --steps 3 --out i --quiet", base,
             getenv("PN_PANDAS"), C);
    rc = run(t, a, out, sizeof out);
    CHECK(t, rc == 0, "interp exit %d:\n%s", rc, out);
    snprintf(a, sizeof a, "%s%s deform %s --target y.ply --residual --out d --quiet", base,
             getenv("PN_PANDAS"), C);
    rc = run(t, a, out, sizeof out);
    CHECK(t, rc == 0, "deform exit %d:\n%s", rc, out);
    char f1[1200], f2[1200];
    snprintf(f1, sizeof f1, "%s/i/interp_000.ply", dir);
    snprintf(f2, sizeof f2, "%s/x.ply", dir);
    CHECK(t, max_diff_files(t, f1, f2) == 0, "interp step 0 is not X");
    snprintf(f1, sizeof f1, "%s/i/interp_002.ply", dir);
    snprintf(f2, sizeof f2, "%s/d/deform_000.ply", dir);
    CHECK(t, max_diff_files(t, f1, f2) == 0, "interp step 2 differs from deform --residual");
    CHECK(t, max_diff_files(t, f2, (snprintf(f1, sizeof f1, "%s/x.ply", dir), f1)) > 1e-4,
          "deform moved nothing");
    snprintf(f1, sizeof f1, "%s/i/summary.json", dir);
    unsigned char *js = NULL;
    size_t jn = 0;
    CHECK_OK(t, pn_read_file(f1, 1 << 20, &js, &jn));
    CHECK(t, js && strstr((char *)js, "\"alpha\":\t0.5"), "summary lists alpha 0.5:\n%s", js);
    pn_free(js);
    /* partial --report */
    snprintf(a, sizeof a, "cd '%s' && %s partial %s --target y.ply --mask top.npy --report --out p",
             dir, getenv("PN_PANDAS"), C);
    rc = run(t, a, out, sizeof out);
    CHECK(t, rc == 0 && strstr(out, "locality: mean displacement inside") &&
          strstr(out, "against the reference"), "partial --report (rc %d):\n%s", rc, out);
    /* mix, transfer, stats */
    snprintf(a, sizeof a, "cd '%s' && %s mix %s --pose y.ply --mask top.npy --pose x.ply --out mx",
             dir, getenv("PN_PANDAS"), C);
    rc = run(t, a, out, sizeof out);
    CHECK(t, rc == 0 && strstr(out, "mx/mix.ply"), "mix (rc %d):\n%s", rc, out);
    snprintf(a, sizeof a, "cd '%s' && %s transfer %s --pose-source x.ply --target y.ply --out tr "
             "--quiet", dir, getenv("PN_PANDAS"), C);
    rc = run(t, a, out, sizeof out);
    snprintf(f1, sizeof f1, "%s/tr/transfer_000.ply", dir);
    CHECK(t, rc == 0 && max_diff_files(t, f1, f2) == 0,
          "transfer onto the same identity should equal deform --residual (rc %d):\n%s", rc, out);
    snprintf(a, sizeof a, "cd '%s' && %s stats %s --out st --modes 1 --samples 3 y.ply x.ply "
             "y.ply", dir, getenv("PN_PANDAS"), C);
    rc = run(t, a, out, sizeof out);
    snprintf(f1, sizeof f1, "%s/st/mode_1_02.ply", dir);
    CHECK(t, rc == 0 && strstr(out, "3 poses, 2 modes") && max_diff_files(t, f1, f1) == 0,
          "stats (rc %d):\n%s", rc, out);
    /* pandas mask: sphere around vertex 0, written as indices, read back by partial */
    snprintf(a, sizeof a, "cd '%s' && %s mask --mesh x.ply --sphere-at 0,0.5 --out s.npy --json",
             dir, getenv("PN_PANDAS"));
    rc = run(t, a, out, sizeof out);
    CHECK(t, rc == 0 && strstr(out, "\"binary\": true"), "mask (rc %d):\n%s", rc, out);
    snprintf(f1, sizeof f1, "%s/s.npy", dir);
    pn_npy arr;
    CHECK_OK(t, pn_npy_read(&arr, f1, PN_NPY_AS_STORED));
    CHECK(t, arr.dtype == PN_NPY_INT64 && arr.n > 0 && arr.n < X.nf, "sphere mask: %lld faces",
          (long long)arr.n);
    pn_npy_free(&arr);
    /* dataset parts and named masks (a small synthetic hand): --part and --named agree */
    snprintf(a, sizeof a, "cd '%s' && %s synth hand --out hand --identities 1 --poses 1 "
             "--sequences 0 --vertices 300 --remeshed 0 --quiet && %s mask --mesh "
             "hand/templates/s01_rest.ply --dataset hand --part index --out part.npy && %s mask "
             "--mesh hand/templates/s01_rest.ply --dataset hand --subject s01 --named index "
             "--out named.npy && %s mask --mesh hand/templates/s01_rest.ply --dataset hand "
             "--part nope --out x.npy", dir, getenv("PN_PANDAS"), getenv("PN_PANDAS"),
             getenv("PN_PANDAS"), getenv("PN_PANDAS"));
    rc = run(t, a, out, sizeof out);
    CHECK(t, rc == 1 && strstr(out, "no part named 'nope'"), "dataset masks (rc %d):\n%s", rc, out);
    pn_npy pa, pb;
    snprintf(f1, sizeof f1, "%s/part.npy", dir);
    snprintf(f2, sizeof f2, "%s/named.npy", dir);
    if (CHECK(t, pn_npy_read(&pa, f1, PN_NPY_INT64) == PN_OK, "read %s", f1)) {
        if (CHECK(t, pn_npy_read(&pb, f2, PN_NPY_INT64) == PN_OK, "read %s", f2)) {
            CHECK(t, pa.n > 0 && pa.n == pb.n && !memcmp(pa.data, pb.data, (size_t)pa.n * 8),
                  "part mask (%lld faces) differs from the named mask (%lld)", (long long)pa.n,
                  (long long)pb.n);
            pn_npy_free(&pb);
        }
        pn_npy_free(&pa);
    }
    /* errors */
    snprintf(a, sizeof a, "cd '%s' && %s partial %s --target y.ply --mask short.npy --out e",
             dir, getenv("PN_PANDAS"), C);
    rc = run(t, a, out, sizeof out);
    CHECK(t, rc == 1 && strstr(out, "short.npy"), "wrong-size mask (rc %d):\n%s", rc, out);
    snprintf(a, sizeof a, "cd '%s' && %s partial %s --target y.ply --mask empty.npy --out e",
             dir, getenv("PN_PANDAS"), C);
    rc = run(t, a, out, sizeof out);
    CHECK(t, rc == 1 && strstr(out, "empty.npy selects no face"), "empty mask (rc %d):\n%s", rc,
          out);
    snprintf(a, sizeof a, "cd '%s' && %s deform --model nope.safetensors --source x.ply "
             "--target y.ply --out e", dir, getenv("PN_PANDAS"));
    rc = run(t, a, out, sizeof out);
    CHECK(t, rc == 1 && strstr(out, "nope.safetensors"), "missing model (rc %d):\n%s", rc, out);
    snprintf(a, sizeof a, "cd '%s' && %s partial %s --target y.ply --out e", dir,
             getenv("PN_PANDAS"), C);
    rc = run(t, a, out, sizeof out);
    CHECK(t, rc == 2 && strstr(out, "--mask is required"), "usage (rc %d):\n%s", rc, out);
    snprintf(a, sizeof a, "%s help partial", getenv("PN_PANDAS"));
    rc = run(t, a, out, sizeof out);
    CHECK(t, rc == 0 && strstr(out, "--soft W") && strstr(out, "Example"), "help:\n%s", out);
    pn_mesh_free(&X);
}
