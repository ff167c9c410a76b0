/* src/cli/opts.c — the one option parser and help printer of the `pandas` commands (opts.h). */
#include "cli/opts.h"
#include "cli/cli.h"

#include <errno.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

static int is_positional(const cli_option *o) { return o->name && o->name[0] != '-'; }
static int is_end(const cli_option *o) { return !o->name && !o->help; }

int cli_list_push(cli_list *l, const char *opt, const char *val) {
    if (l->n == l->cap) {
        int cap = l->cap ? 2 * l->cap : 8;
        cli_item *p = pn_realloc(l->v, (size_t)cap * sizeof *p);
        if (!p) return 0;
        l->v = p;
        l->cap = cap;
    }
    l->v[l->n++] = (cli_item){opt, val};
    return 1;
}

void cli_list_free(cli_list *l) {
    pn_free(l->v);
    memset(l, 0, sizeof *l);
}

int cli_edit_distance(const char *a, const char *b) {
    size_t n = strlen(a), m = strlen(b);
    if (n >= 64 || m >= 64) return 1000;
    int row[65];
    for (size_t j = 0; j <= m; j++) row[j] = (int)j;
    for (size_t i = 1; i <= n; i++) {
        int diag = row[0];
        row[0] = (int)i;
        for (size_t j = 1; j <= m; j++) {
            int up = row[j], best = diag + (a[i - 1] != b[j - 1]);
            if (up + 1 < best) best = up + 1;
            if (row[j - 1] + 1 < best) best = row[j - 1] + 1;
            diag = up;
            row[j] = best;
        }
    }
    return row[m];
}

const char *cli_closest_option(const cli_command *c, const char *name) {
    const char *best = NULL;
    int bd = 1000;
    size_t len = strlen(name);
    for (const cli_option *o = c->opts; !is_end(o); o++) {
        if (!o->name || is_positional(o) || (o->flags & CLI_HIDDEN)) continue;
        int d = cli_edit_distance(name, o->name);
        /* a prefix (--step for --steps, --vert for --vertex-mask) counts as close */
        if (len >= 3 && !strncmp(o->name, name, len)) d = d < 2 ? d : 2;
        if (d < bd) { bd = d; best = o->name; }
    }
    return bd <= 2 || (bd <= 3 && len >= 8) ? best : NULL;
}

int cli_color_parse(const char *s, uint8_t rgb[3]) {
    const char *h = s[0] == '#' ? s + 1 : s;
    if (strlen(h) == 6 && strspn(h, "0123456789abcdefABCDEF") == 6) {
        unsigned long x = strtoul(h, NULL, 16);
        rgb[0] = (uint8_t)(x >> 16); rgb[1] = (uint8_t)(x >> 8); rgb[2] = (uint8_t)x;
        return 1;
    }
    double v[3];
    int all_unit = 1, all_int = 1;
    const char *p = s;
    for (int k = 0; k < 3; k++) {
        char *e;
        errno = 0;
        v[k] = strtod(p, &e);
        if (e == p || errno || !isfinite(v[k]) || v[k] < 0 || *e != (k < 2 ? ',' : '\0')) return 0;
        all_unit &= v[k] <= 1;
        all_int &= v[k] == floor(v[k]) && v[k] <= 255;
        p = e + 1;
    }
    if (!all_unit && !all_int) return 0;
    for (int k = 0; k < 3; k++) rgb[k] = (uint8_t)(all_unit ? floor(v[k] * 255 + 0.5) : v[k]);
    return 1;
}

const char *cli_peek(int argc, char **argv, const char *name) {
    const char *v = NULL;
    size_t n = strlen(name);
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], name) && i + 1 < argc) v = argv[++i];
        else if (!strncmp(argv[i], name, n) && argv[i][n] == '=') v = argv[i] + n + 1;
    }
    return v;
}

