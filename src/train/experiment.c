/* src/train/experiment.c — `pandas experiment`, the runner: configurations x seeds trained under
 * one budget (a finished run is reused by its hash), evaluated beside the baselines
 * (experiment_eval.c), written as report.md / report.json (experiment_report.c) and figures
 * (experiment_figures.c) (experiment.h).
 */
#include "train/experiment_impl.h"
#include "core/fileio.h"
#include "core/progress.h"
#include "model/model_io.h"
#include "train/train.h"

#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- configurations ------------------------------------------------------------------------- */

typedef struct {
    const char *name, *what, *option;
} config_def;

static const config_def configs[] = {
    {"ours", "the paper's model", ""},
    {"global-code", "global code + fixed face geometry (NJF-style)", "--features geometry"},
    {"mlp-encoder", "encoder MLP instead of DiffusionNet", "--encoder mlp"},
    {"mean-agg", "mean instead of spectral aggregation", "--aggregation mean"},
    {"displacements", "decoder outputs vertex displacements (no Poisson)",
     "--decoder displacements --normal-loss 0"},
    {"decoder-diffusionnet", "decoder DiffusionNet on X instead of the per-face MLP",
     "--decoder diffusionnet"},
    {"lrec-only", "loss L_rec only", "--normal-loss 0"},
    {"arap-term", "L_rec + normal + ARAP term", "--arap-loss 1e-4"},
};
#define N_CONFIGS ((int)(sizeof configs / sizeof configs[0]))

const char *pn_experiment_config_names(void) {
    return "ours,global-code,mlp-encoder,mean-agg,displacements,decoder-diffusionnet,lrec-only,"
           "arap-term";
}

pn_model_config pn_exp_base_config(const pn_experiment_options *o) {
    pn_model_config c = pn_model_config_default();
    if (o->small) {
        c.width = 32;
        c.n_block = 2;
        c.k_eig = 32;
        c.latent = 32;
        c.dec_width = 64;
        c.dropout = 0;
    }
    return c;
}

static pn_model_config config_of(const pn_experiment_options *o, int k) {
    pn_model_config c = pn_exp_base_config(o);
    const char *n = configs[k].name;
    if (!strcmp(n, "global-code")) c.features = PN_FEATURES_GEOMETRY;
    else if (!strcmp(n, "mlp-encoder")) c.encoder = PN_ENCODER_MLP;
    else if (!strcmp(n, "mean-agg")) c.aggregation = PN_AGG_MEAN;
    else if (!strcmp(n, "displacements")) { c.decoder = PN_DECODER_DISPLACEMENTS; c.normal_loss = 0; }
    else if (!strcmp(n, "decoder-diffusionnet")) c.decoder = PN_DECODER_DIFFUSIONNET;
    else if (!strcmp(n, "lrec-only")) c.normal_loss = 0;
    else if (!strcmp(n, "arap-term")) c.arap_loss = 1e-4;
    return c;
}

void pn_experiment_options_default(pn_experiment_options *o) {
    memset(o, 0, sizeof *o);
    o->seeds = 1;
    o->small = 1;
    o->batch = 1;
    o->figures = 1;
}

/* ---- training with reuse -------------------------------------------------------------------- */

static uint64_t fnv(uint64_t h, const char *s) {
    for (; *s; s++) { h ^= (unsigned char)*s; h *= 0x100000001b3ull; }
    h ^= 0xff;
    h *= 0x100000001b3ull;
    return h;
}

