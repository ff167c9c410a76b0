/* src/api/api_train.c — training and evaluation (include/pandas.h) over src/train. */
#include "api/api.h"
#include "train/evaluate.h"
#include "train/train.h"

#include <math.h>
#include <string.h>

void pandas_train_options_default(pandas_train_options *o) {
    if (!o) return;
    memset(o, 0, sizeof *o);
    pn_model_config c = pn_model_config_default();
    o->epochs = 100;
    o->lr = 1e-4;
    o->batch = 1;
    o->width = c.width;
    o->n_block = c.n_block;
    o->k_eig = c.k_eig;
    o->latent = c.latent;
    o->dec_width = c.dec_width;
    o->dec_layers = c.dec_layers;
}

/* The trainer's options of public ones (train/train.h). */
static void train_opts(const pandas_train_options *o, pn_train_options *t) {
    pn_train_options_default(t);
    if (o->reference_code) {
        t->model = pn_model_config_reference_code();
        t->adamw = 1;
        t->weight_decay = 1e-4;
    }
    t->data_dir = o->data_dir;
    t->out = o->out;
    t->epochs = o->epochs;
    t->steps = o->steps;
    t->lr = o->lr;
    t->batch = o->batch;
    t->seed = o->seed;
    t->resume = o->resume;
    t->cache_dir = o->cache_dir;
    t->model.width = o->width;
    t->model.n_block = o->n_block;
    t->model.k_eig = o->k_eig;
    t->model.latent = o->latent;
    t->model.dec_width = o->dec_width;
    t->model.dec_layers = o->dec_layers;
}

pandas_status pandas_train(const pandas_train_options *o, pandas_train_result *r) {
    API_NEED(o, "pandas_train");
    API_NEED(o->data_dir, "pandas_train");
    API_NEED(o->out, "pandas_train");
    if (o->batch < 1 || !(o->lr > 0))
        return api_status(PN_FAIL(PN_ERR_INVALID, "pandas_train: batch %d, lr %g (batch >= 1 and "
                                  "lr > 0 needed)", o->batch, o->lr));
    pn_train_options t;
    train_opts(o, &t);
    pn_status s = pn_model_config_check(&t.model);
    if (s != PN_OK) return api_status(s);
    pn_train_result res;
    memset(&res, 0, sizeof res);
    s = pn_train(&t, &res);
    if (s == PN_OK && r) {
        r->steps = res.steps;
        r->epochs = res.epochs;
        r->seconds = res.seconds;
        r->first_loss = res.first_loss;
        r->last_loss = res.last_loss;
        r->best_val_mse = res.best_val_mse;
    }
    return api_status(s);
}

static const pn_split split_of[4] = {PN_SPLIT_TEST, PN_SPLIT_TRAIN, PN_SPLIT_VAL, PN_SPLIT_ALL};

pandas_status pandas_evaluate(pandas_model *M, const char *data_dir, pandas_split split,
                              const char *poses, pandas_eval_result *r) {
    API_NEED(M, "pandas_evaluate");
    API_NEED(data_dir, "pandas_evaluate");
    API_NEED(r, "pandas_evaluate");
    if ((int)split < 0 || (int)split > 3)
        return api_status(PN_FAIL(PN_ERR_INVALID, "pandas_evaluate: unknown split %d", (int)split));
    char buf[API_CACHE_MAX];
    pn_eval_options eo;
    pn_eval_options_default(&eo);
    eo.data_dir = data_dir;
    eo.split = split_of[split];
    eo.poses = poses;
    pn_status s = api_cache_dir(M, buf, sizeof buf, &eo.cache_dir);
    if (s == PN_OK && !eo.cache_dir) eo.cache_dir = "";
    pn_eval_report rep;
    memset(&rep, 0, sizeof rep);
    if (s == PN_OK) s = pn_evaluate(&M->M, &eo, &rep);
    if (s == PN_OK) {
        r->n = rep.n;
        r->mse_vertex = rep.mean.mse_vertex;
        r->mse_coord = rep.mean.mse_coord;
        r->identity_mse_vertex = rep.mean.identity_mse_vertex;
        r->identity_mse_coord = rep.mean.identity_mse_coord;
        r->hausdorff = rep.mean.hausdorff;
        r->chamfer = rep.mean.chamfer;
    }
    pn_eval_report_free(&rep);
    return api_status(s);
}
