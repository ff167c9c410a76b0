/* src/cli/cmd_train.c — `pandas train`: train a PaNDaS model on a dataset folder. */
#include "cli/cli.h"
#include "core/fileio.h"
#include "core/progress.h"
#include "train/dist.h"
#include "train/train.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

static const char description[] =
    "Trains the PaNDaS model on the (template, target) pairs of DIR's training subjects: every\n"
    "step takes --batch targets (of one subject, or mixed: --batch-mix), encodes each subject's\n"
    "template once, accumulates the gradients and makes one Adam update.  DIR is a dataset folder (templates/ + poses/ or\n"
    "expressions/, optional dataset.json; see `pandas info dataset`).  Operators of every mesh are\n"
    "built once and cached (--cache), so a restart does not recompute them.  Stopping: the first\n"
    "of --epochs / --steps / --time reached (--epochs 100 when none is given).  --recipe sets the\n"
    "optimisation (default: cosine from 3e-4; paper: the paper's exact settings, which the\n"
    "shipped models use); the options after it refine it (docs/model.md \"Training recipe\").\n";

static const char outputs[] =
    "  MODEL               safetensors: tensors named as the reference modules, configuration and\n"
    "                      provenance in __metadata__ (readable with Python's safetensors or numpy)\n"
    "  MODEL.best.safetensors   the best validation model\n"
    "  MODEL.state         training state for --resume\n"
    "  MODEL.log.jsonl     every step's losses and every validation\n"
    "  All are written atomically.  While it runs, MODEL.lock (flock, held by rank 0) makes a\n"
    "  second training with the same --out refuse to start; a lock file left by a killed run is\n"
    "  reused.\n";

static const char notes[] =
    "Threads: on a machine busy with other jobs, OpenMP's default wait (spin, then sleep) makes\n"
    "  --threads 2 many times slower than one thread; run --threads 1, or set\n"
    "  OMP_WAIT_POLICY=passive in the environment (docs/perf-log.md, \"Measured after issue 14\").\n"
    "Several processes (data-parallel, MPI; docs/train.md has a Slurm example):\n"
    "  mpirun -np N pandas train ... (or srun) runs N ranks of synchronous data-parallel\n"
    "  training: a step is N x --batch targets (--batch is per rank), each rank computes the\n"
    "  gradient of its share, one all-reduce sums them, and every rank makes the same Adam step.\n"
    "  N ranks x --batch B train exactly as one process with --batch N*B (to float round-off;\n"
    "  same data order, same dropout masks).  Rank 0 writes MODEL, MODEL.state, the log and the\n"
    "  progress; every rank needs DIR (and, best, a --cache folder they share).  --resume\n"
    "  needs the same N x --batch (any N that divides it) and says so otherwise.  Threads per\n"
    "  rank: --threads, else OMP_NUM_THREADS, else the node's CPUs over its ranks (or the CPUs\n"
    "  the rank is bound to, if fewer); give each rank its own cores (mpirun --map-by slot:PE=T\n"
    "  --bind-to core with T threads, or --bind-to none).  An error on one rank (a bad mesh, a\n"
    "  non-finite loss) ends every rank with that rank's message; a rank that dies ends the job\n"
    "  (mpirun names it); the last checkpoint written stays valid.  Without mpirun/srun the same\n"
    "  binary makes no MPI call (PANDAS_MPI=0 forces that, =1 forces MPI_Init).\n"
    "  2 ranks of 1 thread, 2 x 4 targets per step:\n"
    "    mpirun -np 2 --bind-to core pandas train --data hands/ --out hand.safetensors --batch 4\n";

/* Trains with o on this rank (MPI under a launcher); prints the result on rank 0.  Returns the
 * exit status. */
