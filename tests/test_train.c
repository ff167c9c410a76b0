/* tests/test_train.c — training end to end on a small registered set: the loss falls by 10x and
 * the model beats the identity baseline by that factor; an interrupted run (even killed during a
 * checkpoint write) resumes to bit-identical losses; non-finite losses stop with a named error. */
#include "test_util.h"
#include "geom/primitives.h"
#include "core/fileio.h"
#include "model/model.h"
#include "model/model_io.h"
#include "train/train.h"

#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "test_train_util.h"

/* Mean eval-mode per-vertex MSE of model M over the poses of subject 1 of dir. */
static double mean_mse(pn_test_ctx *t, const char *model_path, const char *dir) {
    pn_model M;
    pn_status st = pn_model_load(&M, model_path, NULL);
    CHECK(t, st == PN_OK, "load %s: %s", model_path, pn_last_error());
    if (st != PN_OK) return NAN;
    double sum = 0;
    int n = 0;
    char path[2048];
    pn_mesh X, Y;
    pn_operators oX, oY;
    pn_operators_opts oo;
    pn_operators_opts_default(&oo);
    oo.K = M.cfg.k_eig;
    snprintf(path, sizeof path, "%s/templates/s1_rest.ply", dir);
    CHECK_OK(t, pn_mesh_read(&X, path));
    CHECK_OK(t, pn_operators_init(&oX, &X, &oo));
    pn_model_mesh mX, mY;
    CHECK_OK(t, pn_model_mesh_init(&mX, &M, &X, &oX));
    pn_model_ws ws = {0};
    for (int k = 0; k < 6; k++) {
        snprintf(path, sizeof path, "%s/poses/s1_p%d.ply", dir, k);
        CHECK_OK(t, pn_mesh_read(&Y, path));
        oo.poisson = 0;
        CHECK_OK(t, pn_operators_init(&oY, &Y, &oo));
        oo.poisson = 1;
        CHECK_OK(t, pn_model_mesh_init(&mY, &M, &Y, &oY));
        pn_model_mesh_align_signs(&mY, &mX);
        pn_model_losses l;
        CHECK_OK(t, pn_model_eval(&M, &ws, &mX, &mY, &l));
        sum += l.mse_vertex;
        n++;
        pn_model_mesh_free(&mY);
        pn_operators_free(&oY);
        pn_mesh_free(&Y);
    }
    pn_model_ws_free(&ws);
    pn_model_mesh_free(&mX);
    pn_operators_free(&oX);
    pn_mesh_free(&X);
    pn_model_free(&M);
    return sum / n;
}

/* An untrained model returns X, so its MSE is the identity baseline (y^ = X). */
static bool write_untrained(pn_test_ctx *t, const pn_train_options *o, const char *path) {
    pn_model M;
    pn_ckpt_meta meta = {0};
    CHECK_OK(t, pn_model_init(&M, &o->model, 1));
    CHECK_OK(t, pn_model_config_to_meta(&o->model, &meta));
    pn_status s = pn_model_save(&M, path, &meta);
    CHECK(t, s == PN_OK, "save: %s", pn_last_error());
    pn_ckpt_meta_free(&meta);
    pn_model_free(&M);
    return s == PN_OK;
}

PN_TEST(train, loss_falls_tenfold_and_beats_identity) {
    const char *dir = pn_test_tmp_path(t, "set");
    char cache[1700], out[1700], base[1700];
    snprintf(cache, sizeof cache, "%s", pn_test_tmp_path(t, "cache"));
    snprintf(out, sizeof out, "%s", pn_test_tmp_path(t, "m.safetensors"));
    snprintf(base, sizeof base, "%s", pn_test_tmp_path(t, "identity.safetensors"));
    if (!write_set(t, dir)) return;
    pn_train_options o;
    small_options(&o, dir, out, cache);
    o.steps = 240;
    pn_train_result r;
    CHECK_OK(t, pn_train(&o, &r));
    CHECK(t, r.steps == 240 && r.epochs == 20, "%ld steps, %ld epochs", r.steps, r.epochs);
    CHECK(t, r.last_loss * 10 <= r.first_loss, "loss fell %.3g -> %.3g (less than 10x)",
          r.first_loss, r.last_loss);
    pn_test_note_error(t, "last/first epoch loss", r.last_loss / r.first_loss);
    if (!write_untrained(t, &o, base)) return;
    double trained = mean_mse(t, out, dir), identity = mean_mse(t, base, dir);
    CHECK(t, trained * 10 <= identity, "training-pose MSE %.3g vs identity %.3g (less than 10x)",
          trained, identity);
    pn_test_note_error(t, "trained/identity MSE", trained / identity);
}

/* The losses of every step, in order of last appearance per step, from a JSONL log. */
static int read_losses(const char *path, double *loss, int max) {
    FILE *f = fopen(path, "r");
    if (!f) return -1;
    char line[1024];
    int n = 0;
    while (fgets(line, sizeof line, f)) {
        long step;
        const char *l = strstr(line, "\"loss\": ");
        if (sscanf(line, "{\"step\": %ld", &step) != 1 || !l || step < 1 || step > max) continue;
        loss[step - 1] = strtod(l + 8, NULL);
        if (step > n) n = (int)step;
    }
    fclose(f);
    return n;
}

