/* src/serve/serve.h — `pandas serve`: the editing session (edit/session.h) behind a local HTTP
 * server (libmicrohttpd) with a JSON + binary API and one page (web/, bundled into BUILD/web).
 * The API, the security rules and the limits are in docs/serve.md.
 *
 * Two layers:
 *   pn_serve_request_handle  the whole API as a function of one request (method, path, token,
 *                     Host, Origin, Content-Type, body): no socket, no file path taken from the
 *                     request; pn_serve_handle is the in-process form (the fuzz target's);
 *   pn_server_listen  the HTTP front (src/serve/http.c): a thread pool answering on host:port,
 *                     bodies capped (413 past it), connections limited and timed out.
 * A sweeper thread (src/serve/limits.c) closes idle sessions and frees old uploads.
 * Slow work (opening a session: operators + source encoding; encoding a pose) runs in job
 * threads that the page polls (GET /api/s/SID/jobs/ID, only through the job's session); decodes run in the request's thread under the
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

/* Defaults of the limits (docs/serve.md "Limits"); each is a field of pn_serve_config (0 = the
 * default) and an option of `pandas serve`.  Chosen so that the worst request mix stays well
 * inside a 24 GiB machine: sessions and encodings within mem_budget, request bodies buffered
 * within PN_SERVE_BODY_BUDGET, JSON parsing within 4 threads x max_json x ~40. */
#define PN_SERVE_MAX_BODY     ((size_t)32 << 20)   /* mesh uploads */
#define PN_SERVE_MAX_JSON     ((size_t)4 << 20)    /* every other body (JSON) */
#define PN_SERVE_MAX_VERTICES 200000               /* uploads: more is a 413 */
#define PN_SERVE_MAX_FACES    400000
#define PN_SERVE_MEM_BUDGET   ((size_t)8 << 30)    /* sessions + running encodings (estimate) */
#define PN_SERVE_BYTES_PER_VERTEX ((size_t)25000)  /* the estimate of a session per vertex */
#define PN_SERVE_IDLE_S       1800.0               /* a session unused this long is closed */
#define PN_SERVE_UPLOAD_TTL_S 1800.0               /* an upload unused this long is freed */
#define PN_SERVE_CONNECTIONS  512                  /* open connections at once */
#define PN_SERVE_PER_IP       256                  /* open connections from one address */
#define PN_SERVE_TIMEOUT_S    15                   /* a connection silent this long is closed */
#define PN_SERVE_BODY_BUDGET  ((size_t)256 << 20)  /* request bytes buffered at once, all clients */
#define PN_SERVE_MAX_SESSIONS 16
#define PN_SERVE_MAX_CODES    256                  /* encoded poses per session */
#define PN_SERVE_MAX_UPLOADS  64                   /* held at once; the least recently used goes */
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
    int         no_token;      /* 1: no token (every API request carries one otherwise) */
    int         max_sessions;  /* 0 = PN_SERVE_MAX_SESSIONS */
    size_t      max_body;      /* upload bodies; 0 = PN_SERVE_MAX_BODY */
    size_t      max_json;      /* other bodies; 0 = PN_SERVE_MAX_JSON */
    int         max_vertices;  /* 0 = PN_SERVE_MAX_VERTICES */
    int         max_faces;     /* 0 = PN_SERVE_MAX_FACES */
    size_t      mem_budget;    /* bytes; 0 = PN_SERVE_MEM_BUDGET */
    size_t      bytes_per_vertex; /* 0 = PN_SERVE_BYTES_PER_VERTEX */
    double      idle_s;        /* 0 = PN_SERVE_IDLE_S */
    double      upload_ttl_s;  /* 0 = PN_SERVE_UPLOAD_TTL_S */
    int         max_connections, per_ip, timeout_s;   /* 0 = the defaults above */
    int         sync_jobs;     /* 1: jobs run inside the request, no sweeper thread (fuzzing) */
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

/* One request as the HTTP front sees it.  host: the Host header, "" when absent; NULL marks an
 * in-process call (tests, the fuzz target): Host, Origin, Sec-Fetch-Site and Content-Type are
 * then not checked, the token still is. */
typedef struct pn_serve_request {
    const char          *method, *path;   /* path without the query ("/api/info") */
    const char          *token;           /* ?token= or X-Pandas-Token; NULL = none */
    const char          *host, *origin, *fetch_site, *content_type;   /* NULL = absent */
    const unsigned char *body;            /* len bytes (may be NULL when 0) */
    size_t               len;
} pn_serve_request;

/* Answers one request.  Thread-safe.  *r is written (free with pn_serve_response_free).
 * Refused before any route: a Host other than localhost / the loopback / the bound address
 * (421), a state-changing request from another origin (403), a JSON request without
 * Content-Type: application/json or an upload without application/octet-stream (415), a
 * missing or wrong token (403), a body over its cap (413). */
void pn_serve_request_handle(pn_server *s, const pn_serve_request *q, pn_serve_response *r);
/* The same as an in-process call (host = NULL): method, path, token, body. */
void pn_serve_handle(pn_server *s, const char *method, const char *path, const char *token,
                     const unsigned char *body, size_t len, pn_serve_response *r);
void pn_serve_response_free(pn_serve_response *r);

/* The largest body a request to path may have: max_body for uploads, else max_json. */
size_t pn_server_max_body(const pn_server *s, const char *path);
/* The bytes the open sessions and running encodings hold by the estimate (<= mem_budget). */
size_t pn_server_session_bytes(const pn_server *s);

#endif
