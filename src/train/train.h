/* src/train/train.h — training a PaNDaS model on a dataset (reference-spec §6, DESIGN D5, D7).
 *
 * The plan of an epoch is a list of steps, each a list of pair indices (the loader's pair
 * numbering), and depends only on (seed, epoch, batch composition):
 *   per-subject batches (PN_BATCH_SUBJECT, the paper's): for each training subject its targets
 *     are shuffled and cut into batches of B (the last may be smaller), and the batches of all
 *     subjects are shuffled;
 *   mixed batches (PN_BATCH_MIXED): all training pairs are shuffled and cut into batches of B, so
 *     one step mixes subjects and poses.
 * One step (pn_train_step_gradient) accumulates the gradient of (1/B) sum of the losses of its
 * pairs, grouped by subject (each subject's template encoded once per group), then clips the
 * gradient norm (--clip) and makes one Adam/AdamW update with the scheduled learning rate.
 * Dropout, augmentation and pose blending draw from one pn_rng seeded by seed and saved in the
 * training state.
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

#include "model/model.h"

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
    /* the recipe (docs/model.md "Training recipe"); the zeros here are the paper's settings */
    int             lr_schedule;       /* PN_LR_CONSTANT (paper), PN_LR_COSINE or PN_LR_STEP */
    long            warmup_steps;      /* linear warm-up from lr/warmup_steps to lr (0 = none) */
    double          lr_min;            /* cosine: final lr as a fraction of lr (0.01) */
    long            lr_step_every;     /* step decay: multiply lr by lr_gamma every N steps */
    double          lr_gamma;          /* step decay factor (0.3) */
    int             batch_mix;         /* PN_BATCH_SUBJECT (paper) or PN_BATCH_MIXED */
    int             patience;          /* stop after this many validations without a new best
                                        * validation MSE (0 = never; needs validation) */
    double          aug_rotate_deg;    /* augmentation: random rotation angle <= this (degrees)
                                        * about a uniformly random axis (0 = off) */
    double          aug_scale;         /* augmentation: scale factor in [1-a, 1+a] (0 = off) */
    double          blend_prob;        /* pose blending: probability that a target becomes
                                        * (1-t) Y_a + t Y_b with another pose b of its subject,
                                        * t ~ U(0,1) (0 = off) */
    pn_model_config model;
    const char     *cache_dir;         /* operator cache (NULL = default, "" = none) */
    size_t          budget_bytes;      /* RAM for targets and their operators */
    const char     *train_subjects;    /* comma-separated subject ids overriding the splits */
    const char     *val_subjects;
    const char     *test_subjects;
} pn_train_options;

enum { PN_LR_CONSTANT = 0, PN_LR_COSINE = 1, PN_LR_STEP = 2 };
enum { PN_BATCH_SUBJECT = 0, PN_BATCH_MIXED = 1 };

/* The paper's settings (lr 1e-4 constant, Adam, B = 1 per subject, no clipping, no
 * augmentation, dropout 0.5, paper model configuration). */
void pn_train_options_default(pn_train_options *o);

/* Sets the recipe fields of *o (optimisation, batch, schedule, regularisation, augmentation;
 * the model configuration, data and stopping fields are left alone) to a named recipe:
 *   "paper"    the paper's exact settings (pn_train_options_default's);
 *   "default"  the measured best on held-out subjects (docs/model.md "Training recipe").
 * PN_ERR_INVALID (message names the recipe) for another name. */
pn_status pn_train_recipe_apply(pn_train_options *o, const char *name);

/* The learning rate of step `step` (0-based) of a run of `total` steps (0 = unknown: the
 * cosine schedule then stays at lr after warm-up).  Pure; tested. */
double pn_train_lr_at(const pn_train_options *o, long step, long total);

typedef struct pn_train_result {
    long   steps, epochs;          /* totals, resumed runs included */
    double seconds;                /* wall time of this run */
    double first_loss, last_loss;  /* mean training loss of the first and the last epoch run */
    double best_val_mse;           /* lowest validation per-vertex MSE (NaN if none) */
    double samples_per_second;
    int    stopped_early;          /* 1 when --patience ended the run */
} pn_train_result;

/* Trains (or resumes) as described above.  Progress goes to stderr (core/progress.h).  Errors
 * name the file, subject or option at fault. */
pn_status pn_train(const pn_train_options *o, pn_train_result *r);

/* The gradient at the initial parameters (seed o->seed) of (1/n) sum of the losses of the n
 * listed training pairs (loader pair indices: the training split's targets in dataset order),
 * computed as one training step computes it (subject groups, o's augmentation and blending)
 * into grad (the model's parameter count; pass NULL to get it in *n_params) and the losses into
 * *l.  For tests and tools; builds the whole trainer (no file but OUT's log is written). */
pn_status pn_train_pairs_gradient(const pn_train_options *o, const int *pairs, int n,
                                  pn_real *grad, long *n_params, pn_model_losses *l);

#endif