static int run_training(pn_train_options *o, int threads) {
    pn_train_result r;
    if (pn_dist_init(NULL, NULL) != PN_OK) return cli_fail();   /* MPI only under a launcher */
    const int rank = pn_dist_rank(), ranks = pn_dist_size();
    if (rank > 0) pn_progress_set_quiet(1);
    if (threads == 0 && !getenv("OMP_NUM_THREADS")) threads = pn_dist_default_threads();
    pn_set_threads(threads);
    pn_lock lock = {-1, NULL};   /* one training per --out at a time (core/fileio.h) */
    if (rank == 0 && pn_lock_acquire(&lock, o->out, "another `pandas train` writes this model") != PN_OK) {
        if (ranks > 1) {
            fprintf(stderr, "pandas: rank 0 of %d: %s\n", ranks, cli_error_message());
            fflush(stderr);
            pn_dist_abort(1);
        }
        int rc = cli_fail();
        pn_dist_finalize();
        return rc;
    }
    pn_status ts = pn_train(o, &r);
    pn_lock_release(&lock);
    if (ts != PN_OK) {
        if (ranks > 1) {   /* the other ranks may wait in a collective: end them all */
            fprintf(stderr, "pandas: rank %d of %d: %s\n", rank, ranks,
                    cli_error_message()[0] ? cli_error_message() : "failed");
            fflush(stderr);
            /* a failure rank 0 shares (e.g. its --resume state, broadcast) has its reason on
             * rank 0: the others wait a moment so that their abort does not kill rank 0 before
             * it has printed it */
            if (rank > 0) nanosleep(&(struct timespec){2, 0}, NULL);
            pn_dist_abort(1);
        }
        int rc = cli_fail();
        pn_dist_finalize();
        return rc;
    }
    pn_dist_finalize();
    if (rank > 0) return 0;
    printf("trained %ld steps (%ld epochs) in %.1f s, %.2f samples/s\n", r.steps, r.epochs,
           r.seconds, r.samples_per_second);
    if (r.ranks > 1)
        printf("%d ranks; gradient all-reduce %.3f s in all (%.1f%% of the run, waits included)\n",
               r.ranks, r.allreduce_seconds,
               r.seconds > 0 ? 100 * r.allreduce_seconds / r.seconds : 0.0);
    printf("training targets in RAM: %d of %d (%.1f MiB, --budget %.0f MiB); %ld re-read from disk "
           "while training\n", r.pairs_in_ram, r.n_pairs, r.bytes_in_ram / 1048576.0,
           o->budget_bytes / 1048576.0, r.target_reads);
    printf("mean training loss: first epoch %.6g, last epoch %.6g\n", r.first_loss, r.last_loss);
    if (isfinite(r.best_val_mse)) printf("best validation per-vertex MSE: %.6g\n", r.best_val_mse);
    if (r.stopped_early) printf("stopped early: %d validations without a new best\n", o->patience);
    printf("model: %s\n", o->out);
    return 0;
}

/* Applies --recipe then --config (before the table, so that the other options refine them); 1,
 * or 0 after a usage error. */
static int apply_config(pn_train_options *o, int argc, char **argv) {
    const char *rc = cli_peek(argc, argv, "--recipe");
    if (pn_train_recipe_apply(o, rc ? rc : "default") != PN_OK)
        return cli_usage_error("train", "--recipe: '%s' is not default or paper", rc), 0;
    const char *c = cli_peek(argc, argv, "--config");
    if (!c || !strcmp(c, "paper")) return 1;
    if (strcmp(c, "reference-code"))
        return cli_usage_error("train", "--config: '%s' is not paper or reference-code", c), 0;
    o->model = pn_model_config_reference_code();
    o->adamw = 1;
    o->weight_decay = 1e-4;
    return 1;
}

/* The command line's values that are not pn_train_options fields as such (enums read as int,
 * sizes in MB, the flags of the command only). */
typedef struct train_cli_vars {
    int config, agg, loss, features, encoder, decoder, recipe, schedule, mix, threads, force;
    long seed, budget;
} train_cli_vars;

