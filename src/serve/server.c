/* src/serve/server.c — the server's state and its routes: assets, /api/info, uploads, sessions
 * (opened by a job: operators + source encoding), pose codes (encoded by a job, beside decodes),
 * job polling; the editing routes are in edits.c.  See serve.h and docs/serve.md.
 */
#include "serve/serve_impl.h"
#include "core/fileio.h"
#include "model/model_io.h"

#include <cjson/cJSON.h>

#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* ---- responses ----------------------------------------------------------------------------- */

static void set_body(pn_serve_response *r, int status, const char *type, const void *data,
                     size_t len) {
    r->status = status;
    r->type = type;
    r->body = pn_malloc(len ? len : 1);
    r->len = r->body ? len : 0;
    if (r->body && len) memcpy(r->body, data, len);
    if (!r->body) r->status = 500;
}

void srv_json_text(pn_serve_response *r, int status, const char *text) {
    set_body(r, status, "application/json", text, strlen(text));
}

void srv_json(pn_serve_response *r, int status, const cJSON *j) {
    char *t = cJSON_PrintUnformatted(j);
    if (!t) { srv_json_text(r, 500, "{\"error\":\"out of memory\"}"); return; }
    srv_json_text(r, status, t);
    free(t);
}

void srv_error(pn_serve_response *r, int status, const char *fmt, ...) {
    char msg[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    cJSON *j = cJSON_CreateObject();
    if (!j || !cJSON_AddStringToObject(j, "error", msg)) {
        cJSON_Delete(j);
        srv_json_text(r, 500, "{\"error\":\"out of memory\"}");
        return;
    }
    srv_json(r, status, j);
    cJSON_Delete(j);
}

void pn_serve_response_free(pn_serve_response *r) {
    if (!r) return;
    pn_free(r->body);
    memset(r, 0, sizeof *r);
}

/* ---- small helpers ------------------------------------------------------------------------- */

static char *dup_or_null(const char *s) { return s ? pn_strdup(s) : NULL; }

static void random_hex(char *out, int nbytes) {
    unsigned char b[32];
    int ok = 0;
    int fd = open("/dev/urandom", O_RDONLY);
    if (fd >= 0) {
        ok = read(fd, b, (size_t)nbytes) == nbytes;
        close(fd);
    }
    if (!ok) {   /* fallback: time and address entropy, still unique per process */
        uint64_t h = pn_hash64(0x9e3779b97f4a7c15ULL, &out, sizeof out);
        double t = pn_now();
        h = pn_hash64(h, &t, sizeof t);
        for (int i = 0; i < nbytes; i++) {
            h = pn_hash64(h, &i, sizeof i);
            b[i] = (unsigned char)(h >> 24);
        }
    }
    for (int i = 0; i < nbytes; i++) sprintf(out + 2 * i, "%02x", b[i]);
}

void srv_temp_path(pn_server *s, const char *ext, char *buf, size_t n) {
    pthread_mutex_lock(&s->lock);
    uint64_t k = ++s->counter;
    pthread_mutex_unlock(&s->lock);
    snprintf(buf, n, "%s/f%llu%s", s->tmpdir, (unsigned long long)k, ext);
}

pn_status srv_read_file(const char *path, size_t max, unsigned char **data, size_t *len) {
    *data = NULL;
    *len = 0;
    FILE *f = fopen(path, "rb");
    if (!f) return PN_FAIL(PN_ERR_IO, "%s: %s", path, strerror(errno));
    size_t cap = 1 << 16, n = 0;
    unsigned char *b = pn_malloc(cap);
    while (b) {
        if (n == cap) {
            if (cap >= max) { pn_free(b); fclose(f); return PN_FAIL(PN_ERR_INVALID, "%s: larger than %zu bytes", path, max); }
            unsigned char *nb = pn_realloc(b, cap * 2);
            if (!nb) { pn_free(b); b = NULL; break; }
            b = nb;
            cap *= 2;
        }
        size_t got = fread(b + n, 1, cap - n, f);
        n += got;
        if (got == 0) break;
    }
    int err = ferror(f);
    fclose(f);
    if (!b) return PN_FAIL(PN_ERR_NOMEM, "%s: out of memory", path);
    if (err) { pn_free(b); return PN_FAIL(PN_ERR_IO, "%s: read error", path); }
    *data = b;
    *len = n;
    return PN_OK;
}

static const char *base_name(const char *p) {
    const char *b = strrchr(p, '/');
    return b ? b + 1 : p;
}

static void stem_of(const char *path, char *out, size_t n) {
    snprintf(out, n, "%s", base_name(path));
    char *dot = strrchr(out, '.');
    if (dot && dot != out) *dot = 0;
}

/* ---- open / close -------------------------------------------------------------------------- */

static pn_status item_path(const pn_server *s, const pn_dataset_item *it, char *buf, size_t n) {
    return pn_dataset_item_path(&s->data, it, buf, n);
}

static pn_status load_assets(pn_server *s) {
    static const char placeholder[] =
        "<!doctype html><meta charset=utf-8><title>pandas serve</title>"
        "<p>The editor page is not built. Run <code>make web</code> in the source tree and start "
        "<code>pandas serve</code> with <code>--assets build/web</code> (see docs/serve.md). "
        "The API answers under <code>/api/</code>.</p>";
    static const char no_js[] = "/* the editor page is not built: make web */\n";
    if (!s->assets_dir) {
        s->index_html = (unsigned char *)pn_strdup(placeholder);
        s->app_js = (unsigned char *)pn_strdup(no_js);
        if (!s->index_html || !s->app_js) return PN_FAIL(PN_ERR_NOMEM, "serve: assets");
        s->index_len = strlen(placeholder);
        s->app_len = strlen(no_js);
        return PN_OK;
    }
    char p[1200];
    pn_status st;
    snprintf(p, sizeof p, "%s/index.html", s->assets_dir);
    if ((st = srv_read_file(p, (size_t)64 << 20, &s->index_html, &s->index_len)) != PN_OK) {
        pn_error_prefix("the editor page: ");
        return st;
    }
    snprintf(p, sizeof p, "%s/app.js", s->assets_dir);
    if ((st = srv_read_file(p, (size_t)64 << 20, &s->app_js, &s->app_len)) != PN_OK) {
        pn_error_prefix("the editor page: ");
        return st;
    }
    return PN_OK;
}

pn_status pn_server_open(pn_server **out, const pn_serve_config *cfg) {
    *out = NULL;
    if (!cfg->model_path) return PN_FAIL(PN_ERR_INVALID, "serve: no model");
    pn_server *s = pn_calloc(1, sizeof *s);
    if (!s) return PN_FAIL(PN_ERR_NOMEM, "serve: out of memory");
    pthread_mutex_init(&s->lock, NULL);
    s->cfg = *cfg;
    s->default_subject = -1;
    s->model_path = dup_or_null(cfg->model_path);
    s->source_path = dup_or_null(cfg->source_path);
    s->data_dir = dup_or_null(cfg->data_dir);
    s->cache_dir = dup_or_null(cfg->cache_dir);
    s->assets_dir = dup_or_null(cfg->assets_dir);
    s->host = pn_strdup(cfg->host ? cfg->host : "127.0.0.1");
    if (s->cfg.max_sessions <= 0) s->cfg.max_sessions = PN_SERVE_MAX_SESSIONS;
    if (!s->cfg.max_body) s->cfg.max_body = PN_SERVE_MAX_BODY;
    s->sessions = pn_calloc((size_t)s->cfg.max_sessions, sizeof *s->sessions);
    pn_status st = PN_OK;
    if (!s->model_path || !s->host || !s->sessions) st = PN_FAIL(PN_ERR_NOMEM, "serve: out of memory");
    if (st == PN_OK) {
        if (!cfg->cache_dir) st = pn_operators_cache_dir_default(s->cache, sizeof s->cache);
        else snprintf(s->cache, sizeof s->cache, "%s", cfg->cache_dir);
    }
    if (st == PN_OK) {   /* the model: read once to check it and to learn its sizes */
        pn_model M;
        if ((st = pn_model_load(&M, s->model_path, NULL)) == PN_OK) {
            s->k_eig = M.cfg.k_eig;
            s->latent = M.cfg.latent;
            pn_model_free(&M);
        }
    }
    if (st == PN_OK && s->data_dir) {
        if ((st = pn_dataset_open(&s->data, s->data_dir, NULL)) == PN_OK) s->have_data = 1;
    }
    if (st == PN_OK && !s->source_path) {
        if (!s->have_data || s->data.n_subjects == 0)
            st = PN_FAIL(PN_ERR_INVALID, "serve: no source mesh (give --source or --data)");
        else {
            char p[4096];
            if ((st = item_path(s, &s->data.subjects[0].tmpl, p, sizeof p)) == PN_OK) {
                s->source_path = pn_strdup(p);
                s->default_subject = 0;
                if (!s->source_path) st = PN_FAIL(PN_ERR_NOMEM, "serve: out of memory");
            }
        }
    } else if (st == PN_OK && s->have_data) {   /* is the source one of the templates? */
        char p[4096];
        for (int i = 0; i < s->data.n_subjects && s->default_subject < 0; i++)
            if (item_path(s, &s->data.subjects[i].tmpl, p, sizeof p) == PN_OK &&
                !strcmp(p, s->source_path))
                s->default_subject = i;
    }
    if (st == PN_OK) {
        struct stat sb;
        if (stat(s->source_path, &sb) != 0)
            st = PN_FAIL(PN_ERR_IO, "%s: %s", s->source_path, strerror(errno));
    }
    if (st == PN_OK) st = load_assets(s);
    if (st == PN_OK) {
        const char *t = getenv("TMPDIR");
        snprintf(s->tmpdir, sizeof s->tmpdir, "%s/pandas-serve-XXXXXX", t && *t ? t : "/tmp");
        if (!mkdtemp(s->tmpdir)) {
            st = PN_FAIL(PN_ERR_IO, "serve: cannot create a private folder %s: %s", s->tmpdir,
                         strerror(errno));
            s->tmpdir[0] = 0;
        }
    }
    if (st == PN_OK && cfg->require_token) random_hex(s->token, 16);
    if (st != PN_OK) {
        pn_server_close(s);
        return st;
    }
    *out = s;
    return PN_OK;
}

int pn_server_port(const pn_server *s) { return s->port; }
const char *pn_server_token(const pn_server *s) { return s->token; }
size_t pn_server_max_body(const pn_server *s) { return s->cfg.max_body; }

static void session_free(srv_session *ss) {
    if (!ss) return;
    pn_edit_session_free(&ss->S);
    for (int i = 0; i < ss->n_codes; i++) {
        pn_free(ss->codes[i].z);
        pn_free(ss->codes[i].target_cmd);
        pn_free(ss->codes[i].pose_src_cmd);
    }
    for (int i = 0; i < SRV_MASK_CACHE; i++) pn_free(ss->cache[i].m);
    pn_free(ss->source_cmd);
    pthread_mutex_destroy(&ss->lock);
    pn_free(ss);
}

static void job_release(srv_job *j) {
    pn_free(j->path);
    pn_free(j->pose_src);
    pn_free(j->target_cmd);
    pn_free(j->pose_src_cmd);
    j->path = j->pose_src = j->target_cmd = j->pose_src_cmd = NULL;
}

void pn_http_stop(pn_server *s);   /* http.c */

void pn_server_close(pn_server *s) {
    if (!s) return;
    pn_http_stop(s);
    for (int i = 0; i < SRV_JOBS; i++) {   /* jobs finish their work: wait for them */
        srv_job *j = &s->jobs[i];
        if (j->thread_live) pthread_join(j->th, NULL);
        j->thread_live = 0;
        job_release(j);
    }
    for (int i = 0; s->sessions && i < s->cfg.max_sessions; i++) session_free(s->sessions[i]);
    for (int i = 0; i < s->n_uploads; i++) unlink(s->uploads[i].path);
    if (s->tmpdir[0]) rmdir(s->tmpdir);
    pn_free(s->sessions);
    if (s->have_data) pn_dataset_free(&s->data);
    pn_free(s->index_html);
    pn_free(s->app_js);
    pn_free(s->model_path);
    pn_free(s->source_path);
    pn_free(s->data_dir);
    pn_free(s->cache_dir);
    pn_free(s->assets_dir);
    pn_free(s->host);
    pthread_mutex_destroy(&s->lock);
    pn_free(s);
}

/* ---- sessions ------------------------------------------------------------------------------ */

static srv_session *session_get(pn_server *s, const char *id) {
    srv_session *ss = NULL;
    pthread_mutex_lock(&s->lock);
    for (int i = 0; i < s->cfg.max_sessions && !ss; i++)
        if (s->sessions[i] && !strcmp(s->sessions[i]->id, id)) ss = s->sessions[i];
    if (ss) ss->refs++;
    pthread_mutex_unlock(&s->lock);
    return ss;
}

static void session_put(pn_server *s, srv_session *ss) {
    pthread_mutex_lock(&s->lock);
    int gone = --ss->refs == 0 && ss->closed;
    pthread_mutex_unlock(&s->lock);
    if (gone) session_free(ss);
}

/* Removes the session from the table (freed when its last reference goes). */
static void session_close(pn_server *s, srv_session *ss) {
    pthread_mutex_lock(&s->lock);
    for (int i = 0; i < s->cfg.max_sessions; i++)
        if (s->sessions[i] == ss) {
            s->sessions[i] = NULL;
            ss->closed = 1;
        }
    pthread_mutex_unlock(&s->lock);
}

/* ---- jobs ---------------------------------------------------------------------------------- */

static void job_stage(srv_job *j, double p, const char *stage) {
    pthread_mutex_lock(&j->srv->lock);
    j->progress = p;
    snprintf(j->stage, sizeof j->stage, "%s", stage);
    pthread_mutex_unlock(&j->srv->lock);
}

static void job_finish(srv_job *j, pn_status st, const char *result) {
    pthread_mutex_lock(&j->srv->lock);
    if (st == PN_OK) {
        j->state = JOB_DONE;
        j->progress = 1;
        snprintf(j->result, sizeof j->result, "%s", result ? result : "{}");
    } else {
        j->state = JOB_FAILED;
        snprintf(j->error, sizeof j->error, "%s", pn_last_error()[0] ? pn_last_error() : "failed");
    }
    j->srv->running_jobs--;
    pthread_mutex_unlock(&j->srv->lock);
}

/* Opening a session: model, source mesh, operators (cached), source encoding. */
static void run_open(srv_job *j) {
    pn_server *s = j->srv;
    srv_session *ss = j->sess;
    /* opened in place: the pn_edit borrows the model, mesh and operators by address.  No other
     * thread touches ss->S before the state says READY (read under ss->lock). */
    pn_edit_session *S = &ss->S;
    memset(S, 0, sizeof *S);
    snprintf(S->cache, sizeof S->cache, "%s", s->cache);
    pn_status st;
    job_stage(j, 0.05, "reading the model and the source");
    if ((st = pn_model_load(&S->M, s->model_path, NULL)) == PN_OK) {
        if ((st = pn_mesh_read(&S->X, j->path)) == PN_OK) {
            job_stage(j, 0.15, "operators (eigenpairs, Poisson system)");
            if ((st = pn_edit_session_operators(S, &S->X, 1, &S->op)) == PN_OK) {
                job_stage(j, 0.75, "encoding the source");
                if ((st = pn_edit_init(&S->e, &S->M, &S->X, &S->op)) == PN_OK) S->open = 1;
                else pn_operators_free(&S->op);
            }
            if (st != PN_OK) pn_mesh_free(&S->X);
        }
        if (st != PN_OK) pn_model_free(&S->M);
    }
    if (st != PN_OK) pn_error_prefix("%s: ", ss->source_name);
    const int nv = st == PN_OK ? S->X.nv : 0, nf = st == PN_OK ? S->X.nf : 0;
    pthread_mutex_lock(&ss->lock);
    if (st == PN_OK) {
        ss->state = SESS_READY;
    } else {
        ss->state = SESS_FAILED;
        snprintf(ss->error, sizeof ss->error, "%s", pn_last_error());
    }
    pthread_mutex_unlock(&ss->lock);
    char res[128];
    snprintf(res, sizeof res, "{\"session\":\"%s\",\"nv\":%d,\"nf\":%d}", ss->id, nv, nf);
    job_finish(j, st, res);
}

/* Encoding a pose: its own model copy and workspace, reading only the session's source
 * encoding, so decodes go on meanwhile.  Transfer: the code relative to its own identity. */
static void run_code(srv_job *j) {
    pn_server *s = j->srv;
    srv_session *ss = j->sess;
    pn_real *z = pn_calloc((size_t)s->latent, sizeof *z);
    pn_status st = z ? PN_OK : PN_FAIL(PN_ERR_NOMEM, "serve: out of memory");
    if (st == PN_OK && j->pose_src) {
        job_stage(j, 0.1, "opening the pose's identity");
        pn_edit_session B;
        if ((st = pn_edit_session_open(&B, s->model_path, j->pose_src, s->cache)) == PN_OK) {
            job_stage(j, 0.6, "encoding the pose");
            st = pn_edit_session_code(&B, j->path, z);
            pn_edit_session_free(&B);
        }
    } else if (st == PN_OK) {
        pn_model M;
        pn_mesh Y;
        pn_operators op;
        pn_model_ws ws;
        memset(&ws, 0, sizeof ws);
        job_stage(j, 0.05, "reading the pose");
        if ((st = pn_model_load(&M, s->model_path, NULL)) == PN_OK) {
            if ((st = pn_mesh_read(&Y, j->path)) == PN_OK) {
                job_stage(j, 0.15, "operators of the pose");
                if ((st = pn_edit_session_operators(&ss->S, &Y, 0, &op)) == PN_OK) {
                    job_stage(j, 0.8, "encoding the pose");
                    st = pn_edit_code_with(&ss->S.e, &M, &ws, &Y, &op, z);
                    pn_operators_free(&op);
                }
                pn_mesh_free(&Y);
            }
            pn_model_ws_free(&ws);
            pn_model_free(&M);
        }
        if (st != PN_OK) pn_error_prefix("%s: ", j->name);
    }
    char res[256] = "";
    if (st == PN_OK) {
        pthread_mutex_lock(&ss->lock);
        if (ss->n_codes >= PN_SERVE_MAX_CODES) {
            st = PN_FAIL(PN_ERR_INVALID, "the session holds %d poses already", PN_SERVE_MAX_CODES);
        } else {
            srv_code *c = &ss->codes[ss->n_codes];
            snprintf(c->id, sizeof c->id, "c%d", ss->n_codes + 1);
            snprintf(c->name, sizeof c->name, "%s", j->name);
            c->z = z;
            c->target_cmd = j->target_cmd;
            c->pose_src_cmd = j->pose_src_cmd;
            j->target_cmd = j->pose_src_cmd = NULL;
            z = NULL;
            ss->n_codes++;
            cJSON *o = cJSON_CreateObject();
            cJSON_AddStringToObject(o, "code", c->id);
            cJSON_AddStringToObject(o, "name", c->name);
            cJSON_AddBoolToObject(o, "transfer", c->pose_src_cmd != NULL);
            char *t = cJSON_PrintUnformatted(o);
            if (t) snprintf(res, sizeof res, "%s", t);
            free(t);
            cJSON_Delete(o);
        }
        pthread_mutex_unlock(&ss->lock);
    }
    pn_free(z);
    job_finish(j, st, res);
}

static void *job_main(void *arg) {
    srv_job *j = arg;
    srv_session *ss = j->sess;
    pn_server *s = j->srv;
    if (j->kind == JOB_OPEN) run_open(j);
    else run_code(j);
    session_put(s, ss);   /* the job's reference (the slot may be reused from here on) */
    return NULL;
}

/* Takes a job slot (srv->lock held by the caller): NULL when PN_SERVE_MAX_JOBS are running. */
static srv_job *job_slot(pn_server *s) {
    if (s->running_jobs >= PN_SERVE_MAX_JOBS) return NULL;
    srv_job *best = NULL;
    for (int i = 0; i < SRV_JOBS; i++) {
        srv_job *j = &s->jobs[i];
        if (j->id && j->state == JOB_RUNNING) continue;
        if (!best || j->id < best->id) best = j;   /* free, else the oldest finished */
    }
    return best;
}

/* Starts job j (filled by the caller except id/state); answers 202 {"job": id} or an error.
 * Takes ownership of j's strings and of one reference to j->sess. */
static void job_start(pn_server *s, srv_job *tmpl, pn_serve_response *r, const char *extra_key,
                      const char *extra_val) {
    pthread_mutex_lock(&s->lock);
    srv_job *j = job_slot(s);
    if (!j) {
        pthread_mutex_unlock(&s->lock);
        job_release(tmpl);
        srv_error(r, 503, "busy: %d encodings are running, retry shortly", PN_SERVE_MAX_JOBS);
        return;
    }
    pthread_t old = j->th;
    int join = j->thread_live;
    job_release(j);
    *j = *tmpl;
    j->id = ++s->next_job;
    j->state = JOB_RUNNING;
    j->srv = s;
    j->thread_live = 0;
    s->running_jobs++;
    int id = j->id;
    pthread_mutex_unlock(&s->lock);
    if (join) pthread_join(old, NULL);   /* finished already: reaps the thread */
    if (s->cfg.sync_jobs) {
        job_main(j);
    } else if (pthread_create(&j->th, NULL, job_main, j) != 0) {
        PN_FAIL(PN_ERR_NOMEM, "serve: cannot start a thread");
        srv_session *ss = j->sess;
        job_finish(j, PN_ERR_NOMEM, NULL);
        session_put(s, ss);
    } else {
        j->thread_live = 1;
    }
    char buf[200];
    if (extra_key)
        snprintf(buf, sizeof buf, "{\"job\":%d,\"%s\":\"%s\"}", id, extra_key, extra_val);
    else snprintf(buf, sizeof buf, "{\"job\":%d}", id);
    srv_json_text(r, 202, buf);
}

static void job_status(pn_server *s, const char *idtext, pn_serve_response *r) {
    char *end;
    long id = strtol(idtext, &end, 10);
    if (end == idtext || *end || id <= 0) { srv_error(r, 400, "job id '%.40s' is not a number", idtext); return; }
    char buf[1200];
    int found = 0;
    pthread_mutex_lock(&s->lock);
    for (int i = 0; i < SRV_JOBS && !found; i++) {
        srv_job *j = &s->jobs[i];
        if (j->id != id) continue;
        found = 1;
        cJSON *o = cJSON_CreateObject();
        cJSON_AddNumberToObject(o, "job", j->id);
        cJSON_AddStringToObject(o, "state", j->state == JOB_RUNNING ? "running"
                                : j->state == JOB_DONE ? "done" : "failed");
        cJSON_AddNumberToObject(o, "progress", j->progress);
        cJSON_AddStringToObject(o, "stage", j->stage);
        if (j->state == JOB_FAILED) cJSON_AddStringToObject(o, "error", j->error);
        if (j->state == JOB_DONE) cJSON_AddRawToObject(o, "result", j->result[0] ? j->result : "{}");
        char *t = cJSON_PrintUnformatted(o);
        snprintf(buf, sizeof buf, "%s", t ? t : "{}");
        free(t);
        cJSON_Delete(o);
    }
    pthread_mutex_unlock(&s->lock);
    if (!found) srv_error(r, 404, "no job %ld", id);
    else srv_json_text(r, 200, buf);
}

/* ---- ids of the things a request may name ---------------------------------------------------- */

/* A source id -> its file (the server's own, never the request's text), its command-line path,
 * a display name and the dataset subject (or -1).  0 on success, else an error response. */
static int resolve_source(pn_server *s, const char *id, char *path, size_t n, char *cmd,
                          size_t ncmd, char *name, size_t nname, int *subject,
                          pn_serve_response *r) {
    int a;
    char tail;
    *subject = -1;
    if (!strcmp(id, "default")) {
        snprintf(path, n, "%s", s->source_path);
        snprintf(cmd, ncmd, "%s", s->source_path);
        stem_of(s->source_path, name, nname);
        *subject = s->default_subject;
        return 0;
    }
    if (sscanf(id, "template:%d%c", &a, &tail) == 1) {
        if (!s->have_data || a < 0 || a >= s->data.n_subjects) {
            srv_error(r, 404, "no template '%.60s'", id);
            return 1;
        }
        if (item_path(s, &s->data.subjects[a].tmpl, path, n) != PN_OK) {
            srv_error(r, 500, "%s", pn_last_error());
            return 1;
        }
        snprintf(cmd, ncmd, "%s", path);
        snprintf(name, nname, "%s", s->data.subjects[a].tmpl.name);
        *subject = a;
        return 0;
    }
    if (sscanf(id, "upload:%d%c", &a, &tail) == 1) {
        pthread_mutex_lock(&s->lock);
        int ok = a >= 1 && a <= s->n_uploads;
        if (ok) {
            snprintf(path, n, "%s", s->uploads[a - 1].path);
            snprintf(cmd, ncmd, "%s", s->uploads[a - 1].name);
            snprintf(name, nname, "%s", s->uploads[a - 1].name);
        }
        pthread_mutex_unlock(&s->lock);
        if (!ok) { srv_error(r, 404, "no upload '%.60s'", id); return 1; }
        return 0;
    }
    srv_error(r, 400, "'%.60s' is not a source id (default, template:N, upload:N)", id);
    return 1;
}

/* A pose id ("pose:SUBJECT:TARGET" or "upload:N") -> file, command path, display name. */
static int resolve_pose(pn_server *s, const char *id, char *path, size_t n, char *cmd,
                        size_t ncmd, char *name, size_t nname, pn_serve_response *r) {
    int a, b, sub;
    char tail;
    if (sscanf(id, "pose:%d:%d%c", &a, &b, &tail) == 2) {
        if (!s->have_data || a < 0 || a >= s->data.n_subjects || b < 0 ||
            b >= s->data.subjects[a].n_targets) {
            srv_error(r, 404, "no pose '%.60s'", id);
            return 1;
        }
        const pn_dataset_item *it = &s->data.subjects[a].targets[b];
        if (it->h5_dataset) {
            srv_error(r, 400, "pose '%.60s' is an HDF5 frame: import the dataset first", id);
            return 1;
        }
        if (item_path(s, it, path, n) != PN_OK) { srv_error(r, 500, "%s", pn_last_error()); return 1; }
        snprintf(cmd, ncmd, "%s", path);
        snprintf(name, nname, "%s", it->name);
        return 0;
    }
    if (!strncmp(id, "upload:", 7) || !strcmp(id, "default") || !strncmp(id, "template:", 9))
        return resolve_source(s, id, path, n, cmd, ncmd, name, nname, &sub, r);
    srv_error(r, 400, "'%.60s' is not a pose id (pose:S:T, template:N, upload:N)", id);
    return 1;
}

/* ---- routes -------------------------------------------------------------------------------- */

static void route_info(pn_server *s, pn_serve_response *r) {
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "version", PN_VERSION_STRING);
    cJSON *m = cJSON_AddObjectToObject(o, "model");
    cJSON_AddStringToObject(m, "name", base_name(s->model_path));
    cJSON_AddNumberToObject(m, "k_eig", s->k_eig);
    cJSON_AddNumberToObject(m, "latent", s->latent);
    cJSON *src = cJSON_AddArrayToObject(o, "sources");
    cJSON *e = cJSON_CreateObject();
    char nm[200];
    stem_of(s->source_path, nm, sizeof nm);
    cJSON_AddStringToObject(e, "id", "default");
    cJSON_AddStringToObject(e, "name", nm);
    cJSON_AddItemToArray(src, e);
    cJSON *poses = cJSON_AddArrayToObject(o, "poses");
    char id[64];
    for (int i = 0; s->have_data && i < s->data.n_subjects; i++) {
        const pn_dataset_subject *sb = &s->data.subjects[i];
        e = cJSON_CreateObject();
        snprintf(id, sizeof id, "template:%d", i);
        cJSON_AddStringToObject(e, "id", id);
        cJSON_AddStringToObject(e, "name", sb->tmpl.name);
        cJSON_AddStringToObject(e, "subject", sb->id);
        cJSON_AddItemToArray(src, e);
        for (int t = 0; t < sb->n_targets; t++) {
            if (sb->targets[t].h5_dataset) continue;
            e = cJSON_CreateObject();
            snprintf(id, sizeof id, "pose:%d:%d", i, t);
            cJSON_AddStringToObject(e, "id", id);
            cJSON_AddStringToObject(e, "name", sb->targets[t].name);
            cJSON_AddStringToObject(e, "subject", sb->id);
            cJSON_AddItemToArray(poses, e);
        }
    }
    cJSON *parts = cJSON_AddArrayToObject(o, "parts");
    for (int i = 0; s->have_data && i < s->data.n_parts; i++)
        cJSON_AddItemToArray(parts, cJSON_CreateString(s->data.parts[i]));
    cJSON *masks = cJSON_AddArrayToObject(o, "masks");
    for (int i = 0; s->have_data && i < s->data.n_masks; i++) {
        e = cJSON_CreateObject();
        cJSON_AddStringToObject(e, "name", s->data.masks[i].name);
        cJSON_AddStringToObject(e, "subject", s->data.masks[i].subject_id);
        cJSON_AddItemToArray(masks, e);
    }
    cJSON *up = cJSON_AddArrayToObject(o, "uploads");
    pthread_mutex_lock(&s->lock);
    for (int i = 0; i < s->n_uploads; i++) {
        e = cJSON_CreateObject();
        snprintf(id, sizeof id, "upload:%d", i + 1);
        cJSON_AddStringToObject(e, "id", id);
        cJSON_AddStringToObject(e, "name", s->uploads[i].name);
        cJSON_AddNumberToObject(e, "nv", s->uploads[i].nv);
        cJSON_AddItemToArray(up, e);
    }
    pthread_mutex_unlock(&s->lock);
    cJSON *lim = cJSON_AddObjectToObject(o, "limits");
    cJSON_AddNumberToObject(lim, "body_bytes", (double)s->cfg.max_body);
    cJSON_AddNumberToObject(lim, "sessions", s->cfg.max_sessions);
    cJSON_AddNumberToObject(lim, "poses_per_session", PN_SERVE_MAX_CODES);
    cJSON_AddNumberToObject(lim, "uploads", PN_SERVE_MAX_UPLOADS);
    cJSON_AddNumberToObject(lim, "mix_layers", PN_SERVE_MAX_LAYERS);
    srv_json(r, 200, o);
    cJSON_Delete(o);
}

