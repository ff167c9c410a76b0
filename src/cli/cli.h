/* src/cli/cli.h — helpers shared by the `pandas` subcommands (the only code that prints/exits).
 *
 * Each subcommand is `int pn_cmd_<name>(int argc, char **argv)` with argv[0] the command name,
 * listed once in src/cli/commands.def.  It returns the process exit status: 0 success, 1 failure
 * of the work (message printed by cli_fail), 2 bad usage (cli_usage_error).
 */
#ifndef PN_CLI_CLI_H
#define PN_CLI_CLI_H

#include "cli/opts.h"
#include "mesh/mesh.h"
#include "edit/mask.h"
#include "model/frame.h"

#include <stdio.h>

#define PN_CMD(name, summary) int pn_cmd_##name(int argc, char **argv);
#include "cli/commands.def"
#undef PN_CMD
#define PN_INFO(topic, summary) int pn_info_##topic(int argc, char **argv);
#include "cli/info.def"
#undef PN_INFO

/* Prints "pandas: <last error>" (and its source location when PANDAS_DEBUG is set); returns 1.
 * The message as cli_error_message gives it. */
int cli_fail(void);
/* The last error with the parameters it names (PN_PARAM, core/pn.h) spelled as this command's
 * flags: "lr" -> "--lr", "loss_scale" -> "--loss-scale", and the few whose flag is named
 * otherwise ("data_dir" -> "--data", ...: main.c); "" if none.  Valid until the next call on
 * this thread. */
const char *cli_error_message(void);
/* Prints the one line "pandas <cmd>: <message> (try 'pandas <cmd> --help')"; returns 2. */
int cli_usage_error(const char *cmd, const char *fmt, ...) PN_PRINTF(2, 3);

/* True for -h / --help. */
bool cli_is_help(const char *arg);

/* The mask options of the editing commands (--vertex-mask, --rule, --soft W), one table block:
 * CLI_MASK_OPTIONS(&mo) inside a cli_option table; defaults: face mask, majority, no softening. */
/* --frame of the masked edits (edit/frame.h): stores a pn_edit_frame.  CLI_FRAME_OPTION(&f). */
#define CLI_FRAME_OPTION(f)                                                                      \
    {"--frame", CLI_ENUM, (f), NULL,                                                             \
     "masked parts: parent = turned with their surroundings (a raised arm\n"                     \
     "stays on its shoulder; docs/model.md \"The parent frame\"), world =\n"                     \
     "the paper's per-face Jacobians as decoded", .choices = "parent|world"}
typedef struct cli_mask_opts { int vertex, rule; double soft; } cli_mask_opts;
#define CLI_MASK_OPTS_DEFAULT {0, PN_MASK_MAJORITY, 0}
#define CLI_MASK_OPTIONS(mo)                                                                     \
    {"--vertex-mask", CLI_FLAG, &(mo)->vertex, NULL,                                             \
     "mask files list vertices (indices, or one value per vertex)", .set = 1},                   \
    {"--rule", CLI_ENUM, &(mo)->rule, NULL,                                                      \
     "vertex -> face rule for vertex and painted masks: a face is in when\n"                     \
     "any / all / at least 2 of its 3 vertices are", .choices = "any|all|majority"},             \
    {"--soft", CLI_DBL, &(mo)->soft, "W",                                                        \
     "soften the mask across its border over width W (mesh units, heat\n"                        \
     "diffusion; 0 = binary)", .lo = 0, .hi = 1e30}

/* The inputs' frame against the model's (model/frame.h): --units m|cm|mm, --up y|z, --force.
 * CLI_FRAME_IN_OPTIONS(&fi) inside a cli_option table; cli_frame_opts turns fi into the
 * session's pn_frame_opts (coordinates scaled into metres, Z up turned to Y up, back on output). */
typedef struct cli_frame_in { int units, up, force; } cli_frame_in;
#define CLI_FRAME_IN_OPTIONS(fi)                                                                 \
    {"--units", CLI_ENUM, &(fi)->units, NULL,                                                    \
     "units of the input meshes: converted to the model's metres on\n"                          \
     "reading and back on writing", .choices = "m|cm|mm"},                                     \
    {"--up", CLI_ENUM, &(fi)->up, NULL,                                                          \
     "up axis of the input meshes (z: Blender's; turned to the model's Y\n"                     \
     "up on reading and back on writing)", .choices = "y|z"},                                    \
    {"--force", CLI_FLAG, &(fi)->force, NULL,                                                    \
     "use inputs whose size or axes do not match the model's training\n"                        \
     "frame (an error without it)", .set = 1}
