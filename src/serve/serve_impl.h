/* src/serve/serve_impl.h — the server's state, shared by server.c (open/close, routes),
 * tables.c (sessions, uploads, the memory budget, the sweeper), jobs.c (jobs), guard.c (the
 * checks every request passes, random ids), edits.c (decode requests, exports, command lines)
 * and http.c (the libmicrohttpd front).  Private to src/serve/.
 *
 * Locking: srv->lock guards the tables (sessions, jobs, uploads) and the reference counts; a
 * session's own lock guards its pn_edit and its codes.  Never take srv->lock while holding a
 * session lock.
 */
#ifndef PN_SERVE_IMPL_H
#define PN_SERVE_IMPL_H

#include "serve/serve.h"
#include "data/dataset.h"
#include "edit/session.h"

#include <pthread.h>

struct cJSON;

enum { SESS_OPENING = 0, SESS_READY = 1, SESS_FAILED = 2 };

typedef struct srv_code {
    char     id[16];        /* "c1", ... */
    char     name[160];     /* shown on the page */
    char    *target_cmd;    /* the target's path as the command line names it (owned) */
    char    *pose_src_cmd;  /* transfer: the pose source's path, or NULL (owned) */
    pn_real *z;             /* r (owned) */
} srv_code;

typedef struct srv_mask_cache {
    uint64_t key;           /* hash of the binary mask and the width; 0 = empty slot */
    double  *m;             /* nf softened values (owned) */
} srv_mask_cache;

#define SRV_MASK_CACHE 20

#define SRV_ID_LEN 33   /* 32 hex digits (128 random bits) + NUL */

typedef struct srv_session {
    char            id[SRV_ID_LEN];
    int             refs;       /* srv->lock */
    int             closed;     /* srv->lock: removed from the table, freed at refs 0 */
    int             state;      /* lock */
    char            error[512];
    pthread_mutex_t lock;
    pn_edit_session S;
    char           *source_cmd; /* the source's path for command lines (owned) */
    char            source_name[160];
    int             subject;    /* dataset subject whose template is the source, or -1 */
    int             n_codes;
    srv_code        codes[PN_SERVE_MAX_CODES];
    srv_mask_cache  cache[SRV_MASK_CACHE];
    int             cache_next;
    double          last_used;  /* srv->lock */
    size_t          bytes;      /* srv->lock: its share of the memory budget (estimate) */
} srv_session;

typedef struct srv_upload {
    char   id[8 + SRV_ID_LEN];   /* "upload:<32 hex>"; "" = free slot */
    char   name[72];             /* display name (sanitised) */
    char   path[1100];           /* the server's own file in tmpdir */
    int    nv, nf;
    double last_used;
    char   owner[SRV_ID_LEN];    /* the first session that used it ("" none): freed with it */
} srv_upload;

/* A session closed by the server (idle, memory budget, table full): its id and why, so that a
 * later request for it answers 410 with the reason. */
typedef struct srv_closed {
    char id[SRV_ID_LEN];
    char why[200];
} srv_closed;

#define SRV_CLOSED 64

enum { JOB_OPEN = 0, JOB_CODE = 1 };
enum { JOB_RUNNING = 0, JOB_DONE = 1, JOB_FAILED = 2 };

typedef struct srv_job {
    char         id[SRV_ID_LEN];   /* "" = free slot */
    char         sid[SRV_ID_LEN];  /* the session it belongs to (the only one that reads it) */
    uint64_t     seq;       /* start order (the oldest finished slot is reused first) */
    int          kind, state, thread_live;
    double       progress;
    char         stage[64];
    char         error[512];
    char         result[256];   /* JSON object text when done */
    pthread_t    th;
    struct pn_server *srv;
    srv_session *sess;      /* a reference */
    size_t       reserved;  /* bytes of the memory budget it holds while running */
    char        *path;      /* source (open) or target (code) file (owned) */
    char        *pose_src;  /* transfer pose source file or NULL (owned) */
    char        *target_cmd, *pose_src_cmd;  /* for command lines (owned) */
    char         name[160];
} srv_job;

#define SRV_JOBS 64

struct pn_server {
    pn_serve_config cfg;           /* strings point into the copies below */
    char           *model_path, *source_path, *data_dir, *cache_dir, *assets_dir, *host;
    char            cache[1024];   /* resolved cache dir ("" none) */
    char            token[40];
    char            tmpdir[1024];
    pn_dataset      data;
    int             have_data;
    int             default_subject;   /* subject whose template is the default source, or -1 */
    int             k_eig, latent;
    unsigned char  *index_html, *app_js;
    size_t          index_len, app_len;
    pthread_mutex_t lock;
    srv_session   **sessions;      /* max_sessions slots */
    srv_job         jobs[SRV_JOBS];
    uint64_t        next_job;
    int             running_jobs;
    srv_upload      uploads[PN_SERVE_MAX_UPLOADS];
    srv_closed      closed[SRV_CLOSED];
    int             closed_next;
    size_t          session_bytes; /* lock: reserved by sessions and running jobs */
    size_t          body_bytes;    /* request bytes buffered by the front (atomic) */
    pthread_t       sweeper;
    int             sweeper_live, stopping;   /* stopping: lock */
    pthread_cond_t  wake;          /* with lock: wakes the sweeper (to stop) */
    void           *daemon;        /* struct MHD_Daemon * */
    int             port;
    uint64_t        counter;
};