/* POST /api/uploads[/NAME]: the body is a PLY or OBJ file; NAME (letters, digits, . _ -) is a
 * display name only.  The mesh is parsed and validated here, then written by the server as its
 * own file. */
static void route_upload(pn_server *s, const char *name, const unsigned char *body, size_t len,
                         pn_serve_response *r) {
    char nm[72];
    if (!name || !*name) name = "upload.ply";
    size_t k = 0;
    for (const char *p = name; *p && k + 1 < sizeof nm; p++) {
        unsigned char c = (unsigned char)*p;
        if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
              c == '.' || c == '_' || c == '-')) {
            srv_error(r, 400, "upload name: only letters, digits, '.', '_' and '-'");
            return;
        }
        nm[k++] = (char)c;
    }
    nm[k] = 0;
    if (strlen(name) >= sizeof nm) { srv_error(r, 400, "upload name longer than %zu", sizeof nm - 1); return; }
    if (!body || len == 0) { srv_error(r, 400, "%s: empty upload", nm); return; }
    pn_mesh m;
    pn_status st = pn_mesh_parse(&m, nm, body, len);
    if (st == PN_OK && (st = pn_mesh_validate(&m, nm)) != PN_OK) pn_mesh_free(&m);
    if (st != PN_OK) { srv_error(r, 400, "%s", pn_last_error()); return; }
    char path[1100];
    srv_temp_path(s, ".ply", path, sizeof path);
    pn_free(m.vcolor);   /* the server's copy: geometry only */
    m.vcolor = NULL;
    st = pn_mesh_write(&m, path, NULL, NULL);
    int nv = m.nv, nf = m.nf;
    pn_mesh_free(&m);
    if (st != PN_OK) { srv_error(r, 500, "%s", pn_last_error()); return; }
    pthread_mutex_lock(&s->lock);
    int idx = -1;
    if (s->n_uploads < PN_SERVE_MAX_UPLOADS) {
        idx = s->n_uploads++;
        srv_upload *u = &s->uploads[idx];
        snprintf(u->name, sizeof u->name, "%s", nm);
        snprintf(u->path, sizeof u->path, "%s", path);
        u->nv = nv;
        u->nf = nf;
    }
    pthread_mutex_unlock(&s->lock);
    if (idx < 0) {
        unlink(path);
        srv_error(r, 503, "the server holds %d uploads already", PN_SERVE_MAX_UPLOADS);
        return;
    }
    char buf[256];
    snprintf(buf, sizeof buf, "{\"upload\":\"upload:%d\",\"name\":\"%s\",\"nv\":%d,\"nf\":%d}",
             idx + 1, nm, nv, nf);
    srv_json_text(r, 201, buf);
}

