/* src/serve/serve.h — `pandas serve`: the editing session (edit/session.h) behind a local HTTP
 * server (libmicrohttpd) with a JSON + binary API and one page (web/, bundled into BUILD/web).
 * The API, the security rules and the limits are in docs/serve.md.
 *
 * Two layers:
 *   pn_serve_handle   the whole API as a function of (method, path, token, body): no socket, no
 *                     file path taken from the request (what the tests and the fuzz target call);
 *   pn_server_listen  the HTTP front (src/serve/http.c): a thread pool answering on host:port,
 *                     bodies capped at cfg.max_body (413 past it).
 * Slow work (opening a session: operators + source encoding; encoding a pose) runs in job
 * threads that the page polls (GET /api/jobs/ID); decodes run in the request's thread under the
 * session's lock, so clients never share an editing state (each session has its own pn_edit).
 *
 * Ownership: pn_server_open allocates the server (free with pn_server_close, which stops the
 * HTTP front, waits for running jobs and frees everything; NULL is a no-op).  The config's
 * strings are copied.  pn_serve_response.body is owned by the response (pn_serve_response_free).
 * Failure: pn_server_open fails (PN_ERR_IO / FORMAT / INVALID, message naming the file) when the
 * model, the dataset or the assets cannot be read; pn_server_listen fails (PN_ERR_IO) when the
 * address cannot be bound.  pn_serve_handle never fails: every problem is a 4xx/5xx response
 * with a JSON {"error": "..."} body.
 */
#ifndef PN_SERVE_SERVE_H
#define PN_SERVE_SERVE_H

#include "core/pn.h"

#include <stddef.h>

#define PN_SERVE_MAX_BODY     ((size_t)32 << 20)   /* request bodies (uploads included) */
#define PN_SERVE_MAX_SESSIONS 16
#define PN_SERVE_MAX_CODES    256                  /* encoded poses per session */
#define PN_SERVE_MAX_UPLOADS  64
#define PN_SERVE_MAX_LAYERS   16                   /* mix layers */
#define PN_SERVE_MAX_JOBS     4                    /* jobs running at once (others: 503) */

typedef struct pn_serve_config {
    const char *model_path;    /* required: a .safetensors model */
    const char *source_path;   /* the default source; NULL = the first template of data_dir */
    const char *data_dir;      /* a dataset (templates, poses, parts, named masks); may be NULL */
    const char *cache_dir;     /* operator cache: NULL = default, "" = none */
    const char *assets_dir;    /* folder with index.html and app.js; NULL = a placeholder page */
    const char *host;          /* address to bind; NULL = "127.0.0.1" */
    int         port;          /* 0 = a free port chosen by the system (pn_server_port) */
    int         require_token; /* 1: every API request must carry the random token */
    int         max_sessions;  /* 0 = PN_SERVE_MAX_SESSIONS */
    size_t      max_body;      /* 0 = PN_SERVE_MAX_BODY */
    int         sync_jobs;     /* 1: jobs run inside the request (tests, fuzzing) */
    int         quiet;         /* 1: no log lines on stderr */
} pn_serve_config;

typedef struct pn_server pn_server;

typedef struct pn_serve_response {
    int            status;     /* HTTP status */
    const char    *type;       /* Content-Type (static string) */
    unsigned char *body;       /* owned (pn_malloc); may be NULL when len = 0 */
    size_t         len;
    double         decode_ms;  /* > 0 on decodes: sent as X-Decode-Ms */
    const char    *filename;   /* attachment name for exports (static string), or NULL */
} pn_serve_response;

/* Reads the model (to check it), the dataset and the assets; starts no thread. */
pn_status pn_server_open(pn_server **out, const pn_serve_config *cfg);
/* Starts the HTTP front on cfg.host:cfg.port. */
pn_status pn_server_listen(pn_server *s);
/* The bound port (after pn_server_listen), the token ("" when none is required). */
int pn_server_port(const pn_server *s);
const char *pn_server_token(const pn_server *s);
/* Stops the front, joins the jobs, frees the server and its sessions. */
void pn_server_close(pn_server *s);

/* One request.  path: the URL path without the query ("/api/info"); token: the one presented
 * (query ?token= or header X-Pandas-Token; NULL = none); body: len bytes (may be NULL when 0).
 * Thread-safe.  *r is written (free with pn_serve_response_free). */
void pn_serve_handle(pn_server *s, const char *method, const char *path, const char *token,
                     const unsigned char *body, size_t len, pn_serve_response *r);
void pn_serve_response_free(pn_serve_response *r);

/* The largest body a request may have (the config's, or the default). */
size_t pn_server_max_body(const pn_server *s);

#endif
