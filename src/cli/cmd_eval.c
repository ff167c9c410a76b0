/* src/cli/cmd_eval.c — `pandas eval`: reconstruction error of a model on a dataset split,
 * beside the identity baseline. */
#include "cli/cli.h"
#include "data/loader.h"
#include "model/metrics.h"
#include "model/model_io.h"

#include <math.h>
#include <string.h>

static const char description[] =
    "Reconstructs every target of the split from its subject's template (eval mode, full\n"
    "deformation) and reports, per target and per split, the mean per-vertex MSE (1/n) sum |y^-y|^2\n"
    "(the paper's L^rec) and per-coordinate MSE (1/3n) sum |y^-y|^2 (the reference code's), both on\n"
    "shapes centred per connected component, in squared mesh units, beside the identity baseline\n"
    "y^ = X measured the same way, and the Hausdorff distance (max of the two directed maxima of\n"
    "nearest-vertex distances, not squared) and Chamfer distance (sum of the two mean squared\n"
    "nearest-vertex distances) between the centred prediction and the centred target.\n";

static const char outputs[] =
    "  stdout: one line per target and a summary line, or one JSON object (--json)\n";

static pn_status set_split(pn_dataset *d, const char *ids, pn_split sp, int *touched) {
    if (!ids) return PN_OK;
    if (!*touched) {
        for (int i = 0; i < d->n_subjects; i++) d->subjects[i].split = PN_SPLIT_NONE;
        *touched = 1;
    }
    for (int i = 0; i < d->n_subjects; i++) {
        const char *p = ids;
        size_t n = strlen(d->subjects[i].id);
        while ((p = strstr(p, d->subjects[i].id)) != NULL) {
            if ((p == ids || p[-1] == ',') && (p[n] == 0 || p[n] == ',')) {
                d->subjects[i].split = sp;
                break;
            }
            p += n;
        }
    }
    return PN_OK;
}

