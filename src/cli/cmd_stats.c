/* src/cli/cmd_stats.c — `pandas stats`: mean pose, partial mean and principal modes of the codes
 * of a collection of poses of one identity (edit/edit.h, pn_edit_stats_*), decoded on the source.
 */
#include "cli/cli.h"
#include "core/fileio.h"
#include "edit/session.h"

#include <cjson/cJSON.h>
#include <stdlib.h>
#include <string.h>

static const char help[] =
    "usage: pandas stats --model M.safetensors --source X.ply --out DIR POSE.ply... [options]\n"
    "\n"
    "Statistics of the poses' codes z^j = Enc_D(Y^j) - Enc_D(X): the mean z-bar and the PCA of\n"
    "the centred codes (LAPACK SVD; sigma_k = s_k / sqrt(N - 1); each mode's sign makes its\n"
    "largest entry positive).  Writes DIR/mean.ply = Decode(f, m z-bar) and, for each of the first\n"
    "--modes K modes, DIR/mode_K_SS.ply = Decode(f, m (z-bar + c sigma_k u_k)) for --samples S\n"
    "values of c evenly spaced in [-C, C] (--sigmas C), m = the mask (or 1), plus\n"
    "DIR/summary.json (sigmas, explained variance, files with their c).\n"
    "\n"
    "Options:\n"
    "  --model FILE, --source FILE, --out DIR   as for `pandas interp`\n"
    "  --modes K           modes to sample (default 3; at most N - 1)\n"
    "  --sigmas C          range of c in standard deviations (default 2)\n"
    "  --samples S         samples per mode (default 5, odd includes c = 0)\n"
    "  --mask FILE         restrict the mean and the modes to a face mask (partial statistics);\n"
    "                      --vertex-mask, --rule, --soft W as for `pandas partial`\n"
    "  --plain | --residual decoding mode (default residual)\n"
    "  --cache DIR         operator cache (\"\" = none)\n"
    "  --render FILE       also draw the mean and the samples of mode 1, the mask in colour in one strip (PNG),\n"
    "                      or an animation when FILE ends in .gif\n"
    "\n"
    "Example: pandas stats --model hand.safetensors --source templates/h01_rest.ply \\\n"
    "         --out stats/ poses/h01_*.ply\n";

