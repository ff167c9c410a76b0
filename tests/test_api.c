/* tests/test_api.c — the public API (include/pandas.h, src/api) and what is built on it:
 *   api/handles       in process: every field builder decodes to the same bytes as the edit layer
 *                     it wraps (pn_edit_*), a zero field gives X exactly, masks, stats, figures,
 *                     and the failures (NULL handles, bad indices, a field of another source);
 *   api/examples      `make install` into a temporary prefix, the examples/ programs compiled with
 *                     `pkg-config --cflags --libs pandas` only, run, and compared with the CLI;
 *   api/python        python/pandasmesh (ctypes over libpandas.so) runs a partial edit and its
 *                     result is compared with `pandas partial` (skipped without python3/numpy).
 * The model is a small one with a random non-trivial decoder, saved as safetensors (the editing
 * tests' fixture): training is not what is tested here.
 * The API is the float build's (src/api is not in the double library): float runner only. */
#include "test_util.h"

#if !PN_REAL_IS_DOUBLE
#include <pandas.h>

#include "core/npy.h"
#include "edit/session.h"
#include "geom/primitives.h"
#include "model/model_io.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Writes DIR/m.safetensors (random decoder), DIR/x.ply (icosphere), DIR/y.ply (its upper half
 * stretched), DIR/y1.ply (a coarser stretched sphere: another connectivity), DIR/top.npy (the
 * faces above y = 0.3 as uint8 per face).  Returns false when something failed (checked). */
static bool write_fixture(pn_test_ctx *t, const char *dir) {
    char p[1200];
    pn_model_config c = pn_model_config_default();
    c.width = 8; c.n_block = 1; c.k_eig = 10; c.latent = 8; c.dec_width = 16; c.dec_layers = 2;
    c.dropout = 0;
    pn_model M;
    pn_ckpt_meta meta = {0};
    if (!CHECK(t, pn_model_init(&M, &c, 5) == PN_OK, "model init")) return false;
    int last = M.n_lin - 1;
    for (long i = 0; i < 9L * M.dims[last]; i++)
        M.P.data[M.dec_w[last] + i] = (pn_real)(0.03 * sin(1.7 * (double)i));
    snprintf(p, sizeof p, "%s/m.safetensors", dir);
    bool ok = CHECK(t, pn_model_config_to_meta(&c, &meta) == PN_OK && pn_model_save(&M, p, &meta)
                           == PN_OK, "save model: %s", pn_last_error());
    pn_ckpt_meta_free(&meta);
    pn_model_free(&M);
    pn_mesh X, Y, Y1;
    if (!CHECK(t, pn_icosphere(&X, 2, 1.0) == PN_OK && pn_mesh_copy(&Y, &X) == PN_OK &&
                      pn_icosphere(&Y1, 1, 1.0) == PN_OK, "meshes")) return false;
    for (int v = 0; v < Y.nv; v++) if (Y.V[3 * v + 1] > 0) Y.V[3 * v + 1] *= 1.4;
    for (int v = 0; v < Y1.nv; v++) if (Y1.V[3 * v + 1] > 0) Y1.V[3 * v + 1] *= 1.4;
    uint8_t *mk = pn_calloc((size_t)X.nf, 1);
    for (int f = 0; mk && f < X.nf; f++) mk[f] = X.V[3 * X.F[3 * f] + 1] > 0.3;
    int64_t shape[1] = {X.nf};
    ok = ok && mk;
    snprintf(p, sizeof p, "%s/x.ply", dir);
    ok = ok && pn_mesh_write(&X, p, NULL, NULL) == PN_OK;
    snprintf(p, sizeof p, "%s/y.ply", dir);
    ok = ok && pn_mesh_write(&Y, p, NULL, NULL) == PN_OK;
    snprintf(p, sizeof p, "%s/y1.ply", dir);
    ok = ok && pn_mesh_write(&Y1, p, NULL, NULL) == PN_OK;
    snprintf(p, sizeof p, "%s/top.npy", dir);
    ok = ok && pn_npy_write(p, PN_NPY_UINT8, mk, 1, shape) == PN_OK;
    pn_free(mk);
    pn_mesh_free(&X); pn_mesh_free(&Y); pn_mesh_free(&Y1);
    return CHECK(t, ok, "write fixture: %s", pn_last_error());
}

