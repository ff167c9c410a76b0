/* fuzz/fuzz_serve_request.c — libFuzzer target: the request dispatch of `pandas serve`
 * (pn_serve_handle, src/serve/serve.h: every route, the JSON edit parser, masks, exports,
 * command lines), without the socket.
 *
 * Input: "METHOD PATH[ TOKEN]\n" then the body (the rest of the input).  The literal "SID" in
 * PATH is replaced by the id of a session opened at start-up on a tiny model (an icosphere with
 * one encoded pose, code "c1"), so the editing routes are reached.  Jobs run inline
 * (sync_jobs).  Seeds: fuzz/corpus/serve_request/.  A response must have a status in
 * [200, 600) and, for errors, a JSON body; anything else aborts.
 * By hand (until the fuzz/ Makefile rule): compile src/ (without src/cli) with clang
 * -fsanitize=fuzzer-no-link,address -fopenmp, then link this file with -fsanitize=fuzzer,address
 * and the Makefile's LDLIBS; run it on a copy of the seed folder with -max_len=4096.
 */
#include "core/fileio.h"
#include "geom/primitives.h"
#include "model/model_io.h"
#include "serve/serve.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static pn_server *srv;
static char sid[64];

static void setup_fail(const char *what) {
    fprintf(stderr, "fuzz_serve_request: setup: %s: %s\n", what, pn_last_error());
    abort();
}

int LLVMFuzzerInitialize(int *argc, char ***argv) {
    (void)argc; (void)argv;
    static char dir[] = "/tmp/pn-fuzz-serve-XXXXXX";
    if (!mkdtemp(dir)) setup_fail("mkdtemp");
    char p[512], t[512];
    pn_model_config c = pn_model_config_default();
    c.width = 8; c.n_block = 1; c.k_eig = 10; c.latent = 8; c.dec_width = 16; c.dec_layers = 2;
    c.dropout = 0;
    pn_model M;
    if (pn_model_init(&M, &c, 5) != PN_OK) setup_fail("model");
    pn_ckpt_meta meta = {0};
    if (pn_model_config_to_meta(&c, &meta) != PN_OK) setup_fail("meta");
    snprintf(p, sizeof p, "%s/m.safetensors", dir);
    if (pn_model_save(&M, p, &meta) != PN_OK) setup_fail("save");
    pn_ckpt_meta_free(&meta);
    pn_model_free(&M);
    pn_mesh X;
    if (pn_icosphere(&X, 1, 1.0) != PN_OK) setup_fail("icosphere");
    snprintf(t, sizeof t, "%s/data/templates", dir);
    pn_mkdir_p(t);
    snprintf(t, sizeof t, "%s/data/poses", dir);
    pn_mkdir_p(t);
    snprintf(t, sizeof t, "%s/data/templates/s1_rest.ply", dir);
    if (pn_mesh_write(&X, t, NULL, NULL) != PN_OK) setup_fail("write");
    for (int v = 0; v < X.nv; v++) X.V[3 * v + 1] *= 1.3;
    snprintf(t, sizeof t, "%s/data/poses/s1_up.ply", dir);
    if (pn_mesh_write(&X, t, NULL, NULL) != PN_OK) setup_fail("write");
    pn_mesh_free(&X);
    pn_serve_config cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.model_path = p;
    snprintf(t, sizeof t, "%s/data", dir);
    cfg.data_dir = t;
    cfg.cache_dir = "";
    cfg.max_sessions = 4;
    cfg.max_body = 1 << 20;
    cfg.sync_jobs = 1;
    cfg.no_token = 1;   /* the fuzzer reaches the routes (the token check is tests/test_serve.c's) */
    cfg.quiet = 1;
    if (pn_server_open(&srv, &cfg) != PN_OK) setup_fail("server");
    pn_serve_response r;
    pn_serve_handle(srv, "POST", "/api/sessions", NULL, (const unsigned char *)"{}", 2, &r);
    const char *q = r.body ? strstr((const char *)r.body, "\"session\":\"") : NULL;
    if (r.status != 202 || !q || sscanf(q + 11, "%40[0-9a-f]", sid) != 1) setup_fail("session");
    pn_serve_response_free(&r);
    char path[128];
    snprintf(path, sizeof path, "/api/s/%s/codes", sid);
    static const char pose[] = "{\"pose\":\"pose:0:0\"}";
    pn_serve_handle(srv, "POST", path, NULL, (const unsigned char *)pose, sizeof pose - 1, &r);
    if (r.status != 202) setup_fail("code");
    pn_serve_response_free(&r);
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    const uint8_t *nl = memchr(data, '\n', size < 512 ? size : 512);
    if (!nl) return 0;
    char line[600], method[16], path[520], token[64];
    size_t n = (size_t)(nl - data);
    memcpy(line, data, n);
    line[n] = 0;
    if (memchr(line, 0, n)) return 0;
    token[0] = 0;
    if (sscanf(line, "%15s %511s %63s", method, path, token) < 2) return 0;
    char full[700];   /* "SID" -> the session */
    char *s = strstr(path, "SID");
    if (s) snprintf(full, sizeof full, "%.*s%s%s", (int)(s - path), path, sid, s + 3);
    else snprintf(full, sizeof full, "%s", path);
    pn_serve_response r;
    pn_serve_handle(srv, method, full, token[0] ? token : NULL, nl + 1, size - n - 1, &r);
    if (r.status < 200 || r.status >= 600) abort();
    if (r.status >= 400 && (!r.body || r.len < 10 || memcmp(r.body, "{\"error\":", 9) != 0)) abort();
    pn_serve_response_free(&r);
    return 0;
}