static uint64_t run_hash(const pn_experiment_options *o, const pn_model_config *c,
                         const pn_dataset *d, int seed, double lr) {
    uint64_t h = 0xcbf29ce484222325ull;
    pn_ckpt_meta meta = {0};
    /* keys added after the first reports are left out at their default value, so that models
     * trained before they existed keep their hash */
    if (pn_model_config_to_meta(c, &meta) == PN_OK)
        for (int i = 0; i < meta.n; i++) {
            if (!strcmp(meta.key[i], "config.encoder") && !strcmp(meta.val[i], "diffusionnet"))
                continue;
            h = fnv(h, meta.key[i]);
            h = fnv(h, meta.val[i]);
        }
    pn_ckpt_meta_free(&meta);
    char buf[4096];
    char rp[PATH_MAX];
    h = fnv(h, realpath(o->data_dir, rp) ? rp : o->data_dir);
    for (int i = 0; i < d->n_subjects; i++) {
        snprintf(buf, sizeof buf, "%s:%d:%d", d->subjects[i].id, (int)d->subjects[i].split,
                 d->subjects[i].n_targets);
        h = fnv(h, buf);
        for (int k = 0; k < d->subjects[i].n_targets; k++) h = fnv(h, d->subjects[i].targets[k].name);
    }
    snprintf(buf, sizeof buf, "steps=%ld budget=%.17g seed=%d lr=%.17g batch=%d", o->steps,
             o->budget, seed, lr, o->batch);
    return fnv(h, buf);
}

typedef struct { long steps; double seconds; } run_info;

static pn_status read_done(const char *path, run_info *ri) {
    unsigned char *txt = NULL;
    size_t n;
    pn_status s = pn_read_file(path, 1 << 16, &txt, &n);
    if (s != PN_OK) return s;
    if (sscanf((const char *)txt, "{\"steps\": %ld, \"seconds\": %lf", &ri->steps, &ri->seconds) != 2)
        s = PN_FAIL(PN_ERR_FORMAT, "%s: not an experiment run record", path);
    pn_free(txt);
    return s;
}

static pn_status train_one(const pn_experiment_options *o, const pn_model_config *c, int seed,
                           double lr, const char *model, run_info *ri) {
    char done[4200], state[4200];
    snprintf(done, sizeof done, "%s.done", model);
    snprintf(state, sizeof state, "%s.state", model);
    if (pn_exp_file_exists(done) && pn_exp_file_exists(model)) return read_done(done, ri);
    pn_train_options to;
    pn_train_options_default(&to);
    to.data_dir = o->data_dir;
    to.out = model;
    to.epochs = 0;
    to.steps = o->steps;
    to.time_limit = o->budget;
    to.seed = (uint64_t)seed;
    to.lr = lr;
    to.batch = o->batch;
    to.val_every = 0;
    to.model = *c;
    to.cache_dir = o->cache_dir;
    to.train_subjects = o->train_ids;
    to.test_subjects = o->test_ids;
    to.resume = pn_exp_file_exists(state);   /* an interrupted run continues exactly */
    pn_train_result tr;
    pn_status s = pn_train(&to, &tr);
    if (s != PN_OK) return s;
    ri->steps = tr.steps;
    ri->seconds = tr.seconds;
    pn_atomic_file a;
    if ((s = pn_atomic_open(&a, done)) != PN_OK) return s;
    fprintf(a.f, "{\"steps\": %ld, \"seconds\": %.3f}\n", tr.steps, tr.seconds);
    return pn_atomic_commit(&a);
}

/* ---- the run -------------------------------------------------------------------------------- */

static int config_index(const char *name, size_t n) {
    for (int k = 0; k < N_CONFIGS; k++)
        if (strlen(configs[k].name) == n && !strncmp(configs[k].name, name, n)) return k;
    return -1;
}

#define TRY_RET(expr) do { pn_status s_ = (expr); if (s_ != PN_OK) return s_; } while (0)

/* sel[0 .. *nsel): the configurations o->configs names (all when NULL), each once, in its order. */
static pn_status select_configs(const pn_experiment_options *o, int sel[N_CONFIGS], int *nsel) {
    const char *list = o->configs ? o->configs : pn_experiment_config_names();
    *nsel = 0;
    for (const char *p = list; *p;) {
        size_t n = strcspn(p, ",");
        if (n > 0) {
            int k = config_index(p, n);
            if (k < 0)
                return PN_FAIL(PN_ERR_INVALID, "experiment: unknown configuration '%.*s' (known: %s)",
                               (int)n, p, pn_experiment_config_names());
            int dup = 0;
            for (int j = 0; j < *nsel; j++) dup |= sel[j] == k;
            if (!dup) sel[(*nsel)++] = k;
        }
        p += n + (p[n] == ',');
    }
    return PN_OK;
}