static double max_abs_diff(const double *a, const double *b, long n) {
    double d = 0;
    for (long i = 0; i < n; i++) d = fmax(d, fabs(a[i] - b[i]));
    return d;
}

static double max_diff_files(pn_test_ctx *t, const char *a, const char *b) {
    pn_mesh A, B;
    double d = INFINITY;
    if (!CHECK(t, pn_mesh_read(&A, a) == PN_OK, "read %s: %s", a, pn_last_error())) return d;
    if (CHECK(t, pn_mesh_read(&B, b) == PN_OK, "read %s: %s", b, pn_last_error())) {
        if (A.nv == B.nv) d = max_abs_diff(A.V, B.V, 3L * A.nv);
        pn_mesh_free(&B);
    }
    pn_mesh_free(&A);
    return d;
}

/* ---- in process --------------------------------------------------------------------------- */

typedef struct {
    pandas_model *M;
    pandas_mesh *X, *Y, *Y1;
    pandas_source *S;
    pandas_field *F;
    pn_edit_session E;   /* the same model and source through the edit layer */
    float *z;
    double *V, *W, *m;
    int nv, nf, r;
} api_ctx;

static bool ctx_open(pn_test_ctx *t, api_ctx *c, const char *dir) {
    char p[1200], x[1200], cache[1200];
    memset(c, 0, sizeof *c);
    snprintf(cache, sizeof cache, "%s/cache", dir);
    snprintf(p, sizeof p, "%s/m.safetensors", dir);
    snprintf(x, sizeof x, "%s/x.ply", dir);
    if (!CHECK(t, pandas_model_open(p, &c->M) == PANDAS_OK, "open: %s", pandas_last_error()) ||
        !CHECK(t, pandas_model_set_cache(c->M, cache) == PANDAS_OK, "cache")) return false;
    if (!CHECK(t, pn_edit_session_open(&c->E, p, x, cache) == PN_OK, "session: %s",
               pn_last_error()))
        return false;
    bool ok = pandas_mesh_read(x, &c->X) == PANDAS_OK &&
              pandas_mesh_read((snprintf(p, sizeof p, "%s/y.ply", dir), p), &c->Y) == PANDAS_OK &&
              pandas_mesh_read((snprintf(p, sizeof p, "%s/y1.ply", dir), p), &c->Y1) == PANDAS_OK &&
              pandas_source_new(c->M, c->X, &c->S) == PANDAS_OK &&
              pandas_field_new(c->S, &c->F) == PANDAS_OK;
    if (!CHECK(t, ok, "api open: %s", pandas_last_error())) return false;
    c->nv = pandas_mesh_nv(c->X);
    c->nf = pandas_mesh_nf(c->X);
    c->r = pandas_model_latent(c->M);
    c->z = pn_calloc((size_t)c->r * 4, sizeof *c->z);
    c->V = pn_calloc((size_t)c->nv * 3, sizeof *c->V);
    c->W = pn_calloc((size_t)c->nv * 3, sizeof *c->W);
    c->m = pn_calloc((size_t)c->nf * 2, sizeof *c->m);
    return CHECK(t, c->z && c->V && c->W && c->m, "alloc");
}

static void ctx_close(api_ctx *c) {
    pandas_field_free(c->F);
    pandas_source_free(c->S);
    pandas_mesh_free(c->X); pandas_mesh_free(c->Y); pandas_mesh_free(c->Y1);
    pandas_model_free(c->M);
    pn_edit_session_free(&c->E);
    pn_free(c->z); pn_free(c->V); pn_free(c->W); pn_free(c->m);
}

