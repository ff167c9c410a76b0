/* src/train/train_recipe.c — the training recipe: option defaults, the named recipes, their
 * check, the learning-rate schedule, and each step's keyed random draws (dropout, augmentation,
 * pose blending, in-betweens, identity pairs) (train.h, docs/model.md "Training recipe"). */
#include "train/train_impl.h"
#include "core/fileio.h"
#include "core/progress.h"
#include "data/loader.h"
#include "geom/operators.h"
#include "model/model_io.h"
#include "nn/adam.h"
#include "nn/diffusion.h"
#include "train/dist.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void pn_train_options_default(pn_train_options *o) {
    memset(o, 0, sizeof *o);
    o->lr = 1e-4;
    o->batch = 1;
    o->val_every = 1;
    o->checkpoint_epochs = 1;
    o->model = pn_model_config_default();
    o->budget_bytes = (size_t)2 << 30;
    o->lr_min = 0.01;
    o->lr_gamma = 0.3;
    o->loss_scale = 1.0;
}

pn_status pn_train_recipe_apply(pn_train_options *o, const char *name) {
    pn_train_options d;
    pn_train_options_default(&d);
    if (!strcmp(name, "default")) {   /* measured on held-out subjects (docs/model.md) */
        d.lr = 3e-4;
        d.lr_schedule = PN_LR_COSINE;
        d.warmup_steps = 200;
        d.clip = 1.0;
    } else if (strcmp(name, "paper")) {
        return PN_FAIL(PN_ERR_INVALID, PN_PARAM("recipe") ": '%s' is not default or paper", name);
    }
    o->lr = d.lr;
    o->batch = d.batch;
    o->adamw = d.adamw;
    o->weight_decay = d.weight_decay;
    o->clip = d.clip;
    o->loss_scale = d.loss_scale;
    o->lr_schedule = d.lr_schedule;
    o->warmup_steps = d.warmup_steps;
    o->lr_min = d.lr_min;
    o->lr_step_every = d.lr_step_every;
    o->lr_gamma = d.lr_gamma;
    o->batch_mix = d.batch_mix;
    o->patience = d.patience;
    o->aug_rotate_deg = d.aug_rotate_deg;
    o->aug_scale = d.aug_scale;
    o->blend_prob = d.blend_prob;
    o->identity_prob = d.identity_prob;
    o->blend_rest_prob = d.blend_rest_prob;
    o->model.dropout = d.model.dropout;
    return PN_OK;
}

double pn_train_lr_at(const pn_train_options *o, long step, long total) {
    const double lr = o->lr;
    const long W = o->warmup_steps > 0 ? o->warmup_steps : 0;
    if (step < W) return lr * (double)(step + 1) / (double)W;
    if (o->lr_schedule == PN_LR_COSINE && total > W) {
        double t = (double)(step - W) / (double)(total - W);
        if (t > 1) t = 1;
        return lr * (o->lr_min + (1 - o->lr_min) * 0.5 * (1 + cos(M_PI * t)));
    }
    if (o->lr_schedule == PN_LR_STEP && o->lr_step_every > 0)
        return lr * pow(o->lr_gamma, (double)((step - W) / o->lr_step_every));
    return lr;
}

/* The recipe options' ranges (the CLI checks them too; the library's callers may not). */
pn_status pn_train_recipe_check(const pn_train_options *o) {
    if (o->patience > 0 && o->val_every <= 0)
        return PN_FAIL(PN_ERR_INVALID, PN_PARAM("patience") " needs validation (" PN_PARAM("val_every") " >= 1)");
    if (!(o->aug_scale >= 0 && o->aug_scale < 0.5))
        return PN_FAIL(PN_ERR_INVALID, PN_PARAM("aug_scale") " %g must be in [0, 0.5)", o->aug_scale);
    if (!(o->aug_rotate_deg >= 0 && o->aug_rotate_deg <= 180))
        return PN_FAIL(PN_ERR_INVALID, PN_PARAM("aug_rotate_deg") " %g must be in [0, 180]", o->aug_rotate_deg);
    if (!(o->blend_prob >= 0 && o->blend_prob <= 1))
        return PN_FAIL(PN_ERR_INVALID, PN_PARAM("blend_prob") " %g must be in [0, 1]", o->blend_prob);
    if (!(o->identity_prob >= 0 && o->identity_prob <= 1))
        return PN_FAIL(PN_ERR_INVALID, PN_PARAM("identity") " (a probability) %g must be in [0, 1]",
                       o->identity_prob);
    if (!(o->blend_rest_prob >= 0 && o->blend_rest_prob <= 1))
        return PN_FAIL(PN_ERR_INVALID, PN_PARAM("blend_rest") " (a probability) %g must be in [0, 1]",
                       o->blend_rest_prob);
    if (!(o->loss_scale > 0 && o->loss_scale < HUGE_VAL))
        return PN_FAIL(PN_ERR_INVALID, PN_PARAM("loss_scale") " %g must be positive and finite", o->loss_scale);
    if (o->lr_schedule == PN_LR_STEP && o->lr_step_every <= 0)
        return PN_FAIL(PN_ERR_INVALID, PN_PARAM("schedule") " step needs " PN_PARAM("lr_step") " N (N >= 1)");
    if (!(o->lr_min >= 0 && o->lr_min <= 1))
        return PN_FAIL(PN_ERR_INVALID, PN_PARAM("lr_min") " %g must be in [0, 1]", o->lr_min);
    return PN_OK;
}

