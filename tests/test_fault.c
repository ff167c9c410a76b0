/* tests/test_fault.c — fault injection in the atomic-file layer (src/core/fileio.h).
 *
 * This file sets pn_test_io_fault, the hook of the atomic-file layer that only the test programs'
 * build of the library has (PN_TEST_HOOKS, Makefile HOOK_SRC).  For every kind of file the project writes (PLY, OBJ, safetensors checkpoint, operator
 * cache, .npy mask, PNG, GIF, dataset.json, and the training state through pn_train), each write
 * call of the writer, its fsync and its rename are made to fail in turn (ENOSPC or EIO): the
 * writer must fail with PN_ERR_IO and a message naming the file, the previous file must stay
 * byte-for-byte, and no temporary may be left.  A last run without a fault must then replace
 * the file (so the injected runs did write something new).  Training under an injected failure
 * stops with an error and keeps the last good checkpoint and state.
 */
#include "test_util.h"
#include "core/fileio.h"
#include "data/dataset.h"
#include "core/npy.h"
#include "edit/mask.h"
#include "geom/operators.h"
#include "geom/primitives.h"
#include "mesh/mesh.h"
#include "nn/checkpoint.h"
#include "model/model.h"
#include "model/model_io.h"
#include "train/train.h"
#include "render/render.h"

#include <dirent.h>
#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* ---- the hook ------------------------------------------------------------------------------ */

static struct {
    const char *target; /* count and fail only operations on this final path (NULL: any) */
    long count[3];      /* operations seen, per kind */
    int fail_op;        /* kind to fail, -1 = none */
    long fail_at;       /* 1-based index of the operation of that kind to fail */
    int err;            /* errno to fail with */
} F = {NULL, {0, 0, 0}, -1, 0, 0};

static int io_fault(pn_io_op op, const char *path) {
    if (F.target && strcmp(path, F.target) != 0) return 0;
    long k = __atomic_add_fetch(&F.count[op], 1, __ATOMIC_RELAXED);   /* writers in threads (serve) */
    return (int)op == F.fail_op && k == F.fail_at ? F.err : 0;
}

/* Installed before main, as for the whole test program: it counts every operation (and fails
 * none until armed). */
__attribute__((constructor)) static void install_io_fault(void) { pn_test_io_fault = io_fault; }

static void fault_reset(const char *target) {
    memset(F.count, 0, sizeof F.count);
    F.target = target;
    F.fail_op = -1;
    F.fail_at = 0;
    F.err = 0;
}

static void fault_arm(const char *target, pn_io_op op, long at, int err) {
    fault_reset(target);
    F.fail_op = (int)op;
    F.fail_at = at;
    F.err = err;
}

/* ---- checks -------------------------------------------------------------------------------- */

/* Names of the files in dir containing ".tmp." (a temporary left behind); 0 when none. */
static int temporaries_in(const char *dir, char *first, size_t n) {
    DIR *d = opendir(dir);
    int k = 0;
    if (!d) return 0;
    for (struct dirent *e; (e = readdir(d));)
        if (strstr(e->d_name, ".tmp.")) {
            if (!k) snprintf(first, n, "%s", e->d_name);
            k++;
        }
    closedir(d);
    return k;
}

static bool same_file(const char *path, const unsigned char *want, size_t n) {
    unsigned char *got;
    size_t m;
    if (pn_read_file(path, (size_t)1 << 30, &got, &m) != PN_OK) {
        pn_error_clear();
        return false;
    }
    bool same = m == n && memcmp(got, want, n) == 0;
    pn_free(got);
    return same;
}

/* A writer of one kind of file: writes version `v` (0 = the previous file, 1 = the new one) of
 * its content to path. */
typedef pn_status (*writer_fn)(void *ctx, const char *path, int v);