/* Codes, deform, partial, mix and transfer against the edit layer, bit for bit. */
static void check_fields(pn_test_ctx *t, api_ctx *c, const char *dir) {
    char p[1200];
    float *zy = c->z, *zy1 = c->z + c->r, *zs = c->z + 2 * c->r;
    CHECK(t, pandas_model_k_eig(c->M) == 10 && c->r == 8, "k_eig %d latent %d",
          pandas_model_k_eig(c->M), c->r);
    CHECK(t, pandas_decode(c->S, c->F, PANDAS_RESIDUAL, c->V) == PANDAS_OK &&
             max_abs_diff(c->V, pandas_mesh_vertices(c->X), 3L * c->nv) == 0,
          "a new (zero) field decodes to X exactly");
    CHECK(t, pandas_code(c->S, c->Y, zy) == PANDAS_OK && pandas_code(c->S, c->Y1, zy1) ==
             PANDAS_OK, "codes: %s", pandas_last_error());
    snprintf(p, sizeof p, "%s/y.ply", dir);
    CHECK_OK(t, pn_edit_session_code(&c->E, p, zs));
    CHECK(t, !memcmp(zs, zy, sizeof *zy * (size_t)c->r), "pandas_code differs from the session's");
    pandas_field_deform(c->F, zy);
    CHECK_OK(t, pn_edit_deform(&c->E.e, zy, PN_EDIT_PLAIN, c->W));
    CHECK(t, pandas_decode(c->S, c->F, PANDAS_PLAIN, c->V) == PANDAS_OK &&
             max_abs_diff(c->V, c->W, 3L * c->nv) == 0 &&
             max_abs_diff(c->V, pandas_mesh_vertices(c->X), 3L * c->nv) > 1e-4,
          "deform (plain) differs from pn_edit_deform or moved nothing");
    CHECK(t, pandas_mask_read(c->X, (snprintf(p, sizeof p, "%s/top.npy", dir), p), 0,
                              PANDAS_RULE_MAJORITY, 0.3, c->m) == PANDAS_OK,
          "mask: %s", pandas_last_error());
    pandas_field_partial(c->F, zy1, zy, 0.6, c->m);
    CHECK_OK(t, pn_edit_partial(&c->E.e, zy1, zy, 0.6, c->m, PN_EDIT_RESIDUAL, c->W));
    CHECK(t, pandas_decode(c->S, c->F, PANDAS_RESIDUAL, c->V) == PANDAS_OK &&
             max_abs_diff(c->V, c->W, 3L * c->nv) == 0, "partial differs from pn_edit_partial");
    const float *codes[2] = {zy, zy1};
    const double *masks[2] = {c->m, NULL};
    pandas_mask_sphere(c->X, (double[3]){0, -1, 0}, 0.5, PANDAS_RULE_ANY, c->m + c->nf);
    masks[1] = c->m + c->nf;
    pandas_field_mix(c->F, 2, codes, masks);
    CHECK_OK(t, pn_edit_mix(&c->E.e, 2, (const pn_real *const *)codes, masks, PN_EDIT_RESIDUAL,
                            c->W));
    CHECK(t, pandas_decode(c->S, c->F, PANDAS_RESIDUAL, c->V) == PANDAS_OK &&
             max_abs_diff(c->V, c->W, 3L * c->nv) == 0, "mix differs from pn_edit_mix");
    pandas_source *B = NULL;
    CHECK(t, pandas_source_new(c->M, c->X, &B) == PANDAS_OK &&
             pandas_field_transfer(c->F, B, c->Y, 1.0, NULL) == PANDAS_OK, "transfer: %s",
          pandas_last_error());
    CHECK_OK(t, pn_edit_deform(&c->E.e, zy, PN_EDIT_RESIDUAL, c->W));
    CHECK(t, pandas_decode(c->S, c->F, PANDAS_RESIDUAL, c->V) == PANDAS_OK &&
             max_abs_diff(c->V, c->W, 3L * c->nv) == 0,
          "transfer from the same identity differs from deform (residual)");
    pandas_field *G = NULL;
    CHECK(t, B && pandas_field_new(B, &G) == PANDAS_OK, "field on B");
    CHECK(t, pandas_decode(c->S, G, PANDAS_RESIDUAL, c->V) == PANDAS_ERR_INVALID &&
             strstr(pandas_last_error(), "another source"), "a field of another source: %s",
          pandas_last_error());
    pandas_field_free(G);
    pandas_source_free(B);
}