pn_frame_opts cli_frame_opts(const cli_frame_in *fi);

/* True when path ends in .ply or .obj (any case): a mesh file name. */
bool cli_is_mesh_name(const char *path);
/* --out of a command that writes a folder: a mesh file name there is a usage error ("--out
 * fist.ply: WHAT writes a folder, not one mesh file").  Returns 0, or 2 after the message. */
int cli_out_folder(const char *cmd, const char *out, const char *what);

/* Nothing overwritten by surprise (src/cli/out_paths.c).  An input of a command: the option
 * that named it ("--source") and its path (NULL: not given). */
typedef struct cli_input { const char *opt, *path; } cli_input;
/* --out naming one of the n inputs (the same file, or the same text when either is missing) is
 * a usage error.  Returns 0, or 2 after the message. */
int cli_out_not_input(const char *cmd, const char *out, const cli_input *in, int n);
/* --out ending in an extension that is not .ply/.obj (".stl", ".png": 1-4 characters with a
 * letter, not an existing folder) is a usage error; file_ok: the command also writes one mesh
 * file (the message says so).  Returns 0, or 2 after the message. */
int cli_out_kind(const char *cmd, const char *out, int file_ok);
/* An output folder holding an earlier run (dir/summary.json) has that run replaced as a whole:
 * the files its summary lists under "file" keys that lie in dir, and the summary, are removed
 * and listed on stderr (unless quiet); other files in dir are kept.  Refused (usage error) when
 * one of those files is one of the n inputs.  Returns 0, 1 (I/O error printed) or 2. */
int cli_out_replace_run(const char *cmd, const char *dir, const cli_input *in, int n_in, int quiet);

/* `--render FILE` of the editing commands: a strip (PNG) or an animation (FILE ending in .gif) of
 * the source X and the n vertex sets V[i] (nv x 3 each, X's connectivity) with their captions
 * (may be NULL), the face mask (nf values, >= 0.5 drawn in colour; may be NULL) on every result
 * panel.  Returns 0, or 1 after printing the error. */
int cli_render_results(const char *path, const pn_mesh *X, const double *const *V, int n,
                       const char *const *captions, const double *mask);

/* `--anchor SPEC` of deform and interp (src/cli/edit_common.c; docs/formats.md "Anchor vertex
 * sets"): where a full deformation is placed.  SPEC: "centroid" (X's centroid, the default),
 * "vertices:FILE" (a vertex set: .npy index list, 0/1 flags or weights per vertex, or a text index
 * list) or "mask:FILE" (a face mask read as --mask is, with vertex weight = the largest value of
 * the vertex's faces).  cli_anchor_parse gives the kind and *file (points into spec; NULL for
 * centroid); CLI_ANCHOR_BAD for any other text (a usage error). */
typedef enum cli_anchor_kind {
    CLI_ANCHOR_BAD = -1, CLI_ANCHOR_CENTROID = 0, CLI_ANCHOR_VERTICES, CLI_ANCHOR_MASK
} cli_anchor_kind;
cli_anchor_kind cli_anchor_parse(const char *spec, const char **file);
/* w (nv, caller-allocated, written) = the anchor weights of a vertices: or mask: spec on X
 * (vertex, rule: the mask options, for mask: files); *n_fixed = vertices with w > 0.  Errors
 * (PN_ERR_INVALID / FORMAT / IO) name the file: an index out of range or listed twice, a flag
 * array of the wrong size, a weight outside [0, 1], a set that selects no vertex. */
pn_status cli_anchor_weights(const char *spec, const pn_mesh *X, int vertex, pn_mask_rule rule,
                             double *w, int *n_fixed);

/* Writes root as indented JSON to path atomically, and prints "summary: PATH" unless quiet.
 * Returns 0, or 1 after printing the error. */
struct cJSON;
int cli_write_json(const char *path, const struct cJSON *root, int quiet);

/* Writes a JSON string literal (with escapes) to f. */
void cli_json_string(FILE *f, const char *s);

#endif
