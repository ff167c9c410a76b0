/* src/cli/cmd_experiment.c — `pandas experiment`: the paper's experiments by one command. */
#include "cli/cli.h"
#include "train/experiment.h"

#include <stdio.h>
#include <string.h>

static const char description[] =
    "Trains every configuration under the same budget and seeds, evaluates each on the test\n"
    "subjects beside the baselines, and writes a report shaped like the paper's tables:\n"
    "reconstruction (Table 1), interpolation against the ground-truth frames of every dataset\n"
    "sequence (Tables 2-3), partial deformation against ground-truth partial poses, and the\n"
    "ablation table.  Baselines: identity (y = X), linear vertex interpolation, ARAP (partial).\n"
    "Configurations (the ablation; each is a `pandas train` option):\n"
    "  ours           the paper's model\n"
    "  global-code    global code + fixed face geometry (NJF-style)     --features geometry\n"
    "  mlp-encoder    encoder MLP instead of DiffusionNet               --encoder mlp\n"
    "  mean-agg       mean instead of spectral aggregation              --aggregation mean\n"
    "  displacements  decoder outputs vertex displacements              --decoder displacements\n"
    "  decoder-diffusionnet  decoder DiffusionNet on X (Jacobians + Poisson)\n"
    "                 instead of the per-face MLP                       --decoder diffusionnet\n"
    "  lrec-only      loss L_rec only                                   --normal-loss 0\n"
    "  arap-term      L_rec + normal + ARAP term on the Jacobians       --arap-loss 1e-4\n";

static const char outputs[] =
    "  REPORT_DIR/report.md      the tables, budget, machine, commit\n"
    "  REPORT_DIR/report.json    every number, per run, per sequence frame and per partial pose\n"
    "  REPORT_DIR/figures/       interp_error.png (MSE per frame), interp_heatmap.png and\n"
    "                            partial_heatmap.png (per-vertex error of the same shape under\n"
    "                            each method)\n"
    "  REPORT_DIR/models/        the trained models; a second run with the same options reuses\n"
    "                            every finished model (and resumes an interrupted one)\n"
    "  Metrics are defined in docs/metrics.md.\n";

int pn_cmd_experiment(int argc, char **argv) {
    pn_experiment_options o;
    pn_experiment_options_default(&o);
    int threads = 0, size = o.small ? 0 : 1, no_figures = 0;
    char commit[64] = "unknown";
    const cli_option t[] = {
        {"--data", CLI_STR, &o.data_dir, "DIR", "dataset folder", .flags = CLI_REQ},
        {"--out", CLI_STR, &o.out_dir, "REPORT_DIR", "report folder (created)", .flags = CLI_REQ},
        CLI_HEADING("Budget (at least one; the first reached stops each run):"),
        {"--steps", CLI_LONG, &o.steps, "N", "training steps per configuration and seed (equal steps =\n"
         "equal compute)", .lo = 1, .hi = 1000000000, .def = "none"},
        {"--budget", CLI_DBL, &o.budget, "SECONDS", "training seconds per configuration and seed",
         .lo = 0.001, .hi = 1e9, .def = "none"},
        CLI_HEADING("Runs:"),
        {"--seeds", CLI_INT, &o.seeds, "N", "seeds 0..N-1; tables give mean +- sd over seeds",
         .lo = 1, .hi = 1000},
        {"--configs", CLI_STR, &o.configs, "LIST", "comma-separated configurations (above)",
         .def = "all, in the order above"},
        {"--train", CLI_STR, &o.train_ids, "IDS", "comma-separated training subject ids",
         .def = "the dataset's splits"},
        {"--test", CLI_STR, &o.test_ids, "IDS", "comma-separated test subject ids",
         .def = "the dataset's splits"},
        {"--size", CLI_ENUM, &size, NULL, "model sizes: small = `make demo`'s (width 32, 2 blocks, K 32,\n"
         "latent 32, decoder 64, dropout 0), paper = the paper's", .choices = "small|paper"},
        {"--lr", CLI_DBL, &o.lr, "X", "learning rate", .lo = 1e-12, .hi = 10,
         .def = "1e-3 small, 1e-4 paper"},
        {"--batch", CLI_INT, &o.batch, "B", "targets per step", .lo = 1, .hi = 4096},
        {"--residual", CLI_FLAG, &o.residual, NULL, "decode interpolations and partial edits residually\n"
         "(X + D(f,Z) - D(f,0), the editing commands' default) instead of plainly (D(f,Z), the\n"
         "paper's)", .set = 1},
        {"--parent-frame", CLI_FLAG, &o.parent_frame, NULL, "partial edits in the parent frame (the editing\n"
         "commands' default, docs/model.md) instead of the paper's world frame", .set = 1},
        {"--no-figures", CLI_FLAG, &no_figures, NULL, "skip figures/", .set = 1},
        {"--cache", CLI_STR, &o.cache_dir, "DIR", "operator cache (\"\" = none)",
         .def = "as `pandas train`"},
        {"--threads", CLI_INT, &threads, "T", "OpenMP/OpenBLAS threads", .lo = 1, .hi = 1024,
         .def = "OMP_NUM_THREADS or all cores"},
        {0}};
    const cli_command c = {"experiment",
        "experiment --data DIR --out REPORT_DIR (--steps N | --budget SECONDS)\n"
        "                         [--seeds N] [--configs LIST] [--train IDS --test IDS] [options]",
        description, t, NULL, outputs,
        "  pandas experiment --data ../shared/data/mh_hand_xl --out report-hand --steps 400 \\\n"
        "      --train h01,h02,h03,h04 --test h27,h28\n"};
    int rc;
    if (!cli_parse(&c, argc, argv, &rc)) return rc;
    o.small = size == 0;
    if (no_figures) o.figures = 0;
    if (!o.steps && !(o.budget > 0))
        return cli_usage_error("experiment", "a budget is required: --steps N or --budget SECONDS");
    snprintf(commit, sizeof commit, "%s", pn_git_revision());   /* the binary's, not the cwd's */
    o.commit = commit;
    pn_set_threads(threads);
    if (pn_experiment_run(&o) != PN_OK) return cli_fail();
    printf("report: %s/report.md\n", o.out_dir);
    return 0;
}
