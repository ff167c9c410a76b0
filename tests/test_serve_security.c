/* tests/test_serve_security.c — `pandas serve` attacked as a hostile web page or a local
 * program would (issue 28), over real sockets to 127.0.0.1 only, every loop bounded in count and
 * time: a DNS-rebinding Host; cross-origin and CORS-simple requests that would change state;
 * a job read through another session; 200 idle connections while a client decodes, the
 * connection timeout and the per-address limit; 100 uploads, their caps and their lifetime;
 * sessions within the memory budget while a hostile mix runs, and idle expiry.
 */
#include "test_serve_util.h"

#include "core/fileio.h"
#include "geom/primitives.h"
#include "serve/serve.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

typedef struct fixture {
    char dir[1024], model[1200], data[1200], pose[1200];
    pn_mesh X;
    pn_serve_config cfg;
} fixture;

static void fixture_init(pn_test_ctx *t, fixture *f) {
    memset(f, 0, sizeof *f);
    snprintf(f->dir, sizeof f->dir, "%s", pn_test_tmpdir(t));
    make_files(t, f->dir, &f->X);
    snprintf(f->model, sizeof f->model, "%s/m.safetensors", f->dir);
    snprintf(f->data, sizeof f->data, "%s/data", f->dir);
    snprintf(f->pose, sizeof f->pose, "%s/data/poses/s1_up.ply", f->dir);
    f->cfg.model_path = f->model;
    f->cfg.data_dir = f->data;
    f->cfg.cache_dir = "";
    f->cfg.quiet = 1;
}

/* Opens and starts the server of f->cfg; sets the token the helpers send.  NULL on failure. */
static pn_server *start(pn_test_ctx *t, fixture *f) {
    pn_server *s = NULL;
    CHECK_OK(t, pn_server_open(&s, &f->cfg));
    if (!s) return NULL;
    if (pn_server_listen(s) != PN_OK) {
        CHECK(t, 0, "listen: %s", pn_last_error());
        pn_server_close(s);
        return NULL;
    }
    serve_test_token(pn_server_token(s));
    return s;
}

static void sleep_s(double s) {
    struct timespec ts = {(time_t)s, (long)((s - (double)(time_t)s) * 1e9)};
    nanosleep(&ts, NULL);
}

PN_TEST(serve, rebinding_host) {
    fixture f;
    fixture_init(t, &f);
    pn_server *s = start(t, &f);
    if (!s) { pn_mesh_free(&f.X); return; }
    const int port = pn_server_port(s);
    char h[256];
    http_reply r;
    static const char *bad[] = {"evil.example", "evil.example:%d", "127.0.0.1.evil.example:%d",
                                "127.0.0.1:%d1", "localhost.:%d", "[::1]x"};
    for (int i = 0; i < 6; i++) {
        char host[80];
        snprintf(host, sizeof host, bad[i], port);
        snprintf(h, sizeof h, "Host: %s\r\n", host);
        http(port, "GET", "/api/info", h, NULL, 0, &r);
        expect_error(t, host, &r, 421, "rebinding");
        CHECK(t, !r.body || !strstr((char *)r.body, "pose:0:0"), "%s: the info leaked", host);
        reply_free(&r);
    }
    snprintf(h, sizeof h, "Host: evil.example:%d\r\n", port);
    post_json(port, "/api/sessions", "{}", &r);   /* for the record: a POST from our own Host works */
    CHECK(t, r.status == 202, "own Host POST: %d", r.status);
    reply_free(&r);
    http(port, "POST", "/api/sessions", h, "{}", 2, &r);
    expect_error(t, "rebinding POST", &r, 421, "Host");
    reply_free(&r);
    static const char *good[] = {"127.0.0.1:%d", "localhost:%d", "LOCALHOST", "127.0.0.1"};
    for (int i = 0; i < 4; i++) {
        char host[80];
        snprintf(host, sizeof host, good[i], port);
        snprintf(h, sizeof h, "Host: %s\r\n", host);
        http(port, "GET", "/api/info", h, NULL, 0, &r);
        CHECK(t, r.status == 200, "Host %s: %d %s", host, r.status, r.body ? (char *)r.body : "");
        reply_free(&r);
    }
    pn_server_close(s);
    pn_mesh_free(&f.X);
}

