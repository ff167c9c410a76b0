/* src/cli/cmd_eval.c — `pandas eval`: reconstruction error of a model on a dataset split,
 * beside the identity baseline. */
#include "cli/cli.h"
#include "model/model_io.h"
#include "train/evaluate.h"

#include <math.h>
#include <string.h>

static const char help[] =
    "usage: pandas eval --model MODEL.safetensors --data DIR [--split train|val|test|all]\n"
    "                   [--train IDS] [--val IDS] [--test IDS] [--poses PATTERN] [--cache DIR]\n"
    "                   [--json]\n"
    "\n"
    "Reconstructs every target of the split from its subject's template (eval mode, full\n"
    "deformation) and reports, per split and per subject, the mean per-vertex MSE (1/n) sum |y^-y|^2\n"
    "(the paper's L^rec) and per-coordinate MSE (1/3n) sum |y^-y|^2 (the reference code's), both on\n"
    "shapes centred per connected component, in squared mesh units, beside the identity baseline\n"
    "y^ = X measured the same way, and the Hausdorff distance (max of the two directed maxima of\n"
    "nearest-vertex distances, not squared) and Chamfer distance (sum of the two mean squared\n"
    "nearest-vertex distances) between the centred prediction and the centred target.\n"
    "--model takes a path or a shipped model's name (hand, body: models/README.md).\n"
    "--split defaults to test; --train/--val/--test override the\n"
    "dataset's splits with comma-separated subject ids, as for `pandas train` (an unknown id is an\n"
    "error); --poses keeps the targets whose pose name (after \"<subject>_\") matches a shell\n"
    "pattern, e.g. --poses 'rnd*'.  The means are also given per pose family, from the pose name:\n"
    "sequence (\"<base>-t<digits>\" frames), part (\"*-flex\", \"*only\"), random (\"rnd<digits>\"),\n"
    "public (every other name).\n"
    "\n"
    "examples: pandas eval --model hand.safetensors --data hands --test s05,s06 --poses 'p0*'\n"
    "          pandas eval --model hand --data ../shared/data/mh_hand_xl --test h27,h28,h29,h30\n";

static void print_report(const pn_eval_report *r, const char *model, pn_split split, int json) {
    if (json) printf("{\"model\": \"%s\", \"split\": \"%s\", \"targets\": [\n", model,
                     pn_split_name(split));
    else printf("%-28s %-8s %14s %14s %10s %12s %12s\n", "target", "family", "MSE/vertex", "identity", "ratio",
                "Hausdorff", "Chamfer");
    for (int i = 0; i < r->n; i++) {
        const pn_eval_row *w = &r->rows[i];
        if (json) printf("%s  {\"name\": \"%s\", \"subject\": \"%s\", \"mse_vertex\": %.9g, "
                         "\"mse_coord\": %.9g, \"identity_mse_vertex\": %.9g, "
                         "\"identity_mse_coord\": %.9g, \"hausdorff\": %.9g, \"chamfer\": %.9g}",
                         i ? ",\n" : "", w->name, r->subject_ids[w->subject], w->mse_vertex,
                         w->mse_coord, w->identity_mse_vertex, w->identity_mse_coord, w->hausdorff,
                         w->chamfer);
        else printf("%-28s %-8s %14.6g %14.6g %10.3f %12.6g %12.6g\n", w->name,
                    pn_pose_family_name((pn_pose_family)w->family), w->mse_vertex,
                    w->identity_mse_vertex, w->identity_mse_vertex > 0
                        ? w->mse_vertex / w->identity_mse_vertex : NAN, w->hausdorff, w->chamfer);
    }
    const pn_eval_row *m = &r->mean;
    if (json) {
        printf("\n], \"n\": %d, \"mse_vertex\": %.9g, \"mse_coord\": %.9g, "
               "\"identity_mse_vertex\": %.9g, \"identity_mse_coord\": %.9g, "
               "\"hausdorff\": %.9g, \"chamfer\": %.9g, \"families\": {", r->n, m->mse_vertex,
               m->mse_coord, m->identity_mse_vertex, m->identity_mse_coord, m->hausdorff,
               m->chamfer);
        for (int f = 0, k = 0; f < PN_FAMILY_COUNT; f++) {
            const pn_eval_row *q = &r->family_mean[f];
            if (!r->family_n[f]) continue;
            printf("%s\"%s\": {\"n\": %d, \"mse_vertex\": %.9g, \"identity_mse_vertex\": %.9g}",
                   k++ ? ", " : "", pn_pose_family_name((pn_pose_family)f), r->family_n[f],
                   q->mse_vertex, q->identity_mse_vertex);
        }
        printf("}}\n");
    } else if (r->n > 0) {
        printf("\n%s split, %d targets: per-vertex MSE %.6g (identity %.6g, ratio %.3f); "
               "per-coordinate MSE %.6g (identity %.6g); Hausdorff %.6g; Chamfer %.6g\n",
               pn_split_name(split), r->n, m->mse_vertex, m->identity_mse_vertex,
               m->mse_vertex / m->identity_mse_vertex, m->mse_coord, m->identity_mse_coord,
               m->hausdorff, m->chamfer);
        for (int f = 0; f < PN_FAMILY_COUNT; f++)
            if (r->family_n[f])
                printf("  %-8s %4d targets: per-vertex MSE %.6g (identity %.6g, ratio %.3f)\n",
                       pn_pose_family_name((pn_pose_family)f), r->family_n[f],
                       r->family_mean[f].mse_vertex, r->family_mean[f].identity_mse_vertex,
                       r->family_mean[f].mse_vertex / r->family_mean[f].identity_mse_vertex);
    } else printf("\n%s split: no target selected\n", pn_split_name(split));
}

