/* src/train/train.c — the training loop: per-subject or mixed batches, the recipe (lr schedule,
 * clipping, augmentation, pose blending, early stopping), Adam/AdamW, validation, exact resume
 * from an atomic state file, JSONL log, checkpoints (see train.h). */
#include "train/train.h"
#include "train/train_impl.h"
#include "core/fileio.h"
#include "core/progress.h"
#include "data/loader.h"
#include "geom/operators.h"
#include "model/frame.h"
#include "model/model_io.h"
#include "nn/adam.h"
#include "train/dist.h"

#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>



/* ---- helpers ------------------------------------------------------------------------------ */

static uint64_t dataset_hash(const pn_dataset *d) {
    uint64_t h = PN_HASH_INIT;
    for (int i = 0; i < d->n_subjects; i++) {
        const pn_dataset_subject *s = &d->subjects[i];
        h = pn_hash64(h, s->id, strlen(s->id) + 1);
        h = pn_hash64(h, s->tmpl.path, strlen(s->tmpl.path) + 1);
        for (int k = 0; k < s->n_targets; k++)
            h = pn_hash64(h, s->targets[k].path, strlen(s->targets[k].path) + 1);
        h = pn_hash64(h, &s->split, sizeof s->split);
    }
    return h;
}

static pn_status derived_path(char *buf, size_t n, const char *out, const char *suffix,
                              int strip_ext) {
    size_t len = strlen(out);
    const char *ext = ".safetensors";
    if (strip_ext && len > strlen(ext) && !strcmp(out + len - strlen(ext), ext))
        len -= strlen(ext);
    if (len + strlen(suffix) + 1 > n) return PN_FAIL(PN_ERR_INVALID, "%s: path too long", out);
    memcpy(buf, out, len);
    strcpy(buf + len, suffix);
    return PN_OK;
}


/* T->frame: the frame of the training templates (model/frame.h), named by the data folder. */
static pn_status training_frame(trainer *T) {
    const pn_mesh **ts = pn_malloc_array((size_t)T->d.n_subjects + 1, sizeof *ts);
    if (!ts) return PN_FAIL(PN_ERR_NOMEM, "out of memory");
    int n = 0;
    for (int i = 0; i < T->d.n_subjects; i++)
        if (T->Ltr.X[i].nv) ts[n++] = &T->Ltr.X[i];
    char name[128];
    const char *d = T->o->data_dir;
    size_t len = strlen(d);
    while (len > 1 && d[len - 1] == '/') len--;
    size_t b = len;
    while (b > 0 && d[b - 1] != '/') b--;
    snprintf(name, sizeof name, "%.*s", (int)(len - b), d + b);
    pn_status s = n ? pn_model_frame_of_meshes(ts, n, name, &T->frame) : PN_OK;
    pn_free(ts);
    return s;
}

