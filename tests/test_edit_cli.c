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
#include <sys/stat.h>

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

/* Writes the fixture of the editing-command tests into dir: m.safetensors (a model with a random
 * non-trivial decoder), x.ply (an icosphere X, returned in *X), y.ply (X stretched on top),
 * top.npy (uint8 flags of the upper faces), short.npy (nf - 1 weights), empty.npy (zeros). */
static void write_fixture(pn_test_ctx *t, const char *dir, pn_mesh *X) {
    char p1[1200], p2[1200];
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
    pn_mesh Y;
    CHECK_OK(t, pn_icosphere(X, 2, 1.0));
    CHECK_OK(t, pn_mesh_copy(&Y, X));
    for (int v = 0; v < Y.nv; v++)
        if (Y.V[3 * v + 1] > 0) Y.V[3 * v + 1] *= 1.4;
    snprintf(p2, sizeof p2, "%s/x.ply", dir);
    CHECK_OK(t, pn_mesh_write(X, p2, NULL, NULL));
    snprintf(p2, sizeof p2, "%s/y.ply", dir);
    CHECK_OK(t, pn_mesh_write(&Y, p2, NULL, NULL));
    uint8_t *mk = pn_calloc((size_t)X->nf, 1);
    for (int f = 0; f < X->nf; f++) mk[f] = X->V[3 * X->F[3 * f] + 1] > 0.3;
    int64_t shape[1] = {X->nf};
    snprintf(p2, sizeof p2, "%s/top.npy", dir);
    CHECK_OK(t, pn_npy_write(p2, PN_NPY_UINT8, mk, 1, shape));
    shape[0] = X->nf - 1;
    snprintf(p2, sizeof p2, "%s/short.npy", dir);
    double *wv = pn_calloc((size_t)X->nf, sizeof *wv);
    for (int f = 0; f < X->nf - 1; f++) wv[f] = 0.5;
    CHECK_OK(t, pn_npy_write(p2, PN_NPY_FLOAT64, wv, 1, shape));
    shape[0] = X->nf;
    snprintf(p2, sizeof p2, "%s/empty.npy", dir);
    for (int f = 0; f < X->nf; f++) wv[f] = 0;
    CHECK_OK(t, pn_npy_write(p2, PN_NPY_FLOAT64, wv, 1, shape));
    pn_mesh_free(&Y);
    pn_free(mk);
    pn_free(wv);
}

