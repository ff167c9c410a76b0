/* src/serve/http.c — the HTTP front of `pandas serve` on libmicrohttpd: a pool of 4 threads
 * (epoll) on cfg.host:cfg.port; at most cfg.max_connections connections, cfg.per_ip from one
 * address, each closed after cfg.timeout_s silent; bodies gathered up to their cap (uploads
 * max_body, others max_json: 413 past it, the rest read and dropped) and within
 * PN_SERVE_BODY_BUDGET bytes for all connections together (503 past it); each complete request
 * answered by pn_serve_request_handle with its Host, Origin, Sec-Fetch-Site, Content-Type and
 * token (?token= or the header X-Pandas-Token).  Every response says Cache-Control: no-store,
 * X-Content-Type-Options: nosniff and Referrer-Policy: no-referrer, never Access-Control-*;
 * exports add Content-Disposition.
 */
#include "serve/serve_impl.h"

#include <microhttpd.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/socket.h>

typedef struct conn_state {
    unsigned char *body;
    size_t len, cap;
    int too_big, over_budget;
} conn_state;

/* Takes n bytes of the shared body budget; 0 when it is spent. */
static int budget_take(pn_server *s, size_t n) {
    size_t now = __atomic_add_fetch(&s->body_bytes, n, __ATOMIC_RELAXED);
    if (now <= PN_SERVE_BODY_BUDGET) return 1;
    __atomic_sub_fetch(&s->body_bytes, n, __ATOMIC_RELAXED);
    return 0;
}

static enum MHD_Result send_response(struct MHD_Connection *c, const pn_serve_response *r) {
    struct MHD_Response *resp =
        MHD_create_response_from_buffer(r->len, r->body ? (void *)r->body : (void *)"",
                                        MHD_RESPMEM_MUST_COPY);
    if (!resp) return MHD_NO;
    MHD_add_response_header(resp, "Content-Type", r->type ? r->type : "application/octet-stream");
    MHD_add_response_header(resp, "Cache-Control", "no-store");
    MHD_add_response_header(resp, "X-Content-Type-Options", "nosniff");
    MHD_add_response_header(resp, "Referrer-Policy", "no-referrer");
    if (r->decode_ms > 0) {
        char ms[32];
        snprintf(ms, sizeof ms, "%.3f", r->decode_ms);
        MHD_add_response_header(resp, "X-Decode-Ms", ms);
    }
    if (r->filename) {
        char cd[128];
        snprintf(cd, sizeof cd, "attachment; filename=\"%s\"", r->filename);
        MHD_add_response_header(resp, "Content-Disposition", cd);
    }
    enum MHD_Result ret = MHD_queue_response(c, (unsigned)r->status, resp);
    MHD_destroy_response(resp);
    return ret;
}

/* Stores a piece of the body (or notes why it is dropped). */
static void body_piece(pn_server *s, conn_state *cs, const char *url, const char *data, size_t n) {
    if (cs->too_big || cs->over_budget) return;   /* read and drop the rest */
    if (cs->len + n > pn_server_max_body(s, url)) { cs->too_big = 1; return; }
    if (cs->len + n > cs->cap) {
        size_t cap = cs->cap ? cs->cap : 4096;
        while (cap < cs->len + n) cap *= 2;
        if (!budget_take(s, cap - cs->cap)) { cs->over_budget = 1; return; }
        unsigned char *nb = pn_realloc(cs->body, cap);
        if (!nb) {
            __atomic_sub_fetch(&s->body_bytes, cap - cs->cap, __ATOMIC_RELAXED);
            cs->over_budget = 1;
            return;
        }
        cs->body = nb;
        cs->cap = cap;
    }
    memcpy(cs->body + cs->len, data, n);
    cs->len += n;
}

static const char *header(struct MHD_Connection *c, const char *name) {
    return MHD_lookup_connection_value(c, MHD_HEADER_KIND, name);
}

static enum MHD_Result on_request(void *cls, struct MHD_Connection *c, const char *url,
                                  const char *method, const char *version,
                                  const char *upload_data, size_t *upload_data_size,
                                  void **con_cls) {
    (void)version;
    pn_server *s = cls;
    conn_state *cs = *con_cls;
    if (!cs) {   /* first call: headers only */
        cs = pn_calloc(1, sizeof *cs);
        if (!cs) return MHD_NO;
        *con_cls = cs;
        const char *cl = header(c, "Content-Length");
        if (cl && strtoull(cl, NULL, 10) > (unsigned long long)pn_server_max_body(s, url))
            cs->too_big = 1;
        return MHD_YES;
    }
    if (*upload_data_size) {   /* a piece of the body */
        body_piece(s, cs, url, upload_data, *upload_data_size);
        *upload_data_size = 0;
        return MHD_YES;
    }
    pn_serve_response r;
    memset(&r, 0, sizeof r);
    if (cs->too_big) {
        srv_error(&r, 413, "request body larger than the limit of %zu bytes",
                  pn_server_max_body(s, url));
    } else if (cs->over_budget) {
        srv_error(&r, 503, "busy: the server buffers at most %zu MiB of requests at once, retry",
                  PN_SERVE_BODY_BUDGET >> 20);
    } else {
        pn_serve_request q;
        memset(&q, 0, sizeof q);
        q.method = method;
        q.path = url;
        q.token = MHD_lookup_connection_value(c, MHD_GET_ARGUMENT_KIND, "token");
        if (!q.token) q.token = header(c, "X-Pandas-Token");
        q.host = header(c, "Host");
        if (!q.host) q.host = "";
        q.origin = header(c, "Origin");
        q.fetch_site = header(c, "Sec-Fetch-Site");
        q.content_type = header(c, "Content-Type");
        q.body = cs->body;
        q.len = cs->len;
        pn_serve_request_handle(s, &q, &r);
    }
    enum MHD_Result ret = send_response(c, &r);
    pn_serve_response_free(&r);
    return ret;
}

