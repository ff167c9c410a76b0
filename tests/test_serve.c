/* tests/test_serve.c — `pandas serve` through the real HTTP server on a loopback port chosen at
 * run time (src/serve/): start; the page and /api/info; a session opened by a job; a pose encoded
 * by a job; a masked decode equal to the library's pn_edit_partial on the same files (raw
 * Float32Array), alpha 0 giving X; the mask export reading back as the painted faces; the
 * command line; bad requests (bad JSON, NaN, out-of-range numbers, wrong mask size, unknown
 * ids, a mesh that does not parse, a body over the cap, wrong methods, paths outside the API)
 * each answered with its 4xx and a message; the token; shutdown (the port refuses afterwards).
 * Also pn_edit_code_with == pn_edit_code. */
#include "test_util.h"

#include "core/fileio.h"
#include "edit/session.h"
#include "geom/primitives.h"
#include "model/model_io.h"
#include "serve/serve.h"

#include <arpa/inet.h>
#include <math.h>
#include <netinet/in.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

typedef struct http_reply {
    int            status;
    unsigned char *body;   /* pn_malloc, NUL-terminated */
    size_t         len;
    char           head[2048];
} http_reply;

static void reply_free(http_reply *r) { pn_free(r->body); memset(r, 0, sizeof *r); }

