/* src/cli/cmd_train.c — `pandas train`: train a PaNDaS model on a dataset folder. */
#include "cli/cli.h"
#include "train/train.h"

#include <math.h>
#include <string.h>

static const char help[] =
    "usage: pandas train --data DIR --out MODEL.safetensors [--epochs N | --steps N | --time S]\n"
    "                    [options]\n"
    "\n"
    "Trains the PaNDaS model on the (template, target) pairs of DIR's training subjects: every\n"
    "step takes --batch targets (of one subject, or mixed: --batch-mix), encodes each subject's\n"
    "template once, accumulates the gradients and makes one Adam update.  DIR is a dataset folder (templates/ + poses/ or\n"
    "expressions/, optional dataset.json; see `pandas info dataset`).  Operators of every mesh are\n"
    "built once and cached (--cache), so a restart does not recompute them.\n"
    "\n"
    "Stopping (the first reached; default --epochs 100):\n"
    "  --epochs N          epochs in all (a resumed run counts the epochs already done)\n"
    "  --steps N           steps in all\n"
    "  --time S            seconds of this run\n"
    "Recipe (docs/model.md \"Training recipe\"; the other options refine it):\n"
    "  --recipe default|paper   default: the measured best for new people in new poses (lr 3e-4,\n"
    "                      cosine decay, 200 warm-up steps, --batch 1, --clip 1);\n"
    "                      paper: the paper's exact settings (lr 1e-4 constant, batch 1, no clip)\n"
    "  --schedule constant|cosine|step   learning-rate schedule after the warm-up\n"
    "  --warmup N          linear warm-up over the first N steps\n"
    "  --lr-min F          cosine: final lr as a fraction of --lr (0.01)\n"
    "  --lr-step N --lr-gamma G   step decay: lr x G every N steps (G 0.3)\n"
    "  --batch-mix subject|mixed   one subject per step (paper) or pairs of all subjects mixed\n"
    "  --patience N        stop after N validations without a new best (0 = off)\n"
    "  --aug-rotate DEG    augmentation: encoder inputs (xyz, normals) of source and target\n"
    "                      rotated together by a random angle <= DEG (0 = off)\n"
    "  --aug-scale A       and scaled by a factor in [1-A, 1+A] (0 = off)\n"
    "  --blend P           a target becomes a random blend of two poses of its subject with\n"
    "                      probability P (0 = off)\n"
    "Optimisation:\n"
    "  --lr X              learning rate (recipe: 3e-4 default, 1e-4 paper)\n"
    "  --batch B           targets per step (1)\n"
    "  --optimizer adam|adamw   (adam, the paper; the reference code uses adamw)\n"
    "  --weight-decay W    (0; the reference code: 1e-4 with adamw)\n"
    "  --clip X            clip the gradient norm at X (off)\n"
    "  --seed S            initialisation, batch order and dropout (0)\n"
    "  --threads T         OpenMP/OpenBLAS threads (default: OMP_NUM_THREADS or all cores)\n";
static const char help2[] =   /* two strings: C11 guarantees 4095 characters per literal */
    "Model (recorded in the checkpoint; --resume needs the same):\n"
    "  --config paper|reference-code   start from the paper's settings (default) or the public\n"
    "                      code's (xyz input, mean aggregation, per-coordinate MSE, no normal loss)\n"
    "  --width C           DiffusionNet width (128)      --blocks N       blocks (4)\n"
    "  --k-eig K           eigenpairs per mesh (64)      --latent L       l = r (64)\n"
    "  --aggregation spectral|mean   global code: the paper's spectral projection on the first\n"
    "                      --spectral-s eigenvectors (4), or the mass-weighted mean\n"
    "  --input xyz|xyz+normals       encoder input (xyz+normals)\n"
    "  --normal-loss W     weight of the normal loss (1e-5; 0 = off)\n"
    "  --loss mse-vertex|mse-coord   reconstruction loss: per-vertex (paper) or per-coordinate\n"
    "  --decoder-width W (128)  --decoder-layers N (4)  --decoder-groups G (4)  --dropout P (0.5)\n"
    "Data and files:\n"
    "  --train IDS --val IDS --test IDS   comma-separated subject ids overriding the splits of\n"
    "                      the manifest (e.g. --train h01,h02,h03 --test h04); without --train,\n"
    "                      every subject not in --val or --test trains\n"
    "  --val-every N       validate every N epochs (1; 0 = never); the best model is kept as\n"
    "                      MODEL.best.safetensors\n"
    "  --checkpoint-every N   write MODEL and MODEL.state every N epochs (1)\n"
    "  --checkpoint-steps N   and every N steps (off)\n"
    "  --resume            continue exactly from MODEL.state (same options)\n"
    "  --cache DIR         operator cache (default $PANDAS_CACHE, $XDG_CACHE_HOME/pandas/ops or\n"
    "                      ~/.cache/pandas/ops; \"\" = none)\n"
    "  --budget MB         RAM for target meshes and operators (2048); the rest is re-read\n"
    "\n"
    "Outputs: MODEL (safetensors: tensors named as the reference modules, configuration and\n"
    "provenance in __metadata__, readable with Python's safetensors or numpy), MODEL.best.safetensors,\n"
    "MODEL.state (training state for --resume), MODEL.log.jsonl (every step's losses and every\n"
    "validation).  All are written atomically.\n"
    "\n"
    "Example (a small model in a few minutes on 2 cores):\n"
    "  pandas train --data hands/ --out hand.safetensors --width 32 --blocks 2 --k-eig 32 \\\n"
    "      --latent 32 --epochs 20\n";

