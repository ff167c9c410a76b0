/* src/cli/cmd_transplant.c — `pandas transplant`: a partial edit with no model, for a pose of the
 * source mesh itself: Y's own Jacobians inside the mask, turned into the parent frame, one Poisson
 * solve (edit/transplant.h). */
#include "cli/cli.h"
#include "core/fileio.h"
#include "edit/locality.h"
#include "edit/session.h"
#include "edit/transplant.h"

#include <cjson/cJSON.h>
#include <stdlib.h>
#include <string.h>

typedef struct transplant_args {
    const char *source, *target, *mask, *out, *cache, *reference;
    double alpha;
    int frame, quiet, colors;
    cli_mask_opts mo;
} transplant_args;

static const char description[] =
    "A partial edit that needs no model: when Y is a pose of the source mesh X itself (the same\n"
    "vertex count and face list), its Jacobians on X's faces are known exactly, so the mask's\n"
    "faces take Y's (turned into the parent frame: the part moves as it moves in Y relative to\n"
    "its surroundings, not with the rest of Y's body), every other face keeps X's, and one\n"
    "Poisson solve gives the mesh; the unmasked region stays where it was.  Exact wherever Y\n"
    "differs from X inside the mask only; in general what differs from the learned `pandas\n"
    "partial` is the band around the mask (docs/edit.md \"Transplant\").  Meshes of another\n"
    "connectivity, or of another person, need the model: `pandas partial` / `pandas transfer`.\n";

static const char outputs[] =
    "  --out DIR           DIR/transplant.ply (coloured by the mask) and DIR/summary.json\n"
    "  --out FILE.ply|.obj that mesh file only\n";

static int parse_args(transplant_args *a, int argc, char **argv, int *rc) {
    const cli_option o[] = {
        {"--source", CLI_STR, &a->source, "FILE", "source / neutral mesh X", .flags = CLI_REQ},
        {"--target", CLI_STR, &a->target, "FILE", "a pose Y of X itself (same vertices and faces)",
         .flags = CLI_REQ},
        {"--mask", CLI_STR, &a->mask, "FILE", "face mask of the part to move (.npy / text / painted PLY)",
         .flags = CLI_REQ},
        CLI_MASK_OPTIONS(&a->mo),
        CLI_FRAME_OPTION(&a->frame),
        {"--alpha", CLI_DBL, &a->alpha, "A", "how far: J = J_X + A m (J_Y - J_X) (1 = Y's motion)",
         .lo = -10, .hi = 10},
        {"--reference", CLI_STR, &a->reference, "FILE", "the expected result (registered to X): reports\n"
         "the error inside and outside the mask", .flags = 0},
        {"--no-colors", CLI_FLAG, &a->colors, NULL, "plain grey output", .set = 0},
        {"--cache", CLI_STR, &a->cache, "DIR", "operator cache (\"\" = none)",
         .def = "$PANDAS_CACHE or ~/.cache/pandas/ops"},
        {"--out", CLI_STR, &a->out, "DIR|FILE", "output folder (created) or mesh file (see Outputs)",
         .flags = CLI_REQ},
        {"--quiet", CLI_FLAG, &a->quiet, NULL, "print only errors", .set = 1},
        {0}};
    const cli_command c = {"transplant",
        "transplant --source X.ply --target Y.ply --mask FILE --out DIR|FILE.ply [options]",
        description, o, NULL, outputs,
        "  pandas transplant --source h27_rest.ply --target h27_fist.ply --mask index.npy \\\n"
        "      --out index_only.ply\n"};
    if (!cli_parse(&c, argc, argv, rc)) return 0;
    const cli_input in[4] = {{"--source", a->source}, {"--target", a->target},
                             {"--mask", a->mask}, {"--reference", a->reference}};
    if ((*rc = cli_out_kind("transplant", a->out, 1)) != 0 ||
        (*rc = cli_out_not_input("transplant", a->out, in, 4)) != 0)
        return 0;
    *rc = 0;
    return 1;
}

/* Reads path into R (registered to X, else an error naming the file). */
static pn_status read_registered(const char *path, const pn_mesh *X, pn_mesh *R) {
    pn_status s = pn_mesh_read(R, path);
    if (s != PN_OK) return s;
    if (!pn_mesh_registered(X, R)) {
        const int nv = R->nv;
        pn_mesh_free(R);
        return PN_FAIL(PN_ERR_INVALID, "%s: %d vertices, the source has %d%s: a transplant needs a "
                       "pose of the source mesh itself (other meshes: pandas partial)", path, nv,
                       X->nv, nv == X->nv ? ", but another face list" : "");
    }
    return PN_OK;
}

