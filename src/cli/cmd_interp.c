/* src/cli/cmd_interp.c — `pandas interp`, and through it `deform`, `partial` and `transfer`:
 * a path in the feature field Z_t = zA + alpha m_t (zB - zA), decoded on the source, written as one
 * binary PLY per step plus summary.json, or as one mesh file when --out names one and there is a
 * single step (edit/edit.h; docs/design.md §7).
 */
#include "cli/cli.h"
#include "core/fileio.h"
#include "edit/locality.h"
#include "edit/session.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define TRY(e) do { pn_status s_ = (e); if (s_ != PN_OK) return s_; } while (0)

typedef enum { K_INTERP, K_PARTIAL, K_DEFORM, K_TRANSFER } kind;

typedef struct interp_args {
    kind k;
    const char *cmd, *model, *source, *target, *from, *out, *mask, *cache, *pose_source;
    const char *reference, *render, *anchor;
    int steps, colors, report, quiet, mode, frame, keep;
    cli_mask_opts mo;
    cli_frame_in fi;
} interp_args;

static const char *const usage_of[] = {
    "interp --model M.safetensors --source X.ply --target Y.ply --out DIR\n"
    "                     [--from Y1.ply] [--steps N] [--mask FILE [--soft W]]\n"
    "                     [--anchor centroid|vertices:FILE|mask:FILE] [options]",
    "partial --model M.safetensors --source X.ply --target Y.ply --mask FILE\n"
    "                      --out DIR|FILE.ply [--from Y1.ply] [--steps N] [--soft W] [--report]",
    "deform --model M.safetensors --source X.ply --target Y.ply --out DIR|FILE.ply\n"
    "                     [--anchor centroid|vertices:FILE|mask:FILE] [options]",
    "transfer --model M.safetensors --source XA.ply --pose-source XB.ply\n"
    "                       --target YB.ply --out DIR|FILE.ply [--mask FILE] [--steps N] [options]",
};

static const char *const description_of[] = {
    "Interpolates linearly in the feature field from the source X (or from the pose --from Y1 of\n"
    "the same identity) to the pose Y: Z_t = zA + alpha (zB - zA), alpha = 0, 1/(N-1), ..., 1, and\n"
    "decodes each step on X's connectivity.  Y may have any connectivity.  Residual decoding\n"
    "(default) returns X exactly at alpha = 0 from X; --plain decodes the field directly.  With\n"
    "--mask, the interpolation is restricted to the mask (as `pandas partial`).\n",
    "Partial deformation / interpolation: the interpolation of `pandas interp` restricted to the\n"
    "faces of a mask, Z_t = zA + alpha m_t (zB - zA), anchored so that the unmasked region stays in\n"
    "place.  --steps 1 (default) writes the full partial deformation (alpha = 1).  --report adds the\n"
    "locality of the last step: mean displacement inside / outside the mask and by edge distance\n"
    "from its border, and the change of the normal angle across the border (printed, and in\n"
    "summary.json when --out is a folder).\n",
    "Reconstructs the pose Y (any connectivity) on the source X: Z_t = z = Enc_D(Y) - Enc_D(X)\n"
    "everywhere, decoded plainly (D(f, z), the paper's reconstruction; --residual for\n"
    "X + D(f, z) - D(f, 0)).  Y is a pose of the same person as X: for another person's pose,\n"
    "use `pandas transfer` (a note says so when Y looks like another person).\n",
    "Motion transfer: the code of pose YB of identity B, z = Enc_D(YB) - Enc_D(XB), applied to\n"
    "identity A: Decode(f(XA), alpha m z) on XA (m = 1 without --mask; the mask is on XA).  XA and\n"
    "XB may differ in connectivity.  --steps N interpolates alpha from 0 to 1 (default 1: alpha=1).\n",
};

static const char notes[] =
    "Errors: a mask of the wrong size, an empty mask or weights outside [0, 1], a model trained\n"
    "with more eigenpairs than the operators, meshes the model cannot read are reported with the\n"
    "file name (exit 1); bad usage exits 2.  Mask files: docs/formats.md, \"Face masks\".\n";

static const char outputs[] =
    "  --out DIR           DIR/<command>_NNN.ply, one binary PLY per step (coloured by the mask\n"
    "                      unless --no-colors), and DIR/summary.json (files, alphas, timings,\n"
    "                      the locality report)\n"
    "  --out FILE.ply|.obj with one step: that mesh file only (OBJ keeps the colours as\n"
    "                      `v x y z r g b`); a name ending in .ply/.obj with several steps is an\n"
    "                      error\n"
    "  --render FILE       the figure (PNG strip, or GIF animation)\n";

