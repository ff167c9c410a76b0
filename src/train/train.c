/* src/train/train.c — the training loop: per-subject or mixed batches, the recipe (lr schedule,
 * clipping, augmentation, pose blending, early stopping), Adam/AdamW, validation, exact resume
 * from an atomic state file, JSONL log, checkpoints (see train.h). */
#include "train/train.h"
#include "core/fileio.h"
#include "core/progress.h"
#include "data/loader.h"
#include "geom/operators.h"
#include "model/frame.h"
#include "model/model_io.h"
#include "nn/adam.h"
#include "nn/diffusion.h"
#include "train/dist.h"

#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>


#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

#define STATE_MAGIC   "PNTRAIN1"
#define TRY_RET(expr) do { pn_status s_ = (expr); if (s_ != PN_OK) return s_; } while (0)
#define STATE_VERSION 2u   /* 2: + global batch and ranks; version 1 files are read too */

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
        return PN_FAIL(PN_ERR_INVALID, "--recipe: '%s' is not default or paper", name);
    }
    o->lr = d.lr;
    o->batch = d.batch;
    o->adamw = d.adamw;
    o->weight_decay = d.weight_decay;
    o->clip = d.clip;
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

/* ---- the plan of one epoch -------------------------------------------------------------- */

typedef struct {
    int  n_batches;
    int *start, *len;   /* n_batches: a slice of `pairs` */
    int *pairs;         /* pair indices grouped by batch */
} epoch_plan;

static void plan_free(epoch_plan *p) {
    pn_free(p->start); pn_free(p->len); pn_free(p->pairs);
    memset(p, 0, sizeof *p);
}

static uint64_t mix64(uint64_t a, uint64_t b) {
    uint64_t x = a ^ (b + 0x9e3779b97f4a7c15ull + (a << 6) + (a >> 2));
    x ^= x >> 31; x *= 0x7fb5d329728ea185ull; x ^= x >> 27;
    return x;
}

static pn_status plan_epoch(epoch_plan *p, const pn_loader *L, int B, int mix, uint64_t seed,
                            long epoch) {
    plan_free(p);
    const int n = L->n_pairs, ns = L->d->n_subjects;
    p->pairs = pn_malloc_array((size_t)n, sizeof *p->pairs);
    p->start = pn_malloc_array((size_t)n, sizeof *p->start);
    p->len = pn_malloc_array((size_t)n, sizeof *p->len);
    int *sub = pn_malloc_array((size_t)n, sizeof *sub), *bs = pn_malloc_array((size_t)n, sizeof *bs);
    int *bl = pn_malloc_array((size_t)n, sizeof *bl), *order = pn_malloc_array((size_t)n, sizeof *order);
    if (!p->pairs || !p->start || !p->len || !sub || !bs || !bl || !order) {
        pn_free(sub); pn_free(bs); pn_free(bl); pn_free(order);
        plan_free(p);
        return PN_ERR_NOMEM;
    }
    pn_rng r;
    pn_rng_init(&r, mix64(seed, (uint64_t)epoch + 1));
    int pos = 0, nb = 0;
    if (mix == PN_BATCH_MIXED) {            /* all pairs shuffled, cut into batches */
        for (int i = 0; i < n; i++) p->pairs[i] = i;
        pn_rng_shuffle_int(&r, p->pairs, n);
        for (int a = 0; a < n; a += B, nb++) {
            p->start[nb] = a;
            p->len[nb] = n - a < B ? n - a : B;
        }
        p->n_batches = nb;
        pn_free(sub); pn_free(bs); pn_free(bl); pn_free(order);
        return PN_OK;
    }
    for (int s = 0; s < ns; s++) {          /* each subject's pairs, shuffled, cut into batches */
        int k = 0;
        for (int i = 0; i < n; i++) if (L->pair_subject[i] == s) sub[k++] = i;
        pn_rng_shuffle_int(&r, sub, k);
        for (int a = 0; a < k; a += B) {
            bs[nb] = pos + a;
            bl[nb] = k - a < B ? k - a : B;
            nb++;
        }
        memcpy(p->pairs + pos, sub, (size_t)k * sizeof *sub);
        pos += k;
    }
    for (int i = 0; i < nb; i++) order[i] = i;
    pn_rng_shuffle_int(&r, order, nb);      /* batches of all subjects in random order */
    for (int i = 0; i < nb; i++) { p->start[i] = bs[order[i]]; p->len[i] = bl[order[i]]; }
    p->n_batches = nb;
    pn_free(sub); pn_free(bs); pn_free(bl); pn_free(order);
    return PN_OK;
}