/* Masks, stats, files and figures. */
static void check_masks_stats(pn_test_ctx *t, api_ctx *c, const char *dir) {
    char p[1200];
    double *sm = c->m + c->nf, *ref = c->W;
    CHECK(t, pandas_mask_sphere(c->X, (double[3]){0, 1, 0}, 0.6, PANDAS_RULE_MAJORITY, sm) ==
             PANDAS_OK && pn_mask_sphere(&c->E.X, (double[3]){0, 1, 0}, 0.6, PN_MASK_MAJORITY,
                                         ref) == PN_OK &&
             max_abs_diff(sm, ref, c->nf) == 0 && pandas_mask_count(c->X, sm) > 0,
          "sphere mask");
    int32_t faces[3] = {0, 5, 7}, verts[3] = {0, 1, 2};
    CHECK(t, pandas_mask_from_faces(c->X, 3, faces, sm) == PANDAS_OK &&
             pandas_mask_count(c->X, sm) == 3 && sm[5] == 1 && sm[1] == 0, "faces mask");
    CHECK(t, pandas_mask_soften(c->X, sm, 0.4, sm) == PANDAS_OK && sm[1] >= 0 && sm[1] <= 1,
          "soften: %s", pandas_last_error());
    faces[1] = c->nf;
    CHECK(t, pandas_mask_from_faces(c->X, 3, faces, sm) == PANDAS_ERR_INVALID &&
             strstr(pandas_last_error(), "entry 1 is face"), "bad face: %s", pandas_last_error());
    verts[2] = -1;
    CHECK(t, pandas_mask_from_vertices(c->X, 3, verts, PANDAS_RULE_ANY, sm) == PANDAS_ERR_INVALID,
          "bad vertex");
    float codes[3 * 8], mean[8], z[8];
    for (int i = 0; i < 3 * 8; i++) codes[i] = (float)sin(0.7 * i);
    pandas_stats *st = NULL;
    CHECK(t, pandas_stats_new(3, 8, codes, &st) == PANDAS_OK && pandas_stats_modes(st) == 2 &&
             pandas_stats_sigma(st, 0) >= pandas_stats_sigma(st, 1) &&
             isnan(pandas_stats_sigma(st, 2)), "stats");
    for (int k = 0; k < 8; k++) mean[k] = (codes[k] + codes[8 + k] + codes[16 + k]) / 3;
    CHECK(t, pandas_stats_sample(st, -1, 0, z) == PANDAS_OK, "sample");
    check_close_f(t, "stats mean", z, mean, 8, 1e-6, 1e-6);
    CHECK(t, pandas_stats_sample(st, 2, 1, z) == PANDAS_ERR_INVALID, "mode 2 of 2 accepted");
    pandas_stats_free(st);
    snprintf(p, sizeof p, "%s/api.png", dir);
    pandas_render_options ro;
    pandas_render_options_default(&ro);
    ro.width = 64; ro.height = 64;
    CHECK(t, pandas_decode(c->S, c->F, PANDAS_RESIDUAL, c->V) == PANDAS_OK &&
             pandas_render_results(p, c->S, 1, c->V, NULL, c->m, &ro) == PANDAS_OK &&
             pandas_source_write(c->S, c->V, c->m, (snprintf(p, sizeof p, "%s/r.ply", dir), p))
                 == PANDAS_OK, "render/write: %s", pandas_last_error());
    pandas_mesh *R = NULL;
    CHECK(t, pandas_mesh_read(p, &R) == PANDAS_OK &&
             max_abs_diff(pandas_mesh_vertices(R), c->V, 3L * c->nv) == 0, "written result");
    CHECK(t, R && pandas_mesh_set_vertices(R, pandas_mesh_vertices(c->X)) == PANDAS_OK &&
             max_abs_diff(pandas_mesh_vertices(R), pandas_mesh_vertices(c->X), 3L * c->nv) == 0,
          "set vertices");
    c->V[4] = NAN;
    CHECK(t, R && pandas_mesh_set_vertices(R, c->V) == PANDAS_ERR_INVALID &&
             strstr(pandas_last_error(), "vertex 1: coordinate y"), "NaN vertex: %s",
          pandas_last_error());
    pandas_mesh_free(R);
    const pandas_mesh *two[2] = {c->X, c->Y1};
    CHECK(t, pandas_render_meshes((snprintf(p, sizeof p, "%s/m.png", dir), p), 2, two, NULL,
                                  &ro) == PANDAS_OK, "render meshes: %s", pandas_last_error());
}