PN_TEST(serve, cross_origin) {
    fixture f;
    fixture_init(t, &f);
    pn_server *s = start(t, &f);
    if (!s) { pn_mesh_free(&f.X); return; }
    const int port = pn_server_port(s);
    http_reply r;
    /* CORS-simple content types (what a form or a no-cors fetch may send) change nothing */
    static const char *simple[] = {"text/plain", "application/x-www-form-urlencoded",
                                   "multipart/form-data; boundary=x", NULL};
    for (int i = 0; i < 4; i++) {
        char h[200] = "";
        if (simple[i]) snprintf(h, sizeof h, "Content-Type: %s\r\n", simple[i]);
        http(port, "POST", "/api/sessions", h, "{\"source\":\"default\"}", 20, &r);
        expect_error(t, simple[i] ? simple[i] : "no Content-Type", &r, 415, "application/json");
        reply_free(&r);
        http(port, "POST", "/api/uploads/x.ply", h, "ply\n", 4, &r);
        expect_error(t, "upload with a simple type", &r, 415, "octet-stream");
        reply_free(&r);
    }
    /* another origin, or a cross-site fetch, is refused even with JSON */
    char h[400];
    snprintf(h, sizeof h, "Content-Type: application/json\r\nOrigin: http://evil.example\r\n");
    http(port, "POST", "/api/sessions", h, "{}", 2, &r);
    expect_error(t, "foreign Origin", &r, 403, "Origin");
    reply_free(&r);
    snprintf(h, sizeof h, "Content-Type: application/json\r\nOrigin: null\r\n");
    http(port, "POST", "/api/sessions", h, "{}", 2, &r);
    expect_error(t, "Origin null", &r, 403, "Origin");
    reply_free(&r);
    snprintf(h, sizeof h, "Content-Type: application/json\r\nOrigin: http://127.0.0.1:%d\r\n", port + 1);
    http(port, "POST", "/api/sessions", h, "{}", 2, &r);
    expect_error(t, "Origin on another port", &r, 403, "Origin");
    reply_free(&r);
    snprintf(h, sizeof h, "Content-Type: application/json\r\nSec-Fetch-Site: cross-site\r\n");
    http(port, "POST", "/api/sessions", h, "{}", 2, &r);
    expect_error(t, "Sec-Fetch-Site cross-site", &r, 403, "Sec-Fetch-Site");
    reply_free(&r);
    /* the page's own requests pass; no answer allows other origins */
    snprintf(h, sizeof h, "Host: 127.0.0.1:%d\r\nContent-Type: application/json\r\n"
             "Origin: http://127.0.0.1:%d\r\nSec-Fetch-Site: same-origin\r\n", port, port);
    http(port, "POST", "/api/sessions", h, "{}", 2, &r);
    CHECK(t, r.status == 202, "same-origin POST: %d %s", r.status, r.body ? (char *)r.body : "");
    CHECK(t, !strstr(r.head, "Access-Control"), "an Access-Control header: %s", r.head);
    reply_free(&r);
    http(port, "OPTIONS", "/api/sessions", "Origin: http://evil.example\r\n"
         "Access-Control-Request-Method: POST\r\n", NULL, 0, &r);
    CHECK(t, r.status >= 400 && !strstr(r.head, "Access-Control"), "preflight: %d %s", r.status, r.head);
    reply_free(&r);
    pn_server_close(s);
    pn_mesh_free(&f.X);
}

