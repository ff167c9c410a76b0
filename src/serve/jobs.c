/* src/serve/jobs.c — the slow work of `pandas serve` in job threads that the page polls:
 * opening a session (model, source mesh, operators, source encoding) and encoding a pose (its
 * own model copy and workspace, so decodes go on meanwhile).  Each job has a random 128-bit id
 * and belongs to one session: only a request through that session reads it
 * (GET /api/s/SID/jobs/J).  Each holds its share of the memory budget (tables.c) while it runs;
 * an opened session keeps its share until it is freed.  See serve.h and docs/serve.md.
 */
#include "serve/serve_impl.h"
#include "model/model_io.h"

#include <cjson/cJSON.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void job_release(srv_job *j) {
    pn_free(j->path);
    pn_free(j->pose_src);
    pn_free(j->target_cmd);
    pn_free(j->pose_src_cmd);
    j->path = j->pose_src = j->target_cmd = j->pose_src_cmd = NULL;
}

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
            const size_t est = (size_t)S->X.nv * s->cfg.bytes_per_vertex;
            if ((st = srv_budget_reserve(s, est, ss)) == PN_OK) {
                pthread_mutex_lock(&s->lock);
                ss->bytes = est;   /* released when the session is freed */
                pthread_mutex_unlock(&s->lock);
                st = pn_edit_session_operators(S, &S->X, 1, &S->op);
            }
            if (st == PN_OK) {
                job_stage(j, 0.75, "encoding the source");
                if ((st = pn_edit_init(&S->e, &S->M, &S->X, &S->op)) == PN_OK) S->open = 1;
                else pn_operators_free(&S->op);
            }
            if (st != PN_OK) pn_mesh_free(&S->X);
        }
        if (st != PN_OK) pn_model_free(&S->M);
    }
    if (st != PN_OK) {   /* a failed session holds no share of the budget */
        pn_error_prefix("%s: ", ss->source_name);
        pthread_mutex_lock(&s->lock);
        size_t b = ss->bytes;
        ss->bytes = 0;
        pthread_mutex_unlock(&s->lock);
        srv_budget_release(s, b);
    }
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
/* The vertex count of a mesh file (read and freed), for the budget. */
static pn_status mesh_vertices(const char *path, int *nv) {
    pn_mesh m;
    pn_status st = pn_mesh_read(&m, path);
    if (st == PN_OK) {
        *nv = m.nv;
        pn_mesh_free(&m);
    }
    return st;
}

/* The code of pose j->path into z (latent values): a transfer code when j->pose_src is set.
 * Holds its share of the memory budget meanwhile. */
static pn_status encode_pose(srv_job *j, pn_real *z) {
    pn_server *s = j->srv;
    srv_session *ss = j->sess;
    job_stage(j, 0.02, "reading the pose");
    int nv = 0, nb = 0;
    pn_status st = mesh_vertices(j->path, &nv);
    if (st == PN_OK && j->pose_src) st = mesh_vertices(j->pose_src, &nb);
    if (st == PN_OK) st = srv_budget_reserve(s, (size_t)(nv + nb) * s->cfg.bytes_per_vertex, ss);
    if (st != PN_OK) return st;
    j->reserved = (size_t)(nv + nb) * s->cfg.bytes_per_vertex;
    if (j->pose_src) {
        job_stage(j, 0.1, "opening the pose's identity");
        pn_edit_session B;
        if ((st = pn_edit_session_open(&B, s->model_path, j->pose_src, s->cache)) == PN_OK) {
            job_stage(j, 0.6, "encoding the pose");
            st = pn_edit_session_code(&B, j->path, z);
            pn_edit_session_free(&B);
        }
        return st;
    }
    pn_model M;
    pn_mesh Y;
    pn_operators op;
    pn_model_ws ws;
    memset(&ws, 0, sizeof ws);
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
    return st;
}

/* Encoding a pose: its own model copy and workspace, reading only the session's source
 * encoding, so decodes go on meanwhile.  Transfer: the code relative to its own identity. */
static void run_code(srv_job *j) {
    srv_session *ss = j->sess;
    pn_real *z = pn_calloc((size_t)j->srv->latent, sizeof *z);
    pn_status st = z ? encode_pose(j, z) : PN_FAIL(PN_ERR_NOMEM, "serve: out of memory");
    srv_budget_release(j->srv, j->reserved);
    j->reserved = 0;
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
    srv_session_put(s, ss);   /* the job's reference (the slot may be reused from here on) */
    return NULL;
}

/* Takes a job slot (srv->lock held by the caller): NULL when PN_SERVE_MAX_JOBS are running. */
static srv_job *job_slot(pn_server *s) {
    if (s->running_jobs >= PN_SERVE_MAX_JOBS) return NULL;
    srv_job *best = NULL;
    for (int i = 0; i < SRV_JOBS; i++) {
        srv_job *j = &s->jobs[i];
        if (j->id[0] && j->state == JOB_RUNNING) continue;
        if (!j->id[0]) return j;                   /* a free slot */
        if (!best || j->seq < best->seq) best = j;  /* else the oldest finished */
    }
    return best;
}

