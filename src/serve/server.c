/* src/serve/server.c — the server's state and its routes: assets, /api/info, uploads (capped
 * in size, vertices and faces), the ids a request may name, a session's info and buffers, and
 * the dispatch after the checks of guard.c; jobs are in jobs.c, the tables and their bounds in
 * tables.c, the editing routes in edits.c.  See serve.h and docs/serve.md.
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

void srv_temp_path(pn_server *s, const char *ext, char *buf, size_t n) {
    pthread_mutex_lock(&s->lock);
    uint64_t k = ++s->counter;
    pthread_mutex_unlock(&s->lock);
    snprintf(buf, n, "%s/f%llu%s", s->tmpdir, (unsigned long long)k, ext);
}

pn_status srv_read_file(const char *path, size_t max, unsigned char **data, size_t *len) {
    return pn_read_file(path, max, data, len);   /* a regular file only (never a FIFO) */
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
        "<p>The editor page is not installed: this <code>pandas</code> found no "
        "<code>index.html</code> and <code>app.js</code>.  To get it, in the source tree run "
        "<code>make web</code> (needs npm), then <code>make install</code> again (the page goes "
        "to <code>PREFIX/share/pandas/web</code>); or start <code>pandas serve</code> with "
        "<code>--assets build/web</code> (docs/serve.md). "
        "The API answers under <code>/api/</code>.</p>";
    static const char no_js[] =
        "/* the editor page is not installed: make web, then make install */\n";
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

static void config_defaults(pn_serve_config *c) {
    if (c->max_sessions <= 0) c->max_sessions = PN_SERVE_MAX_SESSIONS;
    if (!c->max_body) c->max_body = PN_SERVE_MAX_BODY;
    if (!c->max_json) c->max_json = PN_SERVE_MAX_JSON;
    if (c->max_vertices <= 0) c->max_vertices = PN_SERVE_MAX_VERTICES;
    if (c->max_faces <= 0) c->max_faces = PN_SERVE_MAX_FACES;
    if (!c->mem_budget) c->mem_budget = PN_SERVE_MEM_BUDGET;
    if (!c->bytes_per_vertex) c->bytes_per_vertex = PN_SERVE_BYTES_PER_VERTEX;
    if (c->idle_s <= 0) c->idle_s = PN_SERVE_IDLE_S;
    if (c->upload_ttl_s <= 0) c->upload_ttl_s = PN_SERVE_UPLOAD_TTL_S;
    if (c->max_connections <= 0) c->max_connections = PN_SERVE_CONNECTIONS;
    if (c->per_ip <= 0) c->per_ip = PN_SERVE_PER_IP;
    if (c->timeout_s <= 0) c->timeout_s = PN_SERVE_TIMEOUT_S;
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
    pthread_cond_init(&s->wake, NULL);
    config_defaults(&s->cfg);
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
            st = PN_FAIL(PN_ERR_INVALID, "serve: no source mesh (give " PN_PARAM("source_path")
                         " or " PN_PARAM("data_dir") ")");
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
        else if (!S_ISREG(sb.st_mode))   /* a FIFO, a directory: refused now, not in a job */
            st = PN_FAIL(PN_ERR_IO, "%s: not a regular file", s->source_path);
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
    if (st == PN_OK && !cfg->no_token) srv_random_id(s->token);
    if (st == PN_OK) st = srv_sweeper_start(s);
    if (st != PN_OK) {
        pn_server_close(s);
        return st;
    }
    *out = s;
    return PN_OK;
}

int pn_server_port(const pn_server *s) { return s->port; }
const char *pn_server_token(const pn_server *s) { return s->token; }
size_t pn_server_max_body(const pn_server *s, const char *path) {
    return path && srv_is_upload_path(path) ? s->cfg.max_body : s->cfg.max_json;
}

void pn_http_stop(pn_server *s);   /* http.c */

void pn_server_close(pn_server *s) {
    if (!s) return;
    pn_http_stop(s);
    srv_sweeper_stop(s);
    srv_jobs_join(s);
    for (int i = 0; s->sessions && i < s->cfg.max_sessions; i++) srv_session_free(s, s->sessions[i]);
    for (int i = 0; i < PN_SERVE_MAX_UPLOADS; i++)
        if (s->uploads[i].id[0]) unlink(s->uploads[i].path);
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
    pthread_cond_destroy(&s->wake);
    pthread_mutex_destroy(&s->lock);
    pn_free(s);
}

/* ---- ids of the things a request may name -------------------------------------------------- */