/* The n step losses of two runs' logs must be bit-identical (what exact resume means). */
static void check_same_losses(pn_test_ctx *t, const char *model_a, const char *model_b, int n,
                              const char *what) {
    char la[1800], lb[1800];
    double LA[256], LB[256];
    PN_ASSERT(n <= 256);
    snprintf(la, sizeof la, "%s.log.jsonl", model_a);
    snprintf(lb, sizeof lb, "%s.log.jsonl", model_b);
    int na = read_losses(la, LA, n), nb = read_losses(lb, LB, n);
    CHECK(t, na == n && nb == n, "logged %d and %d steps", na, nb);
    int same = 0;
    for (int i = 0; i < n && i < na && i < nb; i++) same += LA[i] == LB[i];
    CHECK(t, same == n, "%d of %d step losses bit-identical %s", same, n, what);
}

PN_TEST(train, resume_is_exact) {
    const char *dir = pn_test_tmp_path(t, "set");
    char cache[1700], a[1700], b[1700];
    cache_and_model_paths(t, cache, a, b);
    if (!write_set(t, dir)) return;
    pn_train_options o;
    pn_train_result r;
    small_options(&o, dir, a, cache);
    o.model.dropout = 0.3;   /* the dropout stream must resume too */
    o.batch = 2;
    o.steps = 30;
    CHECK_OK(t, pn_train(&o, &r));
    o.out = b;
    o.steps = 13;            /* stops in the middle of epoch 2 */
    CHECK_OK(t, pn_train(&o, &r));
    o.steps = 30;
    o.resume = 1;
    CHECK_OK(t, pn_train(&o, &r));
    check_same_losses(t, a, b, 30, "after resume");
    /* resuming with other model options is refused with a clear message */
    o.model.width = 10;
    CHECK_FAILS(t, pn_train(&o, &r), PN_ERR_INVALID, "same options");
}

PN_TEST(train, kill_during_checkpoint_then_resume_is_exact) {
    const char *pandas = getenv("PN_PANDAS_HOOKS");   /* the command with the kill hook */
    if (!pandas) { pn_test_skip(t, "PN_PANDAS_HOOKS not set (make test sets it)"); return; }
    const char *dir = pn_test_tmp_path(t, "set");
    char cache[1700], a[1700], b[1700];
    cache_and_model_paths(t, cache, a, b);
    if (!write_set(t, dir)) return;
    const char *common = "--width 12 --blocks 1 --k-eig 12 --latent 8 --decoder-width 16 "
                         "--decoder-layers 2 --dropout 0.2 --lr 3e-3 --train s1,s2 --val-every 0 "
                         "--threads 1 --steps 20 --checkpoint-steps 1";
    char cmd[8192];
    snprintf(cmd, sizeof cmd, "%s train --data %s --out %s --cache %s %s > /dev/null 2>&1",
             pandas, dir, a, cache, common);
    CHECK(t, system(cmd) == 0, "uninterrupted run: %s", cmd);
    /* the crash hook kills the process with SIGKILL halfway through writing the state at step 9 */
    snprintf(cmd, sizeof cmd, "PANDAS_TEST_KILL_IN_STATE_WRITE=9 %s train --data %s --out %s "
             "--cache %s %s > /dev/null 2>&1", pandas, dir, b, cache, common);
    int st = system(cmd);
    CHECK(t, st != 0, "the crash hook stopped the run (status %d)", st);
    snprintf(cmd, sizeof cmd, "%s train --data %s --out %s --cache %s %s --resume > /dev/null 2>&1",
             pandas, dir, b, cache, common);
    CHECK(t, system(cmd) == 0, "resumed run: %s", cmd);
    check_same_losses(t, a, b, 20, "after kill -9 and resume");
}

PN_TEST(train, non_finite_loss_is_a_named_error) {
    pn_model M;
    pn_model_config c = pn_model_config_default();
    c.width = 8; c.n_block = 1; c.k_eig = 8; c.latent = 4; c.dec_width = 8; c.dec_layers = 1;
    c.dec_groups = 2;
    CHECK_OK(t, pn_model_init(&M, &c, 1));
    pn_mesh X, Y;
    pn_operators oX;
    pn_operators_opts oo;
    pn_operators_opts_default(&oo);
    oo.K = 8;
    CHECK_OK(t, pn_uv_ellipsoid(&X, 8, 6, 0.5, 1, 0.4, 0.3));
    CHECK_OK(t, pn_operators_init(&oX, &X, &oo));
    CHECK_OK(t, pn_mesh_copy(&Y, &X));
    for (long k = 0; k < 3L * Y.nv; k++) Y.V[k] *= 1e200;   /* finite, but its square is not */
    pn_model_mesh mX, mY;
    CHECK_OK(t, pn_model_mesh_init(&mX, &M, &X, &oX));
    CHECK_OK(t, pn_model_mesh_init(&mY, &M, &Y, &oX));   /* X's operators: only V is huge */
    pn_model_ws ws = {0};
    const pn_model_mesh *tg[1] = {&mY};
    pn_model_losses l;
    CHECK_FAILS(t, pn_model_step(&M, &ws, &mX, tg, 1, NULL, &l), PN_ERR_NUMERIC,
                "target 0: non-finite loss");
    pn_model_ws_free(&ws);
    pn_model_mesh_free(&mX);
    pn_model_mesh_free(&mY);
    pn_operators_free(&oX);
    pn_mesh_free(&X);
    pn_mesh_free(&Y);
    pn_model_free(&M);
}