static pn_status model_meta(trainer *T, pn_ckpt_meta *m, double loss, double val) {
    pn_status s;
    char buf[64];
    if ((s = pn_model_config_to_meta(&T->M.cfg, m)) != PN_OK) return s;
    snprintf(buf, sizeof buf, "%016llx", (unsigned long long)T->data_hash);
    PN_TRY(pn_ckpt_meta_set(m, "pandas.version", PN_VERSION_STRING));
    PN_TRY(pn_ckpt_meta_set(m, "pandas.git_revision", pn_git_revision()));
    PN_TRY(pn_ckpt_meta_set(m, "data.dir", T->o->data_dir));
    PN_TRY(pn_ckpt_meta_set(m, "data.manifest_hash", buf));
    if (T->frame.known) PN_TRY(pn_model_frame_to_meta(&T->frame, m));
    PN_TRY(pn_ckpt_meta_set_int(m, "train.steps", T->st.step));
    PN_TRY(pn_ckpt_meta_set_int(m, "train.epochs", T->st.epoch));
    PN_TRY(pn_ckpt_meta_set_int(m, "train.batch", T->o->batch));
    PN_TRY(pn_ckpt_meta_set_int(m, "train.seed", (long)T->o->seed));
    PN_TRY(pn_ckpt_meta_set_double(m, "train.lr", T->o->lr));
    PN_TRY(pn_ckpt_meta_set(m, "train.optimizer", T->o->adamw ? "adamw" : "adam"));
    PN_TRY(pn_ckpt_meta_set_double(m, "train.weight_decay", T->o->weight_decay));
    {
        static const char *const sched[3] = {"constant", "cosine", "step"};
        const pn_train_options *o = T->o;
        PN_TRY(pn_ckpt_meta_set(m, "train.schedule", sched[o->lr_schedule % 3]));
        PN_TRY(pn_ckpt_meta_set_int(m, "train.warmup_steps", o->warmup_steps));
        PN_TRY(pn_ckpt_meta_set_int(m, "train.horizon_steps", T->total_steps));
        PN_TRY(pn_ckpt_meta_set(m, "train.batch_mix", o->batch_mix == PN_BATCH_MIXED ? "mixed"
                                                                                      : "subject"));
        PN_TRY(pn_ckpt_meta_set_double(m, "train.clip", o->clip));
        if (o->loss_scale != 1.0)   /* absent when 1, so earlier checkpoints' bytes stand */
            PN_TRY(pn_ckpt_meta_set_double(m, "train.loss_scale", o->loss_scale));
        PN_TRY(pn_ckpt_meta_set_double(m, "train.aug_rotate_deg", o->aug_rotate_deg));
        PN_TRY(pn_ckpt_meta_set_double(m, "train.aug_scale", o->aug_scale));
        PN_TRY(pn_ckpt_meta_set_double(m, "train.blend", o->blend_prob));
        PN_TRY(pn_ckpt_meta_set_double(m, "train.identity", o->identity_prob));
        PN_TRY(pn_ckpt_meta_set_double(m, "train.blend_rest", o->blend_rest_prob));
    }
    PN_TRY(pn_ckpt_meta_set_double(m, "train.loss", loss));
    PN_TRY(pn_ckpt_meta_set_double(m, "train.seconds", T->st.seconds));
    if (isfinite(val)) PN_TRY(pn_ckpt_meta_set_double(m, "val.mse_vertex", val));
    return PN_OK;
fail:
    return s;
}

/* Writes the state, then the model.  The saved wall time is the time before this run plus this
 * run's so far; T->st.seconds itself keeps the time before this run. */
static pn_status save_all(trainer *T, double loss) {
    /* every rank checks that the replicas still agree (a hash of the parameters: 4 ms a save
     * on the 1 M-parameter model, so only when there are replicas); rank 0 alone writes */
    if (T->size > 1)
        TRY_RET(pn_dist_check_same(hash_reals(PN_HASH_INIT, T->M.P.data, T->M.P.total),
                                      "the model parameters"));
    if (T->rank != 0) return PN_OK;
    pn_ckpt_meta m = {0};
    double before = T->st.seconds;
    T->st.seconds = before + (pn_now() - T->t0);
    pn_status s = model_meta(T, &m, loss, T->st.best_val);
    if (s == PN_OK)
        s = pn_train_state_write(T->state_path, &T->st, &T->M, &T->A, T->o->seed, T->Bg, T->size);
    if (s == PN_OK) s = pn_model_save(&T->M, T->o->out, &m);
    T->st.seconds = before;
    pn_ckpt_meta_free(&m);
    return s;
}

/* Sharded over the ranks: rank r evaluates the pairs i = r (mod size); the sum and the count
 * are then summed over the ranks, so every rank gets the same mean. */
static pn_status validate(trainer *T, double *mse) {
    pn_status s = PN_OK;
    double sum = 0;
    int n = 0;
    for (int i = T->rank; i < T->Lval.n_pairs; i += T->size) {
        pn_pair p;
        pn_model_mesh mY;
        pn_model_losses l;
        if ((s = pn_loader_get(&T->Lval, i, &p)) != PN_OK) return s;
        if ((s = pn_model_mesh_init(&mY, &T->M, p.Y, p.ops_Y)) != PN_OK) return s;
        pn_model_mesh *mX = &T->mX[p.subject];
        pn_model_mesh_align_signs(&mY, mX);
        s = pn_model_eval(&T->M, &T->ws, mX, &mY, &l);
        pn_model_mesh_free(&mY);
        if (s != PN_OK) { pn_error_prefix("validation, %s: ", p.name); return s; }
        sum += l.mse_vertex;
        n++;
    }
    double sn[2] = {sum, n};
    TRY_RET(pn_dist_allreduce_sum_double(sn, 2));
    *mse = sn[1] > 0 ? sn[0] / sn[1] : NAN;
    return PN_OK;
}