static const char *const example_of[] = {
    "  pandas interp --model hand.safetensors --source templates/h01_rest.ply \\\n"
    "      --target poses/h01_fist.ply --steps 10 --out interp/ --render interp.gif\n",
    "  pandas partial --model hand.safetensors --source templates/h01_rest.ply \\\n"
    "      --target poses/h01_fist.ply --mask index.npy --steps 5 --soft 0.01 --out out/\n",
    "  pandas deform --model hand.safetensors --source templates/h01_rest.ply \\\n"
    "      --target poses/h01_fist.ply --out fist.ply\n",
    "  pandas transfer --model hand.safetensors --source templates/h01_rest.ply \\\n"
    "      --pose-source templates/h02_rest.ply --target poses/h02_fist.ply --out h01_fist.ply\n",
};

#define N_INPUTS 9

/* The input files of the run (in, up to N_INPUTS); returns their count. */
static int inputs_of(const interp_args *a, cli_input *in) {
    int n = 0;
    in[n++] = (cli_input){"--source", a->source};
    in[n++] = (cli_input){"--target", a->target};
    in[n++] = (cli_input){"--from", a->from};
    in[n++] = (cli_input){"--pose-source", a->pose_source};
    in[n++] = (cli_input){"--mask", a->mask};
    in[n++] = (cli_input){"--reference", a->reference};
    in[n++] = (cli_input){"--model", a->model};
    in[n++] = (cli_input){"--render", a->render};
    const char *af;
    cli_anchor_parse(a->anchor, &af);
    in[n++] = (cli_input){"--anchor", af};
    return n;
}