/* Stores text into o's destination; false after a usage error. */
static int store(const cli_command *c, const cli_option *o, const char *text) {
    char *end;
    errno = 0;
    switch (o->type) {
    case CLI_STR: *(const char **)o->dst = text; return 1;
    case CLI_FLAG: *(int *)o->dst = o->set; return 1;
    case CLI_LIST:
        if (cli_list_push(o->dst, o->name, text)) return 1;
        cli_usage_error(c->name, "out of memory");
        return 0;
    case CLI_INT: case CLI_LONG: {
        double v = strtod(text, &end);
        if (errno || end == text || *end || v != floor(v) || v < o->lo || v > o->hi) {
            cli_usage_error(c->name, "%s: '%s' is not an integer in [%.15g, %.15g]", o->name,
                            text, o->lo, o->hi);
            return 0;
        }
        if (o->type == CLI_INT) *(int *)o->dst = (int)v;
        else *(long *)o->dst = (long)v;
        return 1;
    }
    case CLI_DBL: {
        double v = strtod(text, &end);
        if (errno || end == text || *end || !isfinite(v) || v < o->lo || v > o->hi) {
            cli_usage_error(c->name, "%s: '%s' is not a number in [%g, %g]", o->name, text,
                            o->lo, o->hi);
            return 0;
        }
        *(double *)o->dst = v;
        return 1;
    }
    case CLI_ENUM: {
        size_t n = strlen(text);
        int k = 0;
        for (const char *p = o->choices; *p; k++) {
            size_t w = strcspn(p, "|");
            if (w == n && !strncmp(p, text, n)) { *(int *)o->dst = k; return 1; }
            p += w + (p[w] == '|');
        }
        char list[256];
        snprintf(list, sizeof list, "%s", o->choices);
        char *bar = strrchr(list, '|');
        if (bar) *bar = 0;   /* "a|b|c" -> "a, b or c" */
        char pretty[300] = "";
        for (char *q = strtok(list, "|"); q; q = strtok(NULL, "|"))
            snprintf(pretty + strlen(pretty), sizeof pretty - strlen(pretty), "%s%s",
                     pretty[0] ? ", " : "", q);
        cli_usage_error(c->name, "%s: '%s' is not %s%s%s", o->name, text, pretty,
                        bar ? " or " : "", bar ? bar + 1 : "");
        return 0;
    }
    case CLI_COLOR:
        if (cli_color_parse(text, o->dst)) return 1;
        cli_usage_error(c->name, "%s: '%s' is not a colour (#RRGGBB, RRGGBB, R,G,B in 0..255 or "
                        "r,g,b in [0, 1])", o->name, text);
        return 0;
    }
    return 0;
}

static const cli_option *find_option(const cli_command *c, const char *name, size_t n) {
    for (const cli_option *o = c->opts; !is_end(o); o++)
        if (o->name && !is_positional(o) && strlen(o->name) == n && !strncmp(o->name, name, n))
            return o;
    return NULL;
}

static int unknown(const cli_command *c, const char *a) {
    char name[128];
    snprintf(name, sizeof name, "%.*s", (int)strcspn(a, "="), a);
    const char *near = cli_closest_option(c, name);
    if (near) return cli_usage_error(c->name, "unknown option '%s' (did you mean %s?)", name, near);
    return cli_usage_error(c->name, "unknown option '%s'", name);
}

/* The required options not given ("--model and --out"), into buf; 0 when none. */
static int missing_required(const cli_command *c, const unsigned char *seen, char *buf, size_t n) {
    int k = 0, total = 0, idx = 0;
    for (const cli_option *o = c->opts; !is_end(o); o++, idx++)
        total += (o->flags & CLI_REQ) && !seen[idx];
    buf[0] = 0;
    idx = 0;
    for (const cli_option *o = c->opts; !is_end(o); o++, idx++) {
        if (!(o->flags & CLI_REQ) || seen[idx]) continue;
        size_t l = strlen(buf);
        snprintf(buf + l, n - l, "%s%s", k == 0 ? "" : k + 1 == total ? " and " : ", ", o->name);
        k++;
    }
    return total;
}

/* A non-list option may be given once: a second `--model`, or a second option with the same
 * destination (`--plain` after `--residual`, `-k` after `--k-eig`), is a usage error rather
 * than the last one winning silently.  Lists (CLI_LIST) repeat by design, and a flag repeated
 * as itself (`--vertex-mask ... --vertex-mask`) means the same thing twice.  False after the
 * message. */
static int once(const cli_command *c, const cli_option *o, const unsigned char *seen) {
    if (o->type == CLI_LIST || (o->type == CLI_FLAG && seen[o - c->opts])) return 1;
    int idx = 0;
    for (const cli_option *p = c->opts; !is_end(p); p++, idx++) {
        if (!seen[idx] || !p->name || p->dst != o->dst || p->type == CLI_LIST) continue;
        if (p == o) return cli_usage_error(c->name, "%s given twice (give it once)", o->name), 0;
        return cli_usage_error(c->name, "%s and %s set the same thing (give one of them)",
                               p->name, o->name), 0;
    }
    return 1;
}

int cli_parse(const cli_command *c, int argc, char **argv, int *rc) {
    int n_opts = 0;
    const cli_option *positional = NULL;
    for (const cli_option *o = c->opts; !is_end(o); o++, n_opts++)
        if (is_positional(o)) positional = o;
    unsigned char seen[256] = {0};
    PN_ASSERT(n_opts <= 256);
    *rc = 2;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (cli_is_help(a)) { cli_print_help(c, stdout); *rc = 0; return 0; }
        if (a[0] != '-' || !a[1]) {
            if (!positional)
                return cli_usage_error(c->name, "unexpected argument '%s'", a), 0;
            if (positional->type == CLI_STR && seen[positional - c->opts])
                return cli_usage_error(c->name, "one %s only (got '%s' and '%s')",
                                       positional->name, *(const char **)positional->dst, a), 0;
            if (!store(c, positional, a)) return 0;
            seen[positional - c->opts] = 1;
            continue;
        }
        size_t n = strcspn(a, "=");
        const cli_option *o = find_option(c, a, n);
        if (!o) return unknown(c, a), 0;
        const char *val = NULL;
        int takes = o->type != CLI_FLAG && !(o->type == CLI_LIST && (o->flags & CLI_NOVAL));
        if (a[n] == '=') {
            if (!takes) return cli_usage_error(c->name, "%s takes no value", o->name), 0;
            val = a + n + 1;
        } else if (takes) {
            if (i + 1 >= argc) return cli_usage_error(c->name, "%s needs a value", o->name), 0;
            val = argv[++i];
        }
        if (!once(c, o, seen)) return 0;
        if (!store(c, o, val)) return 0;
        seen[o - c->opts] = 1;
    }
    char buf[512];
    int k = missing_required(c, seen, buf, sizeof buf);
    if (k) return cli_usage_error(c->name, "%s %s required", buf, k > 1 ? "are" : "is"), 0;
    *rc = 0;
    return 1;
}