/* ---- training state --------------------------------------------------------------------- */

typedef pn_train_state train_state;

static void put_u64(FILE *f, uint64_t v) {
    unsigned char b[8];
    pn_put_le64(b, v);
    fwrite(b, 1, 8, f);
}
static void put_f64(FILE *f, double x) { uint64_t u; memcpy(&u, &x, 8); put_u64(f, u); }

static uint64_t hash_reals(uint64_t h, const pn_real *x, long n) {
    return pn_hash64(h, x, (size_t)n * sizeof *x);
}

static pn_status state_write(const char *path, const train_state *st, const pn_model *M,
                             const pn_adam *A, uint64_t seed, int gbatch, int ranks) {
    pn_atomic_file a;
    pn_status s = pn_atomic_open(&a, path);
    if (s != PN_OK) return s;
    unsigned char hdr[8];
    memcpy(hdr, STATE_MAGIC, 8);
    fwrite(hdr, 1, 8, a.f);
    uint64_t h = PN_HASH_INIT;
    uint64_t head[10] = {STATE_VERSION, sizeof(pn_real), seed, (uint64_t)st->step,
                         (uint64_t)st->epoch, (uint64_t)st->batch_pos, (uint64_t)A->t,
                         (uint64_t)M->P.total, (uint64_t)gbatch, (uint64_t)ranks};
    double dh[2] = {st->best_val, st->seconds};
    for (int i = 0; i < 10; i++) put_u64(a.f, head[i]);
    for (int i = 0; i < 4; i++) put_u64(a.f, st->rng.s[i]);
    for (int i = 0; i < 2; i++) put_f64(a.f, dh[i]);
    h = pn_hash64(h, head, sizeof head);
    h = pn_hash64(h, st->rng.s, sizeof st->rng.s);
    h = pn_hash64(h, dh, sizeof dh);
    fwrite(M->P.data, sizeof(pn_real), (size_t)M->P.total, a.f);   /* host order: little endian */
#ifdef PN_TEST_HOOKS
    /* Test hook, compiled only into the test build's `pandas-hooks` (tests/test_train.c): die by
     * SIGKILL halfway through the write of the state of step N, to prove that an interrupted
     * checkpoint never corrupts the previous one. */
    const char *kill_at = getenv("PANDAS_TEST_KILL_IN_STATE_WRITE");
    if (kill_at && atol(kill_at) == st->step) {
        fflush(a.f);
        raise(SIGKILL);
    }
#endif
    fwrite(A->m, sizeof(pn_real), (size_t)M->P.total, a.f);
    fwrite(A->v, sizeof(pn_real), (size_t)M->P.total, a.f);
    h = hash_reals(h, M->P.data, M->P.total);
    h = hash_reals(h, A->m, M->P.total);
    h = hash_reals(h, A->v, M->P.total);
    put_u64(a.f, h);
    return pn_atomic_commit(&a);
}

/* gbatch, ranks: this run's global batch and ranks; a state of another global batch is refused
 * (the position in the epoch counts global batches), another number of ranks is fine. */
static pn_status state_read(const char *path, train_state *st, pn_model *M, pn_adam *A,
                            uint64_t seed, int gbatch, int ranks) {
    unsigned char *d;
    size_t n;
    pn_status s = pn_read_file(path, (size_t)1 << 36, &d, &n);
    if (s != PN_OK) {
        pn_error_prefix("--resume: ");
        return s;
    }
    s = pn_train_state_parse(st, M, A, seed, gbatch, ranks, path, d, n);
    pn_free(d);
    return s;
}

