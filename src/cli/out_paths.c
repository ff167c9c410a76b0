/* src/cli/out_paths.c — nothing overwritten by surprise: the checks every command that writes
 * makes on its --out (cli.h): not one of its inputs, a mesh extension or a folder name, and an
 * earlier run's files in an output folder replaced as a whole (listed on stderr); and the
 * inputs' frame options (--units, --up, --force) as the sessions' pn_frame_opts. */
#include "cli/cli.h"
#include "core/fileio.h"

#include <cjson/cJSON.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>

/* True when a and b name the same existing file (device and inode), or, when either does not
 * exist, the same text. */
static int same_file(const char *a, const char *b) {
    struct stat sa, sb;
    if (stat(a, &sa) == 0 && stat(b, &sb) == 0) return sa.st_dev == sb.st_dev && sa.st_ino == sb.st_ino;
    return !strcmp(a, b);
}

int cli_out_not_input(const char *cmd, const char *out, const cli_input *in, int n) {
    for (int i = 0; i < n; i++)
        if (in[i].path && same_file(out, in[i].path))
            return cli_usage_error(cmd, "--out %s is the %s file: it would be overwritten (give "
                                   "another output name)", out, in[i].opt);
    return 0;
}

int cli_out_kind(const char *cmd, const char *out, int file_ok) {
    if (cli_is_mesh_name(out)) return 0;
    struct stat st;
    if (stat(out, &st) == 0 && S_ISDIR(st.st_mode)) return 0;
    const char *base = strrchr(out, '/'), *dot;
    base = base ? base + 1 : out;
    dot = strrchr(base, '.');
    if (!dot || dot == base) return 0;
    size_t n = strlen(dot + 1), letters = 0;
    for (const char *p = dot + 1; *p; p++) {
        if (!((*p >= 'a' && *p <= 'z') || (*p >= 'A' && *p <= 'Z') || (*p >= '0' && *p <= '9')))
            return 0;
        letters += (*p >= 'a' && *p <= 'z') || (*p >= 'A' && *p <= 'Z');
    }
    if (n < 1 || n > 4 || !letters) return 0;   /* "run.2024" or "v1.0" stay folder names */
    return cli_usage_error(cmd, "--out %s: .%s is not a mesh format this command writes (%s)", out,
                           dot + 1, file_ok ? "FILE.ply or FILE.obj, or a folder name"
                                            : "it writes a folder: give a folder name");
}

/* Adds to *list (n, cap) every string under a "file" key of j whose folder is dir. */
static int collect_files(const cJSON *j, const char *dir, char ***list, int *n, int *cap) {
    for (const cJSON *c = j ? j->child : NULL; c; c = c->next) {
        if (cJSON_IsString(c) && c->string && !strcmp(c->string, "file")) {
            const char *s = c->valuestring, *slash = strrchr(s, '/');
            if (!slash) continue;
            char parent[4096];
            snprintf(parent, sizeof parent, "%.*s", (int)(slash - s), s);
            if (!same_file(parent, dir)) continue;
            if (*n == *cap) {
                int nc = *cap ? 2 * *cap : 16;
                char **p = pn_realloc(*list, (size_t)nc * sizeof *p);
                if (!p) return 0;
                *list = p;
                *cap = nc;
            }
            size_t len = strlen(dir) + strlen(slash) + 1;
            char *path = pn_malloc_array(len, 1);
            if (!path) return 0;
            snprintf(path, len, "%s%s", dir, slash);
            (*list)[(*n)++] = path;
        } else if (!collect_files(c, dir, list, n, cap)) {
            return 0;
        }
    }
    return 1;
}

static void free_list(char **list, int n) {
    for (int i = 0; i < n; i++) pn_free(list[i]);
    pn_free(list);
}

int cli_out_replace_run(const char *cmd, const char *dir, const cli_input *in, int n_in, int quiet) {
    char summary[4096];
    snprintf(summary, sizeof summary, "%s/summary.json", dir);
    unsigned char *text = NULL;
    size_t size = 0;
    if (pn_read_file(summary, 64u << 20, &text, &size) != PN_OK) return 0;   /* no earlier run */
    cJSON *root = cJSON_ParseWithLength((const char *)text, size);
    pn_free(text);
    char **list = NULL;
    int n = 0, cap = 0, rc = 0;
    if (root && !collect_files(root, dir, &list, &n, &cap)) {
        cJSON_Delete(root);
        free_list(list, n);
        return PN_FAIL(PN_ERR_NOMEM, "out of memory"), cli_fail();
    }
    cJSON_Delete(root);
    for (int i = 0; i < n && !rc; i++)
        for (int k = 0; k < n_in && !rc; k++)
            if (in[k].path && same_file(list[i], in[k].path))
                rc = cli_usage_error(cmd, "--out %s holds an earlier run whose file %s is the %s: "
                                     "it would be removed (give another --out)", dir, in[k].path,
                                     in[k].opt);
    int removed = 0;
    for (int i = 0; i < n && !rc; i++) {
        struct stat st;
        if (stat(list[i], &st) != 0 || !S_ISREG(st.st_mode)) continue;
        if (remove(list[i]) != 0) {
            rc = (PN_FAIL(PN_ERR_IO, "%s: cannot remove the earlier run's file", list[i]), cli_fail());
            break;
        }
        removed++;
    }
    if (!rc && remove(summary) != 0)
        rc = (PN_FAIL(PN_ERR_IO, "%s: cannot remove the earlier run's summary", summary), cli_fail());
    if (!rc && !quiet) {
        fprintf(stderr, "pandas %s: %s held an earlier run: removed its %d file%s and summary.json",
                cmd, dir, removed, removed == 1 ? "" : "s");
        for (int i = 0, shown = 0; i < n && shown < 6; i++, shown++)
            fprintf(stderr, "%s%s", i ? ", " : " (", strrchr(list[i], '/') + 1);
        fprintf(stderr, "%s\n", n > 6 ? ", ...)" : n ? ")" : "");
    }
    free_list(list, n);
    return rc;
}

pn_frame_opts cli_frame_opts(const cli_frame_in *fi) {
    static const double scale[3] = {1.0, 0.01, 0.001};
    return (pn_frame_opts){scale[fi->units], fi->up == 1, fi->force};
}
