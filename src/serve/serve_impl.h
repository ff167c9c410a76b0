/* src/serve/serve_impl.h — the server's state, shared by server.c (sessions, jobs, routes),
 * edits.c (decode requests, exports, command lines) and http.c (the libmicrohttpd front).
 * Private to src/serve/.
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

typedef struct srv_session {
    char            id[40];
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
    double          last_used;
} srv_session;

typedef struct srv_upload {
    char name[72];          /* display name (sanitised) */
    char path[1100];        /* the server's own file in tmpdir */
    int  nv, nf;
} srv_upload;

enum { JOB_OPEN = 0, JOB_CODE = 1 };
enum { JOB_RUNNING = 0, JOB_DONE = 1, JOB_FAILED = 2 };

typedef struct srv_job {
    int          id;        /* > 0; 0 = free slot */
    int          kind, state, thread_live;
    double       progress;
    char         stage[64];
    char         error[512];
    char         result[256];   /* JSON object text when done */
    pthread_t    th;
    struct pn_server *srv;
    srv_session *sess;      /* a reference */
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
    int             next_job, running_jobs, next_upload;
    srv_upload      uploads[PN_SERVE_MAX_UPLOADS];
    int             n_uploads;
    void           *daemon;        /* struct MHD_Daemon * */
    int             port;
    uint64_t        counter;
};

/* ---- server.c ------------------------------------------------------------------------------ */
/* Sets *r to status with {"error": message}. */
void srv_error(pn_serve_response *r, int status, const char *fmt, ...) PN_PRINTF(3, 4);
/* Sets *r to a JSON body (text is copied). */
void srv_json_text(pn_serve_response *r, int status, const char *text);
void srv_json(pn_serve_response *r, int status, const struct cJSON *j);
/* A unique file name in the server's private folder: tmpdir/<kind>-<n><ext>. */
void srv_temp_path(pn_server *s, const char *ext, char *buf, size_t n);
/* Reads a whole file into *data (pn_malloc) — only the server's own files. */
pn_status srv_read_file(const char *path, size_t max, unsigned char **data, size_t *len);

/* ---- edits.c ------------------------------------------------------------------------------- */
/* POST /api/s/<sid>/<what> with what = decode, export/ply, export/obj, export/mask, command,
 * fill.  The session is READY and its lock is held. */
void srv_session_post(pn_server *s, srv_session *ss, const char *what, const struct cJSON *body,
                      pn_serve_response *r);

#endif
