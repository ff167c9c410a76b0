/* src/cli/cmd_stats.c — `pandas stats`: mean pose, partial mean and principal modes of the codes
 * of a collection of poses of one identity (edit/edit.h, pn_edit_stats_*), decoded on the source.
 */
#include "cli/cli.h"
#include "core/fileio.h"
#include "edit/session.h"

#include <cjson/cJSON.h>
#include <stdlib.h>
#include <string.h>

typedef struct stats_args {
    const char *model, *source, *out, *cache, *mask, *render;
    int modes, samples, mode, quiet, frame;
    double sigmas;
    cli_mask_opts mo;
    cli_frame_in fi;
    cli_list poses;
} stats_args;

static const char description[] =
    "Statistics of the poses' codes z^j = Enc_D(Y^j) - Enc_D(X): the mean z-bar and the PCA of\n"
    "the centred codes (LAPACK SVD; sigma_k = s_k / sqrt(N - 1); each mode's sign makes its\n"
    "largest entry positive).  Mode K is sampled at --samples S values of c evenly spaced in\n"
    "[-C, C] (--sigmas C): Decode(f, m (z-bar + c sigma_k u_k)), m = the mask (or 1).\n";

static const char outputs[] =
    "  DIR/mean.ply        Decode(f, m z-bar)\n"
    "  DIR/mode_K_SS.ply   sample SS of mode K (K = 1 .. --modes, SS = 00 .. S-1)\n"
    "  DIR/summary.json    sigmas, explained variance, the files with their c\n"
    "  --render FILE       the mean and the samples of mode 1 (PNG strip or GIF)\n";

static int parse_args(stats_args *a, int argc, char **argv, int *rc) {
    const cli_option o[] = {
        {"--model", CLI_STR, &a->model, "FILE|NAME", "trained model (.safetensors), or a shipped model's name:\n"
         "hand, body (models/README.md; $PANDAS_MODELS first)", .flags = CLI_REQ},
        {"--source", CLI_STR, &a->source, "FILE", "source / neutral mesh X", .flags = CLI_REQ},
        {"POSE.ply...", CLI_LIST, &a->poses, NULL, "the poses (meshes the model can encode)",
         .flags = CLI_REQ},
        {"--out", CLI_STR, &a->out, "DIR", "output folder (created)", .flags = CLI_REQ},
        {"--modes", CLI_INT, &a->modes, "K", "modes to sample (at most N - 1)", .lo = 0, .hi = 1000},
        {"--sigmas", CLI_DBL, &a->sigmas, "C", "range of c in standard deviations", .lo = 0, .hi = 100},
        {"--samples", CLI_INT, &a->samples, "S", "samples per mode (odd includes c = 0)", .lo = 1, .hi = 1000},
        {"--mask", CLI_STR, &a->mask, "FILE", "restrict the mean and the modes to a face mask (partial\n"
         "statistics)", .flags = 0},
        CLI_MASK_OPTIONS(&a->mo),
        CLI_FRAME_OPTION(&a->frame),
        {"--plain", CLI_FLAG, &a->mode, NULL, "decode the field directly", .set = PN_EDIT_PLAIN},
        {"--residual", CLI_FLAG, &a->mode, NULL, "X + D(f, Z) - D(f, 0) (default)", .set = PN_EDIT_RESIDUAL},
        {"--cache", CLI_STR, &a->cache, "DIR", "operator cache (\"\" = none)",
         .def = "$PANDAS_CACHE or ~/.cache/pandas/ops"},
        {"--render", CLI_STR, &a->render, "FILE", "also draw the mean and the samples of mode 1, the\n"
         "mask in colour, in one strip (PNG), or an animation (.gif)", .flags = 0},
        CLI_FRAME_IN_OPTIONS(&a->fi),
        {"--quiet", CLI_FLAG, &a->quiet, NULL, "print only errors", .set = 1},
        {0}};
    const cli_command c = {"stats",
        "stats --model M.safetensors --source X.ply --out DIR POSE.ply... [options]",
        description, o, NULL, outputs,
        "  pandas stats --model hand.safetensors --source templates/h01_rest.ply \\\n"
        "      --out stats/ poses/h01_*.ply\n"};
    if (!cli_parse(&c, argc, argv, rc)) return 0;
    if ((*rc = cli_out_folder("stats", a->out, "stats")) != 0) return 0;
    if ((*rc = cli_out_kind("stats", a->out, 0)) != 0) return 0;
    if (a->mo.soft > 0 && !a->mask) return (*rc = cli_usage_error("stats", "--soft needs --mask")), 0;
    return 1;
}

