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
    "Limits: request bodies (uploads included) 32 MiB; 64 uploads; 256 poses per session.\n";

static const char outputs[] =
    "  stdout: the URL to open (with ?token=... when a token is required)\n";

static volatile sig_atomic_t stop_flag;
static void on_signal(int sig) { (void)sig; stop_flag = 1; }

static int is_loopback(const char *h) {
    return !strcmp(h, "127.0.0.1") || !strncmp(h, "127.", 4) || !strcmp(h, "::1");
}

/* The assets folder when none is given: $PANDAS_WEB_ASSETS, else <dir of the binary>/web when it
 * holds index.html; NULL (a placeholder page) otherwise. */
static const char *default_assets(char *buf, size_t n) {
    const char *e = getenv("PANDAS_WEB_ASSETS");
    if (e && *e) return e;
    ssize_t k = readlink("/proc/self/exe", buf, n - 16);
    if (k <= 0) return NULL;
    buf[k] = 0;
    char *slash = strrchr(buf, '/');
    if (!slash) return NULL;
    strcpy(slash + 1, "web");
    char probe[4200];
    snprintf(probe, sizeof probe, "%s/index.html", buf);
    return access(probe, R_OK) == 0 ? buf : NULL;
}

int pn_cmd_serve(int argc, char **argv) {
    pn_serve_config c;
    memset(&c, 0, sizeof c);
    c.port = 8080;
    c.max_sessions = PN_SERVE_MAX_SESSIONS;
    int token = 0;
    const cli_option t[] = {
        {"--model", CLI_STR, &c.model_path, "FILE", "trained model (.safetensors, `pandas train`)",
         .flags = CLI_REQ},
        {"--source", CLI_STR, &c.source_path, "FILE", "default source mesh (PLY/OBJ)",
         .def = "the first template of --data"},
        {"--data", CLI_STR, &c.data_dir, "DIR", "dataset whose templates, poses, parts and named masks\n"
         "the page lists", .flags = 0},
        {"--port", CLI_INT, &c.port, "N", "TCP port (0 = any free port, printed)", .lo = 0, .hi = 65535},
        {"--host", CLI_STR, &c.host, "ADDR", "numeric address to bind.  Any other than loopback prints a\n"
         "warning and requires a random token, part of the printed URL", .def = "127.0.0.1"},
        {"--token", CLI_FLAG, &token, NULL, "require the token even on 127.0.0.1", .set = 1},
        {"--assets", CLI_STR, &c.assets_dir, "DIR", "the page (index.html, app.js; `make web` builds\n"
         "BUILD/web)", .def = "$PANDAS_WEB_ASSETS, else the folder web/ beside the pandas binary"},
        {"--cache", CLI_STR, &c.cache_dir, "DIR", "operator cache (\"\" = none)",
         .def = "$PANDAS_CACHE or ~/.cache/pandas/ops"},
        {"--max-sessions", CLI_INT, &c.max_sessions, "N", "editing sessions at once (each is one browser tab)",
         .lo = 1, .hi = 1024},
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
    c.require_token = token || !is_loopback(c.host);
    char abuf[4096];
    if (!c.assets_dir) c.assets_dir = default_assets(abuf, sizeof abuf);
    if (!c.assets_dir)
        fprintf(stderr, "pandas serve: warning: no editor page found (run `make web`, or give "
                        "--assets DIR): serving a placeholder page and the API\n");
    if (!is_loopback(c.host))
        fprintf(stderr, "pandas serve: warning: listening on %s, reachable from other machines; "
                        "every request needs the token in the URL below\n", c.host);
    pn_server *s;
    if (pn_server_open(&s, &c) != PN_OK) return cli_fail();
    if (pn_server_listen(s) != PN_OK) {
        pn_server_close(s);
        return cli_fail();
    }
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
