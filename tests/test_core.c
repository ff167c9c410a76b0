/* tests/test_core.c — errors, counted allocation and failure injection, RNG, atomic files, CSR. */
#include "test_util.h"
#include "core/fileio.h"
#include "core/rng.h"
#include "geom/primitives.h"
#include "mesh/mesh.h"
#include "linalg/sparse.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

PN_TEST(core, error_message_and_prefix) {
    pn_status s = PN_FAIL(PN_ERR_FORMAT, "face %d: index %d out of range", 12, 907);
    CHECK(t, s == PN_ERR_FORMAT, "PN_FAIL returns its status");
    CHECK(t, !strcmp(pn_last_error(), "face 12: index 907 out of range"), "message '%s'",
          pn_last_error());
    CHECK(t, strstr(pn_last_error_where(), "test_core.c:") != NULL, "where '%s'",
          pn_last_error_where());
    pn_error_prefix("%s: ", "mesh.ply");
    CHECK(t, !strcmp(pn_last_error(), "mesh.ply: face 12: index 907 out of range"), "prefixed '%s'",
          pn_last_error());
    char big[3000];
    memset(big, 'x', sizeof big - 1);
    big[sizeof big - 1] = 0;
    pn_error_prefix("%s", big);   /* longer than the buffer: truncated, still terminated */
    CHECK(t, strlen(pn_last_error()) < 2048 && pn_last_error()[0] == 'x', "long prefix truncated");
    CHECK(t, strcmp(pn_status_str(PN_ERR_NUMERIC), "numerical failure") == 0, "status names");
}

/* A parameter named with PN_PARAM: the message reads it plainly; the marked message keeps it for
 * a front end (through prefixes too), and the command line prints it as its flag. */
PN_TEST(core, error_names_parameters) {
    PN_FAIL(PN_ERR_INVALID, PN_PARAM("loss_scale") " %g must be > 0 (see " PN_PARAM("lr") ")", -1.0);
    pn_error_prefix(PN_PARAM("resume") ": %s: ", "m.state");
    CHECK(t, !strcmp(pn_last_error(), "resume: m.state: loss_scale -1 must be > 0 (see lr)"),
          "plain '%s'", pn_last_error());
    CHECK(t, !strcmp(pn_last_error_marked(),
                     "\036resume\037: m.state: \036loss_scale\037 -1 must be > 0 (see \036lr\037)"),
          "marked '%s'", pn_last_error_marked());
    pn_error_clear();
    CHECK(t, !pn_last_error()[0] && !pn_last_error_marked()[0], "cleared");
    if (!getenv("PN_PANDAS")) return;
    /* the library's message through the command's cli_fail: pn_model_resolve names "model" */
    pn_mesh m;
    const char *src = pn_test_tmp_path(t, "src.ply");
    CHECK_OK(t, pn_icosphere(&m, 1, 1.0));
    CHECK_OK(t, pn_mesh_write(&m, src, NULL, NULL));
    pn_mesh_free(&m);
    char cmd[4200], out[4096];
    snprintf(cmd, sizeof cmd, "%s serve --model no-such-model-name --source %s --port 0 2>&1",
             getenv("PN_PANDAS"), src);
    int rc = pn_test_run(t, cmd, out, sizeof out);
    CHECK(t, rc == 1 && strstr(out, "pandas: --model no-such-model-name: no such file") &&
             !strchr(out, '\036') && !strchr(out, '\037'),
          "the flag, no marks (rc %d):\n%s", rc, out);
}

PN_TEST(core, alloc_counts_and_injection) {
    long live = pn_alloc_live();
    void *a = pn_malloc(10), *b = pn_calloc(3, 4), *c = pn_malloc(0);
    CHECK(t, a && b && c, "allocations succeed");
    CHECK(t, pn_alloc_live() == live + 3, "3 live blocks, got %ld", pn_alloc_live() - live);
    pn_alloc_fail_after(2);
    void *d = pn_malloc(8);
    void *e = pn_malloc(8);
    void *f = pn_malloc(8);
    CHECK(t, d && !e && f, "second allocation after arming fails (d=%p e=%p f=%p)", d, e, f);
    CHECK(t, strstr(pn_last_error(), "out of memory") != NULL, "message '%s'", pn_last_error());
    CHECK(t, pn_malloc_array(SIZE_MAX / 2, 4) == NULL, "overflowing array size refused");
    pn_free(a); pn_free(b); pn_free(c); pn_free(d); pn_free(f);
    pn_free(NULL);
    CHECK(t, pn_alloc_live() == live, "all freed");
}