PN_TEST(serve, job_other_session) {
    fixture f;
    fixture_init(t, &f);
    pn_server *s = start(t, &f);
    if (!s) { pn_mesh_free(&f.X); return; }
    const int port = pn_server_port(s);
    char a[64] = "", b[64] = "", job[64], path[256], res[1024];
    CHECK(t, open_session(t, port, "default", a) && open_session(t, port, "default", b),
          "two sessions");
    CHECK(t, strcmp(a, b) != 0, "two sessions share the id %s", a);
    http_reply r;
    snprintf(path, sizeof path, "/api/s/%s/codes", a);
    post_json(port, path, "{\"pose\":\"pose:0:0\"}", &r);
    json_str((char *)r.body, "\"job\"", job, sizeof job);
    CHECK(t, r.status == 202 && strlen(job) == 32, "code job: %d %s", r.status, r.body);
    reply_free(&r);
    CHECK(t, wait_job(t, port, a, job, res, sizeof res), "job through its own session");
    snprintf(path, sizeof path, "/api/s/%s/jobs/%s", b, job);   /* through the other session */
    http(port, "GET", path, NULL, NULL, 0, &r);
    expect_error(t, "job through another session", &r, 404, "no job");
    CHECK(t, !strstr((char *)r.body, a), "the other session's id leaked: %s", r.body);
    reply_free(&r);
    snprintf(path, sizeof path, "/api/jobs/%s", job);   /* without a session */
    http(port, "GET", path, NULL, NULL, 0, &r);
    expect_error(t, "job without a session", &r, 404, "through its session");
    reply_free(&r);
    for (int i = 1; i <= 4; i++) {   /* the old sequential ids */
        snprintf(path, sizeof path, "/api/s/%s/jobs/%d", b, i);
        http(port, "GET", path, NULL, NULL, 0, &r);
        CHECK(t, r.status == 404, "job %d: %d", i, r.status);
        reply_free(&r);
    }
    pn_server_close(s);
    pn_mesh_free(&f.X);
}