PN_TEST(train, cli_train_then_eval) {
    const char *pandas = getenv("PN_PANDAS");
    if (!pandas) { pn_test_skip(t, "PN_PANDAS not set (make test sets it)"); return; }
    const char *dir = pn_test_tmp_path(t, "set");
    char cache[1700], m[1700], cmd[32768], out[16384];
    snprintf(cache, sizeof cache, "%s", pn_test_tmp_path(t, "cache"));
    snprintf(m, sizeof m, "%s", pn_test_tmp_path(t, "m.safetensors"));
    if (!write_set(t, dir)) return;
    snprintf(cmd, sizeof cmd, "%s train --recipe paper --data %s --out %s --cache %s --width 12 --blocks 1 "
             "--k-eig 12 --latent 8 --decoder-width 16 --decoder-layers 2 --dropout 0 --lr 3e-3 "
             "--train s1 --val s2 --epochs 15 --threads 1 > /dev/null 2>&1", pandas, dir, m, cache);
    CHECK(t, system(cmd) == 0, "train: %s", cmd);
    snprintf(cmd, sizeof cmd, "%s eval --model %s --data %s --train s1 --val s2 --split train "
             "--cache %s --json 2>&1", pandas, m, dir, cache);
    FILE *p = popen(cmd, "r");
    if (!CHECK(t, p != NULL, "popen")) return;
    size_t n = fread(out, 1, sizeof out - 1, p);
    out[n] = 0;
    CHECK(t, pclose(p) == 0, "eval exit status; output:\n%s", out);
    const char *a = strstr(out, "], \"n\": 6, \"mse_vertex\": "), *b = strstr(out, "\"identity_mse_vertex\": ");
    const char *last_b = b;
    while (b && (b = strstr(b + 1, "\"identity_mse_vertex\": "))) last_b = b;
    if (CHECK(t, a && last_b, "summary with 6 targets in:\n%s", out)) {
        double mse = strtod(a + strlen("], \"n\": 6, \"mse_vertex\": "), NULL);
        double id = strtod(last_b + strlen("\"identity_mse_vertex\": "), NULL);
        CHECK(t, mse * 5 < id, "trained MSE %.3g vs identity %.3g", mse, id);
    }
    /* --render of the editing commands: a strip of the source and each result */
    char png[1800], gif[1800], mask[1800], tmpl[1800], pose[1800];
    snprintf(png, sizeof png, "%s", pn_test_tmp_path(t, "partial.png"));
    snprintf(gif, sizeof gif, "%s", pn_test_tmp_path(t, "stats.gif"));
    snprintf(mask, sizeof mask, "%s", pn_test_tmp_path(t, "top.npy"));
    snprintf(tmpl, sizeof tmpl, "%s/templates/s1_rest.ply", dir);
    snprintf(pose, sizeof pose, "%s/poses/s1_p5.ply", dir);
    snprintf(cmd, sizeof cmd, "%s mask --mesh %s --sphere 0,1,0,0.8 --out %s > /dev/null 2>&1 && "
             "%s partial --model %s --source %s --target %s --mask %s --steps 3 --out %s/p "
             "--cache %s --render %s --quiet && %s stats --model %s --source %s --out %s/s "
             "--cache %s --render %s --modes 1 --samples 3 %s/poses/s1_p*.ply > /dev/null",
             pandas, tmpl, mask, pandas, m, tmpl, pose, mask, pn_test_tmpdir(t), cache, png,
             pandas, m, tmpl, pn_test_tmpdir(t), cache, gif, dir);
    CHECK(t, system(cmd) == 0, "mask, partial --render, stats --render: %s", cmd);
    unsigned char *img;
    size_t nimg;
    if (pn_read_file(png, 1 << 24, &img, &nimg) == PN_OK) {
        /* PNG signature, then IHDR: width = 4 panels (source + 3 steps) of 260 pixels */
        CHECK(t, nimg > 24 && !memcmp(img, "\x89PNG\r\n\x1a\n", 8) && !memcmp(img + 12, "IHDR", 4) &&
                     (img[16] << 24 | img[17] << 16 | img[18] << 8 | img[19]) == 4 * 260,
              "partial --render wrote a 4-panel PNG");
        pn_free(img);
    } else CHECK(t, false, "no figure: %s", pn_last_error());
    if (pn_read_file(gif, 1 << 24, &img, &nimg) == PN_OK) {
        CHECK(t, nimg > 6 && !memcmp(img, "GIF89a", 6), "stats --render wrote a GIF");
        pn_free(img);
    } else CHECK(t, false, "no animation: %s", pn_last_error());
    char best[1800];
    snprintf(best, sizeof best, "%s", m);
    strcpy(best + strlen(best) - strlen(".safetensors"), ".best.safetensors");
    CHECK(t, access(best, R_OK) == 0, "best model kept: %s", best);
    snprintf(cmd, sizeof cmd, "%s train --data %s > /dev/null 2>&1", pandas, dir);
    CHECK(t, WEXITSTATUS(system(cmd)) == 2, "missing --out is a usage error");
    snprintf(cmd, sizeof cmd, "%s train --help | grep -q -- --resume && %s eval --help | grep -q "
             "Chamfer", pandas, pandas);
    CHECK(t, system(cmd) == 0, "help texts");
}

