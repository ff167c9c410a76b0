/* src/train/experiment_impl.h — what the experiment's runner (experiment.c) shares with its
 * evaluation (experiment_eval.c: the test items and the metrics of every method on them), its
 * report tables (experiment_report.c: report.md, report.json) and its figures
 * (experiment_figures.c); internal to src/train, not part of experiment.h.
 */
#ifndef PN_TRAIN_EXPERIMENT_IMPL_H
#define PN_TRAIN_EXPERIMENT_IMPL_H

#include "train/experiment.h"
#include "data/dataset.h"
#include "model/model.h"

/* ---- evaluation items (experiment_eval.c) ---------------------------------------------------- */

typedef struct {
    char   *name;        /* "<subject>-<base>" */
    char   *tmpl;        /* template path */
    int     n;           /* frames */
    char  **file;        /* n frame paths (the template's path for t = 0 frames) */
    double *t;
} seq_item;

typedef struct {
    char *name;          /* GT target name */
    char *tmpl, *full, *gt, *mask;
} part_item;

typedef struct {
    char *tmpl, *target, *name;
} rec_item;

typedef struct {
    int        n_seq, n_part, n_rec;
    seq_item  *seq;
    part_item *part;
    rec_item  *rec;
    int        n_frames;  /* frames of all sequences together */
} items;

/* Every test item of the dataset's test subjects: reconstruction targets, sequences, ground-truth
 * partial poses (experiment.h).  Free with pn_exp_items_free (also after a failure). */
pn_status pn_exp_items_collect(const pn_dataset *d, items *it);
void pn_exp_items_free(items *it);
/* 1 when p is a regular file. */
int pn_exp_file_exists(const char *p);

/* ---- results (experiment_eval.c) ------------------------------------------------------------- */

/* The metrics of one run (their report.json keys: experiment_report.c). */
enum { M_REC_MSE, M_REC_CD, M_REC_HD, M_REC_SD, M_INT_MSE, M_INT_CD, M_PART_IN, M_PART_OUT,
       M_PART_EDGE, M_PART_AREA, M_PART_NORMAL, M_STEPS, M_SECONDS,
       M_REC_PLACED, M_INT_PLACED,   /* the same MSEs not centred: placed as deform places them */
       M_N };

typedef struct {
    double  m[M_N];       /* NaN = not applicable */
    double *frame_mse;    /* n_frames (all sequences, in order) */
    double *frame_cd;
    double *seq_mse;      /* n_seq: mean over the intermediate frames */
    double *part_in;      /* n_part */
    double *rec_mse;      /* n_rec: MSE per vertex of every reconstruction target */
    double *fig_part;     /* figure: the first partial item's result (nv x 3), or NULL */
    double *fig_interp;   /* figure: the first sequence's middle frame (nv x 3), or NULL */
} result;

/* Sized for it, every metric NaN; free with pn_exp_result_free (also after a failure). */
pn_status pn_exp_result_init(result *r, const items *it);
void pn_exp_result_free(result *r);

/* ---- methods: a producer of the shapes of every item (experiment_eval.c) ----------------------
 * kind 0 identity, 1 linear, 2 ARAP, 3 a trained model (path). */
enum { METH_IDENTITY, METH_LINEAR, METH_ARAP, METH_MODEL };

typedef struct {
    const char *name, *what, *option;
    int         kind;      /* METH_* */
    int         n_runs;    /* seeds (1 for baselines) */
    result     *runs;
} method;

/* The metrics of method `kind` (model: the trained model file `model`) on the items, into r:
 * the sequences (interpolation), the partial poses, the reconstruction targets. */
pn_status pn_exp_eval_sequences(int kind, const char *model, const pn_experiment_options *o,
                                const items *it, result *r);
pn_status pn_exp_eval_partials(int kind, const char *model, const pn_experiment_options *o,
                               const items *it, result *r);
pn_status pn_exp_eval_recon_identity(const items *it, result *r);
pn_status pn_exp_eval_recon_model(const char *model, const pn_experiment_options *o,
                                  const items *it, result *r);

/* ---- the runner (experiment.c) -------------------------------------------------------------- */

/* The base model of every configuration (o->small: the small model). */
pn_model_config pn_exp_base_config(const pn_experiment_options *o);

/* ---- the report (experiment_report.c) and its figures (experiment_figures.c) ---------------- */

/* report.md / report.json at path (atomic) of the nm methods ms (baselines first), lr the
 * learning rate the configurations were trained with. */
pn_status pn_exp_write_report_md(const pn_experiment_options *o, const items *it,
                                 const method *ms, int nm, double lr, const char *path);
pn_status pn_exp_write_report_json(const pn_experiment_options *o, const items *it,
                                   const method *ms, int nm, double lr, const char *path);
/* PNG at path: the MSE per frame of the sequences (figure_interp); the true shape beside every
 * method's first-run result (which 1: fig_interp, 0: fig_part), coloured by the per-vertex
 * error (figure_heatmap; centred first when `centre`). */
pn_status pn_exp_figure_interp(const items *it, const method *ms, int nm, const char *path);
pn_status pn_exp_figure_heatmap(const char *tmpl, const char *truth, const method *ms, int nm,
                                int which, int centre, const char *path);

#endif