/* Parses the options of kind a->k into a; 1 to go on, else 0 with *rc the exit status. */
static int parse_args(interp_args *a, int argc, char **argv, int *rc) {
    const kind k = a->k;
    cli_option o[40];
    int n = 0;
    o[n++] = (cli_option){"--model", CLI_STR, &a->model, "FILE|NAME", "trained model (.safetensors, `pandas train`), or a\n"
        "shipped model's name: hand, body (models/README.md)", .flags = CLI_REQ};
    o[n++] = (cli_option){"--source", CLI_STR, &a->source, "FILE",
        k == K_TRANSFER ? "identity A: the neutral mesh XA the result is decoded on"
                        : "source / neutral mesh X (PLY or OBJ) the model decodes on", .flags = CLI_REQ};
    if (k == K_TRANSFER)
        o[n++] = (cli_option){"--pose-source", CLI_STR, &a->pose_source, "FILE",
                              "identity B: the neutral mesh XB the pose comes from", .flags = CLI_REQ};
    o[n++] = (cli_option){"--target", CLI_STR, &a->target, "FILE",
        k == K_TRANSFER ? "the pose YB of identity B (XB's connectivity or any)"
                        : "the pose to reach (any connectivity)", .flags = CLI_REQ};
    if (k == K_INTERP || k == K_PARTIAL)
        o[n++] = (cli_option){"--from", CLI_STR, &a->from, "FILE", "start pose Y1 instead of X (same identity)", .flags = 0};
    o[n++] = (cli_option){"--out", CLI_STR, &a->out, "DIR|FILE",
        k == K_INTERP ? "output folder (created); a mesh file name with --steps 1 (see Outputs)"
                      : "output folder (created), or a mesh file with one step (see Outputs)", .flags = CLI_REQ};
    o[n++] = (cli_option){"--steps", CLI_INT, &a->steps, "N", "number of steps, alpha = k/(N-1) (N = 1: alpha = 1)",
                          .lo = 1, .hi = 100000};
    o[n++] = (cli_option){"--mask", CLI_STR, &a->mask, "FILE",
        "face mask: .npy (face indices, 0/1 or weights per face), text index\n"
        "list, or a painted PLY/OBJ (vertex colours); see `pandas mask --help`",
        .flags = k == K_PARTIAL ? CLI_REQ : 0};
    cli_option mopts[] = {CLI_MASK_OPTIONS(&a->mo)};
    for (int i = 0; i < 3; i++) o[n++] = mopts[i];
    if (k != K_DEFORM) o[n++] = (cli_option)CLI_FRAME_OPTION(&a->frame);
    o[n++] = (cli_option){"--plain", CLI_FLAG, &a->mode, NULL,
        k == K_DEFORM ? "decode the field directly: D(f, z) (default for deform)"
                      : "decode the field directly: D(f, z)", .set = PN_EDIT_PLAIN};
    o[n++] = (cli_option){"--residual", CLI_FLAG, &a->mode, NULL,
        k == K_DEFORM ? "X + D(f, z) - D(f, 0)"
                      : "X + D(f, z) - D(f, 0), exactly X at alpha 0 (default)", .set = PN_EDIT_RESIDUAL};
    o[n++] = (cli_option){"--no-colors", CLI_FLAG, &a->colors, NULL, "do not colour the output vertices by the mask", .set = 0};
    if (k == K_INTERP)
        o[n++] = (cli_option){"--endpoints", CLI_ENUM, &a->keep, NULL,
            "decoded: every step as decoded; kept: each step plus the\n"
            "endpoints' decoding errors blended along the path,\n"
            "(1-alpha)(A - D(zA)) + alpha (Y - D(zB)), so that alpha = 0 is the\n"
            "start (X or --from) and alpha = 1 is Y exactly (Y and --from registered\n"
            "to X; docs/edit.md \"Interpolation\")", .choices = "decoded|kept"};
    if (k == K_DEFORM || k == K_INTERP)
        o[n++] = (cli_option){"--anchor", CLI_STR, &a->anchor, "SPEC",
            "where the result is placed (a translation per connected component;\n"
            "the shape is unchanged): centroid = X's centroid (the paper's);\n"
            "vertices:FILE = the vertices listed in FILE (.npy or text list of\n"
            "vertex indices of X, or .npy 0/1 flags or weights per vertex) stay\n"
            "where they are in X, in least squares (the wrist, the feet);\n"
            "mask:FILE = the same for the vertices of a face mask's faces (read as\n"
            "--mask, with --vertex-mask and --rule).  A component with none of\n"
            "them keeps the centroid.  Not with --mask, whose path keeps the\n"
            "unmasked region in place (docs/edit.md \"Anchor\")",
            .def = "centroid"};
    if (k != K_DEFORM) {
        o[n++] = (cli_option){"--report", CLI_FLAG, &a->report, NULL,
            "locality report of the last step (needs --mask)", .set = 1};
        o[n++] = (cli_option){"--reference", CLI_STR, &a->reference, "FILE",
            "the report's errors against this mesh (the expected result,\n"
            "registered to X); without it the report is locality only", .flags = 0};
    }
    o[n++] = (cli_option){"--cache", CLI_STR, &a->cache, "DIR",
        "operator cache (\"\" = none)", .def = "$PANDAS_CACHE or ~/.cache/pandas/ops"};
    o[n++] = (cli_option){"--render", CLI_STR, &a->render, "FILE",
        "also draw the source and every step in one strip (PNG), or an\n"
        "animation when FILE ends in .gif, the mask in colour", .flags = 0};
    cli_option fopts[] = {CLI_FRAME_IN_OPTIONS(&a->fi)};
    for (int i = 0; i < 3; i++) o[n++] = fopts[i];
    o[n++] = (cli_option){"--quiet", CLI_FLAG, &a->quiet, NULL, "print only errors", .set = 1};
    o[n++] = (cli_option){0};
    const cli_command c = {a->cmd, usage_of[k], description_of[k], o, notes, outputs, example_of[k]};
    if (!cli_parse(&c, argc, argv, rc)) return 0;
    *rc = 2;
    if (a->report && !a->mask) return cli_usage_error(a->cmd, "--report needs --mask"), 0;
    if (a->mo.soft > 0 && !a->mask) return cli_usage_error(a->cmd, "--soft needs --mask"), 0;
    const char *af;
    const cli_anchor_kind ak = cli_anchor_parse(a->anchor, &af);
    if (ak == CLI_ANCHOR_BAD)
        return cli_usage_error(a->cmd, "--anchor %s: give centroid, vertices:FILE or mask:FILE",
                               a->anchor), 0;
    if (ak != CLI_ANCHOR_CENTROID && a->mask)
        return cli_usage_error(a->cmd, "--anchor is for the full path: a masked path is anchored "
                               "on the unmasked region"), 0;
    if (a->keep && a->mask)
        return cli_usage_error(a->cmd, "--endpoints kept is for the full path: a masked path "
                               "does not end at --target (use `pandas partial`)"), 0;
    if (cli_is_mesh_name(a->out) && a->steps > 1)
        return cli_usage_error(a->cmd, "--out %s: %d steps make a sequence: give a folder",
                               a->out, a->steps), 0;
    cli_input in[N_INPUTS];
    const int n_in = inputs_of(a, in);
    if ((*rc = cli_out_kind(a->cmd, a->out, 1)) != 0 ||
        (*rc = cli_out_not_input(a->cmd, a->out, in, n_in)) != 0)
        return 0;
    *rc = 0;
    return 1;
}

