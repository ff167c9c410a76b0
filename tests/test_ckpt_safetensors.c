/* tests/test_ckpt_safetensors.c — checkpoints: round trip, Python reader, every error path.
 *
 * A small DiffusionNet's parameters are written with its configuration in __metadata__, read back
 * bit for bit, parsed by an independent numpy reader (tools/read_safetensors.py, skipped when
 * /usr/bin/python3 with numpy is absent), and damaged files are refused with messages naming
 * the tensor or the configuration key.
 * Shape legend: P.total scalars in P.n tensors.
 */
#include "test_nn_util.h"
#include "core/fileio.h"
#include "nn/checkpoint.h"
#include "nn/diffnet.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static pn_diffnet_config small_cfg(int C) {
    pn_diffnet_config c = pn_diffnet_config_default(6, 5);
    c.C_width = C;
    c.n_block = 2;
    c.outputs_at = PN_OUTPUTS_AT_SPECTRAL;
    c.spectral_s = 3;
    return c;
}

static bool make_model(pn_test_ctx *t, pn_params *P, pn_diffnet *net, int C, uint64_t seed,
                       pn_ckpt_meta *meta) {
    memset(P, 0, sizeof *P);
    pn_diffnet_config c = small_cfg(C);
    pn_status s = pn_diffnet_init(net, &c, P, "encoder_def.");
    if (s == PN_OK) s = pn_params_alloc(P);
    if (s == PN_OK) pn_params_init_values(P, seed);
    if (s == PN_OK && meta) {
        memset(meta, 0, sizeof *meta);
        s = pn_diffnet_config_to_meta(&c, "encoder_def.", meta);
        if (s == PN_OK) s = pn_ckpt_meta_set(meta, "format", "pandas-c checkpoint 1");
    }
    return CHECK(t, s == PN_OK, "model: %s", pn_last_error());
}

static void roundtrip(pn_test_ctx *t) {
    pn_params P, Q;
    pn_diffnet net, net2;
    pn_ckpt_meta meta, back = {0};
    if (!make_model(t, &P, &net, 8, 1, &meta)) return;
    const char *path = pn_test_tmp_path(t, "m.safetensors");
    CHECK_OK(t, pn_checkpoint_write(path, &P, &meta));
    if (make_model(t, &Q, &net2, 8, 2, NULL)) {
        CHECK_OK(t, pn_checkpoint_read(path, &Q, &meta));
        CHECK(t, memcmp(P.data, Q.data, (size_t)P.total * sizeof *P.data) == 0,
              "tensors differ after the round trip");
    }
    CHECK_OK(t, pn_checkpoint_read_meta(path, &back));
    CHECK(t, back.n == meta.n, "%d metadata keys read, %d written", back.n, meta.n);
    pn_diffnet_config c, want = small_cfg(8);
    CHECK_OK(t, pn_diffnet_config_from_meta(&c, "encoder_def.", &back));
    CHECK(t,
          c.C_in == want.C_in && c.C_width == want.C_width && c.C_out == want.C_out &&
              c.n_block == want.n_block &&
              c.with_gradient_rotations == want.with_gradient_rotations &&
              c.dropout_p == want.dropout_p && c.outputs_at == want.outputs_at &&
              c.spectral_s == want.spectral_s,
          "configuration differs after the round trip");
    /* header alignment: data starts at a multiple of 8 */
    unsigned char *b;
    size_t n;
    CHECK_OK(t, pn_read_file(path, 1 << 24, &b, &n));
    CHECK(t, (8 + pn_le64(b)) % 8 == 0, "data offset %llu not 8-aligned",
          (unsigned long long)(8 + pn_le64(b)));
    CHECK(t, n == 8 + pn_le64(b) + (size_t)P.total * sizeof(pn_real), "file size %zu", n);
    pn_free(b);
    pn_ckpt_meta_free(&meta);
    pn_ckpt_meta_free(&back);
    pn_params_free(&P);
    pn_params_free(&Q);
}

