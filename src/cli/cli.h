/* src/cli/cli.h — helpers shared by the `pandas` subcommands (the only code that prints/exits).
 *
 * Each subcommand is `int pn_cmd_<name>(int argc, char **argv)` with argv[0] the command name,
 * listed once in src/cli/commands.def.  It returns the process exit status: 0 success, 1 failure
 * of the work (message printed by cli_fail), 2 bad usage (cli_usage_error).
 */
#ifndef PN_CLI_CLI_H
#define PN_CLI_CLI_H

#include "mesh/mesh.h"
#include "edit/mask.h"

#include <stdio.h>

#define PN_CMD(name, summary) int pn_cmd_##name(int argc, char **argv);
#include "cli/commands.def"
#undef PN_CMD
#define PN_INFO(topic, summary) int pn_info_##topic(int argc, char **argv);
#include "cli/info.def"
#undef PN_INFO

/* Prints "pandas: <last error>" (and its source location when PANDAS_DEBUG is set); returns 1. */
int cli_fail(void);
/* Prints "pandas <cmd>: <message>" and "try 'pandas <cmd> --help'"; returns 2. */
int cli_usage_error(const char *cmd, const char *fmt, ...) PN_PRINTF(2, 3);

/* Option-value parsing with range checks; on error print a usage error and return false. */
bool cli_parse_int(const char *cmd, const char *opt, const char *text, long lo, long hi, long *out);
bool cli_parse_double(const char *cmd, const char *opt, const char *text, double lo, double hi,
                      double *out);
/* True when argv[*i] is opt; then *val = argv[*i + 1] (advancing *i) or a usage error when missing
 * (*val = NULL and *bad = 1). */
bool cli_opt(int argc, char **argv, int *i, const char *opt, const char **val, int *bad);
/* True for -h / --help. */
bool cli_is_help(const char *arg);

/* The mask options of the editing commands: --soft W, --rule any|all|majority, --vertex-mask.  True when argv[*i] was one of them (its value
 * consumed); *bad = 1 after printing a usage error. */
bool cli_mask_opt(int argc, char **argv, int *i, pn_mask_rule *rule, int *vertex, double *soft,
                  int *bad);

/* `--render FILE` of the editing commands: a strip (PNG) or an animation (FILE ending in .gif) of
 * the source X and the n vertex sets V[i] (nv x 3 each, X's connectivity) with their captions
 * (may be NULL), the face mask (nf values, >= 0.5 drawn in colour; may be NULL) on every result
 * panel.  Returns 0, or 1 after printing the error. */
int cli_render_results(const char *path, const pn_mesh *X, const double *const *V, int n,
                       const char *const *captions, const double *mask);

/* Writes root as indented JSON to path atomically, and prints "summary: PATH" unless quiet.
 * Returns 0, or 1 after printing the error. */
struct cJSON;
int cli_write_json(const char *path, const struct cJSON *root, int quiet);

/* Writes a JSON string literal (with escapes) to f. */
void cli_json_string(FILE *f, const char *s);

#endif
