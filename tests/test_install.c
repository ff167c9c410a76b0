/* tests/test_install.c — `make install` into a temporary prefix, used as a packager and a user
 * would use it:
 *   install/prefix  the build flags the installed library and command were compiled with (no
 *                   -march=native unless the suite's MARCH says so: `pandas --version` and the
 *                   compiler's own record in the debug information), no build path in what is
 *                   installed, `PREFIX/bin/pandas deform --model hand` finding the installed
 *                   model (and naming the prefix's folder, no source tree, for a missing one),
 *                   `pandas serve` from the install serving the installed editor page, and the
 *                   placeholder page saying what to do when there is none; `make uninstall`
 *                   removing all of it.
 * The page installed is a stand-in (WEB_BUILD=DIR/web, two small files): the test does not need
 * npm.  Float runner only (it runs the build's command, as api/examples does). */
#include "test_util.h"

#if !PN_REAL_IS_DOUBLE
#include "test_serve_util.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

/* The suite's make variables (OPT, MARCH, SAN, CC as `make test` had them: PN_MAKEVARS), so that
 * `make install` links the build's objects instead of recompiling them with other flags. */
static const char *make_vars(void) {
    return getenv("PN_MAKEVARS") ? getenv("PN_MAKEVARS") : "";
}

/* The largest coordinate difference of two meshes of one vertex count (INFINITY otherwise). */
static double max_diff(pn_test_ctx *t, const char *a, const char *b) {
    pn_mesh A, B;
    double d = INFINITY;
    if (!CHECK(t, pn_mesh_read(&A, a) == PN_OK, "read %s: %s", a, pn_last_error())) return d;
    if (CHECK(t, pn_mesh_read(&B, b) == PN_OK, "read %s: %s", b, pn_last_error())) {
        if (A.nv == B.nv) {
            d = 0;
            for (long i = 0; i < 3L * A.nv; i++) d = fmax(d, fabs(A.V[i] - B.V[i]));
        }
        pn_mesh_free(&B);
    }
    pn_mesh_free(&A);
    return d;
}

/* The "build: ..." line of `BIN --version` into line (n bytes); false when there is none. */
static bool build_line(pn_test_ctx *t, const char *bin, char *line, size_t n) {
    char a[1400], out[4096];
    snprintf(a, sizeof a, "'%s' --version", bin);
    int rc = pn_test_run(t, a, out, sizeof out);
    const char *b = strstr(out, "build: ");
    if (!CHECK(t, rc == 0 && b, "%s --version (rc %d):\n%s", bin, rc, out)) return false;
    size_t k = strcspn(b, "\n");
    snprintf(line, n, "%.*s", (int)k, b);
    return true;
}

/* The flags: the installed command reports the build's flags, without -march unless the suite
 * was built with one; every object of the installed libraries was compiled with the -march a
 * plain `cc -g` records (GCC writes its options into DW_AT_producer; other compilers record
 * none, and then both sides are empty). */
static void check_flags(pn_test_ctx *t, const char *dir) {
    char a[4000], out[8192], got[512], want[512];
    const char *march = getenv("PN_MARCH") ? getenv("PN_MARCH") : "";
    snprintf(a, sizeof a, "%s/prefix/bin/pandas", dir);
    if (!build_line(t, a, got, sizeof got) || !build_line(t, getenv("PN_PANDAS"), want,
                                                          sizeof want)) return;
    CHECK(t, !strcmp(got, want), "installed '%s', build '%s'", got, want);
    if (!march[0]) CHECK(t, !strstr(got, "-march"), "the default build records %s", got);
    snprintf(a, sizeof a, "cd '%s' && echo 'int pn_install_probe;' > probe.c && ${CC:-cc} %s -g "
             "-c probe.c -o probe.o && grep -a -o -- '-march=[A-Za-z0-9_.-]*' probe.o | sort -u "
             "&& echo == && grep -a -h -o -- '-march=[A-Za-z0-9_.-]*' prefix/lib/libpandas.so.* "
             "prefix/lib/libpandas.a prefix/bin/pandas | sort -u", dir, march);
    int rc = pn_test_run(t, a, out, sizeof out);
    const char *sep = strstr(out, "==\n");
    CHECK(t, rc == 0 && sep && (size_t)(sep - out) == strlen(sep + 3) &&
             !strncmp(out, sep + 3, (size_t)(sep - out)),
          "the -march of the installed objects differs from `cc %s -g` (rc %d):\n%s", march, rc,
          out);
}

