/* tests/test_util.h — the test framework: registration, checks, tolerances, fixtures paths.
 *
 *   PN_TEST(mesh, ply_roundtrip) { ... CHECK(t, x == 3, "x is %d", x); ... }
 *
 * registers the test "mesh/ply_roundtrip" (a constructor adds it to the runner's table, so test
 * files need no central list).  Tests that only make sense in the double-precision network build
 * (finite-difference gradient checks) use PN_TEST_F64 inside `#if PN_REAL_IS_DOUBLE`; the f64
 * runner (build/pn_tests_f64) runs only those, the float runner all the others.
 *
 * Every test must make at least one check (a test that checks nothing fails) and must free what it
 * allocated (the runner fails a test whose pn_alloc_live() count changed).  Each check that
 * compares numbers records the worst error, which the runner prints beside the test name.
 */
#ifndef PN_TESTS_TEST_UTIL_H
#define PN_TESTS_TEST_UTIL_H

#include "core/pn.h"

#include <stdbool.h>
#include <stdio.h>

typedef struct pn_test_ctx {
    const char *name;
    long   checks;
    long   failures;
    double worst;          /* worst relative/absolute error seen by check_close & co. */
    char   worst_what[96];
    int    skipped;
    char   skip_reason[160];
} pn_test_ctx;

typedef void (*pn_test_fn)(pn_test_ctx *t);
void pn_test_register(const char *name, pn_test_fn fn, int f64_only);

#define PN_TEST_DEFINE_(group, name, f64)                                                     \
    static void test_##group##_##name(pn_test_ctx *t);                                        \
    __attribute__((constructor)) static void register_##group##_##name(void) {                \
        pn_test_register(#group "/" #name, test_##group##_##name, f64);                       \
    }                                                                                         \
    static void test_##group##_##name(pn_test_ctx *t)
#define PN_TEST(group, name)     PN_TEST_DEFINE_(group, name, 0)
#define PN_TEST_F64(group, name) PN_TEST_DEFINE_(group, name, 1)

/* Records a check; on failure prints file:line and the formatted message.  Returns cond. */
bool pn_check_at(pn_test_ctx *t, bool cond, const char *file, int line, const char *fmt, ...)
    PN_PRINTF(5, 6);
#define CHECK(t, cond, ...) pn_check_at((t), (cond), __FILE__, __LINE__, __VA_ARGS__)

/* The expression must return PN_OK; otherwise the check fails and prints pn_last_error(). */
#define CHECK_OK(t, expr)                                                                     \
    do {                                                                                      \
        pn_status s_ = (expr);                                                                \
        pn_check_at((t), s_ == PN_OK, __FILE__, __LINE__, "%s -> %s: %s", #expr,              \
                    pn_status_str(s_), pn_last_error());                                      \
    } while (0)

/* The expression must fail with status `want` and a message containing `needle` (NULL: any). */
#define CHECK_FAILS(t, expr, want, needle)                                                    \
    pn_check_fails_at((t), (expr), (want), (needle), #expr, __FILE__, __LINE__)
bool pn_check_fails_at(pn_test_ctx *t, pn_status got, pn_status want, const char *needle,
                       const char *expr, const char *file, int line);

/* Element-wise |got - want| <= atol + rtol*|want|.  Prints max abs/rel error, the first failing
 * index and a few values side by side.  Records the worst error (max abs err / (atol + rtol*|w|),
 * i.e. 1.0 means "at tolerance") in t. */
#define check_close(t, what, got, want, n, rtol, atol)                                        \
    pn_check_close_at((t), (what), (got), (want), (n), (rtol), (atol), __FILE__, __LINE__)
bool pn_check_close_at(pn_test_ctx *t, const char *what, const double *got, const double *want,
                       long n, double rtol, double atol, const char *file, int line);
#define check_close_f(t, what, got, want, n, rtol, atol)                                      \
    pn_check_close_f_at((t), (what), (got), (want), (n), (rtol), (atol), __FILE__, __LINE__)
bool pn_check_close_f_at(pn_test_ctx *t, const char *what, const float *got, const float *want,
                         long n, double rtol, double atol, const char *file, int line);

/* Normalised mean squared error sum (g-w)^2 / sum w^2 must be <= tol (ggml's NMSE). */
#define check_nmse(t, what, got, want, n, tol)                                                \
    pn_check_nmse_at((t), (what), (got), (want), (n), (tol), __FILE__, __LINE__)
bool pn_check_nmse_at(pn_test_ctx *t, const char *what, const double *got, const double *want,
                      long n, double tol, const char *file, int line);

/* Records a measured error (for display), without checking it. */
void pn_test_note_error(pn_test_ctx *t, const char *what, double err);

/* Marks the test skipped (e.g. ../shared/data absent); the caller should return right after. */
void pn_test_skip(pn_test_ctx *t, const char *fmt, ...) PN_PRINTF(2, 3);

/* Path of a file in the shared data folder: $PN_SHARED_DATA/rel, default "../shared/data/rel"
 * relative to the repository root (tests run from the root).  Returns NULL (and skips the test)
 * when the file does not exist.  The string lives until the next call on this thread. */
const char *pn_test_shared_data(pn_test_ctx *t, const char *rel);

/* A fresh empty folder for this test's files (removed after a passing test).  Lives until the
 * test ends.  Paths inside it: pn_test_tmp_path(t, "x.ply") (a ring of 8 static buffers: the
 * result stays valid for the next 7 calls; copy it to keep it longer). */
const char *pn_test_tmpdir(pn_test_ctx *t);
const char *pn_test_tmp_path(pn_test_ctx *t, const char *name);

/* Runs a shell command line with PANDAS_QUIET=1, stdout and stderr captured into out (n bytes,
 * NUL-terminated); returns the command's exit status (-1 when it could not run). */
int pn_test_run(pn_test_ctx *t, const char *line, char *out, size_t n);

/* Writes bytes to a file (for fixtures built in tests); returns false (and fails) on error. */
bool pn_test_write_file(pn_test_ctx *t, const char *path, const void *data, size_t n);

#endif