/* The subject key of a file name ("h02" of ".../h02_fist.ply": letters then digits before the
 * first '_'), into key; 0 when the name has none. */
static int subject_key(const char *path, char *key, size_t n) {
    const char *b = strrchr(path, '/');
    b = b ? b + 1 : path;
    size_t l = strcspn(b, "_"), k = 0;
    if (!b[l] || l >= n) return 0;
    while (k < l && ((b[k] >= 'a' && b[k] <= 'z') || (b[k] >= 'A' && b[k] <= 'Z'))) k++;
    if (k == 0 || k == l) return 0;
    for (size_t j = k; j < l; j++)
        if (b[j] < '0' || b[j] > '9') return 0;
    snprintf(key, n, "%.*s", (int)l, b);
    return 1;
}

/* Median over the faces' edges of |log(length in Y / length in X)| (X, Y registered): about
 * 0.01-0.06 between poses of one person in the shipped data, 0.1-0.45 between people. */
static double edge_log_ratio(const pn_mesh *X, const pn_mesh *Y) {
    const long n = 3L * X->nf;
    double *r = pn_malloc_array((size_t)n + 1, sizeof *r);
    if (!r) return 0;
    long k = 0;
    for (int f = 0; f < X->nf; f++)
        for (int e = 0; e < 3; e++) {
            int i = X->F[3 * f + e], j = X->F[3 * f + (e + 1) % 3];
            double lx = 0, ly = 0;
            for (int c = 0; c < 3; c++) {
                lx += (X->V[3 * i + c] - X->V[3 * j + c]) * (X->V[3 * i + c] - X->V[3 * j + c]);
                ly += (Y->V[3 * i + c] - Y->V[3 * j + c]) * (Y->V[3 * i + c] - Y->V[3 * j + c]);
            }
            if (lx > 0 && ly > 0) r[k++] = fabs(0.5 * log(ly / lx));
        }
    double m = 0;
    for (long i = 0; i < k; i++) {   /* median by counting: n is small */
        long below = 0, same = 0;
        for (long j = 0; j < k; j++) below += r[j] < r[i], same += r[j] == r[i];
        if (2 * below <= k && 2 * (below + same) >= k) { m = r[i]; break; }
    }
    pn_free(r);
    return m;
}

/* deform: a note when the target looks like another person than the source (another subject
 * key in the file names, or, registered, edge lengths that differ as between people): deform
 * reproduces the target's shape, `pandas transfer` moves a pose onto another person. */
static void identity_note(const interp_args *a, const pn_edit_session *S) {
    char ks[64], kt[64], why[160] = "";
    if (subject_key(a->source, ks, sizeof ks) && subject_key(a->target, kt, sizeof kt) &&
        strcmp(ks, kt))
        snprintf(why, sizeof why, "subject %s, the source is %s", kt, ks);
    pn_mesh Y;
    if (!why[0] && pn_mesh_read(&Y, a->target) == PN_OK) {
        pn_frame_to_model(&Y, &S->fo);
        if (Y.nv == S->X.nv && Y.nf == S->X.nf && !memcmp(Y.F, S->X.F, 3 * sizeof(int) * (size_t)Y.nf)) {
            double m = edge_log_ratio(&S->X, &Y);
            if (m > 0.08)
                snprintf(why, sizeof why, "its edges differ from the source's by %.0f%% (median; "
                         "poses of one person: under 8%%)", 100 * (exp(m) - 1));
        }
        pn_mesh_free(&Y);
    }
    if (why[0])
        fprintf(stderr, "pandas deform: note: the target looks like another person (%s): deform "
                "reproduces its shape on the source's mesh; to give the source this pose, use "
                "`pandas transfer --source %s --pose-source NEUTRAL --target %s` with NEUTRAL the "
                "target person's neutral mesh\n", why, a->source, a->target);
}