/* The state of one run. */
typedef struct stats_run {
    pn_edit_session S;
    pn_edit_stats st;
    pn_real *codes, *z;
    double *m, *V, *saved, saved_c[64];
    int nsaved;
    cJSON *root;
} stats_run;

static void summary_header(stats_run *R, const stats_args *a) {
    cJSON *root = R->root;
    const pn_edit_stats *st = &R->st;
    cJSON_AddStringToObject(root, "command", "stats");
    cJSON_AddStringToObject(root, "model", a->model);
    cJSON_AddStringToObject(root, "source", a->source);
    cJSON_AddNumberToObject(root, "poses", a->poses.n);
    cJSON_AddStringToObject(root, "mode", a->mode == PN_EDIT_PLAIN ? "plain" : "residual");
    if (a->mask) cJSON_AddStringToObject(root, "mask", a->mask);
    cJSON *sg = cJSON_AddArrayToObject(root, "sigma"), *ev = cJSON_AddArrayToObject(root, "explained");
    for (int k = 0; k < st->k; k++) {
        cJSON_AddItemToArray(sg, cJSON_CreateNumber(st->sigma[k]));
        cJSON_AddItemToArray(ev, cJSON_CreateNumber(st->total_var > 0 ? st->sigma[k] * st->sigma[k] /
                                                    st->total_var : 0));
    }
    if (a->quiet) return;
    printf("%d poses, %d modes; sigma:", a->poses.n, st->k);
    for (int k = 0; k < st->k && k < 8; k++) printf(" %.4g", st->sigma[k]);
    printf("%s\n", st->k > 8 ? " ..." : "");
}

/* Decodes and writes the mean and the samples of the first `modes` modes. */
static pn_status write_samples(stats_run *R, const stats_args *a, int modes) {
    cJSON *files = cJSON_AddArrayToObject(R->root, "files");
    const long n3 = 3L * R->S.X.nv;
    const double sig = a->sigmas;
    for (int k = -1; k < modes; k++) {
        for (int s = 0; s < (k < 0 ? 1 : a->samples); s++) {
            double c = k < 0 || a->samples == 1 ? 0 : -sig + 2 * sig * s / (double)(a->samples - 1);
            char path[4096];
            if (k < 0) snprintf(path, sizeof path, "%s/mean.ply", a->out);
            else snprintf(path, sizeof path, "%s/mode_%d_%02d.ply", a->out, k + 1, s);
            pn_edit_stats_sample(&R->st, k, c, R->z);
            pn_status st = pn_edit_partial(&R->S.e, NULL, R->z, 1.0, R->m, (pn_edit_mode)a->mode, R->V);
            if (st == PN_OK) st = pn_edit_session_write(&R->S, R->V, R->m, path);
            if (st != PN_OK) return st;
            if (R->saved && k < 1 && R->nsaved < 64) {   /* the mean and mode 1, for --render */
                memcpy(R->saved + n3 * R->nsaved, R->V, sizeof(double) * (size_t)n3);
                R->saved_c[R->nsaved++] = c;
            }
            cJSON *f = cJSON_CreateObject();
            cJSON_AddStringToObject(f, "file", path);
            cJSON_AddNumberToObject(f, "mode", k + 1);
            cJSON_AddNumberToObject(f, "c", c);
            cJSON_AddItemToArray(files, f);
            if (!a->quiet) printf("%s\n", path);
        }
    }
    return PN_OK;
}

