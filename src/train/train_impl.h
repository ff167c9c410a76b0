/* src/train/train_impl.h — what the training loop (train.c) shares with the recipe and its
 * draws (train_recipe.c), the epoch plan (train_plan.c) and the state file (train_state.c);
 * internal to src/train, not part of train.h.
 */
#ifndef PN_TRAIN_IMPL_H
#define PN_TRAIN_IMPL_H

#include "train/train.h"
#include "data/loader.h"
#include "geom/operators.h"
#include "model/frame.h"
#include "nn/adam.h"

#include <stdio.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif
#define TRY_RET(expr) do { pn_status s_ = (expr); if (s_ != PN_OK) return s_; } while (0)

typedef pn_train_state train_state;

/* A 64-bit mix of two words (the keys of the plan's shuffle and of the random streams). */
static inline uint64_t mix64(uint64_t a, uint64_t b) {
    uint64_t x = a ^ (b + 0x9e3779b97f4a7c15ull + (a << 6) + (a >> 2));
    x ^= x >> 31; x *= 0x7fb5d329728ea185ull; x ^= x >> 27;
    return x;
}
/* The hash of n reals' bytes, continuing h (the state's and replicas' parameter checks). */
static inline uint64_t hash_reals(uint64_t h, const pn_real *x, long n) {
    return pn_hash64(h, x, (size_t)n * sizeof *x);
}

/* The plan of one epoch: pairs grouped by batch. */
typedef struct {
    int  n_batches;
    int *start, *len;   /* n_batches: a slice of `pairs` */
    int *pairs;         /* pair indices grouped by batch */
} epoch_plan;

/* A blended target (1-t) Y_a + t Y_b with its own operators (no Poisson factor, as the loader's
 * targets).  Y.V owned; Y.F borrowed from the subject's template (registered: the same faces),
 * which stays in RAM, whereas Y_a's may be the loader's re-read buffer that reading Y_b reuses. */
typedef struct {
    pn_mesh      Y;
    pn_operators op;
} blended_target;

typedef struct {
    const pn_train_options *o;
    pn_dataset      d;
    pn_loader       Ltr, Lval;
    int             have_val;
    pn_model        M;
    pn_model_ws     ws;
    pn_adam         A;
    pn_model_mesh  *mX;       /* per subject (train and val), built once */
    epoch_plan      plan;
    train_state     st;
    FILE           *log;
    char            state_path[4096], best_path[4096], log_path[4096];
    uint64_t        data_hash;
    double          last_epoch_loss;
    double          t0;       /* start of this run */
    pn_operators_opts ops_opts;
    int             rank, size;   /* data-parallel ranks (train/dist.h); 0 and 1 alone */
    int             Bg;           /* global batch: size x o->batch targets per step */
    pn_real        *gacc;         /* P: gradient accumulator of step_gradient (NULL until used) */
    const char     *who;          /* the subject or target a failing step names */
    double          grad_norm;    /* of the last step, before clipping (logged) */
    long            total_steps;  /* the lr schedule's horizon (0 = unknown) */
    long            reads_before; /* Ltr.stats.reads when training started */
    pn_real        *xsave;        /* xsave_n: a template's encoder input during augmentation */
    long            xsave_n;
    int           **subj_pairs;   /* n_subjects: each subject's training pairs (blending) */
    int            *subj_npairs;
    pn_model_frame  frame;        /* of the training templates, recorded in every checkpoint */
} trainer;
/* ---- the epoch plan (train_plan.c) ---- */
void pn_train_plan_free(epoch_plan *p);
/* *p = epoch `epoch`'s batches of B training pairs of L (mix: PN_BATCH_SUBJECT or _MIXED),
 * shuffled by (seed, epoch). */
pn_status pn_train_plan_epoch(epoch_plan *p, const pn_loader *L, int B, int mix, uint64_t seed,
                              long epoch);

/* ---- the state file (train_state.c) ---- */
pn_status pn_train_state_write(const char *path, const train_state *st, const pn_model *M,
                               const pn_adam *A, uint64_t seed, int gbatch, int ranks);
pn_status pn_train_state_read(const char *path, train_state *st, pn_model *M, pn_adam *A,
                              uint64_t seed, int gbatch, int ranks);

/* ---- the recipe's checks and draws (train_recipe.c) ---- */
pn_status pn_train_recipe_check(const pn_train_options *o);
/* Dropout stream of (seed, step, what), and the recipe's streams of (seed, step, tag, what):
 * tag 1 augmentation of a subject, 2 pose blend, 3 in-between, 4 identity pair of a pair. */
void pn_train_dropout_rng(pn_rng *r, uint64_t seed, long step, uint64_t what);
void pn_train_recipe_rng(pn_rng *r, uint64_t seed, long step, uint64_t tag, uint64_t what);
/* A rotation R (3 x 3) and scale of the augmentation; x (nv x C_in) transformed about c. */
void pn_train_draw_augmentation(const pn_train_options *o, pn_rng *r, double R[9], double *scale);
void pn_train_augment_input(pn_real *x, int nv, int C_in, const double R[9], double scale,
                            const double c[3]);
void pn_train_blended_free(blended_target *b);
/* *bt: pair's target blended (with another pose, or toward its template), or empty. */
pn_status pn_train_blended_target_draw(trainer *T, int pair, const pn_pair *pa,
                                       blended_target *bt);
/* 1 when pair's target is replaced by its template in this step. */
int pn_train_identity_target_drawn(const trainer *T, int pair);

#endif
