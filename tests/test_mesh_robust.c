/* tests/test_mesh_robust.c — every truncation and a few hundred seeded byte corruptions of small
 * PLY (ascii, binary) and OBJ files end in a valid mesh or a one-line error naming the file; never
 * a crash, a hang or a leak (the suite also runs under ASan/UBSan with `make asan`). */
#include "test_util.h"
#include "core/fileio.h"
#include "core/rng.h"
#include "mesh/mesh.h"

#include <stdlib.h>
#include <string.h>

static const char ascii_ply[] =
    "ply\nformat ascii 1.0\ncomment robustness\nelement vertex 5\nproperty float x\n"
    "property float y\nproperty float z\nproperty uchar red\nproperty uchar green\n"
    "property uchar blue\nelement face 3\nproperty list uchar int vertex_indices\nend_header\n"
    "0 0 0 255 0 0\n1 0 0 0 255 0\n1 1 0 0 0 255\n0 1 0 9 9 9\n0.5 0.5 1 1 2 3\n"
    "3 0 1 4\n3 1 2 4\n4 2 3 0 1\n";
static const char obj_text[] =
    "# robustness\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0.5 0.5 1\nvn 0 0 1\n"
    "f 1//1 2//1 5//1\nf 2/1/1 3/1/1 5/1/1\nf -2 -3 -4 -5\n";

/* Parses data[0..n) (copied into a fresh NUL-terminated block, as pn_read_file gives) and checks
 * the outcome: a mesh that passes validation, or one non-empty line naming the file. */
static void try_parse(pn_test_ctx *t, const char *name, const unsigned char *data, size_t n,
                      long *ok, long *err, const char *what, long k) {
    unsigned char *buf = pn_malloc(n + 1);
    if (!CHECK(t, buf != NULL, "alloc")) return;
    memcpy(buf, data, n);
    buf[n] = 0;
    pn_mesh m;
    pn_status s = pn_mesh_parse(&m, name, buf, n);
    if (s == PN_OK) {
        (*ok)++;
        if (pn_mesh_validate(&m, name) != PN_OK)
            CHECK(t, false, "%s %ld: accepted an invalid mesh: %s", what, k, pn_last_error());
        pn_mesh_free(&m);
    } else {
        (*err)++;
        const char *e = pn_last_error();
        if (!(e[0] && !strchr(e, '\n') && !strncmp(e, name, strlen(name))))
            CHECK(t, false, "%s %ld: bad message \"%s\"", what, k, e);
        if (m.V || m.F || m.nv) CHECK(t, false, "%s %ld: output not zeroed", what, k);
    }
    pn_free(buf);
}

static void torture(pn_test_ctx *t, const char *name, const unsigned char *data, size_t n) {
    long ok = 0, err = 0;
    long failures0 = t->failures;
    for (size_t cut = 0; cut < n; cut++) try_parse(t, name, data, cut, &ok, &err, "truncation", (long)cut);
    pn_rng r;
    pn_rng_init(&r, 1234);
    unsigned char *c = pn_malloc(n);
    if (!CHECK(t, c != NULL, "alloc")) return;
    static const unsigned char nasty[] = {0, 0xff, 0x7f, 0x80, '\n', ' ', '-', '9', 'e', '/'};
    for (long k = 0; k < 300; k++) {
        memcpy(c, data, n);
        int flips = 1 + (int)pn_rng_below(&r, 4);
        for (int j = 0; j < flips; j++) {
            size_t at = (size_t)pn_rng_below(&r, n);
            c[at] = pn_rng_below(&r, 2) ? (unsigned char)pn_rng_u32(&r)
                                        : nasty[pn_rng_below(&r, sizeof nasty)];
        }
        try_parse(t, name, c, n, &ok, &err, "corruption", k);
    }
    pn_free(c);
    CHECK(t, t->failures == failures0, "%s: see the failures above", name);
    CHECK(t, err > (long)n / 2 && ok >= 1, "%s: %ld accepted, %ld rejected", name, ok, err);
}

PN_TEST(mesh, robust_ascii_ply) {
    torture(t, "r.ply", (const unsigned char *)ascii_ply, sizeof ascii_ply - 1);
}

PN_TEST(mesh, robust_obj) {
    torture(t, "r.obj", (const unsigned char *)obj_text, sizeof obj_text - 1);
}