/* The first half of `pandas train`'s option table into t from n; returns the new count. */
static int train_options_first(cli_option *t, int n, pn_train_options *o, train_cli_vars *v) {
    pn_model_config *m = &o->model;
    (void)m;
    t[n++] = (cli_option){"--data", CLI_STR, &o->data_dir, "DIR", "dataset folder", .flags = CLI_REQ};
    t[n++] = (cli_option){"--out", CLI_STR, &o->out, "MODEL", "model file (.safetensors); see Outputs", .flags = CLI_REQ};
    t[n++] = (cli_option)CLI_HEADING("Stopping (the first reached):");
    t[n++] = (cli_option){"--epochs", CLI_LONG, &o->epochs, "N", "epochs in all (a resumed run counts the epochs done)",
             .lo = 1, .hi = 100000000, .def = "100 when no --steps/--time"};
    t[n++] = (cli_option){"--steps", CLI_LONG, &o->steps, "N", "steps in all", .lo = 1, .hi = 1000000000, .def = "no limit"};
    t[n++] = (cli_option){"--time", CLI_DBL, &o->time_limit, "S", "seconds of this run", .lo = 0.001, .hi = 1e9, .def = "no limit"};
    t[n++] = (cli_option)CLI_HEADING("Optimisation (--recipe first; the others refine it):");
    t[n++] = (cli_option){"--recipe", CLI_ENUM, &v->recipe, NULL, "default (the default): lr 3e-4, 200 warm-up\n"
             "steps, cosine decay to 1 %, --batch 1, --clip 1 (best in a 200-step\n"
             "ablation); paper: Adam, lr 1e-4 constant, --batch 1, no clipping\n"
             "(the shipped models' recipe: better on held-out people at real\n"
             "budgets, docs/model.md).  Neither sets the length: 100 epochs\n"
             "unless --epochs/--steps/--time (the paper trains 1000 epochs)", .choices = "default|paper", .flags = CLI_NODEF};
    t[n++] = (cli_option){"--lr", CLI_DBL, &o->lr, "X", "peak learning rate", .lo = 1e-12, .hi = 10};
    t[n++] = (cli_option){"--schedule", CLI_ENUM, &v->schedule, NULL, "learning rate after the warm-up: constant;\n"
             "cosine decay to --lr-min x --lr over --steps (or --epochs x\n"
             "steps per epoch; with --time alone there is no horizon and\n"
             "the lr stays at --lr); or x --lr-gamma every --lr-step steps",
             .choices = "constant|cosine|step"};
    t[n++] = (cli_option){"--warmup", CLI_LONG, &o->warmup_steps, "N", "linear warm-up over the first N steps (0 = none)",
             .lo = 0, .hi = 1000000000};
    t[n++] = (cli_option){"--lr-min", CLI_DBL, &o->lr_min, "F", "cosine: the final lr as a fraction of --lr", .lo = 0, .hi = 1};
    t[n++] = (cli_option){"--lr-step", CLI_LONG, &o->lr_step_every, "N", "step schedule: decay every N steps", .lo = 1,
             .hi = 1000000000, .def = "none; needed by --schedule step"};
    t[n++] = (cli_option){"--lr-gamma", CLI_DBL, &o->lr_gamma, "G", "step schedule: decay factor", .lo = 1e-6, .hi = 1};
    t[n++] = (cli_option){"--batch", CLI_INT, &o->batch, "B", "targets per step, per rank under MPI", .lo = 1, .hi = 4096};
    t[n++] = (cli_option){"--batch-mix", CLI_ENUM, &v->mix, NULL, "subject: a step's targets are of one subject\n"
             "(the paper); mixed: all pairs shuffled together (one\n"
             "template encoding per subject in a step)",
             .choices = "subject|mixed"};
    t[n++] = (cli_option){"--optimizer", CLI_ENUM, &o->adamw, NULL, "adam (the paper) or adamw (the reference code)",
             .choices = "adam|adamw"};
    t[n++] = (cli_option){"--weight-decay", CLI_DBL, &o->weight_decay, "W", "(the reference code: 1e-4 with adamw)",
             .lo = 0, .hi = 10};
    t[n++] = (cli_option){"--clip", CLI_DBL, &o->clip, "X", "clip the gradient norm at X (0 = off)", .lo = 0, .hi = 1e12};
    t[n++] = (cli_option){"--loss-scale", CLI_DBL, &o->loss_scale, "S",
             "the optimiser sees S x the loss (the gradient x S,\n"
             "before --clip): Adam's eps 1e-8 damps the steps of a set that moves\n"
             "by millimetres; S ~ 1 / the identity MSE of the training pairs\n"
             "(`pandas eval` prints it) puts the loss at O(1) (faces: 1e5)",
             .lo = 1e-12, .hi = 1e12};
    t[n++] = (cli_option){"--patience", CLI_INT, &o->patience, "N", "stop after N validations in a row without a new best\n"
             "(0 = never); the best model is MODEL.best.safetensors", .lo = 0, .hi = 1000000};
    t[n++] = (cli_option)CLI_HEADING("Augmentation (off by default; docs/model.md \"Training recipe\"):");
    t[n++] = (cli_option){"--aug-rotate", CLI_DBL, &o->aug_rotate_deg, "DEG", "rotate the encoder inputs of a\n"
             "step's template and targets together by up to DEG degrees\n"
             "about a random axis", .lo = 0, .hi = 180};
    t[n++] = (cli_option){"--aug-scale", CLI_DBL, &o->aug_scale, "A", "and scale them by a factor in [1-A, 1+A]",
             .lo = 0, .hi = 0.49};
    t[n++] = (cli_option){"--blend", CLI_DBL, &o->blend_prob, "P", "with probability P a target becomes\n"
             "(1-t) Y_a + t Y_b, b another pose of its subject, t ~ U(0,1)\n"
             "(one eigensolve per blended target)",
             .lo = 0, .hi = 1};
    t[n++] = (cli_option){"--identity", CLI_DBL, &o->identity_prob, "P", "with probability P a target is replaced\n"
             "by its subject's template (Y = X, code 0): the zero code learns\n"
             "to return X, as deform of X into itself should", .lo = 0, .hi = 1};
    t[n++] = (cli_option){"--blend-rest", CLI_DBL, &o->blend_rest_prob, "P", "with probability P a target becomes\n"
             "(1-t) Y + t X, X its template, t ~ U(0,1): small motions and\n"
             "in-between frames (one eigensolve per such target)", .lo = 0, .hi = 1};
    t[n++] = (cli_option){"--seed", CLI_LONG, &v->seed, "S", "initialisation, batch order and dropout", .lo = 0, .hi = 2147483647};
    t[n++] = (cli_option){"--threads", CLI_INT, &v->threads, "T", "OpenMP/OpenBLAS threads (per rank under MPI)", .lo = 1,
             .hi = 1024, .def = "OMP_NUM_THREADS, else the CPUs over the node's ranks"};
    t[n++] = (cli_option)CLI_HEADING("Model (recorded in the checkpoint; --resume needs the same):");
    t[n++] = (cli_option){"--config", CLI_ENUM, &v->config, NULL, "start from the paper's settings or the public code's (xyz\n"
             "input, mean aggregation, per-coordinate MSE, no normal loss, AdamW)",
             .choices = "paper|reference-code", .def = "paper"};
    return n;
}

