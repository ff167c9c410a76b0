/* src/cli/cmd_eval.c — `pandas eval`: reconstruction error of a model on a dataset split,
 * beside the identity baseline. */
#include "cli/cli.h"
#include "model/model_io.h"
#include "train/evaluate.h"

#include <math.h>
#include <string.h>

static const char description[] =
    "Reconstructs every target of the split from its subject's template (eval mode, full\n"
    "deformation) and reports, per target and per split, the mean per-vertex MSE (1/n) sum |y^-y|^2\n"
    "(the paper's L^rec) and per-coordinate MSE (1/3n) sum |y^-y|^2 (the reference code's), both on\n"
    "shapes centred per connected component, in squared mesh units, beside the identity baseline\n"
    "y^ = X measured the same way, and the Hausdorff distance (max of the two directed maxima of\n"
    "nearest-vertex distances, not squared) and Chamfer distance (sum of the two mean squared\n"
    "nearest-vertex distances) between the centred prediction and the centred target.\n"
    "Beside them, the error a user sees: the prediction placed as `pandas deform` places it (its\n"
    "centroid at X's, per connected component: --anchor centroid) against the true pose in its own\n"
    "position, nothing centred (\"placed\"; the identity's placed error is the raw (1/n) sum |x-y|^2).\n"
    "It is the centred error plus the true pose's centroid offset from X, the same for the model\n"
    "and the identity; --anchor vertices:FILE of deform/interp removes most of it.\n"
    "--model takes a path or a shipped model's name (hand, body: models/README.md).  The means are\n"
    "also given per pose family, from the pose name: sequence (\"<base>-t<digits>\" frames), part\n"
    "(\"*-flex\", \"*only\"), random (\"rnd<digits>\"), public (every other name).\n";

static const char outputs[] =
    "  stdout: one line per target and a summary line, or one JSON object (--json)\n";

static void print_report(const pn_eval_report *r, const char *model, pn_split split, int json) {
    if (json) printf("{\"model\": \"%s\", \"split\": \"%s\", \"targets\": [\n", model,
                     pn_split_name(split));
    else printf("%-28s %-8s %14s %14s %10s %12s %12s %14s %14s\n", "target", "family", "MSE/vertex",
                "identity", "ratio", "Hausdorff", "Chamfer", "placed", "id. placed");
    for (int i = 0; i < r->n; i++) {
        const pn_eval_row *w = &r->rows[i];
        if (json) printf("%s  {\"name\": \"%s\", \"subject\": \"%s\", \"mse_vertex\": %.9g, "
                         "\"mse_coord\": %.9g, \"identity_mse_vertex\": %.9g, "
                         "\"identity_mse_coord\": %.9g, \"hausdorff\": %.9g, \"chamfer\": %.9g, "
                         "\"mse_vertex_placed\": %.9g, \"identity_mse_vertex_placed\": %.9g}",
                         i ? ",\n" : "", w->name, r->subject_ids[w->subject], w->mse_vertex,
                         w->mse_coord, w->identity_mse_vertex, w->identity_mse_coord, w->hausdorff,
                         w->chamfer, w->mse_vertex_placed, w->identity_mse_vertex_placed);
        else printf("%-28s %-8s %14.6g %14.6g %10.3f %12.6g %12.6g %14.6g %14.6g\n", w->name,
                    pn_pose_family_name((pn_pose_family)w->family), w->mse_vertex,
                    w->identity_mse_vertex, w->identity_mse_vertex > 0
                        ? w->mse_vertex / w->identity_mse_vertex : NAN, w->hausdorff, w->chamfer,
                    w->mse_vertex_placed, w->identity_mse_vertex_placed);
    }
    const pn_eval_row *m = &r->mean;
    if (json) {
        printf("\n], \"n\": %d, \"mse_vertex\": %.9g, \"mse_coord\": %.9g, "
               "\"identity_mse_vertex\": %.9g, \"identity_mse_coord\": %.9g, "
               "\"hausdorff\": %.9g, \"chamfer\": %.9g, \"mse_vertex_placed\": %.9g, "
               "\"identity_mse_vertex_placed\": %.9g, \"families\": {", r->n, m->mse_vertex,
               m->mse_coord, m->identity_mse_vertex, m->identity_mse_coord, m->hausdorff,
               m->chamfer, m->mse_vertex_placed, m->identity_mse_vertex_placed);
        for (int f = 0, k = 0; f < PN_FAMILY_COUNT; f++) {
            const pn_eval_row *q = &r->family_mean[f];
            if (!r->family_n[f]) continue;
            printf("%s\"%s\": {\"n\": %d, \"mse_vertex\": %.9g, \"identity_mse_vertex\": %.9g, "
                   "\"mse_vertex_placed\": %.9g, \"identity_mse_vertex_placed\": %.9g}",
                   k++ ? ", " : "", pn_pose_family_name((pn_pose_family)f), r->family_n[f],
                   q->mse_vertex, q->identity_mse_vertex, q->mse_vertex_placed,
                   q->identity_mse_vertex_placed);
        }
        printf("}}\n");
    } else if (r->n > 0) {
        printf("\n%s split, %d targets: per-vertex MSE %.6g (identity %.6g, ratio %.3f); "
               "per-coordinate MSE %.6g (identity %.6g); Hausdorff %.6g; Chamfer %.6g\n",
               pn_split_name(split), r->n, m->mse_vertex, m->identity_mse_vertex,
               m->mse_vertex / m->identity_mse_vertex, m->mse_coord, m->identity_mse_coord,
               m->hausdorff, m->chamfer);
        printf("placed as deform places it (X's centroid), against the true pose where it is: "
               "per-vertex MSE %.6g (identity %.6g, ratio %.3f)\n", m->mse_vertex_placed,
               m->identity_mse_vertex_placed, m->mse_vertex_placed / m->identity_mse_vertex_placed);
        for (int f = 0; f < PN_FAMILY_COUNT; f++)
            if (r->family_n[f])
                printf("  %-8s %4d targets: per-vertex MSE %.6g (identity %.6g, ratio %.3f); "
                       "placed %.6g (identity %.6g)\n",
                       pn_pose_family_name((pn_pose_family)f), r->family_n[f],
                       r->family_mean[f].mse_vertex, r->family_mean[f].identity_mse_vertex,
                       r->family_mean[f].mse_vertex / r->family_mean[f].identity_mse_vertex,
                       r->family_mean[f].mse_vertex_placed,
                       r->family_mean[f].identity_mse_vertex_placed);
    } else printf("\n%s split: no target selected\n", pn_split_name(split));
}