int pn_cmd_stats(int argc, char **argv) {
    const char *cmd = argv[0], *v, *model = NULL, *source = NULL, *out = NULL, *cache = NULL;
    const char *mask_path = NULL, *render = NULL;
    const char **poses = pn_calloc((size_t)argc + 1, sizeof *poses);
    int n = 0, vertex = 0, bad = 0;
    long modes = 3, samples = 5;
    double sig = 2, soft = 0;
    pn_mask_rule rule = PN_MASK_MAJORITY;
    pn_edit_mode mode = PN_EDIT_RESIDUAL;
    if (!poses) return cli_fail();
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (cli_mask_opt(argc, argv, &i, &rule, &vertex, &soft, &bad)) {
            if (bad) goto usage;
            continue;
        }
        if (cli_is_help(a)) { fputs(help, stdout); pn_free(poses); return 0; }
#define STR(o, var) if (cli_opt(argc, argv, &i, o, &v, &bad)) { if (bad) goto usage; var = v; continue; }
        STR("--model", model) STR("--source", source) STR("--out", out) STR("--cache", cache)
        STR("--render", render)
        STR("--mask", mask_path)
#undef STR
        if (cli_opt(argc, argv, &i, "--modes", &v, &bad)) {
            if (bad || !cli_parse_int(cmd, "--modes", v, 0, 1000, &modes)) goto usage;
            continue;
        }
        if (cli_opt(argc, argv, &i, "--samples", &v, &bad)) {
            if (bad || !cli_parse_int(cmd, "--samples", v, 1, 1000, &samples)) goto usage;
            continue;
        }
        if (cli_opt(argc, argv, &i, "--sigmas", &v, &bad)) {
            if (bad || !cli_parse_double(cmd, "--sigmas", v, 0, 100, &sig)) goto usage;
            continue;
        }
        if (!strcmp(a, "--plain")) { mode = PN_EDIT_PLAIN; continue; }
        if (!strcmp(a, "--residual")) { mode = PN_EDIT_RESIDUAL; continue; }
        if (a[0] == '-' && a[1]) { cli_usage_error(cmd, "unknown option '%s'", a); goto usage; }
        poses[n++] = a;
    }
    if (!model || !source || !out || n == 0) {
        cli_usage_error(cmd, "--model, --source, --out and at least one pose are required");
        goto usage;
    }
    pn_edit_session S;
    if (pn_edit_session_open(&S, model, source, cache) != PN_OK) { pn_free(poses); return cli_fail(); }
    const int nf = S.X.nf, r = S.e.r;
    int rc = 0;
    pn_edit_stats st = {0};
    pn_real *codes = pn_calloc((size_t)n * (size_t)r, sizeof *codes), *z = pn_calloc((size_t)r, sizeof *z);
    double *m = mask_path ? pn_malloc_array((size_t)nf, sizeof *m) : NULL;
    double *V = pn_malloc_array((size_t)S.X.nv * 3, sizeof *V);
    double *saved = render ? pn_malloc_array((size_t)S.X.nv * 3 * 64, sizeof *saved) : NULL;
    double saved_c[64];
    int nsaved = 0;
    cJSON *root = cJSON_CreateObject(), *files;
    if (!codes || !z || !V || (mask_path && !m) || !root || (render && !saved)) {
        rc = cli_fail();
        goto done;
    }
    if (mask_path && pn_edit_session_mask(&S, mask_path, vertex, rule, soft, m) != PN_OK) {
        rc = cli_fail();
        goto done;
    }
    for (int j = 0; j < n; j++)
        if (pn_edit_session_code(&S, poses[j], codes + (long)j * r) != PN_OK) { rc = cli_fail(); goto done; }
    if (pn_edit_stats_compute(&st, codes, n, r) != PN_OK) { rc = cli_fail(); goto done; }
    if (modes > st.k) modes = st.k;
    if (pn_mkdir_p(out) != PN_OK) { rc = cli_fail(); goto done; }
    cJSON_AddStringToObject(root, "command", "stats");
    cJSON_AddStringToObject(root, "model", model);
    cJSON_AddStringToObject(root, "source", source);
    cJSON_AddNumberToObject(root, "poses", n);
    cJSON_AddStringToObject(root, "mode", mode == PN_EDIT_PLAIN ? "plain" : "residual");
    if (mask_path) cJSON_AddStringToObject(root, "mask", mask_path);
    cJSON *sg = cJSON_AddArrayToObject(root, "sigma"), *ev = cJSON_AddArrayToObject(root, "explained");
    for (int k = 0; k < st.k; k++) {
        cJSON_AddItemToArray(sg, cJSON_CreateNumber(st.sigma[k]));
        cJSON_AddItemToArray(ev, cJSON_CreateNumber(st.total_var > 0 ? st.sigma[k] * st.sigma[k] / st.total_var : 0));
    }
    files = cJSON_AddArrayToObject(root, "files");
    printf("%d poses, %d modes; sigma:", n, st.k);
    for (int k = 0; k < st.k && k < 8; k++) printf(" %.4g", st.sigma[k]);
    printf("%s\n", st.k > 8 ? " ..." : "");
    for (int k = -1; k < modes; k++) {
        for (long s = 0; s < (k < 0 ? 1 : samples); s++) {
            double c = k < 0 || samples == 1 ? 0 : -sig + 2 * sig * (double)s / (double)(samples - 1);
            char path[4096];
            if (k < 0) snprintf(path, sizeof path, "%s/mean.ply", out);
            else snprintf(path, sizeof path, "%s/mode_%d_%02ld.ply", out, k + 1, s);
            pn_edit_stats_sample(&st, k, c, z);
            if (pn_edit_partial(&S.e, NULL, z, 1.0, m, mode, V) != PN_OK ||
                pn_edit_session_write(&S, V, m, path) != PN_OK) { rc = cli_fail(); goto done; }
            if (render && k < 1 && nsaved < 64) {   /* keep the mean and mode 1 for --render */
                memcpy(saved + 3L * S.X.nv * nsaved, V, sizeof(double) * 3 * (size_t)S.X.nv);
                saved_c[nsaved++] = c;
            }
            cJSON *f = cJSON_CreateObject();
            cJSON_AddStringToObject(f, "file", path);
            cJSON_AddNumberToObject(f, "mode", k + 1);
            cJSON_AddNumberToObject(f, "c", c);
            cJSON_AddItemToArray(files, f);
            printf("%s\n", path);
        }
    }
    if (render) {   /* the mean and every sample of the first mode */
        const char *caps[64];
        char cap[64][32];
        int nr = 0;
        for (int q = 0; q < nsaved && nr < 64; q++, nr++) {
            snprintf(cap[nr], sizeof cap[nr], q == 0 ? "mean" : "mode 1, c %.2g", saved_c[q]);
            caps[nr] = cap[nr];
        }
        const double *Vs[64];
        for (int q = 0; q < nr; q++) Vs[q] = saved + 3L * S.X.nv * q;
        if ((rc = cli_render_results(render, &S.X, Vs, nr, caps, m)) != 0) goto done;
        cJSON_AddStringToObject(root, "render", render);
        printf("figure: %s\n", render);
    }
    {
        char path[4096];
        snprintf(path, sizeof path, "%s/summary.json", out);
        rc = cli_write_json(path, root, 0);
    }
done:
    cJSON_Delete(root);
    pn_edit_stats_free(&st);
    pn_free(codes); pn_free(z); pn_free(m); pn_free(V); pn_free(saved);
    pn_edit_session_free(&S);
    pn_free(poses);
    return rc;
usage:
    pn_free(poses);
    return 2;
}
