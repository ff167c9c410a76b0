/* src/train/experiment.h — the paper's experiments by one call (`pandas experiment`): trains every
 * configuration under the same budget and seeds, evaluates each beside the baselines, and writes
 * a report (docs/experiments.md describes the protocol; docs/metrics.md every metric).
 *
 * Configurations (pn_experiment_config_names; each is `pandas train` options on a base model):
 *   ours           the paper's model (DiffusionNet features, spectral code, Jacobians + Poisson,
 *                  L_rec + normal loss)
 *   global-code    NJF-style: the same decoder and Poisson, decoder input = global code + fixed
 *                  per-face geometry of X (no learned feature field)       --features geometry
 *   mlp-encoder    encoders without spatial operators (per-vertex MLP)    --encoder mlp
 *   mean-agg       mean instead of spectral aggregation                    --aggregation mean
 *   displacements  decoder outputs vertex displacements (no Jacobians, no Poisson; L_rec only)
 *   decoder-diffusionnet  the decoder is a DiffusionNet on X (input [f, z] averaged at the
 *                  vertices, Jacobians at faces, Poisson)                  --decoder diffusionnet
 *   lrec-only      loss L_rec only                                         --normal-loss 0
 *   arap-term      L_rec + normal + ARAP term on the Jacobians             --arap-loss 1e-4
 * Baselines (no training): identity y = X; linear vertex interpolation (1 - t) X + t Y
 * (sequences); ARAP (geom/arap.h) for partial deformation, handles by the rule of docs/metrics.md.
 *
 * Experiments on the test subjects (the dataset's test split, or --test):
 *   reconstruction  every test target from its template (evaluate.h), per pose and averaged
 *   interpolation   every dataset sequence of a test subject: the latent interpolation from the
 *                   template to the last frame decoded at each frame's t, against the true frames
 *   partial         every ground-truth partial pose of a test subject (a target named
 *                   "<pose>-<part>only" beside "<pose>" and a mask named <part>; or
 *                   "<finger>-flex" beside "fist" with the mask <finger>), against
 *                   partial(X -> full pose, part mask)
 * Files under out_dir: report.md, report.json, figures/ (PNG), models/<config>-seed<k>-<hash> files (the
 * trained models; a model whose "<...>.done" file exists is reused: the hash covers the model
 * configuration, the data folder and its targets, the budget, the seed and the split).
 */
#ifndef PN_TRAIN_EXPERIMENT_H
#define PN_TRAIN_EXPERIMENT_H

#include "core/pn.h"

typedef struct pn_experiment_options {
    const char *data_dir;    /* dataset folder */
    const char *out_dir;     /* report folder (created) */
    long        steps;       /* training steps per configuration and seed (0 = no limit) */
    double      budget;      /* training seconds per configuration and seed (0 = no limit); at
                              * least one of steps / budget must be set */
    int         seeds;       /* seeds 0 .. seeds-1 (1) */
    const char *configs;     /* comma-separated configuration names (NULL = all) */
    const char *train_ids;   /* comma-separated subject ids (NULL = the dataset's splits) */
    const char *test_ids;
    int         small;       /* 1: the small model of `make demo` (width 32, 2 blocks, K 32,
                              * latent 32, decoder 64, dropout 0); 0: the paper's sizes */
    double      lr;          /* learning rate (1e-3 small, 1e-4 paper when 0) */
    int         batch;       /* targets per step (1) */
    const char *cache_dir;   /* operator cache (NULL = default) */
    const char *commit;      /* recorded in the report (NULL = "unknown") */
    int         figures;     /* 1: write figures/ */
    int         residual;    /* interpolation / partial decoding: 0 plain D(f, Z) (the paper's;
                              * default), 1 residual X + D(f, Z) - D(f, 0) (the editing default) */
    int         parent_frame; /* partial edits: 0 the paper's world frame (default), 1 the parent
                               * frame of edit/frame.h (the editing commands' default) */
} pn_experiment_options;

void pn_experiment_options_default(pn_experiment_options *o);

/* Comma-separated list of every configuration name, in report order. */
const char *pn_experiment_config_names(void);

/* Runs the experiment (see above).  Progress on stderr.  Errors name the file, configuration or
 * option: an unknown configuration name, no budget, a dataset or model problem. */
pn_status pn_experiment_run(const pn_experiment_options *o);

#endif
