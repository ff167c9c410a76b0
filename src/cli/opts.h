/* src/cli/opts.h — declarative command-line options: each command declares its options once, in
 * a table that both parses argv and prints `--help` (docs/cli.md).
 *
 * A command is a cli_command: name, usage line(s), description, the option table, notes,
 * outputs and its example (printed last).  Each option names its flag, type, value name,
 * destination, range (int/double), choices (enum), help text and flags.  The default shown in
 * the help is the destination's value before parsing (set it before calling cli_parse), unless
 * `def` overrides the text or CLI_NODEF hides it.
 *
 *   type       destination      value
 *   CLI_STR    const char **    the argument as given (argv is not copied)
 *   CLI_INT    int *            integer in [lo, hi]
 *   CLI_LONG   long *           integer in [lo, hi] (|value| < 2^53)
 *   CLI_DBL    double *         finite number in [lo, hi]
 *   CLI_FLAG   int *            no value: stores `set`
 *   CLI_ENUM   int *            one of `choices` ("a|b|c"): stores its index
 *   CLI_COLOR  uint8_t[3]       #RRGGBB, RRGGBB, R,G,B (0..255) or r,g,b (fractions in [0, 1])
 *   CLI_LIST   cli_list *       every occurrence appended, in command-line order, with its flag
 *                               (several options may share one list; CLI_NOVAL: no value)
 * An option whose name does not start with '-' takes the positional arguments (CLI_LIST or
 * CLI_STR); without one, positional arguments are usage errors.
 *
 * Accepted spellings: `--opt VALUE` and `--opt=VALUE`; a value may start with '-'.  An option
 * that is not a CLI_LIST is given at most once: a second value (`--model a --model b`), or two
 * options with one destination (`--plain --residual`, an alias and its name), is a usage error;
 * a flag repeated as itself is accepted (the same meaning twice).  `-h` and
 * `--help` print the help (exit 0).  Usage errors (exit 2) print one line: "pandas CMD:
 * MESSAGE (try 'pandas CMD --help')"; an unknown option names the closest known one.
 */
#ifndef PN_CLI_OPTS_H
#define PN_CLI_OPTS_H

#include <stdint.h>
#include <stdio.h>

typedef enum cli_type {
    CLI_STR, CLI_INT, CLI_LONG, CLI_DBL, CLI_FLAG, CLI_ENUM, CLI_COLOR, CLI_LIST
} cli_type;

enum {
    CLI_REQ = 1,     /* must be given (reported together: "--model and --out are required") */
    CLI_HIDDEN = 2,  /* accepted, not listed (old spellings kept as aliases) */
    CLI_NODEF = 4,   /* no "(default ...)" in the help */
    CLI_NOVAL = 8,   /* CLI_LIST: an option without a value (its item's value is NULL) */
};

typedef struct cli_item { const char *opt, *val; } cli_item;
typedef struct cli_list { cli_item *v; int n, cap; } cli_list;   /* free with cli_list_free */

typedef struct cli_option {
    const char *name;     /* "--steps", "-k", or a positional name ("POSE.ply..."); NULL with
                           * a help text: a heading line in the help ("Camera:") */
    cli_type type;
    void *dst;
    const char *arg;      /* value name in the help ("N", "FILE"); NULL: from the type */
    const char *help;     /* may hold '\n' (continuation lines are indented) */
    unsigned flags;
    double lo, hi;        /* CLI_INT / CLI_LONG / CLI_DBL range */
    const char *choices;  /* CLI_ENUM: "any|all|majority" */
    int set;              /* CLI_FLAG: the value stored */
    const char *def;      /* default text instead of the destination's value */
} cli_option;

/* A heading line in the option list of the help ("Camera:"). */
#define CLI_HEADING(text) {.help = (text)}

typedef struct cli_command {
    const char *name;         /* "partial", "info mesh" (messages, help) */
    const char *usage;        /* after "usage: pandas "; further lines start with spaces */
    const char *description;
    const cli_option *opts;   /* terminated by an entry with name and help NULL */
    const char *notes;        /* optional paragraph after the options (errors, exit status) */
    const char *outputs;      /* optional "Outputs:" paragraph */
    const char *example;      /* printed last, under "Example:" / "Examples:" */
} cli_command;

/* Parses argv[1..argc) into the destinations.  Returns 1 to go on; 0 when the command must
 * return *rc: 0 after printing the help, 2 after a usage error.  Lists may hold items on
 * return either way: free them with cli_list_free. */
int cli_parse(const cli_command *c, int argc, char **argv, int *rc);

/* Prints the help of c to f (usage, description, options with defaults, notes, outputs,
 * example).  The defaults shown are the destinations' current values. */
void cli_print_help(const cli_command *c, FILE *f);

/* The value of the last `--name VALUE` / `--name=VALUE` in argv (NULL when absent), for the
 * few options that must be known before the table is parsed (train --config). */
const char *cli_peek(int argc, char **argv, const char *name);

/* Colour text (as CLI_COLOR) -> rgb; false (nothing printed) when it is none of the forms. */
int cli_color_parse(const char *text, uint8_t rgb[3]);

/* Appends (opt, val) to l; false on memory failure. */
int cli_list_push(cli_list *l, const char *opt, const char *val);
void cli_list_free(cli_list *l);

/* Levenshtein distance of a and b (1000 when either has 64 characters or more). */
int cli_edit_distance(const char *a, const char *b);

/* The closest of the command's visible option names to `name` (edit distance), or NULL when
 * none is within reach. */
const char *cli_closest_option(const cli_command *c, const char *name);

#endif