static void trainer_free(trainer *T) {
    pn_free(T->xsave);
    if (T->subj_pairs)
        for (int i = 0; i < T->d.n_subjects; i++) pn_free(T->subj_pairs[i]);
    pn_free(T->subj_pairs);
    pn_free(T->subj_npairs);
    if (T->mX)
        for (int i = 0; i < T->d.n_subjects; i++) pn_model_mesh_free(&T->mX[i]);
    pn_free(T->mX);
    pn_free(T->gacc);
    pn_train_plan_free(&T->plan);
    pn_adam_free(&T->A);
    pn_model_ws_free(&T->ws);
    pn_model_free(&T->M);
    pn_loader_free(&T->Lval);
    pn_loader_free(&T->Ltr);
    pn_dataset_free(&T->d);
    if (T->log) fclose(T->log);
}

/* Every rank starts from rank 0's parameters, Adam moments and training state (after --resume,
 * rank 0's state file), so the replicas are identical even if their builds initialised
 * differently. */
static pn_status share_replica(trainer *T) {
    const size_t bytes = (size_t)T->M.P.total * sizeof(pn_real);
    TRY_RET(pn_dist_bcast(T->M.P.data, bytes, 0));
    TRY_RET(pn_dist_bcast(T->A.m, bytes, 0));
    TRY_RET(pn_dist_bcast(T->A.v, bytes, 0));
    TRY_RET(pn_dist_bcast(&T->A.t, sizeof T->A.t, 0));
    TRY_RET(pn_dist_bcast(&T->st, sizeof T->st, 0));
    pn_model_clamp_diffusion_times(&T->M);   /* every rank: the replicas stay identical */
    return PN_OK;
}


/* T->subj_pairs[s][0..subj_npairs[s]): the training pairs of subject s (pose blending draws the
 * second pose among them).  Freed by trainer_free. */
static pn_status subject_pairs_index(trainer *T) {
    T->subj_pairs = pn_calloc((size_t)T->d.n_subjects + 1, sizeof *T->subj_pairs);
    T->subj_npairs = pn_calloc((size_t)T->d.n_subjects + 1, sizeof *T->subj_npairs);
    if (!T->subj_pairs || !T->subj_npairs) return PN_ERR_NOMEM;
    for (int i = 0; i < T->Ltr.n_pairs; i++) T->subj_npairs[T->Ltr.pair_subject[i]]++;
    for (int i = 0; i < T->d.n_subjects; i++) {
        if (T->subj_npairs[i] &&
            !(T->subj_pairs[i] = pn_malloc_array((size_t)T->subj_npairs[i], sizeof(int))))
            return PN_ERR_NOMEM;
        T->subj_npairs[i] = 0;
    }
    for (int i = 0; i < T->Ltr.n_pairs; i++) {
        const int sj = T->Ltr.pair_subject[i];
        T->subj_pairs[sj][T->subj_npairs[sj]++] = i;
    }
    return PN_OK;
}