/* ---- help ----------------------------------------------------------------------------------- */

static const char *arg_name(const cli_option *o) {
    if (o->arg) return o->arg;
    switch (o->type) {
    case CLI_INT: case CLI_LONG: return "N";
    case CLI_DBL: return "X";
    case CLI_ENUM: return o->choices;
    case CLI_COLOR: return "COLOR";
    case CLI_FLAG: return NULL;
    default: return o->flags & CLI_NOVAL ? NULL : "VALUE";
    }
}

/* The default of o as text into buf ("" when none is shown). */
static void default_text(const cli_option *o, char *buf, size_t n) {
    buf[0] = 0;
    if (o->flags & CLI_NODEF) return;
    if (o->def) { snprintf(buf, n, "%s", o->def); return; }
    switch (o->type) {
    case CLI_STR: if (*(const char **)o->dst) snprintf(buf, n, "%s", *(const char **)o->dst); break;
    case CLI_INT: snprintf(buf, n, "%d", *(int *)o->dst); break;
    case CLI_LONG: snprintf(buf, n, "%ld", *(long *)o->dst); break;
    case CLI_DBL: snprintf(buf, n, "%g", *(double *)o->dst); break;
    case CLI_ENUM: {
        const char *p = o->choices;
        for (int k = 0; k < *(int *)o->dst && *p; k++) p += strcspn(p, "|") + (p[strcspn(p, "|")] == '|');
        snprintf(buf, n, "%.*s", (int)strcspn(p, "|"), p);
        break;
    }
    case CLI_COLOR: {
        const uint8_t *c = o->dst;
        snprintf(buf, n, "%02x%02x%02x", c[0], c[1], c[2]);
        break;
    }
    default: break;
    }
}

/* Prints text with every line after the first indented by `indent` spaces. */
static void print_indented(FILE *f, const char *text, int indent) {
    for (const char *p = text; *p; p++) {
        fputc(*p, f);
        if (*p == '\n' && p[1]) fprintf(f, "%*s", indent, "");
    }
}

static void print_option(const cli_option *o, FILE *f) {
    if (!o->name) { fprintf(f, "%s\n", o->help); return; }   /* heading */
    char left[160], def[128];
    const char *arg = arg_name(o);
    snprintf(left, sizeof left, "  %s%s%s", o->name, arg && !is_positional(o) ? " " : "",
             arg && !is_positional(o) ? arg : "");
    if (strlen(left) >= 22) fprintf(f, "%s\n%22s", left, "");
    else fprintf(f, "%-22s", left);
    const char *help = o->help ? o->help : "", *last = strrchr(help, '\n');
    print_indented(f, help, 22);
    default_text(o, def, sizeof def);
    char tail[160] = "";
    if (o->flags & CLI_REQ) snprintf(tail, sizeof tail, "(required)");
    else if (def[0]) snprintf(tail, sizeof tail, "(default %s)", def);
    size_t col = 22 + strlen(last ? last + 1 : help);
    if (tail[0] && col + 1 + strlen(tail) > 98) fprintf(f, "\n%22s%s\n", "", tail);   /* wrap */
    else fprintf(f, "%s%s\n", tail[0] ? " " : "", tail);
}

void cli_print_help(const cli_command *c, FILE *f) {
    fprintf(f, "usage: pandas %s\n\n%s", c->usage, c->description);
    fputs("\nOptions:\n", f);
    for (const cli_option *o = c->opts; !is_end(o); o++)
        if (!(o->flags & CLI_HIDDEN)) print_option(o, f);
    fputs("  -h, --help          this help\n", f);
    if (c->notes) fprintf(f, "\n%s", c->notes);
    if (c->outputs) fprintf(f, "\nOutputs:\n%s", c->outputs);
    if (c->example) {   /* "Examples:" when several lines start a command */
        int n = 0;
        for (const char *p = c->example; *p; p++)
            n += (p == c->example || p[-1] == '\n') && !strncmp(p, "  pandas ", 9);
        fprintf(f, "\n%s\n%s", n > 1 ? "Examples:" : "Example:", c->example);
    }
}