/* Dropout streams derived from (seed, step, what), not drawn from one sequential stream: the
 * source encoders of subject `subj` in step `step` draw from key (step, 2 subj + 1), the target of
 * pair `pair` from key (step, 2 pair + 2).  Every rank holding targets of the same subject in a
 * step so draws the source's mask a single process would draw, and a target's mask does not
 * depend on which rank runs it: N ranks x --batch B is one process with --batch N B, dropout on. */
void pn_train_dropout_rng(pn_rng *r, uint64_t seed, long step, uint64_t what) {
    pn_rng_init(r, mix64(mix64(seed ^ 0xd20f0u, (uint64_t)step), what));
}

/* The augmentation stream of subject `subj` in step `step`, and the blending stream of pair
 * `pair`: keyed like pn_train_dropout_rng (other tags), so that every rank holding targets of a subject
 * in a step draws the same rotation and scale a single process would, and a target's blend does
 * not depend on which rank runs it. */
void pn_train_recipe_rng(pn_rng *r, uint64_t seed, long step, uint64_t tag, uint64_t what) {
    pn_rng_init(r, mix64(mix64(mix64(seed ^ 0xa06b1e9du, tag), (uint64_t)step), what));
}

/* A random rotation R (angle uniform in [-max_deg, max_deg] about a uniformly random axis;
 * Rodrigues) and scale uniform in [1-a, 1+a]. */
void pn_train_draw_augmentation(const pn_train_options *o, pn_rng *r, double R[9], double *scale) {
    double ax[3], n2 = 0;
    for (int k = 0; k < 3; k++) { ax[k] = pn_rng_normal(r); n2 += ax[k] * ax[k]; }
    const double n = n2 > 0 ? sqrt(n2) : 1;
    const double th = pn_rng_range(r, -1, 1) * o->aug_rotate_deg * M_PI / 180;
    for (int k = 0; k < 3; k++) ax[k] /= n;
    const double c = cos(th), sn = sin(th), t = 1 - c;
    R[0] = c + t * ax[0] * ax[0];          R[1] = t * ax[0] * ax[1] - sn * ax[2];
    R[2] = t * ax[0] * ax[2] + sn * ax[1]; R[3] = t * ax[0] * ax[1] + sn * ax[2];
    R[4] = c + t * ax[1] * ax[1];          R[5] = t * ax[1] * ax[2] - sn * ax[0];
    R[6] = t * ax[0] * ax[2] - sn * ax[1]; R[7] = t * ax[1] * ax[2] + sn * ax[0];
    R[8] = c + t * ax[2] * ax[2];
    *scale = 1 + pn_rng_range(r, -1, 1) * o->aug_scale;
}

/* x <- c + s R (x - c) on the positions (channels 0..2), R n on the normals (3..5, when the
 * input has them) of an nv x C_in encoder input. */
void pn_train_augment_input(pn_real *x, int nv, int C_in, const double R[9], double scale,
                          const double c[3]) {
    for (int v = 0; v < nv; v++) {
        pn_real *p = x + (long)v * C_in;
        const double d[3] = {p[0] - c[0], p[1] - c[1], p[2] - c[2]};
        for (int i = 0; i < 3; i++)
            p[i] = (pn_real)(c[i] + scale * (R[3 * i] * d[0] + R[3 * i + 1] * d[1] +
                                             R[3 * i + 2] * d[2]));
        if (C_in >= 6) {
            const double m[3] = {p[3], p[4], p[5]};
            for (int i = 0; i < 3; i++)
                p[3 + i] = (pn_real)(R[3 * i] * m[0] + R[3 * i + 1] * m[1] + R[3 * i + 2] * m[2]);
        }
    }
}