pn_status pn_train_state_parse(pn_train_state *st, pn_model *M, pn_adam *A, uint64_t seed,
                               int gbatch, int ranks, const char *path, const unsigned char *d,
                               size_t n) {
    pn_status s = PN_OK;
    const long total = M->P.total;
    size_t need = 8 + 8 * 8 + 4 * 8 + 2 * 8 + 3 * (size_t)total * sizeof(pn_real) + 8;
    if (n < 8 || memcmp(d, STATE_MAGIC, 8) != 0) {
        s = PN_FAIL(PN_ERR_FORMAT, "%s: not a pandas training state", path);
        goto done;
    }
    const unsigned char *p = d + 8;
    uint64_t head[10] = {0};
    head[0] = n >= 16 ? pn_le64(p) : 0;
    const int nhead = head[0] == 1 ? 8 : 10;   /* version 1: no global batch, no ranks */
    for (int i = 1; i < nhead && n >= 8 + 8 * (size_t)(i + 1); i++) head[i] = pn_le64(p + 8 * i);
    need += 8 * (size_t)(nhead - 8);
    if (head[0] != STATE_VERSION && head[0] != 1) {
        s = PN_FAIL(PN_ERR_FORMAT, "%s: training state version %llu, this build reads %u", path,
                    (unsigned long long)head[0], STATE_VERSION);
        goto done;
    }
    if (head[1] != sizeof(pn_real) || head[7] != (uint64_t)total) {
        s = PN_FAIL(PN_ERR_INVALID, "%s: the state is of a model with %llu parameters (%llu-byte "
                    "reals); the model options give %ld (%zu-byte): resume with the same options",
                    path, (unsigned long long)head[7], (unsigned long long)head[1], total,
                    sizeof(pn_real));
        goto done;
    }
    if (n != need) {
        s = PN_FAIL(PN_ERR_FORMAT, "%s: %zu bytes, expected %zu (truncated?)", path, n, need);
        goto done;
    }
    if (head[2] != seed) {
        s = PN_FAIL(PN_ERR_INVALID, "%s: trained with --seed %llu, resumed with %llu", path,
                    (unsigned long long)head[2], (unsigned long long)seed);
        goto done;
    }
    if (gbatch > 0 && head[8] != 0 && head[8] != (uint64_t)gbatch) {
        s = PN_FAIL(PN_ERR_INVALID, "%s: trained with a global batch of %llu targets per step (%llu "
                    "rank(s) x --batch %llu); this run has %d rank(s) x --batch %d = %d: the position "
                    "in the epoch counts global batches, so resume with ranks x --batch = %llu (any "
                    "number of ranks that divides it)", path, (unsigned long long)head[8],
                    (unsigned long long)head[9],
                    (unsigned long long)(head[9] ? head[8] / head[9] : head[8]), ranks,
                    gbatch / ranks, gbatch, (unsigned long long)head[8]);
        goto done;
    }
    p += 8 * (size_t)nhead;
    for (int i = 0; i < 4; i++) st->rng.s[i] = pn_le64(p + 8 * i);
    p += 32;
    double dh[2];
    for (int i = 0; i < 2; i++) { uint64_t u = pn_le64(p + 8 * i); memcpy(&dh[i], &u, 8); }
    p += 16;
    const size_t bytes = (size_t)total * sizeof(pn_real);
    memcpy(M->P.data, p, bytes);
    memcpy(A->m, p + bytes, bytes);
    memcpy(A->v, p + 2 * bytes, bytes);
    p += 3 * bytes;
    uint64_t h = PN_HASH_INIT;
    h = pn_hash64(h, head, sizeof head);
    h = pn_hash64(h, st->rng.s, sizeof st->rng.s);
    h = pn_hash64(h, dh, sizeof dh);
    h = hash_reals(h, M->P.data, total);
    h = hash_reals(h, A->m, total);
    h = hash_reals(h, A->v, total);
    if (h != pn_le64(p)) {
        s = PN_FAIL(PN_ERR_FORMAT, "%s: checksum mismatch (corrupt training state)", path);
        goto done;
    }
    st->step = (long)head[3];
    st->epoch = (long)head[4];
    st->batch_pos = (long)head[5];
    A->t = (long)head[6];
    st->best_val = dh[0];
    st->seconds = dh[1];
done:
    return s;
}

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
        s = state_write(T->state_path, &T->st, &T->M, &T->A, T->o->seed, T->Bg, T->size);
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
    plan_free(&T->plan);
    pn_adam_free(&T->A);
    pn_model_ws_free(&T->ws);
    pn_model_free(&T->M);
    pn_loader_free(&T->Lval);
    pn_loader_free(&T->Ltr);
    pn_dataset_free(&T->d);
    if (T->log) fclose(T->log);
}

/* The forward passes clamp the diffusion times in place (nn/diffusion.h, as the reference does);
 * a rank whose share of a step or of the validation is empty runs no forward, so every rank
 * applies that projection itself — at the start and after each Adam step — and the replicas stay
 * identical (the clamps inside the forwards then change nothing). */
