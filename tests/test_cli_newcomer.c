/* tests/test_cli_newcomer.c — issue 27, a newcomer's first day, end to end through the binary
 * (PN_PANDAS, which `make test` sets): nothing is overwritten by surprise (--out equal to an
 * input, an earlier run in the output folder, train onto an existing model, --out a.stl, a
 * repeated option), the commands say what they are for (deform of another person points to
 * transfer; partial --report without --reference reports locality only), and a model that
 * records its frame refuses inputs in other units, another up axis or of another kind. */
#include "test_util.h"

#include "core/fileio.h"
#include "core/npy.h"
#include "geom/primitives.h"
#include "model/frame.h"
#include "model/model_io.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

/* dir/m.safetensors (a small random model; with its frame when frame_of is not NULL: the
 * frame of that mesh), dir/x.ply (an icosphere of radius 1, *X), dir/y.ply (X stretched on
 * top), dir/top.npy (flags of the upper faces). */
static void fixture(pn_test_ctx *t, const char *dir, pn_mesh *X, int with_frame) {
    char p[1200];
    pn_model_config c = pn_model_config_default();
    c.width = 8; c.n_block = 1; c.k_eig = 10; c.latent = 8; c.dec_width = 16; c.dec_layers = 2;
    c.dropout = 0;
    pn_model M;
    CHECK_OK(t, pn_model_init(&M, &c, 5));
    int last = M.n_lin - 1;
    for (long i = 0; i < 9L * M.dims[last]; i++)
        M.P.data[M.dec_w[last] + i] = (pn_real)(0.03 * sin(1.7 * (double)i));
    CHECK_OK(t, pn_icosphere(X, 2, 1.0));
    for (int v = 0; v < X->nv; v++) X->V[3 * v + 1] *= 0.6;   /* an ellipsoid: Y is short */
    for (int v = 0; v < X->nv; v++) X->V[3 * v + 2] *= 0.3;   /* and Z shorter */
    for (int v = 0; v < X->nv; v++) {   /* no symmetry: no repeated eigenvalue to rotate in */
        double *q = X->V + 3 * v, b = 1 + 0.1 * sin(2.1 * q[0] + 3.7 * q[1] + 1.3 * q[2] + 0.4);
        for (int k = 0; k < 3; k++) q[k] *= b;
    }
    pn_ckpt_meta meta = {0};
    CHECK_OK(t, pn_model_config_to_meta(&c, &meta));
    if (with_frame) {
        pn_model_frame f;
        const pn_mesh *T[1] = {X};
        CHECK_OK(t, pn_model_frame_of_meshes(T, 1, "fixture", &f));
        CHECK_OK(t, pn_model_frame_to_meta(&f, &meta));
    }
    snprintf(p, sizeof p, "%s/m.safetensors", dir);
    CHECK_OK(t, pn_model_save(&M, p, &meta));
    pn_ckpt_meta_free(&meta);
    pn_model_free(&M);
    pn_mesh Y;
    CHECK_OK(t, pn_mesh_copy(&Y, X));
    for (int v = 0; v < Y.nv; v++)
        if (Y.V[3 * v + 1] > 0) Y.V[3 * v + 1] *= 1.4;
    snprintf(p, sizeof p, "%s/x.ply", dir);
    CHECK_OK(t, pn_mesh_write(X, p, NULL, NULL));
    snprintf(p, sizeof p, "%s/y.ply", dir);
    CHECK_OK(t, pn_mesh_write(&Y, p, NULL, NULL));
    pn_mesh_free(&Y);
    uint8_t *mk = pn_calloc((size_t)X->nf, 1);
    for (int f = 0; f < X->nf; f++) mk[f] = X->V[3 * X->F[3 * f] + 1] > 0.2;
    snprintf(p, sizeof p, "%s/top.npy", dir);
    CHECK_OK(t, pn_npy_write(p, PN_NPY_UINT8, mk, 1, (int64_t[]){X->nf}));
    pn_free(mk);
}

