/* tests/test_cli_usage.c — the option tables of the `pandas` commands (src/cli/opts.h), end to end
 * through the binary (PN_PANDAS, which `make test` sets): every command's help has its options
 * and ends with its own example; bad usage exits 2 with one line, an unknown option names the
 * closest one; `--opt=value` works; `pandas import` refuses a non-empty --out unless --force,
 * which removes only the previous import's stale meshes. */
#include "test_util.h"

#include "core/fileio.h"
#include "core/npy.h"
#include "geom/primitives.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int pandas(pn_test_ctx *t, const char *args, char *out, size_t n) {
    char line[5200];
    snprintf(line, sizeof line, "%s %s", getenv("PN_PANDAS"), args);
    return pn_test_run(t, line, out, n);
}

/* The help of cmd: usage, options, and the last section is its example ("  pandas CMD ..."
 * lines and their indented continuations only). */
static void check_help(pn_test_ctx *t, const char *cmd, int has_options) {
    char args[200], out[65536], want[200];
    snprintf(args, sizeof args, "help %s", cmd);
    int rc = pandas(t, args, out, sizeof out);
    const char *opt = strstr(out, "\nOptions:\n"), *ex = strstr(out, "\nExample:\n");
    const char *exs = strstr(out, "\nExamples:\n");
    if (exs) ex = exs;
    CHECK(t, rc == 0 && !strncmp(out, "usage: pandas ", 14) && (opt || !has_options) && ex &&
          (!opt || opt < ex), "help %s: rc %d, usage/options/example:\n%s", cmd, rc, out);
    if (!ex) return;
    snprintf(want, sizeof want, "  pandas %s", cmd);
    int own = 0, other = 0;
    for (const char *l = strchr(ex + 1, '\n') + 1; *l; l = strchr(l, '\n') + 1) {
        if (!strncmp(l, want, strlen(want))) own++;
        else if (strncmp(l, "      ", 6)) other++;
        if (!strchr(l, '\n')) break;
    }
    CHECK(t, own >= 1 && other == 0, "help %s: the example section has %d own commands and %d "
          "other lines:\n%s", cmd, own, other, ex);
}

PN_TEST(cli, help_and_usage_errors) {
    if (!getenv("PN_PANDAS")) {
        pn_test_skip(t, "PN_PANDAS not set (make test sets it)");
        return;
    }
    static const char *const cmds[] = {"synth", "import", "prepare", "train", "eval", "deform",
        "interp", "partial", "mix", "transfer", "stats", "mask", "render", "serve", "info mesh",
        "info dataset", "info ops"};
    for (size_t k = 0; k < sizeof cmds / sizeof *cmds; k++) check_help(t, cmds[k], 1);
    check_help(t, "info", 0);
    char out[65536];
    /* defaults are printed from the table */
    int rc = pandas(t, "interp --help", out, sizeof out);
    CHECK(t, rc == 0 && strstr(out, "--steps N") && strstr(out, "(default 10)") &&
          strstr(out, "(default majority)"), "interp --help shows its defaults:\n%s", out);
    /* bad usage: exit 2, one line, the closest option named */
    struct { const char *args, *msg; } bad[] = {
        {"partial --stesp 3", "unknown option '--stesp' (did you mean --steps?)"},
        {"mask --mesh x.ply --out m.npy --sphere-at 0,1 --vertexmask", "did you mean --vertex-mask?"},
        {"deform --model", "--model needs a value"},
        {"stats --model m --source x --out o --modes many p.ply", "--modes: 'many' is not an integer"},
        {"render x.ply --out a.png --colormap jet", "'jet' is not viridis, magma, gray or grey"},
        {"render x.ply --out a.png --up w", "--up: 'w' is not x, y, z"},
        {"mask --mesh x.ply --out m.npy --all --color red", "--color: 'red' is not a colour"},
        {"deform --source x.ply --target y.ply", "--model and --out are required"},
        {"synth cube --out d", "unknown shape 'cube'"},
        {"info mesh", "FILE... is required"},
        {"prepare --k 4 d", "did you mean --k-eig?"},
        {"import coma a b --out o", "import coma needs one SRC"},
        {"import coma src --out o --first 3", "unknown option '--first'"},
        {"eval --model m --data d --split dev", "'dev' is not train, val, test or all"},
        {"train --data d --out m --no-such", "unknown option '--no-such'"},
        {"defrom --model m", "unknown command 'defrom' (did you mean deform?)"},
        {"info meshes x.ply", "unknown topic 'meshes'"},
    };
    for (size_t k = 0; k < sizeof bad / sizeof *bad; k++) {
        rc = pandas(t, bad[k].args, out, sizeof out);
        int lines = 0;
        for (const char *p = out; *p; p++) lines += *p == '\n';
        CHECK(t, rc == 2 && lines == 1 && strstr(out, bad[k].msg) && strstr(out, "--help')"),
              "'%s': rc %d, want exit 2 and one line with \"%s\":\n%s", bad[k].args, rc,
              bad[k].msg, out);
    }
    /* --opt=value and an old spelling kept as a hidden alias (-k) */
    char dir[1024], args[2000], p[1200];
    snprintf(dir, sizeof dir, "%s", pn_test_tmpdir(t));
    pn_mesh X;
    CHECK_OK(t, pn_icosphere(&X, 1, 1.0));
    snprintf(p, sizeof p, "%s/ico.ply", dir);
    CHECK_OK(t, pn_mesh_write(&X, p, NULL, NULL));
    pn_mesh_free(&X);
    snprintf(args, sizeof args, "info ops %s --k-eig=6 --no-cache --json", p);
    rc = pandas(t, args, out, sizeof out);
    CHECK(t, rc == 0 && strstr(out, "\"K\": 6"), "--k-eig=6 (rc %d):\n%s", rc, out);
    snprintf(args, sizeof args, "info ops %s -k 5 --no-cache --json", p);
    rc = pandas(t, args, out, sizeof out);
    CHECK(t, rc == 0 && strstr(out, "\"K\": 5"), "-k 5 (rc %d):\n%s", rc, out);
    rc = pandas(t, "help", out, sizeof out);
    CHECK(t, rc == 0 && strstr(out, "commands:"), "pandas help: rc %d", rc);
    rc = pandas(t, "help nope", out, sizeof out);
    CHECK(t, rc == 2 && strstr(out, "unknown command 'nope'"), "help nope: rc %d\n%s", rc, out);
}