/* ---- server.c ------------------------------------------------------------------------------ */
/* A source id (default, template:N, upload:ID) -> its file (the server's own, never the
 * request's text), its command-line path, a display name and the dataset subject (or -1); an
 * upload named is marked used (and owned by session claim when it has no owner; claim may be
 * NULL).  0 on success, else an error response. */
int srv_resolve_source(pn_server *s, const char *id, const char *claim, char *path, size_t n,
                       char *cmd, size_t ncmd, char *name, size_t nname, int *subject,
                       pn_serve_response *r);
/* A pose id ("pose:S:T", or a source id) -> file, command path, display name. */
int srv_resolve_pose(pn_server *s, const char *id, const char *claim, char *path, size_t n,
                     char *cmd, size_t ncmd, char *name, size_t nname, pn_serve_response *r);
/* Sets *r to status with {"error": message}. */
void srv_error(pn_serve_response *r, int status, const char *fmt, ...) PN_PRINTF(3, 4);
/* Sets *r to a JSON body (text is copied). */
void srv_json_text(pn_serve_response *r, int status, const char *text);
void srv_json(pn_serve_response *r, int status, const struct cJSON *j);
/* A unique file name in the server's private folder: tmpdir/<kind>-<n><ext>. */
void srv_temp_path(pn_server *s, const char *ext, char *buf, size_t n);
/* Reads a whole file into *data (pn_malloc) — only the server's own files. */
pn_status srv_read_file(const char *path, size_t max, unsigned char **data, size_t *len);

/* ---- guard.c ------------------------------------------------------------------------------- */
/* 32 hex digits from /dev/urandom (128 bits) into out[SRV_ID_LEN]. */
void srv_random_id(char *out);
/* The checks before any route (serve.h pn_serve_request_handle): 0 = pass, else *r is the
 * refusal. */
int srv_request_refused(const pn_server *s, const pn_serve_request *q, pn_serve_response *r);
/* 1 when path is an upload (its body a mesh file, its cap max_body). */
int srv_is_upload_path(const char *path);

/* ---- tables.c ------------------------------------------------------------------------------ */
/* Sessions: get takes a reference (NULL when none: *why then says why it is gone, or ""); put
 * drops it (freed at 0 once closed); close removes it from the table (why: NULL = by its page,
 * else recorded for later requests) and frees the uploads it owns. */
srv_session *srv_session_get(pn_server *s, const char *id, char *why, size_t nwhy);
void srv_session_put(pn_server *s, srv_session *ss);
void srv_session_close(pn_server *s, srv_session *ss, const char *why);
/* Puts a new session (refs = 1, the caller's) into a table slot, closing the least recently
 * used idle session when the table is full; 0 when every slot is in use. */
int srv_session_insert(pn_server *s, srv_session *ss);
void srv_session_free(pn_server *s, srv_session *ss);
/* The memory budget: reserves bytes, closing the least recently used idle sessions (not keep)
 * as needed; 0 on success, else PN_FAIL with the message. */
pn_status srv_budget_reserve(pn_server *s, size_t bytes, const srv_session *keep);
void srv_budget_release(pn_server *s, size_t bytes);
/* Uploads: add takes a slot (the least recently used upload is freed when all are taken) and
 * writes the id; find copies its fields (marks it used, claims it) — 0 when there is none. */
void srv_upload_add(pn_server *s, const char *name, const char *path, int nv, int nf, char *id);
int srv_upload_find(pn_server *s, const char *id, const char *claim, srv_upload *out);
/* The sweeper thread (idle sessions, old uploads): start / stop (joins). */
pn_status srv_sweeper_start(pn_server *s);
void srv_sweeper_stop(pn_server *s);
/* One sweep at time now (the sweeper calls it; tests too). */
void srv_sweep(pn_server *s, double now);

/* ---- jobs.c -------------------------------------------------------------------------------- */
/* POST /api/sessions, POST /api/s/SID/codes, GET /api/s/SID/jobs/J. */
void srv_route_new_session(pn_server *s, const struct cJSON *body, pn_serve_response *r);
void srv_route_new_code(pn_server *s, srv_session *ss, const struct cJSON *body,
                        pn_serve_response *r);
void srv_job_status(pn_server *s, const srv_session *ss, const char *id, pn_serve_response *r);
/* Waits for every job thread and frees the jobs' strings (server close). */
void srv_jobs_join(pn_server *s);

/* ---- edits.c ------------------------------------------------------------------------------- */
/* POST /api/s/<sid>/<what> with what = decode, export/ply, export/obj, export/mask, command,
 * fill.  The session is READY and its lock is held. */
void srv_session_post(pn_server *s, srv_session *ss, const char *what, const struct cJSON *body,
                      pn_serve_response *r);

#endif