int pn_cmd_eval(int argc, char **argv) {
    const char *model = NULL, *data = NULL, *cache = NULL;
    const char *ids[3] = {NULL, NULL, NULL};
    int split_i = 2, json = 0;
    const cli_option t[] = {
        {"--model", CLI_STR, &model, "FILE", "trained model (.safetensors)", .flags = CLI_REQ},
        {"--data", CLI_STR, &data, "DIR", "dataset folder", .flags = CLI_REQ},
        {"--split", CLI_ENUM, &split_i, NULL, "the targets to reconstruct", .choices = "train|val|test|all"},
        {"--train", CLI_STR, &ids[0], "IDS", "comma-separated subject ids overriding the train split,\n"
         "as for `pandas train`", .flags = 0},
        {"--val", CLI_STR, &ids[1], "IDS", "the same for the val split", .flags = 0},
        {"--test", CLI_STR, &ids[2], "IDS", "the same for the test split", .flags = 0},
        {"--cache", CLI_STR, &cache, "DIR", "operator cache (\"\" = none)",
         .def = "$PANDAS_CACHE or ~/.cache/pandas/ops"},
        {"--json", CLI_FLAG, &json, NULL, "print one JSON object instead of the table", .set = 1},
        {0}};
    const cli_command c = {"eval",
        "eval --model MODEL.safetensors --data DIR [--split train|val|test|all]\n"
        "                   [--train IDS] [--val IDS] [--test IDS] [--cache DIR] [--json]",
        description, t, NULL, outputs,
        "  pandas eval --model hand.safetensors --data ../shared/data/mh_hand --split test\n"};
    int prc;
    if (!cli_parse(&c, argc, argv, &prc)) return prc;
    static const pn_split splits[4] = {PN_SPLIT_TRAIN, PN_SPLIT_VAL, PN_SPLIT_TEST, PN_SPLIT_ALL};
    const pn_split split = splits[split_i];
    pn_model M;
    pn_dataset d;
    pn_loader L;
    if (pn_model_load(&M, model, NULL) != PN_OK) return cli_fail();
    if (pn_dataset_open(&d, data, NULL) != PN_OK) { pn_model_free(&M); return cli_fail(); }
    int touched = 0;
    for (int k = 0; k < 3; k++) set_split(&d, ids[k], (pn_split)k, &touched);
    pn_operators_opts oo;
    pn_operators_opts_default(&oo);
    oo.K = M.cfg.k_eig;
    pn_loader_options lo = {0};
    lo.split = split;
    lo.with_operators = 1;
    lo.ops_opts = &oo;
    lo.cache_dir = cache;
    int rc = 0;
    if (pn_loader_init(&L, &d, &lo) != PN_OK) {
        rc = cli_fail();
        pn_dataset_free(&d);
        pn_model_free(&M);
        return rc;
    }
    pn_model_ws ws = {0};
    double sum_m = 0, sum_c = 0, sum_i = 0, sum_ic = 0, sum_hd = 0, sum_cd = 0;
    int n = 0;
    if (json) printf("{\"model\": \"%s\", \"split\": \"%s\", \"targets\": [\n", model, pn_split_name(split));
    else printf("%-28s %14s %14s %10s %12s %12s\n", "target", "MSE/vertex", "identity", "ratio",
                "Hausdorff", "Chamfer");
    pn_model_mesh *mX = pn_calloc((size_t)d.n_subjects, sizeof *mX);
    for (int i = 0; mX && i < L.n_pairs && rc == 0; i++) {
        pn_pair p;
        pn_model_mesh mY;
        pn_model_losses l, li;
        if (pn_loader_get(&L, i, &p) != PN_OK) { rc = cli_fail(); break; }
        if (!mX[p.subject].x && pn_model_mesh_init(&mX[p.subject], &M, p.X, p.ops_X) != PN_OK) {
            rc = cli_fail();
            break;
        }
        if (pn_model_mesh_init(&mY, &M, p.Y, p.ops_Y) != PN_OK) { rc = cli_fail(); break; }
        pn_model_mesh_align_signs(&mY, &mX[p.subject]);
        double hd = NAN, cd = NAN;
        if (pn_model_eval(&M, &ws, &mX[p.subject], &mY, &l) != PN_OK) rc = cli_fail();
        else {   /* ws.U: the centred prediction, ws.Yc: the centred target */
            hd = pn_hausdorff_distance(ws.U, p.Y->nv, ws.Yc, p.Y->nv);
            cd = pn_chamfer_distance(ws.U, p.Y->nv, ws.Yc, p.Y->nv);
        }
        pn_model_identity_losses(&M, &mX[p.subject], &mY, &li);
        pn_model_mesh_free(&mY);
        if (rc) break;
        if (json) printf("%s  {\"name\": \"%s\", \"mse_vertex\": %.9g, \"mse_coord\": %.9g, "
                         "\"identity_mse_vertex\": %.9g, \"hausdorff\": %.9g, \"chamfer\": %.9g}",
                         n ? ",\n" : "", p.name, l.mse_vertex, l.mse_coord, li.mse_vertex, hd, cd);
        else printf("%-28s %14.6g %14.6g %10.3f %12.6g %12.6g\n", p.name, l.mse_vertex,
                    li.mse_vertex, li.mse_vertex > 0 ? l.mse_vertex / li.mse_vertex : NAN, hd, cd);
        sum_m += l.mse_vertex; sum_c += l.mse_coord; sum_i += li.mse_vertex; sum_ic += li.mse_coord;
        sum_hd += hd; sum_cd += cd;
        n++;
    }
    if (rc == 0 && n > 0) {
        if (json)
            printf("\n], \"n\": %d, \"mse_vertex\": %.9g, \"mse_coord\": %.9g, "
                   "\"identity_mse_vertex\": %.9g, \"identity_mse_coord\": %.9g, "
                   "\"hausdorff\": %.9g, \"chamfer\": %.9g}\n", n, sum_m / n, sum_c / n, sum_i / n,
                   sum_ic / n, sum_hd / n, sum_cd / n);
        else
            printf("\n%s split, %d targets: per-vertex MSE %.6g (identity %.6g, ratio %.3f); "
                   "per-coordinate MSE %.6g (identity %.6g); Hausdorff %.6g; Chamfer %.6g\n",
                   pn_split_name(split), n, sum_m / n, sum_i / n, sum_m / sum_i, sum_c / n,
                   sum_ic / n, sum_hd / n, sum_cd / n);
    }
    for (int i = 0; mX && i < d.n_subjects; i++) pn_model_mesh_free(&mX[i]);
    pn_free(mX);
    pn_model_ws_free(&ws);
    pn_loader_free(&L);
    pn_dataset_free(&d);
    pn_model_free(&M);
    return rc;
}