/* One HTTP/1.0 request to 127.0.0.1:port; status -1 when the connection fails. */
static void http(int port, const char *method, const char *path, const char *extra_headers,
                 const void *body, size_t len, http_reply *r) {
    memset(r, 0, sizeof *r);
    r->status = -1;
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    if (fd < 0) return;
    struct sockaddr_in a;
    memset(&a, 0, sizeof a);
    a.sin_family = AF_INET;
    a.sin_port = htons((uint16_t)port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (connect(fd, (struct sockaddr *)&a, sizeof a) != 0) { close(fd); return; }
    char head[1024];
    int hn = snprintf(head, sizeof head,
                      "%s %s HTTP/1.0\r\nHost: 127.0.0.1\r\nContent-Length: %zu\r\n%s\r\n", method,
                      path, len, extra_headers ? extra_headers : "");
    ssize_t w = write(fd, head, (size_t)hn);
    for (size_t off = 0; w >= 0 && off < len; off += (size_t)w)
        if ((w = write(fd, (const char *)body + off, len - off)) <= 0) break;
    size_t cap = 1 << 16, n = 0;
    unsigned char *buf = pn_malloc(cap + 1);
    ssize_t got;
    while (buf && (got = read(fd, buf + n, cap - n)) > 0) {
        n += (size_t)got;
        if (n == cap) {
            unsigned char *nb = pn_realloc(buf, 2 * cap + 1);
            if (!nb) break;
            buf = nb;
            cap *= 2;
        }
    }
    close(fd);
    if (!buf) return;
    buf[n] = 0;
    unsigned char *sep = (unsigned char *)strstr((char *)buf, "\r\n\r\n");
    if (!sep || sscanf((char *)buf, "HTTP/%*s %d", &r->status) != 1) { pn_free(buf); r->status = -2; return; }
    size_t hl = (size_t)(sep - buf);
    snprintf(r->head, sizeof r->head, "%.*s", (int)(hl < sizeof r->head - 1 ? hl : sizeof r->head - 1), buf);
    r->len = n - hl - 4;
    r->body = pn_malloc(r->len + 1);
    if (r->body) {
        memcpy(r->body, sep + 4, r->len);
        r->body[r->len] = 0;
    }
    pn_free(buf);
}

static void post_json(int port, const char *path, const char *json, http_reply *r) {
    http(port, "POST", path, "Content-Type: application/json\r\n", json, strlen(json), r);
}

/* Polls job id until it leaves "running" (at most 60 s); returns the final reply body's state. */
static int wait_job(pn_test_ctx *t, int port, int id, char *result, size_t n) {
    char path[64];
    snprintf(path, sizeof path, "/api/jobs/%d", id);
    for (int i = 0; i < 6000; i++) {
        http_reply r;
        http(port, "GET", path, NULL, NULL, 0, &r);
        int running = r.status == 200 && strstr((char *)r.body, "\"running\"");
        int done = r.status == 200 && strstr((char *)r.body, "\"done\"");
        if (!running) {
            snprintf(result, n, "%s", r.body ? (char *)r.body : "");
            CHECK(t, done, "job %d: %d %s", id, r.status, r.body ? (char *)r.body : "");
            reply_free(&r);
            return done;
        }
        reply_free(&r);
        struct timespec ts = {0, 10000000};
        nanosleep(&ts, NULL);
    }
    CHECK(t, 0, "job %d still running after 60 s", id);
    return 0;
}

static int json_int(const char *text, const char *key) {
    const char *p = strstr(text, key);
    return p ? atoi(p + strlen(key)) : -1;
}

/* A 4xx with an {"error": ...} body that contains needle. */
static void expect_error(pn_test_ctx *t, const char *what, const http_reply *r, int status,
                         const char *needle) {
    CHECK(t, r->status == status, "%s: status %d, expected %d (%s)", what, r->status, status,
          r->body ? (char *)r->body : "");
    CHECK(t, r->body && strstr((char *)r->body, "\"error\"") &&
                 (!needle || strstr((char *)r->body, needle)),
          "%s: body '%s' lacks \"%s\"", what, r->body ? (char *)r->body : "", needle ? needle : "error");
}

static void make_files(pn_test_ctx *t, const char *dir, pn_mesh *X) {
    char p[1200];
    pn_model_config c = pn_model_config_default();
    c.width = 8; c.n_block = 1; c.k_eig = 10; c.latent = 8; c.dec_width = 16; c.dec_layers = 2;
    c.dropout = 0;
    pn_model M;
    CHECK_OK(t, pn_model_init(&M, &c, 5));
    int last = M.n_lin - 1;   /* a non-trivial decoder: edits move vertices */
    for (long i = 0; i < 9L * M.dims[last]; i++)
        M.P.data[M.dec_w[last] + i] = (pn_real)(0.03 * sin(1.7 * (double)i));
    pn_ckpt_meta meta = {0};
    CHECK_OK(t, pn_model_config_to_meta(&c, &meta));
    snprintf(p, sizeof p, "%s/m.safetensors", dir);
    CHECK_OK(t, pn_model_save(&M, p, &meta));
    pn_ckpt_meta_free(&meta);
    pn_model_free(&M);
    CHECK_OK(t, pn_icosphere(X, 2, 1.0));
    pn_mesh Y;
    CHECK_OK(t, pn_mesh_copy(&Y, X));
    for (int v = 0; v < Y.nv; v++)
        if (Y.V[3 * v + 1] > 0) Y.V[3 * v + 1] *= 1.4;
    snprintf(p, sizeof p, "%s/data/templates", dir);
    CHECK_OK(t, pn_mkdir_p(p));
    snprintf(p, sizeof p, "%s/data/poses", dir);
    CHECK_OK(t, pn_mkdir_p(p));
    snprintf(p, sizeof p, "%s/data/templates/s1_rest.ply", dir);
    CHECK_OK(t, pn_mesh_write(X, p, NULL, NULL));
    snprintf(p, sizeof p, "%s/data/poses/s1_up.ply", dir);
    CHECK_OK(t, pn_mesh_write(&Y, p, NULL, NULL));
    pn_mesh_free(&Y);
}

PN_TEST(serve, http_api) {
    char dir[1024], model[1200], src[1200], pose[1200], body[65536], res[4096];
    snprintf(dir, sizeof dir, "%s", pn_test_tmpdir(t));
    pn_mesh X;
    make_files(t, dir, &X);
    snprintf(model, sizeof model, "%s/m.safetensors", dir);
    snprintf(src, sizeof src, "%s/data/templates/s1_rest.ply", dir);
    snprintf(pose, sizeof pose, "%s/data/poses/s1_up.ply", dir);
    char data[1200];
    snprintf(data, sizeof data, "%s/data", dir);
    pn_serve_config cfg;
    memset(&cfg, 0, sizeof cfg);
    cfg.model_path = model;
    cfg.data_dir = data;
    cfg.cache_dir = "";
    cfg.max_body = 1 << 20;
    cfg.quiet = 1;
    pn_server *s = NULL;
    CHECK_OK(t, pn_server_open(&s, &cfg));
    if (!s) { pn_mesh_free(&X); return; }
    CHECK_OK(t, pn_server_listen(s));
    const int port = pn_server_port(s);
    CHECK(t, port > 0 && port < 65536, "port %d", port);
    http_reply r;

    /* the page (placeholder without assets) and the info */
    http(port, "GET", "/", NULL, NULL, 0, &r);
    CHECK(t, r.status == 200 && strstr((char *)r.body, "make web"), "GET /: %d", r.status);
    CHECK(t, strstr(r.head, "nosniff") != NULL, "headers lack nosniff: %s", r.head);
    reply_free(&r);
    http(port, "GET", "/api/info", NULL, NULL, 0, &r);
    CHECK(t, r.status == 200 && strstr((char *)r.body, "\"pose:0:0\"") &&
                 strstr((char *)r.body, "s1_up"), "info: %d %s", r.status, r.body);
    reply_free(&r);

    /* a session (job) */
    post_json(port, "/api/sessions", "{\"source\":\"default\"}", &r);
    CHECK(t, r.status == 202, "sessions: %d %s", r.status, r.body);
    char sid[64] = "";
    const char *q = r.body ? strstr((char *)r.body, "\"session\":\"") : NULL;
    if (q) sscanf(q + 11, "%40[0-9a-f]", sid);
    int job = r.body ? json_int((char *)r.body, "\"job\":") : -1;
    reply_free(&r);
    CHECK(t, strlen(sid) == 32, "session id '%s'", sid);
    wait_job(t, port, job, res, sizeof res);
    char base[128], path[256];
    snprintf(base, sizeof base, "/api/s/%s", sid);
    http(port, "GET", base, NULL, NULL, 0, &r);
    CHECK(t, r.status == 200 && json_int((char *)r.body, "\"nv\":") == X.nv &&
                 json_int((char *)r.body, "\"nf\":") == X.nf, "session: %s", r.body);
    reply_free(&r);
    snprintf(path, sizeof path, "%s/vertices", base);
    http(port, "GET", path, NULL, NULL, 0, &r);
    CHECK(t, r.status == 200 && r.len == (size_t)X.nv * 12, "vertices: %d, %zu bytes", r.status, r.len);
    double dx = 0;
    for (int i = 0; r.len == (size_t)X.nv * 12 && i < 3 * X.nv; i++) {
        float f;
        memcpy(&f, r.body + 4 * i, 4);
        dx = fmax(dx, fabs(f - X.V[i]));
    }
    CHECK(t, dx < 1e-6, "vertices differ from X by %g", dx);
    reply_free(&r);

    /* a pose code (job) */
    snprintf(path, sizeof path, "%s/codes", base);
    post_json(port, path, "{\"pose\":\"pose:0:0\"}", &r);
    CHECK(t, r.status == 202, "codes: %d %s", r.status, r.body);
    job = r.body ? json_int((char *)r.body, "\"job\":") : -1;
    reply_free(&r);
    wait_job(t, port, job, res, sizeof res);
    CHECK(t, strstr(res, "\"code\":\"c1\"") != NULL, "code job result %s", res);

    /* the reference: the library on the same files */
    pn_edit_session S;
    CHECK_OK(t, pn_edit_session_open(&S, model, src, ""));
    pn_real z[8];
    CHECK_OK(t, pn_edit_session_code(&S, pose, z));
    double *m = pn_calloc((size_t)X.nf, sizeof *m), *V = pn_malloc_array((size_t)X.nv * 3, sizeof *V);
    int n = snprintf(body, sizeof body, "{\"op\":\"partial\",\"target\":\"c1\",\"alpha\":0.75,\"mask\":{\"faces\":[");
    int first = 1;
    for (int f = 0; f < X.nf; f++)
        if (X.V[3 * X.F[3 * f] + 1] > 0.3) {
            m[f] = 1;
            n += snprintf(body + n, sizeof body - (size_t)n, "%s%d", first ? "" : ",", f);
            first = 0;
        }
    snprintf(body + n, sizeof body - (size_t)n, "]}}");
    CHECK_OK(t, pn_edit_partial(&S.e, NULL, z, 0.75, m, PN_EDIT_RESIDUAL, V));
    snprintf(path, sizeof path, "%s/decode", base);
    post_json(port, path, body, &r);
    CHECK(t, r.status == 200 && r.len == (size_t)X.nv * 12, "decode: %d %zu %s", r.status, r.len,
          r.status != 200 ? (char *)r.body : "");
    CHECK(t, strstr(r.head, "X-Decode-Ms") != NULL, "no X-Decode-Ms header: %s", r.head);
    double d = 0, moved = 0;
    for (int i = 0; r.len == (size_t)X.nv * 12 && i < 3 * X.nv; i++) {
        float f;
        memcpy(&f, r.body + 4 * i, 4);
        d = fmax(d, fabs(f - V[i]));
        moved = fmax(moved, fabs(V[i] - X.V[i]));
    }
    pn_test_note_error(t, "decode vs library", d);
    CHECK(t, d < 1e-5, "served decode differs from pn_edit_partial by %g", d);
    CHECK(t, moved > 1e-3, "the edit moves nothing (max %g): the test would be vacuous", moved);
    reply_free(&r);
    {   /* "frame": "world" decodes as the library's world frame; the command line says so */
        char wbody[65536];
        snprintf(wbody, sizeof wbody, "%.*s,\"frame\":\"world\"}", (int)strlen(body) - 1, body);
        double *Vw = pn_malloc_array((size_t)X.nv * 3, sizeof *Vw);
        S.e.frame = PN_EDIT_FRAME_WORLD;
        CHECK_OK(t, pn_edit_partial(&S.e, NULL, z, 0.75, m, PN_EDIT_RESIDUAL, Vw));
        S.e.frame = PN_EDIT_FRAME_PARENT;
        post_json(port, path, wbody, &r);
        double dw = r.len == (size_t)X.nv * 12 ? 0 : INFINITY, apart = 0;
        for (int i = 0; r.len == (size_t)X.nv * 12 && i < 3 * X.nv; i++) {
            float f;
            memcpy(&f, r.body + 4 * i, 4);
            dw = fmax(dw, fabs(f - Vw[i]));
            apart = fmax(apart, fabs(Vw[i] - V[i]));
        }
        CHECK(t, r.status == 200 && dw < 1e-5, "world frame: status %d, differs by %g", r.status, dw);
        CHECK(t, apart > 1e-6, "world and parent frames agree (%g): the check would be vacuous", apart);
        reply_free(&r);
        char cpath[1200];
        snprintf(cpath, sizeof cpath, "%s/command", base);
        post_json(port, cpath, wbody, &r);
        CHECK(t, r.status == 200 && strstr((char *)r.body, "--frame world"), "command: %s", r.body);
        reply_free(&r);
        snprintf(wbody, sizeof wbody, "%.*s,\"frame\":\"local\"}", (int)strlen(body) - 1, body);
        post_json(port, path, wbody, &r);
        expect_error(t, "unknown frame", &r, 400, "frame");
        pn_free(Vw);
    }
    reply_free(&r);
    /* mix of one layer, the mean of one pose and the transfer from the same identity all equal
     * that partial edit at alpha 1 (same field, same anchor) */
    {
        float *ref = NULL;
        char mx[66000], *faces = strstr(body, "\"mask\":");
        snprintf(mx, sizeof mx, "%s", body);
        char *al = strstr(mx, "0.75");
        if (al) memcpy(al, "1.00", 4);
        post_json(port, path, mx, &r);
        if (r.status == 200 && r.len == (size_t)X.nv * 12) {
            ref = pn_malloc(r.len);
            if (ref) memcpy(ref, r.body, r.len);
        }
        CHECK(t, ref != NULL, "partial at alpha 1: %d", r.status);
        reply_free(&r);
        char codes_path[256];
        snprintf(codes_path, sizeof codes_path, "%s/codes", base);
        post_json(port, codes_path, "{\"pose\":\"pose:0:0\",\"pose_source\":\"default\"}", &r);
        job = r.body ? json_int((char *)r.body, "\"job\":") : -1;
        CHECK(t, r.status == 202, "transfer code: %d %s", r.status, r.body);
        reply_free(&r);
        wait_job(t, port, job, res, sizeof res);
        CHECK(t, strstr(res, "\"code\":\"c2\"") && strstr(res, "\"transfer\":true"), "transfer code %s", res);
        const char *ops[3] = {"{\"op\":\"mix\",\"layers\":[{\"target\":\"c1\",%s}]}",
                              "{\"op\":\"stats\",\"codes\":[\"c1\"],\"k\":0,\"c\":0,%s}",
                              "{\"op\":\"transfer\",\"target\":\"c2\",\"alpha\":1,%s"};
        char maskpart[65536];
        snprintf(maskpart, sizeof maskpart, "%s", faces ? faces : "");
        size_t ml = strlen(maskpart);
        if (ml) maskpart[ml - 1] = 0;   /* drop the edit's closing brace */
        for (int k = 0; k < 3; k++) {
            char req[70000];
            snprintf(req, sizeof req, ops[k], maskpart);
            if (k == 2) strcat(req, "}");
            post_json(port, path, req, &r);
            double dd = r.status == 200 && r.len == (size_t)X.nv * 12 && ref ? 0 : INFINITY;
            for (int i = 0; dd == 0 && i < 3 * X.nv; i++) {
                float f;
                memcpy(&f, r.body + 4 * i, 4);
                dd = fmax(dd, fabs(f - ref[i]));
            }
            CHECK(t, dd < 1e-6, "op %d (%s) differs from partial alpha 1 by %g: %d %s", k, req, dd,
                  r.status, r.status != 200 ? (char *)r.body : "");
            reply_free(&r);
        }
        post_json(port, path, "{\"op\":\"stats\",\"codes\":[\"c1\"],\"k\":1}", &r);
        expect_error(t, "stats mode beyond the poses", &r, 400, "modes");
        reply_free(&r);
        post_json(port, path, "{\"op\":\"transfer\",\"target\":\"c1\"}", &r);
        expect_error(t, "transfer of a same-identity code", &r, 400, "pose_source");
        reply_free(&r);
        snprintf(codes_path, sizeof codes_path, "%s/fill", base);
        post_json(port, codes_path, "{\"part\":\"index\"}", &r);
        expect_error(t, "fill without parts", &r, 400, "part");
        reply_free(&r);
        pn_free(ref);
    }
    /* alpha 0: X (residual mode) */
    post_json(port, path, "{\"op\":\"partial\",\"target\":\"c1\",\"alpha\":0}", &r);
    d = r.len == (size_t)X.nv * 12 ? 0 : INFINITY;
    for (int i = 0; r.len == (size_t)X.nv * 12 && i < 3 * X.nv; i++) {
        float f;
        memcpy(&f, r.body + 4 * i, 4);
        d = fmax(d, fabs(f - X.V[i]));
    }
    CHECK(t, r.status == 200 && d < 1e-6, "alpha 0: status %d, |V - X| = %g", r.status, d);
    reply_free(&r);

    /* the mask export reads back as the painted faces (pandas mask's rules: an index list) */
    snprintf(path, sizeof path, "%s/export/mask", base);
    char *mbody = strstr(body, "\"mask\":");
    char mreq[65536];
    snprintf(mreq, sizeof mreq, "{%s", mbody);
    mreq[strlen(mreq) - 1] = 0;   /* drop the edit's closing brace, keep the mask's */
    strcat(mreq, "}");
    post_json(port, path, mreq, &r);
    CHECK(t, r.status == 200 && r.len > 10 && !memcmp(r.body, "\x93NUMPY", 6), "export/mask: %d %s",
          r.status, r.status != 200 ? (char *)r.body : "");
    if (r.status == 200) {
        char mp[1200];
        snprintf(mp, sizeof mp, "%s/exported.npy", dir);
        FILE *f = fopen(mp, "wb");
        if (f) { fwrite(r.body, 1, r.len, f); fclose(f); }
        double *back = pn_calloc((size_t)X.nf, sizeof *back);
        CHECK_OK(t, pn_mask_read(mp, &X, 0, PN_MASK_MAJORITY, NULL, 0, back));
        int diff = 0;
        for (int i = 0; i < X.nf; i++) diff += back[i] != m[i];
        CHECK(t, diff == 0, "exported mask differs from the painted one on %d faces", diff);
        pn_free(back);
    }
    reply_free(&r);
    /* mesh export and the command line */
    snprintf(path, sizeof path, "%s/export/obj", base);
    post_json(port, path, body, &r);
    CHECK(t, r.status == 200 && strstr((char *)r.body, "\nf ") != NULL, "export/obj: %d", r.status);
    reply_free(&r);
    snprintf(path, sizeof path, "%s/command", base);
    post_json(port, path, body, &r);
    CHECK(t, r.status == 200 && strstr((char *)r.body, "pandas partial --model") &&
                 strstr((char *)r.body, "--mask mask.npy") && strstr((char *)r.body, "--steps 5") &&
                 strstr((char *)r.body, "partial_003.ply"), "command: %s", r.body);
    reply_free(&r);

    /* bad requests: each a 4xx with a message */
    snprintf(path, sizeof path, "%s/decode", base);
    post_json(port, path, "{\"op\":\"partial\",", &r);
    expect_error(t, "bad JSON", &r, 400, "JSON");
    reply_free(&r);
    post_json(port, path, "{\"op\":\"partial\",\"target\":\"c1\",\"alpha\":NaN}", &r);
    expect_error(t, "NaN", &r, 400, NULL);
    reply_free(&r);
    post_json(port, path, "{\"op\":\"partial\",\"target\":\"c1\",\"alpha\":1e999}", &r);
    expect_error(t, "infinite alpha", &r, 400, "alpha");
    reply_free(&r);
    post_json(port, path, "{\"op\":\"partial\",\"target\":\"c1\",\"mask\":{\"weights\":[0.5,1]}}", &r);
    expect_error(t, "mask size", &r, 400, "weights");
    reply_free(&r);
    post_json(port, path, "{\"op\":\"partial\",\"target\":\"c1\",\"mask\":{\"faces\":[100000]}}", &r);
    expect_error(t, "face index", &r, 400, "face index");
    reply_free(&r);
    post_json(port, path, "{\"op\":\"partial\",\"target\":\"c1\",\"mask\":{\"faces\":[]}}", &r);
    expect_error(t, "empty mask", &r, 400, "no face");
    reply_free(&r);
    post_json(port, path, "{\"op\":\"partial\",\"target\":\"c9\"}", &r);
    expect_error(t, "unknown code", &r, 400, "c9");
    reply_free(&r);
    post_json(port, path, "{\"op\":\"explode\"}", &r);
    expect_error(t, "unknown op", &r, 400, "op");
    reply_free(&r);
    post_json(port, path, "[1,2]", &r);
    expect_error(t, "not an object", &r, 400, "object");
    reply_free(&r);
    http(port, "GET", path, NULL, NULL, 0, &r);
    expect_error(t, "GET decode", &r, 405, NULL);
    reply_free(&r);
    post_json(port, "/api/s/0123456789abcdef0123456789abcdef/decode", "{}", &r);
    expect_error(t, "unknown session", &r, 404, "session");
    reply_free(&r);
    http(port, "GET", "/../../etc/passwd", NULL, NULL, 0, &r);
    CHECK(t, r.status == 404 && !strstr((char *)r.body, "root:"), "traversal: %d", r.status);
    reply_free(&r);
    http(port, "GET", "/api/jobs/x", NULL, NULL, 0, &r);
    expect_error(t, "job id", &r, 400, NULL);
    reply_free(&r);
    snprintf(path, sizeof path, "%s/codes", base);
    post_json(port, path, "{\"pose\":\"pose:7:0\"}", &r);
    expect_error(t, "unknown pose", &r, 404, "pose");
    reply_free(&r);
    post_json(port, "/api/sessions", "{\"source\":\"/etc/passwd\"}", &r);
    expect_error(t, "source path", &r, 400, "source id");
    reply_free(&r);
    http(port, "POST", "/api/uploads/junk.ply", NULL, "ply\nformat nonsense\n", 19, &r);
    expect_error(t, "upload that does not parse", &r, 400, "junk.ply");
    reply_free(&r);
    http(port, "POST", "/api/uploads/..%2Fx.ply", NULL, "ply\n", 4, &r);
    CHECK(t, r.status == 400, "upload name with a slash: %d", r.status);
    reply_free(&r);
    {
        size_t big = (size_t)2 << 20;
        char *b = pn_malloc(big);
        if (b) memset(b, ' ', big);
        http(port, "POST", "/api/uploads/big.ply", NULL, b, b ? big : 0, &r);
        expect_error(t, "body over the cap", &r, 413, "limit");
        reply_free(&r);
        pn_free(b);
    }
    /* an upload that parses: the server keeps its own copy */
    {
        char up[1200];
        snprintf(up, sizeof up, "%s", pose);
        unsigned char *bytes;
        size_t blen;
        CHECK_OK(t, pn_read_file(up, (size_t)1 << 24, &bytes, &blen));
        http(port, "POST", "/api/uploads/my_pose.ply", NULL, bytes, blen, &r);
        CHECK(t, r.status == 201 && strstr((char *)r.body, "\"upload:1\""), "upload: %d %s", r.status, r.body);
        reply_free(&r);
        pn_free(bytes);
    }
    /* session close */
    snprintf(path, sizeof path, "%s/close", base);
    post_json(port, path, "", &r);
    CHECK(t, r.status == 200, "close: %d", r.status);
    reply_free(&r);
    http(port, "GET", base, NULL, NULL, 0, &r);
    CHECK(t, r.status == 404, "closed session answers %d", r.status);
    reply_free(&r);

    /* shutdown: the port refuses */
    pn_server_close(s);
    http(port, "GET", "/api/info", NULL, NULL, 0, &r);
    CHECK(t, r.status == -1, "after close: status %d", r.status);
    reply_free(&r);

    /* a token-protected server */
    cfg.require_token = 1;
    CHECK_OK(t, pn_server_open(&s, &cfg));
    if (s) {
        CHECK_OK(t, pn_server_listen(s));
        const int p2 = pn_server_port(s);
        CHECK(t, strlen(pn_server_token(s)) == 32, "token '%s'", pn_server_token(s));
        http(p2, "GET", "/api/info", NULL, NULL, 0, &r);
        expect_error(t, "no token", &r, 403, "token");
        reply_free(&r);
        http(p2, "GET", "/api/info?token=wrong", NULL, NULL, 0, &r);
        expect_error(t, "wrong token", &r, 403, "token");
        reply_free(&r);
        snprintf(path, sizeof path, "/api/info?token=%s", pn_server_token(s));
        http(p2, "GET", path, NULL, NULL, 0, &r);
        CHECK(t, r.status == 200, "right token: %d", r.status);
        reply_free(&r);
        char hdr[128];
        snprintf(hdr, sizeof hdr, "X-Pandas-Token: %s\r\n", pn_server_token(s));
        http(p2, "GET", "/api/info", hdr, NULL, 0, &r);
        CHECK(t, r.status == 200, "token header: %d", r.status);
        reply_free(&r);
        pn_server_close(s);
    }
    pn_edit_session_free(&S);
    pn_free(m);
    pn_free(V);
    pn_mesh_free(&X);
}

PN_TEST(serve, open_errors) {
    pn_serve_config cfg;
    memset(&cfg, 0, sizeof cfg);
    pn_server *s = NULL;
    CHECK_FAILS(t, pn_server_open(&s, &cfg), PN_ERR_INVALID, "no model");
    cfg.model_path = "/nonexistent/m.safetensors";
    cfg.source_path = "/nonexistent/x.ply";
    pn_status st = pn_server_open(&s, &cfg);
    CHECK(t, st != PN_OK && strstr(pn_last_error(), "/nonexistent/m.safetensors"),
          "missing model: %s", pn_last_error());
    CHECK(t, s == NULL, "server returned on failure");
}

PN_TEST(edit, code_with_matches_code) {
    char dir[1024], model[1200], src[1200], pose[1200];
    snprintf(dir, sizeof dir, "%s", pn_test_tmpdir(t));
    pn_mesh X;
    make_files(t, dir, &X);
    snprintf(model, sizeof model, "%s/m.safetensors", dir);
    snprintf(src, sizeof src, "%s/data/templates/s1_rest.ply", dir);
    snprintf(pose, sizeof pose, "%s/data/poses/s1_up.ply", dir);
    pn_edit_session S;
    CHECK_OK(t, pn_edit_session_open(&S, model, src, ""));
    pn_real z1[8], z2[8];
    CHECK_OK(t, pn_edit_session_code(&S, pose, z1));
    pn_model M;
    pn_mesh Y;
    pn_operators op;
    pn_model_ws ws;
    memset(&ws, 0, sizeof ws);
    CHECK_OK(t, pn_model_load(&M, model, NULL));
    CHECK_OK(t, pn_mesh_read(&Y, pose));
    CHECK_OK(t, pn_edit_session_operators(&S, &Y, 0, &op));
    CHECK_OK(t, pn_edit_code_with(&S.e, &M, &ws, &Y, &op, z2));
    double d = 0, norm = 0;
    for (int i = 0; i < 8; i++) {
        d = fmax(d, fabs((double)z1[i] - (double)z2[i]));
        norm = fmax(norm, fabs((double)z1[i]));
    }
    CHECK(t, d == 0 && norm > 0, "code_with differs by %g (|z| %g)", d, norm);
    pn_operators_free(&op);
    pn_mesh_free(&Y);
    pn_model_ws_free(&ws);
    pn_model_free(&M);
    pn_edit_session_free(&S);
    pn_mesh_free(&X);
}
