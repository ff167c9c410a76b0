/* tests/test_main.c — the one test runner.
 *
 *   build/pn_tests [PREFIX...] [--list]
 *
 * runs every registered test whose name starts with one of the prefixes (all when none), prints
 * one line per test with its worst error, and ends with "N passed, N failed[, N skipped]".  The
 * exit status is non-zero when any test failed.  A test fails when a check fails, when it made
 * no check at all, or when it leaked pn_malloc blocks.  The f64 build (build/pn_tests_f64) runs
 * only the tests registered with PN_TEST_F64.
 */
#include "test_util.h"
#include "core/fileio.h"

#include <dirent.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

typedef struct { const char *name; pn_test_fn fn; int f64; } entry;

static entry *registry;
static int n_registry, cap_registry;

void pn_test_register(const char *name, pn_test_fn fn, int f64_only) {
    if (n_registry == cap_registry) {
        cap_registry = cap_registry ? 2 * cap_registry : 64;
        registry = realloc(registry, (size_t)cap_registry * sizeof *registry);
        if (!registry) { perror("pn_tests"); exit(2); }
    }
    registry[n_registry++] = (entry){name, fn, f64_only};
}

static int by_name(const void *a, const void *b) {
    return strcmp(((const entry *)a)->name, ((const entry *)b)->name);
}

/* ---- checks ------------------------------------------------------------------------------- */

static void print_fail_header(pn_test_ctx *t, const char *file, int line) {
    printf("    FAIL %s:%d (%s): ", file, line, t->name);
}

bool pn_check_at(pn_test_ctx *t, bool cond, const char *file, int line, const char *fmt, ...) {
    t->checks++;
    if (cond) return true;
    t->failures++;
    if (t->failures > 20) return false;   /* keep the log readable */
    print_fail_header(t, file, line);
    va_list ap;
    va_start(ap, fmt);
    vprintf(fmt, ap);
    va_end(ap);
    putchar('\n');
    return false;
}

bool pn_check_fails_at(pn_test_ctx *t, pn_status got, pn_status want, const char *needle,
                       const char *expr, const char *file, int line) {
    if (got == PN_OK)
        return pn_check_at(t, false, file, line, "%s succeeded; expected %s", expr,
                           pn_status_str(want));
    if (got != want)
        return pn_check_at(t, false, file, line, "%s -> %s (%s); expected %s", expr,
                           pn_status_str(got), pn_last_error(), pn_status_str(want));
    if (needle && !strstr(pn_last_error(), needle))
        return pn_check_at(t, false, file, line, "%s: message \"%s\" lacks \"%s\"", expr,
                           pn_last_error(), needle);
    return pn_check_at(t, true, file, line, "ok");
}

void pn_test_note_error(pn_test_ctx *t, const char *what, double err) {
    if (!(err <= t->worst)) {   /* also takes NaN */
        t->worst = err;
        snprintf(t->worst_what, sizeof t->worst_what, "%s", what);
    }
}

typedef double (*getter)(const void *, long);
static double get_d(const void *p, long i) { return ((const double *)p)[i]; }
static double get_f(const void *p, long i) { return ((const float *)p)[i]; }

static bool close_generic(pn_test_ctx *t, const char *what, const void *got, const void *want,
                          getter get, long n, double rtol, double atol, const char *file,
                          int line) {
    double max_abs = 0, max_rel = 0, worst_ratio = 0;
    long first_bad = -1, nbad = 0;
    for (long i = 0; i < n; i++) {
        double g = get(got, i), w = get(want, i), d = fabs(g - w);
        double tol = atol + rtol * fabs(w);
        double ratio = tol > 0 ? d / tol : (d > 0 ? INFINITY : 0);
        if (isnan(g) != isnan(w) || (!isnan(g) && isinf(g) && g != w)) ratio = INFINITY;
        if (d > max_abs || isnan(d)) max_abs = d;
        if (w != 0 && d / fabs(w) > max_rel) max_rel = d / fabs(w);
        if (ratio > worst_ratio || isnan(ratio)) worst_ratio = ratio;
        if (!(ratio <= 1.0) && !(isnan(g) && isnan(w))) {
            if (first_bad < 0) first_bad = i;
            nbad++;
        }
    }
    char buf[96];
    snprintf(buf, sizeof buf, "%s (abs %.2e, rel %.2e)", what, max_abs, max_rel);
    pn_test_note_error(t, buf, worst_ratio);
    if (nbad == 0) return pn_check_at(t, true, file, line, "ok");
    pn_check_at(t, false, file, line,
                "%s: %ld of %ld values out of tolerance (rtol %.1e, atol %.1e); max abs %.3e, "
                "max rel %.3e; first bad index %ld",
                what, nbad, n, rtol, atol, max_abs, max_rel, first_bad);
    if (t->failures <= 20) {
        long lo = first_bad > 2 ? first_bad - 2 : 0;
        for (long i = lo; i < n && i < lo + 6; i++)
            printf("      [%ld] got % .10e  want % .10e%s\n", i, get(got, i), get(want, i),
                   i == first_bad ? "   <--" : "");
    }
    return false;
}

