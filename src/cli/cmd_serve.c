/* src/cli/cmd_serve.c — `pandas serve`: the interactive editor in the browser (src/serve/,
 * docs/serve.md).  Prints the URL, then serves until SIGINT / SIGTERM.  Options: one table
 * (src/cli/opts.h).
 */
#include "cli/cli.h"
#include "serve/serve.h"

#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

static const char description[] =
    "Starts the interactive editor: a local HTTP server (libmicrohttpd) with one page (three.js)\n"
    "and a JSON + binary API on the library's editing session.  Open the printed URL: orbit and\n"
    "zoom, choose the source and the poses, paint a face mask with a brush, move the alpha\n"
    "slider (each move decodes in milliseconds), mix layers, transfer, statistics, and export the\n"
    "mesh (PLY/OBJ), the mask (.npy) and the `pandas` command line that reproduces the edit.\n"
    "Serves until interrupted (Ctrl-C).\n";

static const char notes[] =
    "Security: every API request carries the random token of the printed URL (the page keeps it);\n"
    "the Host header must name this server (localhost, the loopback or --host), requests that\n"
    "change anything must come from the server's own page (Origin) with Content-Type JSON (or\n"
    "application/octet-stream for uploads).  Other limits: 64 uploads held (the least recently\n"
    "used goes), 256 poses per session, 4 encodings at once.  docs/serve.md.\n";

static const char outputs[] =
    "  stdout: the URL to open (with ?token=... unless --no-token)\n";

static volatile sig_atomic_t stop_flag;
static void on_signal(int sig) { (void)sig; stop_flag = 1; }

static int is_loopback(const char *h) {
    return !strcmp(h, "127.0.0.1") || !strncmp(h, "127.", 4) || !strcmp(h, "::1");
}

/* buf (holding a folder) when buf/index.html is readable, else NULL. */
static const char *page_folder(const char *buf) {
    char probe[4200];
    snprintf(probe, sizeof probe, "%s/index.html", buf);
    return access(probe, R_OK) == 0 ? buf : NULL;
}

/* The assets folder when none is given: $PANDAS_WEB_ASSETS, else the first of <dir of the
 * binary>/web (a build tree: `make web` writes BUILD/web beside BUILD/pandas) and <dir of the
 * binary>/../share/pandas/web (an install: `make install` copies the page there) that holds
 * index.html; NULL (a placeholder page) otherwise. */
static const char *default_assets(char *buf, size_t n) {
    const char *e = getenv("PANDAS_WEB_ASSETS");
    if (e && *e) return e;
    ssize_t k = readlink("/proc/self/exe", buf, n - 32);
    if (k <= 0) return NULL;
    buf[k] = 0;
    char *slash = strrchr(buf, '/');
    if (!slash) return NULL;
    strcpy(slash + 1, "web");
    if (page_folder(buf)) return buf;
    strcpy(slash + 1, "../share/pandas/web");
    return page_folder(buf);
}