/* Adds the locality report to obj and prints it. */
static void add_locality(cJSON *obj, const pn_edit_locality *L, int quiet) {
    cJSON *r = cJSON_AddObjectToObject(obj, "locality");
    cJSON_AddNumberToObject(r, "mean_inside", L->mean_in);
    cJSON_AddNumberToObject(r, "mean_border", L->mean_border);
    cJSON_AddNumberToObject(r, "mean_outside", L->mean_out);
    cJSON_AddNumberToObject(r, "max_outside", L->max_out);
    cJSON_AddNumberToObject(r, "outside_over_inside", L->ratio_out_in);
    cJSON_AddNumberToObject(r, "normal_jump_border_deg", L->jump_border_deg);
    cJSON_AddNumberToObject(r, "normal_jump_border_max_deg", L->jump_border_max_deg);
    cJSON_AddNumberToObject(r, "normal_jump_inside_deg", L->jump_inside_deg);
    cJSON_AddNumberToObject(r, "normal_jump_outside_deg", L->jump_outside_deg);
    cJSON_AddNumberToObject(r, "bin_width", L->bin_width);
    if (L->has_ref) {
        cJSON_AddNumberToObject(r, "error_inside", L->err_in);
        cJSON_AddNumberToObject(r, "error_border", L->err_border);
        cJSON_AddNumberToObject(r, "error_outside", L->err_out);
        cJSON_AddNumberToObject(r, "reference_normal_jump_border_deg", L->ref_jump_border_deg);
        cJSON_AddNumberToObject(r, "normal_angle_error_border_deg", L->angle_err_border_deg);
        cJSON_AddNumberToObject(r, "normal_angle_error_border_max_deg", L->angle_err_border_max_deg);
        cJSON_AddNumberToObject(r, "normal_angle_error_inside_deg", L->angle_err_inside_deg);
        cJSON_AddNumberToObject(r, "normal_angle_error_outside_deg", L->angle_err_outside_deg);
    }
    cJSON *bins = cJSON_AddArrayToObject(r, "bins");
    for (int i = 0; i < 2 * L->n_side; i++) {
        if (!L->bin_count[i]) continue;
        cJSON *b = cJSON_CreateObject();
        cJSON_AddNumberToObject(b, "from", (i - L->n_side) * L->bin_width);
        cJSON_AddNumberToObject(b, "to", (i - L->n_side + 1) * L->bin_width);
        cJSON_AddNumberToObject(b, "vertices", L->bin_count[i]);
        cJSON_AddNumberToObject(b, "mean_displacement", L->bin_mean[i]);
        cJSON_AddItemToArray(bins, b);
    }
    if (quiet) return;
    printf("locality: mean displacement inside %.4g, border %.4g, outside %.4g (ratio %.4f), "
           "max outside %.4g\n", L->mean_in, L->mean_border, L->mean_out, L->ratio_out_in,
           L->max_out);
    printf("normal-angle change: border edges %.3f deg (max %.3f), inside %.3f, outside %.3f\n",
           L->jump_border_deg, L->jump_border_max_deg, L->jump_inside_deg, L->jump_outside_deg);
    if (L->has_ref) {
        printf("against the reference: error inside %.4g, border %.4g, outside %.4g; border "
               "normal angle: reference changes %.3f deg, error %.3f deg (max %.3f; inside %.3f, "
               "outside %.3f)\n", L->err_in, L->err_border, L->err_out, L->ref_jump_border_deg,
               L->angle_err_border_deg, L->angle_err_border_max_deg, L->angle_err_inside_deg,
               L->angle_err_outside_deg);
    }
    printf("%22s %9s %12s\n", "edge distance (-in)", "vertices", "mean disp.");
    for (int i = 0; i < 2 * L->n_side; i++)
        if (L->bin_count[i])
            printf("  [%8.4g, %8.4g) %9d %12.4g\n", (i - L->n_side) * L->bin_width,
                   (i - L->n_side + 1) * L->bin_width, L->bin_count[i], L->bin_mean[i]);
}


/* The state of one run: codes, masks, the vertices of every step (for --render), the summary. */
typedef struct interp_run {
    pn_edit_session S, B;
    pn_real *zA, *zB;
    double *m, *region, *V, *all;
    double *cA, *cB;   /* --endpoints kept: A - D(zA) and Y - D(zB) (nv x 3) */
    double *aw;        /* --anchor vertices: / mask:: the anchor weights (nv), else NULL */
    pn_real *Zw;       /* with aw: the field of a step (nf x r) */
    int n_fixed;       /* with aw: vertices of weight > 0 */
    cJSON *root;
    double t_dec;
} interp_run;

static void run_free(interp_run *r) {
    cJSON_Delete(r->root);
    pn_free(r->zA); pn_free(r->zB); pn_free(r->m); pn_free(r->region); pn_free(r->V);
    pn_free(r->all);
    pn_free(r->cA); pn_free(r->cB);
    pn_free(r->aw); pn_free(r->Zw);
    pn_edit_session_free(&r->B);
    pn_edit_session_free(&r->S);
}

