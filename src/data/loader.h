/* src/data/loader.h — training pairs (template X, target Y) of one split, shuffled with a seed,
 * with the per-mesh operator bundles (geom/operators.h) from the on-disk cache.
 *
 * Pairs are (X of subject s, one target Y of s), docs/design.md §6.2; there is no cross-subject
 * pairing.  Pair i (dataset order) = the i-th target of the split's subjects in subject order.
 * Epoch e visits every pair once, in the order of a Fisher-Yates shuffle seeded by (seed, e) —
 * the order of epoch e does not depend on the epochs before it, so resuming at epoch e is exact.
 *
 * Memory.  Templates (and their bundles, which carry the Poisson factor) stay in RAM.  Targets
 * (mesh + bundle without the Poisson part, which only templates need) are kept in RAM as they are
 * first read while the running total stays within budget_bytes; the others are re-read (the
 * bundle from the cache file) every time they are visited.  budget 0 = re-read everything,
 * PN_LOADER_KEEP_ALL = keep everything.
 *
 * Shape legend: X, Y meshes of one subject (same nv, nf).
 */
#ifndef PN_DATA_LOADER_H
#define PN_DATA_LOADER_H

#include "core/rng.h"
#include "data/dataset.h"
#include "geom/operators.h"

#define PN_LOADER_KEEP_ALL ((size_t)-1)

typedef struct pn_loader_options {
    pn_split split;              /* PN_SPLIT_TRAIN (0, the default), VAL, TEST or ALL */
    int      shuffle;            /* 1: shuffle every epoch (seeded); 0: dataset order */
    uint64_t seed;
    size_t   budget_bytes;       /* RAM for cached targets; 0 = re-read every visit */
    int      with_operators;     /* 1: attach operator bundles to X and Y */
    const pn_operators_opts *ops_opts;  /* NULL = defaults (targets: poisson forced off) */
    const char *cache_dir;       /* NULL = pn_operators_cache_dir_default, "" = no disk cache */
} pn_loader_options;

/* One pair.  Pointers are borrowed from the loader: X and ops_X live until pn_loader_free; Y and
 * ops_Y until the next pn_loader_next/get call (or longer when cached). */
typedef struct pn_pair {
    int                 index;      /* pair index in dataset order */
    int                 subject;    /* index into d->subjects */
    int                 target;     /* index into that subject's targets */
    const char         *subject_id;
    const char         *name;       /* the target's sample name */
    const pn_mesh      *X, *Y;
    const pn_operators *ops_X, *ops_Y;   /* NULL unless with_operators */
} pn_pair;

typedef struct pn_loader_stats {
    long reads;          /* target meshes read from disk */
    long hits;           /* visits served from RAM */
    long ops_loaded;     /* bundles read from the cache */
    long ops_built;      /* bundles built (and written to the cache) */
    size_t bytes_cached; /* bytes of targets kept in RAM */
} pn_loader_stats;

typedef struct pn_loader {
    const pn_dataset *d;           /* borrowed; must outlive the loader */
    pn_loader_options opt;
    char    *cache_dir;            /* resolved (NULL = none) */
    int      n_pairs;
    int     *pair_subject, *pair_target;   /* n_pairs */
    int     *order;                /* n_pairs: this epoch's visiting order */
    int      pos, epoch;
    pn_mesh *X;                    /* n_subjects (nv = 0 for subjects outside the split) */
    pn_operators *ops_X;           /* n_subjects, when with_operators */
    pn_mesh *Yc;                   /* n_pairs cached targets (nv = 0 when not cached) */
    pn_operators *ops_Yc;          /* n_pairs, when with_operators */
    pn_mesh  Ycur;                 /* the current uncached target */
    pn_operators ops_Ycur;
    pn_loader_stats stats;
} pn_loader;

/* Reads the templates of the split's subjects (and builds/loads their bundles), lays out the
 * pairs, and starts epoch 0.  d is borrowed.  o NULL = defaults (train split, no shuffle, budget
 * 0, no operators).  Errors: a template that cannot be read (names the file), a split with no
 * pairs (PN_ERR_INVALID, "dataset has no targets in split val"), operator failures.  On failure
 * *L is zeroed.  Free with pn_loader_free. */
pn_status pn_loader_init(pn_loader *L, const pn_dataset *d, const pn_loader_options *o);
void pn_loader_free(pn_loader *L);

/* Starts epoch e: the visiting order of that epoch (shuffled when opt.shuffle). */
void pn_loader_epoch(pn_loader *L, int epoch);

/* The next pair of the epoch into *p; *has = 0 (p untouched) when the epoch is over.  Reads the
 * target (and its bundle) unless cached, and checks it is registered to its template (fails
 * naming the file otherwise). */
pn_status pn_loader_next(pn_loader *L, pn_pair *p, int *has);

/* Pair i in dataset order (0 <= i < n_pairs), same rules as pn_loader_next. */
pn_status pn_loader_get(pn_loader *L, int i, pn_pair *p);

/* Approximate heap bytes of a bundle (what the budget counts). */
size_t pn_loader_bundle_bytes(const pn_operators *op);

#endif