static pn_status trainer_init(trainer *T, const pn_train_options *o) {
    pn_status s;
    memset(T, 0, sizeof *T);
    T->o = o;
    T->st.best_val = NAN;
    T->rank = pn_dist_rank();
    T->size = pn_dist_size();
    if (o->batch < 1) return PN_FAIL(PN_ERR_INVALID, PN_PARAM("batch") " %d must be >= 1", o->batch);
    if ((long)o->batch * T->size > 1L << 30)
        return PN_FAIL(PN_ERR_INVALID, PN_PARAM("batch") " %d x %d ranks is too large", o->batch, T->size);
    T->Bg = o->batch * T->size;
    if (!(o->lr > 0)) return PN_FAIL(PN_ERR_INVALID, PN_PARAM("lr") " %g must be > 0", o->lr);
    TRY_RET(pn_train_recipe_check(o));
    PN_TRY(derived_path(T->state_path, sizeof T->state_path, o->out, ".state", 0));
    PN_TRY(derived_path(T->best_path, sizeof T->best_path, o->out, ".best.safetensors", 1));
    PN_TRY(derived_path(T->log_path, sizeof T->log_path, o->out, ".log.jsonl", 0));
    PN_TRY(pn_dataset_open(&T->d, o->data_dir, NULL));
    {
        const char *lists[3] = {o->train_subjects, o->val_subjects, o->test_subjects};
        PN_TRY(pn_dataset_override_splits(&T->d, lists, PN_SPLIT_NONE));
    }
    T->data_hash = dataset_hash(&T->d);
    /* the ranks must plan the same pairs: same subjects, targets and splits everywhere */
    PN_TRY(pn_dist_check_same(T->data_hash, "the dataset (subjects, target files, splits)"));
    pn_operators_opts_default(&T->ops_opts);   /* the loaders keep a pointer to it */
    T->ops_opts.K = o->model.k_eig;
    pn_loader_options lo = {0};
    lo.split = PN_SPLIT_TRAIN;
    lo.seed = o->seed;
    lo.budget_bytes = o->budget_bytes;
    lo.with_operators = 1;
    lo.ops_opts = &T->ops_opts;
    lo.cache_dir = o->cache_dir;
    PN_TRY(pn_loader_init(&T->Ltr, &T->d, &lo));
    int counts[4];
    pn_dataset_counts(&T->d, counts, NULL);
    if (o->val_every > 0 && counts[PN_SPLIT_VAL] > 0) {
        lo.split = PN_SPLIT_VAL;
        PN_TRY(pn_loader_init(&T->Lval, &T->d, &lo));
        T->have_val = 1;
    }
    PN_TRY(pn_model_init(&T->M, &o->model, o->seed));
    PN_TRY(pn_adam_init(&T->A, T->M.P.total, o->lr, 0.9, 0.999, 1e-8, o->weight_decay, o->adamw));
    pn_rng_init(&T->st.rng, mix64(o->seed, 0xd20f0));
    if (o->resume) {   /* rank 0 reads the state; share_replica gives it to the others */
        s = T->rank == 0 ? pn_train_state_read(T->state_path, &T->st, &T->M, &T->A, o->seed, T->Bg, T->size)
                         : PN_OK;
        int ok = s == PN_OK;
        if (pn_dist_bcast(&ok, sizeof ok, 0) != PN_OK) ok = 0;
        if (!ok) {
            if (T->rank != 0)
                s = PN_FAIL(PN_ERR_INVALID, PN_PARAM("resume") ": rank 0 could not read %s (its message says "
                            "why)", T->state_path);
            goto fail;
        }
    }
    PN_TRY(share_replica(T));
    T->mX = pn_calloc((size_t)T->d.n_subjects, sizeof *T->mX);
    if (!T->mX) { s = PN_ERR_NOMEM; goto fail; }
    if ((s = subject_pairs_index(T)) != PN_OK) goto fail;
    for (int i = 0; i < T->d.n_subjects; i++) {
        const pn_loader *L = T->Ltr.X[i].nv ? &T->Ltr : T->have_val && T->Lval.X[i].nv ? &T->Lval
                                                                                        : NULL;
        if (!L) continue;
        if ((s = pn_model_mesh_init(&T->mX[i], &T->M, &L->X[i], &L->ops_X[i])) != PN_OK) {
            pn_error_prefix("subject %s: ", T->d.subjects[i].id);
            goto fail;
        }
    }
    if ((s = training_frame(T)) != PN_OK) goto fail;
    /* Build (or load) every pair's operators before training: building runs the eigensolver,
     * which pins OpenBLAS to one thread while it runs (src/linalg/eigs.h), and a restart then
     * finds everything in the cache. */
    /* With several ranks, a first pass builds each rank's share (pair j of the train + val list
     * when j = rank mod size) into the cache — a bad mesh is then found by one rank, which stops
     * the job with its message — and after a barrier every rank reads all (from the cache). */
    {
        pn_loader *Ls[2] = {&T->Ltr, T->have_val ? &T->Lval : NULL};
        long total = T->Ltr.n_pairs + (T->have_val ? T->Lval.n_pairs : 0);
        for (int pass = T->size > 1 ? 0 : 1; pass < 2; pass++) {
            long done = 0, j = 0;
            pn_progress pr;
            pn_progress_init(&pr, pass ? "operators" : "operators (this rank's share)",
                             pass ? total : (total - T->rank + T->size - 1) / T->size);
            for (int k = 0; k < 2; k++)
                for (int i = 0; Ls[k] && i < Ls[k]->n_pairs; i++, j++) {
                    pn_pair p;
                    if (!pass && j % T->size != T->rank) continue;
                    if ((s = pn_loader_get(Ls[k], i, &p)) != PN_OK) goto fail;
                    pn_progress_update(&pr, ++done, NULL);
                }
            pn_progress_finish(&pr, NULL);
            if (!pass) PN_TRY(pn_dist_barrier());
        }
    }
    if (T->rank == 0) {   /* rank 0 alone writes the log, checkpoints and progress */
        T->log = fopen(T->log_path, o->resume ? "ab" : "wb");
        if (!T->log) {
            s = PN_FAIL(PN_ERR_IO, "%s: cannot open the training log", T->log_path);
            goto fail;
        }
    }
    return PN_OK;
fail:
    trainer_free(T);
    return s;
}