/* The whole protocol for one writer (see the file comment). */
static void check_writer(pn_test_ctx *t, const char *what, writer_fn w, void *ctx,
                         const char *file) {
    const char *dir = pn_test_tmpdir(t);
    char path[2048], tmpname[256];
    snprintf(path, sizeof path, "%s/%s", dir, file);
    CHECK_OK(t, w(ctx, path, 0));
    unsigned char *before;
    size_t nb;
    if (pn_read_file(path, (size_t)1 << 30, &before, &nb) != PN_OK) {
        CHECK(t, false, "%s: %s", what, pn_last_error());
        return;
    }
    /* count the operations of one write of the new version (into another name) */
    char count_path[2100];
    snprintf(count_path, sizeof count_path, "%s/count_%s", dir, file);
    fault_reset(count_path);
    CHECK_OK(t, w(ctx, count_path, 1));
    remove(count_path);
    const long n_write = F.count[PN_IO_WRITE];
    if (getenv("PN_TEST_VERBOSE")) printf("    %s: %ld write calls\n", what, n_write);
    CHECK(t, n_write >= 1 && F.count[PN_IO_FSYNC] == 1 && F.count[PN_IO_RENAME] == 1,
          "%s: %ld writes, %ld fsyncs, %ld renames seen", what, n_write, F.count[PN_IO_FSYNC],
          F.count[PN_IO_RENAME]);
    int n_bad = 0;
    for (long i = 0; i < n_write + 2; i++) {
        pn_io_op op = i < n_write ? PN_IO_WRITE : i == n_write ? PN_IO_FSYNC : PN_IO_RENAME;
        long at = i < n_write ? i + 1 : 1;
        int err = i % 2 ? EIO : ENOSPC;
        fault_arm(path, op, at, err);
        pn_status s = w(ctx, path, 1);
        const char *msg = pn_last_error();
        bool ok = CHECK(t, s == PN_ERR_IO, "%s: failing %s #%ld: status %s (%s)", what,
                        op == PN_IO_WRITE ? "write" : op == PN_IO_FSYNC ? "fsync" : "rename", at,
                        pn_status_str(s), msg);
        ok &= CHECK(t, strstr(msg, path) != NULL, "%s: the message \"%s\" does not name %s",
                    what, msg, path);
        ok &= CHECK(t, same_file(path, before, nb),
                    "%s: the previous file changed after a failed write #%ld", what, i + 1);
        ok &= CHECK(t, temporaries_in(dir, tmpname, sizeof tmpname) == 0,
                    "%s: temporary %s left after a failed write #%ld", what, tmpname, i + 1);
        n_bad += !ok;
        pn_error_clear();
        if (n_bad > 3) break;
    }
    fault_reset(NULL);
    CHECK_OK(t, w(ctx, path, 1));
    CHECK(t, !same_file(path, before, nb), "%s: versions 0 and 1 are the same bytes", what);
    pn_free(before);
}

/* ---- writers ------------------------------------------------------------------------------- */

static pn_status write_mesh(void *ctx, const char *path, int v) {
    pn_mesh *m = ctx;
    m->V[0] = v ? 0.25 : 0.0;
    return pn_mesh_write(m, path, NULL, NULL);
}

PN_TEST(fault, ply_and_obj) {
    pn_mesh m;
    CHECK_OK(t, pn_icosphere(&m, 3, 1.0));   /* 642 vertices, 1280 faces: several writes */
    check_writer(t, "PLY", write_mesh, &m, "mesh.ply");
    check_writer(t, "OBJ", write_mesh, &m, "mesh.obj");
    pn_mesh_free(&m);
}

static pn_status write_ckpt(void *ctx, const char *path, int v) {
    pn_model *M = ctx;
    M->P.data[0] = (pn_real)(v ? 0.5 : -0.5);
    pn_ckpt_meta meta = {0};
    pn_status s = pn_model_config_to_meta(&M->cfg, &meta);
    if (s == PN_OK) s = pn_model_save(M, path, &meta);
    pn_ckpt_meta_free(&meta);
    return s;
}

PN_TEST(fault, checkpoint) {
    pn_model_config c = pn_model_config_default();
    c.width = 16;
    c.n_block = 1;
    c.k_eig = 8;
    pn_model M;
    CHECK_OK(t, pn_model_init(&M, &c, 1));
    check_writer(t, "checkpoint", write_ckpt, &M, "model.safetensors");
    pn_model_free(&M);
}

