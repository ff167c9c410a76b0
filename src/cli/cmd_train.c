/* src/cli/cmd_train.c — `pandas train`: train a PaNDaS model on a dataset folder. */
#include "cli/cli.h"
#include "train/train.h"

#include <math.h>
#include <string.h>

static const char description[] =
    "Trains the PaNDaS model on the (template, target) pairs of DIR's training subjects: every\n"
    "step takes --batch targets of one subject, encodes its template once, accumulates the\n"
    "gradients and makes one Adam update.  DIR is a dataset folder (templates/ + poses/ or\n"
    "expressions/, optional dataset.json; see `pandas info dataset`).  Operators of every mesh are\n"
    "built once and cached (--cache), so a restart does not recompute them.  Stopping: the first\n"
    "of --epochs / --steps / --time reached (--epochs 100 when none is given).\n";

static const char outputs[] =
    "  MODEL               safetensors: tensors named as the reference modules, configuration and\n"
    "                      provenance in __metadata__ (readable with Python's safetensors or numpy)\n"
    "  MODEL.best.safetensors   the best validation model\n"
    "  MODEL.state         training state for --resume\n"
    "  MODEL.log.jsonl     every step's losses and every validation\n"
    "  All are written atomically.\n";

/* Applies --config (before the table, so that other model options refine it); 1, or 0 after a
 * usage error. */
static int apply_config(pn_train_options *o, int argc, char **argv) {
    const char *c = cli_peek(argc, argv, "--config");
    if (!c || !strcmp(c, "paper")) return 1;
    if (strcmp(c, "reference-code"))
        return cli_usage_error("train", "--config: '%s' is not paper or reference-code", c), 0;
    o->model = pn_model_config_reference_code();
    o->adamw = 1;
    o->weight_decay = 1e-4;
    return 1;
}