PN_TEST(api, handles) {
    char dir[1024];
    snprintf(dir, sizeof dir, "%s", pn_test_tmpdir(t));
    if (!write_fixture(t, dir)) return;
    api_ctx c;
    if (ctx_open(t, &c, dir)) {
        check_fields(t, &c, dir);
        check_masks_stats(t, &c, dir);
    }
    ctx_close(&c);
    /* failures */
    pandas_mesh *m = (pandas_mesh *)1;
    double V[9] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    int32_t F[3] = {0, 1, 3};
    CHECK(t, pandas_mesh_new(3, 1, V, F, &m) == PANDAS_ERR_INVALID && m == NULL,
          "face index 3 of 3 vertices accepted");
    CHECK(t, pandas_decode(NULL, NULL, PANDAS_PLAIN, V) == PANDAS_ERR_INVALID &&
             strstr(pandas_last_error(), "pandas_decode: S is NULL"), "NULL: %s",
          pandas_last_error());
    pandas_model *M = (pandas_model *)1;
    CHECK(t, pandas_model_open("nope.safetensors", &M) != PANDAS_OK && M == NULL &&
             strstr(pandas_last_error(), "nope.safetensors"), "missing model: %s",
          pandas_last_error());
    CHECK(t, !strcmp(pandas_version(), PANDAS_VERSION_STRING) &&
             !strcmp(pandas_status_string(PANDAS_ERR_FORMAT), "format error"), "version/status");
    char ver[64];   /* the one version: its numbers, its string, the library's name for it */
    snprintf(ver, sizeof ver, "%d.%d.%d", PANDAS_VERSION_MAJOR, PANDAS_VERSION_MINOR,
             PANDAS_VERSION_PATCH);
    CHECK(t, !strcmp(ver, PANDAS_VERSION_STRING) && !strcmp(PN_VERSION_STRING, PANDAS_VERSION_STRING),
          "version %s, string %s, PN_VERSION_STRING %s", ver, PANDAS_VERSION_STRING,
          PN_VERSION_STRING);
}

/* ---- the layout table and the build line ------------------------------------------------- */

/* Each struct's rows: members in increasing offsets, not overlapping, with gaps that padding
 * explains (smaller than the next member's alignment: a member missing from the table leaves a
 * bigger one), then the size row equal to sizeof; the four structs of pandas.h, once each. */