typedef struct { pn_operators op; } ops_ctx;
static pn_status write_ops(void *ctx, const char *path, int v) {
    ops_ctx *o = ctx;
    o->op.mass[0] = v ? 2.0 : 1.0;
    return pn_operators_save(&o->op, path);
}

PN_TEST(fault, operator_cache) {
    pn_mesh m;
    CHECK_OK(t, pn_icosphere(&m, 2, 1.0));
    pn_operators_opts oo;
    pn_operators_opts_default(&oo);
    oo.K = 8;
    ops_ctx o;
    CHECK_OK(t, pn_operators_init(&o.op, &m, &oo));
    check_writer(t, "operator cache", write_ops, &o, "x.pnops");
    pn_operators_free(&o.op);
    pn_mesh_free(&m);
}

typedef struct { double *m; int nf; int flags; } mask_ctx;
static pn_status write_mask(void *ctx, const char *path, int v) {
    mask_ctx *c = ctx;
    for (int f = 0; f < c->nf; f++) c->m[f] = c->flags ? (f % 3 == v) : 0.5 * (f % 3 == v) + 0.25;
    return pn_mask_write(path, c->m, c->nf, c->flags);
}

PN_TEST(fault, npy_masks) {
    mask_ctx c = {NULL, 20000, 1};
    c.m = pn_malloc_array((size_t)c.nf, sizeof *c.m);
    if (!CHECK(t, c.m != NULL, "alloc")) return;
    check_writer(t, "flag mask .npy", write_mask, &c, "flags.npy");
    c.flags = 0;
    check_writer(t, "soft mask .npy", write_mask, &c, "soft.npy");
    pn_free(c.m);
}

static void noise(pn_image *im, int v) {   /* incompressible: a PNG of several writes */
    for (size_t p = 0; p < (size_t)im->w * im->h; p++) {
        uint32_t h = (uint32_t)(p * 2654435761u) ^ (uint32_t)v;
        memcpy(im->rgba + 4 * p, &h, 3);
        im->rgba[4 * p + 3] = 255;
    }
}

static pn_status write_png(void *ctx, const char *path, int v) {
    noise(ctx, v);
    return pn_image_write_png(ctx, path);
}

static pn_status write_gif(void *ctx, const char *path, int v) {
    noise(ctx, v);
    return pn_gif_write(path, ctx, 1, 10);
}

PN_TEST(fault, png_and_gif) {
    pn_image im;
    CHECK_OK(t, pn_image_init(&im, 96, 96, NULL));
    check_writer(t, "PNG", write_png, &im, "figure.png");
    pn_image_free(&im);
    CHECK_OK(t, pn_image_init(&im, 64, 64, NULL));
    check_writer(t, "GIF", write_gif, &im, "anim.gif");
    pn_image_free(&im);
}

static pn_status write_manifest(void *ctx, const char *path, int v) {
    pn_dataset *d = ctx;
    d->name[0] = v ? 'B' : 'A';
    return pn_manifest_write(d, path);
}

PN_TEST(fault, dataset_manifest) {
    pn_dataset d;
    char json[40000];
    int n = snprintf(json, sizeof json, "{\"name\": \"A-set\", \"subjects\": [");
    for (int i = 0; i < 200; i++)   /* a manifest of several writes */
        n += snprintf(json + n, sizeof json - (size_t)n,
                      "%s{\"id\": \"s%03d\", \"template\": \"templates/s%03d_rest.ply\", "
                      "\"targets\": [\"poses/s%03d_a.ply\"]}", i ? "," : "", i, i, i);
    snprintf(json + n, sizeof json - (size_t)n, "]}");
    CHECK_OK(t, pn_manifest_parse(&d, "test.json", json));
    check_writer(t, "dataset.json", write_manifest, &d, "dataset.json");
    pn_dataset_free(&d);
}

/* ---- training ------------------------------------------------------------------------------ */

