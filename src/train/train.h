/* src/train/train.h — training a PaNDaS model on a dataset (reference-spec §6, DESIGN D5, D7).
 *
 * One step = B targets of ONE subject (its template X encoded once, gradients accumulated over
 * the targets, pn_model_step_*), then one Adam/AdamW update.  Epoch e visits every training pair
 * once: for each training subject its targets are shuffled and cut into batches of B (the last
 * may be smaller), and the batches of all subjects are shuffled; the order depends only on
 * (seed, e).  Dropout masks are keyed by (seed, step, subject) for the template's encoders and
 * (seed, step, pair) for each target (train.c, dropout_rng): they depend on neither the
 * scheduling nor the number of ranks.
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
    pn_model_config model;
    const char     *cache_dir;         /* operator cache (NULL = default, "" = none) */
    size_t          budget_bytes;      /* RAM for targets and their operators */
    const char     *train_subjects;    /* comma-separated subject ids overriding the splits */
    const char     *val_subjects;
    const char     *test_subjects;
} pn_train_options;

void pn_train_options_default(pn_train_options *o);

typedef struct pn_train_result {
    long   steps, epochs;          /* totals, resumed runs included */
    double seconds;                /* wall time of this run */
    double first_loss, last_loss;  /* mean training loss of the first and the last epoch run */
    double best_val_mse;           /* lowest validation per-vertex MSE (NaN if none) */
    double samples_per_second;     /* targets per second, all ranks together */
    int    ranks;                  /* data-parallel ranks (1 without MPI) */
    double allreduce_seconds;      /* time in the gradient all-reduce (waits included) */
} pn_train_result;

/* Trains (or resumes) as described above.  Progress goes to stderr (core/progress.h).  Errors
 * name the file, subject or option at fault. */
pn_status pn_train(const pn_train_options *o, pn_train_result *r);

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