/* The second half of the table. */
static int train_options_second(cli_option *t, int n, pn_train_options *o, train_cli_vars *v) {
    pn_model_config *m = &o->model;
    (void)m;
    t[n++] = (cli_option){"--width", CLI_INT, &m->width, "C", "DiffusionNet width", .lo = 1, .hi = 4096};
    t[n++] = (cli_option){"--blocks", CLI_INT, &m->n_block, "N", "DiffusionNet blocks", .lo = 1, .hi = 16};
    t[n++] = (cli_option){"--k-eig", CLI_INT, &m->k_eig, "K", "eigenpairs per mesh", .lo = 1, .hi = 4096};
    t[n++] = (cli_option){"--latent", CLI_INT, &m->latent, "L", "l = r", .lo = 1, .hi = 4096};
    t[n++] = (cli_option){"--aggregation", CLI_ENUM, &v->agg, NULL, "global code: the paper's spectral projection on the\n"
             "first --spectral-s eigenvectors, or the mass-weighted mean", .choices = "spectral|mean"};
    t[n++] = (cli_option){"--spectral-s", CLI_INT, &m->spectral_s, "S", "eigenvectors of the spectral aggregation",
             .lo = 1, .hi = 4096};
    t[n++] = (cli_option){"--input", CLI_ENUM, &m->input_normals, NULL, "encoder input", .choices = "xyz|xyz+normals"};
    t[n++] = (cli_option){"--normal-loss", CLI_DBL, &m->normal_loss, "W", "weight of the normal loss (0 = off)", .lo = 0, .hi = 1e6};
    t[n++] = (cli_option){"--loss", CLI_ENUM, &v->loss, NULL, "reconstruction loss: per-vertex (paper) or per-coordinate",
             .choices = "mse-vertex|mse-coord"};
    t[n++] = (cli_option){"--decoder-width", CLI_INT, &m->dec_width, "W", "decoder hidden width", .lo = 1, .hi = 4096};
    t[n++] = (cli_option){"--decoder-layers", CLI_INT, &m->dec_layers, "N", "decoder hidden layers", .lo = 1, .hi = 7};
    t[n++] = (cli_option){"--decoder-groups", CLI_INT, &m->dec_groups, "G", "GroupNorm groups", .lo = 1, .hi = 4096};
    t[n++] = (cli_option){"--dropout", CLI_DBL, &m->dropout, "P", "DiffusionNet MiniMLP dropout", .lo = 0, .hi = 0.99};
    t[n++] = (cli_option)CLI_HEADING("Ablation variants (docs/model.md \"Variants\"):");
    t[n++] = (cli_option){"--features", CLI_ENUM, &v->features, NULL, "decoder's per-face input: the learned feature field\n"
             "F(X) (paper) or fixed face centroid, normal and area of X (the global-code NJF-style\n"
             "baseline; latent >= 7)", .choices = "learned|geometry"};
    t[n++] = (cli_option){"--encoder", CLI_ENUM, &v->encoder, NULL, "encoders F and Enc_D: DiffusionNet (paper), or the same\n"
             "network without diffusion and gradient features (per-vertex MLP)",
             .choices = "diffusionnet|mlp"};
    t[n++] = (cli_option){"--decoder", CLI_ENUM, &v->decoder, NULL, "Jacobians + Poisson solve (paper), or each face's corner\n"
             "displacements averaged at the vertices (sets --normal-loss 0 unless given),\n"
             "or Jacobians from a DiffusionNet on X + Poisson (its width and blocks:\n"
             "--decoder-width, --decoder-layers)",
             .choices = "jacobians|displacements|diffusionnet"};
    t[n++] = (cli_option){"--zero-code", CLI_ENUM, &m->zero_exact, NULL, "learned: J = I + D(f, z) (the paper); exact:\n"
             "J = I + D(f, z) - D(f, 0), so the zero code is the identity by\n"
             "construction (X -> X returns X; the Jacobian decoder only)",
             .choices = "learned|exact"};
    t[n++] = (cli_option){"--arap-loss", CLI_DBL, &m->arap_loss, "W", "weight of the ARAP term on the Jacobians (0 = off)",
             .lo = 0, .hi = 1e6};
    t[n++] = (cli_option){"--code-scale", CLI_DBL, &m->code_scale, "G", "the code is z = G (Enc_D(Y) - Enc_D(X)) (1: the paper);\n"
             "for sets whose motions are millimetres (faces) the learned codes stay\n"
             "10-100x smaller than on hands, and G > 1 gives them their size from the start",
             .lo = 1e-6, .hi = 1e6};
    t[n++] = (cli_option)CLI_HEADING("Data and files:");
    t[n++] = (cli_option){"--train", CLI_STR, &o->train_subjects, "IDS", "comma-separated subject ids overriding the\n"
             "manifest's train split (e.g. --train h01,h02,h03 --test h04)", .flags = 0};
    t[n++] = (cli_option){"--val", CLI_STR, &o->val_subjects, "IDS", "the same for the val split", .flags = 0};
    t[n++] = (cli_option){"--test", CLI_STR, &o->test_subjects, "IDS", "the same for the test split", .flags = 0};
    t[n++] = (cli_option){"--val-every", CLI_INT, &o->val_every, "N", "validate every N epochs (0 = never); the best model\n"
             "is kept as MODEL.best.safetensors", .lo = 0, .hi = 1000000};
    t[n++] = (cli_option){"--checkpoint-every", CLI_INT, &o->checkpoint_epochs, "N", "write MODEL and MODEL.state every N epochs",
             .lo = 0, .hi = 1000000};
    t[n++] = (cli_option){"--checkpoint-steps", CLI_LONG, &o->checkpoint_steps, "N", "and every N steps (0 = off)",
             .lo = 0, .hi = 1000000000};
    t[n++] = (cli_option){"--resume", CLI_FLAG, &o->resume, NULL, "continue exactly from MODEL.state (same options)", .set = 1};
    t[n++] = (cli_option){"--force", CLI_FLAG, &v->force, NULL, "replace an existing MODEL (without it, and without\n"
             "--resume, an existing MODEL is refused)", .set = 1};
    t[n++] = (cli_option){"--cache", CLI_STR, &o->cache_dir, "DIR", "operator cache (\"\" = none)",
             .def = "$PANDAS_CACHE, $XDG_CACHE_HOME/pandas/ops or ~/.cache/pandas/ops"};
    t[n++] = (cli_option){"--budget", CLI_LONG, &v->budget, "MB", "RAM for target meshes and operators; the rest is re-read",
             .lo = 0, .hi = 1099511627776.0};
    return n;
}