static const char *json_string(const cJSON *o, const char *key) {
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, key);
    return cJSON_IsString(v) ? v->valuestring : NULL;
}

static void route_new_session(pn_server *s, const cJSON *body, pn_serve_response *r) {
    const char *src = body ? json_string(body, "source") : NULL;
    if (!src) src = "default";
    char path[4096], cmd[4096], name[160];
    int subject;
    if (resolve_source(s, src, path, sizeof path, cmd, sizeof cmd, name, sizeof name, &subject, r))
        return;
    srv_session *ss = pn_calloc(1, sizeof *ss);
    char *pcopy = pn_strdup(path);
    if (!ss || !pcopy || !(ss->source_cmd = pn_strdup(cmd))) {
        if (ss) pn_free(ss->source_cmd);
        pn_free(ss);
        pn_free(pcopy);
        srv_error(r, 500, "out of memory");
        return;
    }
    pthread_mutex_init(&ss->lock, NULL);
    random_hex(ss->id, 16);
    snprintf(ss->source_name, sizeof ss->source_name, "%s", name);
    ss->subject = subject;
    ss->state = SESS_OPENING;
    ss->last_used = pn_now();
    /* a slot: a free one, else the session idle the longest (more than 10 minutes) */
    pthread_mutex_lock(&s->lock);
    int slot = -1;
    double now = pn_now(), oldest = now - 600;
    for (int i = 0; i < s->cfg.max_sessions && slot < 0; i++)
        if (!s->sessions[i]) slot = i;
    srv_session *evict = NULL;
    for (int i = 0; i < s->cfg.max_sessions && slot < 0; i++) {
        srv_session *o = s->sessions[i];
        if (o->refs == 0 && o->last_used < oldest) { oldest = o->last_used; evict = o; }
    }
    if (slot < 0 && evict)
        for (int i = 0; i < s->cfg.max_sessions; i++)
            if (s->sessions[i] == evict) { slot = i; s->sessions[i] = NULL; }
    if (slot >= 0) {
        s->sessions[slot] = ss;
        ss->refs = 1;   /* the job's */
    }
    pthread_mutex_unlock(&s->lock);
    if (evict) session_free(evict);
    if (slot < 0) {
        session_free(ss);
        pn_free(pcopy);
        srv_error(r, 503, "%d sessions are open: close one (POST /api/s/ID/close)",
                  s->cfg.max_sessions);
        return;
    }
    srv_job j;
    memset(&j, 0, sizeof j);
    j.kind = JOB_OPEN;
    j.sess = ss;
    j.path = pcopy;
    snprintf(j.name, sizeof j.name, "%s", name);
    char sid[40];
    snprintf(sid, sizeof sid, "%s", ss->id);
    job_start(s, &j, r, "session", sid);
    if (r->status != 202) {   /* no job: drop the session and the job's reference */
        session_close(s, ss);
        session_put(s, ss);
    }
}