int pn_cmd_eval(int argc, char **argv) {
    const char *model = NULL, *data = NULL, *cache = NULL, *poses = NULL;
    const char *ids[3] = {NULL, NULL, NULL};
    int split_i = 2, json = 0, decode_i = 0;
    const cli_option t[] = {
        {"--model", CLI_STR, &model, "FILE|NAME", "trained model (.safetensors), or a shipped model's name:\n"
         "hand, body (models/README.md; $PANDAS_MODELS first)", .flags = CLI_REQ},
        {"--data", CLI_STR, &data, "DIR", "dataset folder", .flags = CLI_REQ},
        {"--split", CLI_ENUM, &split_i, NULL, "the targets to reconstruct", .choices = "train|val|test|all"},
        {"--train", CLI_STR, &ids[0], "IDS", "comma-separated subject ids overriding the train split,\n"
         "as for `pandas train` (an unknown id is an error)", .flags = 0},
        {"--val", CLI_STR, &ids[1], "IDS", "the same for the val split", .flags = 0},
        {"--test", CLI_STR, &ids[2], "IDS", "the same for the test split", .flags = 0},
        {"--poses", CLI_STR, &poses, "PATTERN", "keep the targets whose pose name (after \"<subject>_\")\n"
         "matches a shell pattern, e.g. --poses 'rnd*'", .def = "all"},
        {"--cache", CLI_STR, &cache, "DIR", "operator cache (\"\" = none)",
         .def = "$PANDAS_CACHE or ~/.cache/pandas/ops"},
        {"--decode", CLI_ENUM, &decode_i, NULL, "plain: D(f, z), the paper's reconstruction;\n"
         "residual: X + D(f, z) - D(f, 0), as `deform --residual`", .choices = "plain|residual"},
        {"--json", CLI_FLAG, &json, NULL, "print one JSON object instead of the table", .set = 1},
        {0}};
    const cli_command c = {"eval",
        "eval --model MODEL.safetensors --data DIR [--split train|val|test|all]\n"
        "                   [--train IDS] [--val IDS] [--test IDS] [--poses PATTERN] [--cache DIR]\n"
        "                   [--decode plain|residual] [--json]",
        description, t, NULL, outputs,
        "  pandas eval --model hand.safetensors --data hands --test s05,s06 --poses 'p0*'\n"};
    int prc;
    if (!cli_parse(&c, argc, argv, &prc)) return prc;
    static const pn_split splits[4] = {PN_SPLIT_TRAIN, PN_SPLIT_VAL, PN_SPLIT_TEST, PN_SPLIT_ALL};
    const pn_split split = splits[split_i];
    pn_model M;
    if (pn_model_load(&M, model, NULL) != PN_OK) return cli_fail();
    pn_eval_options eo;
    pn_eval_options_default(&eo);
    eo.data_dir = data;
    eo.split = split;
    eo.cache_dir = cache;
    eo.poses = poses;
    eo.residual = decode_i == 1;
    for (int k = 0; k < 3; k++) eo.subjects[k] = ids[k];
    pn_eval_report r;
    int rc = pn_evaluate(&M, &eo, &r) != PN_OK ? cli_fail() : 0;
    if (!rc) print_report(&r, model, split, json);
    pn_eval_report_free(&r);
    pn_model_free(&M);
    return rc;
}