/* A connection from src (a loopback address) that sends half a request line and waits. */
static int idle_connection(int port, const char *src) {
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    if (fd < 0) return -1;
    struct sockaddr_in a;
    memset(&a, 0, sizeof a);
    a.sin_family = AF_INET;
    inet_pton(AF_INET, src, &a.sin_addr);
    if (bind(fd, (struct sockaddr *)&a, sizeof a) != 0) { close(fd); return -1; }
    a.sin_port = htons((uint16_t)port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (connect(fd, (struct sockaddr *)&a, sizeof a) != 0) { close(fd); return -1; }
    if (write(fd, "GET /api/info HTTP/1.1\r\nHo", 26) != 26) { close(fd); return -1; }
    return fd;
}

/* 1 when the server closed fd (end of file or a reset within ms milliseconds). */
static int closed_by_server(int fd, int ms) {
    struct pollfd p = {fd, POLLIN, 0};
    if (poll(&p, 1, ms) <= 0) return 0;
    char c;
    return read(fd, &c, 1) <= 0;
}

static int decode_ok(pn_test_ctx *t, int port, const char *sid, int nv) {
    char path[160];
    snprintf(path, sizeof path, "/api/s/%s/decode", sid);
    http_reply r;
    post_json(port, path, "{\"op\":\"partial\",\"target\":\"c1\",\"alpha\":0.5}", &r);
    int ok = r.status == 200 && r.len == (size_t)nv * 12;
    CHECK(t, ok, "decode: %d %zu bytes", r.status, r.len);
    reply_free(&r);
    return ok;
}

PN_TEST(serve, idle_connections) {
    fixture f;
    fixture_init(t, &f);
    f.cfg.timeout_s = 2;
    pn_server *s = start(t, &f);
    if (!s) { pn_mesh_free(&f.X); return; }
    const int port = pn_server_port(s);
    char sid[64] = "", job[64], path[160], res[1024];
    CHECK(t, open_session(t, port, "default", sid), "session");
    http_reply r;
    snprintf(path, sizeof path, "/api/s/%s/codes", sid);
    post_json(port, path, "{\"pose\":\"pose:0:0\"}", &r);
    json_str((char *)r.body, "\"job\"", job, sizeof job);
    reply_free(&r);
    wait_job(t, port, sid, job, res, sizeof res);
    enum { N_IDLE = 200 };
    int fds[N_IDLE], opened = 0;
    for (int i = 0; i < N_IDLE; i++)
        if ((fds[i] = idle_connection(port, "127.0.0.1")) >= 0) opened++;
    CHECK(t, opened == N_IDLE, "%d of %d idle connections opened", opened, N_IDLE);
    int ok = 0;
    for (int i = 0; i < 20; i++) ok += decode_ok(t, port, sid, f.X.nv);   /* while they idle */
    CHECK(t, ok == 20, "%d of 20 decodes answered beside %d idle connections", ok, N_IDLE);
    int closed = 0;   /* the timeout (2 s) closes them; bounded wait: 8 s in all */
    double t0 = pn_now();
    for (int i = 0; i < N_IDLE; i++) {
        int left = (int)(1e3 * (8 - (pn_now() - t0)));
        if (fds[i] >= 0) closed += closed_by_server(fds[i], left > 0 ? left : 0);
    }
    CHECK(t, closed == opened, "%d of %d idle connections closed by the 2 s timeout", closed, opened);
    for (int i = 0; i < N_IDLE; i++)
        if (fds[i] >= 0) close(fds[i]);
    pn_server_close(s);

    /* the per-address limit: 4 from 127.0.0.2; the fifth is refused, 127.0.0.1 still answered */
    f.cfg.per_ip = 4;
    f.cfg.timeout_s = 30;
    if (!(s = start(t, &f))) { pn_mesh_free(&f.X); return; }
    const int p2 = pn_server_port(s);
    int four[4], n4 = 0;
    for (int i = 0; i < 4; i++) n4 += (four[i] = idle_connection(p2, "127.0.0.2")) >= 0;
    CHECK(t, n4 == 4, "%d of 4 connections from 127.0.0.2", n4);
    int fifth = idle_connection(p2, "127.0.0.2");
    CHECK(t, fifth < 0 || closed_by_server(fifth, 3000), "a fifth connection from 127.0.0.2 stays");
    for (int i = 0; i < 4; i++) CHECK(t, four[i] < 0 || !closed_by_server(four[i], 0), "limit closed %d", i);
    http(p2, "GET", "/api/info", NULL, NULL, 0, &r);
    CHECK(t, r.status == 200, "127.0.0.1 beside 127.0.0.2's limit: %d", r.status);
    reply_free(&r);
    if (fifth >= 0) close(fifth);
    for (int i = 0; i < 4; i++)
        if (four[i] >= 0) close(four[i]);
    pn_server_close(s);
    pn_mesh_free(&f.X);
}

PN_TEST(serve, many_uploads) {
    fixture f;
    fixture_init(t, &f);
    f.cfg.max_vertices = 1000;
    f.cfg.max_faces = 2000;
    pn_server *s = start(t, &f);
    if (!s) { pn_mesh_free(&f.X); return; }
    const int port = pn_server_port(s);
    unsigned char *bytes = NULL;
    size_t blen = 0;
    CHECK_OK(t, pn_read_file(f.pose, (size_t)1 << 24, &bytes, &blen));
    http_reply r;
    char first[64] = "", id[64], prev[64] = "";
    int ok = 0, distinct = 1;
    for (int i = 0; i < 100 && bytes; i++) {
        post_upload(port, "p.ply", bytes, blen, &r);
        ok += r.status == 201;
        json_str((char *)r.body, "\"upload\"", id, sizeof id);
        if (i == 0) snprintf(first, sizeof first, "%s", id);
        if (!strcmp(id, prev)) distinct = 0;
        snprintf(prev, sizeof prev, "%s", id);
        reply_free(&r);
    }
    CHECK(t, ok == 100 && distinct, "%d of 100 uploads answered 201 (distinct ids: %d)", ok, distinct);
    http(port, "GET", "/api/info", NULL, NULL, 0, &r);
    int held = 0;
    for (const char *p = (char *)r.body; p && (p = strstr(p, "\"upload:")); p++) held++;
    CHECK(t, held == PN_SERVE_MAX_UPLOADS, "the server holds %d uploads (limit %d)", held, PN_SERVE_MAX_UPLOADS);
    CHECK(t, !strstr((char *)r.body, first), "the least recently used upload %s is still held", first);
    reply_free(&r);
    char body[200];
    snprintf(body, sizeof body, "{\"source\":\"%s\"}", first);
    post_json(port, "/api/sessions", body, &r);
    expect_error(t, "a freed upload", &r, 404, "upload it again");
    reply_free(&r);
    /* an upload goes with the session that first used it */
    char sid[64] = "", path[200];
    CHECK(t, open_session(t, port, prev, sid), "a session on the last upload");
    snprintf(path, sizeof path, "/api/s/%s/close", sid);
    post_json(port, path, "{}", &r);
    reply_free(&r);
    snprintf(body, sizeof body, "{\"source\":\"%s\"}", prev);
    post_json(port, "/api/sessions", body, &r);
    expect_error(t, "the upload of a closed session", &r, 404, "no upload");
    reply_free(&r);
    /* the vertex and face caps: 413 with the limit */
    pn_mesh big;
    CHECK_OK(t, pn_icosphere(&big, 4, 1.0));   /* 2562 vertices */
    char bp[1200];
    snprintf(bp, sizeof bp, "%s/big.ply", f.dir);
    CHECK_OK(t, pn_mesh_write(&big, bp, NULL, NULL));
    pn_mesh_free(&big);
    pn_free(bytes);
    bytes = NULL;
    CHECK_OK(t, pn_read_file(bp, (size_t)1 << 24, &bytes, &blen));
    post_upload(port, "big.ply", bytes, blen, &r);
    expect_error(t, "an upload over the vertex cap", &r, 413, "limit is 1000 vertices");
    reply_free(&r);
    pn_free(bytes);
    pn_server_close(s);
    /* an upload unused for the TTL is freed by the sweeper */
    f.cfg.upload_ttl_s = 0.3;
    if (!(s = start(t, &f))) { pn_mesh_free(&f.X); return; }
    CHECK_OK(t, pn_read_file(f.pose, (size_t)1 << 24, &bytes, &blen));
    post_upload(pn_server_port(s), "p.ply", bytes, blen, &r);
    json_str((char *)r.body, "\"upload\"", id, sizeof id);
    reply_free(&r);
    sleep_s(1.0);
    snprintf(body, sizeof body, "{\"source\":\"%s\"}", id);
    post_json(pn_server_port(s), "/api/sessions", body, &r);
    expect_error(t, "an upload past its TTL", &r, 404, "no upload");
    reply_free(&r);
    pn_free(bytes);
    pn_server_close(s);
    pn_mesh_free(&f.X);
}

PN_TEST(serve, memory_budget) {
    fixture f;
    fixture_init(t, &f);
    /* an estimate of 1 MB per vertex: the budget holds two sessions of the 162-vertex sphere */
    f.cfg.bytes_per_vertex = (size_t)1 << 20;
    f.cfg.mem_budget = (size_t)(2.5 * 162) << 20;
    f.cfg.max_json = (size_t)64 << 10;
    pn_server *s = start(t, &f);
    if (!s) { pn_mesh_free(&f.X); return; }
    const int port = pn_server_port(s);
    const size_t hn = (size_t)256 << 10;   /* a JSON object of 256 KiB, over the 64 KiB cap */
    char *huge = pn_malloc(hn + 1);
    if (huge) {
        memset(huge, ' ', hn);
        huge[0] = '{';
        huge[hn - 1] = '}';
        huge[hn] = 0;
    }
    char sids[12][64], path[256];
    int opened = 0, over = 0, refused_json = 0, refused_type = 0;
    http_reply r;
    double t0 = pn_now();
    for (int i = 0; i < 12 && pn_now() - t0 < 60; i++) {   /* the hostile mix, bounded */
        sids[i][0] = 0;
        opened += open_session(t, port, "default", sids[i]);
        over += pn_server_session_bytes(s) > f.cfg.mem_budget;
        post_json(port, "/api/sessions", huge ? huge : "{}", &r);
        refused_json += r.status == 413;
        reply_free(&r);
        http(port, "POST", "/api/sessions", "Content-Type: text/plain\r\n", "{}", 2, &r);
        refused_type += r.status == 415;
        reply_free(&r);
        snprintf(path, sizeof path, "/api/s/%.40s/codes", sids[i]);
        post_json(port, path, "{\"pose\":\"pose:0:0\"}", &r);   /* an encoding: its own share */
        char job[64], res[512];
        json_str((char *)r.body, "\"job\"", job, sizeof job);
        reply_free(&r);
        if (job[0]) wait_job(t, port, sids[i], job, res, sizeof res);
        over += pn_server_session_bytes(s) > f.cfg.mem_budget;
    }
    CHECK(t, opened == 12, "%d of 12 sessions opened", opened);
    CHECK(t, over == 0, "the held memory went over the budget %d times", over);
    CHECK(t, refused_json == 12 && refused_type == 12, "JSON over the cap refused %d/12, text/plain %d/12",
          refused_json, refused_type);
    sleep_s(0.5);   /* the last encodings end */
    int live = 0, told = 0;
    for (int i = 0; i < 12; i++) {
        snprintf(path, sizeof path, "/api/s/%.40s", sids[i]);
        http(port, "GET", path, NULL, NULL, 0, &r);
        live += r.status == 200;
        told += r.status == 410 && strstr((char *)r.body, "memory budget") != NULL;
        reply_free(&r);
    }
    CHECK(t, live <= 2 && live >= 1 && live + told == 12,
          "%d sessions live, %d closed with the budget's message (of 12)", live, told);
    pn_free(huge);
    pn_server_close(s);
    /* idle expiry on a timer */
    f.cfg.idle_s = 0.5;
    f.cfg.mem_budget = 0;
    if (!(s = start(t, &f))) { pn_mesh_free(&f.X); return; }
    char sid[64] = "";
    CHECK(t, open_session(t, pn_server_port(s), "default", sid), "session");
    sleep_s(1.5);
    snprintf(path, sizeof path, "/api/s/%s", sid);
    http(pn_server_port(s), "GET", path, NULL, NULL, 0, &r);
    expect_error(t, "an idle session", &r, 410, "unused");
    reply_free(&r);
    CHECK(t, pn_server_session_bytes(s) == 0, "the expired session still holds %zu bytes",
          pn_server_session_bytes(s));
    pn_server_close(s);
    pn_mesh_free(&f.X);
}

/* ---- a short concurrent load (what `make tsan` runs under ThreadSanitizer) ----------------- */

typedef struct load_arg {
    int          port, nv, ok, bad;
    const unsigned char *upload;
    size_t       upload_len;
} load_arg;

static void *load_client(void *p) {
    load_arg *a = p;
    char sid[64] = "", job[64], path[200], res[1024];
    http_reply r;
    if (!open_session(NULL, a->port, "default", sid)) { a->bad++; return NULL; }
    snprintf(path, sizeof path, "/api/s/%s/codes", sid);
    for (int i = 0; i < 100; i++) {   /* 503 while 4 jobs run: retried, bounded */
        post_json(a->port, path, "{\"pose\":\"pose:0:0\"}", &r);
        int busy = r.status == 503;
        json_str((char *)r.body, "\"job\"", job, sizeof job);
        reply_free(&r);
        if (!busy) break;
        sleep_s(0.02);
    }
    if (!job[0] || !wait_job(NULL, a->port, sid, job, res, sizeof res)) { a->bad++; return NULL; }
    for (int i = 0; i < 25; i++) {
        snprintf(path, sizeof path, "/api/s/%s/decode", sid);
        post_json(a->port, path, "{\"op\":\"partial\",\"target\":\"c1\",\"alpha\":0.3}", &r);
        if (r.status == 200 && r.len == (size_t)a->nv * 12) a->ok++;
        else a->bad++;
        reply_free(&r);
        http(a->port, "GET", "/api/info", "Host: evil.example\r\n", NULL, 0, &r);
        a->bad += r.status != 421;
        reply_free(&r);
    }
    post_upload(a->port, "p.ply", a->upload, a->upload_len, &r);
    a->bad += r.status != 201;
    reply_free(&r);
    snprintf(path, sizeof path, "/api/s/%s/close", sid);
    post_json(a->port, path, "{}", &r);
    a->bad += r.status != 200;
    reply_free(&r);
    return NULL;
}

PN_TEST(serve, concurrent_load) {
    fixture f;
    fixture_init(t, &f);
    f.cfg.idle_s = 5;   /* the sweeper runs beside the clients (every 1.25 s) */
    f.cfg.upload_ttl_s = 5;
    pn_server *s = start(t, &f);
    if (!s) { pn_mesh_free(&f.X); return; }
    unsigned char *bytes = NULL;
    size_t blen = 0;
    CHECK_OK(t, pn_read_file(f.pose, (size_t)1 << 24, &bytes, &blen));
    enum { N = 6 };
    pthread_t th[N];
    load_arg a[N];
    int started[N];
    for (int i = 0; i < N; i++) {
        a[i] = (load_arg){pn_server_port(s), f.X.nv, 0, 0, bytes, blen};
        started[i] = pthread_create(&th[i], NULL, load_client, &a[i]) == 0;
    }
    int ok = 0, bad = 0;
    for (int i = 0; i < N; i++) {
        if (started[i]) pthread_join(th[i], NULL);
        else bad++;
        ok += a[i].ok;
        bad += a[i].bad;
    }
    CHECK(t, ok == 25 * N && bad == 0, "%d of %d decodes answered, %d other failures", ok, 25 * N, bad);
    pn_free(bytes);
    pn_server_close(s);
    pn_mesh_free(&f.X);
}