/* The baselines, evaluated on the items: ms[*nm .. *nm + 3), *nm advanced (freed by the caller). */
static pn_status run_baselines(const pn_experiment_options *o, const items *it, method *ms,
                               int *nm) {
    static const struct { const char *name, *what; int kind; } bl[3] = {
        {"identity", "y = X", METH_IDENTITY},
        {"linear", "(1 - t) X + t Y (sequences)", METH_LINEAR},
        {"arap", "ARAP, handle = farthest 10 % of the mask (partial)", METH_ARAP}};
    for (int b = 0; b < 3; b++) {
        method *m = &ms[(*nm)++];
        m->name = bl[b].name;
        m->what = bl[b].what;
        m->option = "";
        m->kind = bl[b].kind;
        m->runs = pn_calloc(1, sizeof *m->runs);
        if (!m->runs) return PN_ERR_NOMEM;
        m->n_runs = 1;
        TRY_RET(pn_exp_result_init(&m->runs[0], it));
        if (m->kind == METH_IDENTITY) TRY_RET(pn_exp_eval_recon_identity(it, &m->runs[0]));
        if (m->kind != METH_ARAP) TRY_RET(pn_exp_eval_sequences(m->kind, NULL, o, it, &m->runs[0]));
        if (m->kind != METH_LINEAR) TRY_RET(pn_exp_eval_partials(m->kind, NULL, o, it, &m->runs[0]));
    }
    return PN_OK;
}

/* Every selected configuration x seed trained (or reused) and evaluated on the items:
 * ms[*nm .. *nm + nsel), *nm advanced (freed by the caller). */
static pn_status run_configs(const pn_experiment_options *o, const pn_dataset *d, const items *it,
                             const int *sel, int nsel, double lr, method *ms, int *nm) {
    pn_progress pr;
    pn_progress_init(&pr, "experiment", (long)nsel * o->seeds);
    long done_runs = 0;
    for (int j = 0; j < nsel; j++) {
        const int k = sel[j];
        method *m = &ms[(*nm)++];
        m->name = configs[k].name;
        m->what = configs[k].what;
        m->option = configs[k].option;
        m->kind = METH_MODEL;
        m->runs = pn_calloc((size_t)o->seeds, sizeof *m->runs);
        if (!m->runs) return PN_ERR_NOMEM;
        pn_model_config c = config_of(o, k);
        for (int seed = 0; seed < o->seeds; seed++) {
            result *r = &m->runs[m->n_runs++];
            TRY_RET(pn_exp_result_init(r, it));
            char model[4096];
            snprintf(model, sizeof model, "%s/models/%s-seed%d-%016llx.safetensors", o->out_dir,
                     configs[k].name, seed, (unsigned long long)run_hash(o, &c, d, seed, lr));
            char extra[128];
            snprintf(extra, sizeof extra, "%s seed %d", configs[k].name, seed);
            pn_progress_update(&pr, done_runs, extra);
            run_info ri;
            pn_status s = train_one(o, &c, seed, lr, model, &ri);
            if (s != PN_OK) {
                pn_error_prefix("experiment %s seed %d: ", configs[k].name, seed);
                return s;
            }
            r->m[M_STEPS] = (double)ri.steps;
            r->m[M_SECONDS] = ri.seconds;
            TRY_RET(pn_exp_eval_recon_model(model, o, it, r));
            TRY_RET(pn_exp_eval_sequences(METH_MODEL, model, o, it, r));
            TRY_RET(pn_exp_eval_partials(METH_MODEL, model, o, it, r));
            done_runs++;
        }
    }
    pn_progress_finish(&pr, NULL);
    return PN_OK;
}

