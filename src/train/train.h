/* src/train/train.h — training a PaNDaS model on a dataset (docs/design.md §6, D5, D7).
 *
 * The plan of epoch e is a list of steps, each a list of training pairs, and depends only on
 * (seed, e, batch composition):
 *   per-subject batches (PN_BATCH_SUBJECT, the paper's): for each training subject its targets
 *     are shuffled and cut into batches of B (the last may be smaller), and the batches of all
 *     subjects are shuffled;
 *   mixed batches (PN_BATCH_MIXED): all training pairs shuffled and cut into batches of B, so
 *     one step mixes subjects and poses.
 * A step accumulates the gradient of (1/B) sum of its pairs' losses, grouped by subject (each
 * subject's template X encoded once per group, pn_model_step_*), clips its norm (--clip), sets
 * the scheduled learning rate (pn_train_lr_at) and makes one Adam/AdamW update.  Every random
 * draw is keyed, not sequential (train.c): dropout by (seed, step, subject) for the template's
 * encoders and (seed, step, pair) for each target, the augmentation by (seed, step, subject),
 * the pose blending by (seed, step, pair).  They depend on neither the scheduling nor the
 * number of ranks.
 *
 * Data-parallel (docs/train.md): when the process was started by an MPI launcher and the caller
 * ran pn_dist_init (train/dist.h; `pandas train` does), N ranks train one model: o->batch is per
 * rank, the plan's batches hold N x batch targets and are cut into the ranks' contiguous shares,
 * one all-reduce sums the gradients before an Adam step identical on every rank.  N ranks x
 * batch B give the losses of one process with batch N B (to float round-off).  Rank 0 alone
 * writes the files below; validation is sharded.  Every rank must call pn_train with the same
 * options; an error on one rank returns on that rank only (the others wait in a collective), so
 * the caller then ends the job with pn_dist_abort.
 *
 * Files written, each atomically (temporary + rename):
 *   OUT                  the last model (safetensors, config and provenance in __metadata__)
 *   OUT minus ".safetensors" + ".best.safetensors"   the model with the lowest validation MSE
 *   OUT + ".state"       the training state (parameters, Adam moments, step, epoch, position in
 *                        the epoch, RNG, best validation): `--resume` continues from it EXACTLY
 *                        (bit-identical losses with one thread), and since it is one atomic file
 *                        a kill -9 at any moment leaves the previous complete state
 *   OUT + ".log.jsonl"   one JSON object per step {"step","epoch","subject","loss","rec",
 *                        "normal","mse_vertex","seconds"} and per validation {"val_mse",...}
 * The state and the model are written every `checkpoint_epochs` epochs, every `checkpoint_steps`
 * steps (0 = off) and at the end.  A non-finite loss or gradient stops training with an error
 * naming the subject and the target; the last good checkpoint stays and nothing is written.
 */
#ifndef PN_TRAIN_TRAIN_H
#define PN_TRAIN_TRAIN_H

#include "core/rng.h"
#include "model/model.h"
#include "nn/adam.h"

typedef struct pn_train_options {
    const char     *data_dir;          /* dataset folder (data/dataset.h layouts) */
    const char     *out;               /* model path (*.safetensors) */
    long            epochs;            /* stop after this many epochs (0 = no limit) */
    long            steps;             /* stop after this many steps in all (0 = no limit) */
    double          time_limit;        /* stop after this many seconds of this run (0 = none) */
    double          lr;                /* 1e-4 */
    int             batch;             /* targets per step (1) */
    uint64_t        seed;              /* initialisation, order and dropout (0) */
    int             val_every;         /* validate every N epochs (1; 0 = never) */
    int             checkpoint_epochs; /* 1 */
    long            checkpoint_steps;  /* 0 */
    int             resume;            /* continue from OUT.state */
    int             adamw;             /* 0: Adam (paper), 1: AdamW (reference code) */
    double          weight_decay;      /* 0 (Adam) ; the reference code uses AdamW with 1e-4 */
    double          clip;              /* gradient-norm clipping (0 = off) */
    double          loss_scale;        /* the optimiser sees s x the loss (1): Adam's eps (1e-8)
                                        * is not negligible beside the gradients of a set that
                                        * moves by millimetres (faces); s ~ 1 / the training
                                        * pairs' identity MSE puts them at O(1).  --clip applies
                                        * to the scaled gradient */
    /* the recipe (docs/model.md "Training recipe"); these defaults are the paper's settings */
    int             lr_schedule;       /* PN_LR_CONSTANT (paper), PN_LR_COSINE or PN_LR_STEP */
    long            warmup_steps;      /* linear warm-up from lr/warmup_steps to lr (0 = none) */
    double          lr_min;            /* cosine: final lr as a fraction of lr (0.01) */
    long            lr_step_every;     /* step decay: lr x lr_gamma every N steps */
    double          lr_gamma;          /* step decay factor (0.3) */
    int             batch_mix;         /* PN_BATCH_SUBJECT (paper) or PN_BATCH_MIXED */
    int             patience;          /* stop after this many validations in a row without a
                                        * new best validation MSE (0 = never; needs validation) */
    double          aug_rotate_deg;    /* augmentation: rotation angle uniform in [-a, a] degrees
                                        * about a uniformly random axis (0 = off) */
    double          aug_scale;         /* augmentation: scale uniform in [1-a, 1+a] (0 = off) */
    double          blend_prob;        /* pose blending: probability that a target becomes
                                        * (1-t) Y_a + t Y_b, b another training pose of its
                                        * subject, t ~ U(0,1) (0 = off) */
    double          identity_prob;     /* identity pairs: probability that a target is replaced
                                        * by its subject's template (Y = X, so z = 0 exactly:
                                        * the zero code learns to decode to X) (0 = off) */
    double          blend_rest_prob;   /* in-betweens: probability that a target becomes
                                        * (1-t) X + t Y, X its subject's template, t ~ U(0,1)
                                        * (small motions and interpolation frames; one
                                        * eigensolve per such target) (0 = off) */
    pn_model_config model;
    const char     *cache_dir;         /* operator cache (NULL = default, "" = none) */
    size_t          budget_bytes;      /* RAM for targets and their operators */
    const char     *train_subjects;    /* comma-separated subject ids overriding the splits */
    const char     *val_subjects;
    const char     *test_subjects;
} pn_train_options;

