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

static const char help[] =
    "usage: pandas mix --model M.safetensors --source X.ply --out DIR\n"
    "                  --pose Y1.ply --mask M1 [--pose Y2.ply --mask M2 ...] [options]\n"
    "\n"
    "Mixes poses of the source's identity (or any mesh the model can encode), each restricted to\n"
    "its mask: Z_t = sum_j m^j_t z^j with z^j = Enc_D(Y^j) - Enc_D(X).  Masks are normally\n"
    "disjoint; where they overlap the codes add up.  A pose given without a mask applies\n"
    "everywhere.  The region no mask covers stays in place (translation anchor).  Writes\n"
    "DIR/mix.ply (coloured by the union of the masks) and DIR/summary.json.\n"
    "\n"
    "Options:\n"
    "  --model FILE|NAME   trained model (.safetensors), or a shipped model's name: hand, body\n"
    "  --source FILE       source / neutral mesh X\n"
    "  --pose FILE         a pose (repeatable, up to 64); the next --mask belongs to it\n"
    "  --mask FILE         face mask of the last --pose (.npy / .txt / painted .ply)\n"
    "  --vertex-mask       mask files list vertices; --rule any|all|majority (default majority)\n"
    "  --soft W            soften every mask over width W (mesh units, heat diffusion)\n"
    "  --plain | --residual decoding mode (default residual: X + D(f,Z) - D(f,0))\n"
    "  --no-colors         plain grey output\n"
    "  --cache DIR         operator cache (\"\" = none)\n"
    "  --render FILE       also draw the source and the mix, the union of the masks in colour in one strip (PNG),\n"
    "                      or an animation when FILE ends in .gif\n"
    "  --out DIR           output folder (created)\n"
    "\n"
    "Example (thumb of one pose, index finger of another):\n"
    "  pandas mix --model hand.safetensors --source h01_rest.ply --pose h01_fist.ply \\\n"
    "             --mask thumb.npy --pose h01_point.ply --mask index.npy --out mix/\n";