static void route_new_code(pn_server *s, srv_session *ss, const cJSON *body, pn_serve_response *r) {
    const char *pose = body ? json_string(body, "pose") : NULL;
    const char *psrc = body ? json_string(body, "pose_source") : NULL;
    if (!pose) { srv_error(r, 400, "codes: give \"pose\": a pose id (pose:S:T or upload:N)"); return; }
    char path[4096], cmd[4096], name[160], ppath[4096], pcmd[4096], pname[160];
    if (resolve_pose(s, pose, path, sizeof path, cmd, sizeof cmd, name, sizeof name, r)) return;
    int sub;
    if (psrc && resolve_source(s, psrc, ppath, sizeof ppath, pcmd, sizeof pcmd, pname,
                               sizeof pname, &sub, r))
        return;
    srv_job j;
    memset(&j, 0, sizeof j);
    j.kind = JOB_CODE;
    j.sess = ss;
    j.path = pn_strdup(path);
    j.target_cmd = pn_strdup(cmd);
    if (psrc) {
        j.pose_src = pn_strdup(ppath);
        j.pose_src_cmd = pn_strdup(pcmd);
    }
    if (psrc) snprintf(j.name, sizeof j.name, "%.70s (from %.70s)", name, pname);
    else snprintf(j.name, sizeof j.name, "%s", name);
    if (!j.path || !j.target_cmd || (psrc && (!j.pose_src || !j.pose_src_cmd))) {
        job_release(&j);
        srv_error(r, 500, "out of memory");
        return;
    }
    pthread_mutex_lock(&s->lock);
    ss->refs++;   /* the job's reference */
    pthread_mutex_unlock(&s->lock);
    job_start(s, &j, r, NULL, NULL);
    if (r->status != 202) session_put(s, ss);
}

