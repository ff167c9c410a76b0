/* tests/test_serve_util.c — helpers of the `pandas serve` tests (test_serve_util.h). */
#include "test_serve_util.h"

#include "core/fileio.h"
#include "geom/primitives.h"
#include "model/model_io.h"

#include <arpa/inet.h>
#include <math.h>
#include <netinet/in.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

static char g_token[64];

/* A check when t is given; NULL (a client thread of a load test) only returns the result. */
#define SCHECK(t, cond, ...) ((t) ? CHECK((t), (cond), __VA_ARGS__) : (cond))

void serve_test_token(const char *token) { snprintf(g_token, sizeof g_token, "%s", token ? token : ""); }

void reply_free(http_reply *r) { pn_free(r->body); memset(r, 0, sizeof *r); }

void http(int port, const char *method, const char *path, const char *extra_headers,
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
    char head[2048], tok[128] = "";
    if (g_token[0]) snprintf(tok, sizeof tok, "X-Pandas-Token: %s\r\n", g_token);
    const char *ex = extra_headers ? extra_headers : "";
    int own_host = strstr(ex, "Host:") != NULL;
    int hn = snprintf(head, sizeof head, "%s %s HTTP/1.0\r\n%sContent-Length: %zu\r\n%s%s\r\n",
                      method, path, own_host ? "" : "Host: 127.0.0.1\r\n", len, tok, ex);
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

void post_json(int port, const char *path, const char *json, http_reply *r) {
    http(port, "POST", path, "Content-Type: application/json\r\n", json, strlen(json), r);
}

void post_upload(int port, const char *name, const void *body, size_t len, http_reply *r) {
    char path[256];
    snprintf(path, sizeof path, "/api/uploads/%s", name);
    http(port, "POST", path, "Content-Type: application/octet-stream\r\n", body, len, r);
}

int wait_job(pn_test_ctx *t, int port, const char *sid, const char *id, char *result, size_t n) {
    char path[160];
    snprintf(path, sizeof path, "/api/s/%s/jobs/%s", sid, id);
    for (int i = 0; i < 6000; i++) {
        http_reply r;
        http(port, "GET", path, NULL, NULL, 0, &r);
        int running = r.status == 200 && strstr((char *)r.body, "\"running\"");
        int done = r.status == 200 && strstr((char *)r.body, "\"done\"");
        if (!running) {
            snprintf(result, n, "%s", r.body ? (char *)r.body : "");
            (void)SCHECK(t, done, "job %s: %d %s", id, r.status, r.body ? (char *)r.body : "");
            reply_free(&r);
            return done;
        }
        reply_free(&r);
        struct timespec ts = {0, 10000000};
        nanosleep(&ts, NULL);
    }
    (void)SCHECK(t, 0, "job %s still running after 60 s", id);
    return 0;
}

int json_int(const char *text, const char *key) {
    const char *p = strstr(text, key);
    return p ? atoi(p + strlen(key)) : -1;
}

void json_str(const char *text, const char *key, char *out, size_t n) {
    out[0] = 0;
    const char *p = text ? strstr(text, key) : NULL;
    if (!p) return;
    p += strlen(key);
    while (*p == ':' || *p == ' ') p++;
    if (*p != '"') return;
    p++;
    size_t k = 0;
    while (p[k] && p[k] != '"' && k + 1 < n) k++;
    snprintf(out, n, "%.*s", (int)k, p);
}

int open_session(pn_test_ctx *t, int port, const char *source, char *sid) {
    char body[200], job[64], res[4096];
    snprintf(body, sizeof body, "{\"source\":\"%s\"}", source);
    http_reply r;
    for (int i = 0; i < 200; i++) {   /* 503: every job slot busy (a load test): retried, bounded */
        post_json(port, "/api/sessions", body, &r);
        if (r.status != 503) break;
        reply_free(&r);
        struct timespec ts = {0, 20000000};
        nanosleep(&ts, NULL);
    }
    (void)SCHECK(t, r.status == 202, "sessions (%s): %d %s", source, r.status, r.body ? (char *)r.body : "");
    json_str((char *)r.body, "\"session\"", sid, 33);
    json_str((char *)r.body, "\"job\"", job, sizeof job);
    reply_free(&r);
    return sid[0] && job[0] && wait_job(t, port, sid, job, res, sizeof res);
}

/* A 4xx with an {"error": ...} body that contains needle. */
void expect_error(pn_test_ctx *t, const char *what, const http_reply *r, int status,
                         const char *needle) {
    CHECK(t, r->status == status, "%s: status %d, expected %d (%s)", what, r->status, status,
          r->body ? (char *)r->body : "");
    CHECK(t, r->body && strstr((char *)r->body, "\"error\"") &&
                 (!needle || strstr((char *)r->body, needle)),
          "%s: body '%s' lacks \"%s\"", what, r->body ? (char *)r->body : "", needle ? needle : "error");
}

void make_files(pn_test_ctx *t, const char *dir, pn_mesh *X) {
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