/* Runs the training pairs of subject subj among pairs[i0..n) as one pn_model_step_begin /
 * target / end group, with the recipe's augmentation and blending: adds the gradient of the MEAN
 * loss over the group into M.P.grad and the mean losses into *lg (zeroed by the caller). */
static pn_status subject_group_gradient(trainer *T, int subj, const int *pairs, int i0, int n,
                                        int n_g, pn_model_losses *lg) {
    pn_status s;
    const pn_train_options *o = T->o;
    pn_model_mesh *mX = &T->mX[subj];
    const int aug = o->aug_rotate_deg > 0 || o->aug_scale > 0;
    const long nx = (long)mX->mesh->nv * mX->C_in;
    double R[9], scale = 1, c[3] = {0, 0, 0};
    pn_rng r;
    if (aug) {   /* the template's input is transformed in place and restored at the end */
        if (T->xsave_n < nx) {
            pn_free(T->xsave);
            T->xsave_n = 0;
            if (!(T->xsave = pn_malloc_array((size_t)nx, sizeof *T->xsave))) return PN_ERR_NOMEM;
            T->xsave_n = nx;
        }
        memcpy(T->xsave, mX->x, (size_t)nx * sizeof *T->xsave);
        pn_train_recipe_rng(&r, o->seed, T->st.step, 1, (uint64_t)subj);
        pn_train_draw_augmentation(o, &r, R, &scale);
        for (int v = 0; v < mX->mesh->nv; v++)
            for (int k = 0; k < 3; k++) c[k] += mX->mesh->V[3 * v + k] / mX->mesh->nv;
        pn_train_augment_input(mX->x, mX->mesh->nv, mX->C_in, R, scale, c);
    }
    pn_train_dropout_rng(&r, o->seed, T->st.step, 2 * (uint64_t)subj + 1);
    if ((s = pn_model_step_begin(&T->M, &T->ws, mX, n_g, &r)) != PN_OK) goto done;
    for (int k = i0; k < n; k++) {
        if (T->Ltr.pair_subject[pairs[k]] != subj) continue;
        pn_pair p;
        pn_model_mesh mY;
        blended_target bt;
        memset(&bt, 0, sizeof bt);
        if ((s = pn_loader_get(&T->Ltr, pairs[k], &p)) != PN_OK) goto fail;
        T->who = p.name;
        if (pn_train_identity_target_drawn(T, pairs[k])) {
            p.Y = p.X;
            p.ops_Y = p.ops_X;
        } else if (o->blend_prob > 0 || o->blend_rest_prob > 0) {
            if ((s = pn_train_blended_target_draw(T, pairs[k], &p, &bt)) != PN_OK) goto fail;
            if (bt.Y.V) { p.Y = &bt.Y; p.ops_Y = &bt.op; }
        }
        s = pn_model_mesh_init(&mY, &T->M, p.Y, p.ops_Y);
        if (s == PN_OK) {
            if (aug) pn_train_augment_input(mY.x, mY.mesh->nv, mY.C_in, R, scale, c);
            pn_model_mesh_align_signs(&mY, mX);
            pn_train_dropout_rng(&r, o->seed, T->st.step, 2 * (uint64_t)pairs[k] + 2);
            s = pn_model_step_target(&T->M, &T->ws, &mY, &r, lg);
            pn_model_mesh_free(&mY);
        }
        pn_train_blended_free(&bt);
        if (s != PN_OK) goto fail;
    }
    T->who = T->d.subjects[subj].id;
    s = pn_model_step_end(&T->M, &T->ws);
    goto done;
fail:
    T->ws.src = NULL;
done:
    if (aug) memcpy(mX->x, T->xsave, (size_t)nx * sizeof *T->xsave);
    return s;
}