int pn_cmd_mix(int argc, char **argv) {
    const char *cmd = argv[0], *v, *model = NULL, *source = NULL, *out = NULL, *cache = NULL;
    const char *render = NULL;
    const char *poses[MAX_POSES], *masks[MAX_POSES];
    int n = 0, vertex = 0, colors = 1, bad = 0;
    pn_mask_rule rule = PN_MASK_MAJORITY;
    pn_edit_mode mode = PN_EDIT_RESIDUAL;
    double soft = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (cli_mask_opt(argc, argv, &i, &rule, &vertex, &soft, &bad)) {
            if (bad) return 2;
            continue;
        }
        if (cli_is_help(a)) { fputs(help, stdout); return 0; }
        if (cli_opt(argc, argv, &i, "--model", &v, &bad)) { if (bad) return 2; model = v; continue; }
        if (cli_opt(argc, argv, &i, "--source", &v, &bad)) { if (bad) return 2; source = v; continue; }
        if (cli_opt(argc, argv, &i, "--out", &v, &bad)) { if (bad) return 2; out = v; continue; }
        if (cli_opt(argc, argv, &i, "--cache", &v, &bad)) { if (bad) return 2; cache = v; continue; }
        if (cli_opt(argc, argv, &i, "--render", &v, &bad)) { if (bad) return 2; render = v; continue; }
        if (cli_opt(argc, argv, &i, "--pose", &v, &bad)) {
            if (bad) return 2;
            if (n == MAX_POSES) return cli_usage_error(cmd, "at most %d poses", MAX_POSES);
            poses[n] = v;
            masks[n++] = NULL;
            continue;
        }
        if (cli_opt(argc, argv, &i, "--mask", &v, &bad)) {
            if (bad) return 2;
            if (!n || masks[n - 1])
                return cli_usage_error(cmd, "--mask %s: give it after its --pose", v);
            masks[n - 1] = v;
            continue;
        }
        if (!strcmp(a, "--plain")) { mode = PN_EDIT_PLAIN; continue; }
        if (!strcmp(a, "--residual")) { mode = PN_EDIT_RESIDUAL; continue; }
        if (!strcmp(a, "--no-colors")) { colors = 0; continue; }
        return cli_usage_error(cmd, "unknown option '%s'", a);
    }
    if (!model || !source || !out || n == 0)
        return cli_usage_error(cmd, "--model, --source, --out and at least one --pose are required");
    pn_edit_session S;
    if (pn_edit_session_open(&S, model, source, cache) != PN_OK) return cli_fail();
    const int nf = S.X.nf, r = S.e.r;
    int rc = 0;
    pn_real *codes = pn_calloc((size_t)n * (size_t)r, sizeof *codes);
    double *m = pn_calloc((size_t)n * (size_t)nf, sizeof *m), *uni = pn_calloc((size_t)nf, 8);
    double *V = pn_malloc_array((size_t)S.X.nv * 3, sizeof *V);
    const pn_real *cp[MAX_POSES];
    const double *mp[MAX_POSES];
    cJSON *root = cJSON_CreateObject(), *arr = NULL;
    if (!codes || !m || !uni || !V || !root) { rc = cli_fail(); goto done; }
    cJSON_AddStringToObject(root, "command", "mix");
    cJSON_AddStringToObject(root, "model", model);
    cJSON_AddStringToObject(root, "source", source);
    cJSON_AddStringToObject(root, "mode", mode == PN_EDIT_PLAIN ? "plain" : "residual");
    cJSON_AddNumberToObject(root, "soft_width", soft);
    arr = cJSON_AddArrayToObject(root, "poses");
    for (int j = 0; j < n; j++) {
        double *mj = m + (long)j * nf;
        cp[j] = codes + (long)j * r;
        mp[j] = masks[j] ? mj : NULL;
        if (pn_edit_session_code(&S, poses[j], codes + (long)j * r) != PN_OK) { rc = cli_fail(); goto done; }
        if (masks[j] && pn_edit_session_mask(&S, masks[j], vertex, rule, soft, mj) != PN_OK) {
            rc = cli_fail();
            goto done;
        }
        if (!masks[j])
            for (int t = 0; t < nf; t++) mj[t] = 1;
        pn_mask_union(uni, mj, nf, uni);
        cJSON *o = cJSON_CreateObject();
        cJSON_AddStringToObject(o, "pose", poses[j]);
        if (masks[j]) {
            cJSON_AddStringToObject(o, "mask", masks[j]);
            cJSON_AddNumberToObject(o, "mask_faces", pn_mask_count(mj, nf));
        }
        cJSON_AddItemToArray(arr, o);
    }
    int overlap = 0;
    for (int t = 0; t < nf; t++) {
        double s = 0;
        for (int j = 0; j < n; j++) s += m[(long)j * nf + t];
        overlap += s > 1 + 1e-12;
    }
    cJSON_AddNumberToObject(root, "overlapping_faces", overlap);
    if (overlap) fprintf(stderr, "pandas mix: note: %d faces are in more than one mask (their "
                         "codes add up)\n", overlap);
    if (pn_mkdir_p(out) != PN_OK) { rc = cli_fail(); goto done; }
    char path[4096];
    snprintf(path, sizeof path, "%s/mix.ply", out);
    if (pn_edit_mix(&S.e, n, cp, mp, mode, V) != PN_OK ||
        pn_edit_session_write(&S, V, colors ? uni : NULL, path) != PN_OK) {
        rc = cli_fail();
        goto done;
    }
    cJSON_AddStringToObject(root, "file", path);
    cJSON_AddNumberToObject(root, "decode_ms", 1e3 * S.e.t_decode);
    printf("%s\n", path);
    if (render) {
        const double *Vs[1] = {V};
        const char *caps[1] = {"mix"};
        if ((rc = cli_render_results(render, &S.X, Vs, 1, caps, uni)) != 0) goto done;
        cJSON_AddStringToObject(root, "render", render);
        printf("figure: %s\n", render);
    }
    snprintf(path, sizeof path, "%s/summary.json", out);
    rc = cli_write_json(path, root, 0);
done:
    cJSON_Delete(root);
    pn_free(codes); pn_free(m); pn_free(uni); pn_free(V);
    pn_edit_session_free(&S);
    return rc;
}