PN_TEST(core, rng_stream_is_xoshiro256ss) {
    /* Values from an independent Python implementation of splitmix64 + xoshiro256**, seed 42. */
    const uint64_t want[5] = {0x15780b2e0c2ec716ull, 0x6104d9866d113a7eull, 0xae17533239e499a1ull,
                              0xecb8ad4703b360a1ull, 0xfde6dc7fe2ec5e64ull};
    pn_rng r;
    pn_rng_init(&r, 42);
    for (int i = 0; i < 5; i++) {
        uint64_t x = pn_rng_u64(&r);
        CHECK(t, x == want[i], "output %d: %016llx, want %016llx", i, (unsigned long long)x,
              (unsigned long long)want[i]);
    }
    /* moments of uniform and normal draws, and the range of below() */
    pn_rng_init(&r, 7);
    double su = 0, sn = 0, sn2 = 0;
    int n = 200000, hist[7] = {0};
    for (int i = 0; i < n; i++) {
        double u = pn_rng_uniform(&r);
        CHECK(t, u >= 0 && u < 1, "uniform in [0,1): %g", u);
        su += u;
        double g = pn_rng_normal(&r);
        sn += g;
        sn2 += g * g;
        hist[pn_rng_below(&r, 7)]++;
    }
    pn_test_note_error(t, "uniform mean - 1/2", fabs(su / n - 0.5));
    CHECK(t, fabs(su / n - 0.5) < 0.005, "uniform mean %g", su / n);
    CHECK(t, fabs(sn / n) < 0.01 && fabs(sn2 / n - 1) < 0.02, "normal mean %g var %g", sn / n,
          sn2 / n);
    for (int k = 0; k < 7; k++)
        CHECK(t, fabs(hist[k] / (double)n - 1.0 / 7) < 0.005, "below(7) bucket %d: %d", k, hist[k]);
    int a[10];
    for (int i = 0; i < 10; i++) a[i] = i;
    pn_rng_shuffle_int(&r, a, 10);
    int seen = 0;
    for (int i = 0; i < 10; i++) seen |= 1 << a[i];
    CHECK(t, seen == 0x3ff, "shuffle is a permutation");
}

PN_TEST(core, atomic_file_replaces_whole_or_nothing) {
    const char *path = pn_test_tmp_path(t, "out.txt");
    CHECK(t, pn_test_write_file(t, path, "old contents", 12), "seed file");
    pn_atomic_file a;
    CHECK_OK(t, pn_atomic_open(&a, path));
    fputs("new", a.f);
    /* before commit the destination is untouched */
    unsigned char *d;
    size_t n;
    CHECK_OK(t, pn_read_file(path, 1000, &d, &n));
    CHECK(t, n == 12 && !memcmp(d, "old contents", 12), "old file intact before commit");
    pn_free(d);
    CHECK_OK(t, pn_atomic_commit(&a));
    CHECK_OK(t, pn_read_file(path, 1000, &d, &n));
    CHECK(t, n == 3 && !memcmp(d, "new", 3), "new file after commit");
    pn_free(d);
    /* abort leaves the old file and no temporary */
    CHECK_OK(t, pn_atomic_open(&a, path));
    fputs("partial", a.f);
    char tmp[1400];
    snprintf(tmp, sizeof tmp, "%s", a.tmp);
    pn_atomic_abort(&a);
    CHECK(t, access(tmp, F_OK) != 0, "temporary removed on abort");
    CHECK_OK(t, pn_read_file(path, 1000, &d, &n));
    CHECK(t, n == 3, "abort keeps the previous file");
    pn_free(d);
    CHECK_FAILS(t, pn_atomic_open(&a, pn_test_tmp_path(t, "no/such/dir/x")), PN_ERR_IO,
                "cannot create");
    CHECK_FAILS(t, pn_read_file(path, 2, &d, &n), PN_ERR_FORMAT, "over the limit");
    CHECK_FAILS(t, pn_read_file(pn_test_tmp_path(t, "missing"), 10, &d, &n), PN_ERR_IO,
                "cannot open");
    CHECK_OK(t, pn_mkdir_p(pn_test_tmp_path(t, "a/b/c")));
    CHECK_OK(t, pn_mkdir_p(pn_test_tmp_path(t, "a/b/c")));
    rmdir(pn_test_tmp_path(t, "a/b/c"));
    rmdir(pn_test_tmp_path(t, "a/b"));
    rmdir(pn_test_tmp_path(t, "a"));
}