/* Runs "cd dir && pandas ARGS"; returns the exit status, output in out. */
static int pandas_in(pn_test_ctx *t, const char *dir, const char *args, char *out, size_t n) {
    char line[6000];
    snprintf(line, sizeof line, "cd '%s' && %s %s", dir, getenv("PN_PANDAS"), args);
    return pn_test_run(t, line, out, n);
}

static int exists(const char *dir, const char *name) {
    char p[1400];
    struct stat st;
    snprintf(p, sizeof p, "%s/%s", dir, name);
    return stat(p, &st) == 0;
}

static int one_line(const char *s) {
    int n = 0;
    for (; *s; s++) n += *s == '\n';
    return n == 1;
}

#define SKIP_WITHOUT_PANDAS()                                                                  \
    do {                                                                                       \
        if (!getenv("PN_PANDAS")) {                                                            \
            pn_test_skip(t, "PN_PANDAS not set (make test sets it)");                          \
            return;                                                                            \
        }                                                                                      \
    } while (0)

static const char C[] = "--model m.safetensors --source x.ply --cache cache";

PN_TEST(cli_newcomer, out_equal_to_an_input_is_refused) {
    SKIP_WITHOUT_PANDAS();
    char dir[1024], a[2000], out[65536];
    snprintf(dir, sizeof dir, "%s", pn_test_tmpdir(t));
    pn_mesh X;
    fixture(t, dir, &X, 0);
    pn_mesh_free(&X);
    unsigned char *before = NULL, *after = NULL;
    size_t nb = 0, na = 0;
    char xp[1200];
    snprintf(xp, sizeof xp, "%s/x.ply", dir);
    CHECK_OK(t, pn_read_file(xp, 1 << 24, &before, &nb));
    const char *cases[][2] = {
        {"deform %s --target y.ply --out x.ply", "--out x.ply is the --source file"},
        {"deform %s --target y.ply --out ./y.ply", "is the --target file"},
        {"partial %s --target y.ply --mask top.npy --out top.npy", "not a mesh format"},
        {"mix %s --pose y.ply --mask top.npy --out y.ply", "is the --pose file"},
    };
    for (size_t k = 0; k < sizeof cases / sizeof *cases; k++) {
        snprintf(a, sizeof a, cases[k][0], C);
        int rc = pandas_in(t, dir, a, out, sizeof out);
        CHECK(t, rc == 2 && one_line(out) && strstr(out, cases[k][1]),
              "'%s': rc %d, want 2 and \"%s\":\n%s", a, rc, cases[k][1], out);
    }
    CHECK_OK(t, pn_read_file(xp, 1 << 24, &after, &na));
    CHECK(t, na == nb && before && after && !memcmp(before, after, nb), "x.ply was changed");
    pn_free(before);
    pn_free(after);
    snprintf(a, sizeof a, "mask --mesh x.ply --all --out x.ply");
    int rc = pandas_in(t, dir, a, out, sizeof out);
    CHECK(t, rc == 2 && strstr(out, "is the --mesh file"), "mask --out = --mesh (rc %d):\n%s", rc, out);
}