/* ---- data-parallel training (MPI, src/train/dist.h) -------------------------------------- */

/* "mpirun ... " with what CI (root) and this 2-core machine need, or NULL (test skipped) when
 * mpirun is absent.  Containers often forbid the cross-memory attach of Open MPI's shared-memory
 * transport, hence its single-copy mechanism off.  Under `make asan`, runs with check_leaks have LeakSanitizer skip Open MPI's
 * own blocks (tests/lsan-mpi.supp, which needs the slow full stacks) and check everything else;
 * the other runs (the fault and resume paths) leave the leak check off to stay quick. */
static const char *mpirun_prefix(pn_test_ctx *t, int check_leaks) {
    static const char leaks[] =
        "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 "
        "OMPI_MCA_btl_vader_single_copy_mechanism=none "
        "ASAN_OPTIONS=\"${ASAN_OPTIONS:+$ASAN_OPTIONS:}fast_unwind_on_malloc=0\" "
        "LSAN_OPTIONS=\"${LSAN_OPTIONS:+$LSAN_OPTIONS:}suppressions=$PWD/tests/lsan-mpi.supp:"
        "print_suppressions=0\" timeout 120 mpirun --oversubscribe --bind-to none";
    static const char quick[] =
        "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 "
        "OMPI_MCA_btl_vader_single_copy_mechanism=none "
        "ASAN_OPTIONS=\"${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=0\" "
        "timeout 120 mpirun --oversubscribe --bind-to none";
    if (!getenv("PN_PANDAS")) { pn_test_skip(t, "PN_PANDAS not set (make test sets it)"); return NULL; }
    if (system("command -v mpirun > /dev/null 2>&1") != 0) {
        pn_test_skip(t, "mpirun not found (Debian: openmpi-bin, installed by tools/setup-deps.sh)");
        return NULL;
    }
    return check_leaks ? leaks : quick;
}

#define MPI_COMMON "--width 12 --blocks 1 --k-eig 12 --latent 8 --decoder-width 16 " \
                   "--decoder-layers 2 --dropout 0.2 --lr 3e-4 --train s1,s2 --val-every 0 " \
                   "--threads 1 --schedule constant --warmup 3 --aug-rotate 5 --aug-scale 0.05 --blend 0.3"

/* N ranks x --batch B is one process with --batch N B: same data order, same dropout masks (keyed
 * by step and pair), the same losses to float round-off — 2 ranks x 2 against 1 x 4, dropout on,
 * over steps whose batches split evenly (4 of a subject's 6 targets) and unevenly (the last 2).
 * Then the faults: rank 1 killed (SIGKILL through the PANDAS_TEST_KILL_RANK hook) in step 6 ends
 * the job naming it, within the timeout; the step-5 checkpoint survives and resumes on 2 ranks to
 * the uninterrupted run's losses, bit for bit, then on ONE process with --batch 4 (the same
 * global batch: supported) and on 4 ranks x 1 (empty shares in short batches) to the 1 x 4 run's;
 * 3 ranks x 2 is refused naming the global batch. */
