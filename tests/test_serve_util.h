/* tests/test_serve_util.h — helpers of the `pandas serve` tests (tests/test_serve*.c): one
 * HTTP/1.0 request to 127.0.0.1 over a socket (every request carries the token set by
 * serve_test_token unless it is NULL), job polling through its session, a tiny model and
 * dataset (icosphere template + one pose) in a test folder.  Replies own their body (free with
 * reply_free).
 */
#ifndef PN_TESTS_TEST_SERVE_UTIL_H
#define PN_TESTS_TEST_SERVE_UTIL_H

#include "test_util.h"
#include "mesh/mesh.h"

#include <stddef.h>

typedef struct http_reply {
    int            status;   /* -1: the connection failed; -2: no HTTP reply (closed) */
    unsigned char *body;     /* pn_malloc, NUL-terminated */
    size_t         len;
    char           head[2048];
} http_reply;

/* The token every later request carries as X-Pandas-Token (NULL = none; copied). */
void serve_test_token(const char *token);
void reply_free(http_reply *r);
/* One request; extra_headers: "Name: value\r\n" lines or NULL; a "Host: 127.0.0.1" header is
 * sent unless extra_headers has its own Host. */
void http(int port, const char *method, const char *path, const char *extra_headers,
          const void *body, size_t len, http_reply *r);
/* POST with Content-Type: application/json; an upload with application/octet-stream. */
void post_json(int port, const char *path, const char *json, http_reply *r);
void post_upload(int port, const char *name, const void *body, size_t len, http_reply *r);
/* Polls job id of session sid until it leaves "running" (at most 60 s); 1 when done, its body
 * in result.  These two check through t; t = NULL (from a client thread) only returns. */
int wait_job(pn_test_ctx *t, int port, const char *sid, const char *id, char *result, size_t n);
/* The integer after key ("\"nv\":"), -1 when absent; the string value of key ("\"job\"") into
 * out (n bytes), "" when absent. */
int json_int(const char *text, const char *key);
void json_str(const char *text, const char *key, char *out, size_t n);
/* A 4xx with an {"error": ...} body that contains needle (NULL: any). */
void expect_error(pn_test_ctx *t, const char *what, const http_reply *r, int status,
                  const char *needle);
/* dir/m.safetensors (a tiny model), dir/data/{templates/s1_rest.ply, poses/s1_up.ply}; *X is the
 * template (caller frees). */
void make_files(pn_test_ctx *t, const char *dir, pn_mesh *X);
/* Opens a session on source (JSON string value; 503 retried for 4 s) and waits for it: its id
 * into sid (33 bytes); 1 on success. */
int open_session(pn_test_ctx *t, int port, const char *source, char *sid);

#endif