/* Issue 17: re-importing into a filled --out. */
PN_TEST(cli, import_force) {
    if (!getenv("PN_PANDAS")) {
        pn_test_skip(t, "PN_PANDAS not set (make test sets it)");
        return;
    }
    char dir[1024], p[1400], args[4000], out[65536];
    snprintf(dir, sizeof dir, "%s", pn_test_tmpdir(t));
    pn_mesh X;
    CHECK_OK(t, pn_icosphere(&X, 1, 1.0));
    snprintf(p, sizeof p, "%s/tpl", dir);
    CHECK_OK(t, pn_mkdir_p(p));
    snprintf(p, sizeof p, "%s/tgt", dir);
    CHECK_OK(t, pn_mkdir_p(p));
    const char *files[4] = {"tpl/s1_rest.ply", "tgt/s1_a.ply", "tgt/s1_b.ply", "tgt/s1_c.ply"};
    for (int k = 0; k < 4; k++) {
        X.V[0] += 0.01;
        snprintf(p, sizeof p, "%s/%s", dir, files[k]);
        CHECK_OK(t, pn_mesh_write(&X, p, NULL, NULL));
    }
    pn_mesh_free(&X);
    snprintf(args, sizeof args, "import flat %s/tpl %s/tgt --out %s/ds", dir, dir, dir);
    int rc = pandas(t, args, out, sizeof out);
    CHECK(t, rc == 0 && strstr(out, "3 targets"), "first import (rc %d):\n%s", rc, out);
    /* unrelated files in the output folder */
    snprintf(p, sizeof p, "%s/ds/notes.txt", dir);
    CHECK(t, pn_test_write_file(t, p, "mine\n", 5), "write notes.txt");
    snprintf(p, sizeof p, "%s/ds/poses/README", dir);
    CHECK(t, pn_test_write_file(t, p, "mine\n", 5), "write poses/README");
    rc = pandas(t, args, out, sizeof out);
    CHECK(t, rc == 2 && strstr(out, "is not empty") && strstr(out, "--force"),
          "re-import without --force (rc %d):\n%s", rc, out);
    /* the source loses pose b: --force removes the stale poses/s1_b.ply and nothing else */
    snprintf(p, sizeof p, "%s/tgt/s1_b.ply", dir);
    CHECK(t, remove(p) == 0, "remove %s", p);
    snprintf(args + strlen(args), sizeof args - strlen(args), " --force");
    rc = pandas(t, args, out, sizeof out);
    CHECK(t, rc == 0 && strstr(out, "removed stale poses/s1_b.ply") && strstr(out, "2 targets"),
          "re-import --force (rc %d):\n%s", rc, out);
    const char *kept[4] = {"ds/notes.txt", "ds/poses/README", "ds/poses/s1_a.ply", "ds/dataset.json"};
    for (int k = 0; k < 4; k++) {
        snprintf(p, sizeof p, "%s/%s", dir, kept[k]);
        FILE *f = fopen(p, "rb");
        CHECK(t, f != NULL, "%s should remain", kept[k]);
        if (f) fclose(f);
    }
    snprintf(p, sizeof p, "%s/ds/poses/s1_b.ply", dir);
    FILE *f = fopen(p, "rb");
    CHECK(t, f == NULL, "the stale pose s1_b.ply should be removed");
    if (f) fclose(f);
}

/* `pandas info dataset` checks the manifest's named masks with the editing commands' reader: a
 * 0/1 mask made for another mesh is reported (the old per-data reader took it for {0, 1}). */
PN_TEST(cli, info_dataset_masks) {
    if (!getenv("PN_PANDAS")) {
        pn_test_skip(t, "PN_PANDAS not set (make test sets it)");
        return;
    }
    char dir[1024], args[3000], out[65536], p[1300];
    snprintf(dir, sizeof dir, "%s", pn_test_tmpdir(t));
    snprintf(args, sizeof args, "synth hand --out %s/h --identities 1 --poses 0 --sequences 0 "
             "--vertices 200 --remeshed 0 --quiet && %s info dataset %s/h", dir,
             getenv("PN_PANDAS"), dir);
    int rc = pandas(t, args, out, sizeof out);
    CHECK(t, rc == 0, "synth + info dataset (rc %d):\n%s", rc, out);
    snprintf(p, sizeof p, "%s/h/masks/s01_index.npy", dir);
    uint8_t u[4000] = {0};
    u[1] = 1;
    CHECK_OK(t, pn_npy_write(p, PN_NPY_UINT8, u, 1, (int64_t[]){3999}));
    snprintf(args, sizeof args, "info dataset %s/h", dir);
    rc = pandas(t, args, out, sizeof out);
    CHECK(t, rc == 1 && strstr(out, "s01_index.npy: a 0/1 mask of 3999 entries"),
          "info dataset with a wrong-size mask (rc %d):\n%s", rc, out);
}