/* Nothing installed names the source folder (the test's working directory), unless the test
 * folder itself lies in it. */
static void check_no_build_path(pn_test_ctx *t, const char *dir) {
    char root[1024], a[4000], out[4096];
    if (!CHECK(t, getcwd(root, sizeof root) != NULL, "getcwd")) return;
    if (!strncmp(dir, root, strlen(root))) return;   /* TMPDIR inside the checkout */
    snprintf(a, sizeof a, "cd '%s/prefix' && grep -l -a -F '%s' lib/libpandas.so.* lib/libpandas.a "
             "bin/pandas; echo checked", dir, root);
    int rc = pn_test_run(t, a, out, sizeof out);
    CHECK(t, rc == 0 && !strncmp(out, "checked", 7), "installed files name %s:\n%s", root, out);
}

/* `--model hand` from the installed command: found in PREFIX/share/pandas/models (deform of its
 * template into itself returns it: the shipped models have the exact zero code); a missing name
 * lists the prefix's folder and no source tree. */
static void check_model(pn_test_ctx *t, const char *dir) {
    char a[4000], out[8192], f1[1200], f2[1200];
    snprintf(f2, sizeof f2, "%s/prefix/share/pandas/models/hand_template.ply", dir);
    snprintf(a, sizeof a, "cd '%s' && env -u PANDAS_MODELS prefix/bin/pandas deform --model hand "
             "--source prefix/share/pandas/models/hand_template.ply --target "
             "prefix/share/pandas/models/hand_template.ply --cache cache --out deformed --quiet",
             dir);
    int rc = pn_test_run(t, a, out, sizeof out);
    if (CHECK(t, rc == 0, "installed deform --model hand (rc %d):\n%s", rc, out)) {
        snprintf(f1, sizeof f1, "%s/deformed/deform_000.ply", dir);
        double d = max_diff(t, f1, f2);
        CHECK(t, d <= 1e-9, "deform of the hand template into itself moved it by %g", d);
    }
    snprintf(a, sizeof a, "cd '%s' && env -u PANDAS_MODELS prefix/bin/pandas deform --model "
             "no_such_model --source %s --target %s --out nope --quiet", dir, f2, f2);
    rc = pn_test_run(t, a, out, sizeof out);
    snprintf(f1, sizeof f1, "%s/prefix/share/pandas/models", dir);
    CHECK(t, rc != 0 && strstr(out, f1) && strstr(out, "(no source tree)"),
          "a missing model from the install (rc %d):\n%s", rc, out);
}

/* Starts BIN serve on a free port with the installed hand model, GETs "/" into body (n bytes),
 * stops the server.  False when it did not answer (checked). */
static bool serve_page(pn_test_ctx *t, const char *dir, const char *bin, char *body, size_t n) {
    char a[4000], out[4096], log[1200];
    snprintf(log, sizeof log, "%s/serve.out", dir);
    unlink(log);
    snprintf(a, sizeof a, "cd '%s' && (env -u PANDAS_WEB_ASSETS '%s' serve --model hand --source "
             "prefix/share/pandas/models/hand_template.ply --port 0 --quiet --cache cache "
             "> serve.out 2>&1 & echo $! > serve.pid)", dir, bin);
    if (!CHECK(t, pn_test_run(t, a, out, sizeof out) == 0, "start %s serve:\n%s", bin, out))
        return false;
    int port = 0;
    char token[128] = "";
    for (int i = 0; i < 600 && !port; i++) {   /* up to 60 s (sanitizer builds) */
        FILE *f = fopen(log, "r");
        char line[512];
        while (f && fgets(line, sizeof line, f))
            if (sscanf(line, "pandas serve: open http://127.0.0.1:%d/?token=%127s", &port,
                       token) >= 1) break;
        if (f) fclose(f);
        struct timespec ts = {0, 100000000};
        if (!port) nanosleep(&ts, NULL);
    }
    http_reply r = {0};
    if (port) {
        serve_test_token(token);
        http(port, "GET", "/", NULL, NULL, 0, &r);
        serve_test_token(NULL);
    }
    snprintf(a, sizeof a, "cd '%s' && kill $(cat serve.pid); cat serve.out", dir);
    pn_test_run(t, a, out, sizeof out);
    bool ok = CHECK(t, port && r.status == 200 && r.body, "%s serve: port %d, GET / %d:\n%s", bin,
                    port, r.status, out);
    snprintf(body, n, "%s", ok ? (char *)r.body : "");
    reply_free(&r);
    return ok;
}