PN_TEST(api, abi_layout) {
    const pandas_abi_row *r = pandas_abi_layout();
    const char *names[] = {"pandas_render_options", "pandas_train_options", "pandas_train_result",
                           "pandas_eval_result"};
    const size_t sizes[] = {sizeof(pandas_render_options), sizeof(pandas_train_options),
                            sizeof(pandas_train_result), sizeof(pandas_eval_result)};
    int seen[4] = {0}, rows = 0;
    while (r->type && rows < 1000) {
        const char *type = r->type;
        size_t end = 0, align_max = 1;
        for (; r->type && !strcmp(r->type, type) && r->member; r++, rows++) {
            size_t align = r->size >= 8 ? 8 : r->size;
            CHECK(t, r->size > 0 && r->offset >= end && r->offset - end < align,
                  "%s.%s at %zu (%zu bytes) after a member ending at %zu", type, r->member,
                  r->offset, r->size, end);
            end = r->offset + r->size;
            if (align > align_max) align_max = align;
        }
        if (!CHECK(t, r->type && !strcmp(r->type, type) && !r->member, "%s has no size row",
                   type)) return;
        int k = -1;
        for (int i = 0; i < 4; i++) if (!strcmp(type, names[i])) k = i;
        if (CHECK(t, k >= 0 && !seen[k], "unknown or repeated struct %s", type)) {
            seen[k] = 1;
            CHECK(t, r->offset == sizes[k] && r->offset >= end && r->offset - end < align_max,
                  "%s: size row %zu, sizeof %zu, members end at %zu", type, r->offset, sizes[k],
                  end);
        }
        r++;
        rows++;
    }
    for (int i = 0; i < 4; i++) CHECK(t, seen[i], "%s is not in the table", names[i]);
    r = pandas_abi_layout();
    while (r->type && !(r->member && !strcmp(r->member, "lr"))) r++;
    CHECK(t, r->type && r->offset == offsetof(pandas_train_options, lr) &&
             r->size == sizeof(double), "pandas_train_options.lr");
    const char *b = pandas_build_info();
    CHECK(t, strstr(b, PANDAS_VERSION_STRING) && strstr(b, "build: ") && strstr(b, "loops: "),
          "pandas_build_info: %s", b);
}

/* ---- installed: examples and Python -------------------------------------------------------- */

/* Builds the shell prefix "cd DIR && " into buf; false (skipped) when the suite's variables are
 * missing. */
static bool suite_env(pn_test_ctx *t) {
    if (!getenv("PN_PANDAS") || !getenv("PN_BUILD")) {
        pn_test_skip(t, "PN_PANDAS/PN_BUILD not set (make test sets them)");
        return false;
    }
    return true;
}

/* Runs `pandas partial` on the fixture: DIR/p/partial_00{0,1,2}.ply (alpha 0, 0.5, 1, soft 0.3). */
static bool cli_partial(pn_test_ctx *t, const char *dir, char *out, size_t n) {
    char a[4000];
    snprintf(a, sizeof a, "cd '%s' && %s partial --model m.safetensors --source x.ply --target "
             "y.ply --mask top.npy --soft 0.3 --steps 3 --cache cache --out p --quiet && %s deform "
             "--model m.safetensors --source x.ply --target y1.ply --cache cache --out d --quiet",
             dir, getenv("PN_PANDAS"), getenv("PN_PANDAS"));
    int rc = pn_test_run(t, a, out, n);
    return CHECK(t, rc == 0, "pandas partial/deform (rc %d):\n%s", rc, out);
}