static void on_completed(void *cls, struct MHD_Connection *c, void **con_cls,
                         enum MHD_RequestTerminationCode toe) {
    (void)c;
    (void)toe;
    pn_server *s = cls;
    conn_state *cs = *con_cls;
    if (cs) {
        __atomic_sub_fetch(&s->body_bytes, cs->cap, __ATOMIC_RELAXED);
        pn_free(cs->body);
        pn_free(cs);
    }
    *con_cls = NULL;
}

/* The connection limit the descriptor limit allows (raised to its hard limit when needed). */
static unsigned connection_limit(const pn_server *s) {
    rlim_t want = (rlim_t)s->cfg.max_connections + 64;
    struct rlimit rl;
    if (getrlimit(RLIMIT_NOFILE, &rl) != 0) return (unsigned)s->cfg.max_connections;
    if (rl.rlim_cur < want) {
        rl.rlim_cur = rl.rlim_max == RLIM_INFINITY || rl.rlim_max >= want ? want : rl.rlim_max;
        setrlimit(RLIMIT_NOFILE, &rl);
        getrlimit(RLIMIT_NOFILE, &rl);
    }
    if (rl.rlim_cur >= want) return (unsigned)s->cfg.max_connections;
    return rl.rlim_cur > 96 ? (unsigned)(rl.rlim_cur - 64) : 32;
}

pn_status pn_server_listen(pn_server *s) {
    struct sockaddr_in a4;
    struct sockaddr_in6 a6;
    struct sockaddr *sa;
    unsigned flags = MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_AUTO;
    if (!s->cfg.quiet) flags |= MHD_USE_ERROR_LOG;
    memset(&a4, 0, sizeof a4);
    memset(&a6, 0, sizeof a6);
    if (inet_pton(AF_INET, s->host, &a4.sin_addr) == 1) {
        a4.sin_family = AF_INET;
        a4.sin_port = htons((uint16_t)s->cfg.port);
        sa = (struct sockaddr *)&a4;
    } else if (inet_pton(AF_INET6, s->host, &a6.sin6_addr) == 1) {
        a6.sin6_family = AF_INET6;
        a6.sin6_port = htons((uint16_t)s->cfg.port);
        sa = (struct sockaddr *)&a6;
        flags |= MHD_USE_IPv6;
    } else {
        return PN_FAIL(PN_ERR_INVALID, "serve: " PN_PARAM("host") " '%s' is not a numeric IPv4 or "
                       "IPv6 address",
                       s->host);
    }
    if (s->cfg.port < 0 || s->cfg.port > 65535)
        return PN_FAIL(PN_ERR_INVALID, "serve: port %d is not in [0, 65535]", s->cfg.port);
    struct MHD_Daemon *d = MHD_start_daemon(
        flags, (uint16_t)s->cfg.port, NULL, NULL, on_request, s, MHD_OPTION_SOCK_ADDR, sa,
        MHD_OPTION_THREAD_POOL_SIZE, (unsigned)4, MHD_OPTION_NOTIFY_COMPLETED, on_completed, s,
        MHD_OPTION_CONNECTION_LIMIT, connection_limit(s), MHD_OPTION_PER_IP_CONNECTION_LIMIT,
        (unsigned)s->cfg.per_ip, MHD_OPTION_CONNECTION_TIMEOUT, (unsigned)s->cfg.timeout_s,
        MHD_OPTION_END);
    if (!d) return PN_FAIL(PN_ERR_IO, "serve: cannot listen on %s port %d (in use?)", s->host, s->cfg.port);
    const union MHD_DaemonInfo *info = MHD_get_daemon_info(d, MHD_DAEMON_INFO_BIND_PORT);
    s->port = info ? info->port : s->cfg.port;
    s->daemon = d;
    return PN_OK;
}

void pn_http_stop(pn_server *s) {
    if (s->daemon) MHD_stop_daemon(s->daemon);
    s->daemon = NULL;
}