int pn_cmd_train(int argc, char **argv) {
    pn_train_options o;
    pn_train_options_default(&o);
    const char *cmd = argv[0], *v = NULL;
    int bad = 0, have_stop = 0;
    long x, threads = 0;
    double d;
    /* --recipe, then --config, so that the other options refine them */
    const char *recipe = "default";
    for (int i = 1; i < argc; i++)
        if (!strcmp(argv[i], "--recipe") && i + 1 < argc) recipe = argv[i + 1];
    if (pn_train_recipe_apply(&o, recipe) != PN_OK) return cli_usage_error(cmd, "--recipe: '%s' "
                                                                         "is not default or paper",
                                                                         recipe);
    for (int i = 1; i < argc; i++)
        if (!strcmp(argv[i], "--config") && i + 1 < argc) {
            if (!strcmp(argv[i + 1], "paper")) o.model = pn_model_config_default();
            else if (!strcmp(argv[i + 1], "reference-code")) {
                o.model = pn_model_config_reference_code();
                o.adamw = 1;
                o.weight_decay = 1e-4;
            } else return cli_usage_error(cmd, "--config: '%s' is not paper or reference-code",
                                          argv[i + 1]);
        }
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        if (cli_is_help(a)) { fputs(help, stdout); fputs(help2, stdout); return 0; }
#define INT_OPT(name, lo, hi, dst)                                                             \
    if (cli_opt(argc, argv, &i, name, &v, &bad)) {                                              \
        if (bad || !cli_parse_int(cmd, name, v, lo, hi, &x)) return 2;                         \
        dst = x;                                                                               \
        continue;                                                                              \
    }
#define DBL_OPT(name, lo, hi, dst)                                                             \
    if (cli_opt(argc, argv, &i, name, &v, &bad)) {                                              \
        if (bad || !cli_parse_double(cmd, name, v, lo, hi, &d)) return 2;                      \
        dst = d;                                                                               \
        continue;                                                                              \
    }
#define STR_OPT(name, dst)                                                                     \
    if (cli_opt(argc, argv, &i, name, &v, &bad)) {                                              \
        if (bad) return 2;                                                                     \
        dst = v;                                                                               \
        continue;                                                                              \
    }
        STR_OPT("--data", o.data_dir)
        STR_OPT("--out", o.out)
        if (!strcmp(a, "--epochs") || !strcmp(a, "--steps") || !strcmp(a, "--time")) have_stop = 1;
        INT_OPT("--epochs", 1, 100000000, o.epochs)
        INT_OPT("--steps", 1, 1000000000, o.steps)
        DBL_OPT("--time", 0.001, 1e9, o.time_limit)
        DBL_OPT("--lr", 1e-12, 10, o.lr)
        INT_OPT("--batch", 1, 4096, o.batch)
        INT_OPT("--seed", 0, 2147483647, o.seed)
        INT_OPT("--threads", 1, 1024, threads)
        INT_OPT("--val-every", 0, 1000000, o.val_every)
        INT_OPT("--checkpoint-every", 0, 1000000, o.checkpoint_epochs)
        INT_OPT("--checkpoint-steps", 0, 1000000000, o.checkpoint_steps)
        DBL_OPT("--weight-decay", 0, 10, o.weight_decay)
        DBL_OPT("--clip", 0, 1e12, o.clip)
        INT_OPT("--warmup", 0, 1000000000, o.warmup_steps)
        DBL_OPT("--lr-min", 0, 1, o.lr_min)
        INT_OPT("--lr-step", 1, 1000000000, o.lr_step_every)
        DBL_OPT("--lr-gamma", 1e-6, 1, o.lr_gamma)
        INT_OPT("--patience", 0, 1000000, o.patience)
        DBL_OPT("--aug-rotate", 0, 180, o.aug_rotate_deg)
        DBL_OPT("--aug-scale", 0, 0.49, o.aug_scale)
        DBL_OPT("--blend", 0, 1, o.blend_prob)
        INT_OPT("--width", 1, 4096, o.model.width)
        INT_OPT("--blocks", 1, 16, o.model.n_block)
        INT_OPT("--k-eig", 1, 4096, o.model.k_eig)
        INT_OPT("--latent", 1, 4096, o.model.latent)
        INT_OPT("--spectral-s", 1, 4096, o.model.spectral_s)
        INT_OPT("--decoder-width", 1, 4096, o.model.dec_width)
        INT_OPT("--decoder-layers", 1, 7, o.model.dec_layers)
        INT_OPT("--decoder-groups", 1, 4096, o.model.dec_groups)
        DBL_OPT("--dropout", 0, 0.99, o.model.dropout)
        DBL_OPT("--normal-loss", 0, 1e6, o.model.normal_loss)
        STR_OPT("--cache", o.cache_dir)
        STR_OPT("--train", o.train_subjects)
        STR_OPT("--val", o.val_subjects)
        STR_OPT("--test", o.test_subjects)
        if (cli_opt(argc, argv, &i, "--budget", &v, &bad)) {
            if (bad || !cli_parse_int(cmd, "--budget", v, 0, 1L << 40, &x)) return 2;
            o.budget_bytes = (size_t)x << 20;
            continue;
        }
        if (cli_opt(argc, argv, &i, "--config", &v, &bad)) continue;   /* handled above */
        if (cli_opt(argc, argv, &i, "--recipe", &v, &bad)) continue;   /* handled above */
        if (cli_opt(argc, argv, &i, "--schedule", &v, &bad)) {
            if (bad) return 2;
            if (!strcmp(v, "constant")) o.lr_schedule = PN_LR_CONSTANT;
            else if (!strcmp(v, "cosine")) o.lr_schedule = PN_LR_COSINE;
            else if (!strcmp(v, "step")) o.lr_schedule = PN_LR_STEP;
            else return cli_usage_error(cmd, "--schedule: '%s' is not constant, cosine or step", v);
            continue;
        }
        if (cli_opt(argc, argv, &i, "--batch-mix", &v, &bad)) {
            if (bad) return 2;
            if (!strcmp(v, "subject")) o.batch_mix = PN_BATCH_SUBJECT;
            else if (!strcmp(v, "mixed")) o.batch_mix = PN_BATCH_MIXED;
            else return cli_usage_error(cmd, "--batch-mix: '%s' is not subject or mixed", v);
            continue;
        }
        if (cli_opt(argc, argv, &i, "--aggregation", &v, &bad)) {
            if (bad) return 2;
            if (!strcmp(v, "spectral")) o.model.aggregation = PN_AGG_SPECTRAL;
            else if (!strcmp(v, "mean")) o.model.aggregation = PN_AGG_MEAN;
            else return cli_usage_error(cmd, "--aggregation: '%s' is not spectral or mean", v);
            continue;
        }
        if (cli_opt(argc, argv, &i, "--input", &v, &bad)) {
            if (bad) return 2;
            if (!strcmp(v, "xyz")) o.model.input_normals = 0;
            else if (!strcmp(v, "xyz+normals")) o.model.input_normals = 1;
            else return cli_usage_error(cmd, "--input: '%s' is not xyz or xyz+normals", v);
            continue;
        }
        if (cli_opt(argc, argv, &i, "--loss", &v, &bad)) {
            if (bad) return 2;
            if (!strcmp(v, "mse-vertex")) o.model.loss = PN_LOSS_MSE_VERTEX;
            else if (!strcmp(v, "mse-coord")) o.model.loss = PN_LOSS_MSE_COORD;
            else return cli_usage_error(cmd, "--loss: '%s' is not mse-vertex or mse-coord", v);
            continue;
        }
        if (cli_opt(argc, argv, &i, "--optimizer", &v, &bad)) {
            if (bad) return 2;
            if (!strcmp(v, "adam")) o.adamw = 0;
            else if (!strcmp(v, "adamw")) o.adamw = 1;
            else return cli_usage_error(cmd, "--optimizer: '%s' is not adam or adamw", v);
            continue;
        }
        if (!strcmp(a, "--resume")) { o.resume = 1; continue; }
#undef INT_OPT
#undef DBL_OPT
#undef STR_OPT
        return cli_usage_error(cmd, "unknown option '%s'", a);
    }
    if (!o.data_dir) return cli_usage_error(cmd, "--data DIR is required");
    if (!o.out) return cli_usage_error(cmd, "--out MODEL.safetensors is required");
    if (!have_stop) o.epochs = 100;
    if (o.lr_schedule == PN_LR_STEP && o.lr_step_every <= 0)
        return cli_usage_error(cmd, "--schedule step needs --lr-step N");
    if (o.model.spectral_s > o.model.k_eig)
        return cli_usage_error(cmd, "--spectral-s %d exceeds --k-eig %d", o.model.spectral_s,
                               o.model.k_eig);
    pn_train_result r;
    pn_set_threads((int)threads);
    if (pn_train(&o, &r) != PN_OK) return cli_fail();
    printf("trained %ld steps (%ld epochs) in %.1f s, %.2f samples/s\n", r.steps, r.epochs,
           r.seconds, r.samples_per_second);
    printf("mean training loss: first epoch %.6g, last epoch %.6g\n", r.first_loss, r.last_loss);
    if (isfinite(r.best_val_mse)) printf("best validation per-vertex MSE: %.6g\n", r.best_val_mse);
    if (r.stopped_early) printf("stopped early: %d validations without a new best\n", o.patience);
    printf("model: %s\n", o.out);
    return 0;
}