PN_TEST(api, examples) {
    if (!suite_env(t)) return;
    char dir[1024], a[8000], out[16384], f1[1200], f2[1200];
    snprintf(dir, sizeof dir, "%s", pn_test_tmpdir(t));
    if (!write_fixture(t, dir) || !cli_partial(t, dir, out, sizeof out)) return;
    const char *san = getenv("PN_SAN") ? getenv("PN_SAN") : "";
    snprintf(a, sizeof a, "env -u MAKEFLAGS -u MFLAGS -u MAKELEVEL make -s --no-print-directory "
             "install BUILD='%s' PREFIX='%s/prefix' %s >/dev/null && sh examples/build.sh "
             "'%s/prefix' '%s/bin' -Werror %s", getenv("PN_BUILD"), dir,
             getenv("PN_MAKEVARS") ? getenv("PN_MAKEVARS") : "", dir, dir, san);
    int rc = pn_test_run(t, a, out, sizeof out);
    if (!CHECK(t, rc == 0 && strstr(out, "built"), "install + build examples (rc %d):\n%s", rc,
               out)) return;
    snprintf(a, sizeof a, "cd '%s' && PANDAS_CACHE=cache bin/reconstruct m.safetensors x.ply "
             "y1.ply rec.ply && PANDAS_CACHE=cache bin/partial_loop m.safetensors x.ply y.ply "
             "top.npy 3 loop.ply", dir);
    rc = pn_test_run(t, a, out, sizeof out);
    CHECK(t, rc == 0 && strstr(out, "alpha 0.000 inside 0 outside 0 ") &&
             strstr(out, "alpha 1.000 inside") && strstr(out, "wrote loop.ply"),
          "examples (rc %d):\n%s", rc, out);
    snprintf(f1, sizeof f1, "%s/rec.ply", dir);
    snprintf(f2, sizeof f2, "%s/d/deform_000.ply", dir);
    CHECK(t, max_diff_files(t, f1, f2) == 0, "reconstruct differs from pandas deform");
    /* partial_loop reads the mask without --soft: compare with an unsoftened CLI run */
    snprintf(a, sizeof a, "cd '%s' && %s partial --model m.safetensors --source x.ply --target "
             "y.ply --mask top.npy --cache cache --out q --quiet", dir, getenv("PN_PANDAS"));
    rc = pn_test_run(t, a, out, sizeof out);
    snprintf(f1, sizeof f1, "%s/loop.ply", dir);
    snprintf(f2, sizeof f2, "%s/q/partial_000.ply", dir);
    CHECK(t, rc == 0 && max_diff_files(t, f1, f2) == 0, "partial_loop's last step differs from "
          "pandas partial (rc %d):\n%s", rc, out);
    snprintf(a, sizeof a, "env -u MAKEFLAGS -u MFLAGS -u MAKELEVEL make -s --no-print-directory "
             "uninstall BUILD='%s' PREFIX='%s/prefix' && ls '%s/prefix/lib' '%s/prefix/include'",
             getenv("PN_BUILD"), dir, dir, dir);
    rc = pn_test_run(t, a, out, sizeof out);
    CHECK(t, rc == 0 && !strstr(out, "libpandas") && !strstr(out, "pandas.h"),
          "uninstall left (rc %d):\n%s", rc, out);
}

PN_TEST(api, python) {
    if (!suite_env(t)) return;
    char dir[1024], a[8000], out[16384], f1[1200], f2[1200];
    if (getenv("PN_SAN") && getenv("PN_SAN")[0]) {
        pn_test_skip(t, "sanitizer build: python3 cannot load an ASan-instrumented libpandas.so");
        return;
    }
    const char *py = getenv("PN_PYTHON") ? getenv("PN_PYTHON") : "/usr/bin/python3";
    snprintf(a, sizeof a, "'%s' -c 'import numpy'", py);
    if (pn_test_run(t, a, out, sizeof out) != 0) {
        pn_test_skip(t, "%s with numpy not available (PN_PYTHON overrides)", py);
        return;
    }
    snprintf(dir, sizeof dir, "%s", pn_test_tmpdir(t));
    if (!write_fixture(t, dir) || !cli_partial(t, dir, out, sizeof out)) return;
    snprintf(a, sizeof a, "PYTHONPATH=python PANDASMESH_LIBRARY='%s/libpandas.so' '%s' "
             "tests/api_partial.py '%s'", getenv("PN_BUILD"), py, dir);
    int rc = pn_test_run(t, a, out, sizeof out);
    CHECK(t, rc == 0 && strstr(out, "python: ok"), "python (rc %d):\n%s", rc, out);
    for (int k = 1; k <= 2; k++) {
        snprintf(f1, sizeof f1, "%s/py_%d.ply", dir, k);
        snprintf(f2, sizeof f2, "%s/p/partial_00%d.ply", dir, k);
        double d = max_diff_files(t, f1, f2);
        pn_test_note_error(t, "python vs CLI", d);
        CHECK(t, d <= 1e-12, "python step %d differs from pandas partial by %g", k, d);
    }
    snprintf(f1, sizeof f1, "%s/py_rec.ply", dir);
    snprintf(f2, sizeof f2, "%s/d/deform_000.ply", dir);
    CHECK(t, max_diff_files(t, f1, f2) <= 1e-12, "python deform differs from pandas deform");
}

#endif /* !PN_REAL_IS_DOUBLE */
