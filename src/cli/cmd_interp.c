/* src/cli/cmd_interp.c — `pandas interp`, and through it `deform`, `partial` and `transfer`:
 * a path in the feature field Z_t = zA + alpha m_t (zB - zA), decoded on the source, written as one
 * binary PLY per step plus summary.json (edit/edit.h; reference-spec §7).
 */
#include "cli/cli.h"
#include "core/fileio.h"
#include "edit/locality.h"
#include "edit/session.h"

#include <cjson/cJSON.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

static const char help_interp[] =
    "usage: pandas interp --model M.safetensors --source X.ply --target Y.ply --out DIR\n"
    "                     [--from Y1.ply] [--steps N] [--mask FILE [--soft W]] [options]\n"
    "\n"
    "Interpolates linearly in the feature field from the source X (or from the pose --from Y1 of\n"
    "the same identity) to the pose Y: Z_t = zA + alpha (zB - zA), alpha = 0, 1/(N-1), ..., 1, and\n"
    "decodes each step on X's connectivity.  Y may have any connectivity.  Residual decoding\n"
    "(default) returns X exactly at alpha = 0 from X; --plain decodes the field directly.\n";
static const char help_partial[] =
    "usage: pandas partial --model M.safetensors --source X.ply --target Y.ply --mask FILE\n"
    "                      --out DIR [--from Y1.ply] [--steps N] [--soft W] [--report] [options]\n"
    "\n"
    "Partial deformation / interpolation: the interpolation of `pandas interp` restricted to the\n"
    "faces of a mask, Z_t = zA + alpha m_t (zB - zA), anchored so that the unmasked region stays in\n"
    "place.  --steps 1 (default) writes the full partial deformation (alpha = 1).  --report adds the\n"
    "locality of the last step: mean displacement inside / outside the mask and by edge distance\n"
    "from its border, and the change of the normal angle across the border (printed and in\n"
    "summary.json).\n";
static const char help_deform[] =
    "usage: pandas deform --model M.safetensors --source X.ply --target Y.ply --out DIR [options]\n"
    "\n"
    "Reconstructs the pose Y (any connectivity) on the source X: Z_t = z = Enc_D(Y) - Enc_D(X)\n"
    "everywhere, decoded plainly (D(f, z), the paper's reconstruction; --residual for\n"
    "X + D(f, z) - D(f, 0)).  Writes DIR/deform_000.ply and DIR/summary.json.\n";
static const char help_transfer[] =
    "usage: pandas transfer --model M.safetensors --source XA.ply --pose-source XB.ply\n"
    "                       --target YB.ply --out DIR [--mask FILE] [--steps N] [options]\n"
    "\n"
    "Motion transfer: the code of pose YB of identity B, z = Enc_D(YB) - Enc_D(XB), applied to\n"
    "identity A: Decode(f(XA), alpha m z) on XA (m = 1 without --mask; the mask is on XA).  XA and\n"
    "XB may differ in connectivity.  --steps N interpolates alpha from 0 to 1 (default 1: alpha=1).\n";
static const char help_common[] =
    "\n"
    "Options:\n"
    "  --model FILE|NAME   trained model (.safetensors, `pandas train`), or a shipped model's\n"
    "                      name: hand, body (models/README.md; searched in $PANDAS_MODELS first)\n"
    "  --source FILE       source / neutral mesh X (PLY or OBJ) the model decodes on\n"
    "  --target FILE       the pose to reach (any connectivity)\n"
    "  --out DIR           output folder (created): <command>_NNN.ply per step + summary.json\n"
    "  --steps N           number of steps, alpha = k/(N-1) (default 10 for interp, 1 otherwise)\n"
    "  --mask FILE         face mask: .npy (face indices, or 0/1 / weights per face), .txt indices,\n"
    "                      or a painted .ply (vertex colours); see `pandas mask --help`\n"
    "  --vertex-mask       the mask file lists vertices (indices or one value per vertex)\n"
    "  --rule any|all|majority  vertex -> face rule for vertex masks (default majority)\n"
    "  --soft W            soften the mask across its border over width W (mesh units, heat\n"
    "                      diffusion); the locality report still uses the binary border\n"
    "  --plain | --residual decoding mode (default residual; deform: plain)\n"
    "  --no-colors         do not colour the output vertices by the mask\n"
    "  --report            locality report of the last step (needs --mask); errors against\n"
    "                      --reference FILE (default: the target when it is registered to X)\n"
    "  --cache DIR         operator cache (default $PANDAS_CACHE or ~/.cache/pandas/ops; \"\" none)\n"
    "  --render FILE       also draw the source and every step in one strip (PNG), or an\n"
    "                      animation when FILE ends in .gif, the mask in colour\n"
    "  --quiet             print only errors\n"
    "\n"
    "Errors: a mask of the wrong size, an empty mask or weights outside [0, 1], a model trained\n"
    "with more eigenpairs than the operators, meshes the model cannot read are reported with the\n"
    "file name.  Example:\n"
    "  pandas partial --model hand.safetensors --source templates/h01_rest.ply \\\n"
    "         --target poses/h01_fist.ply --mask index.npy --steps 5 --soft 0.01 --out out/\n";