int pn_cmd_eval(int argc, char **argv) {
    const char *cmd = argv[0], *model = NULL, *data = NULL, *cache = NULL, *poses = NULL, *v;
    const char *ids[3] = {NULL, NULL, NULL};
    pn_split split = PN_SPLIT_TEST;
    int json = 0, bad = 0;
    for (int i = 1; i < argc; i++) {
        if (cli_is_help(argv[i])) { fputs(help, stdout); return 0; }
        if (cli_opt(argc, argv, &i, "--model", &v, &bad)) { if (bad) return 2; model = v; continue; }
        if (cli_opt(argc, argv, &i, "--data", &v, &bad)) { if (bad) return 2; data = v; continue; }
        if (cli_opt(argc, argv, &i, "--cache", &v, &bad)) { if (bad) return 2; cache = v; continue; }
        if (cli_opt(argc, argv, &i, "--poses", &v, &bad)) { if (bad) return 2; poses = v; continue; }
        if (cli_opt(argc, argv, &i, "--train", &v, &bad)) { if (bad) return 2; ids[0] = v; continue; }
        if (cli_opt(argc, argv, &i, "--val", &v, &bad)) { if (bad) return 2; ids[1] = v; continue; }
        if (cli_opt(argc, argv, &i, "--test", &v, &bad)) { if (bad) return 2; ids[2] = v; continue; }
        if (cli_opt(argc, argv, &i, "--split", &v, &bad)) {
            if (bad) return 2;
            if (!strcmp(v, "train")) split = PN_SPLIT_TRAIN;
            else if (!strcmp(v, "val")) split = PN_SPLIT_VAL;
            else if (!strcmp(v, "test")) split = PN_SPLIT_TEST;
            else if (!strcmp(v, "all")) split = PN_SPLIT_ALL;
            else return cli_usage_error(cmd, "--split: '%s' is not train, val, test or all", v);
            continue;
        }
        if (!strcmp(argv[i], "--json")) { json = 1; continue; }
        return cli_usage_error(cmd, "unknown option '%s'", argv[i]);
    }
    if (!model || !data) return cli_usage_error(cmd, "--model and --data are required");
    pn_model M;
    if (pn_model_load(&M, model, NULL) != PN_OK) return cli_fail();
    pn_eval_options eo;
    pn_eval_options_default(&eo);
    eo.data_dir = data;
    eo.split = split;
    eo.cache_dir = cache;
    eo.poses = poses;
    for (int k = 0; k < 3; k++) eo.subjects[k] = ids[k];
    pn_eval_report r;
    int rc = pn_evaluate(&M, &eo, &r) != PN_OK ? cli_fail() : 0;
    if (!rc) print_report(&r, model, split, json);
    pn_eval_report_free(&r);
    pn_model_free(&M);
    return rc;
}