PN_TEST(cli_newcomer, earlier_run_in_the_folder_is_replaced_as_a_whole) {
    SKIP_WITHOUT_PANDAS();
    char dir[1024], a[2000], out[65536], p[1400];
    snprintf(dir, sizeof dir, "%s", pn_test_tmpdir(t));
    pn_mesh X;
    fixture(t, dir, &X, 0);
    pn_mesh_free(&X);
    snprintf(a, sizeof a, "interp %s --target y.ply --steps 4 --out o --quiet", C);
    int rc = pandas_in(t, dir, a, out, sizeof out);
    CHECK(t, rc == 0 && exists(dir, "o/interp_003.ply"), "first run (rc %d):\n%s", rc, out);
    snprintf(p, sizeof p, "%s/o/notes.txt", dir);
    CHECK(t, pn_test_write_file(t, p, "mine\n", 5), "notes.txt");
    snprintf(a, sizeof a, "interp %s --target y.ply --steps 2 --out o", C);
    rc = pandas_in(t, dir, a, out, sizeof out);
    CHECK(t, rc == 0 && strstr(out, "o held an earlier run: removed its 4 files and summary.json"),
          "second run lists what it removed (rc %d):\n%s", rc, out);
    CHECK(t, exists(dir, "o/interp_001.ply") && !exists(dir, "o/interp_002.ply") &&
          !exists(dir, "o/interp_003.ply") && exists(dir, "o/notes.txt") &&
          exists(dir, "o/summary.json"), "the folder holds the second run and notes.txt only");
    /* an input that is a file of the earlier run is not removed: refused */
    snprintf(a, sizeof a, "deform %s --target o/interp_001.ply --out o", C);
    rc = pandas_in(t, dir, a, out, sizeof out);
    CHECK(t, rc == 2 && strstr(out, "it would be removed") && exists(dir, "o/interp_001.ply"),
          "target inside the earlier run (rc %d):\n%s", rc, out);
}

PN_TEST(cli_newcomer, train_refuses_an_existing_model) {
    SKIP_WITHOUT_PANDAS();
    char dir[1024], out[65536], p[1400];
    snprintf(dir, sizeof dir, "%s", pn_test_tmpdir(t));
    snprintf(p, sizeof p, "%s/m.safetensors", dir);
    CHECK(t, pn_test_write_file(t, p, "x", 1), "m.safetensors");
    int rc = pandas_in(t, dir, "train --data nowhere --out m.safetensors --steps 1", out, sizeof out);
    CHECK(t, rc == 2 && one_line(out) && strstr(out, "--out m.safetensors exists: give --resume") &&
          strstr(out, "--force"), "train onto an existing model (rc %d):\n%s", rc, out);
    rc = pandas_in(t, dir, "train --data nowhere --out m.safetensors --steps 1 --force", out, sizeof out);
    CHECK(t, rc == 1 && strstr(out, "nowhere"), "--force goes on to read the data (rc %d):\n%s", rc, out);
    rc = pandas_in(t, dir, "train --data nowhere --out m.safetensors --resume --force", out, sizeof out);
    CHECK(t, rc == 2 && strstr(out, "exclude each other"), "--resume --force (rc %d):\n%s", rc, out);
}

PN_TEST(cli_newcomer, out_with_another_extension_is_an_error) {
    SKIP_WITHOUT_PANDAS();
    char dir[1024], a[2000], out[65536];
    snprintf(dir, sizeof dir, "%s", pn_test_tmpdir(t));
    pn_mesh X;
    fixture(t, dir, &X, 0);
    pn_mesh_free(&X);
    const char *cmds[] = {"deform %s --target y.ply --out a.stl",
                          "mix %s --pose y.ply --out a.stl", "stats %s --out a.stl y.ply y.ply"};
    for (int k = 0; k < 3; k++) {
        snprintf(a, sizeof a, cmds[k], C);
        int rc = pandas_in(t, dir, a, out, sizeof out);
        CHECK(t, rc == 2 && one_line(out) && strstr(out, "--out a.stl: .stl is not a mesh format") &&
              !exists(dir, "a.stl"), "'%s' (rc %d):\n%s", a, rc, out);
    }
    /* a folder name with a dot and digits is still a folder */
    snprintf(a, sizeof a, "deform %s --target y.ply --out run.2024 --quiet", C);
    int rc = pandas_in(t, dir, a, out, sizeof out);
    CHECK(t, rc == 0 && exists(dir, "run.2024/deform_000.ply"), "--out run.2024 (rc %d):\n%s", rc, out);
}

