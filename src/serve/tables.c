/* src/serve/tables.c — the tables of `pandas serve` and their bounds: sessions (reference
 * counted; closed by the page, by idle expiry, by the memory budget or a full table — the last
 * three recorded so that the page is told why), uploads (freed with the session that first used
 * them, after a time unused, or the least recently used first when all slots are taken), the
 * memory budget (sessions and running encodings, by the per-vertex estimate), and the sweeper
 * thread that applies the timers.  Locking: serve_impl.h.
 */
#include "serve/serve_impl.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

/* ---- sessions ------------------------------------------------------------------------------ */

void srv_session_free(pn_server *s, srv_session *ss) {
    if (!ss) return;
    pthread_mutex_lock(&s->lock);
    s->session_bytes -= ss->bytes < s->session_bytes ? ss->bytes : s->session_bytes;
    ss->bytes = 0;
    pthread_mutex_unlock(&s->lock);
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

/* Frees the uploads owned by session id (lock held). */
static void uploads_of_session_free(pn_server *s, const char *sid) {
    for (int i = 0; i < PN_SERVE_MAX_UPLOADS; i++) {
        srv_upload *u = &s->uploads[i];
        if (u->id[0] && !strcmp(u->owner, sid)) {
            unlink(u->path);
            memset(u, 0, sizeof *u);
        }
    }
}

/* Removes slot i's session from the table (lock held); why != NULL is recorded. */
static void remove_slot(pn_server *s, int i, const char *why) {
    srv_session *ss = s->sessions[i];
    s->sessions[i] = NULL;
    ss->closed = 1;
    uploads_of_session_free(s, ss->id);
    if (why) {
        srv_closed *c = &s->closed[s->closed_next];
        s->closed_next = (s->closed_next + 1) % SRV_CLOSED;
        snprintf(c->id, sizeof c->id, "%s", ss->id);
        snprintf(c->why, sizeof c->why, "%s", why);
    }
}

srv_session *srv_session_get(pn_server *s, const char *id, char *why, size_t nwhy) {
    srv_session *ss = NULL;
    if (why && nwhy) why[0] = 0;
    pthread_mutex_lock(&s->lock);
    for (int i = 0; i < s->cfg.max_sessions && !ss; i++)
        if (s->sessions[i] && !strcmp(s->sessions[i]->id, id)) ss = s->sessions[i];
    if (ss) {
        ss->refs++;
        ss->last_used = pn_now();
    }
    for (int i = 0; !ss && why && i < SRV_CLOSED; i++)
        if (s->closed[i].id[0] && !strcmp(s->closed[i].id, id))
            snprintf(why, nwhy, "%s", s->closed[i].why);
    pthread_mutex_unlock(&s->lock);
    return ss;
}

void srv_session_put(pn_server *s, srv_session *ss) {
    pthread_mutex_lock(&s->lock);
    int gone = --ss->refs == 0 && ss->closed;
    pthread_mutex_unlock(&s->lock);
    if (gone) srv_session_free(s, ss);
}

void srv_session_close(pn_server *s, srv_session *ss, const char *why) {
    pthread_mutex_lock(&s->lock);
    for (int i = 0; i < s->cfg.max_sessions; i++)
        if (s->sessions[i] == ss) remove_slot(s, i, why);
    pthread_mutex_unlock(&s->lock);
}

/* The least recently used session not in use and not keep (lock held): its slot or -1. */
static int lru_idle_slot(const pn_server *s, const srv_session *keep) {
    int best = -1;
    for (int i = 0; i < s->cfg.max_sessions; i++) {
        const srv_session *o = s->sessions[i];
        if (!o || o == keep || o->refs > 0) continue;
        if (best < 0 || o->last_used < s->sessions[best]->last_used) best = i;
    }
    return best;
}

int srv_session_insert(pn_server *s, srv_session *ss) {
    srv_session *evict = NULL;
    char why[200];
    pthread_mutex_lock(&s->lock);
    int slot = -1;
    for (int i = 0; i < s->cfg.max_sessions && slot < 0; i++)
        if (!s->sessions[i]) slot = i;
    if (slot < 0 && (slot = lru_idle_slot(s, NULL)) >= 0) {
        evict = s->sessions[slot];
        snprintf(why, sizeof why, "session %s was closed: the server holds %d sessions at most "
                 "(max_sessions) and this one was the least recently used", evict->id,
                 s->cfg.max_sessions);
        remove_slot(s, slot, why);
    }
    if (slot >= 0) {
        s->sessions[slot] = ss;
        ss->refs = 1;
        ss->last_used = pn_now();
    }
    pthread_mutex_unlock(&s->lock);
    if (evict) srv_session_free(s, evict);
    return slot >= 0;
}

/* ---- the memory budget --------------------------------------------------------------------- */

pn_status srv_budget_reserve(pn_server *s, size_t bytes, const srv_session *keep) {
    const size_t budget = s->cfg.mem_budget;
    if (bytes > budget)
        return PN_FAIL(PN_ERR_INVALID, "about %zu MiB needed, over the memory budget of %zu MiB "
                       "(" PN_PARAM("mem_budget") "): use a smaller mesh", bytes >> 20,
                       budget >> 20);
    srv_session *evicted[64];
    int n_ev = 0, ok;
    char why[200];
    pthread_mutex_lock(&s->lock);
    while (!(ok = s->session_bytes + bytes <= budget) && n_ev < 64) {
        int i = lru_idle_slot(s, keep);
        if (i < 0) break;
        srv_session *o = s->sessions[i];
        snprintf(why, sizeof why, "session %s was closed to keep the sessions within the memory "
                 "budget of %zu MiB (mem_budget); the least recently used goes first",
                 o->id, budget >> 20);
        remove_slot(s, i, why);
        s->session_bytes -= o->bytes;
        o->bytes = 0;
        evicted[n_ev++] = o;
    }
    if (ok) s->session_bytes += bytes;
    size_t held = s->session_bytes;
    pthread_mutex_unlock(&s->lock);
    for (int i = 0; i < n_ev; i++) srv_session_free(s, evicted[i]);
    if (!ok)
        return PN_FAIL(PN_ERR_INVALID, "busy: the memory budget of %zu MiB is held by sessions "
                       "in use (%zu MiB); retry later or close a tab", budget >> 20, held >> 20);
    return PN_OK;
}

void srv_budget_release(pn_server *s, size_t bytes) {
    pthread_mutex_lock(&s->lock);
    s->session_bytes -= bytes < s->session_bytes ? bytes : s->session_bytes;
    pthread_mutex_unlock(&s->lock);
}

size_t pn_server_session_bytes(const pn_server *s) {
    pthread_mutex_lock((pthread_mutex_t *)&s->lock);
    size_t b = s->session_bytes;
    pthread_mutex_unlock((pthread_mutex_t *)&s->lock);
    return b;
}

/* ---- uploads ------------------------------------------------------------------------------- */

void srv_upload_add(pn_server *s, const char *name, const char *path, int nv, int nf, char *id) {
    srv_upload u;
    memset(&u, 0, sizeof u);
    char rnd[SRV_ID_LEN];
    srv_random_id(rnd);
    snprintf(u.id, sizeof u.id, "upload:%s", rnd);
    snprintf(u.name, sizeof u.name, "%s", name);
    snprintf(u.path, sizeof u.path, "%s", path);
    u.nv = nv;
    u.nf = nf;
    u.last_used = pn_now();
    pthread_mutex_lock(&s->lock);
    int slot = -1;
    for (int i = 0; i < PN_SERVE_MAX_UPLOADS; i++) {   /* a free slot, else the least used */
        if (!s->uploads[i].id[0]) { slot = i; break; }
        if (slot < 0 || s->uploads[i].last_used < s->uploads[slot].last_used) slot = i;
    }
    if (s->uploads[slot].id[0]) unlink(s->uploads[slot].path);
    s->uploads[slot] = u;
    pthread_mutex_unlock(&s->lock);
    snprintf(id, sizeof u.id, "%s", u.id);
}

int srv_upload_find(pn_server *s, const char *id, const char *claim, srv_upload *out) {
    int found = 0;
    pthread_mutex_lock(&s->lock);
    for (int i = 0; i < PN_SERVE_MAX_UPLOADS && !found; i++) {
        srv_upload *u = &s->uploads[i];
        if (!u->id[0] || strcmp(u->id, id)) continue;
        found = 1;
        u->last_used = pn_now();
        if (claim && !u->owner[0]) snprintf(u->owner, sizeof u->owner, "%s", claim);
        *out = *u;
    }
    pthread_mutex_unlock(&s->lock);
    return found;
}

/* ---- the sweeper --------------------------------------------------------------------------- */

void srv_sweep(pn_server *s, double now) {
    srv_session *gone[64];
    int n = 0;
    char why[200];
    pthread_mutex_lock(&s->lock);
    for (int i = 0; i < s->cfg.max_sessions && n < 64; i++) {
        srv_session *o = s->sessions[i];
        if (!o || o->refs > 0 || now - o->last_used <= s->cfg.idle_s) continue;
        snprintf(why, sizeof why, "session %s was closed after %.0f s unused (idle_s): open the "
                 "source again", o->id, s->cfg.idle_s);
        remove_slot(s, i, why);
        gone[n++] = o;
    }
    for (int i = 0; i < PN_SERVE_MAX_UPLOADS; i++) {
        srv_upload *u = &s->uploads[i];
        if (u->id[0] && now - u->last_used > s->cfg.upload_ttl_s) {
            unlink(u->path);
            memset(u, 0, sizeof *u);
        }
    }
    pthread_mutex_unlock(&s->lock);
    for (int i = 0; i < n; i++) srv_session_free(s, gone[i]);
}

static void *sweeper_main(void *arg) {
    pn_server *s = arg;
    double period = s->cfg.idle_s < s->cfg.upload_ttl_s ? s->cfg.idle_s : s->cfg.upload_ttl_s;
    period = period / 4 < 0.05 ? 0.05 : period / 4 > 5 ? 5 : period / 4;
    pthread_mutex_lock(&s->lock);
    while (!s->stopping) {
        struct timespec ts;
        clock_gettime(CLOCK_REALTIME, &ts);
        double t = (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec + period;
        ts.tv_sec = (time_t)t;
        ts.tv_nsec = (long)((t - (double)ts.tv_sec) * 1e9);
        int rc = pthread_cond_timedwait(&s->wake, &s->lock, &ts);
        if (s->stopping) break;
        if (rc == ETIMEDOUT || rc == 0) {
            pthread_mutex_unlock(&s->lock);
            srv_sweep(s, pn_now());
            pthread_mutex_lock(&s->lock);
        }
    }
    pthread_mutex_unlock(&s->lock);
    return NULL;
}

pn_status srv_sweeper_start(pn_server *s) {
    if (s->cfg.sync_jobs) return PN_OK;
    if (pthread_create(&s->sweeper, NULL, sweeper_main, s) != 0)
        return PN_FAIL(PN_ERR_NOMEM, "serve: cannot start the sweeper thread");
    s->sweeper_live = 1;
    return PN_OK;
}

void srv_sweeper_stop(pn_server *s) {
    if (!s->sweeper_live) return;
    pthread_mutex_lock(&s->lock);
    s->stopping = 1;
    pthread_cond_signal(&s->wake);
    pthread_mutex_unlock(&s->lock);
    pthread_join(s->sweeper, NULL);
    s->sweeper_live = 0;
}