static void python_reader(pn_test_ctx *t) {
    if (access("/usr/bin/python3", X_OK) != 0 ||
        system("/usr/bin/python3 -c 'import numpy' >/dev/null 2>&1") != 0) {
        pn_test_skip(t, "/usr/bin/python3 with numpy not available");
        return;
    }
    pn_params P;
    pn_diffnet net;
    pn_ckpt_meta meta;
    if (!make_model(t, &P, &net, 8, 3, &meta)) return;
    const char *path = pn_test_tmp_path(t, "py.safetensors");
    CHECK_OK(t, pn_checkpoint_write(path, &P, &meta));
    char cmd[1024];
    snprintf(cmd, sizeof cmd, "/usr/bin/python3 tools/read_safetensors.py '%s'", path);
    FILE *f = popen(cmd, "r");
    if (!CHECK(t, f != NULL, "popen failed")) goto done;
    char line[1024];
    int tensors = 0, metas = 0;
    while (fgets(line, sizeof line, f)) {
        char kind[16], name[256], dtype[8], shape[64];
        double sum, first, last;
        if (sscanf(line, "meta %255s", name) == 1) {
            const char *v = pn_ckpt_meta_get(&meta, name);
            char *val = strchr(line + 5, ' ');
            if (val) {
                val++;
                val[strcspn(val, "\n")] = 0;
            }
            CHECK(t, v && val && strcmp(v, val) == 0, "metadata %s: python read '%s'", name,
                  val ? val : "");
            metas++;
            continue;
        }
        if (sscanf(line, "%15s %255s %7s %63s %lf %lf %lf", kind, name, dtype, shape, &sum, &first,
                   &last) != 7 ||
            strcmp(kind, "tensor") != 0) {
            CHECK(t, false, "unexpected line from the python reader: %s", line);
            continue;
        }
        const pn_param_tensor *pt = pn_params_find(&P, name);
        if (!CHECK(t, pt != NULL, "python found tensor %s that the model lacks", name)) continue;
        char want[64] = "";
        for (int d = 0; d < pt->ndim; d++)
            snprintf(want + strlen(want), sizeof want - strlen(want), "%s%d", d ? "x" : "",
                     pt->shape[d]);
        CHECK(t, strcmp(shape, want) == 0, "%s: python shape %s, ours %s", name, shape, want);
        CHECK(t, strcmp(dtype, PN_REAL_IS_DOUBLE ? "F64" : "F32") == 0, "%s: dtype %s", name,
              dtype);
        const pn_real *x = P.data + pt->offset;
        double s = 0;
        for (long i = 0; i < pt->numel; i++) s += x[i];
        CHECK(t, fabs(s - sum) <= 1e-12 * (1 + fabs(s)), "%s: sum %.17g, python %.17g", name, s,
              sum);
        CHECK(t, (pn_real)first == x[0] && (pn_real)last == x[pt->numel - 1],
              "%s: first/last %g %g, python %g %g", name, (double)x[0], (double)x[pt->numel - 1],
              first, last);
        tensors++;
    }
    CHECK(t, pclose(f) == 0, "the python reader failed");
    CHECK(t, tensors == P.n && metas == meta.n,
          "python saw %d tensors (of %d) and %d metadata keys", tensors, P.n, metas);
done:
    pn_ckpt_meta_free(&meta);
    pn_params_free(&P);
}

/* The float build writes F32, the double build F64: both are checked. */
#if PN_REAL_IS_DOUBLE
PN_TEST_F64(ckpt, roundtrip_f64) { roundtrip(t); }
PN_TEST_F64(ckpt, python_reader_f64) { python_reader(t); }
#else
PN_TEST(ckpt, roundtrip_and_metadata) { roundtrip(t); }
PN_TEST(ckpt, python_reader_agrees) { python_reader(t); }
#endif

/* Rewrites the file with bytes [0, n) only. */
static void truncate_to(pn_test_ctx *t, const char *path, size_t keep) {
    unsigned char *b;
    size_t n;
    if (pn_read_file(path, 1 << 24, &b, &n) != PN_OK) return;
    pn_test_write_file(t, path, b, keep < n ? keep : n);
    pn_free(b);
}

/* Replaces the first occurrence of `from` in the file by `to` (same length). */
static void patch(pn_test_ctx *t, const char *path, const char *from, const char *to) {
    unsigned char *b;
    size_t n;
    if (pn_read_file(path, 1 << 24, &b, &n) != PN_OK) return;
    char *p = strstr((char *)b + 8, from);
    if (CHECK(t, p && strlen(from) == strlen(to), "patch %s", from)) memcpy(p, to, strlen(to));
    pn_test_write_file(t, path, b, n);
    pn_free(b);
}