int pn_cmd_serve(int argc, char **argv) {
    pn_serve_config c;
    memset(&c, 0, sizeof c);
    c.port = 8080;
    c.max_sessions = PN_SERVE_MAX_SESSIONS;
    int token = 0;
    int max_json_kib = (int)(PN_SERVE_MAX_JSON >> 10), max_upload_mib = (int)(PN_SERVE_MAX_BODY >> 20);
    int max_mem_mib = (int)(PN_SERVE_MEM_BUDGET >> 20);
    double idle = PN_SERVE_IDLE_S, upload_ttl = PN_SERVE_UPLOAD_TTL_S;
    c.max_vertices = PN_SERVE_MAX_VERTICES;
    c.max_faces = PN_SERVE_MAX_FACES;
    c.max_connections = PN_SERVE_CONNECTIONS;
    c.per_ip = PN_SERVE_PER_IP;
    c.timeout_s = PN_SERVE_TIMEOUT_S;
    const cli_option t[] = {
        {"--model", CLI_STR, &c.model_path, "FILE", "trained model (.safetensors, `pandas train`)",
         .flags = CLI_REQ},
        {"--source", CLI_STR, &c.source_path, "FILE", "default source mesh (PLY/OBJ)",
         .def = "the first template of --data"},
        {"--data", CLI_STR, &c.data_dir, "DIR", "dataset whose templates, poses, parts and named masks\n"
         "the page lists", .flags = 0},
        {"--port", CLI_INT, &c.port, "N", "TCP port (0 = any free port, printed)", .lo = 0, .hi = 65535},
        {"--host", CLI_STR, &c.host, "ADDR", "numeric address to bind (any other than loopback prints a\n"
         "warning: reachable from other machines)", .def = "127.0.0.1"},
        {"--no-token", CLI_FLAG, &c.no_token, NULL, "no token: any program or web page that reaches the\n"
         "port may use the API (prints a warning; refused off loopback)", .set = 1},
        {"--token", CLI_FLAG, &token, NULL, "the token (the default; kept for old scripts)", .set = 1,
         .flags = CLI_HIDDEN},
        {"--assets", CLI_STR, &c.assets_dir, "DIR", "the page (index.html, app.js; `make web` builds\n"
         "BUILD/web, `make install` copies it to PREFIX/share/pandas/web)",
         .def = "$PANDAS_WEB_ASSETS, else web/ beside the pandas binary, else\n"
         "../share/pandas/web from it"},
        {"--cache", CLI_STR, &c.cache_dir, "DIR", "operator cache (\"\" = none)",
         .def = "$PANDAS_CACHE or ~/.cache/pandas/ops"},
        {"--max-sessions", CLI_INT, &c.max_sessions, "N", "editing sessions at once (each is one browser tab)",
         .lo = 1, .hi = 1024},
        {"--max-json", CLI_INT, &max_json_kib, "KIB", "largest JSON request body", .lo = 16, .hi = 1 << 20},
        {"--max-upload", CLI_INT, &max_upload_mib, "MIB", "largest mesh upload", .lo = 1, .hi = 4096},
        {"--max-vertices", CLI_INT, &c.max_vertices, "N", "uploads with more vertices are refused (413)",
         .lo = 3, .hi = 1 << 30},
        {"--max-faces", CLI_INT, &c.max_faces, "N", "uploads with more faces are refused (413)",
         .lo = 1, .hi = 1 << 30},
        {"--max-memory", CLI_INT, &max_mem_mib, "MIB", "memory budget of the sessions and running\n"
         "encodings (estimate: 25 KB per vertex); past it the least\n"
         "recently used session is closed",
         .lo = 64, .hi = 1 << 24},
        {"--idle", CLI_DBL, &idle, "S", "a session unused this long is closed", .lo = 1, .hi = 1e7},
        {"--upload-ttl", CLI_DBL, &upload_ttl, "S", "an upload unused this long is freed (also freed\n"
         "with the session that first used it)", .lo = 1, .hi = 1e7},
        {"--max-connections", CLI_INT, &c.max_connections, "N", "open connections at once", .lo = 8, .hi = 65536},
        {"--per-ip", CLI_INT, &c.per_ip, "N", "open connections from one address", .lo = 1, .hi = 65536},
        {"--timeout", CLI_INT, &c.timeout_s, "S", "a connection silent this long is closed", .lo = 1, .hi = 3600},
        {"--quiet", CLI_FLAG, &c.quiet, NULL, "print only the URL and errors", .set = 1},
        {0}};
    const cli_command cmd = {"serve",
        "serve --model M.safetensors [--source X.ply] [--data DIR] [--port 8080]\n"
        "                    [--host 127.0.0.1] [--assets DIR] [--cache DIR] [options]",
        description, t, notes, outputs,
        "  pandas serve --model build/demo/model/hand.safetensors --data build/demo/hand \\\n"
        "      --cache build/demo/cache --assets build/web\n"};
    int rc;
    if (!cli_parse(&cmd, argc, argv, &rc)) return rc;
    if (!c.source_path && !c.data_dir) return cli_usage_error("serve", "give --source or --data");
    if (!c.host) c.host = "127.0.0.1";
    (void)token;
    if (c.no_token && !is_loopback(c.host))
        return cli_usage_error("serve", "--no-token is refused off the loopback (--host)");
    c.max_json = (size_t)max_json_kib << 10;
    c.max_body = (size_t)max_upload_mib << 20;
    c.mem_budget = (size_t)max_mem_mib << 20;
    c.idle_s = idle;
    c.upload_ttl_s = upload_ttl;
    char abuf[4096];
    if (!c.assets_dir) c.assets_dir = default_assets(abuf, sizeof abuf);
    if (!c.assets_dir)
        fprintf(stderr, "pandas serve: warning: no editor page found: serving a placeholder page "
                        "and the API.  In the source tree run `make web` (needs npm), then "
                        "`make install` again (or give --assets BUILD/web)\n");
    if (!is_loopback(c.host))
        fprintf(stderr, "pandas serve: warning: listening on %s, reachable from other machines; "
                        "every request needs the token in the URL below\n", c.host);
    pn_server *s;
    if (pn_server_open(&s, &c) != PN_OK) return cli_fail();
    if (pn_server_listen(s) != PN_OK) {
        pn_server_close(s);
        return cli_fail();
    }
    if (c.no_token)
        fprintf(stderr, "pandas serve: warning: --no-token: any program or web page that reaches "
                        "port %d may read and change the editing sessions\n", pn_server_port(s));
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    sigaction(SIGINT, &sa, NULL);
    sigaction(SIGTERM, &sa, NULL);
    int v6 = strchr(c.host, ':') != NULL;
    printf("pandas serve: open http://%s%s%s:%d/%s%s\n", v6 ? "[" : "", c.host, v6 ? "]" : "",
           pn_server_port(s), pn_server_token(s)[0] ? "?token=" : "", pn_server_token(s));
    if (!c.quiet) printf("(Ctrl-C stops the server)\n");
    fflush(stdout);
    while (!stop_flag) {
        struct timespec ts = {0, 100000000};
        nanosleep(&ts, NULL);
    }
    if (!c.quiet) printf("pandas serve: stopping\n");
    pn_server_close(s);
    return 0;
}