/* Accumulates into T->M.P.grad the gradient of (1/B_total) sum of the losses of the n pairs
 * pairs[0..n) (training pair indices), and into *l (zeroed here) their losses times 1/B_total:
 * so that the sum over ranks of their shares of one step is the step's mean.  The pairs are
 * grouped by subject (first appearance order); each group encodes its template once.  T->who
 * names the subject or target at fault on failure. */
static pn_status step_gradient(trainer *T, const int *pairs, int n, int B_total,
                               pn_model_losses *l) {
    pn_status s = PN_OK;
    memset(l, 0, sizeof *l);
    if (n == 0) return PN_OK;
    const long P = T->M.P.total;
    pn_real *g = T->M.P.grad;
    /* one group of all B_total targets (the single-process case): straight into the gradient */
    int one_group = n == B_total;
    for (int i = 1; i < n && one_group; i++)
        one_group = T->Ltr.pair_subject[pairs[i]] == T->Ltr.pair_subject[pairs[0]];
    if (!one_group && !T->gacc && !(T->gacc = pn_malloc_array((size_t)P, sizeof *T->gacc)))
        return PN_ERR_NOMEM;
    if (!one_group) memcpy(T->gacc, g, (size_t)P * sizeof *g);
    for (int i = 0; i < n; i++) {
        const int subj = T->Ltr.pair_subject[pairs[i]];
        int seen = 0, n_g = 0;
        for (int k = 0; k < i && !seen; k++) seen = T->Ltr.pair_subject[pairs[k]] == subj;
        if (seen) continue;
        for (int k = i; k < n; k++) n_g += T->Ltr.pair_subject[pairs[k]] == subj;
        pn_model_losses lg = {0};
        T->who = T->d.subjects[subj].id;
        if (!one_group) memset(g, 0, (size_t)P * sizeof *g);
        if ((s = subject_group_gradient(T, subj, pairs, i, n, n_g, &lg)) != PN_OK) return s;
        const double w = (double)n_g / B_total;   /* lg holds means over the group's n_g */
        l->total += w * lg.total;
        l->rec += w * lg.rec;
        l->normal += w * lg.normal;
        l->mse_vertex += w * lg.mse_vertex;
        l->mse_coord += w * lg.mse_coord;
        if (!one_group) {
            const pn_real wr = (pn_real)w;
            for (long k = 0; k < P; k++) T->gacc[k] += wr * g[k];
        }
    }
    if (!one_group) memcpy(g, T->gacc, (size_t)P * sizeof *g);
    return PN_OK;
}

/* One optimisation step: plan batch bi (Bg targets at most) is cut into the ranks' shares —
 * rank r takes the targets [floor(r L / size), floor((r+1) L / size)) of the batch's L, i.e.
 * [r B, (r+1) B) for a full batch of size x B — each rank accumulates its share's gradient
 * (already divided by L), one in-place all-reduce sums the shares, and every rank clips and
 * makes the same Adam step on the same sum.  *l receives the step's mean losses (summed over the
 * ranks too); *elapsed the seconds since the start of this run, rank 0's clock on every rank
 * (so that --time stops every rank at the same step). */