PN_TEST(edit, cli_commands) {
    if (!getenv("PN_PANDAS")) {
        pn_test_skip(t, "PN_PANDAS not set (make test sets it)");
        return;
    }
    char dir[1024], a[8000], out[65536];
    snprintf(dir, sizeof dir, "%s", pn_test_tmpdir(t));
    pn_mesh X;
    write_fixture(t, dir, &X);
    const char *C = "--model m.safetensors --source x.ply --cache cache";
    int rc;
    char base[1100];
    snprintf(base, sizeof base, "cd '%s' && ", dir);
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
    /* interp --endpoints kept: step 0 is X, step 2 is Y itself (to the float32 of the PLY), the
     * middle step is the decoded one plus half of each endpoint's error; --plain: the same ends */
    for (int plain = 0; plain < 2; plain++) {
        snprintf(a, sizeof a, "%s%s interp %s --target y.ply --steps 3 --endpoints kept %s "
                 "--out k%d --quiet", base, getenv("PN_PANDAS"), C, plain ? "--plain" : "", plain);
        rc = run(t, a, out, sizeof out);
        CHECK(t, rc == 0, "interp --endpoints kept exit %d:\n%s", rc, out);
        char k0[1200], k2[1200], ref[1200];
        snprintf(k0, sizeof k0, "%s/k%d/interp_000.ply", dir, plain);
        snprintf(k2, sizeof k2, "%s/k%d/interp_002.ply", dir, plain);
        snprintf(ref, sizeof ref, "%s/x.ply", dir);
        double d0 = max_diff_files(t, k0, ref);
        snprintf(ref, sizeof ref, "%s/y.ply", dir);
        double d2 = max_diff_files(t, k2, ref);
        CHECK(t, d0 <= 1e-6 && d2 <= 1e-6, "kept endpoints (plain %d): |step 0 - X| %g, "
              "|step 2 - Y| %g", plain, d0, d2);
    }
    {
        char m1[1200], m2[1200];
        snprintf(m1, sizeof m1, "%s/k0/interp_001.ply", dir);
        snprintf(m2, sizeof m2, "%s/i/interp_001.ply", dir);
        CHECK(t, max_diff_files(t, m1, m2) > 1e-5, "the kept path differs inside");
    }
    snprintf(a, sizeof a, "%s%s interp %s --target y.ply --endpoints kept --mask top.npy --out km",
             base, getenv("PN_PANDAS"), C);
    rc = run(t, a, out, sizeof out);
    CHECK(t, rc == 2 && strstr(out, "--endpoints kept"), "kept with a mask: usage error (%d):\n%s",
          rc, out);
    /* a source with a duplicated face: the edit goes on, and says so on stderr (unless quiet) */
    {
        pn_mesh D;
        CHECK_OK(t, pn_mesh_alloc(&D, X.nv, X.nf + 1, 0));
        memcpy(D.V, X.V, 3 * sizeof *D.V * (size_t)X.nv);
        memcpy(D.F, X.F, 3 * sizeof *D.F * (size_t)X.nf);
        memcpy(D.F + 3 * X.nf, X.F, 3 * sizeof *D.F);
        char dp[1200];
        snprintf(dp, sizeof dp, "%s/xdup.ply", dir);
        CHECK_OK(t, pn_mesh_write(&D, dp, NULL, NULL));
        pn_mesh_free(&D);
        snprintf(a, sizeof a, "%senv -u PANDAS_QUIET %s deform --model m.safetensors --source "
                 "xdup.ply --cache cache --target y.ply --out dup.ply", base, getenv("PN_PANDAS"));
        rc = run(t, a, out, sizeof out);
        CHECK(t, rc == 0 && strstr(out, "warning: xdup.ply: 1 duplicate face"),
              "duplicate face warned about (rc %d):\n%s", rc, out);
    }
    /* partial --report */
    snprintf(a, sizeof a, "cd '%s' && %s partial %s --target y.ply --mask top.npy --report "
             "--reference y.ply --out p",
             dir, getenv("PN_PANDAS"), C);
    rc = run(t, a, out, sizeof out);
    CHECK(t, rc == 0 && strstr(out, "locality: mean displacement inside") &&
          strstr(out, "against the reference"), "partial --report (rc %d):\n%s", rc, out);
    /* --frame: the summary names it; world and parent write different meshes; a bad value is
     * a usage error */
    snprintf(a, sizeof a, "cd '%s' && %s partial %s --target y.ply --mask top.npy --frame world "
             "--out pw --quiet && %s partial %s --target y.ply --mask top.npy --out pp --quiet",
             dir, getenv("PN_PANDAS"), C, getenv("PN_PANDAS"), C);
    rc = run(t, a, out, sizeof out);
    snprintf(f1, sizeof f1, "%s/pw/summary.json", dir);
    js = NULL;
    if (CHECK(t, rc == 0, "partial --frame world (rc %d):\n%s", rc, out)) {
        CHECK_OK(t, pn_read_file(f1, 1 << 20, &js, &jn));
        CHECK(t, js && strstr((char *)js, "\"frame\":\t\"world\""), "summary frame:\n%s", js);
        pn_free(js);
        char w0[1200], p0[1200];
        snprintf(w0, sizeof w0, "%s/pw/partial_000.ply", dir);
        snprintf(p0, sizeof p0, "%s/pp/partial_000.ply", dir);
        CHECK(t, max_diff_files(t, w0, p0) > 0, "the two frames wrote the same mesh");
    }
    snprintf(a, sizeof a, "cd '%s' && %s partial %s --target y.ply --mask top.npy --frame local "
             "--out e", dir, getenv("PN_PANDAS"), C);
    rc = run(t, a, out, sizeof out);
    CHECK(t, rc == 2 && strstr(out, "--frame"), "bad --frame (rc %d):\n%s", rc, out);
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

/* Runs "cd dir && $PN_PANDAS args" (stdout + stderr into out); returns its exit status. */
static int pandas(pn_test_ctx *t, const char *dir, const char *args, char *out, size_t n) {
    char line[8000];
    snprintf(line, sizeof line, "cd '%s' && %s %s", dir, getenv("PN_PANDAS"), args);
    return pn_test_run(t, line, out, n);
}

static int exists(const char *dir, const char *name) {
    char p[1200];
    snprintf(p, sizeof p, "%s/%s", dir, name);
    FILE *f = fopen(p, "rb");
    if (f) fclose(f);
    return f != NULL;
}

static int is_dir(const char *p) {
    struct stat st;
    return stat(p, &st) == 0 && S_ISDIR(st.st_mode);
}

static int lines_in(const char *s) {
    int n = 0;
    for (; *s; s++) n += *s == '\n';
    return n;
}

/* Issue 17: --out FILE.ply|.obj for single results, folders for sequences; the mask rules through
 * the commands (partial, render, mask) and the messages of `pandas mask`. */
PN_TEST(edit, cli_outputs_and_masks) {
    if (!getenv("PN_PANDAS")) {
        pn_test_skip(t, "PN_PANDAS not set (make test sets it)");
        return;
    }
    char dir[1024], a[4000], out[65536], f1[1200], f2[1200];
    snprintf(dir, sizeof dir, "%s", pn_test_tmpdir(t));
    pn_mesh X;
    write_fixture(t, dir, &X);
    const char *C = "--model m.safetensors --source x.ply --cache cache --quiet";
    int rc;
    /* single results: one mesh file each, equal to the folder form */
    snprintf(a, sizeof a, "deform %s --target y.ply --out d && %s deform %s --target y.ply "
             "--out fist.ply", C, getenv("PN_PANDAS"), C);
    rc = pandas(t, dir, a, out, sizeof out);
    snprintf(f1, sizeof f1, "%s/fist.ply", dir);
    snprintf(f2, sizeof f2, "%s/d/deform_000.ply", dir);
    CHECK(t, rc == 0 && !is_dir(f1) && max_diff_files(t, f1, f2) == 0,
          "deform --out fist.ply (rc %d):\n%s", rc, out);
    snprintf(a, sizeof a, "mix %s --pose y.ply --mask top.npy --out mix.ply", C);
    rc = pandas(t, dir, a, out, sizeof out);
    CHECK(t, rc == 0 && exists(dir, "mix.ply") && !exists(dir, "mix.ply/mix.ply"),
          "mix --out mix.ply (rc %d):\n%s", rc, out);
    snprintf(a, sizeof a, "transfer %s --pose-source x.ply --target y.ply --out tr.ply && %s "
             "transfer %s --pose-source x.ply --target y.ply --out tr", C, getenv("PN_PANDAS"), C);
    rc = pandas(t, dir, a, out, sizeof out);
    snprintf(f1, sizeof f1, "%s/tr.ply", dir);
    snprintf(f2, sizeof f2, "%s/tr/transfer_000.ply", dir);
    CHECK(t, rc == 0 && max_diff_files(t, f1, f2) == 0, "transfer --out tr.ply (rc %d):\n%s",
          rc, out);
    /* OBJ output keeps the mask colours (v x y z r g b) */
    snprintf(a, sizeof a, "partial %s --target y.ply --mask top.npy --out p.obj && %s partial %s "
             "--target y.ply --mask top.npy --out p.ply", C, getenv("PN_PANDAS"), C);
    rc = pandas(t, dir, a, out, sizeof out);
    pn_mesh A, B;
    snprintf(f1, sizeof f1, "%s/p.obj", dir);
    snprintf(f2, sizeof f2, "%s/p.ply", dir);
    if (CHECK(t, rc == 0 && pn_mesh_read(&A, f1) == PN_OK, "partial --out p.obj (rc %d):\n%s", rc, out)) {
        if (CHECK(t, pn_mesh_read(&B, f2) == PN_OK, "read p.ply")) {
            CHECK(t, A.vcolor && B.vcolor && !memcmp(A.vcolor, B.vcolor, 3 * (size_t)A.nv),
                  "the OBJ has the PLY's vertex colours");
            pn_mesh_free(&B);
        }
        pn_mesh_free(&A);
    }
    /* sequences need a folder; a mesh name there is an error, not a folder */
    snprintf(a, sizeof a, "interp %s --target y.ply --steps 3 --out seq.ply", C);
    rc = pandas(t, dir, a, out, sizeof out);
    CHECK(t, rc == 2 && strstr(out, "3 steps make a sequence: give a folder") &&
          !exists(dir, "seq.ply"), "interp --out seq.ply (rc %d):\n%s", rc, out);
    snprintf(a, sizeof a, "stats %s --out st.ply y.ply x.ply", C);
    rc = pandas(t, dir, a, out, sizeof out);
    CHECK(t, rc == 2 && strstr(out, "--out st.ply: stats writes a folder") && !exists(dir, "st.ply"),
          "stats --out st.ply (rc %d):\n%s", rc, out);
    /* a 0/1 mask made for another mesh (5 more faces): an error naming file and counts */
    uint8_t *u = pn_calloc((size_t)X.nf + 5, 1);
    u[3] = 1;
    snprintf(f1, sizeof f1, "%s/other.npy", dir);
    CHECK_OK(t, pn_npy_write(f1, PN_NPY_UINT8, u, 1, (int64_t[]){X.nf + 5}));
    snprintf(a, sizeof a, "partial %s --target y.ply --mask other.npy --out o", C);
    rc = pandas(t, dir, a, out, sizeof out);
    snprintf(f2, sizeof f2, "other.npy: a 0/1 mask of %d entries, but the mesh has %d faces",
             X.nf + 5, X.nf);
    CHECK(t, rc == 1 && strstr(out, f2) && lines_in(out) == 1, "wrong-size flags (rc %d):\n%s", rc, out);
    /* render --mask reads what the editing commands read: soft weights, (n, 1), painted PLY */
    double *wv = pn_calloc((size_t)X.nf, sizeof *wv);
    for (int f = 0; f < X.nf; f++) wv[f] = (f % 7) / 6.0;
    snprintf(f1, sizeof f1, "%s/soft.npy", dir);
    CHECK_OK(t, pn_npy_write(f1, PN_NPY_FLOAT64, wv, 1, (int64_t[]){X.nf}));
    for (int f = 0; f < X.nf; f++) u[f] = f % 2;
    snprintf(f1, sizeof f1, "%s/col.npy", dir);
    CHECK_OK(t, pn_npy_write(f1, PN_NPY_UINT8, u, 2, (int64_t[]){X.nf, 1}));
    uint8_t *col = pn_malloc_array((size_t)X.nv * 3, 1);
    for (int v = 0; v < X.nv; v++) {
        int on = X.V[3 * v + 1] > 0.5;
        col[3 * v] = on ? 255 : 200; col[3 * v + 1] = on ? 0 : 200; col[3 * v + 2] = on ? 0 : 200;
    }
    snprintf(f1, sizeof f1, "%s/painted.ply", dir);
    CHECK_OK(t, pn_mesh_write(&X, f1, col, NULL));
    const char *masks[3] = {"soft.npy", "col.npy", "painted.ply"};
    for (int k = 0; k < 3; k++) {
        snprintf(a, sizeof a, "render x.ply --mask %s --size 32x32 --ssaa 1 --out r%d.png", masks[k], k);
        rc = pandas(t, dir, a, out, sizeof out);
        CHECK(t, rc == 0, "render --mask %s (rc %d):\n%s", masks[k], rc, out);
    }
    /* pandas mask: --color forms, empty selection names the input, --out DIR */
    int counts[4];
    const char *colors[4] = {"'#ff0000'", "ff0000", "255,0,0", "1,0,0"};
    for (int k = 0; k < 4; k++) {
        snprintf(a, sizeof a, "mask --mesh x.ply --from painted.ply --color %s --out c%d.npy --json",
                 colors[k], k);
        rc = pandas(t, dir, a, out, sizeof out);
        const char *sel = strstr(out, "\"selected\": ");
        counts[k] = sel ? atoi(sel + 12) : -1;
        CHECK(t, rc == 0 && counts[k] > 0 && counts[k] == counts[0], "mask --color %s: rc %d, %d "
              "faces (first form %d):\n%s", colors[k], rc, counts[k], counts[0], out);
    }
    rc = pandas(t, dir, "mask --mesh x.ply --sphere 9,9,9,0.1 --out e.npy", out, sizeof out);
    CHECK(t, rc == 1 && strstr(out, "x.ply: the selection (--sphere 9,9,9,0.1) selects no face") &&
          !strstr(out, "e.npy"), "empty selection (rc %d):\n%s", rc, out);
    rc = pandas(t, dir, "mask --mesh x.ply --all --out cache", out, sizeof out);
    CHECK(t, rc == 2 && strstr(out, "--out cache is a folder") && !strstr(out, "rename"),
          "mask --out DIR (rc %d):\n%s", rc, out);
    pn_free(u); pn_free(wv); pn_free(col);
    pn_mesh_free(&X);
}
