/* src/train/evaluate.h — reconstruction error of a model on a dataset split (`pandas eval`).
 *
 * Every target of the chosen split is reconstructed from its subject's template in eval mode
 * (full deformation, no dropout) and compared with the true pose, both centred per connected
 * component (squared mesh units):
 *   mse_vertex  (1/n) sum_i |y^_i - y_i|^2          (the paper's L^rec)
 *   mse_coord   (1/3n) sum_i |y^_i - y_i|^2         (the reference code's)
 *   hausdorff   max of the two directed maxima of nearest-vertex distances (not squared)
 *   chamfer     sum of the two mean squared nearest-vertex distances
 * and the identity baseline y^ = X measured the same way (identity_mse_*).  With residual set,
 * y^ = X + D(f, z) - D(f, 0), all three centred per component (the decode of `deform
 * --residual`).  Beside them, the errors a user sees (issue 26): the prediction placed as `pandas
 * deform` places it (each component's centroid at X's: the default --anchor centroid) against
 * the true pose in its own position, nothing centred:
 *   mse_vertex_placed           (1/n) sum_i |y^_i + t_c(i) - y_i|^2, t_c = mean_c X - mean_c y^
 *   identity_mse_vertex_placed  (1/n) sum_i |x_i - y_i|^2
 * Since both y^ - mean y^ and y - mean y sum to zero on a component, mse_vertex_placed =
 * mse_vertex + (1/n) sum_c n_c |mean_c X - mean_c Y|^2: the centroid offset of the true pose is
 * added to the model and to the identity alike.
 *
 * Pose families (pn_pose_family, from the pose name = the target's name after "<subject>_"):
 *   sequence  ground-truth intermediate frames "<base>-t<digits>" (e.g. fist-t050), the frames
 *             the dataset scan turns into sequences;
 *   part      single-part (localized) poses: "*-flex" (one finger, mh_hand) and "*only"
 *             (-armsonly, -legsonly, -larmonly, -rarmonly: mh_body);
 *   random    "rnd<digits>" (the random poses of mh_hand_xl / mh_body_xl);
 *   public    every other name (the named poses shared by all subjects).
 */
#ifndef PN_TRAIN_EVALUATE_H
#define PN_TRAIN_EVALUATE_H

#include "data/dataset.h"
#include "model/model.h"

typedef struct pn_eval_options {
    const char *data_dir;       /* dataset folder */
    pn_split    split;          /* PN_SPLIT_TEST (default), _TRAIN, _VAL or _ALL */
    const char *subjects[3];    /* --train/--val/--test overrides (pn_dataset_override_splits) */
    const char *poses;          /* fnmatch(3) pattern on the pose name (the target's name after
                                 * "<subject>_"), e.g. "rnd*"; NULL = every target */
    const char *cache_dir;      /* operator cache (NULL = default, "" = none) */
    int         residual;       /* 0: plain decode y^ = D(f, z) (the paper's reconstruction);
                                 * 1: residual y^ = X + D(f, z) - D(f, 0) (the editing
                                 * commands' default; X -> X returns X exactly) */
} pn_eval_options;

void pn_eval_options_default(pn_eval_options *o);

typedef enum pn_pose_family {
    PN_FAMILY_PUBLIC = 0, PN_FAMILY_RANDOM, PN_FAMILY_PART, PN_FAMILY_SEQUENCE, PN_FAMILY_COUNT
} pn_pose_family;

/* The family of a pose name (see above); "public", "random", "part", "sequence". */
pn_pose_family pn_pose_family_of(const char *pose);
const char *pn_pose_family_name(pn_pose_family f);

typedef struct pn_eval_row {
    char   *name;               /* the target's sample name (owned by the report) */
    int     subject;            /* index into the dataset's subjects */
    int     family;             /* pn_pose_family of the pose name */
    double  mse_vertex, mse_coord, identity_mse_vertex, identity_mse_coord;
    double  hausdorff, chamfer;
    double  mse_vertex_placed, identity_mse_vertex_placed;   /* placed as deform, see above */
} pn_eval_row;

typedef struct pn_eval_report {
    int          n;             /* rows */
    pn_eval_row *rows;          /* n, in dataset order */
    pn_eval_row  mean;          /* means over the rows (name NULL, subject -1) */
    pn_eval_row  family_mean[PN_FAMILY_COUNT];   /* means over each family's rows */
    int          family_n[PN_FAMILY_COUNT];      /* rows per family (0: mean all zero) */
    char       **subject_ids;   /* n_subjects ids (owned), to name rows[i].subject */
    int          n_subjects;
} pn_eval_report;

/* Evaluates M on the split (see above).  The report is owned by the caller
 * (pn_eval_report_free).  Errors: the dataset, a mesh or its operators (message names the file),
 * an unknown subject id in the overrides, PN_ERR_NOMEM.  A split or pattern that selects no
 * target is not an error: r->n = 0. */
pn_status pn_evaluate(pn_model *M, const pn_eval_options *o, pn_eval_report *r);
void pn_eval_report_free(pn_eval_report *r);

#endif