static void clamp_diffusion_times(pn_model *M) {
    const pn_diffnet *nets[2] = {&M->enc, &M->enc_def};
    for (int k = 0; k < 2; k++)
        for (int b = 0; b < nets[k]->cfg.n_block; b++)
            pn_diffusion_clamp_times(M->P.data + nets[k]->blk[b].t, nets[k]->cfg.C_width);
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
    clamp_diffusion_times(&T->M);
    return PN_OK;
}

/* The recipe options' ranges (the CLI checks them too; the library's callers may not). */
static pn_status recipe_options_check(const pn_train_options *o) {
    if (o->patience > 0 && o->val_every <= 0)
        return PN_FAIL(PN_ERR_INVALID, "--patience needs validation (--val-every >= 1)");
    if (!(o->aug_scale >= 0 && o->aug_scale < 0.5))
        return PN_FAIL(PN_ERR_INVALID, "--aug-scale %g must be in [0, 0.5)", o->aug_scale);
    if (!(o->aug_rotate_deg >= 0 && o->aug_rotate_deg <= 180))
        return PN_FAIL(PN_ERR_INVALID, "--aug-rotate %g must be in [0, 180]", o->aug_rotate_deg);
    if (!(o->blend_prob >= 0 && o->blend_prob <= 1))
        return PN_FAIL(PN_ERR_INVALID, "--blend %g must be in [0, 1]", o->blend_prob);
    if (!(o->identity_prob >= 0 && o->identity_prob <= 1))
        return PN_FAIL(PN_ERR_INVALID, "identity probability %g must be in [0, 1]",
                       o->identity_prob);
    if (!(o->blend_rest_prob >= 0 && o->blend_rest_prob <= 1))
        return PN_FAIL(PN_ERR_INVALID, "rest-blend probability %g must be in [0, 1]",
                       o->blend_rest_prob);
    if (o->lr_schedule == PN_LR_STEP && o->lr_step_every <= 0)
        return PN_FAIL(PN_ERR_INVALID, "--schedule step needs --lr-step N (N >= 1)");
    if (!(o->lr_min >= 0 && o->lr_min <= 1))
        return PN_FAIL(PN_ERR_INVALID, "--lr-min %g must be in [0, 1]", o->lr_min);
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
    if (o->batch < 1) return PN_FAIL(PN_ERR_INVALID, "--batch %d must be >= 1", o->batch);
    if ((long)o->batch * T->size > 1L << 30)
        return PN_FAIL(PN_ERR_INVALID, "--batch %d x %d ranks is too large", o->batch, T->size);
    T->Bg = o->batch * T->size;
    if (!(o->lr > 0)) return PN_FAIL(PN_ERR_INVALID, "--lr %g must be > 0", o->lr);
    TRY_RET(recipe_options_check(o));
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
        s = T->rank == 0 ? state_read(T->state_path, &T->st, &T->M, &T->A, o->seed, T->Bg, T->size)
                         : PN_OK;
        int ok = s == PN_OK;
        if (pn_dist_bcast(&ok, sizeof ok, 0) != PN_OK) ok = 0;
        if (!ok) {
            if (T->rank != 0)
                s = PN_FAIL(PN_ERR_INVALID, "--resume: rank 0 could not read %s (its message says "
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

/* Dropout streams derived from (seed, step, what), not drawn from one sequential stream: the
 * source encoders of subject `subj` in step `step` draw from key (step, 2 subj + 1), the target of
 * pair `pair` from key (step, 2 pair + 2).  Every rank holding targets of the same subject in a
 * step so draws the source's mask a single process would draw, and a target's mask does not
 * depend on which rank runs it: N ranks x --batch B is one process with --batch N B, dropout on. */
static void dropout_rng(pn_rng *r, uint64_t seed, long step, uint64_t what) {
    pn_rng_init(r, mix64(mix64(seed ^ 0xd20f0u, (uint64_t)step), what));
}

/* The augmentation stream of subject `subj` in step `step`, and the blending stream of pair
 * `pair`: keyed like dropout_rng (other tags), so that every rank holding targets of a subject
 * in a step draws the same rotation and scale a single process would, and a target's blend does
 * not depend on which rank runs it. */
static void recipe_rng(pn_rng *r, uint64_t seed, long step, uint64_t tag, uint64_t what) {
    pn_rng_init(r, mix64(mix64(mix64(seed ^ 0xa06b1e9du, tag), (uint64_t)step), what));
}

/* A random rotation R (angle uniform in [-max_deg, max_deg] about a uniformly random axis;
 * Rodrigues) and scale uniform in [1-a, 1+a]. */
static void draw_augmentation(const pn_train_options *o, pn_rng *r, double R[9], double *scale) {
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
static void augment_input(pn_real *x, int nv, int C_in, const double R[9], double scale,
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

/* A blended target (1-t) Y_a + t Y_b with its own operators (no Poisson factor, as the loader's
 * targets).  Y.V owned; Y.F borrowed from the subject's template (registered: the same faces),
 * which stays in RAM, whereas Y_a's may be the loader's re-read buffer that reading Y_b reuses. */
typedef struct {
    pn_mesh      Y;
    pn_operators op;
} blended_target;

static void blended_free(blended_target *b) {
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
static pn_status blended_target_draw(trainer *T, int pair, const pn_pair *pa, blended_target *bt) {
    pn_status s;
    memset(bt, 0, sizeof *bt);
    const int sj = pa->subject, np = T->subj_npairs[sj];
    pn_rng r;
    if (T->o->blend_rest_prob > 0) {
        recipe_rng(&r, T->o->seed, T->st.step, 3, (uint64_t)pair);
        if (pn_rng_uniform(&r) < T->o->blend_rest_prob) {
            const double t = pn_rng_uniform(&r);
            if ((s = blended_target_copy(pa, bt)) != PN_OK) return s;
            return blended_target_finish(T, pa->X->V, t, bt);
        }
    }
    if (!(T->o->blend_prob > 0)) return PN_OK;
    recipe_rng(&r, T->o->seed, T->st.step, 2, (uint64_t)pair);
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
static int identity_target_drawn(const trainer *T, int pair) {
    if (T->o->identity_prob <= 0) return 0;
    pn_rng r;
    recipe_rng(&r, T->o->seed, T->st.step, 4, (uint64_t)pair);
    return pn_rng_uniform(&r) < T->o->identity_prob;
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
        recipe_rng(&r, o->seed, T->st.step, 1, (uint64_t)subj);
        draw_augmentation(o, &r, R, &scale);
        for (int v = 0; v < mX->mesh->nv; v++)
            for (int k = 0; k < 3; k++) c[k] += mX->mesh->V[3 * v + k] / mX->mesh->nv;
        augment_input(mX->x, mX->mesh->nv, mX->C_in, R, scale, c);
    }
    dropout_rng(&r, o->seed, T->st.step, 2 * (uint64_t)subj + 1);
    if ((s = pn_model_step_begin(&T->M, &T->ws, mX, n_g, &r)) != PN_OK) goto done;
    for (int k = i0; k < n; k++) {
        if (T->Ltr.pair_subject[pairs[k]] != subj) continue;
        pn_pair p;
        pn_model_mesh mY;
        blended_target bt;
        memset(&bt, 0, sizeof bt);
        if ((s = pn_loader_get(&T->Ltr, pairs[k], &p)) != PN_OK) goto fail;
        T->who = p.name;
        if (identity_target_drawn(T, pairs[k])) {
            p.Y = p.X;
            p.ops_Y = p.ops_X;
        } else if (o->blend_prob > 0 || o->blend_rest_prob > 0) {
            if ((s = blended_target_draw(T, pairs[k], &p, &bt)) != PN_OK) goto fail;
            if (bt.Y.V) { p.Y = &bt.Y; p.ops_Y = &bt.op; }
        }
        s = pn_model_mesh_init(&mY, &T->M, p.Y, p.ops_Y);
        if (s == PN_OK) {
            if (aug) augment_input(mY.x, mY.mesh->nv, mY.C_in, R, scale, c);
            pn_model_mesh_align_signs(&mY, mX);
            dropout_rng(&r, o->seed, T->st.step, 2 * (uint64_t)pairs[k] + 2);
            s = pn_model_step_target(&T->M, &T->ws, &mY, &r, lg);
            pn_model_mesh_free(&mY);
        }
        blended_free(&bt);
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
    T->grad_norm = T->o->clip > 0 ? pn_params_clip_grad_norm(&T->M.P, T->o->clip)
                                  : pn_params_grad_norm(&T->M.P);   /* before clipping */
    T->A.lr = pn_train_lr_at(T->o, T->st.step, T->total_steps);
    pn_adam_step(&T->A, T->M.P.data, T->M.P.grad);
    clamp_diffusion_times(&T->M);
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
        PN_TRY(plan_epoch(&T.plan, &T.Ltr, T.Bg, o->batch_mix, o->seed, T.st.epoch));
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
