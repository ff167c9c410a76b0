/* src/cli/main.c — `pandas <command> [options]`: dispatch, help, version, shared helpers. */
#include "cli/cli.h"
#include "core/fileio.h"
#include "core/simd.h"

#include <cjson/cJSON.h>

#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

typedef struct { const char *name; int (*fn)(int, char **); const char *summary; } command;

static const command commands[] = {
#define PN_CMD(name, summary) {#name, pn_cmd_##name, summary},
#include "cli/commands.def"
#undef PN_CMD
};
static const int n_commands = (int)(sizeof commands / sizeof commands[0]);

static void usage(FILE *f) {
    fprintf(f,
            "pandas %s — localized non-rigid deformations of triangle meshes (PaNDaS)\n\n"
            "usage: pandas <command> [options]\n"
            "       pandas help <command>     (or pandas <command> --help)\n"
            "       pandas --version\n\ncommands:\n",
            PN_VERSION_STRING);
    for (int i = 0; i < n_commands; i++)
        fprintf(f, "  %-10s %s\n", commands[i].name, commands[i].summary);
    fprintf(f, "\nEnvironment: PANDAS_QUIET (no progress output), PANDAS_DEBUG (show the source\n"
               "location of errors).  Documentation: README.md and docs/ in the source tree.\n");
}

static const command *find(const char *name) {
    for (int i = 0; i < n_commands; i++)
        if (!strcmp(commands[i].name, name)) return &commands[i];
    return NULL;
}

/* The command whose name is closest to name (a prefix, or at most 2 edits), or NULL. */
static const char *closest_command(const char *name) {
    const char *best = NULL;
    int bd = 3;
    for (int i = 0; i < n_commands; i++) {
        const char *c = commands[i].name;
        int d = strlen(name) >= 3 && !strncmp(c, name, strlen(name)) ? 1 : cli_edit_distance(name, c);
        if (d < bd) { bd = d; best = c; }
    }
    return best;
}

int main(int argc, char **argv) {
    if (argc < 2) { usage(stderr); return 2; }
    const char *c = argv[1];
    if (cli_is_help(c)) { usage(stdout); return 0; }
    if (!strcmp(c, "--version") || !strcmp(c, "version")) {
        printf("pandas %s (revision %s)\nbuild: %s; vectorised loops: %s\n", PN_VERSION_STRING,
               pn_git_revision(), pn_build_flags(), pn_simd_variant());
        return 0;
    }
    if (!strcmp(c, "help")) {
        if (argc < 3) { usage(stdout); return 0; }
        const command *cmd = find(argv[2]);
        if (!cmd) return cli_usage_error("help", "unknown command '%s'", argv[2]);
        char *hargv[8] = {argv[2]};   /* "help info mesh": the topic too */
        int n = 1;
        for (int i = 3; i < argc && n < 6; i++) hargv[n++] = argv[i];
        hargv[n++] = "--help";
        return cmd->fn(n, hargv);
    }
    const command *cmd = find(c);
    if (!cmd) {
        const char *near = closest_command(c);
        fprintf(stderr, "pandas: unknown command '%s'%s%s%s (try 'pandas --help')\n", c,
                near ? " (did you mean " : "", near ? near : "", near ? "?)" : "");
        return 2;
    }
    return cmd->fn(argc - 1, argv + 1);
}

/* ---- helpers ---------------------------------------------------------------------------- */

/* The library parameters whose flag is not "--" + the name with '-' for '_'. */
static const struct { const char *param, *flag; } param_flags[] = {
    {"data_dir", "--data"},         {"source_path", "--source"}, {"targets_dir", "--targets"},
    {"test_ids", "--test"},         {"train_ids", "--train"},    {"mem_budget", "--max-memory"},
    {"idle_s", "--idle"},           {"aug_rotate_deg", "--aug-rotate"},
    {"blend_prob", "--blend"},
};

const char *cli_error_message(void) {
    static _Thread_local char out[4096];
    const char *m = pn_last_error_marked();
    size_t n = 0;
    while (*m && n + 1 < sizeof out) {
        const char *end = *m == '\036' ? strchr(m + 1, '\037') : NULL;
        if (!end) {   /* plain text (a stray mark is dropped) */
            if (*m != '\036' && *m != '\037') out[n++] = *m;
            m++;
            continue;
        }
        char name[64], flag[80];
        snprintf(name, sizeof name, "%.*s", (int)(end - m - 1), m + 1);
        snprintf(flag, sizeof flag, "--%s", name);
        for (char *c = flag; *c; c++)
            if (*c == '_') *c = '-';
        for (size_t i = 0; i < sizeof param_flags / sizeof param_flags[0]; i++)
            if (!strcmp(name, param_flags[i].param))
                snprintf(flag, sizeof flag, "%s", param_flags[i].flag);
        n += (size_t)snprintf(out + n, sizeof out - n, "%s", flag);
        if (n >= sizeof out) n = sizeof out - 1;
        m = end + 1;
    }
    out[n] = 0;
    return out;
}

int cli_fail(void) {
    const char *msg = cli_error_message();
    fprintf(stderr, "pandas: %s\n", msg[0] ? msg : "failed");
    if (getenv("PANDAS_DEBUG")) fprintf(stderr, "  (recorded at %s)\n", pn_last_error_where());
    return 1;
}

int cli_usage_error(const char *cmd, const char *fmt, ...) {
    va_list ap;
    fprintf(stderr, "pandas %s: ", cmd);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fprintf(stderr, " (try 'pandas %s --help')\n", cmd);
    return 2;
}

bool cli_is_help(const char *arg) { return !strcmp(arg, "-h") || !strcmp(arg, "--help"); }

bool cli_is_mesh_name(const char *path) {
    size_t n = strlen(path);
    return n > 4 && (!strcasecmp(path + n - 4, ".ply") || !strcasecmp(path + n - 4, ".obj"));
}

int cli_out_folder(const char *cmd, const char *out, const char *what) {
    if (!cli_is_mesh_name(out)) return 0;
    return cli_usage_error(cmd, "--out %s: %s writes a folder, not one mesh file (give a folder "
                           "name)", out, what);
}

void cli_json_string(FILE *f, const char *s) {
    fputc('"', f);
    for (const unsigned char *p = (const unsigned char *)s; *p; p++) {
        switch (*p) {
        case '"':  fputs("\\\"", f); break;
        case '\\': fputs("\\\\", f); break;
        case '\n': fputs("\\n", f); break;
        case '\t': fputs("\\t", f); break;
        default:
            if (*p < 0x20) fprintf(f, "\\u%04x", *p);
            else fputc(*p, f);
        }
    }
    fputc('"', f);
}

int cli_write_json(const char *path, const struct cJSON *root, int quiet) {
    char *text = cJSON_Print(root);
    pn_atomic_file a;
    pn_status s = text ? pn_atomic_open(&a, path) : PN_FAIL(PN_ERR_NOMEM, "%s: JSON summary", path);
    if (s == PN_OK) {
        fputs(text, a.f);
        fputc('\n', a.f);
        s = pn_atomic_commit(&a);
    }
    free(text);
    if (s != PN_OK) return cli_fail();
    if (!quiet) printf("summary: %s\n", path);
    return 0;
}
