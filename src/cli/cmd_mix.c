/* src/cli/cmd_mix.c — `pandas mix`: several poses, each restricted to its own face mask, combined
 * into one pose: Z_t = sum_j m^j_t z^j (edit/edit.h, pn_edit_mix), decoded on the source.
 */
#include "cli/cli.h"
#include "core/fileio.h"
#include "edit/session.h"

#include <cjson/cJSON.h>
#include <stdlib.h>
#include <string.h>

#define MAX_POSES 64

typedef struct mix_args {
    const char *model, *source, *out, *cache, *render;
    const char *poses[MAX_POSES], *masks[MAX_POSES];
    int n, colors, quiet, mode, frame;
    cli_mask_opts mo;
    cli_frame_in fi;
    cli_list seq;   /* --pose and --mask in command-line order */
} mix_args;

static const char description[] =
    "Mixes poses of the source's identity (or any mesh the model can encode), each restricted to\n"
    "its mask: Z_t = sum_j m^j_t z^j with z^j = Enc_D(Y^j) - Enc_D(X).  Masks are normally\n"
    "disjoint; where they overlap the codes add up (a note says how many faces).  A pose given\n"
    "without a mask applies everywhere.  The region no mask covers stays in place (translation\n"
    "anchor).\n";

static const char outputs[] =
    "  --out DIR           DIR/mix.ply (coloured by the union of the masks) and DIR/summary.json\n"
    "  --out FILE.ply|.obj that mesh file only (OBJ keeps the colours as `v x y z r g b`)\n"
    "  --render FILE       the figure (source and mix, PNG or GIF)\n";

/* Parses into a; pairs each --mask with the --pose before it.  1 to go on, else 0 (*rc). */
/* The input files (in, up to 2 MAX_POSES + 3); returns their count. */
static int inputs_of(const mix_args *a, cli_input *in) {
    int n = 0;
    in[n++] = (cli_input){"--model", a->model};
    in[n++] = (cli_input){"--source", a->source};
    in[n++] = (cli_input){"--render", a->render};
    for (int i = 0; i < a->n; i++) {
        in[n++] = (cli_input){"--pose", a->poses[i]};
        in[n++] = (cli_input){"--mask", a->masks[i]};
    }
    return n;
}

static int parse_args(mix_args *a, int argc, char **argv, int *rc) {
    const cli_option o[] = {
        {"--model", CLI_STR, &a->model, "FILE|NAME", "trained model (.safetensors), or a shipped model's name:\n"
         "hand, body (models/README.md; $PANDAS_MODELS first)", .flags = CLI_REQ},
        {"--source", CLI_STR, &a->source, "FILE", "source / neutral mesh X", .flags = CLI_REQ},
        {"--pose", CLI_LIST, &a->seq, "FILE", "a pose (repeatable, up to 64); the next --mask belongs to it",
         .flags = CLI_REQ},
        {"--mask", CLI_LIST, &a->seq, "FILE", "face mask of the last --pose (.npy / text / painted PLY)",
         .flags = 0},
        CLI_MASK_OPTIONS(&a->mo),
        CLI_FRAME_OPTION(&a->frame),
        {"--plain", CLI_FLAG, &a->mode, NULL, "decode the field directly: D(f, Z)", .set = PN_EDIT_PLAIN},
        {"--residual", CLI_FLAG, &a->mode, NULL, "X + D(f, Z) - D(f, 0) (default)", .set = PN_EDIT_RESIDUAL},
        {"--no-colors", CLI_FLAG, &a->colors, NULL, "plain grey output", .set = 0},
        {"--cache", CLI_STR, &a->cache, "DIR", "operator cache (\"\" = none)",
         .def = "$PANDAS_CACHE or ~/.cache/pandas/ops"},
        {"--render", CLI_STR, &a->render, "FILE", "also draw the source and the mix, the union of the\n"
         "masks in colour, in one strip (PNG), or an animation (.gif)", .flags = 0},
        {"--out", CLI_STR, &a->out, "DIR|FILE", "output folder (created) or mesh file (see Outputs)",
         .flags = CLI_REQ},
        CLI_FRAME_IN_OPTIONS(&a->fi),
        {"--quiet", CLI_FLAG, &a->quiet, NULL, "print only errors", .set = 1},
        {0}};
    const cli_command c = {"mix",
        "mix --model M.safetensors --source X.ply --out DIR|FILE.ply\n"
        "                  --pose Y1.ply --mask M1 [--pose Y2.ply --mask M2 ...] [options]",
        description, o, NULL, outputs,
        "  pandas mix --model hand.safetensors --source h01_rest.ply --pose h01_fist.ply \\\n"
        "      --mask thumb.npy --pose h01_point.ply --mask index.npy --out mix/\n"};
    if (!cli_parse(&c, argc, argv, rc)) return 0;
    *rc = 2;
    for (int i = 0; i < a->seq.n; i++) {
        const cli_item *it = &a->seq.v[i];
        if (!strcmp(it->opt, "--pose")) {
            if (a->n == MAX_POSES) return cli_usage_error("mix", "at most %d poses", MAX_POSES), 0;
            a->poses[a->n] = it->val;
            a->masks[a->n++] = NULL;
        } else if (!a->n || a->masks[a->n - 1]) {
            return cli_usage_error("mix", "--mask %s: give it after its --pose", it->val), 0;
        } else {
            a->masks[a->n - 1] = it->val;
        }
    }
    cli_input in[2 * MAX_POSES + 3];
    const int n_in = inputs_of(a, in);
    if ((*rc = cli_out_kind("mix", a->out, 1)) != 0 ||
        (*rc = cli_out_not_input("mix", a->out, in, n_in)) != 0)
        return 0;
    *rc = 0;
    return 1;
}

