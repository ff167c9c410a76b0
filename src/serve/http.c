/* src/serve/http.c — the HTTP front of `pandas serve` on libmicrohttpd: a pool of 4 threads on
 * cfg.host:cfg.port, bodies gathered up to the cap (413 past it, the rest read and dropped), each
 * complete request answered by pn_serve_handle.  The token comes from ?token= or the header
 * X-Pandas-Token.  Every response says Cache-Control: no-store and X-Content-Type-Options:
 * nosniff; exports add Content-Disposition.
 */
#include "serve/serve_impl.h"

#include <microhttpd.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>

typedef struct conn_state {
    unsigned char *body;
    size_t len, cap;
    int too_big;
} conn_state;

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

static enum MHD_Result on_request(void *cls, struct MHD_Connection *c, const char *url,
                                  const char *method, const char *version,
                                  const char *upload_data, size_t *upload_data_size,
                                  void **con_cls) {
    pn_server *s = cls;
    conn_state *cs = *con_cls;
    if (!cs) {   /* first call: headers only */
        cs = pn_calloc(1, sizeof *cs);
        if (!cs) return MHD_NO;
        *con_cls = cs;
        const char *cl = MHD_lookup_connection_value(c, MHD_HEADER_KIND, "Content-Length");
        if (cl && strtoull(cl, NULL, 10) > (unsigned long long)pn_server_max_body(s)) cs->too_big = 1;
        return MHD_YES;
    }
    if (*upload_data_size) {   /* a piece of the body */
        size_t n = *upload_data_size;
        *upload_data_size = 0;
        if (cs->too_big || cs->len + n > pn_server_max_body(s)) {
            cs->too_big = 1;
            return MHD_YES;   /* read and drop the rest */
        }
        if (cs->len + n > cs->cap) {
            size_t cap = cs->cap ? cs->cap : 4096;
            while (cap < cs->len + n) cap *= 2;
            unsigned char *nb = pn_realloc(cs->body, cap);
            if (!nb) { cs->too_big = 1; return MHD_YES; }
            cs->body = nb;
            cs->cap = cap;
        }
        memcpy(cs->body + cs->len, upload_data, n);
        cs->len += n;
        return MHD_YES;
    }
    pn_serve_response r;
    if (cs->too_big) {
        memset(&r, 0, sizeof r);
        srv_error(&r, 413, "request body larger than the limit of %zu bytes", pn_server_max_body(s));
    } else {
        const char *tok = MHD_lookup_connection_value(c, MHD_GET_ARGUMENT_KIND, "token");
        if (!tok) tok = MHD_lookup_connection_value(c, MHD_HEADER_KIND, "X-Pandas-Token");
        pn_serve_handle(s, method, url, tok, cs->body, cs->len, &r);
    }
    enum MHD_Result ret = send_response(c, &r);
    pn_serve_response_free(&r);
    return ret;
}

static void on_completed(void *cls, struct MHD_Connection *c, void **con_cls,
                         enum MHD_RequestTerminationCode toe) {
    conn_state *cs = *con_cls;
    if (cs) {
        pn_free(cs->body);
        pn_free(cs);
    }
    *con_cls = NULL;
}

pn_status pn_server_listen(pn_server *s) {
    struct sockaddr_in a4;
    struct sockaddr_in6 a6;
    struct sockaddr *sa;
    unsigned flags = MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_ERROR_LOG;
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
        return PN_FAIL(PN_ERR_INVALID, "serve: --host '%s' is not a numeric IPv4 or IPv6 address",
                       s->host);
    }
    if (s->cfg.port < 0 || s->cfg.port > 65535)
        return PN_FAIL(PN_ERR_INVALID, "serve: port %d is not in [0, 65535]", s->cfg.port);
    struct MHD_Daemon *d = MHD_start_daemon(
        flags, (uint16_t)s->cfg.port, NULL, NULL, on_request, s, MHD_OPTION_SOCK_ADDR, sa,
        MHD_OPTION_THREAD_POOL_SIZE, (unsigned)4, MHD_OPTION_NOTIFY_COMPLETED, on_completed, s,
        MHD_OPTION_CONNECTION_LIMIT, (unsigned)64, MHD_OPTION_CONNECTION_TIMEOUT, (unsigned)60,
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