PN_TEST(cli_newcomer, repeated_option_is_a_usage_error) {
    SKIP_WITHOUT_PANDAS();
    char dir[1024], a[2000], out[65536];
    snprintf(dir, sizeof dir, "%s", pn_test_tmpdir(t));
    pn_mesh X;
    fixture(t, dir, &X, 0);
    pn_mesh_free(&X);
    struct { const char *args, *msg; } bad[] = {
        {"deform --model m.safetensors --model n.safetensors --source x.ply --target y.ply --out o",
         "--model given twice"},
        {"interp --model m --source x.ply --target y.ply --out o --steps 3 --steps=4", "--steps given twice"},
        {"interp --model m --source x.ply --target y.ply --out o --plain --residual",
         "--plain and --residual set the same thing"},
        {"info ops x.ply -k 4 --k-eig 5", "-k and --k-eig set the same thing"},
    };
    for (size_t k = 0; k < sizeof bad / sizeof *bad; k++) {
        int rc = pandas_in(t, dir, bad[k].args, out, sizeof out);
        CHECK(t, rc == 2 && one_line(out) && strstr(out, bad[k].msg),
              "'%s': rc %d, want 2 and \"%s\":\n%s", bad[k].args, rc, bad[k].msg, out);
    }
    /* options meant to repeat keep working: mix --pose/--mask pairs, a flag given twice */
    snprintf(a, sizeof a, "mix %s --pose y.ply --mask top.npy --pose x.ply --mask top.npy "
             "--vertex-mask --vertex-mask --rule any --out mx --quiet", C);
    int rc = pandas_in(t, dir, a, out, sizeof out);
    CHECK(t, rc == 1 && strstr(out, "top.npy"), "mix with repeated --pose/--mask reaches the "
          "masks (a face mask read as a vertex mask fails on its size) (rc %d):\n%s", rc, out);
    snprintf(a, sizeof a, "mix %s --pose y.ply --mask top.npy --pose x.ply --mask top.npy --out mx "
             "--quiet", C);
    rc = pandas_in(t, dir, a, out, sizeof out);
    CHECK(t, rc == 0 && exists(dir, "mx/mix.ply"), "mix with two poses (rc %d):\n%s", rc, out);
}

/* Writes X transformed (scale s, then Z up when zup: (x, y, z) -> (x, -z, y)) to dir/name. */
static void write_transformed(pn_test_ctx *t, const char *dir, const char *name, const char *from,
                              double s, int zup) {
    char p[1400];
    pn_mesh M;
    snprintf(p, sizeof p, "%s/%s", dir, from);
    CHECK_OK(t, pn_mesh_read(&M, p));
    for (int v = 0; v < M.nv; v++) {
        double *q = M.V + 3 * v, y = q[1], z = q[2];
        if (zup) { q[1] = -z; q[2] = y; }
        for (int c = 0; c < 3; c++) q[c] *= s;
    }
    snprintf(p, sizeof p, "%s/%s", dir, name);
    CHECK_OK(t, pn_mesh_write(&M, p, NULL, NULL));
    pn_mesh_free(&M);
}

/* max |A - T(B)| with T as write_transformed. */
static double max_diff_transformed(pn_test_ctx *t, const char *dir, const char *a, const char *b,
                                   double s, int zup) {
    char p[1400];
    pn_mesh A, B;
    snprintf(p, sizeof p, "%s/%s", dir, a);
    if (pn_mesh_read(&A, p) != PN_OK) return CHECK(t, 0, "read %s", p), INFINITY;
    snprintf(p, sizeof p, "%s/%s", dir, b);
    if (pn_mesh_read(&B, p) != PN_OK) { pn_mesh_free(&A); return CHECK(t, 0, "read %s", p), INFINITY; }
    double d = A.nv == B.nv ? 0 : INFINITY;
    for (int v = 0; v < A.nv && A.nv == B.nv; v++) {
        double q[3] = {B.V[3 * v], B.V[3 * v + 1], B.V[3 * v + 2]};
        if (zup) { double y = q[1]; q[1] = -q[2]; q[2] = y; }
        for (int c = 0; c < 3; c++) d = fmax(d, fabs(A.V[3 * v + c] - s * q[c]) / fmax(1, s));
    }
    pn_mesh_free(&A);
    pn_mesh_free(&B);
    return d;
}