/* DIR/templates/s1_rest.ply and 4 poses under DIR/poses (a bent, scaled ellipsoid). */
static bool tiny_set(pn_test_ctx *t, const char *dir) {
    char path[2048];
    snprintf(path, sizeof path, "%s/templates", dir);
    CHECK_OK(t, pn_mkdir_p(path));
    snprintf(path, sizeof path, "%s/poses", dir);
    CHECK_OK(t, pn_mkdir_p(path));
    pn_mesh X, Y;
    if (pn_uv_ellipsoid(&X, 10, 6, 0.6, 1.0, 0.4, 0.3) != PN_OK) return false;
    snprintf(path, sizeof path, "%s/templates/s1_rest.ply", dir);
    CHECK_OK(t, pn_mesh_write(&X, path, NULL, NULL));
    CHECK_OK(t, pn_mesh_copy(&Y, &X));
    for (int k = 0; k < 4; k++) {
        for (int v = 0; v < X.nv; v++) {
            const double *p = X.V + 3 * v;
            double w = p[1] > 0 ? p[1] : 0;
            Y.V[3 * v] = p[0] + 0.2 * (k - 1.5) * w;
            Y.V[3 * v + 1] = p[1] * (1 + 0.05 * k);
            Y.V[3 * v + 2] = p[2];
        }
        snprintf(path, sizeof path, "%s/poses/s1_p%d.ply", dir, k);
        CHECK_OK(t, pn_mesh_write(&Y, path, NULL, NULL));
    }
    pn_mesh_free(&X);
    pn_mesh_free(&Y);
    return true;
}

static void tiny_train_options(pn_train_options *o, const char *dir, const char *out,
                               const char *cache) {
    pn_train_options_default(o);
    o->data_dir = dir;
    o->out = out;
    o->cache_dir = cache;
    o->model.width = 8;
    o->model.n_block = 1;
    o->model.k_eig = 8;
    o->model.latent = 4;
    o->model.dec_width = 8;
    o->model.dec_layers = 1;
    o->model.dropout = 0;
    o->lr = 1e-3;
    o->train_subjects = "s1";
    o->val_every = 0;
    o->checkpoint_steps = 2;
}

static unsigned char *slurp(pn_test_ctx *t, const char *path, size_t *n) {
    unsigned char *d = NULL;
    pn_status s = pn_read_file(path, (size_t)1 << 30, &d, n);
    CHECK(t, s == PN_OK, "read %s: %s", path, pn_last_error());
    return s == PN_OK ? d : NULL;
}

/* Fails each write / fsync / rename of the state, then the model's rename, during a resumed
 * run: every such run stops with PN_ERR_IO naming the file, keeps the step-4 state and model
 * byte for byte, leaves no temporary; then a run without faults completes. */