static void session_info(srv_session *ss, pn_serve_response *r) {
    cJSON *o = cJSON_CreateObject();
    cJSON_AddStringToObject(o, "session", ss->id);
    cJSON_AddStringToObject(o, "state", ss->state == SESS_READY ? "ready"
                            : ss->state == SESS_OPENING ? "opening" : "failed");
    cJSON_AddStringToObject(o, "source", ss->source_name);
    if (ss->state == SESS_FAILED) cJSON_AddStringToObject(o, "error", ss->error);
    if (ss->state == SESS_READY) {
        cJSON_AddNumberToObject(o, "nv", ss->S.X.nv);
        cJSON_AddNumberToObject(o, "nf", ss->S.X.nf);
        cJSON_AddNumberToObject(o, "mean_edge", pn_edit_mean_edge_length(&ss->S.X));
        cJSON_AddNumberToObject(o, "encode_ms", 1e3 * ss->S.e.t_encode);
        cJSON_AddBoolToObject(o, "parts", ss->subject >= 0);
    }
    cJSON *codes = cJSON_AddArrayToObject(o, "codes");
    for (int i = 0; i < ss->n_codes; i++) {
        cJSON *c = cJSON_CreateObject();
        cJSON_AddStringToObject(c, "code", ss->codes[i].id);
        cJSON_AddStringToObject(c, "name", ss->codes[i].name);
        cJSON_AddBoolToObject(c, "transfer", ss->codes[i].pose_src_cmd != NULL);
        cJSON_AddItemToArray(codes, c);
    }
    srv_json(r, 200, o);
    cJSON_Delete(o);
}