PN_TEST(train, mpi_two_ranks_equal_one_process_and_resume) {
    const char *mpirun = mpirun_prefix(t, 0), *mpirun_leaks = mpirun_prefix(t, 1);
    if (!mpirun) return;
    const char *pandas = getenv("PN_PANDAS");
    const char *hooks = getenv("PN_PANDAS_HOOKS");   /* the command with the kill hook */
    if (!hooks) { pn_test_skip(t, "PN_PANDAS_HOOKS not set (make test sets it)"); return; }
    const char *dir = pn_test_tmp_path(t, "set");
    char cache[1700], a[1700], b[1700], c[1700], cmd[8192], out[16384];
    snprintf(cache, sizeof cache, "%s", pn_test_tmp_path(t, "cache"));
    snprintf(a, sizeof a, "%s", pn_test_tmp_path(t, "a.safetensors"));
    snprintf(b, sizeof b, "%s", pn_test_tmp_path(t, "b.safetensors"));
    snprintf(c, sizeof c, "%s", pn_test_tmp_path(t, "c.safetensors"));
    if (!write_set(t, dir)) return;
    snprintf(cmd, sizeof cmd, "%s train --data %s --out %s --cache %s " MPI_COMMON
             " --batch 4 --steps 12", pandas, dir, a, cache);
    if (!CHECK(t, pn_test_run(t, cmd, out, sizeof out) == 0, "1 process: %s\n%s", cmd, out)) return;
    snprintf(cmd, sizeof cmd, "%s -np 2 %s train --data %s --out %s --cache %s " MPI_COMMON
             " --batch 2 --steps 8", mpirun_leaks, pandas, dir, b, cache);
    int rc = pn_test_run(t, cmd, out, sizeof out);
    if (rc != 0 && strstr(out, "this build has no MPI")) {
        pn_test_skip(t, "this build has no MPI (mpicc was missing)");
        return;
    }
    if (!CHECK(t, rc == 0, "2 ranks: %s\n%s", cmd, out)) return;
    CHECK(t, strstr(out, "2 ranks; gradient all-reduce") != NULL, "rank 0 reports:\n%s", out);
    double LA[64], LB[64], LC[64];
    char la[1800], lb[1800], lc[1800];
    snprintf(la, sizeof la, "%s.log.jsonl", a);
    snprintf(lb, sizeof lb, "%s.log.jsonl", b);
    snprintf(lc, sizeof lc, "%s.log.jsonl", c);
    int na = read_losses(la, LA, 64), nb = read_losses(lb, LB, 64);
    if (!CHECK(t, na == 12 && nb == 8, "logged %d and %d steps (one log line per step: rank 0)",
               na, nb))
        return;
    check_close(t, "2 ranks x 2 vs 1 x 4: step losses", LB, LA, 8, 1e-6, 0);

    /* rank 1 dies in step 6 (its 6th gradient all-reduce) */
    snprintf(cmd, sizeof cmd, "PANDAS_TEST_KILL_RANK=1:6 %s -np 2 %s train --data %s --out %s "
             "--cache %s " MPI_COMMON " --batch 2 --steps 8 --checkpoint-steps 1", mpirun, hooks,
             dir, c, cache);
    rc = pn_test_run(t, cmd, out, sizeof out);
    CHECK(t, rc != 0 && rc != 124, "a killed rank ends the job (status %d, 124 = timeout)", rc);
    CHECK(t, strstr(out, "rank 1") != NULL, "the message names rank 1:\n%s", out);
    pn_model M;
    CHECK_OK(t, pn_model_load(&M, c, NULL));   /* the last good checkpoint (step 5) */
    pn_model_free(&M);
    snprintf(cmd, sizeof cmd, "%s -np 2 %s train --data %s --out %s --cache %s " MPI_COMMON
             " --batch 2 --steps 8 --checkpoint-steps 1 --resume", mpirun, pandas, dir, c, cache);
    CHECK(t, pn_test_run(t, cmd, out, sizeof out) == 0, "resume on 2 ranks: %s\n%s", cmd, out);
    snprintf(cmd, sizeof cmd, "%s -np 3 %s train --data %s --out %s --cache %s " MPI_COMMON
             " --batch 2 --steps 10 --resume", mpirun, pandas, dir, c, cache);
    rc = pn_test_run(t, cmd, out, sizeof out);
    CHECK(t, rc != 0 && rc != 124 && strstr(out, "global batch of 4") &&
                 strstr(out, "3 rank(s) x ") && strstr(out, "batch 2 = 6"),   /* --batch: cli */
          "3 ranks x 2 refused, naming the global batch (status %d):\n%s", rc, out);
    snprintf(cmd, sizeof cmd, "%s train --data %s --out %s --cache %s " MPI_COMMON
             " --batch 4 --steps 10 --resume", pandas, dir, c, cache);
    CHECK(t, pn_test_run(t, cmd, out, sizeof out) == 0, "resume as 1 x 4: %s\n%s", cmd, out);
    /* 4 ranks x 1: a subject's last batch of 2 leaves two ranks without targets; the replicas
     * must stay identical all the same (checked at every step's checkpoint) */
    snprintf(cmd, sizeof cmd, "%s -np 4 %s train --data %s --out %s --cache %s " MPI_COMMON
             " --batch 1 --steps 12 --checkpoint-steps 1 --resume", mpirun, pandas, dir, c, cache);
    CHECK(t, pn_test_run(t, cmd, out, sizeof out) == 0, "resume as 4 x 1: %s\n%s", cmd, out);
    int nc = read_losses(lc, LC, 64);
    if (!CHECK(t, nc == 12, "resumed log has %d steps", nc)) return;
    int same = 0;
    for (int i = 0; i < 8; i++) same += LC[i] == LB[i];
    CHECK(t, same == 8, "%d of 8 step losses bit-identical after the kill and a 2-rank resume",
          same);
    check_close(t, "2 x 2, killed, resumed as 2 x 2, 1 x 4, 4 x 1, vs 1 x 4", LC, LA, 12, 1e-6, 0);
}

/* A corrupt mesh, read by one rank only (the operator pass is sharded), stops every rank with a
 * message naming the file; the job does not hang. */