/* V (nv x 3) = step alpha of the path zA -> zB (zA NULL: from X) restricted to the mask m (NULL:
 * everywhere): pn_edit_partial, or, with --anchor vertices:/mask: (never with a mask), the same
 * field decoded with the anchor weights r->aw. */
static pn_status decode_step(interp_run *r, const pn_real *zA, const pn_real *zB, double alpha,
                             const double *m, pn_edit_mode mode, double *V) {
    if (!r->aw) return pn_edit_partial(&r->S.e, zA, zB, alpha, m, mode, V);
    pn_edit *e = &r->S.e;
    pn_edit_field_lerp(r->Zw, e->nf, e->r, zA, zB, alpha, NULL);
    return pn_edit_decode(e, r->Zw, r->aw, mode, V);
}

/* *c (nv x 3, allocated) = the mesh at path (in the model's frame; registered to X: the same
 * vertex count and face list, else an error) minus V. */
static pn_status endpoint_error(interp_run *r, const char *path, const double *V, double **c) {
    const pn_mesh *X = &r->S.X;
    pn_mesh Y;
    TRY(pn_mesh_read(&Y, path));
    pn_frame_to_model(&Y, &r->S.fo);
    pn_status s = PN_OK;
    if (!pn_mesh_registered(X, &Y))
        s = PN_FAIL(PN_ERR_INVALID, "%s: --endpoints kept needs a mesh registered to the source "
                    "(the same %d vertices and face list); this one has %d vertices and %d faces%s",
                    path, X->nv, Y.nv, Y.nf, Y.nv == X->nv ? " or another face list" : "");
    else if (!(*c = pn_malloc_array((size_t)X->nv * 3, sizeof **c)))
        s = PN_ERR_NOMEM;
    for (long k = 0; s == PN_OK && k < 3L * X->nv; k++) (*c)[k] = Y.V[k] - V[k];
    pn_mesh_free(&Y);
    return s;
}

/* --endpoints kept: the decoding errors of the two endpoints, A - D(zA) (A = X, or --from) and
 * Y - D(zB). */
static pn_status endpoint_corrections(interp_run *r, const interp_args *a) {
    const pn_edit_mode mode = (pn_edit_mode)a->mode;
    TRY(decode_step(r, a->from ? r->zA : NULL, r->zB, 0.0, NULL, mode, r->V));
    if (a->from) {
        TRY(endpoint_error(r, a->from, r->V, &r->cA));
    } else {
        const long n3 = 3L * r->S.X.nv;
        if (!(r->cA = pn_malloc_array((size_t)n3, sizeof *r->cA))) return PN_ERR_NOMEM;
        for (long k = 0; k < n3; k++) r->cA[k] = r->S.X.V[k] - r->V[k];
    }
    TRY(decode_step(r, a->from ? r->zA : NULL, r->zB, 1.0, NULL, mode, r->V));
    return endpoint_error(r, a->target, r->V, &r->cB);
}

/* Opens the sessions, reads the mask and the codes, allocates; PN_OK or the error. */
static pn_status run_prepare(interp_run *r, const interp_args *a) {
    pn_edit_session *S = &r->S;
    const pn_frame_opts fo = cli_frame_opts(&a->fi);
    TRY(pn_edit_session_open_in(S, a->model, a->source, a->cache, &fo));
    S->e.frame = (pn_edit_frame)a->frame;
    const int rr = S->e.r, nf = S->X.nf;
    const long n3 = 3L * S->X.nv;
    r->zA = pn_calloc((size_t)rr, sizeof *r->zA);
    r->zB = pn_calloc((size_t)rr, sizeof *r->zB);
    r->V = pn_malloc_array((size_t)n3, sizeof *r->V);
    if (a->mask) {
        r->m = pn_malloc_array((size_t)nf, sizeof *r->m);
        r->region = pn_malloc_array((size_t)nf, sizeof *r->region);
    }
    if (a->render) r->all = pn_malloc_array((size_t)(n3 * a->steps), sizeof *r->all);
    r->root = cJSON_CreateObject();
    if (!r->zA || !r->zB || !r->V || (a->mask && (!r->m || !r->region)) || !r->root ||
        (a->render && !r->all))
        return PN_FAIL(PN_ERR_NOMEM, "out of memory");
    const char *af;
    if (cli_anchor_parse(a->anchor, &af) != CLI_ANCHOR_CENTROID) {
        r->aw = pn_malloc_array((size_t)S->X.nv, sizeof *r->aw);
        r->Zw = pn_calloc((size_t)nf * (size_t)rr, sizeof *r->Zw);
        if (!r->aw || !r->Zw) return PN_FAIL(PN_ERR_NOMEM, "out of memory");
        TRY(cli_anchor_weights(a->anchor, &S->X, a->mo.vertex, (pn_mask_rule)a->mo.rule, r->aw,
                               &r->n_fixed));
    }
    if (a->mask) {
        TRY(pn_edit_session_mask(S, a->mask, a->mo.vertex, (pn_mask_rule)a->mo.rule, 0,
                                        r->region));
        memcpy(r->m, r->region, (size_t)nf * sizeof *r->m);
        if (a->mo.soft > 0) TRY(pn_mask_soften(&S->X, r->region, a->mo.soft, r->m));
    }
    if (a->k == K_TRANSFER) {
        TRY(pn_edit_session_open_in(&r->B, a->model, a->pose_source, a->cache, &fo));
        TRY(pn_edit_session_code(&r->B, a->target, r->zB));
    } else {
        TRY(pn_edit_session_code(S, a->target, r->zB));
    }
    if (a->from) TRY(pn_edit_session_code(S, a->from, r->zA));
    if (a->keep) TRY(endpoint_corrections(r, a));
    return PN_OK;
}