PN_TEST(fault, training_keeps_the_last_good_checkpoint) {
    const char *dir = pn_test_tmp_path(t, "set");
    char cache[1700], out[1800], state[1900], outdir[1700], tmpname[256];
    snprintf(cache, sizeof cache, "%s", pn_test_tmp_path(t, "cache"));
    snprintf(outdir, sizeof outdir, "%s", pn_test_tmp_path(t, "run"));
    snprintf(out, sizeof out, "%s/m.safetensors", outdir);
    snprintf(state, sizeof state, "%s.state", out);
    if (!tiny_set(t, dir)) return;
    CHECK_OK(t, pn_mkdir_p(outdir));
    pn_train_options o;
    pn_train_result r;
    tiny_train_options(&o, dir, out, cache);
    o.steps = 4;
    CHECK_OK(t, pn_train(&o, &r));
    size_t n_state, n_model;
    unsigned char *good_state = slurp(t, state, &n_state), *good_model = slurp(t, out, &n_model);
    if (!good_state || !good_model) { pn_free(good_state); pn_free(good_model); return; }
    o.steps = 5;   /* resumed from step 4: one step, one save (state, then model) */
    o.resume = 1;
    int runs = 0, completed = 0;
    for (int phase = 0; phase < 4 && !completed; phase++) {
        pn_io_op op = phase == 0 ? PN_IO_WRITE : phase == 1 ? PN_IO_FSYNC : PN_IO_RENAME;
        const char *target = phase < 3 ? state : out;
        for (long at = 1; at <= (op == PN_IO_WRITE ? 64 : 1); at++) {
            fault_arm(target, op, at, at % 2 ? ENOSPC : EIO);
            pn_status s = pn_train(&o, &r);
            long seen = F.count[op];
            fault_reset(NULL);
            if (s == PN_OK) {   /* past the last write: nothing was injected */
                CHECK(t, op == PN_IO_WRITE && phase == 0 && seen < at && at > 1,
                      "run with a fault at %s #%ld of %s succeeded", op == PN_IO_WRITE ? "write"
                      : op == PN_IO_FSYNC ? "fsync" : "rename", at, target);
                /* restore the step-4 files for the next phases */
                CHECK(t, pn_test_write_file(t, state, good_state, n_state), "restore state");
                CHECK(t, pn_test_write_file(t, out, good_model, n_model), "restore model");
                break;
            }
            runs++;
            CHECK(t, s == PN_ERR_IO && strstr(pn_last_error(), target),
                  "fault at #%ld of %s: %s (%s)", at, target, pn_status_str(s), pn_last_error());
            /* the state is written before the model: a fault in the model keeps the new state
             * (complete: the next --resume reads it); a fault in the state keeps both old */
            if (phase < 3)
                CHECK(t, same_file(state, good_state, n_state), "the state changed (fault #%ld)",
                      at);
            CHECK(t, same_file(out, good_model, n_model), "the model changed (fault #%ld)", at);
            CHECK(t, temporaries_in(outdir, tmpname, sizeof tmpname) == 0,
                  "temporary %s left (fault #%ld of %s)", tmpname, at, target);
            pn_error_clear();
        }
        if (phase == 3) completed = 1;
    }
    /* the state of the model-fault run is complete: resuming from it ends at step 5 at once */
    CHECK_OK(t, pn_train(&o, &r));
    CHECK(t, r.steps == 5, "resumed from the step-5 state, the run ended at step %ld", r.steps);
    CHECK(t, pn_test_write_file(t, state, good_state, n_state), "restore state");
    CHECK(t, pn_test_write_file(t, out, good_model, n_model), "restore model");
    CHECK(t, runs >= 4, "only %d runs failed by injection", runs);
    /* without faults the run resumes from step 4 and completes */
    CHECK_OK(t, pn_train(&o, &r));
    CHECK(t, r.steps == 5, "resumed run ended at step %ld, expected 5", r.steps);
    CHECK(t, !same_file(state, good_state, n_state), "the state was not replaced");
    pn_free(good_state);
    pn_free(good_model);
}

/* ---- concurrency: one cache, one --out ------------------------------------------------------ */

static const char *TINY_TRAIN = "--width 8 --blocks 1 --k-eig 8 --latent 4 --decoder-width 8 "
                                "--decoder-layers 1 --dropout 0 --train s1 --val-every 0 "
                                "--threads 1";

/* Two `pandas prepare` and two `pandas train --cache` on one empty cache at once: all four
 * finish with status 0, no temporary is left, and every mesh's bundle then loads from the
 * cache (each file complete and valid). */