/* Starts job j (filled by the caller except id/state); answers 202 {"job": id} or an error.
 * Takes ownership of j's strings and of one reference to j->sess. */
static void job_start(pn_server *s, srv_job *tmpl, pn_serve_response *r, const char *extra_key,
                      const char *extra_val) {
    char id[SRV_ID_LEN];
    srv_random_id(id);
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
    snprintf(j->id, sizeof j->id, "%s", id);
    snprintf(j->sid, sizeof j->sid, "%s", tmpl->sess->id);
    j->seq = ++s->next_job;
    j->state = JOB_RUNNING;
    j->srv = s;
    j->thread_live = 0;
    s->running_jobs++;
    pthread_mutex_unlock(&s->lock);
    if (join) pthread_join(old, NULL);   /* finished already: reaps the thread */
    if (s->cfg.sync_jobs) {
        job_main(j);
    } else if (pthread_create(&j->th, NULL, job_main, j) != 0) {
        PN_FAIL(PN_ERR_NOMEM, "serve: cannot start a thread");
        srv_session *ss = j->sess;
        job_finish(j, PN_ERR_NOMEM, NULL);
        srv_session_put(s, ss);
    } else {
        j->thread_live = 1;
    }
    char buf[200];
    if (extra_key)
        snprintf(buf, sizeof buf, "{\"job\":\"%s\",\"%s\":\"%s\"}", id, extra_key, extra_val);
    else snprintf(buf, sizeof buf, "{\"job\":\"%s\"}", id);
    srv_json_text(r, 202, buf);
}

void srv_job_status(pn_server *s, const srv_session *ss, const char *id, pn_serve_response *r) {
    char buf[1200];
    int found = 0;
    pthread_mutex_lock(&s->lock);
    for (int i = 0; i < SRV_JOBS && !found; i++) {
        srv_job *j = &s->jobs[i];
        if (!j->id[0] || strcmp(j->id, id) || strcmp(j->sid, ss->id)) continue;
        found = 1;
        cJSON *o = cJSON_CreateObject();
        cJSON_AddStringToObject(o, "job", j->id);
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
    if (!found) srv_error(r, 404, "session %s has no job '%.40s'", ss->id, id);
    else srv_json_text(r, 200, buf);
}

void srv_jobs_join(pn_server *s) {
    for (int i = 0; i < SRV_JOBS; i++) {   /* jobs finish their work: wait for them */
        srv_job *j = &s->jobs[i];
        if (j->thread_live) pthread_join(j->th, NULL);
        j->thread_live = 0;
        job_release(j);
    }
}

/* ---- routes that start jobs ---------------------------------------------------------------- */

static const char *json_string(const cJSON *o, const char *key) {
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, key);
    return cJSON_IsString(v) ? v->valuestring : NULL;
}

void srv_route_new_session(pn_server *s, const cJSON *body, pn_serve_response *r) {
    const char *src = body ? json_string(body, "source") : NULL;
    if (!src) src = "default";
    char path[4096], cmd[4096], name[160], sid[SRV_ID_LEN];
    int subject;
    srv_random_id(sid);
    if (srv_resolve_source(s, src, sid, path, sizeof path, cmd, sizeof cmd, name, sizeof name,
                           &subject, r))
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
    snprintf(ss->id, sizeof ss->id, "%s", sid);
    snprintf(ss->source_name, sizeof ss->source_name, "%s", name);
    ss->subject = subject;
    ss->state = SESS_OPENING;
    if (!srv_session_insert(s, ss)) {   /* refs = 1 on success: the job's */
        srv_session_free(s, ss);
        pn_free(pcopy);
        srv_error(r, 503, "%d sessions are open and in use: close one (POST /api/s/ID/close)",
                  s->cfg.max_sessions);
        return;
    }
    srv_job j;
    memset(&j, 0, sizeof j);
    j.kind = JOB_OPEN;
    j.sess = ss;
    j.path = pcopy;
    snprintf(j.name, sizeof j.name, "%s", name);
    job_start(s, &j, r, "session", sid);
    if (r->status != 202) {   /* no job: drop the session and the job's reference */
        srv_session_close(s, ss, NULL);
        srv_session_put(s, ss);
    }
}

void srv_route_new_code(pn_server *s, srv_session *ss, const cJSON *body, pn_serve_response *r) {
    const char *pose = body ? json_string(body, "pose") : NULL;
    const char *psrc = body ? json_string(body, "pose_source") : NULL;
    if (!pose) { srv_error(r, 400, "codes: give \"pose\": a pose id (pose:S:T or upload:ID)"); return; }
    char path[4096], cmd[4096], name[160], ppath[4096], pcmd[4096], pname[160];
    if (srv_resolve_pose(s, pose, ss->id, path, sizeof path, cmd, sizeof cmd, name, sizeof name, r))
        return;
    int sub;
    if (psrc && srv_resolve_source(s, psrc, ss->id, ppath, sizeof ppath, pcmd, sizeof pcmd, pname,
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
    if (r->status != 202) srv_session_put(s, ss);
}