/* Codes (n x r) and masks (n x nf) of the poses, the union of the masks, the summary entries;
 * returns the number of faces in more than one mask, or -1 on failure. */
static int read_poses(pn_edit_session *S, const mix_args *A, pn_real *codes, double *m,
                      double *uni, cJSON *arr) {
    const int nf = S->X.nf, r = S->e.r;
    for (int j = 0; j < A->n; j++) {
        double *mj = m + (long)j * nf;
        if (pn_edit_session_code(S, A->poses[j], codes + (long)j * r) != PN_OK) return -1;
        if (A->masks[j] && pn_edit_session_mask(S, A->masks[j], A->mo.vertex,
                                                (pn_mask_rule)A->mo.rule, A->mo.soft, mj) != PN_OK)
            return -1;
        if (!A->masks[j])
            for (int t = 0; t < nf; t++) mj[t] = 1;
        pn_mask_union(uni, mj, nf, uni);
        cJSON *o = cJSON_CreateObject();
        cJSON_AddStringToObject(o, "pose", A->poses[j]);
        if (A->masks[j]) {
            cJSON_AddStringToObject(o, "mask", A->masks[j]);
            cJSON_AddNumberToObject(o, "mask_faces", pn_mask_count(mj, nf));
        }
        cJSON_AddItemToArray(arr, o);
    }
    int overlap = 0;
    for (int t = 0; t < nf; t++) {
        double sum = 0;
        for (int j = 0; j < A->n; j++) sum += m[(long)j * nf + t];
        overlap += sum > 1 + 1e-12;
    }
    return overlap;
}

int pn_cmd_mix(int argc, char **argv) {
    mix_args A = {0};
    A.colors = 1;
    A.mode = PN_EDIT_RESIDUAL;
    A.mo = (cli_mask_opts)CLI_MASK_OPTS_DEFAULT;
    int rc;
    int ok = parse_args(&A, argc, argv, &rc);
    cli_list_free(&A.seq);
    if (!ok) return rc;
    const int to_file = cli_is_mesh_name(A.out), n = A.n;
    pn_edit_session S;
    const pn_frame_opts fo = cli_frame_opts(&A.fi);
    if (pn_edit_session_open_in(&S, A.model, A.source, A.cache, &fo) != PN_OK) return cli_fail();
    S.e.frame = (pn_edit_frame)A.frame;
    const int nf = S.X.nf, r = S.e.r;
    rc = 0;
    pn_real *codes = pn_calloc((size_t)n * (size_t)r, sizeof *codes);
    double *m = pn_calloc((size_t)n * (size_t)nf, sizeof *m), *uni = pn_calloc((size_t)nf, 8);
    double *V = pn_malloc_array((size_t)S.X.nv * 3, sizeof *V);
    const pn_real *cp[MAX_POSES];
    const double *mp[MAX_POSES];
    cJSON *root = cJSON_CreateObject();
    if (!codes || !m || !uni || !V || !root) { rc = cli_fail(); goto done; }
    cJSON_AddStringToObject(root, "command", "mix");
    cJSON_AddStringToObject(root, "model", A.model);
    cJSON_AddStringToObject(root, "source", A.source);
    cJSON_AddStringToObject(root, "mode", A.mode == PN_EDIT_PLAIN ? "plain" : "residual");
    cJSON_AddStringToObject(root, "frame", A.frame == PN_EDIT_FRAME_WORLD ? "world" : "parent");
    cJSON_AddNumberToObject(root, "soft_width", A.mo.soft);
    int overlap = read_poses(&S, &A, codes, m, uni, cJSON_AddArrayToObject(root, "poses"));
    if (overlap < 0) { rc = cli_fail(); goto done; }
    for (int j = 0; j < n; j++) {
        cp[j] = codes + (long)j * r;
        mp[j] = A.masks[j] ? m + (long)j * nf : NULL;
    }
    cJSON_AddNumberToObject(root, "overlapping_faces", overlap);
    if (overlap) fprintf(stderr, "pandas mix: note: %d faces are in more than one mask (their "
                         "codes add up)\n", overlap);
    if (!to_file && pn_mkdir_p(A.out) != PN_OK) { rc = cli_fail(); goto done; }
    cli_input in[2 * MAX_POSES + 3];
    if (!to_file && (rc = cli_out_replace_run("mix", A.out, in, inputs_of(&A, in), A.quiet)) != 0)
        goto done;
    char path[4096];
    if (to_file) snprintf(path, sizeof path, "%s", A.out);
    else snprintf(path, sizeof path, "%s/mix.ply", A.out);
    if (pn_edit_mix(&S.e, n, cp, mp, (pn_edit_mode)A.mode, V) != PN_OK ||
        pn_edit_session_write(&S, V, A.colors ? uni : NULL, path) != PN_OK) {
        rc = cli_fail();
        goto done;
    }
    cJSON_AddStringToObject(root, "file", path);
    cJSON_AddNumberToObject(root, "decode_ms", 1e3 * S.e.t_decode);
    if (!A.quiet) printf("%s\n", path);
    if (A.render) {
        const double *Vs[1] = {V};
        const char *caps[1] = {"mix"};
        if ((rc = cli_render_results(A.render, &S.X, Vs, 1, caps, uni)) != 0) goto done;
        cJSON_AddStringToObject(root, "render", A.render);
        if (!A.quiet) printf("figure: %s\n", A.render);
    }
    if (!to_file) {
        snprintf(path, sizeof path, "%s/summary.json", A.out);
        rc = cli_write_json(path, root, A.quiet);
    }
done:
    cJSON_Delete(root);
    pn_free(codes); pn_free(m); pn_free(uni); pn_free(V);
    pn_edit_session_free(&S);
    return rc;
}