int srv_resolve_source(pn_server *s, const char *id, const char *claim, char *path, size_t n,
                       char *cmd, size_t ncmd, char *name, size_t nname, int *subject,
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
    if (!strncmp(id, "upload:", 7)) {
        srv_upload u;
        if (!srv_upload_find(s, id, claim, &u)) {
            srv_error(r, 404, "no upload '%.60s' (freed with the session that used it, or unused "
                              "for %.0f s: upload it again)", id, s->cfg.upload_ttl_s);
            return 1;
        }
        snprintf(path, n, "%s", u.path);
        snprintf(cmd, ncmd, "%s", u.name);
        snprintf(name, nname, "%s", u.name);
        return 0;
    }
    srv_error(r, 400, "'%.60s' is not a source id (default, template:N, upload:ID)", id);
    return 1;
}

int srv_resolve_pose(pn_server *s, const char *id, const char *claim, char *path, size_t n,
                     char *cmd, size_t ncmd, char *name, size_t nname, pn_serve_response *r) {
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
        return srv_resolve_source(s, id, claim, path, n, cmd, ncmd, name, nname, &sub, r);
    srv_error(r, 400, "'%.60s' is not a pose id (pose:S:T, template:N, upload:ID)", id);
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
    for (int i = 0; i < PN_SERVE_MAX_UPLOADS; i++) {
        if (!s->uploads[i].id[0]) continue;
        e = cJSON_CreateObject();
        cJSON_AddStringToObject(e, "id", s->uploads[i].id);
        cJSON_AddStringToObject(e, "name", s->uploads[i].name);
        cJSON_AddNumberToObject(e, "nv", s->uploads[i].nv);
        cJSON_AddItemToArray(up, e);
    }
    pthread_mutex_unlock(&s->lock);
    cJSON *lim = cJSON_AddObjectToObject(o, "limits");
    cJSON_AddNumberToObject(lim, "upload_bytes", (double)s->cfg.max_body);
    cJSON_AddNumberToObject(lim, "json_bytes", (double)s->cfg.max_json);
    cJSON_AddNumberToObject(lim, "upload_vertices", s->cfg.max_vertices);
    cJSON_AddNumberToObject(lim, "upload_faces", s->cfg.max_faces);
    cJSON_AddNumberToObject(lim, "memory_bytes", (double)s->cfg.mem_budget);
    cJSON_AddNumberToObject(lim, "idle_s", s->cfg.idle_s);
    cJSON_AddNumberToObject(lim, "upload_ttl_s", s->cfg.upload_ttl_s);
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
    if (st == PN_OK && (m.nv > s->cfg.max_vertices || m.nf > s->cfg.max_faces)) {
        srv_error(r, 413, "%s: %d vertices and %d faces: the limit is %d vertices and %d faces "
                  "(the server's max_vertices, max_faces)", nm, m.nv, m.nf, s->cfg.max_vertices,
                  s->cfg.max_faces);
        pn_mesh_free(&m);
        return;
    }
    if (st == PN_OK && (st = pn_mesh_validate(&m, nm)) != PN_OK) pn_mesh_free(&m);
    if (st != PN_OK) { srv_error(r, 400, "%s", pn_last_error()); return; }
    pn_mesh_topology tp;
    if (pn_mesh_topology_compute(&tp, &m) != PN_OK) {
        pn_mesh_free(&m);
        srv_error(r, 500, "%s", pn_last_error());
        return;
    }
    if (tp.n_far_vertices) {   /* the operators of such a mesh are meaningless: refused */
        srv_error(r, 400, "%s: %d vertices lie beyond %g median edges from the others (absurd "
                  "coordinates)", nm, tp.n_far_vertices, PN_MESH_FAR_FACTOR);
        pn_mesh_free(&m);
        return;
    }
    char path[1100], id[8 + SRV_ID_LEN], buf[512];
    srv_temp_path(s, ".ply", path, sizeof path);
    pn_free(m.vcolor);   /* the server's copy: geometry only */
    m.vcolor = NULL;
    st = pn_mesh_write(&m, path, NULL, NULL);
    int nv = m.nv, nf = m.nf;
    pn_mesh_free(&m);
    if (st != PN_OK) { srv_error(r, 500, "%s", pn_last_error()); return; }
    srv_upload_add(s, nm, path, nv, nf, id);
    snprintf(buf, sizeof buf, "{\"upload\":\"%s\",\"name\":\"%s\",\"nv\":%d,\"nf\":%d,"
             "\"warnings\":{\"duplicate_faces\":%d,\"nonmanifold_edges\":%d,"
             "\"unreferenced_vertices\":%d,\"zero_area_faces\":%d}}", id, nm, nv, nf,
             tp.n_duplicate_faces, tp.n_nonmanifold_edges, tp.n_unreferenced, tp.n_degenerate);
    srv_json_text(r, 201, buf);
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

/* /api/s/SID/REST with the session held (a reference). */
static void route_session(pn_server *s, srv_session *ss, const char *method, const char *path,
                          const char *rest, const cJSON *json, pn_serve_response *r) {
    const int get = !strcmp(method, "GET") || !strcmp(method, "HEAD");
    const int post = !strcmp(method, "POST"), del = !strcmp(method, "DELETE");
    if ((del && !*rest) || (post && !strcmp(rest, "close"))) {
        srv_session_close(s, ss, NULL);
        srv_json_text(r, 200, "{\"closed\":true}");
        return;
    }
    if (!strncmp(rest, "jobs/", 5) && rest[5] && !strchr(rest + 5, '/')) {
        if (!get) srv_error(r, 405, "jobs: only GET");
        else srv_job_status(s, ss, rest + 5, r);
        return;
    }
    pthread_mutex_lock(&ss->lock);
    if (!*rest && get) session_info(ss, r);
    else if (ss->state == SESS_OPENING)
        srv_error(r, 409, "session %s is still opening: poll its job", ss->id);
    else if (ss->state == SESS_FAILED)
        srv_error(r, 409, "session %s failed to open: %s", ss->id, ss->error);
    else if (get && (!strcmp(rest, "vertices") || !strcmp(rest, "faces")))
        session_binary(ss, rest[0] == 'f', r);
    else if (post && !strcmp(rest, "codes")) {
        pthread_mutex_unlock(&ss->lock);
        srv_route_new_code(s, ss, json, r);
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

void pn_serve_request_handle(pn_server *s, const pn_serve_request *q, pn_serve_response *r) {
    memset(r, 0, sizeof *r);
    if (!q->method || !q->path) { srv_error(r, 400, "malformed request"); return; }
    if (srv_request_refused(s, q, r)) return;
    const char *method = q->method, *path = q->path;
    const int get = !strcmp(method, "GET") || !strcmp(method, "HEAD");
    const int post = !strcmp(method, "POST");
    /* the page's own assets: a fixed list, read at start (no request reaches the file system) */
    if (!strcmp(path, "/") || !strcmp(path, "/index.html") || !strcmp(path, "/app.js")) {
        if (!get) { srv_error(r, 405, "%s: only GET", path); return; }
        int js = !strcmp(path, "/app.js");
        set_body(r, 200, js ? "text/javascript; charset=utf-8" : "text/html; charset=utf-8",
                 js ? s->app_js : s->index_html, js ? s->app_len : s->index_len);
        return;
    }
    if (strncmp(path, "/api/", 5) != 0) { srv_error(r, 404, "not found"); return; }
    cJSON *json = NULL;
    char seg[64], why[200];
    const char *rest;
    const int is_upload = srv_is_upload_path(path);
    if (post && !is_upload && q->len > 0) {
        json = cJSON_ParseWithLength((const char *)q->body, q->len);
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
        else route_upload(s, path[12] == '/' ? path + 13 : NULL, q->body, q->len, r);
    } else if (!strcmp(path, "/api/sessions")) {
        if (!post) srv_error(r, 405, "/api/sessions: only POST");
        else srv_route_new_session(s, json, r);
    } else if (!strncmp(path, "/api/jobs/", 10)) {
        srv_error(r, 404, "a job is read through its session: GET /api/s/SID/jobs/ID");
    } else if (take_segment(path, "/api/s/", seg, sizeof seg, &rest)) {
        srv_session *ss = srv_session_get(s, seg, why, sizeof why);
        if (ss) {
            route_session(s, ss, method, path, rest, json, r);
            srv_session_put(s, ss);
        } else if (why[0]) {
            srv_error(r, 410, "%s", why);
        } else {
            srv_error(r, 404, "no session '%.40s' (closed, or the server restarted)", seg);
        }
    } else {
        srv_error(r, 404, "not found");
    }
    cJSON_Delete(json);
}

void pn_serve_handle(pn_server *s, const char *method, const char *path, const char *token,
                     const unsigned char *body, size_t len, pn_serve_response *r) {
    pn_serve_request q;
    memset(&q, 0, sizeof q);
    q.method = method;
    q.path = path;
    q.token = token;
    q.body = body;
    q.len = len;
    pn_serve_request_handle(s, &q, r);
}