void pn_train_blended_free(blended_target *b) {
    pn_free(b->Y.V);
    pn_operators_free(&b->op);
    memset(b, 0, sizeof *b);
}

/* bt->Y (filled) = a copy of pa's target on its template's faces, to be blended in place. */
static pn_status blended_target_copy(const pn_pair *pa, blended_target *bt) {
    const int nv = pa->Y->nv;
    bt->Y = *pa->Y;
    bt->Y.F = pa->X->F;
    bt->Y.vcolor = NULL;
    if (!(bt->Y.V = pn_malloc_array((size_t)nv * 3, sizeof *bt->Y.V))) return PN_ERR_NOMEM;
    memcpy(bt->Y.V, pa->Y->V, (size_t)nv * 3 * sizeof *bt->Y.V);
    return PN_OK;
}

/* bt->Y.V = (1-t) bt->Y.V + t B, then its operators (no Poisson factor); on failure bt is
 * emptied. */
static pn_status blended_target_finish(trainer *T, const double *B, double t, blended_target *bt) {
    pn_status s;
    for (long k = 0; k < 3L * bt->Y.nv; k++) bt->Y.V[k] = (1 - t) * bt->Y.V[k] + t * B[k];
    pn_operators_opts oo = T->ops_opts;
    oo.poisson = 0;
    if ((s = pn_operators_init(&bt->op, &bt->Y, &oo)) != PN_OK) {
        pn_free(bt->Y.V);
        memset(bt, 0, sizeof *bt);
    }
    return s;
}

/* With probability o->blend_rest_prob (stream (step, pair, 3)), *bt becomes the in-between
 * (1-t) Y + t X of pair's target and its template, t ~ U(0,1); otherwise, with probability
 * o->blend_prob (stream (step, pair, 2)), the blend of pair's target with another training pose
 * of its subject; otherwise (or when the subject has one pose) bt stays empty (bt->Y.V NULL). */
pn_status pn_train_blended_target_draw(trainer *T, int pair, const pn_pair *pa, blended_target *bt) {
    pn_status s;
    memset(bt, 0, sizeof *bt);
    const int sj = pa->subject, np = T->subj_npairs[sj];
    pn_rng r;
    if (T->o->blend_rest_prob > 0) {
        pn_train_recipe_rng(&r, T->o->seed, T->st.step, 3, (uint64_t)pair);
        if (pn_rng_uniform(&r) < T->o->blend_rest_prob) {
            const double t = pn_rng_uniform(&r);
            if ((s = blended_target_copy(pa, bt)) != PN_OK) return s;
            return blended_target_finish(T, pa->X->V, t, bt);
        }
    }
    if (!(T->o->blend_prob > 0)) return PN_OK;
    pn_train_recipe_rng(&r, T->o->seed, T->st.step, 2, (uint64_t)pair);
    if (!(pn_rng_uniform(&r) < T->o->blend_prob) || np < 2) return PN_OK;
    int other = T->subj_pairs[sj][pn_rng_below(&r, (uint64_t)np - 1)];
    if (other == pair) other = T->subj_pairs[sj][np - 1];
    const double t = pn_rng_uniform(&r);
    /* the copy first: reading the other pose may evict pa's target from the loader's budget */
    if ((s = blended_target_copy(pa, bt)) != PN_OK) return s;
    pn_pair pb;
    if ((s = pn_loader_get(&T->Ltr, other, &pb)) != PN_OK) {
        pn_free(bt->Y.V);
        memset(bt, 0, sizeof *bt);
        return s;
    }
    return blended_target_finish(T, pb.Y->V, t, bt);
}

/* 1 when pair's target is replaced by its template in this step (stream (step, pair, 4)). */
int pn_train_identity_target_drawn(const trainer *T, int pair) {
    if (T->o->identity_prob <= 0) return 0;
    pn_rng r;
    pn_train_recipe_rng(&r, T->o->seed, T->st.step, 4, (uint64_t)pair);
    return pn_rng_uniform(&r) < T->o->identity_prob;
}