PN_TEST(linalg, csr_triplets_transpose_products) {
    /* A = [1 0 2; 0 3 0] with the (0,2) entry given as 0.5 + 1.5 (duplicates are summed) */
    int ri[] = {0, 1, 0, 0}, ci[] = {2, 1, 0, 2};
    double v[] = {0.5, 3, 1, 1.5};
    pn_csr A, At;
    CHECK_OK(t, pn_csr_from_triplets(&A, 2, 3, 4, ri, ci, v));
    CHECK(t, A.nnz == 3 && A.rowptr[1] == 2 && A.col[0] == 0 && A.col[1] == 2, "structure");
    CHECK(t, pn_csr_get(&A, 0, 2) == 2.0 && pn_csr_get(&A, 1, 0) == 0.0, "values");
    double x[3] = {1, 2, 3}, y[2], want_y[2] = {7, 6};
    pn_csr_matvec(&A, x, y);
    check_close(t, "A x", y, want_y, 2, 0, 0);
    double z[3], want_z[3] = {1, 6, 2};
    double w[2] = {1, 2};
    pn_csr_matvec_t(&A, w, z);
    check_close(t, "A^T w", z, want_z, 3, 0, 0);
    CHECK_OK(t, pn_csr_transpose(&At, &A));
    double z2[3];
    pn_csr_matvec(&At, w, z2);
    check_close(t, "(A^T) w", z2, want_z, 3, 0, 0);
    double X[6] = {1, 10, 2, 20, 3, 30}, Y[4], want_Y[4] = {7, 70, 6, 60};
    pn_csr_matmat(&A, X, Y, 2);
    check_close(t, "A X", Y, want_Y, 4, 0, 0);
    pn_csr_free(&A);
    pn_csr_free(&At);
    pn_csr_free(&At);   /* idempotent */
}

#include "core/progress.h"

static void read_back(FILE *f, char *buf, size_t n) {
    fflush(f);
    rewind(f);
    size_t k = fread(buf, 1, n - 1, f);
    buf[k] = 0;
}

PN_TEST(core, progress_lines_and_bar) {
    char buf[4096];
    pn_progress p;
    /* not a terminal: a plain line only when PN_PROGRESS_LINE_SECONDS have passed, and at the end */
    FILE *f = tmpfile();
    if (!CHECK(t, f != NULL, "tmpfile")) return;
    pn_progress_init(&p, "train", 100);
    p.out = f;
    p.tty = 0;
    p.quiet = 0;
    pn_progress_update(&p, 10, NULL);             /* too soon: nothing */
    p.t_last -= PN_PROGRESS_LINE_SECONDS + 1;
    p.t_start -= 10;                              /* 10 items in ~10 s: 1/s, 90 s left */
    pn_progress_update(&p, 10, "loss 0.5");
    pn_progress_finish(&p, NULL);
    read_back(f, buf, sizeof buf);
    fclose(f);
    CHECK(t, strstr(buf, "train: 10/100") && strstr(buf, "ETA 1m") && strstr(buf, "loss 0.5"),
          "plain line with count, ETA and extra: %s", buf);
    int lines = 0;
    for (char *c = buf; *c; c++) lines += *c == '\n';
    CHECK(t, lines == 2 && !strchr(buf, '\r'), "two plain lines, no carriage return: %s", buf);
    /* terminal: a self-overwriting bar */
    f = tmpfile();
    if (!CHECK(t, f != NULL, "tmpfile")) return;
    pn_progress_init(&p, "prepare", 4);
    p.out = f;
    p.tty = 1;
    p.quiet = 0;
    p.t_last -= 1;
    pn_progress_update(&p, 2, NULL);
    pn_progress_finish(&p, NULL);
    read_back(f, buf, sizeof buf);
    fclose(f);
    CHECK(t, buf[0] == '\r' && strstr(buf, "[###############---------------] 2/4"),
          "bar half full: %s", buf);
}

PN_TEST(core, reserve_grows_and_keeps_contents) {
    int *a = NULL;
    long cap = 0;
    CHECK_OK(t, pn_reserve((void **)&a, &cap, 10, sizeof *a));
    CHECK(t, a && cap == 1024, "first capacity %ld", cap);
    for (int i = 0; i < 1024; i++) a[i] = i;
    CHECK_OK(t, pn_reserve((void **)&a, &cap, 1025, sizeof *a));
    CHECK(t, cap == 2048 && a[1023] == 1023 && a[0] == 0, "doubled to %ld, contents kept", cap);
    pn_alloc_fail_after(1);
    int *keep = a;
    CHECK_FAILS(t, pn_reserve((void **)&a, &cap, 5000, sizeof *a), PN_ERR_NOMEM, "out of memory");
    CHECK(t, a == keep && cap == 2048, "unchanged on failure");
    pn_free(a);
}