int pn_cmd_train(int argc, char **argv) {
    pn_train_options o;
    pn_train_options_default(&o);
    if (!apply_config(&o, argc, argv)) return 2;
    pn_model_config *m = &o.model;
    int config = 0, agg = (int)m->aggregation, loss = (int)m->loss;
    long seed = (long)o.seed, budget = (long)(o.budget_bytes >> 20);
    int threads = 0;   /* 0: leave OpenMP/OpenBLAS as they are */
    if (!cli_peek(argc, argv, "--epochs") && !cli_peek(argc, argv, "--steps") &&
        !cli_peek(argc, argv, "--time"))
        o.epochs = 100;
    const cli_option t[] = {
        {"--data", CLI_STR, &o.data_dir, "DIR", "dataset folder", .flags = CLI_REQ},
        {"--out", CLI_STR, &o.out, "MODEL", "model file (.safetensors); see Outputs", .flags = CLI_REQ},
        CLI_HEADING("Stopping (the first reached):"),
        {"--epochs", CLI_LONG, &o.epochs, "N", "epochs in all (a resumed run counts the epochs done)",
         .lo = 1, .hi = 100000000, .def = "100 when no --steps/--time"},
        {"--steps", CLI_LONG, &o.steps, "N", "steps in all", .lo = 1, .hi = 1000000000, .def = "no limit"},
        {"--time", CLI_DBL, &o.time_limit, "S", "seconds of this run", .lo = 0.001, .hi = 1e9, .def = "no limit"},
        CLI_HEADING("Optimisation:"),
        {"--lr", CLI_DBL, &o.lr, "X", "learning rate", .lo = 1e-12, .hi = 10},
        {"--batch", CLI_INT, &o.batch, "B", "targets of one subject per step", .lo = 1, .hi = 4096},
        {"--optimizer", CLI_ENUM, &o.adamw, NULL, "adam (the paper) or adamw (the reference code)",
         .choices = "adam|adamw"},
        {"--weight-decay", CLI_DBL, &o.weight_decay, "W", "(the reference code: 1e-4 with adamw)",
         .lo = 0, .hi = 10},
        {"--clip", CLI_DBL, &o.clip, "X", "clip the gradient norm at X (0 = off)", .lo = 0, .hi = 1e12},
        {"--seed", CLI_LONG, &seed, "S", "initialisation, batch order and dropout", .lo = 0, .hi = 2147483647},
        {"--threads", CLI_INT, &threads, "T", "OpenMP/OpenBLAS threads", .lo = 1, .hi = 1024,
         .def = "OMP_NUM_THREADS or all cores"},
        CLI_HEADING("Model (recorded in the checkpoint; --resume needs the same):"),
        {"--config", CLI_ENUM, &config, NULL, "start from the paper's settings or the public code's (xyz\n"
         "input, mean aggregation, per-coordinate MSE, no normal loss, AdamW)",
         .choices = "paper|reference-code", .def = "paper"},
        {"--width", CLI_INT, &m->width, "C", "DiffusionNet width", .lo = 1, .hi = 4096},
        {"--blocks", CLI_INT, &m->n_block, "N", "DiffusionNet blocks", .lo = 1, .hi = 16},
        {"--k-eig", CLI_INT, &m->k_eig, "K", "eigenpairs per mesh", .lo = 1, .hi = 4096},
        {"--latent", CLI_INT, &m->latent, "L", "l = r", .lo = 1, .hi = 4096},
        {"--aggregation", CLI_ENUM, &agg, NULL, "global code: the paper's spectral projection on the\n"
         "first --spectral-s eigenvectors, or the mass-weighted mean", .choices = "spectral|mean"},
        {"--spectral-s", CLI_INT, &m->spectral_s, "S", "eigenvectors of the spectral aggregation",
         .lo = 1, .hi = 4096},
        {"--input", CLI_ENUM, &m->input_normals, NULL, "encoder input", .choices = "xyz|xyz+normals"},
        {"--normal-loss", CLI_DBL, &m->normal_loss, "W", "weight of the normal loss (0 = off)", .lo = 0, .hi = 1e6},
        {"--loss", CLI_ENUM, &loss, NULL, "reconstruction loss: per-vertex (paper) or per-coordinate",
         .choices = "mse-vertex|mse-coord"},
        {"--decoder-width", CLI_INT, &m->dec_width, "W", "decoder hidden width", .lo = 1, .hi = 4096},
        {"--decoder-layers", CLI_INT, &m->dec_layers, "N", "decoder hidden layers", .lo = 1, .hi = 7},
        {"--decoder-groups", CLI_INT, &m->dec_groups, "G", "GroupNorm groups", .lo = 1, .hi = 4096},
        {"--dropout", CLI_DBL, &m->dropout, "P", "DiffusionNet MiniMLP dropout", .lo = 0, .hi = 0.99},
        CLI_HEADING("Data and files:"),
        {"--train", CLI_STR, &o.train_subjects, "IDS", "comma-separated subject ids overriding the\n"
         "manifest's train split (e.g. --train h01,h02,h03 --test h04)", .flags = 0},
        {"--val", CLI_STR, &o.val_subjects, "IDS", "the same for the val split", .flags = 0},
        {"--test", CLI_STR, &o.test_subjects, "IDS", "the same for the test split", .flags = 0},
        {"--val-every", CLI_INT, &o.val_every, "N", "validate every N epochs (0 = never); the best model\n"
         "is kept as MODEL.best.safetensors", .lo = 0, .hi = 1000000},
        {"--checkpoint-every", CLI_INT, &o.checkpoint_epochs, "N", "write MODEL and MODEL.state every N epochs",
         .lo = 0, .hi = 1000000},
        {"--checkpoint-steps", CLI_LONG, &o.checkpoint_steps, "N", "and every N steps (0 = off)",
         .lo = 0, .hi = 1000000000},
        {"--resume", CLI_FLAG, &o.resume, NULL, "continue exactly from MODEL.state (same options)", .set = 1},
        {"--cache", CLI_STR, &o.cache_dir, "DIR", "operator cache (\"\" = none)",
         .def = "$PANDAS_CACHE, $XDG_CACHE_HOME/pandas/ops or ~/.cache/pandas/ops"},
        {"--budget", CLI_LONG, &budget, "MB", "RAM for target meshes and operators; the rest is re-read",
         .lo = 0, .hi = 1099511627776.0},
        {0}};
    const cli_command c = {"train",
        "train --data DIR --out MODEL.safetensors [--epochs N | --steps N | --time S]\n"
        "                    [options]", description, t, NULL, outputs,
        "  pandas train --data hands/ --out hand.safetensors --width 32 --blocks 2 --k-eig 32 \\\n"
        "      --latent 32 --epochs 20\n"};
    int rc;
    if (!cli_parse(&c, argc, argv, &rc)) return rc;
    m->aggregation = (pn_aggregation)agg;
    m->loss = (pn_loss_kind)loss;
    o.seed = (uint64_t)seed;
    o.budget_bytes = (size_t)budget << 20;
    if (m->spectral_s > m->k_eig)
        return cli_usage_error("train", "--spectral-s %d exceeds --k-eig %d", m->spectral_s, m->k_eig);
    pn_train_result r;
    pn_set_threads((int)threads);
    if (pn_train(&o, &r) != PN_OK) return cli_fail();
    printf("trained %ld steps (%ld epochs) in %.1f s, %.2f samples/s\n", r.steps, r.epochs,
           r.seconds, r.samples_per_second);
    printf("mean training loss: first epoch %.6g, last epoch %.6g\n", r.first_loss, r.last_loss);
    if (isfinite(r.best_val_mse)) printf("best validation per-vertex MSE: %.6g\n", r.best_val_mse);
    printf("model: %s\n", o.out);
    return 0;
}