static void summary_header(interp_run *r, const interp_args *a) {
    cJSON *root = r->root;
    const int nf = r->S.X.nf;
    cJSON_AddStringToObject(root, "command", a->cmd);
    cJSON_AddStringToObject(root, "model", a->model);
    cJSON_AddStringToObject(root, "source", a->source);
    cJSON_AddStringToObject(root, "target", a->target);
    if (a->from) cJSON_AddStringToObject(root, "from", a->from);
    if (a->pose_source) cJSON_AddStringToObject(root, "pose_source", a->pose_source);
    cJSON_AddStringToObject(root, "mode", a->mode == PN_EDIT_PLAIN ? "plain" : "residual");
    if (a->k == K_INTERP) cJSON_AddStringToObject(root, "endpoints", a->keep ? "kept" : "decoded");
    if (a->mask) {
        cJSON_AddStringToObject(root, "mask", a->mask);
        cJSON_AddNumberToObject(root, "mask_faces", pn_mask_count(r->region, nf));
        cJSON_AddNumberToObject(root, "soft_width", a->mo.soft);
        cJSON_AddStringToObject(root, "frame", a->frame == PN_EDIT_FRAME_WORLD ? "world" : "parent");
    }
    if (r->aw) {
        cJSON_AddStringToObject(root, "anchor", a->anchor);
        cJSON_AddNumberToObject(root, "anchor_vertices", r->n_fixed);
    }
    cJSON_AddNumberToObject(root, "faces", nf);
    cJSON_AddNumberToObject(root, "vertices", r->S.X.nv);
    cJSON_AddNumberToObject(root, "encode_source_ms", 1e3 * r->S.e.t_encode);
}

static double alpha_of(int s, int steps) { return steps == 1 ? 1.0 : (double)s / (double)(steps - 1); }

/* Decodes and writes every step (to the folder, or to the one file). */
static pn_status write_steps(interp_run *r, const interp_args *a, int to_file) {
    const long n3 = 3L * r->S.X.nv;
    cJSON *files = cJSON_AddArrayToObject(r->root, "steps");
    for (int s = 0; s < a->steps; s++) {
        double alpha = alpha_of(s, a->steps);
        char path[4096];
        if (to_file) snprintf(path, sizeof path, "%s", a->out);
        else snprintf(path, sizeof path, "%s/%s_%03d.ply", a->out, a->cmd, s);
        TRY(decode_step(r, a->from ? r->zA : NULL, r->zB, alpha, r->m, (pn_edit_mode)a->mode,
                        r->V));
        if (r->cA)   /* --endpoints kept */
            for (long k = 0; k < n3; k++) r->V[k] += (1 - alpha) * r->cA[k] + alpha * r->cB[k];
        TRY(pn_edit_session_write(&r->S, r->V, a->colors ? r->m : NULL, path));
        r->t_dec += r->S.e.t_decode;
        if (r->all) memcpy(r->all + n3 * s, r->V, (size_t)n3 * sizeof *r->V);
        cJSON *f = cJSON_CreateObject();
        cJSON_AddStringToObject(f, "file", path);
        cJSON_AddNumberToObject(f, "alpha", alpha);
        cJSON_AddItemToArray(files, f);
        if (!a->quiet) printf("%s  alpha %.3f\n", path, alpha);
    }
    cJSON_AddNumberToObject(r->root, "decode_ms_mean", 1e3 * r->t_dec / (double)a->steps);
    return PN_OK;
}