static pn_status train_step(trainer *T, int bi, pn_model_losses *l, double *elapsed) {
    double el = 0;
    pn_status s;
    const int start = T->plan.start[bi], L = T->plan.len[bi];
    const int a = (int)((long)T->rank * L / T->size), b = (int)((long)(T->rank + 1) * L / T->size);
    pn_params_zero_grad(&T->M.P);
    T->who = T->d.subjects[T->Ltr.pair_subject[T->plan.pairs[start]]].id;
    if ((s = step_gradient(T, T->plan.pairs + start + a, b - a, L, l)) != PN_OK) return s;
    if (T->size > 1) {
        T->who = "all-reduce";
        el = pn_now() - T->t0;
        double v[6] = {l->total, l->rec, l->normal, l->mse_vertex, l->mse_coord,
                       T->rank == 0 ? el : 0};
        TRY_RET(pn_dist_allreduce_sum_real(T->M.P.grad, T->M.P.total));
        TRY_RET(pn_dist_allreduce_sum_double(v, 6));
        l->total = v[0]; l->rec = v[1]; l->normal = v[2]; l->mse_vertex = v[3]; l->mse_coord = v[4];
        el = v[5];
    }
    if (T->o->loss_scale != 1.0) pn_params_scale_grad(&T->M.P, T->o->loss_scale);
    T->grad_norm = T->o->clip > 0 ? pn_params_clip_grad_norm(&T->M.P, T->o->clip)
                                  : pn_params_grad_norm(&T->M.P);   /* before clipping */
    T->A.lr = pn_train_lr_at(T->o, T->st.step, T->total_steps);
    pn_adam_step(&T->A, T->M.P.data, T->M.P.grad);
    pn_model_clamp_diffusion_times(&T->M);   /* every rank: the replicas stay identical */
    if (T->size == 1) el = pn_now() - T->t0;
    *elapsed = el;
    return PN_OK;
}

/* Validates, logs the validation and, on a new best (also when best_val is NaN), records it
 * and writes the best model (rank 0); *worse = 1 when it is no new best. */
static pn_status validate_and_keep_best(trainer *T, int *worse) {
    double mse;
    pn_status s;
    TRY_RET(validate(T, &mse));
    const double seconds = T->st.seconds + (pn_now() - T->t0);   /* the time so far */
    if (T->log) {
        fprintf(T->log, "{\"epoch\": %ld, \"step\": %ld, \"val_mse_vertex\": %.17g, "
                "\"seconds\": %.3f}\n", T->st.epoch, T->st.step, mse, seconds);
        fflush(T->log);
    }
    *worse = mse >= T->st.best_val;
    if (*worse) return PN_OK;
    T->st.best_val = mse;
    if (T->rank != 0) return PN_OK;   /* every rank knows the best; rank 0 keeps it */
    pn_ckpt_meta m = {0};
    const double before = T->st.seconds;
    T->st.seconds = seconds;          /* recorded as save_all does */
    s = model_meta(T, &m, T->last_epoch_loss, mse);
    T->st.seconds = before;
    if (s == PN_OK) s = pn_model_save(&T->M, T->best_path, &m);
    pn_ckpt_meta_free(&m);
    return s;
}