PN_TEST(cli_newcomer, model_frame_refuses_other_units_axes_and_kinds) {
    SKIP_WITHOUT_PANDAS();
    char dir[1024], a[2000], out[65536];
    snprintf(dir, sizeof dir, "%s", pn_test_tmpdir(t));
    pn_mesh X;
    fixture(t, dir, &X, 1);
    pn_mesh_free(&X);
    /* OBJ keeps the doubles exactly (a float32 PLY would round x 1000) */
    write_transformed(t, dir, "x_mm.obj", "x.ply", 1000, 0);
    write_transformed(t, dir, "y_mm.obj", "y.ply", 1000, 0);
    write_transformed(t, dir, "x_z.ply", "x.ply", 1, 1);
    write_transformed(t, dir, "y_z.ply", "y.ply", 1, 1);
    write_transformed(t, dir, "x9.ply", "x.ply", 9, 0);
    pn_mesh S;   /* another kind: another mesh, 9x the size */
    CHECK_OK(t, pn_icosphere(&S, 1, 9.0));
    CHECK_OK(t, pn_mesh_write(&S, pn_test_tmp_path(t, "big.ply"), NULL, NULL));
    pn_mesh_free(&S);
    const char *M = "--model m.safetensors --cache cache";
    snprintf(a, sizeof a, "deform %s --source x.ply --target y.ply --out ref.obj --quiet", M);
    int rc = pandas_in(t, dir, a, out, sizeof out);
    CHECK(t, rc == 0, "deform in the model's frame (rc %d):\n%s", rc, out);
    struct { const char *src, *tgt, *extra, *msg; } bad[] = {
        {"x_mm.obj", "y_mm.obj", "", "x_mm.obj: bounding-box diagonal"},
        {"x.ply", "y_mm.obj", "", "y_mm.obj: bounding-box diagonal"},
        {"x_z.ply", "y_z.ply", "", "it looks Z up; give --up z"},
        {"x.ply", "big.ply", "", "another kind of shape than the model was trained on"},
        {"x.ply", "x9.ply", "", "x9.ply: bounding-box diagonal 21.33, 9x that of the model's "
         "training templates (fixture: 2.37 m, 162 vertices): another scale"},
    };
    for (size_t k = 0; k < sizeof bad / sizeof *bad; k++) {
        snprintf(a, sizeof a, "deform %s --source %s --target %s --out o.ply %s", M, bad[k].src,
                 bad[k].tgt, bad[k].extra);
        rc = pandas_in(t, dir, a, out, sizeof out);
        CHECK(t, rc == 1 && one_line(out) && strstr(out, bad[k].msg) && !exists(dir, "o.ply"),
              "'%s': rc %d, want 1 and \"%s\":\n%s", a, rc, bad[k].msg, out);
    }
    CHECK(t, strstr(out, "fixture") != NULL, "the message names the data set:\n%s", out);
    /* converted on the fly and back on output: the same result in the input's frame */
    snprintf(a, sizeof a, "deform %s --source x_mm.obj --target y_mm.obj --units mm --out mm.obj "
             "--quiet && %s deform %s --source x_z.ply --target y_z.ply --up z --out z.obj --quiet",
             M, getenv("PN_PANDAS"), M);
    rc = pandas_in(t, dir, a, out, sizeof out);
    if (CHECK(t, rc == 0, "--units mm / --up z (rc %d):\n%s", rc, out)) {
        double dm = max_diff_transformed(t, dir, "mm.obj", "ref.obj", 1000, 0);
        double dz = max_diff_transformed(t, dir, "z.obj", "ref.obj", 1, 1);
        CHECK(t, dm < 1e-9 && dz < 1e-12, "converted results differ: mm %g, z-up %g", dm, dz);
    }
    snprintf(a, sizeof a, "deform %s --source x.ply --target big.ply --force --out f.ply --quiet", M);
    rc = pandas_in(t, dir, a, out, sizeof out);
    CHECK(t, rc == 0 && exists(dir, "f.ply"), "--force (rc %d):\n%s", rc, out);
    /* a checkpoint without the frame (older ones) is not checked */
    char d2[1200];
    snprintf(d2, sizeof d2, "%s/old", dir);
    CHECK_OK(t, pn_mkdir_p(d2));
    fixture(t, d2, &X, 0);
    pn_mesh_free(&X);
    write_transformed(t, d2, "y_mm.ply", "y.ply", 1000, 0);
    snprintf(a, sizeof a, "deform %s --source x.ply --target y_mm.ply --out o.ply --quiet", M);
    rc = pandas_in(t, d2, a, out, sizeof out);
    CHECK(t, rc == 0, "a model without frame metadata checks nothing (rc %d):\n%s", rc, out);
}