typedef enum { K_INTERP, K_PARTIAL, K_DEFORM, K_TRANSFER } kind;

static void print_help(kind k) {
    const char *h = k == K_INTERP ? help_interp : k == K_PARTIAL ? help_partial
                  : k == K_DEFORM ? help_deform : help_transfer;
    fputs(h, stdout);
    fputs(help_common, stdout);
    if (k == K_TRANSFER)
        fputs("  --pose-source FILE  the neutral mesh XB of the identity the pose comes from\n",
              stdout);
    if (k != K_DEFORM && k != K_TRANSFER)
        fputs("  --from FILE         start pose Y1 instead of X (same identity)\n", stdout);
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

int pn_cmd_interp(int argc, char **argv) {
    const char *cmd = argv[0], *v;
    kind k = !strcmp(cmd, "partial") ? K_PARTIAL : !strcmp(cmd, "deform") ? K_DEFORM
           : !strcmp(cmd, "transfer") ? K_TRANSFER : K_INTERP;
    const char *model = NULL, *source = NULL, *target = NULL, *from = NULL, *out = NULL;
    const char *mask_path = NULL, *cache = NULL, *pose_source = NULL, *reference = NULL;
    const char *render = NULL;
    long steps = k == K_INTERP ? 10 : 1;
    int vertex = 0, colors = 1, report = 0, quiet = 0, bad = 0;
    pn_mask_rule rule = PN_MASK_MAJORITY;
    pn_edit_mode mode = k == K_DEFORM ? PN_EDIT_PLAIN : PN_EDIT_RESIDUAL;
    double soft = 0;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (cli_mask_opt(argc, argv, &i, &rule, &vertex, &soft, &bad)) {
            if (bad) return 2;
            continue;
        }
        if (cli_is_help(a)) { print_help(k); return 0; }
#define STR(o, var) if (cli_opt(argc, argv, &i, o, &v, &bad)) { if (bad) return 2; var = v; continue; }
        STR("--model", model) STR("--source", source) STR("--target", target) STR("--out", out)
        STR("--mask", mask_path) STR("--cache", cache) STR("--reference", reference)
        STR("--render", render)
        if (k != K_DEFORM && k != K_TRANSFER) { STR("--from", from) }
        if (k == K_TRANSFER) { STR("--pose-source", pose_source) }
#undef STR
        if (cli_opt(argc, argv, &i, "--steps", &v, &bad)) {
            if (bad || !cli_parse_int(cmd, "--steps", v, 1, 100000, &steps)) return 2;
            continue;
        }
        if (!strcmp(a, "--plain")) { mode = PN_EDIT_PLAIN; continue; }
        if (!strcmp(a, "--residual")) { mode = PN_EDIT_RESIDUAL; continue; }
        if (!strcmp(a, "--no-colors")) { colors = 0; continue; }
        if (!strcmp(a, "--report")) { report = 1; continue; }
        if (!strcmp(a, "--quiet")) { quiet = 1; continue; }
        return cli_usage_error(cmd, "unknown option '%s'", a);
    }
    if (!model || !source || !target || !out)
        return cli_usage_error(cmd, "--model, --source, --target and --out are required");
    if (k == K_PARTIAL && !mask_path) return cli_usage_error(cmd, "--mask is required");
    if (k == K_TRANSFER && !pose_source) return cli_usage_error(cmd, "--pose-source is required");
    if (report && !mask_path) return cli_usage_error(cmd, "--report needs --mask");
    if (soft > 0 && !mask_path) return cli_usage_error(cmd, "--soft needs --mask");

    pn_edit_session S, B;
    memset(&B, 0, sizeof B);
    if (pn_edit_session_open(&S, model, source, cache) != PN_OK) return cli_fail();
    int rc = 0, r = S.e.r, nf = S.X.nf;
    long n3 = 3L * S.X.nv;
    pn_real *zA = pn_calloc((size_t)r, sizeof *zA), *zB = pn_calloc((size_t)r, sizeof *zB);
    double *m = mask_path ? pn_malloc_array((size_t)nf, sizeof *m) : NULL;
    double *region = mask_path ? pn_malloc_array((size_t)nf, sizeof *region) : NULL;
    double *V = pn_malloc_array((size_t)n3, sizeof *V);
    double *all = render ? pn_malloc_array((size_t)(n3 * steps), sizeof *all) : NULL;   /* --render */
    cJSON *root = cJSON_CreateObject();
    if (!zA || !zB || !V || (mask_path && (!m || !region)) || !root || (render && !all)) {
        rc = cli_fail();
        goto done;
    }
    if (mask_path) {
        if (pn_edit_session_mask(&S, mask_path, vertex, rule, 0, region) != PN_OK) {
            rc = cli_fail();
            goto done;
        }
        memcpy(m, region, (size_t)nf * sizeof *m);
        if (soft > 0 && pn_mask_soften(&S.X, region, soft, m) != PN_OK) { rc = cli_fail(); goto done; }
    }
    if (k == K_TRANSFER) {
        if (pn_edit_session_open(&B, model, pose_source, cache) != PN_OK ||
            pn_edit_session_code(&B, target, zB) != PN_OK) { rc = cli_fail(); goto done; }
    } else if (pn_edit_session_code(&S, target, zB) != PN_OK) {
        rc = cli_fail();
        goto done;
    }
    if (from && pn_edit_session_code(&S, from, zA) != PN_OK) { rc = cli_fail(); goto done; }
    if (pn_mkdir_p(out) != PN_OK) { rc = cli_fail(); goto done; }

    cJSON_AddStringToObject(root, "command", cmd);
    cJSON_AddStringToObject(root, "model", model);
    cJSON_AddStringToObject(root, "source", source);
    cJSON_AddStringToObject(root, "target", target);
    if (from) cJSON_AddStringToObject(root, "from", from);
    if (pose_source) cJSON_AddStringToObject(root, "pose_source", pose_source);
    cJSON_AddStringToObject(root, "mode", mode == PN_EDIT_PLAIN ? "plain" : "residual");
    if (mask_path) {
        cJSON_AddStringToObject(root, "mask", mask_path);
        cJSON_AddNumberToObject(root, "mask_faces", pn_mask_count(region, nf));
        cJSON_AddNumberToObject(root, "soft_width", soft);
    }
    cJSON_AddNumberToObject(root, "faces", nf);
    cJSON_AddNumberToObject(root, "vertices", S.X.nv);
    cJSON_AddNumberToObject(root, "encode_source_ms", 1e3 * S.e.t_encode);
    cJSON *files = cJSON_AddArrayToObject(root, "steps");
    double t_dec = 0;
    for (long s = 0; s < steps; s++) {
        double alpha = steps == 1 ? 1.0 : (double)s / (double)(steps - 1);
        char path[4096];
        snprintf(path, sizeof path, "%s/%s_%03ld.ply", out, cmd, s);
        if (pn_edit_partial(&S.e, from ? zA : NULL, zB, alpha, m, mode, V) != PN_OK ||
            pn_edit_session_write(&S, V, colors ? m : NULL, path) != PN_OK) {
            rc = cli_fail();
            goto done;
        }
        t_dec += S.e.t_decode;
        if (all) memcpy(all + n3 * s, V, (size_t)n3 * sizeof *V);
        cJSON *f = cJSON_CreateObject();
        cJSON_AddStringToObject(f, "file", path);
        cJSON_AddNumberToObject(f, "alpha", alpha);
        cJSON_AddItemToArray(files, f);
        if (!quiet) printf("%s  alpha %.3f\n", path, alpha);
    }
    cJSON_AddNumberToObject(root, "decode_ms_mean", 1e3 * t_dec / (double)steps);
    if (render) {
        const double **Vs = pn_malloc_array((size_t)steps, sizeof *Vs);
        char (*cap)[32] = pn_malloc_array((size_t)steps, sizeof *cap);
        const char **caps = pn_malloc_array((size_t)steps, sizeof *caps);
        if (!Vs || !cap || !caps) rc = cli_fail();
        for (long s = 0; !rc && s < steps; s++) {
            Vs[s] = all + n3 * s;
            snprintf(cap[s], sizeof cap[s], "alpha %.2f", steps == 1 ? 1.0 : (double)s / (double)(steps - 1));
            caps[s] = cap[s];
        }
        if (!rc) rc = cli_render_results(render, &S.X, Vs, (int)steps, caps, region);
        pn_free(Vs); pn_free(cap); pn_free(caps);
        if (rc) goto done;
        cJSON_AddStringToObject(root, "render", render);
        if (!quiet) printf("figure: %s\n", render);
    }
    if (report) {
        pn_edit_locality L;
        pn_mesh R = {0};
        const char *rp = reference ? reference : k != K_TRANSFER ? target : NULL;
        if (rp && pn_mesh_read(&R, rp) != PN_OK) { rc = cli_fail(); goto done; }
        if (rp && R.nv != S.X.nv) {
            if (reference) {
                pn_mesh_free(&R);
                PN_FAIL(PN_ERR_INVALID, "%s: %d vertices, the source has %d (not registered)",
                        rp, R.nv, S.X.nv);
                rc = cli_fail();
                goto done;
            }
            pn_mesh_free(&R);
            rp = NULL;
        }
        pn_status ls = pn_edit_locality_compute(&S.X, V, rp ? R.V : NULL, region, 0, 8, &L);
        if (rp) cJSON_AddStringToObject(root, "reference", rp);
        pn_mesh_free(&R);
        if (ls != PN_OK) { rc = cli_fail(); goto done; }
        add_locality(root, &L, quiet);
    }
    {
        char path[4096];
        snprintf(path, sizeof path, "%s/summary.json", out);
        rc = cli_write_json(path, root, quiet);
        if (!rc && !quiet) printf("decode %.2f ms per step\n", 1e3 * t_dec / steps);
    }
done:
    cJSON_Delete(root);
    pn_free(zA); pn_free(zB); pn_free(m); pn_free(region); pn_free(V); pn_free(all);
    pn_edit_session_free(&B);
    pn_edit_session_free(&S);
    return rc;
}
