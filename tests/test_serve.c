/* tests/test_serve.c — `pandas serve` through the real HTTP server on a loopback port chosen at
 * run time (src/serve/): start; the page and /api/info; a session opened by a job; a pose encoded
 * by a job; a masked decode equal to the library's pn_edit_partial on the same files (raw
 * Float32Array), alpha 0 giving X; the mask export reading back as the painted faces; the
 * command line; bad requests (bad JSON, NaN, out-of-range numbers, wrong mask size, unknown
 * ids, a mesh that does not parse, a body over the cap, wrong methods, paths outside the API)
 * each answered with its 4xx and a message; the token (by default, --no-token); shutdown (the
 * port refuses afterwards).  The security rules and limits: tests/test_serve_security.c.
 * Also pn_edit_code_with == pn_edit_code. */
#include "test_serve_util.h"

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
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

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
    serve_test_token(pn_server_token(s));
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
    char sid[64] = "", job[64];
    json_str((char *)r.body, "\"session\"", sid, sizeof sid);
    json_str((char *)r.body, "\"job\"", job, sizeof job);
    reply_free(&r);
    CHECK(t, strlen(sid) == 32 && strspn(sid, "0123456789abcdef") == 32, "session id '%s'", sid);
    CHECK(t, strlen(job) == 32 && strspn(job, "0123456789abcdef") == 32, "job id '%s'", job);
    wait_job(t, port, sid, job, res, sizeof res);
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
    json_str((char *)r.body, "\"job\"", job, sizeof job);
    reply_free(&r);
    wait_job(t, port, sid, job, res, sizeof res);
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
        json_str((char *)r.body, "\"job\"", job, sizeof job);
        CHECK(t, r.status == 202, "transfer code: %d %s", r.status, r.body);
        reply_free(&r);
        wait_job(t, port, sid, job, res, sizeof res);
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
    snprintf(path, sizeof path, "%s/jobs/x", base);
    http(port, "GET", path, NULL, NULL, 0, &r);
    expect_error(t, "job id", &r, 404, "no job");
    reply_free(&r);
    snprintf(path, sizeof path, "%s/codes", base);
    post_json(port, path, "{\"pose\":\"pose:7:0\"}", &r);
    expect_error(t, "unknown pose", &r, 404, "pose");
    reply_free(&r);
    post_json(port, "/api/sessions", "{\"source\":\"/etc/passwd\"}", &r);
    expect_error(t, "source path", &r, 400, "source id");
    reply_free(&r);
    post_upload(port, "junk.ply", "ply\nformat nonsense\n", 19, &r);
    expect_error(t, "upload that does not parse", &r, 400, "junk.ply");
    reply_free(&r);
    post_upload(port, "..%2Fx.ply", "ply\n", 4, &r);
    CHECK(t, r.status == 400, "upload name with a slash: %d", r.status);
    reply_free(&r);
    {
        size_t big = (size_t)2 << 20;
        char *b = pn_malloc(big);
        if (b) memset(b, ' ', big);
        post_upload(port, "big.ply", b, b ? big : 0, &r);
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
        post_upload(port, "my_pose.ply", bytes, blen, &r);
        char uid[64];
        json_str((char *)r.body, "\"upload\"", uid, sizeof uid);
        CHECK(t, r.status == 201 && strlen(uid) == 39 && !strncmp(uid, "upload:", 7) &&
                     strspn(uid + 7, "0123456789abcdef") == 32, "upload: %d %s", r.status, r.body);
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

    /* the token: required by default (32 hex digits), on every API request, not on the page */
    serve_test_token(NULL);
    CHECK_OK(t, pn_server_open(&s, &cfg));
    if (s) {
        CHECK_OK(t, pn_server_listen(s));
        const int p2 = pn_server_port(s);
        CHECK(t, strlen(pn_server_token(s)) == 32, "token '%s'", pn_server_token(s));
        http(p2, "GET", "/api/info", NULL, NULL, 0, &r);
        expect_error(t, "no token", &r, 403, "token");
        reply_free(&r);
        post_json(p2, "/api/sessions", "{}", &r);
        expect_error(t, "no token, POST", &r, 403, "token");
        reply_free(&r);
        http(p2, "GET", "/api/info?token=wrong", NULL, NULL, 0, &r);
        expect_error(t, "wrong token", &r, 403, "token");
        reply_free(&r);
        char tk[40];
        snprintf(tk, sizeof tk, "%s", pn_server_token(s));
        tk[31] = tk[31] == '0' ? '1' : '0';   /* one digit off */
        snprintf(path, sizeof path, "/api/info?token=%s", tk);
        http(p2, "GET", path, NULL, NULL, 0, &r);
        expect_error(t, "token one digit off", &r, 403, "token");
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
        http(p2, "GET", "/", NULL, NULL, 0, &r);
        CHECK(t, r.status == 200, "the page without the token: %d", r.status);
        reply_free(&r);
        pn_server_close(s);
    }
    cfg.no_token = 1;   /* --no-token */
    CHECK_OK(t, pn_server_open(&s, &cfg));
    if (s) {
        CHECK_OK(t, pn_server_listen(s));
        CHECK(t, pn_server_token(s)[0] == 0, "no_token: a token '%s'", pn_server_token(s));
        http(pn_server_port(s), "GET", "/api/info", NULL, NULL, 0, &r);
        CHECK(t, r.status == 200, "no_token: %d", r.status);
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
    /* a FIFO as the model or the source: a clear error at once, never a hang */
    char dir[1024], model[1200], fifo[1200];
    snprintf(dir, sizeof dir, "%s", pn_test_tmpdir(t));
    pn_mesh X;
    make_files(t, dir, &X);
    pn_mesh_free(&X);
    snprintf(model, sizeof model, "%s/m.safetensors", dir);
    snprintf(fifo, sizeof fifo, "%s/fifo.ply", dir);
    CHECK(t, mkfifo(fifo, 0600) == 0, "mkfifo");
    cfg.model_path = model;
    cfg.source_path = fifo;
    cfg.cache_dir = "";
    st = pn_server_open(&s, &cfg);
    CHECK(t, st != PN_OK && strstr(pn_last_error(), "fifo.ply: not a regular file"),
          "a FIFO source: %s", st == PN_OK ? "accepted" : pn_last_error());
    if (st == PN_OK) pn_server_close(s);
    cfg.model_path = fifo;
    st = pn_server_open(&s, &cfg);
    CHECK(t, st != PN_OK && strstr(pn_last_error(), "not a regular file (a FIFO)"),
          "a FIFO model: %s", st == PN_OK ? "accepted" : pn_last_error());
    if (st == PN_OK) pn_server_close(s);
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