/* The error of V against --reference inside and outside the mask, into root (and printed). */
static pn_status report_reference(const transplant_args *a, const pn_mesh *X, const double *V,
                                  const double *m, cJSON *root) {
    pn_mesh R;
    pn_edit_locality L;
    pn_status s = read_registered(a->reference, X, &R);
    if (s != PN_OK) return s;
    s = pn_edit_locality_compute(X, V, R.V, m, 0, 8, &L);
    pn_mesh_free(&R);
    if (s != PN_OK) return s;
    cJSON_AddStringToObject(root, "reference", a->reference);
    cJSON_AddNumberToObject(root, "error_inside", L.err_in);
    cJSON_AddNumberToObject(root, "error_border", L.err_border);
    cJSON_AddNumberToObject(root, "error_outside", L.err_out);
    if (!a->quiet)
        printf("against the reference: mean vertex error inside %.4g, border %.4g, outside %.4g\n",
               L.err_in, L.err_border, L.err_out);
    return PN_OK;
}

int pn_cmd_transplant(int argc, char **argv) {
    transplant_args a = {0};
    a.alpha = 1;
    a.colors = 1;
    a.mo = (cli_mask_opts)CLI_MASK_OPTS_DEFAULT;
    int rc;
    if (!parse_args(&a, argc, argv, &rc)) return rc;
    const int to_file = cli_is_mesh_name(a.out);
    pn_mesh X = {0}, Y = {0};
    pn_operators op = {0};
    pn_operators_opts oo;
    pn_operators_opts_default(&oo);
    double *m = NULL, *V = NULL;
    uint8_t *rgb = NULL;
    cJSON *root = cJSON_CreateObject();
    rc = 0;
    if (pn_mesh_read(&X, a.source) != PN_OK || read_registered(a.target, &X, &Y) != PN_OK ||
        pn_operators_load_or_build(&op, &X, &oo, a.cache ? (a.cache[0] ? a.cache : NULL) : NULL,
                                   NULL) != PN_OK ||
        !(m = pn_malloc_array((size_t)X.nf, sizeof *m)) ||
        !(V = pn_malloc_array((size_t)X.nv * 3, sizeof *V)) ||
        !(rgb = pn_malloc_array((size_t)X.nv * 3, sizeof *rgb)) || !root ||
        pn_edit_mask_load(&X, a.mask, a.mo.vertex, (pn_mask_rule)a.mo.rule, a.mo.soft, m) != PN_OK ||
        pn_edit_transplant(&X, &op, &Y, m, a.alpha, (pn_edit_frame)a.frame, V) != PN_OK) {
        rc = cli_fail();
        goto done;
    }
    if (!to_file && pn_mkdir_p(a.out) != PN_OK) { rc = cli_fail(); goto done; }
    const cli_input in[4] = {{"--source", a.source}, {"--target", a.target}, {"--mask", a.mask},
                             {"--reference", a.reference}};
    if (!to_file && (rc = cli_out_replace_run("transplant", a.out, in, 4, a.quiet)) != 0) goto done;
    char path[4096];
    if (to_file) snprintf(path, sizeof path, "%s", a.out);
    else snprintf(path, sizeof path, "%s/transplant.ply", a.out);
    pn_mesh out = X;
    out.V = V;
    pn_edit_mask_colors(&X, m, rgb);
    if (pn_mesh_write(&out, path, a.colors ? rgb : NULL, NULL) != PN_OK) { rc = cli_fail(); goto done; }
    if (!a.quiet) printf("%s\n", path);
    cJSON_AddStringToObject(root, "command", "transplant");
    cJSON_AddStringToObject(root, "source", a.source);
    cJSON_AddStringToObject(root, "target", a.target);
    cJSON_AddStringToObject(root, "mask", a.mask);
    cJSON_AddNumberToObject(root, "mask_faces", pn_mask_count(m, X.nf));
    cJSON_AddNumberToObject(root, "alpha", a.alpha);
    cJSON_AddStringToObject(root, "frame", a.frame == PN_EDIT_FRAME_WORLD ? "world" : "parent");
    cJSON_AddStringToObject(root, "file", path);
    if (a.reference && report_reference(&a, &X, V, m, root) != PN_OK) { rc = cli_fail(); goto done; }
    if (!to_file) {
        snprintf(path, sizeof path, "%s/summary.json", a.out);
        rc = cli_write_json(path, root, a.quiet);
    }
done:
    cJSON_Delete(root);
    pn_free(m); pn_free(V); pn_free(rgb);
    pn_operators_free(&op);
    pn_mesh_free(&Y);
    pn_mesh_free(&X);
    return rc;
}