PN_TEST(mesh, robust_binary_ply) {
    pn_mesh m;
    CHECK_OK(t, pn_mesh_parse(&m, "r.ply", (const unsigned char *)ascii_ply, sizeof ascii_ply - 1));
    const char *path = pn_test_tmp_path(t, "r.ply");
    uint8_t fc[12] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12};
    CHECK(t, m.nf == 4, "fixture has 4 triangles");
    CHECK_OK(t, pn_mesh_write(&m, path, NULL, fc));
    pn_mesh_free(&m);
    unsigned char *data;
    size_t n;
    CHECK_OK(t, pn_read_file(path, 1 << 20, &data, &n));
    torture(t, "r.ply", data, n);
    /* big-endian variant: swap the header word and every 4-byte value of the body */
    unsigned char *be = pn_malloc(n + 16);
    char *hdr_end = strstr((char *)data, "end_header\n");
    if (CHECK(t, be && hdr_end, "header")) {
        size_t body = (size_t)(hdr_end - (char *)data) + 11;
        const char *from = "binary_little_endian", *to = "binary_big_endian";
        char *f = strstr((char *)data, from);
        size_t pre = (size_t)(f - (char *)data);
        memcpy(be, data, pre);
        memcpy(be + pre, to, strlen(to));
        size_t off = pre + strlen(to), rest = body - pre - strlen(from);
        memcpy(be + off, f + strlen(from), rest);
        size_t nb = off + rest, bstart = nb;
        memcpy(be + nb, data + body, n - body);
        nb += n - body;
        /* vertices: 5 x (3 floats + 3 uchar); faces: 4 x (uchar 3, 3 int, 3 uchar) */
        unsigned char *p = be + bstart;
        for (int i = 0; i < 5; i++, p += 15)
            for (int k = 0; k < 3; k++) {
                unsigned char *q = p + 4 * k, x;
                x = q[0]; q[0] = q[3]; q[3] = x; x = q[1]; q[1] = q[2]; q[2] = x;
            }
        for (int i = 0; i < 4; i++, p += 16)
            for (int k = 0; k < 3; k++) {
                unsigned char *q = p + 1 + 4 * k, x;
                x = q[0]; q[0] = q[3]; q[3] = x; x = q[1]; q[1] = q[2]; q[2] = x;
            }
        pn_mesh a, b;
        CHECK_OK(t, pn_mesh_parse(&a, "le.ply", data, n));
        CHECK_OK(t, pn_mesh_parse(&b, "be.ply", be, nb));
        CHECK(t, a.nv == b.nv && a.nf == b.nf && !memcmp(a.V, b.V, sizeof(double) * 3 * a.nv) &&
                     !memcmp(a.F, b.F, sizeof(int32_t) * 3 * a.nf), "big endian equals little");
        pn_mesh_free(&a);
        pn_mesh_free(&b);
        torture(t, "r.ply", be, nb);
    }
    pn_free(be);
    pn_free(data);
}

PN_TEST(mesh, cli_errors_are_one_line) {
    const char *pandas = getenv("PN_PANDAS");
    if (!pandas) { pn_test_skip(t, "PN_PANDAS not set (make test sets it)"); return; }
    const char *bad[] = {"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nend_header\n1\n",
                         "v 1 2 3\nf 1 2 3\n"};
    const char *names[] = {"bad.ply", "bad.obj"};
    for (int i = 0; i < 2; i++) {
        const char *path = pn_test_tmp_path(t, names[i]);
        pn_test_write_file(t, path, bad[i], strlen(bad[i]));
        char cmd[2048], out[4096] = "";
        snprintf(cmd, sizeof cmd, "%s info mesh %s 2>&1; echo \"rc=$?\"", pandas, path);
        FILE *p = popen(cmd, "r");
        if (!CHECK(t, p != NULL, "popen")) return;
        size_t n = fread(out, 1, sizeof out - 1, p);
        out[n] = 0;
        pclose(p);
        int lines = 0;
        for (char *c = out; *c; c++) lines += *c == '\n';
        CHECK(t, lines == 2 && !strncmp(out, "pandas: ", 8) && strstr(out, names[i]) &&
                     strstr(out, "rc=1"), "one error line naming the file, exit 1; got:\n%s", out);
    }
}