/* --render: the source and every step; 0 or 1 (printed). */
static int render_steps(interp_run *r, const interp_args *a) {
    const long n3 = 3L * r->S.X.nv;
    const double **Vs = pn_malloc_array((size_t)a->steps, sizeof *Vs);
    char (*cap)[32] = pn_malloc_array((size_t)a->steps, sizeof *cap);
    const char **caps = pn_malloc_array((size_t)a->steps, sizeof *caps);
    int rc = !Vs || !cap || !caps ? cli_fail() : 0;
    for (int s = 0; !rc && s < a->steps; s++) {
        Vs[s] = r->all + n3 * s;
        snprintf(cap[s], sizeof cap[s], "alpha %.2f", alpha_of(s, a->steps));
        caps[s] = cap[s];
    }
    if (!rc) rc = cli_render_results(a->render, &r->S.X, Vs, a->steps, caps, r->region);
    pn_free(Vs); pn_free(cap); pn_free(caps);
    if (rc) return rc;
    cJSON_AddStringToObject(r->root, "render", a->render);
    if (!a->quiet) printf("figure: %s\n", a->render);
    return 0;
}

/* --report: locality of the last step against the reference (the target when registered). */
static pn_status report_locality(interp_run *r, const interp_args *a) {
    pn_edit_locality L;
    pn_mesh R = {0};
    /* the target is the full pose, not what a partial edit should reach: errors are measured
     * against --reference only */
    const char *rp = a->reference;
    if (rp) {
        TRY(pn_mesh_read(&R, rp));
        pn_frame_to_model(&R, &r->S.fo);
    }
    if (rp && !pn_mesh_registered(&r->S.X, &R)) {   /* registered: the identical face list */
        const int nv = R.nv;
        pn_mesh_free(&R);
        return PN_FAIL(PN_ERR_INVALID, "%s: %d vertices, the source has %d%s (not registered)",
                       rp, nv, r->S.X.nv, nv == r->S.X.nv ? ", but another face list" : "");
    }
    if (!rp && !a->quiet)
        printf("locality only: no --reference, so no errors are reported (the target is the full "
               "pose, not the expected result of a partial edit)\n");
    pn_status ls = pn_edit_locality_compute(&r->S.X, r->V, rp ? R.V : NULL, r->region, 0, 8, &L);
    if (rp) cJSON_AddStringToObject(r->root, "reference", rp);
    pn_mesh_free(&R);
    if (ls != PN_OK) return ls;
    add_locality(r->root, &L, a->quiet);
    return PN_OK;
}

int pn_cmd_interp(int argc, char **argv) {
    interp_args a = {0};
    a.cmd = argv[0];
    a.k = !strcmp(a.cmd, "partial") ? K_PARTIAL : !strcmp(a.cmd, "deform") ? K_DEFORM
        : !strcmp(a.cmd, "transfer") ? K_TRANSFER : K_INTERP;
    a.steps = a.k == K_INTERP ? 10 : 1;
    a.colors = 1;
    a.mode = a.k == K_DEFORM ? PN_EDIT_PLAIN : PN_EDIT_RESIDUAL;
    a.mo = (cli_mask_opts)CLI_MASK_OPTS_DEFAULT;
    int rc;
    if (!parse_args(&a, argc, argv, &rc)) return rc;
    const int to_file = cli_is_mesh_name(a.out);
    interp_run r;
    memset(&r, 0, sizeof r);
    rc = 0;
    if (run_prepare(&r, &a) != PN_OK || (!to_file && pn_mkdir_p(a.out) != PN_OK)) {
        rc = cli_fail();
        goto done;
    }
    cli_input in[N_INPUTS];
    if (!to_file && (rc = cli_out_replace_run(a.cmd, a.out, in, inputs_of(&a, in), a.quiet)) != 0)
        goto done;
    if (a.k == K_DEFORM) identity_note(&a, &r.S);
    summary_header(&r, &a);
    if (write_steps(&r, &a, to_file) != PN_OK) { rc = cli_fail(); goto done; }
    if (a.render && (rc = render_steps(&r, &a)) != 0) goto done;
    if (a.report && report_locality(&r, &a) != PN_OK) { rc = cli_fail(); goto done; }
    if (!to_file) {
        char path[4096];
        snprintf(path, sizeof path, "%s/summary.json", a.out);
        rc = cli_write_json(path, r.root, a.quiet);
    }
    if (!rc && !a.quiet) printf("decode %.2f ms per step\n", 1e3 * r.t_dec / a.steps);
done:
    run_free(&r);
    return rc;
}