bool pn_check_close_at(pn_test_ctx *t, const char *what, const double *got, const double *want,
                       long n, double rtol, double atol, const char *file, int line) {
    return close_generic(t, what, got, want, get_d, n, rtol, atol, file, line);
}

bool pn_check_close_f_at(pn_test_ctx *t, const char *what, const float *got, const float *want,
                         long n, double rtol, double atol, const char *file, int line) {
    return close_generic(t, what, got, want, get_f, n, rtol, atol, file, line);
}

bool pn_check_nmse_at(pn_test_ctx *t, const char *what, const double *got, const double *want,
                      long n, double tol, const char *file, int line) {
    double num = 0, den = 0;
    for (long i = 0; i < n; i++) {
        num += (got[i] - want[i]) * (got[i] - want[i]);
        den += want[i] * want[i];
    }
    double nmse = den > 0 ? num / den : num;
    char buf[96];
    snprintf(buf, sizeof buf, "%s nmse", what);
    pn_test_note_error(t, buf, nmse);
    return pn_check_at(t, nmse <= tol, file, line, "%s: NMSE %.3e > %.1e", what, nmse, tol);
}

void pn_test_skip(pn_test_ctx *t, const char *fmt, ...) {
    t->skipped = 1;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(t->skip_reason, sizeof t->skip_reason, fmt, ap);
    va_end(ap);
}

const char *pn_test_shared_data(pn_test_ctx *t, const char *rel) {
    static _Thread_local char buf[4096];
    const char *root = getenv("PN_SHARED_DATA");
    snprintf(buf, sizeof buf, "%s/%s", root ? root : "../shared/data", rel);
    if (access(buf, R_OK) != 0) {
        pn_test_skip(t, "shared data not found: %s (set PN_SHARED_DATA)", buf);
        return NULL;
    }
    return buf;
}

/* ---- temporary folders -------------------------------------------------------------------- */

static char tmp_root[1024];
static char tmp_dir[1400];

static void remove_tree(const char *path) {
    DIR *d = opendir(path);
    if (d) {
        struct dirent *e;
        while ((e = readdir(d))) {
            if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, "..")) continue;
            char sub[2048];
            snprintf(sub, sizeof sub, "%s/%s", path, e->d_name);
            struct stat st;
            if (lstat(sub, &st) == 0 && S_ISDIR(st.st_mode)) remove_tree(sub);
            else remove(sub);
        }
        closedir(d);
    }
    rmdir(path);
}

const char *pn_test_tmpdir(pn_test_ctx *t) {
    if (!tmp_dir[0]) {
        char clean[128];
        snprintf(clean, sizeof clean, "%s", t->name);
        for (char *c = clean; *c; c++) if (*c == '/') *c = '_';
        snprintf(tmp_dir, sizeof tmp_dir, "%s/%s", tmp_root, clean);
        if (pn_mkdir_p(tmp_dir) != PN_OK) {
            fprintf(stderr, "pn_tests: %s\n", pn_last_error());
            exit(2);
        }
    }
    return tmp_dir;
}

const char *pn_test_tmp_path(pn_test_ctx *t, const char *name) {
    static _Thread_local char ring[8][1700];
    static _Thread_local int k;
    char *b = ring[k++ & 7];
    snprintf(b, sizeof ring[0], "%s/%s", pn_test_tmpdir(t), name);
    return b;
}