PN_TEST(cli_newcomer, deform_of_another_person_points_to_transfer) {
    SKIP_WITHOUT_PANDAS();
    char dir[1024], a[2000], out[65536];
    snprintf(dir, sizeof dir, "%s", pn_test_tmpdir(t));
    pn_mesh X;
    fixture(t, dir, &X, 0);
    pn_mesh_free(&X);
    write_transformed(t, dir, "other.ply", "x.ply", 1.25, 0);   /* every edge 25% longer */
    write_transformed(t, dir, "s01_rest.ply", "x.ply", 1, 0);
    write_transformed(t, dir, "s02_pose.ply", "y.ply", 1, 0);
    write_transformed(t, dir, "s01_pose.ply", "y.ply", 1, 0);
    const char *M = "--model m.safetensors --cache cache";
    struct { const char *src, *tgt; int note; const char *why; } cases[] = {
        {"x.ply", "y.ply", 0, NULL},
        {"x.ply", "other.ply", 1, "its edges differ from the source's by 25%"},
        {"s01_rest.ply", "s02_pose.ply", 1, "subject s02, the source is s01"},
        {"s01_rest.ply", "s01_pose.ply", 0, NULL},
    };
    for (size_t k = 0; k < sizeof cases / sizeof *cases; k++) {
        snprintf(a, sizeof a, "deform %s --source %s --target %s --out o%d.ply --quiet", M,
                 cases[k].src, cases[k].tgt, (int)k);
        int rc = pandas_in(t, dir, a, out, sizeof out);
        int has = strstr(out, "pandas transfer") != NULL;
        CHECK(t, rc == 0 && has == cases[k].note && (!cases[k].why || strstr(out, cases[k].why)),
              "'%s': rc %d, note %d (want %d):\n%s", a, rc, has, cases[k].note, out);
    }
    int rc = pandas_in(t, dir, "deform --help", out, sizeof out);
    CHECK(t, rc == 0 && strstr(out, "use `pandas transfer`"), "deform --help names transfer:\n%s", out);
}

