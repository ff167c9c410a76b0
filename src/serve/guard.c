/* src/serve/guard.c — the checks every request to `pandas serve` passes before any route: the
 * Host header (DNS rebinding), the Origin and Sec-Fetch-Site of state-changing requests
 * (cross-site requests), the Content-Type of bodies (no CORS-simple request changes state), the
 * token (constant time); and the random ids of sessions, uploads and jobs.  docs/serve.md
 * "Security" states the rules.
 */
#include "serve/serve_impl.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <unistd.h>

void srv_random_id(char *out) {
    unsigned char b[16];
    size_t got = 0;
    int fd = open("/dev/urandom", O_RDONLY | O_CLOEXEC);
    while (fd >= 0 && got < sizeof b) {
        ssize_t k = read(fd, b + got, sizeof b - got);
        if (k <= 0) break;
        got += (size_t)k;
    }
    if (fd >= 0) close(fd);
    if (got < sizeof b) {   /* no /dev/urandom: never expected on Linux; still unique per call */
        static uint64_t n;
        uint64_t h = pn_hash64(0x9e3779b97f4a7c15ULL, &out, sizeof out);
        double t = pn_now();
        uint64_t k = __atomic_add_fetch(&n, 1, __ATOMIC_RELAXED);
        h = pn_hash64(pn_hash64(h, &t, sizeof t), &k, sizeof k);
        for (int i = 0; i < 16; i++) {
            h = pn_hash64(h, &i, sizeof i);
            b[i] = (unsigned char)(h >> 24);
        }
    }
    for (int i = 0; i < 16; i++) snprintf(out + 2 * i, 3, "%02x", b[i]);
}

int srv_is_upload_path(const char *path) {
    return !strcmp(path, "/api/uploads") || !strncmp(path, "/api/uploads/", 13);
}

static int is_loopback_literal(const char *h) {
    struct in_addr a4;
    struct in6_addr a6;
    if (inet_pton(AF_INET, h, &a4) == 1) return (ntohl(a4.s_addr) >> 24) == 127;
    return inet_pton(AF_INET6, h, &a6) == 1 && IN6_IS_ADDR_LOOPBACK(&a6);
}

static int is_ip_literal(const char *h) {
    struct in_addr a4;
    struct in6_addr a6;
    return inet_pton(AF_INET, h, &a4) == 1 || inet_pton(AF_INET6, h, &a6) == 1;
}

static int is_wildcard(const char *h) { return !strcmp(h, "0.0.0.0") || !strcmp(h, "::"); }

/* Host: localhost, the bound address, a loopback literal when bound to the loopback or to all
 * addresses, any numeric literal when bound to all addresses (a rebinding needs a DNS name);
 * a port, when given, is the bound one. */
static int host_allowed(const pn_server *s, const char *hdr) {
    char name[256];
    const char *port = NULL;
    if (hdr[0] == '[') {
        const char *e = strchr(hdr, ']');
        if (!e || (size_t)(e - hdr - 1) >= sizeof name) return 0;
        snprintf(name, sizeof name, "%.*s", (int)(e - hdr - 1), hdr + 1);
        if (e[1] == ':') port = e + 2;
        else if (e[1]) return 0;
    } else {
        const char *c = strchr(hdr, ':');
        if (c && strchr(c + 1, ':')) return 0;
        size_t n = c ? (size_t)(c - hdr) : strlen(hdr);
        if (n == 0 || n >= sizeof name) return 0;
        snprintf(name, sizeof name, "%.*s", (int)n, hdr);
        if (c) port = c + 1;
    }
    if (port) {
        if (!*port || strspn(port, "0123456789") != strlen(port) || strlen(port) > 5) return 0;
        if (s->port > 0 && atoi(port) != s->port) return 0;
    }
    if (!strcasecmp(name, "localhost") || !strcmp(name, s->host)) return 1;
    if (is_loopback_literal(name) && (is_loopback_literal(s->host) || is_wildcard(s->host)))
        return 1;
    return is_wildcard(s->host) && is_ip_literal(name);
}

/* The media type of a Content-Type value is want (parameters after ';' ignored). */
static int media_type_is(const char *ct, const char *want) {
    if (!ct) return 0;
    while (*ct == ' ') ct++;
    size_t n = strlen(want);
    if (strncasecmp(ct, want, n) != 0) return 0;
    return ct[n] == 0 || ct[n] == ';' || ct[n] == ' ';
}

static int token_ok(const pn_server *s, const char *token) {
    if (!s->token[0]) return 1;
    if (!token) return 0;
    size_t n = strlen(s->token), m = strlen(token);
    unsigned d = (unsigned)(m != n);
    for (size_t i = 0; i < n; i++) d |= (unsigned)(token[i < m ? i : 0] ^ s->token[i]);
    return d == 0;
}

static int refuse_headers(const pn_server *s, const pn_serve_request *q, int changes,
                          pn_serve_response *r) {
    if (!q->host[0]) {
        srv_error(r, 400, "no Host header");
        return 1;
    }
    if (!host_allowed(s, q->host)) {
        srv_error(r, 421, "Host '%.80s' is not this server (localhost, %s): refused (DNS rebinding)",
                  q->host, s->host);
        return 1;
    }
    if (!changes || strncmp(q->path, "/api/", 5) != 0) return 0;
    if (q->origin) {
        char want[300];
        snprintf(want, sizeof want, "http://%s", q->host);
        if (strcasecmp(q->origin, want) != 0) {
            srv_error(r, 403, "Origin '%.80s' is not this server's (%s): cross-origin requests "
                              "cannot change anything", q->origin, want);
            return 1;
        }
    }
    if (q->fetch_site && strcasecmp(q->fetch_site, "same-origin") && strcasecmp(q->fetch_site, "none")) {
        srv_error(r, 403, "Sec-Fetch-Site '%.40s': only the server's own page may change anything",
                  q->fetch_site);
        return 1;
    }
    int up = srv_is_upload_path(q->path);
    const char *want = up ? "application/octet-stream" : "application/json";
    if (!strcmp(q->method, "POST") && !media_type_is(q->content_type, want)) {
        srv_error(r, 415, "%s needs Content-Type: %s (got '%.60s')", q->path, want,
                  q->content_type ? q->content_type : "none");
        return 1;
    }
    return 0;
}

int srv_request_refused(const pn_server *s, const pn_serve_request *q, pn_serve_response *r) {
    int changes = strcmp(q->method, "GET") && strcmp(q->method, "HEAD");
    if (q->host && refuse_headers(s, q, changes, r)) return 1;
    size_t cap = pn_server_max_body(s, q->path);
    if (q->len > cap) {
        srv_error(r, 413, "request body of %zu bytes: the limit is %zu", q->len, cap);
        return 1;
    }
    if (!strncmp(q->path, "/api/", 5) && !token_ok(s, q->token)) {
        srv_error(r, 403, "this server needs its token: open the URL it printed (?token=...)");
        return 1;
    }
    return 0;
}