/* The installed command serves the installed page; a copy of it with no page beside it serves
 * the placeholder, which says what to do. */
static void check_serve(pn_test_ctx *t, const char *dir) {
    char bin[1200], a[4000], out[4096], body[8192];
    snprintf(bin, sizeof bin, "%s/prefix/bin/pandas", dir);
    if (serve_page(t, dir, bin, body, sizeof body))
        CHECK(t, strstr(body, "install test page 7f3a") != NULL, "the installed serve sent:\n%s",
              body);
    snprintf(a, sizeof a, "mkdir -p '%s/lone' && cp '%s' '%s/lone/pandas'", dir, bin, dir);
    if (!CHECK(t, pn_test_run(t, a, out, sizeof out) == 0, "copy:\n%s", out)) return;
    snprintf(bin, sizeof bin, "%s/lone/pandas", dir);
    if (serve_page(t, dir, bin, body, sizeof body))
        CHECK(t, strstr(body, "make web") && strstr(body, "make install") &&
                 !strstr(body, "install test page"), "the placeholder page:\n%s", body);
}

PN_TEST(install, prefix) {
    if (!getenv("PN_PANDAS") || !getenv("PN_BUILD")) {
        pn_test_skip(t, "PN_PANDAS/PN_BUILD not set (make test sets them)");
        return;
    }
    char dir[1024], a[8000], out[16384];
    snprintf(dir, sizeof dir, "%s", pn_test_tmpdir(t));
    snprintf(a, sizeof a, "cd '%s' && mkdir -p web && printf '<!doctype html><title>install "
             "test page 7f3a</title>\\n' > web/index.html && echo '/* app */' > web/app.js", dir);
    if (!CHECK(t, pn_test_run(t, a, out, sizeof out) == 0, "page:\n%s", out)) return;
    snprintf(a, sizeof a, "env -u MAKEFLAGS -u MFLAGS -u MAKELEVEL make -s --no-print-directory "
             "install BUILD='%s' PREFIX='%s/prefix' WEB_BUILD='%s/web' %s && ls '%s/prefix/share/"
             "pandas/models' '%s/prefix/share/pandas/web'", getenv("PN_BUILD"), dir, dir,
             make_vars(), dir, dir);
    int rc = pn_test_run(t, a, out, sizeof out);
    if (!CHECK(t, rc == 0 && strstr(out, "hand.safetensors") && strstr(out, "hand_template.ply") &&
                      strstr(out, "body.safetensors") && strstr(out, "README.md") &&
                      strstr(out, "app.js"), "make install (rc %d):\n%s", rc, out)) return;
    check_flags(t, dir);
    check_no_build_path(t, dir);
    check_model(t, dir);
    check_serve(t, dir);
    snprintf(a, sizeof a, "env -u MAKEFLAGS -u MFLAGS -u MAKELEVEL make -s --no-print-directory "
             "uninstall BUILD='%s' PREFIX='%s/prefix' && find '%s/prefix' -type f",
             getenv("PN_BUILD"), dir, dir);
    rc = pn_test_run(t, a, out, sizeof out);
    CHECK(t, rc == 0 && !out[0], "uninstall left (rc %d):\n%s", rc, out);
}

#endif /* !PN_REAL_IS_DOUBLE */