PN_TEST(ckpt, errors_name_the_tensor) {
    pn_params P, Q, R;
    pn_diffnet net, net2, net3;
    pn_ckpt_meta meta;
    if (!make_model(t, &P, &net, 8, 4, &meta)) return;
    if (!make_model(t, &Q, &net2, 8, 5, NULL)) {
        pn_params_free(&P);
        pn_ckpt_meta_free(&meta);
        return;
    }
    const char *path = pn_test_tmp_path(t, "e.safetensors");
    char p2[512];
    snprintf(p2, sizeof p2, "%s", path);

    CHECK_OK(t, pn_checkpoint_write(p2, &P, &meta)); /* truncated data */
    truncate_to(t, p2, 8 + 100 + 16);
    CHECK_FAILS(t, pn_checkpoint_read(p2, &Q, NULL), PN_ERR_FORMAT, "truncated");
    truncate_to(t, p2, 5); /* no header length */
    CHECK_FAILS(t, pn_checkpoint_read(p2, &Q, NULL), PN_ERR_FORMAT, "truncated");
    CHECK_OK(t, pn_checkpoint_write(p2, &P, &meta));
    {
        unsigned char *b;
        size_t n;
        CHECK_OK(t, pn_read_file(p2, 1 << 24, &b, &n));
        size_t hdr = 8 + pn_le64(b);
        pn_free(b);
        truncate_to(t, p2, hdr + 12); /* header intact, data cut */
        CHECK_FAILS(t, pn_checkpoint_read(p2, &Q, NULL), PN_ERR_FORMAT, "(truncated)");
        CHECK_FAILS(t, pn_checkpoint_read(p2, &Q, NULL), PN_ERR_FORMAT, "tensor encoder_def.");
    }
    CHECK_OK(t, pn_checkpoint_write(p2, &P, &meta)); /* wrong dtype */
    patch(t, p2, PN_REAL_IS_DOUBLE ? "\"F64\"" : "\"F32\"", "\"I32\"");
    CHECK_FAILS(t, pn_checkpoint_read(p2, &Q, NULL), PN_ERR_FORMAT,
                "dtype I32, expected F32 or F64");
    CHECK_OK(t, pn_checkpoint_write(p2, &P, &meta)); /* configuration mismatch */
    pn_ckpt_meta other = {0};
    CHECK_OK(t, pn_ckpt_meta_set(&other, "encoder_def.C_width", "16"));
    CHECK_FAILS(t, pn_checkpoint_read(p2, &Q, &other), PN_ERR_INVALID,
                "configuration encoder_def.C_width is 8 in the file, the model expects 16");
    CHECK_OK(t, pn_ckpt_meta_set(&other, "decoder.width", "128"));
    CHECK_OK(t, pn_ckpt_meta_set(&other, "encoder_def.C_width", "8"));
    CHECK_FAILS(t, pn_checkpoint_read(p2, &Q, &other), PN_ERR_INVALID, "decoder.width missing");
    pn_ckpt_meta_free(&other);
    if (make_model(t, &R, &net3, 4, 6, NULL)) { /* wrong shape */
        CHECK_FAILS(t, pn_checkpoint_read(p2, &R, NULL), PN_ERR_FORMAT,
                    "encoder_def.first_lin.weight has shape [8, 6], the model expects [4, 6]");
        pn_params_free(&R);
    }
    /* a model with a tensor the file lacks, and a file with a tensor the model lacks */
    pn_params S = {0};
    long off;
    int shp[1] = {3};
    CHECK_OK(t,
             pn_params_add(&S, "encoder_def.first_lin.bias", 1, shp, PN_PARAM_INIT_ZEROS, 0, &off));
    CHECK_OK(t, pn_params_add(&S, "decoder.extra", 1, shp, PN_PARAM_INIT_ZEROS, 0, &off));
    CHECK_OK(t, pn_params_alloc(&S));
    CHECK_FAILS(t, pn_checkpoint_read(p2, &S, NULL), PN_ERR_FORMAT, "unexpected tensor");
    pn_params_free(&S);
    int shp8[1] = {8};
    CHECK_OK(
        t, pn_params_add(&S, "encoder_def.first_lin.bias", 1, shp8, PN_PARAM_INIT_ZEROS, 0, &off));
    CHECK_OK(t, pn_params_alloc(&S));
    const char *p3 = pn_test_tmp_path(t, "s.safetensors");
    CHECK_OK(t, pn_checkpoint_write(p3, &S, NULL));
    CHECK_FAILS(t, pn_checkpoint_read(p3, &Q, NULL), PN_ERR_FORMAT,
                "tensor encoder_def.first_lin.weight missing");
    pn_params_free(&S);
    /* not JSON */
    patch(t, p2, "{", "[");
    CHECK_FAILS(t, pn_checkpoint_read(p2, &Q, NULL), PN_ERR_FORMAT, "not a JSON object");
    /* atomic write: a folder that does not exist fails and leaves nothing */
    char bad[600];
    snprintf(bad, sizeof bad, "%s/no/such/dir/x.safetensors", pn_test_tmpdir(t));
    CHECK(t, pn_checkpoint_write(bad, &P, &meta) != PN_OK, "write into a missing folder succeeded");
    CHECK(t, access(bad, F_OK) != 0, "a file was left behind");
    pn_ckpt_meta_free(&meta);
    pn_params_free(&P);
    pn_params_free(&Q);
}