/* report.md, report.json and (o->figures) figures/ under o->out_dir. */
static pn_status write_outputs(const pn_experiment_options *o, const items *it, const method *ms,
                               int nm, double lr) {
    char path[4096];
    snprintf(path, sizeof path, "%s/report.md", o->out_dir);
    TRY_RET(pn_exp_write_report_md(o, it, ms, nm, lr, path));
    snprintf(path, sizeof path, "%s/report.json", o->out_dir);
    TRY_RET(pn_exp_write_report_json(o, it, ms, nm, lr, path));
    if (!o->figures) return PN_OK;
    snprintf(path, sizeof path, "%s/figures/interp_error.png", o->out_dir);
    TRY_RET(pn_exp_figure_interp(it, ms, nm, path));
    if (it->n_seq > 0) {
        const seq_item *q = &it->seq[0];
        int mid = 1;
        while (mid < q->n - 1 && 2 * mid < q->n - 1) mid++;
        snprintf(path, sizeof path, "%s/figures/interp_heatmap.png", o->out_dir);
        TRY_RET(pn_exp_figure_heatmap(q->tmpl, q->file[mid], ms, nm, 1, 1, path));
    }
    if (it->n_part > 0) {
        snprintf(path, sizeof path, "%s/figures/partial_heatmap.png", o->out_dir);
        TRY_RET(pn_exp_figure_heatmap(it->part[0].tmpl, it->part[0].gt, ms, nm, 0, 0, path));
    }
    return PN_OK;
}

pn_status pn_experiment_run(const pn_experiment_options *o) {
    pn_status s;
    pn_dataset d;
    items it;
    memset(&it, 0, sizeof it);
    method ms[3 + N_CONFIGS];
    memset(ms, 0, sizeof ms);
    int nm = 0, sel[N_CONFIGS], nsel = 0;
    if (!o->data_dir || !o->out_dir)
        return PN_FAIL(PN_ERR_INVALID, "experiment: a data folder and an output folder are needed");
    if (o->steps <= 0 && !(o->budget > 0))
        return PN_FAIL(PN_ERR_INVALID, "experiment: give a budget (steps or seconds per configuration)");
    if (o->seeds < 1) return PN_FAIL(PN_ERR_INVALID, "experiment: seeds %d must be >= 1", o->seeds);
    if ((s = select_configs(o, sel, &nsel)) != PN_OK) return s;
    const double lr = o->lr > 0 ? o->lr : o->small ? 1e-3 : 1e-4;
    if ((s = pn_dataset_open(&d, o->data_dir, NULL)) != PN_OK) return s;
    const char *lists[3] = {o->train_ids, NULL, o->test_ids};
    PN_TRY(pn_dataset_override_splits(&d, lists, PN_SPLIT_NONE));
    PN_TRY(pn_exp_items_collect(&d, &it));
    if (it.n_rec == 0) {
        s = PN_FAIL(PN_ERR_INVALID, "experiment: %s: no test subject (give " PN_PARAM("test_ids")
                    " or a test split)", o->data_dir);
        goto fail;
    }
    char path[4096];
    snprintf(path, sizeof path, "%s/models", o->out_dir);
    PN_TRY(pn_mkdir_p(path));
    if (o->figures) {
        snprintf(path, sizeof path, "%s/figures", o->out_dir);
        PN_TRY(pn_mkdir_p(path));
    }
    PN_TRY(run_baselines(o, &it, ms, &nm));
    PN_TRY(run_configs(o, &d, &it, sel, nsel, lr, ms, &nm));
    PN_TRY(write_outputs(o, &it, ms, nm, lr));
    s = PN_OK;
fail:
    for (int i = 0; i < nm; i++) {
        for (int r = 0; r < ms[i].n_runs; r++) pn_exp_result_free(&ms[i].runs[r]);
        pn_free(ms[i].runs);
    }
    pn_exp_items_free(&it);
    pn_dataset_free(&d);
    return s;
}