static void session_binary(srv_session *ss, int faces, pn_serve_response *r) {
    const pn_mesh *X = &ss->S.X;
    size_t n = (size_t)(faces ? X->nf : X->nv) * 3;
    unsigned char *b = pn_malloc(n * 4 + 1);
    if (!b) { srv_error(r, 500, "out of memory"); return; }
    for (size_t i = 0; i < n; i++) {
        if (faces) {
            uint32_t f = (uint32_t)X->F[i];
            memcpy(b + 4 * i, &f, 4);
        } else {
            float x = (float)X->V[i];
            memcpy(b + 4 * i, &x, 4);
        }
    }
    r->status = 200;
    r->type = "application/octet-stream";
    r->body = b;
    r->len = n * 4;
}

static int token_ok(const pn_server *s, const char *token) {
    if (!s->token[0]) return 1;
    if (!token) return 0;
    size_t n = strlen(s->token);
    if (strlen(token) != n) return 0;
    unsigned d = 0;
    for (size_t i = 0; i < n; i++) d |= (unsigned)(token[i] ^ s->token[i]);
    return d == 0;
}

/* Splits "/api/s/ID/REST" style paths: the segment after prefix into seg (size n), *rest = what
 * follows its '/' ("" when none).  0 when path does not start with prefix or the segment is
 * empty / too long. */