PN_TEST(train, mpi_bad_mesh_on_one_rank_stops_all) {
    const char *mpirun = mpirun_prefix(t, 0);
    if (!mpirun) return;
    const char *pandas = getenv("PN_PANDAS");
    const char *dir = pn_test_tmp_path(t, "set");
    char cache[1700], m[1700], bad[1800], cmd[8192], out[16384];
    snprintf(cache, sizeof cache, "%s", pn_test_tmp_path(t, "cache"));
    snprintf(m, sizeof m, "%s", pn_test_tmp_path(t, "m.safetensors"));
    if (!write_set(t, dir)) return;
    snprintf(bad, sizeof bad, "%s/poses/s2_p3.ply", dir);
    static const char junk[] = "ply\nformat ascii 1.0\nelement vertex 3\nend_header\n0 0 x\n";
    if (!pn_test_write_file(t, bad, junk, sizeof junk - 1)) return;
    snprintf(cmd, sizeof cmd, "%s -np 2 %s train --data %s --out %s --cache %s " MPI_COMMON
             " --batch 2 --steps 4", mpirun, pandas, dir, m, cache);
    int rc = pn_test_run(t, cmd, out, sizeof out);
    if (rc != 0 && strstr(out, "this build has no MPI")) {
        pn_test_skip(t, "this build has no MPI (mpicc was missing)");
        return;
    }
    CHECK(t, rc != 0 && rc != 124, "the job failed (status %d, 124 = timeout)", rc);
    CHECK(t, strstr(out, "s2_p3.ply") && strstr(out, "pandas: rank "),
          "the failing rank's message names the file:\n%s", out);
    CHECK(t, access(m, F_OK) != 0, "no model written");
}

/* ---- the recipe (issue 13) ------------------------------------------------------------------ */

#define CHECK_NEAR(t, got, want, tol)                                                         \
    CHECK(t, fabs((double)(got) - (double)(want)) <= (tol), "%s = %.17g, want %.17g", #got,    \
          (double)(got), (double)(want))

PN_TEST(train, lr_schedule_warmup_cosine_step) {
    pn_train_options o;
    pn_train_options_default(&o);
    o.lr = 2e-3;
    CHECK_NEAR(t, pn_train_lr_at(&o, 0, 100), 2e-3, 0);          /* paper: constant */
    CHECK_NEAR(t, pn_train_lr_at(&o, 99, 100), 2e-3, 0);
    o.warmup_steps = 10;
    CHECK_NEAR(t, pn_train_lr_at(&o, 0, 100), 2e-4, 1e-18);      /* (step+1)/warmup x lr */
    CHECK_NEAR(t, pn_train_lr_at(&o, 4, 100), 1e-3, 1e-18);
    CHECK_NEAR(t, pn_train_lr_at(&o, 10, 100), 2e-3, 0);
    o.lr_schedule = PN_LR_COSINE;
    o.lr_min = 0.1;
    CHECK_NEAR(t, pn_train_lr_at(&o, 10, 110), 2e-3, 1e-15);     /* cosine starts at lr */
    CHECK_NEAR(t, pn_train_lr_at(&o, 60, 110), 2e-3 * (0.1 + 0.9 * 0.5), 1e-15);   /* half way */
    CHECK_NEAR(t, pn_train_lr_at(&o, 110, 110), 2e-4, 1e-15);    /* ends at lr_min x lr */
    CHECK_NEAR(t, pn_train_lr_at(&o, 500, 110), 2e-4, 1e-15);    /* and stays there */
    CHECK_NEAR(t, pn_train_lr_at(&o, 50, 0), 2e-3, 0);           /* no horizon: lr */
    for (long k = 11; k < 110; k++)                               /* strictly decreasing */
        if (!CHECK(t, pn_train_lr_at(&o, k, 110) < pn_train_lr_at(&o, k - 1, 110), "step %ld", k))
            break;
    o.lr_schedule = PN_LR_STEP;
    o.lr_step_every = 20;
    o.lr_gamma = 0.5;
    CHECK_NEAR(t, pn_train_lr_at(&o, 29, 0), 2e-3, 0);
    CHECK_NEAR(t, pn_train_lr_at(&o, 30, 0), 1e-3, 1e-18);
    CHECK_NEAR(t, pn_train_lr_at(&o, 75, 0), 2.5e-4, 1e-18);
    CHECK_OK(t, pn_train_recipe_apply(&o, "paper"));
    pn_train_options d;
    pn_train_options_default(&d);
    CHECK(t, o.lr == d.lr && o.batch == 1 && o.lr_schedule == PN_LR_CONSTANT && o.clip == 0 &&
          o.warmup_steps == 0 && o.aug_scale == 0 && o.blend_prob == 0 && o.model.dropout == 0.5,
          "paper recipe = the defaults");
    CHECK_OK(t, pn_train_recipe_apply(&o, "default"));
    CHECK(t, o.lr == 3e-4 && o.lr_schedule == PN_LR_COSINE && o.warmup_steps == 200 &&
          o.clip == 1 && o.batch == 1, "default recipe");
    CHECK_FAILS(t, pn_train_recipe_apply(&o, "fast"), PN_ERR_INVALID, "'fast'");
}

/* A step mixing subjects is the weighted sum of its subject groups: the gradient of the mean over
 * {s1 p0, s2 p0, s1 p3} is 2/3 of the mean over {s1 p0, s1 p3} plus 1/3 of {s2 p0} — with
 * dropout, augmentation and blending on, since their draws are keyed by (step, subject / pair)
 * and not by the order of the step's pairs. */