PN_TEST(cli_newcomer, partial_report_without_reference_is_locality_only) {
    SKIP_WITHOUT_PANDAS();
    char dir[1024], a[2000], out[65536];
    snprintf(dir, sizeof dir, "%s", pn_test_tmpdir(t));
    pn_mesh X;
    fixture(t, dir, &X, 0);
    pn_mesh_free(&X);
    snprintf(a, sizeof a, "partial %s --target y.ply --mask top.npy --report --out p", C);
    int rc = pandas_in(t, dir, a, out, sizeof out);
    CHECK(t, rc == 0 && strstr(out, "locality only: no --reference") &&
          strstr(out, "locality: mean displacement inside") && !strstr(out, "against the reference"),
          "partial --report without --reference (rc %d):\n%s", rc, out);
    unsigned char *js = NULL;
    size_t n = 0;
    char p[1400];
    snprintf(p, sizeof p, "%s/p/summary.json", dir);
    CHECK_OK(t, pn_read_file(p, 1 << 20, &js, &n));
    CHECK(t, js && !strstr((char *)js, "error_outside"), "the summary has no errors:\n%s", js);
    pn_free(js);
    snprintf(a, sizeof a, "partial %s --target y.ply --mask top.npy --report --reference y.ply --out p", C);
    rc = pandas_in(t, dir, a, out, sizeof out);
    CHECK(t, rc == 0 && strstr(out, "against the reference: error inside"),
          "partial --report --reference (rc %d):\n%s", rc, out);
}

/* The shipped models carry their frame (added by tools/model-frame.py, tensors unchanged): the
 * topology is that of their templates, which pass the check; `pandas train` records it. */
PN_TEST(cli_newcomer, shipped_and_trained_models_record_their_frame) {
    const char *names[2][2] = {{"models/hand.safetensors", "models/hand_template.ply"},
                               {"models/body.safetensors", "models/body_template.ply"}};
    for (int k = 0; k < 2; k++) {
        pn_ckpt_meta meta = {0};
        pn_model_frame f;
        pn_mesh X;
        CHECK_OK(t, pn_checkpoint_read_meta(names[k][0], &meta));
        CHECK_OK(t, pn_model_frame_from_meta(&meta, names[k][0], &f));
        pn_ckpt_meta_free(&meta);
        CHECK_OK(t, pn_mesh_read(&X, names[k][1]));
        CHECK(t, f.known && f.nv == X.nv && f.nf == X.nf && f.face_hash == pn_mesh_face_hash(&X) &&
              !strcmp(f.units, "m") && f.up == 'y', "%s: frame %d, %d v / %d f, hash %016llx",
              names[k][0], f.known, f.nv, f.nf, (unsigned long long)f.face_hash);
        CHECK_OK(t, pn_model_frame_check(&f, &X, names[k][1], NULL, 1));
        pn_mesh_free(&X);
    }
    SKIP_WITHOUT_PANDAS();
    char dir[1024], a[3000], out[65536], p[1400];
    snprintf(dir, sizeof dir, "%s", pn_test_tmpdir(t));
    snprintf(a, sizeof a, "synth hand --out h --identities 2 --poses 1 --sequences 0 --vertices 200 "
             "--remeshed 0 --quiet && %s train --data h --out m.safetensors --steps 1 --width 4 "
             "--blocks 1 --k-eig 8 --latent 8 --decoder-width 8 --decoder-layers 1 --decoder-groups 1 "
             "--cache cache --val-every 0", getenv("PN_PANDAS"));
    int rc = pandas_in(t, dir, a, out, sizeof out);
    CHECK(t, rc == 0, "synth + train (rc %d):\n%s", rc, out);
    pn_ckpt_meta meta = {0};
    pn_model_frame f;
    snprintf(p, sizeof p, "%s/m.safetensors", dir);
    if (rc == 0 && pn_checkpoint_read_meta(p, &meta) == PN_OK) {
        CHECK_OK(t, pn_model_frame_from_meta(&meta, p, &f));
        const char *dn = pn_ckpt_meta_get(&meta, "data.name");
        CHECK(t, f.known && f.diagonal > 0 && f.edge > 0 && f.nv > 0 && dn && !strcmp(dn, "h"),
              "trained model's frame: known %d, diagonal %g, edge %g, nv %d, data %s", f.known,
              f.diagonal, f.edge, f.nv, dn ? dn : "(none)");
        pn_ckpt_meta_free(&meta);
    }
}