pn_status pn_train(const pn_train_options *o, pn_train_result *r) {
    pn_status s;
    trainer T;
    memset(r, 0, sizeof *r);
    r->best_val_mse = NAN;
    if ((s = trainer_init(&T, o)) != PN_OK) return s;
    const double t0 = T.t0 = pn_now();
    T.reads_before = T.Ltr.stats.reads;
    long steps_run = 0, samples_run = 0;
    int stop = 0, since_best = 0;   /* validations without a new best, this run */
    long total_steps = 0;
    if (o->steps > 0)   /* this run's steps: a resumed run counts from where it starts */
        total_steps = o->steps > T.st.step ? o->steps - T.st.step : 1;
    pn_progress prog;
    pn_progress_init(&prog, "train", total_steps);
    r->first_loss = NAN;
    if (o->steps > 0 && T.st.step >= o->steps) stop = 1;   /* resumed a finished run */
    while (!stop) {
        if (o->epochs > 0 && T.st.epoch >= o->epochs) break;
        PN_TRY(pn_train_plan_epoch(&T.plan, &T.Ltr, T.Bg, o->batch_mix, o->seed, T.st.epoch));
        if (!T.total_steps)   /* the schedule's horizon: --steps, else --epochs x this plan */
            T.total_steps = o->steps > 0 ? o->steps : o->epochs > 0 ? o->epochs * T.plan.n_batches
                                                                    : 0;
        double esum = 0;
        long en = 0;
        for (long bi = T.st.batch_pos; bi < T.plan.n_batches; bi++) {
            pn_model_losses l;
            double el = 0;
            T.who = "";
            if ((s = train_step(&T, (int)bi, &l, &el)) != PN_OK) {
                pn_error_prefix("step %ld (%s): ", T.st.step, T.who);
                goto fail;
            }
            T.st.step++;
            T.st.batch_pos = bi + 1;
            steps_run++;
            samples_run += T.plan.len[bi];
            esum += l.total;
            en++;
            const char *sid = T.d.subjects[T.Ltr.pair_subject[T.plan.pairs[T.plan.start[bi]]]].id;
            if (T.log) {
                fprintf(T.log, "{\"step\": %ld, \"epoch\": %ld, \"subject\": \"%s\", \"loss\": "
                        "%.17g, \"rec\": %.17g, \"normal\": %.17g, \"mse_vertex\": %.17g, "
                        "\"lr\": %.6g, \"grad_norm\": %.6g, \"seconds\": %.3f}\n", T.st.step,
                        T.st.epoch, sid, l.total, l.rec, l.normal, l.mse_vertex, T.A.lr,
                        T.grad_norm, T.st.seconds + el);
                fflush(T.log);
            }
            char extra[96];
            snprintf(extra, sizeof extra, "epoch %ld  loss %.4g", T.st.epoch, l.total);
            pn_progress_update(&prog, total_steps ? steps_run : T.st.step, extra);
            if ((o->steps > 0 && T.st.step >= o->steps) || (o->time_limit > 0 && el >= o->time_limit))
                stop = 1;
            if (o->checkpoint_steps > 0 && T.st.step % o->checkpoint_steps == 0)
                PN_TRY(save_all(&T, l.total));
            if (stop) break;
        }
        if (en) {
            T.last_epoch_loss = esum / en;
            if (!isfinite(r->first_loss)) r->first_loss = T.last_epoch_loss;
            r->last_loss = T.last_epoch_loss;
        }
        if (stop && T.st.batch_pos < T.plan.n_batches) break;   /* stopped mid-epoch */
        T.st.epoch++;
        T.st.batch_pos = 0;
        if (T.have_val && o->val_every > 0 && T.st.epoch % o->val_every == 0) {
            int worse = 0;
            PN_TRY(validate_and_keep_best(&T, &worse));
            since_best = worse ? since_best + 1 : 0;
            if (worse && o->patience > 0 && since_best >= o->patience) {
                stop = 1;
                r->stopped_early = 1;
            }
        }
        if (o->checkpoint_epochs > 0 && T.st.epoch % o->checkpoint_epochs == 0)
            PN_TRY(save_all(&T, T.last_epoch_loss));
    }
    {
        char extra[64];
        snprintf(extra, sizeof extra, "loss %.4g", T.last_epoch_loss);
        pn_progress_finish(&prog, extra);
    }
    double run_s = pn_now() - t0;
    PN_TRY(save_all(&T, T.last_epoch_loss));
    r->steps = T.st.step;
    r->epochs = T.st.epoch;
    r->seconds = run_s;
    r->best_val_mse = T.st.best_val;
    r->samples_per_second = run_s > 0 ? samples_run / run_s : 0;
    r->ranks = T.size;
    r->allreduce_seconds = pn_dist_allreduce_seconds();
    r->n_pairs = T.Ltr.n_pairs;
    for (int i = 0; i < T.Ltr.n_pairs; i++) r->pairs_in_ram += T.Ltr.Yc[i].nv > 0;
    r->bytes_in_ram = T.Ltr.stats.bytes_cached;
    r->target_reads = T.Ltr.stats.reads - T.reads_before;
    trainer_free(&T);
    return PN_OK;
fail:
    trainer_free(&T);
    return s;
}

pn_status pn_train_pairs_gradient(const pn_train_options *o, const int *pairs, int n, long step,
                                  pn_real *grad, long *n_params, pn_model_losses *l) {
    trainer T;
    pn_status s;
    if ((s = trainer_init(&T, o)) != PN_OK) return s;
    for (int i = 0; i < n; i++)
        if (pairs[i] < 0 || pairs[i] >= T.Ltr.n_pairs) {
            s = PN_FAIL(PN_ERR_INVALID, "pair %d out of range (%d training pairs)", pairs[i],
                        T.Ltr.n_pairs);
            goto done;
        }
    if (n_params) *n_params = T.M.P.total;
    T.st.step = step;
    pn_params_zero_grad(&T.M.P);
    if ((s = step_gradient(&T, pairs, n, n, l)) != PN_OK) goto done;
    if (grad) memcpy(grad, T.M.P.grad, (size_t)T.M.P.total * sizeof *grad);
done:
    trainer_free(&T);
    return s;
}