int pn_test_run(pn_test_ctx *t, const char *line, char *out, size_t n) {
    size_t len = strlen(line) + 64;
    char *cmd = malloc(len);
    if (!CHECK(t, cmd != NULL, "out of memory")) return -1;
    snprintf(cmd, len, "export PANDAS_QUIET=1; (%s) 2>&1; echo \"rc=$?\"", line);
    FILE *p = popen(cmd, "r");
    free(cmd);
    if (!CHECK(t, p != NULL, "popen")) return -1;
    size_t k = fread(out, 1, n - 1, p);
    out[k] = 0;
    pclose(p);
    char *rc = strstr(out, "rc="), *next;
    while (rc && (next = strstr(rc + 3, "rc="))) rc = next;   /* the last one is ours */
    if (rc) *rc = 0;
    return rc ? atoi(rc + 3) : -1;
}

bool pn_test_write_file(pn_test_ctx *t, const char *path, const void *data, size_t n) {
    FILE *f = fopen(path, "wb");
    bool ok = f && fwrite(data, 1, n, f) == n;
    if (f && fclose(f) != 0) ok = false;
    return CHECK(t, ok, "cannot write test file %s", path);
}

/* ---- runner ------------------------------------------------------------------------------- */

int main(int argc, char **argv) {
    int list = 0, nprefix = 0;
    const char **prefixes = calloc((size_t)argc + 1, sizeof *prefixes);
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--list")) list = 1;
        else if (!strcmp(argv[i], "--help") || !strcmp(argv[i], "-h")) {
            printf("usage: %s [PREFIX...] [--list]\n"
                   "Runs the tests whose names start with a PREFIX (all when none).\n"
                   "Environment: PN_SHARED_DATA (default ../shared/data), TMPDIR.\n", argv[0]);
            free(prefixes);
            return 0;
        } else prefixes[nprefix++] = argv[i];
    }
    qsort(registry, (size_t)n_registry, sizeof *registry, by_name);
    const char *tmp = getenv("TMPDIR");
    snprintf(tmp_root, sizeof tmp_root, "%s/pn_tests.%ld", tmp ? tmp : "/tmp", (long)getpid());

    int passed = 0, failed = 0, skipped = 0;
    double t_all = pn_now();
    for (int i = 0; i < n_registry; i++) {
        entry *e = &registry[i];
        if (e->f64 != PN_REAL_IS_DOUBLE) continue;
        int match = nprefix == 0;
        for (int p = 0; p < nprefix && !match; p++)
            match = !strncmp(e->name, prefixes[p], strlen(prefixes[p]));
        if (!match) continue;
        if (list) { puts(e->name); continue; }
        pn_test_ctx ctx = {.name = e->name};
        tmp_dir[0] = 0;
        pn_error_clear();
        long live0 = pn_alloc_live();
        double t0 = pn_now();
        fflush(stdout);
        e->fn(&ctx);
        pn_alloc_fail_after(0);
        double dt = pn_now() - t0;
        long leaked = pn_alloc_live() - live0;
        if (leaked != 0) {
            printf("    FAIL (%s): %ld allocation(s) leaked\n", e->name, leaked);
            ctx.failures++;
        }
        if (ctx.skipped && ctx.failures == 0) {
            printf("skip %-44s %s\n", e->name, ctx.skip_reason);
            skipped++;
            continue;
        }
        if (ctx.checks == 0 && ctx.failures == 0) {
            printf("    FAIL (%s): the test made no check\n", e->name);
            ctx.failures++;
        }
        if (ctx.failures == 0) {
            passed++;
            if (tmp_dir[0]) remove_tree(tmp_dir);
            printf("ok   %-44s %6.2fs  %5ld checks", e->name, dt, ctx.checks);
        } else {
            failed++;
            printf("FAIL %-44s %6.2fs  %5ld checks, %ld failed", e->name, dt, ctx.checks,
                   ctx.failures);
            if (tmp_dir[0]) printf("  (files kept in %s)", tmp_dir);
        }
        if (ctx.worst_what[0]) printf("  worst %.2e: %s", ctx.worst, ctx.worst_what);
        putchar('\n');
    }
    if (!list) {
        rmdir(tmp_root);
        printf("(%.1fs)\n", pn_now() - t_all);
        if (skipped) printf("%d passed, %d failed, %d skipped\n", passed, failed, skipped);
        else printf("%d passed, %d failed\n", passed, failed);
    }
    free(prefixes);
    free(registry);
    return failed ? 1 : 0;
}
