/* src/cli/cmd_experiment.c — `pandas experiment`: the paper's experiments by one command. */
#include "cli/cli.h"
#include "train/experiment.h"

#include <stdio.h>
#include <string.h>

static const char help[] =
    "usage: pandas experiment --data DIR --out REPORT_DIR (--steps N | --budget SECONDS)\n"
    "                         [--seeds N] [--configs LIST] [--train IDS --test IDS] [options]\n"
    "\n"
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
    "  lrec-only      loss L_rec only                                   --normal-loss 0\n"
    "  arap-term      L_rec + normal + ARAP term on the Jacobians       --arap-loss 1e-4\n"
    "\n"
    "Options:\n"
    "  --steps N          training steps per configuration and seed (equal steps = equal compute)\n"
    "  --budget SECONDS   training seconds per configuration and seed (the first of both stops)\n"
    "  --seeds N          seeds 0..N-1 (1); tables give mean +- sd over seeds\n"
    "  --configs LIST     comma-separated configurations (default: all, in the order above)\n"
    "  --train IDS --test IDS   comma-separated subject ids (default: the dataset's splits)\n"
    "  --size small|paper model sizes: small = `make demo`'s (width 32, 2 blocks, K 32, latent\n"
    "                     32, decoder 64, dropout 0; default), paper = the paper's\n"
    "  --lr X             learning rate (1e-3 small, 1e-4 paper)\n"
    "  --batch B          targets per step (1)\n"
    "  --residual         decode interpolations and partial edits residually (X + D(f,Z) - D(f,0),\n"
    "                     the editing commands' default) instead of plainly (D(f,Z), the paper's)\n"
    "  --no-figures       skip figures/\n"
    "  --cache DIR        operator cache (default as `pandas train`)\n"
    "  --threads T        OpenMP/OpenBLAS threads\n"
    "\n"
    "Outputs in REPORT_DIR: report.md (the tables, budget, machine, commit), report.json (every\n"
    "number, per run, per sequence frame and per partial pose), figures/interp_error.png (MSE per\n"
    "frame), figures/interp_heatmap.png and figures/partial_heatmap.png (per-vertex error of the\n"
    "same shape under each method), models/ (the trained models).  A second run with the same\n"
    "options reuses every finished model (and resumes an interrupted one).  Metrics are defined\n"
    "in docs/metrics.md.\n"
    "\n"
    "Example (the ablation on the hand set, 400 steps per configuration):\n"
    "  pandas experiment --data ../shared/data/mh_hand_xl --out report-hand --steps 400 \\\n"
    "      --train h01,h02,h03,h04 --test h27,h28\n";

int pn_cmd_experiment(int argc, char **argv) {
    pn_experiment_options o;
    pn_experiment_options_default(&o);
    const char *cmd = argv[0], *v = NULL;
    int bad = 0;
    long x, threads = 0;
    double d;
    char commit[64] = "unknown";
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (cli_is_help(a)) { fputs(help, stdout); return 0; }
        if (cli_opt(argc, argv, &i, "--data", &v, &bad)) { if (bad) return 2; o.data_dir = v; continue; }
        if (cli_opt(argc, argv, &i, "--out", &v, &bad)) { if (bad) return 2; o.out_dir = v; continue; }
        if (cli_opt(argc, argv, &i, "--configs", &v, &bad)) { if (bad) return 2; o.configs = v; continue; }
        if (cli_opt(argc, argv, &i, "--train", &v, &bad)) { if (bad) return 2; o.train_ids = v; continue; }
        if (cli_opt(argc, argv, &i, "--test", &v, &bad)) { if (bad) return 2; o.test_ids = v; continue; }
        if (cli_opt(argc, argv, &i, "--cache", &v, &bad)) { if (bad) return 2; o.cache_dir = v; continue; }
        if (cli_opt(argc, argv, &i, "--steps", &v, &bad)) {
            if (bad || !cli_parse_int(cmd, "--steps", v, 1, 1000000000, &x)) return 2;
            o.steps = x;
            continue;
        }
        if (cli_opt(argc, argv, &i, "--budget", &v, &bad)) {
            if (bad || !cli_parse_double(cmd, "--budget", v, 0.001, 1e9, &d)) return 2;
            o.budget = d;
            continue;
        }
        if (cli_opt(argc, argv, &i, "--seeds", &v, &bad)) {
            if (bad || !cli_parse_int(cmd, "--seeds", v, 1, 1000, &x)) return 2;
            o.seeds = (int)x;
            continue;
        }
        if (cli_opt(argc, argv, &i, "--batch", &v, &bad)) {
            if (bad || !cli_parse_int(cmd, "--batch", v, 1, 4096, &x)) return 2;
            o.batch = (int)x;
            continue;
        }
        if (cli_opt(argc, argv, &i, "--threads", &v, &bad)) {
            if (bad || !cli_parse_int(cmd, "--threads", v, 1, 1024, &threads)) return 2;
            continue;
        }
        if (cli_opt(argc, argv, &i, "--lr", &v, &bad)) {
            if (bad || !cli_parse_double(cmd, "--lr", v, 1e-12, 10, &d)) return 2;
            o.lr = d;
            continue;
        }
        if (cli_opt(argc, argv, &i, "--size", &v, &bad)) {
            if (bad) return 2;
            if (!strcmp(v, "small")) o.small = 1;
            else if (!strcmp(v, "paper")) o.small = 0;
            else return cli_usage_error(cmd, "--size: '%s' is not small or paper", v);
            continue;
        }
        if (!strcmp(a, "--no-figures")) { o.figures = 0; continue; }
        if (!strcmp(a, "--residual")) { o.residual = 1; continue; }
        return cli_usage_error(cmd, "unknown option '%s'", a);
    }
    if (!o.data_dir) return cli_usage_error(cmd, "--data DIR is required");
    if (!o.out_dir) return cli_usage_error(cmd, "--out REPORT_DIR is required");
    if (!o.steps && !(o.budget > 0))
        return cli_usage_error(cmd, "a budget is required: --steps N or --budget SECONDS");
    FILE *g = popen("git rev-parse --short HEAD 2>/dev/null", "r");   /* provenance only */
    if (g) {
        if (fgets(commit, sizeof commit, g)) commit[strcspn(commit, "\n")] = 0;
        else snprintf(commit, sizeof commit, "unknown");
        pclose(g);
    }
    o.commit = commit;
    pn_set_threads((int)threads);
    if (pn_experiment_run(&o) != PN_OK) return cli_fail();
    printf("report: %s/report.md\n", o.out_dir);
    return 0;
}