/* --render: the mean and every sample of the first mode; 0 or 1 (printed). */
static int render_samples(stats_run *R, const stats_args *a) {
    const char *caps[64];
    char cap[64][32];
    const double *Vs[64];
    for (int q = 0; q < R->nsaved; q++) {
        snprintf(cap[q], sizeof cap[q], q == 0 ? "mean" : "mode 1, c %.2g", R->saved_c[q]);
        caps[q] = cap[q];
        Vs[q] = R->saved + 3L * R->S.X.nv * q;
    }
    int rc = cli_render_results(a->render, &R->S.X, Vs, R->nsaved, caps, R->m);
    if (rc) return rc;
    cJSON_AddStringToObject(R->root, "render", a->render);
    if (!a->quiet) printf("figure: %s\n", a->render);
    return 0;
}

int pn_cmd_stats(int argc, char **argv) {
    stats_args A = {0};
    A.modes = 3;
    A.samples = 5;
    A.sigmas = 2;
    A.mode = PN_EDIT_RESIDUAL;
    A.mo = (cli_mask_opts)CLI_MASK_OPTS_DEFAULT;
    int rc;
    if (!parse_args(&A, argc, argv, &rc)) { cli_list_free(&A.poses); return rc; }
    stats_run R;
    memset(&R, 0, sizeof R);
    rc = 0;
    const int n = A.poses.n;
    const pn_frame_opts fo = cli_frame_opts(&A.fi);
    if (pn_edit_session_open_in(&R.S, A.model, A.source, A.cache, &fo) != PN_OK) { rc = cli_fail(); goto done; }
    R.S.e.frame = (pn_edit_frame)A.frame;
    const int nf = R.S.X.nf, r = R.S.e.r;
    R.codes = pn_calloc((size_t)n * (size_t)r, sizeof *R.codes);
    R.z = pn_calloc((size_t)r, sizeof *R.z);
    R.m = A.mask ? pn_malloc_array((size_t)nf, sizeof *R.m) : NULL;
    R.V = pn_malloc_array((size_t)R.S.X.nv * 3, sizeof *R.V);
    R.saved = A.render ? pn_malloc_array((size_t)R.S.X.nv * 3 * 64, sizeof *R.saved) : NULL;
    R.root = cJSON_CreateObject();
    if (!R.codes || !R.z || !R.V || (A.mask && !R.m) || !R.root || (A.render && !R.saved)) {
        rc = cli_fail();
        goto done;
    }
    if (A.mask && pn_edit_session_mask(&R.S, A.mask, A.mo.vertex, (pn_mask_rule)A.mo.rule,
                                       A.mo.soft, R.m) != PN_OK) {
        rc = cli_fail();
        goto done;
    }
    for (int j = 0; j < n; j++)
        if (pn_edit_session_code(&R.S, A.poses.v[j].val, R.codes + (long)j * r) != PN_OK) {
            rc = cli_fail();
            goto done;
        }
    if (pn_edit_stats_compute(&R.st, R.codes, n, r) != PN_OK || pn_mkdir_p(A.out) != PN_OK) {
        rc = cli_fail();
        goto done;
    }
    cli_input *in = pn_malloc_array((size_t)n + 4, sizeof *in);
    if (!in) { rc = cli_fail(); goto done; }
    in[0] = (cli_input){"--model", A.model};
    in[1] = (cli_input){"--source", A.source};
    in[2] = (cli_input){"--mask", A.mask};
    in[3] = (cli_input){"--render", A.render};
    for (int j = 0; j < n; j++) in[4 + j] = (cli_input){"POSE", A.poses.v[j].val};
    rc = cli_out_replace_run("stats", A.out, in, n + 4, A.quiet);
    pn_free(in);
    if (rc) goto done;
    summary_header(&R, &A);
    if (write_samples(&R, &A, A.modes < R.st.k ? A.modes : R.st.k) != PN_OK) { rc = cli_fail(); goto done; }
    if (A.render && (rc = render_samples(&R, &A)) != 0) goto done;
    char path[4096];
    snprintf(path, sizeof path, "%s/summary.json", A.out);
    rc = cli_write_json(path, R.root, A.quiet);
done:
    cJSON_Delete(R.root);
    pn_edit_stats_free(&R.st);
    pn_free(R.codes); pn_free(R.z); pn_free(R.m); pn_free(R.V); pn_free(R.saved);
    pn_edit_session_free(&R.S);
    cli_list_free(&A.poses);
    return rc;
}