int pn_cmd_train(int argc, char **argv) {
    pn_train_options o;
    pn_train_options_default(&o);
    if (!apply_config(&o, argc, argv)) return 2;
    pn_model_config *m = &o.model;
    train_cli_vars v = {.agg = (int)m->aggregation, .loss = (int)m->loss,
                        .features = (int)m->features, .encoder = (int)m->encoder,
                        .decoder = (int)m->decoder, .schedule = o.lr_schedule, .mix = o.batch_mix,
                        .seed = (long)o.seed, .budget = (long)(o.budget_bytes >> 20),
                        .threads = 0 /* 0: leave OpenMP/OpenBLAS as they are */};
    if (!cli_peek(argc, argv, "--epochs") && !cli_peek(argc, argv, "--steps") &&
        !cli_peek(argc, argv, "--time"))
        o.epochs = 100;
    cli_option t[96];
    int n = train_options_second(t, train_options_first(t, 0, &o, &v), &o, &v);
    PN_ASSERT(n < 96);
    t[n] = (cli_option){0};
    const cli_command c = {"train",
        "train --data DIR --out MODEL.safetensors [--epochs N | --steps N | --time S]\n"
        "                    [options]", description, t, notes, outputs,
        "  pandas train --data hands/ --out hand.safetensors --width 32 --blocks 2 --k-eig 32 \\\n"
        "      --latent 32 --epochs 20\n"};
    int rc;
    if (!cli_parse(&c, argc, argv, &rc)) return rc;
    (void)v.recipe;   /* applied by apply_config */
    o.lr_schedule = v.schedule;
    o.batch_mix = v.mix;
    struct stat st;
    if (!o.resume && !v.force && stat(o.out, &st) == 0)
        return cli_usage_error("train", "--out %s exists: give --resume to continue its training "
                               "or --force to replace it", o.out);
    if (o.resume && v.force)
        return cli_usage_error("train", "--resume and --force exclude each other");
    if (o.lr_schedule == PN_LR_STEP && o.lr_step_every <= 0)
        return cli_usage_error("train", "--schedule step needs --lr-step N");
    if (o.patience > 0 && o.val_every == 0)
        return cli_usage_error("train", "--patience needs validation (--val-every >= 1)");
    m->aggregation = (pn_aggregation)v.agg;
    m->loss = (pn_loss_kind)v.loss;
    m->features = (pn_features_kind)v.features;
    m->encoder = (pn_encoder_kind)v.encoder;
    m->decoder = (pn_decoder_kind)v.decoder;
    if (m->decoder == PN_DECODER_DISPLACEMENTS && !cli_peek(argc, argv, "--normal-loss"))
        m->normal_loss = 0;
    o.seed = (uint64_t)v.seed;
    o.budget_bytes = (size_t)v.budget << 20;
    if (m->spectral_s > m->k_eig)
        return cli_usage_error("train", "--spectral-s %d exceeds --k-eig %d", m->spectral_s, m->k_eig);
    return run_training(&o, v.threads);
}