PN_TEST(train, mixed_step_gradient_is_the_weighted_sum_of_subject_groups) {
    const char *dir = pn_test_tmp_path(t, "set");
    char cache[1700], out[1700];
    snprintf(cache, sizeof cache, "%s", pn_test_tmp_path(t, "cache"));
    snprintf(out, sizeof out, "%s", pn_test_tmp_path(t, "g.safetensors"));
    if (!write_set(t, dir)) return;
    pn_train_options o;
    small_options(&o, dir, out, cache);
    o.seed = 3;
    o.model.dropout = 0.2;
    o.aug_rotate_deg = 10;
    o.aug_scale = 0.1;
    o.blend_prob = 0.5;
    long np = 0;
    pn_model_losses l3, l2, l1;
    CHECK_OK(t, pn_train_pairs_gradient(&o, NULL, 0, 0, NULL, &np, &l1));
    if (!CHECK(t, np > 100, "parameters %ld", np)) return;
    pn_real *g3 = pn_malloc_array((size_t)np, sizeof *g3), *g2 = pn_malloc_array((size_t)np, sizeof *g2);
    pn_real *g1 = pn_malloc_array((size_t)np, sizeof *g1);
    const int mixed[3] = {0, 6, 3}, s1[2] = {0, 3}, s2[1] = {6};   /* pairs 0-5: s1, 6-11: s2 */
    CHECK_OK(t, pn_train_pairs_gradient(&o, mixed, 3, 7, g3, NULL, &l3));
    CHECK_OK(t, pn_train_pairs_gradient(&o, s1, 2, 7, g2, NULL, &l2));
    CHECK_OK(t, pn_train_pairs_gradient(&o, s2, 1, 7, g1, NULL, &l1));
    double gmax = 0, err = 0;
    for (long k = 0; k < np; k++) {
        double want = (2.0 * g2[k] + g1[k]) / 3.0;
        gmax = fmax(gmax, fabs(want));
        err = fmax(err, fabs(g3[k] - want));
    }
    CHECK(t, gmax > 0, "non-zero gradient");
    pn_test_note_error(t, "mixed vs groups (rel. to max)", err / gmax);
    CHECK(t, err <= 1e-5 * gmax, "mixed step vs weighted groups: max error %g (max |g| %g)", err,
          gmax);
    CHECK_NEAR(t, l3.total, (2 * l2.total + l1.total) / 3, 1e-6 * l3.total);
    CHECK_NEAR(t, l3.mse_vertex, (2 * l2.mse_vertex + l1.mse_vertex) / 3, 1e-6 * l3.mse_vertex);
    /* the same with every target re-read on each visit (RAM budget 0): blending reads a second
     * target through the loader's one re-read buffer, which must not change the result */
    o.budget_bytes = 0;
    CHECK_OK(t, pn_train_pairs_gradient(&o, s1, 2, 7, g3, NULL, &l3));
    o.budget_bytes = (size_t)1 << 30;
    double dre = 0;
    for (long k = 0; k < np; k++) dre = fmax(dre, fabs(g3[k] - g2[k]));
    CHECK(t, dre == 0, "budget 0 vs cached: the gradient differs by %g", dre);
    /* another step draws other augmentations and blends: the gradient changes */
    CHECK_OK(t, pn_train_pairs_gradient(&o, s1, 2, 8, g3, NULL, &l3));
    double diff = 0;
    for (long k = 0; k < np; k++) diff = fmax(diff, fabs(g3[k] - g2[k]));
    CHECK(t, diff > 1e-6 * gmax, "step 8 vs step 7: the gradient moved by %g", diff);
    /* without augmentation and blending (dropout 0) the step does not matter */
    o.aug_rotate_deg = o.aug_scale = o.blend_prob = o.model.dropout = 0;
    CHECK_OK(t, pn_train_pairs_gradient(&o, s1, 2, 7, g2, NULL, &l2));
    CHECK_OK(t, pn_train_pairs_gradient(&o, s1, 2, 8, g3, NULL, &l3));
    diff = 0;
    for (long k = 0; k < np; k++) diff = fmax(diff, fabs(g3[k] - g2[k]));
    CHECK(t, diff == 0, "no random draw: steps 7 and 8 give the same gradient (diff %g)", diff);
    pn_free(g1); pn_free(g2); pn_free(g3);
    int bad = 99;
    CHECK_FAILS(t, pn_train_pairs_gradient(&o, &bad, 1, 0, NULL, NULL, &l1), PN_ERR_INVALID,
                "out of range");
}

/* Mixed batches, cosine schedule with warm-up, clipping, augmentation and pose blending: an
 * interrupted run resumes to bit-identical losses; the loss falls. */