/* Reading and writing with the n-th allocation failing: an error, no leak, never a crash. */
PN_TEST(ckpt, allocation_failures) {
    pn_params P, Q;
    pn_diffnet net, net2;
    pn_ckpt_meta meta;
    if (!make_model(t, &P, &net, 4, 7, &meta)) return;
    if (!make_model(t, &Q, &net2, 4, 8, NULL)) {
        pn_params_free(&P);
        pn_ckpt_meta_free(&meta);
        return;
    }
    const char *path = pn_test_tmp_path(t, "a.safetensors");
    CHECK_OK(t, pn_checkpoint_write(path, &P, &meta));
    int failures = 0;
    for (long n = 1; n < 100; n++) {
        pn_ckpt_meta back;
        pn_alloc_fail_after(n);
        pn_status s = pn_checkpoint_read(path, &Q, &meta);
        if (s == PN_OK)
            s = pn_checkpoint_read_meta(path, &back);
        else
            memset(&back, 0, sizeof back);
        pn_alloc_fail_after(0);
        pn_ckpt_meta_free(&back);
        if (s == PN_OK) break;
        failures++;
        CHECK(t, s == PN_ERR_NOMEM, "failure %ld reported as %s: %s", n, pn_status_str(s),
              pn_last_error());
    }
    CHECK(t, failures >= 2, "only %d injected failures", failures);
    CHECK(t, memcmp(P.data, Q.data, (size_t)P.total * sizeof *P.data) == 0, "final read differs");
    pn_ckpt_meta_free(&meta);
    pn_params_free(&P);
    pn_params_free(&Q);
}

/* A safetensors file with tensors a and b (2 float32 each) at the given byte ranges and
 * data_len bytes of data. */
static void write_layout(pn_test_ctx *t, const char *path, int a0, int a1, int b0, int b1,
                         int data_len) {
    char hdr[400];
    int n = snprintf(hdr, sizeof hdr,
                     "{\"a\":{\"dtype\":\"F32\",\"shape\":[2],\"data_offsets\":[%d,%d]},"
                     "\"b\":{\"dtype\":\"F32\",\"shape\":[2],\"data_offsets\":[%d,%d]}}",
                     a0, a1, b0, b1);
    while (n % 8) hdr[n++] = ' ';
    unsigned char buf[512];
    pn_put_le64(buf, (uint64_t)n);
    memcpy(buf + 8, hdr, (size_t)n);
    memset(buf + 8 + n, 0, (size_t)data_len);
    pn_test_write_file(t, path, buf, 8 + (size_t)n + (size_t)data_len);
}

/* The tensors must tile the data exactly (safetensors): overlapping ranges, a gap and trailing
 * bytes are refused, naming the tensors; the exact tiling in either order reads. */
PN_TEST(ckpt, overlap_and_gaps_refused) {
    pn_params S = {0};
    long off;
    int shp[1] = {2};
    CHECK_OK(t, pn_params_add(&S, "a", 1, shp, PN_PARAM_INIT_ZEROS, 0, &off));
    CHECK_OK(t, pn_params_add(&S, "b", 1, shp, PN_PARAM_INIT_ZEROS, 0, &off));
    CHECK_OK(t, pn_params_alloc(&S));
    const char *p = pn_test_tmp_path(t, "layout.safetensors");
    write_layout(t, p, 0, 8, 8, 16, 16);
    CHECK_OK(t, pn_checkpoint_read(p, &S, NULL));
    write_layout(t, p, 8, 16, 0, 8, 16);   /* another order, still a tiling */
    CHECK_OK(t, pn_checkpoint_read(p, &S, NULL));
    write_layout(t, p, 0, 8, 0, 8, 16);
    CHECK_FAILS(t, pn_checkpoint_read(p, &S, NULL), PN_ERR_FORMAT, "tensors a and b overlap");
    write_layout(t, p, 0, 8, 4, 12, 16);
    CHECK_FAILS(t, pn_checkpoint_read(p, &S, NULL), PN_ERR_FORMAT, "overlap");
    write_layout(t, p, 0, 8, 12, 20, 20);
    CHECK_FAILS(t, pn_checkpoint_read(p, &S, NULL), PN_ERR_FORMAT, "gap of 4 bytes before tensor b");
    write_layout(t, p, 0, 8, 8, 16, 24);
    CHECK_FAILS(t, pn_checkpoint_read(p, &S, NULL), PN_ERR_FORMAT, "trailing bytes");
    pn_params_free(&S);
}