static int take_segment(const char *path, const char *prefix, char *seg, size_t n,
                        const char **rest) {
    size_t lp = strlen(prefix);
    if (strncmp(path, prefix, lp) != 0) return 0;
    const char *p = path + lp, *slash = strchr(p, '/');
    size_t len = slash ? (size_t)(slash - p) : strlen(p);
    if (len == 0 || len >= n) return 0;
    memcpy(seg, p, len);
    seg[len] = 0;
    *rest = slash ? slash + 1 : "";
    return 1;
}

void pn_serve_handle(pn_server *s, const char *method, const char *path, const char *token,
                     const unsigned char *body, size_t len, pn_serve_response *r) {
    memset(r, 0, sizeof *r);
    if (!method || !path) { srv_error(r, 400, "malformed request"); return; }
    int get = !strcmp(method, "GET") || !strcmp(method, "HEAD");
    int post = !strcmp(method, "POST");
    int del = !strcmp(method, "DELETE");
    if (len > s->cfg.max_body) {
        srv_error(r, 413, "request body of %zu bytes: the limit is %zu", len, s->cfg.max_body);
        return;
    }
    /* the page's own assets: a fixed list, read at start (no request reaches the file system) */
    if (!strcmp(path, "/") || !strcmp(path, "/index.html") || !strcmp(path, "/app.js")) {
        if (!get) { srv_error(r, 405, "%s: only GET", path); return; }
        int js = !strcmp(path, "/app.js");
        set_body(r, 200, js ? "text/javascript; charset=utf-8" : "text/html; charset=utf-8",
                 js ? s->app_js : s->index_html, js ? s->app_len : s->index_len);
        return;
    }
    if (strncmp(path, "/api/", 5) != 0) { srv_error(r, 404, "not found"); return; }
    if (!token_ok(s, token)) {
        srv_error(r, 403, "this server needs its token: open the URL it printed (?token=...)");
        return;
    }
    cJSON *json = NULL;
    char seg[64];
    const char *rest;
    int is_upload = !strcmp(path, "/api/uploads") || !strncmp(path, "/api/uploads/", 13);
    if (post && !is_upload && len > 0) {
        json = cJSON_ParseWithLength((const char *)body, len);
        if (!json || !cJSON_IsObject(json)) {
            cJSON_Delete(json);
            srv_error(r, 400, "the body is not a JSON object");
            return;
        }
    }
    if (!strcmp(path, "/api/info")) {
        if (!get) srv_error(r, 405, "/api/info: only GET");
        else route_info(s, r);
    } else if (is_upload) {
        if (!post) srv_error(r, 405, "/api/uploads: only POST");
        else route_upload(s, path[12] == '/' ? path + 13 : NULL, body, len, r);
    } else if (!strcmp(path, "/api/sessions")) {
        if (!post) srv_error(r, 405, "/api/sessions: only POST");
        else route_new_session(s, json, r);
    } else if (take_segment(path, "/api/jobs/", seg, sizeof seg, &rest) && !*rest) {
        if (!get) srv_error(r, 405, "jobs: only GET");
        else job_status(s, seg, r);
    } else if (take_segment(path, "/api/s/", seg, sizeof seg, &rest)) {
        srv_session *ss = session_get(s, seg);
        if (!ss) {
            srv_error(r, 404, "no session '%.40s' (closed, or the server restarted)", seg);
        } else {
            if ((del && !*rest) || (post && !strcmp(rest, "close"))) {
                session_close(s, ss);
                srv_json_text(r, 200, "{\"closed\":true}");
            } else {
                pthread_mutex_lock(&ss->lock);
                ss->last_used = pn_now();
                if (!*rest && get) session_info(ss, r);
                else if (ss->state == SESS_OPENING)
                    srv_error(r, 409, "session %s is still opening: poll its job", ss->id);
                else if (ss->state == SESS_FAILED)
                    srv_error(r, 409, "session %s failed to open: %s", ss->id, ss->error);
                else if (get && (!strcmp(rest, "vertices") || !strcmp(rest, "faces")))
                    session_binary(ss, rest[0] == 'f', r);
                else if (post && !strcmp(rest, "codes")) {
                    pthread_mutex_unlock(&ss->lock);
                    route_new_code(s, ss, json, r);
                    pthread_mutex_lock(&ss->lock);
                } else if (post && (!strcmp(rest, "decode") || !strcmp(rest, "fill") ||
                                    !strcmp(rest, "command") || !strncmp(rest, "export/", 7)))
                    srv_session_post(s, ss, rest, json, r);
                else if (!strcmp(rest, "") || !strcmp(rest, "vertices") || !strcmp(rest, "faces") ||
                         !strcmp(rest, "codes") || !strcmp(rest, "decode") || !strcmp(rest, "fill") ||
                         !strcmp(rest, "command") || !strncmp(rest, "export/", 7))
                    srv_error(r, 405, "%s: wrong method %s", path, method);
                else srv_error(r, 404, "not found");
                pthread_mutex_unlock(&ss->lock);
            }
            session_put(s, ss);
        }
    } else {
        srv_error(r, 404, "not found");
    }
    cJSON_Delete(json);
}