PN_TEST(fault, concurrent_prepare_and_train_share_one_cache) {
    const char *pandas = getenv("PN_PANDAS");
    if (!pandas) { pn_test_skip(t, "PN_PANDAS not set (make test sets it)"); return; }
    char dir[1700], cache[1700], tmpname[256];
    snprintf(dir, sizeof dir, "%s", pn_test_tmp_path(t, "set"));
    snprintf(cache, sizeof cache, "%s", pn_test_tmp_path(t, "cache"));
    if (!tiny_set(t, dir)) return;
    const char *tmp = pn_test_tmpdir(t);
    char cmd[16384], out[8192];
    snprintf(cmd, sizeof cmd,
             "cd '%s' || exit 9; P='%s'; "
             "($P prepare '%s' --cache '%s' -k 8 --threads 1 > p1.log 2>&1; echo $? > rc.p1) & "
             "($P prepare '%s' --cache '%s' -k 8 --threads 1 > p2.log 2>&1; echo $? > rc.p2) & "
             "($P train --data '%s' --cache '%s' --out a.safetensors --steps 3 %s > t1.log 2>&1;"
             " echo $? > rc.t1) & "
             "($P train --data '%s' --cache '%s' --out b.safetensors --steps 3 %s > t2.log 2>&1;"
             " echo $? > rc.t2) & "
             "wait; cat rc.p1 rc.p2 rc.t1 rc.t2 | tr '\\n' ' '",
             tmp, pandas, dir, cache, dir, cache, dir, cache, TINY_TRAIN, dir, cache, TINY_TRAIN);
    int rc = pn_test_run(t, cmd, out, sizeof out);
    CHECK(t, rc == 0 && strstr(out, "0 0 0 0") != NULL,
          "exit statuses (prepare, prepare, train, train): \"%s\" (logs in %s)", out, tmp);
    CHECK(t, temporaries_in(cache, tmpname, sizeof tmpname) == 0, "temporary %s left", tmpname);
    pn_operators_opts oo;
    pn_operators_opts_default(&oo);
    oo.K = 8;
    int n_loaded = 0;
    for (int k = -1; k < 4; k++) {
        char path[2048];
        if (k < 0) snprintf(path, sizeof path, "%s/templates/s1_rest.ply", dir);
        else snprintf(path, sizeof path, "%s/poses/s1_p%d.ply", dir, k);
        pn_mesh m;
        CHECK_OK(t, pn_mesh_read(&m, path));
        char cpath[2048];
        CHECK_OK(t, pn_operators_cache_path(cpath, sizeof cpath, cache, pn_operators_key(&m, &oo)));
        pn_operators op;
        pn_status s = pn_operators_load(&op, &m, &oo, cpath);
        CHECK(t, s == PN_OK, "%s: %s", cpath, pn_last_error());
        if (s == PN_OK) { n_loaded++; pn_operators_free(&op); }
        pn_mesh_free(&m);
    }
    CHECK(t, n_loaded == 5, "%d of 5 bundles valid in the cache", n_loaded);
}

/* A second training on the same --out refuses at once, naming the lock file; a lock file left
 * behind (stale, not held) does not block; the lock file is removed when training ends. */
PN_TEST(fault, second_training_on_one_out_refuses) {
    const char *pandas = getenv("PN_PANDAS");
    if (!pandas) { pn_test_skip(t, "PN_PANDAS not set (make test sets it)"); return; }
    char dir[1700], cache[1700], model[1700], lockpath[1800];
    snprintf(dir, sizeof dir, "%s", pn_test_tmp_path(t, "set"));
    snprintf(cache, sizeof cache, "%s", pn_test_tmp_path(t, "cache"));
    snprintf(model, sizeof model, "%s", pn_test_tmp_path(t, "m.safetensors"));
    snprintf(lockpath, sizeof lockpath, "%s.lock", model);
    if (!tiny_set(t, dir)) return;
    /* in one process, a second acquisition of a held lock fails too (flock per descriptor) */
    pn_lock held, again;
    CHECK_OK(t, pn_lock_acquire(&held, model, "the test holds it"));
    CHECK_FAILS(t, pn_lock_acquire(&again, model, "second"), PN_ERR_IO, "is locked by another");
    char cmd[16384], out[8192];
    snprintf(cmd, sizeof cmd, "'%s' train --data '%s' --cache '%s' --out '%s' --steps 2 %s",
             pandas, dir, cache, model, TINY_TRAIN);
    int rc = pn_test_run(t, cmd, out, sizeof out);
    CHECK(t, rc != 0, "the second training ran (status %d)", rc);
    CHECK(t, strstr(out, lockpath) && strstr(out, "locked by another process"),
          "the refusal does not name %s: \"%s\"", lockpath, out);
    CHECK(t, access(model, F_OK) != 0, "the refused training wrote %s", model);
    pn_lock_release(&held);
    pn_lock_release(&held);   /* safe twice */
    CHECK(t, access(lockpath, F_OK) != 0, "release left %s", lockpath);
    /* a stale lock file (its process gone) is simply locked again */
    CHECK(t, pn_test_write_file(t, lockpath, "999999\n", 7), "stale lock");
    rc = pn_test_run(t, cmd, out, sizeof out);
    CHECK(t, rc == 0, "training with a stale lock file: status %d: %s", rc, out);
    CHECK(t, access(lockpath, F_OK) != 0, "training left %s", lockpath);
}