PN_TEST(train, full_recipe_resumes_exactly_and_learns) {
    const char *dir = pn_test_tmp_path(t, "set");
    char cache[1700], a[1700], b[1700];
    cache_and_model_paths(t, cache, a, b);
    if (!write_set(t, dir)) return;
    pn_train_options o;
    pn_train_result r;
    small_options(&o, dir, a, cache);
    o.model.dropout = 0.2;
    o.batch = 3;
    o.batch_mix = PN_BATCH_MIXED;
    o.lr_schedule = PN_LR_COSINE;
    o.warmup_steps = 4;
    o.clip = 1;
    o.aug_rotate_deg = 5;
    o.aug_scale = 0.05;
    o.blend_prob = 0.3;
    o.steps = 120;
    CHECK_OK(t, pn_train(&o, &r));
    CHECK(t, r.last_loss < 0.5 * r.first_loss, "loss %g -> %g", r.first_loss, r.last_loss);
    o.out = b;
    o.time_limit = 1e-9;     /* stops after the first step */
    CHECK_OK(t, pn_train(&o, &r));
    CHECK(t, r.steps == 1, "stopped after %ld steps", r.steps);
    o.time_limit = 0;
    o.resume = 1;
    CHECK_OK(t, pn_train(&o, &r));
    check_same_losses(t, a, b, 120, "after resume (full recipe)");
    pn_model M;   /* the recipe is recorded in the checkpoint */
    pn_ckpt_meta meta = {0};
    pn_status ls = pn_model_load(&M, a, &meta);
    if (CHECK(t, ls == PN_OK, "load %s: %s", a, pn_last_error())) {
        const char *sch = pn_ckpt_meta_get(&meta, "train.schedule");
        const char *mix = pn_ckpt_meta_get(&meta, "train.batch_mix");
        CHECK(t, sch && !strcmp(sch, "cosine") && mix && !strcmp(mix, "mixed"),
              "train.schedule %s, train.batch_mix %s", sch ? sch : "(none)", mix ? mix : "(none)");
        const char *rev = pn_ckpt_meta_get(&meta, "pandas.git_revision");
        CHECK(t, rev && *rev && !strcmp(rev, pn_git_revision()), "pandas.git_revision %s (build %s)",
              rev ? rev : "(none)", pn_git_revision());
        pn_model_free(&M);
    }
    pn_ckpt_meta_free(&meta);
}

/* Early stopping: a learning rate far too high stops the validation MSE improving at once, so
 * the run stops after --patience validations without a new best, keeping the best model. */
PN_TEST(train, patience_stops_and_keeps_the_best) {
    const char *dir = pn_test_tmp_path(t, "set");
    char cache[1700], a[1700], best[1700];
    snprintf(cache, sizeof cache, "%s", pn_test_tmp_path(t, "cache"));
    snprintf(a, sizeof a, "%s", pn_test_tmp_path(t, "a.safetensors"));
    snprintf(best, sizeof best, "%s", pn_test_tmp_path(t, "a.best.safetensors"));
    if (!write_set(t, dir)) return;
    pn_train_options o;
    pn_train_result r;
    small_options(&o, dir, a, cache);
    o.train_subjects = "s1";
    o.val_subjects = "s2";
    o.val_every = 1;
    o.lr = 0.3;
    o.epochs = 40;
    o.patience = 2;
    CHECK_OK(t, pn_train(&o, &r));
    CHECK(t, r.stopped_early && r.epochs < 40, "stopped early after %ld epochs", r.epochs);
    CHECK(t, access(best, F_OK) == 0, "best model kept");
    o.val_every = 0;
    CHECK_FAILS(t, pn_train(&o, &r), PN_ERR_INVALID, "patience needs validation");
}

/* The training loader's RAM budget is respected and reported: budget 0 keeps no target and
 * re-reads every visit; the default keeps all of this small set and re-reads none. */
PN_TEST(train, ram_budget_respected_and_reported) {
    const char *dir = pn_test_tmp_path(t, "set");
    char cache[1700], a[1700];
    snprintf(cache, sizeof cache, "%s", pn_test_tmp_path(t, "cache"));
    snprintf(a, sizeof a, "%s", pn_test_tmp_path(t, "a.safetensors"));
    if (!write_set(t, dir)) return;
    pn_train_options o;
    pn_train_result r;
    small_options(&o, dir, a, cache);
    o.steps = 24;   /* two epochs of the 12 pairs */
    o.budget_bytes = 0;
    CHECK_OK(t, pn_train(&o, &r));
    CHECK(t, r.n_pairs == 12 && r.pairs_in_ram == 0 && r.bytes_in_ram == 0,
          "budget 0: %d of %d in RAM (%zu bytes)", r.pairs_in_ram, r.n_pairs, r.bytes_in_ram);
    CHECK(t, r.target_reads == 24, "budget 0: %ld re-reads in 24 steps", r.target_reads);
    pn_train_options_default(&o);
    const size_t def = o.budget_bytes;
    small_options(&o, dir, a, cache);
    o.steps = 24;
    CHECK(t, o.budget_bytes == def, "small_options keeps the default budget");
    CHECK_OK(t, pn_train(&o, &r));
    CHECK(t, r.pairs_in_ram == 12 && r.bytes_in_ram > 0 && r.bytes_in_ram <= def &&
          r.target_reads == 0, "default budget: %d of %d in RAM (%zu bytes), %ld re-reads",
          r.pairs_in_ram, r.n_pairs, r.bytes_in_ram, r.target_reads);
}