enum { PN_LR_CONSTANT = 0, PN_LR_COSINE = 1, PN_LR_STEP = 2 };
enum { PN_BATCH_SUBJECT = 0, PN_BATCH_MIXED = 1 };

/* The paper's settings: Adam, lr 1e-4 constant, one target per step, no clipping, no
 * augmentation, the paper's model configuration (dropout 0.5). */
void pn_train_options_default(pn_train_options *o);

/* Sets the recipe fields of *o (lr, schedule, warm-up, batch and its composition, optimiser,
 * weight decay, clipping, patience, augmentation, blending, dropout; data, model size and
 * stopping are left alone) to a named recipe:
 *   "paper"    the paper's exact settings (pn_train_options_default's);
 *   "default"  the measured best on held-out subjects (docs/model.md "Training recipe"):
 *              lr 3e-4, 200 warm-up steps, cosine decay to 1 %, one target per step, clip 1.
 * PN_ERR_INVALID (the message names it) for another name. */
pn_status pn_train_recipe_apply(pn_train_options *o, const char *name);

/* The learning rate of step `step` (0-based) of a run of `total` steps: warm-up lr (k+1)/W for
 * k < W, then constant, cosine lr (m + (1-m)(1 + cos(pi t))/2) with t = (k-W)/(total-W) (m =
 * lr_min; total 0 = unknown: lr), or step lr gamma^floor((k-W)/N).  Pure. */
double pn_train_lr_at(const pn_train_options *o, long step, long total);

typedef struct pn_train_result {
    long   steps, epochs;          /* totals, resumed runs included */
    double seconds;                /* wall time of this run */
    double first_loss, last_loss;  /* mean training loss of the first and the last epoch run */
    double best_val_mse;           /* lowest validation per-vertex MSE (NaN if none) */
    double samples_per_second;     /* targets per second, all ranks together */
    int    ranks;                  /* data-parallel ranks (1 without MPI) */
    double allreduce_seconds;      /* time in the gradient all-reduce (waits included) */
    int    stopped_early;          /* 1 when --patience ended the run */
    int    pairs_in_ram, n_pairs;  /* training targets kept in RAM, of all (the rest re-read) */
    size_t bytes_in_ram;           /* their bytes (meshes + operators), within budget_bytes */
    long   target_reads;           /* targets read from disk while training (re-reads) */
} pn_train_result;

/* Trains (or resumes) as described above.  Progress goes to stderr (core/progress.h).  Errors
 * name the file, subject or option at fault. */
pn_status pn_train(const pn_train_options *o, pn_train_result *r);

/* The gradient at the initial parameters (seed o->seed) of (1/n) sum of the losses of the n
 * listed training pairs (the training loader's pair numbering: the training split's targets in
 * dataset order), computed as one step of pn_train computes it at step `step` (subject groups,
 * o's augmentation and blending), into grad (the model's parameter count of reals; NULL to get
 * only *n_params) and the mean losses into *l.  For tests and tools: it builds the whole trainer
 * and writes OUT's log (empty). */
pn_status pn_train_pairs_gradient(const pn_train_options *o, const int *pairs, int n, long step,
                                  pn_real *grad, long *n_params, pn_model_losses *l);

/* Where a run stands, as OUT.state saves it. */
typedef struct pn_train_state {
    long     step, epoch, batch_pos;   /* next batch to run: batch_pos of epoch */
    pn_rng   rng;
    double   best_val;
    double   seconds;                  /* training wall time before this run */
} pn_train_state;

/* Parses a training state held in memory (d, n bytes; name in messages) for model M and its
 * optimiser A, laid out by the same options: on success M's parameters, A's moments and step
 * and *st take the saved values.  Errors: PN_ERR_FORMAT (not a state, other version, wrong size,
 * checksum mismatch), PN_ERR_INVALID (a model of another size or precision, another seed); M
 * and A are unspecified afterwards.  gbatch, ranks: this run's global batch (ranks x --batch)
 * and ranks; a state saved with another global batch is refused (PN_ERR_INVALID, the message
 * names both); gbatch <= 0 skips that check.  --resume reads OUT.state with it. */
pn_status pn_train_state_parse(pn_train_state *st, pn_model *M, pn_adam *A, uint64_t seed,
                               int gbatch, int ranks, const char *name, const unsigned char *d,
                               size_t n);

#endif