/* A model file cut in half is reported as cut short (it was "the configuration has N
 * parameters, more than the M allowed"); NaN weights name the tensor (they were blamed on the
 * source mesh: "non-finite source encoding"). */
PN_TEST(cli_newcomer, corrupt_model_messages_name_the_cause) {
    char dir[1024], p[1400], q[1400];
    snprintf(dir, sizeof dir, "%s", pn_test_tmpdir(t));
    pn_mesh X;
    fixture(t, dir, &X, 0);
    pn_mesh_free(&X);
    snprintf(p, sizeof p, "%s/m.safetensors", dir);
    unsigned char *b = NULL;
    size_t n = 0;
    CHECK_OK(t, pn_read_file(p, 1 << 26, &b, &n));
    if (!b) return;
    snprintf(q, sizeof q, "%s/half.safetensors", dir);
    CHECK(t, pn_test_write_file(t, q, b, n / 2), "write half");
    pn_model M;
    CHECK_FAILS(t, pn_model_load(&M, q, NULL), PN_ERR_FORMAT, "the file was cut short (truncated)");
    /* every value of the first tensor NaN (float32 0x7fc00000) */
    size_t hdr = 8 + (size_t)pn_le64(b);
    for (size_t k = hdr; k + 4 <= hdr + 64 && k + 4 <= n; k += 4) {
        b[k] = 0; b[k + 1] = 0; b[k + 2] = 0xc0; b[k + 3] = 0x7f;
    }
    snprintf(q, sizeof q, "%s/nan.safetensors", dir);
    CHECK(t, pn_test_write_file(t, q, b, n), "write nan");
    pn_free(b);
    CHECK_FAILS(t, pn_model_load(&M, q, NULL), PN_ERR_FORMAT, "non-finite values (NaN or Inf)");
    CHECK(t, strstr(pn_last_error(), "nan.safetensors: tensor ") != NULL, "names the tensor: %s",
          pn_last_error());
}

/* A data set without dataset.json (the shipped mh_* sets) has its masks/ folder read as the
 * manifest would list it: masks/<subject>_<name>.npy for one subject, masks/<name>.npy for every
 * subject (`--named index` failed with "no mask 'index'", the editor's fill list was empty). */
PN_TEST(cli_newcomer, masks_folder_without_a_manifest) {
    SKIP_WITHOUT_PANDAS();
    char dir[1024], a[3000], out[65536];
    snprintf(dir, sizeof dir, "%s", pn_test_tmpdir(t));
    snprintf(a, sizeof a, "synth hand --out h --identities 2 --poses 1 --sequences 0 --vertices 200 "
             "--remeshed 0 --quiet && rm h/dataset.json && cp h/masks/s01_thumb.npy h/masks/thumbs.npy");
    int rc = pandas_in(t, dir, a, out, sizeof out);
    CHECK(t, rc == 0, "synth (rc %d):\n%s", rc, out);
    struct { const char *subject, *name; } ok[] = {{"s01", "index"}, {"s02", "index"},
                                                   {"s01", "thumbs"}, {"s02", "thumbs"}};
    for (int k = 0; k < 4; k++) {
        snprintf(a, sizeof a, "mask --mesh h/templates/%s_rest.ply --data h --subject %s --named %s "
                 "--out m%d.npy", ok[k].subject, ok[k].subject, ok[k].name, k);
        rc = pandas_in(t, dir, a, out, sizeof out);
        CHECK(t, rc == 0 && strstr(out, "faces (binary"), "'%s' (rc %d):\n%s", a, rc, out);
    }
    rc = pandas_in(t, dir, "info dataset h", out, sizeof out);
    CHECK(t, strstr(out, "masks/thumbs.npy") && strstr(out, "masks/s02_index.npy"),
          "info dataset lists the scanned masks (rc %d):\n%s", rc, out);
}
