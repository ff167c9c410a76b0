/* src/train/experiment.c — `pandas experiment`: configurations x seeds trained under one budget,
 * evaluated beside the baselines, written as report.md / report.json / figures (experiment.h). */
#include "train/experiment.h"
#include "core/fileio.h"
#include "core/progress.h"
#include "data/dataset.h"
#include "edit/session.h"
#include "geom/arap.h"
#include "model/metrics.h"
#include "model/model_io.h"
#include "render/render.h"
#include "train/baselines.h"
#include "train/evaluate.h"
#include "train/train.h"

#include <cjson/cJSON.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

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

static pn_model_config base_config(const pn_experiment_options *o) {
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
    pn_model_config c = base_config(o);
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

/* ---- evaluation items ----------------------------------------------------------------------- */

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

static void items_free(items *it) {
    for (int i = 0; i < it->n_seq; i++) {
        seq_item *s = &it->seq[i];
        for (int k = 0; k < s->n; k++) pn_free(s->file[k]);
        pn_free(s->file); pn_free(s->t); pn_free(s->name); pn_free(s->tmpl);
    }
    for (int i = 0; i < it->n_part; i++) {
        part_item *p = &it->part[i];
        pn_free(p->name); pn_free(p->tmpl); pn_free(p->full); pn_free(p->gt); pn_free(p->mask);
    }
    for (int i = 0; i < it->n_rec; i++) {
        pn_free(it->rec[i].tmpl); pn_free(it->rec[i].target); pn_free(it->rec[i].name);
    }
    pn_free(it->seq); pn_free(it->part); pn_free(it->rec);
    memset(it, 0, sizeof *it);
}

static char *item_path(const pn_dataset *d, const pn_dataset_item *x) {
    char buf[4096];
    if (pn_dataset_item_path(d, x, buf, sizeof buf) != PN_OK) return NULL;
    return pn_strdup(buf);
}

static int file_exists(const char *p) {
    struct stat st;
    return stat(p, &st) == 0 && S_ISREG(st.st_mode);
}

/* Mask file for part `part` of subject sid: a manifest mask of that name (and subject), else
 * DIR/masks/<part>.npy, else DIR/masks/<sid>_<part>.npy; NULL when none. */
static char *find_mask(const pn_dataset *d, const char *sid, const char *part) {
    char buf[4096];
    for (int i = 0; i < d->n_masks; i++) {
        const pn_dataset_mask *m = &d->masks[i];
        if (strcmp(m->name, part) || (m->subject_id && *m->subject_id && strcmp(m->subject_id, sid)))
            continue;
        snprintf(buf, sizeof buf, "%s%s%s", d->root, *d->root ? "/" : "", m->file);
        if (file_exists(buf)) return pn_strdup(buf);
    }
    snprintf(buf, sizeof buf, "%s%smasks/%s.npy", d->root, *d->root ? "/" : "", part);
    if (file_exists(buf)) return pn_strdup(buf);
    snprintf(buf, sizeof buf, "%s%smasks/%s_%s.npy", d->root, *d->root ? "/" : "", sid, part);
    if (file_exists(buf)) return pn_strdup(buf);
    return NULL;
}

static int find_target(const pn_dataset_subject *s, const char *pose) {
    size_t n = strlen(s->id);
    for (int i = 0; i < s->n_targets; i++) {
        const char *nm = s->targets[i].name;
        if (!strncmp(nm, s->id, n) && nm[n] == '_' && !strcmp(nm + n + 1, pose)) return i;
    }
    return -1;
}

static pn_status collect_items(const pn_dataset *d, items *it) {
    memset(it, 0, sizeof *it);
    int nt = 0;
    for (int i = 0; i < d->n_subjects; i++)
        if (d->subjects[i].split == PN_SPLIT_TEST) nt += d->subjects[i].n_targets;
    it->rec = pn_calloc((size_t)nt + 1, sizeof *it->rec);
    it->part = pn_calloc((size_t)nt + 1, sizeof *it->part);
    it->seq = pn_calloc((size_t)d->n_sequences + 1, sizeof *it->seq);
    if (!it->rec || !it->part || !it->seq) return PN_ERR_NOMEM;
    for (int i = 0; i < d->n_subjects; i++) {
        const pn_dataset_subject *s = &d->subjects[i];
        if (s->split != PN_SPLIT_TEST) continue;
        size_t n = strlen(s->id);
        for (int k = 0; k < s->n_targets; k++) {
            rec_item *r = &it->rec[it->n_rec++];
            r->tmpl = item_path(d, &s->tmpl);
            r->target = item_path(d, &s->targets[k]);
            r->name = pn_strdup(s->targets[k].name);
            if (!r->tmpl || !r->target || !r->name) return PN_ERR_NOMEM;
            const char *nm = s->targets[k].name;
            if (strncmp(nm, s->id, n) || nm[n] != '_') continue;
            const char *pose = nm + n + 1;
            char base[512], part[128];
            size_t L = strlen(pose);
            int full = -1;
            part[0] = 0;
            const char *dash = strrchr(pose, '-');
            if (dash && L > 4 && !strcmp(pose + L - 4, "only") && (size_t)(dash - pose) < sizeof base &&
                L - (size_t)(dash - pose) - 5 < sizeof part) {   /* <base>-<part>only */
                memcpy(base, pose, (size_t)(dash - pose));
                base[dash - pose] = 0;
                snprintf(part, sizeof part, "%.*s", (int)(L - (size_t)(dash - pose) - 5), dash + 1);
                full = find_target(s, base);
            } else if (dash && !strcmp(dash, "-flex") && (size_t)(dash - pose) < sizeof part &&
                       strncmp(pose, "thumb", 5)) {              /* <finger>-flex: fist on a finger */
                snprintf(part, sizeof part, "%.*s", (int)(dash - pose), pose);
                full = find_target(s, "fist");
            }
            if (full < 0 || !part[0]) continue;
            char *mask = find_mask(d, s->id, part);
            if (!mask) continue;
            part_item *p = &it->part[it->n_part++];
            p->mask = mask;
            p->name = pn_strdup(nm);
            p->tmpl = item_path(d, &s->tmpl);
            p->full = item_path(d, &s->targets[full]);
            p->gt = item_path(d, &s->targets[k]);
            if (!p->name || !p->tmpl || !p->full || !p->gt) return PN_ERR_NOMEM;
        }
    }
    for (int q = 0; q < d->n_sequences; q++) {
        const pn_dataset_sequence *sq = &d->sequences[q];
        if (sq->subject < 0 || d->subjects[sq->subject].split != PN_SPLIT_TEST || sq->n_frames < 2)
            continue;
        const pn_dataset_subject *s = &d->subjects[sq->subject];
        int ok = 1;
        for (int k = 0; k < sq->n_frames; k++) ok &= sq->frames[k].target >= -1;
        if (!ok) continue;
        seq_item *si = &it->seq[it->n_seq++];
        si->name = pn_strdup(sq->name);
        si->tmpl = item_path(d, &s->tmpl);
        si->file = pn_calloc((size_t)sq->n_frames, sizeof *si->file);
        si->t = pn_calloc((size_t)sq->n_frames, sizeof *si->t);
        if (!si->name || !si->tmpl || !si->file || !si->t) return PN_ERR_NOMEM;
        si->n = sq->n_frames;
        for (int k = 0; k < sq->n_frames; k++) {
            int tg = sq->frames[k].target;
            si->file[k] = item_path(d, tg < 0 ? &s->tmpl : &s->targets[tg]);
            si->t[k] = sq->frames[k].t;
            if (!si->file[k]) return PN_ERR_NOMEM;
        }
        it->n_frames += si->n;
    }
    return PN_OK;
}

/* ---- results -------------------------------------------------------------------------------- */

enum { M_REC_MSE, M_REC_CD, M_REC_HD, M_REC_SD, M_INT_MSE, M_INT_CD, M_PART_IN, M_PART_OUT,
       M_PART_EDGE, M_PART_AREA, M_PART_NORMAL, M_STEPS, M_SECONDS, M_N };
static const char *metric_key[M_N] = {
    "recon_mse", "recon_chamfer", "recon_hausdorff", "recon_pose_sd", "interp_mse",
    "interp_chamfer", "partial_mse_inside", "partial_mse_outside", "partial_edge",
    "partial_area", "partial_normal_deg", "steps", "train_seconds"};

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

static pn_status result_init(result *r, const items *it) {
    memset(r, 0, sizeof *r);
    for (int k = 0; k < M_N; k++) r->m[k] = NAN;
    r->frame_mse = pn_malloc_array((size_t)it->n_frames + 1, sizeof *r->frame_mse);
    r->frame_cd = pn_malloc_array((size_t)it->n_frames + 1, sizeof *r->frame_cd);
    r->seq_mse = pn_malloc_array((size_t)it->n_seq + 1, sizeof *r->seq_mse);
    r->part_in = pn_malloc_array((size_t)it->n_part + 1, sizeof *r->part_in);
    r->rec_mse = pn_malloc_array((size_t)it->n_rec + 1, sizeof *r->rec_mse);
    if (!r->frame_mse || !r->frame_cd || !r->seq_mse || !r->part_in || !r->rec_mse)
        return PN_ERR_NOMEM;
    for (int k = 0; k < it->n_rec; k++) r->rec_mse[k] = NAN;
    for (int k = 0; k < it->n_frames; k++) r->frame_mse[k] = r->frame_cd[k] = NAN;
    for (int k = 0; k < it->n_seq; k++) r->seq_mse[k] = NAN;
    for (int k = 0; k < it->n_part; k++) r->part_in[k] = NAN;
    return PN_OK;
}

static void result_free(result *r) {
    pn_free(r->frame_mse); pn_free(r->frame_cd); pn_free(r->seq_mse); pn_free(r->part_in);
    pn_free(r->rec_mse);
    pn_free(r->fig_part); pn_free(r->fig_interp);
    memset(r, 0, sizeof *r);
}

static double *copy_v(const double *V, int nv) {
    double *c = pn_malloc_array((size_t)nv * 3, sizeof *c);
    if (c) memcpy(c, V, (size_t)nv * 3 * sizeof *c);
    return c;
}

/* Centred copies for the Chamfer distance of full shapes. */
static double chamfer_centred(const double *A, const double *B, int n, double *scratch) {
    double ma[3] = {0, 0, 0}, mb[3] = {0, 0, 0};
    for (int v = 0; v < n; v++)
        for (int k = 0; k < 3; k++) { ma[k] += A[3 * v + k] / n; mb[k] += B[3 * v + k] / n; }
    double *a = scratch, *b = scratch + 3L * n;
    for (int v = 0; v < n; v++)
        for (int k = 0; k < 3; k++) { a[3 * v + k] = A[3 * v + k] - ma[k]; b[3 * v + k] = B[3 * v + k] - mb[k]; }
    return pn_chamfer_distance(a, n, b, n);
}

/* ---- methods: a producer of the shapes of every item ------------------------------------------
 * kind 0 identity, 1 linear, 2 ARAP, 3 a trained model (path). */
enum { METH_IDENTITY, METH_LINEAR, METH_ARAP, METH_MODEL };

static pn_status eval_sequences(int kind, const char *model, const pn_experiment_options *o,
                                const items *it, result *r) {
    pn_status s = PN_OK;
    int f0 = 0;
    double sum_mse = 0, sum_cd = 0;
    long n_mid = 0;
    for (int q = 0; q < it->n_seq; q++) {
        const seq_item *si = &it->seq[q];
        pn_edit_session ses;
        pn_mesh X = {0}, Y0 = {0}, Yl = {0}, G = {0};
        pn_real *z = NULL, *Z = NULL;
        double *V = NULL, *scr = NULL;
        memset(&ses, 0, sizeof ses);
        const double t0 = si->t[0], tl = si->t[si->n - 1];
        const int from_x = !strcmp(si->file[0], si->tmpl);   /* first frame = the template */
        if (kind == METH_MODEL) {
            PN_TRY(pn_edit_session_open(&ses, model, si->tmpl, o->cache_dir));
            z = pn_calloc(2 * (size_t)ses.e.r, sizeof *z);   /* zA (0 from X), zB */
            if (!z) { s = PN_ERR_NOMEM; goto fail; }
            if (!from_x) PN_TRY(pn_edit_session_code(&ses, si->file[0], z));
            PN_TRY(pn_edit_session_code(&ses, si->file[si->n - 1], z + ses.e.r));
        }
        PN_TRY(pn_mesh_read(&X, si->tmpl));
        PN_TRY(pn_mesh_read(&Y0, si->file[0]));
        PN_TRY(pn_mesh_read(&Yl, si->file[si->n - 1]));
        V = pn_malloc_array((size_t)X.nv * 3, sizeof *V);
        scr = pn_malloc_array((size_t)X.nv * 6, sizeof *scr);
        if (!V || !scr) { s = PN_ERR_NOMEM; goto fail; }
        double seq_sum = 0;
        int seq_n = 0;
        for (int k = 0; k < si->n; k++) {
            double a = tl != t0 ? (si->t[k] - t0) / (tl - t0) : 0;
            PN_TRY(pn_mesh_read(&G, si->file[k]));
            if (G.nv != X.nv) {
                s = PN_FAIL(PN_ERR_INVALID, "%s: %d vertices, its template has %d", si->file[k],
                            G.nv, X.nv);
                goto fail;
            }
            if (kind == METH_MODEL) {
                PN_TRY(pn_edit_partial(&ses.e, from_x ? NULL : z, z + ses.e.r, a, NULL,
                                       o->residual ? PN_EDIT_RESIDUAL : PN_EDIT_PLAIN, V));
            } else if (kind == METH_LINEAR) {
                pn_baseline_linear(V, Y0.V, Yl.V, X.nv, a);
            } else {
                memcpy(V, X.V, 3 * (size_t)X.nv * sizeof *V);
            }
            double mse = pn_mse_vertex(V, G.V, X.nv, 1), cd = chamfer_centred(V, G.V, X.nv, scr);
            r->frame_mse[f0 + k] = mse;
            r->frame_cd[f0 + k] = cd;
            if (si->t[k] > t0 && si->t[k] < tl) {
                seq_sum += mse;
                seq_n++;
                sum_mse += mse;
                sum_cd += cd;
                n_mid++;
                if (q == 0 && !r->fig_interp && 2 * seq_n >= si->n - 2)
                    r->fig_interp = copy_v(V, X.nv);
            }
            pn_mesh_free(&G);
        }
        r->seq_mse[q] = seq_n ? seq_sum / seq_n : NAN;
        f0 += si->n;
    fail:
        pn_mesh_free(&G); pn_mesh_free(&X); pn_mesh_free(&Y0); pn_mesh_free(&Yl);
        pn_free(z); pn_free(Z); pn_free(V); pn_free(scr);
        pn_edit_session_free(&ses);
        if (s != PN_OK) return s;
    }
    r->m[M_INT_MSE] = n_mid ? sum_mse / n_mid : NAN;
    r->m[M_INT_CD] = n_mid ? sum_cd / n_mid : NAN;
    return PN_OK;
}

static pn_status eval_partials(int kind, const char *model, const pn_experiment_options *o,
                               const items *it, result *r) {
    pn_status s = PN_OK;
    double acc[5] = {0, 0, 0, 0, 0};
    int n = 0;
    for (int q = 0; q < it->n_part; q++) {
        const part_item *p = &it->part[q];
        pn_edit_session ses;
        pn_mesh X = {0}, Y = {0}, G = {0};
        pn_real *z = NULL;
        double *V = NULL, *m = NULL;
        uint8_t *vsel = NULL, *fsel = NULL;
        memset(&ses, 0, sizeof ses);
        PN_TRY(pn_mesh_read(&X, p->tmpl));
        PN_TRY(pn_mesh_read(&Y, p->full));
        PN_TRY(pn_mesh_read(&G, p->gt));
        if (Y.nv != X.nv || G.nv != X.nv) {
            s = PN_FAIL(PN_ERR_INVALID, "%s: not registered to its template %s", p->gt, p->tmpl);
            goto fail;
        }
        V = pn_malloc_array((size_t)X.nv * 3, sizeof *V);
        m = pn_malloc_array((size_t)X.nf, sizeof *m);
        vsel = pn_calloc((size_t)X.nv, 1);
        fsel = pn_calloc((size_t)X.nf, 1);
        if (!V || !m || !vsel || !fsel) { s = PN_ERR_NOMEM; goto fail; }
        PN_TRY(pn_mask_read(p->mask, &X, 0, PN_MASK_ANY, NULL, 0, m));
        for (int t = 0; t < X.nf; t++)
            if (m[t] >= 0.5) {
                fsel[t] = 1;
                for (int k = 0; k < 3; k++) vsel[X.F[3 * t + k]] = 1;
            }
        if (kind == METH_MODEL) {
            PN_TRY(pn_edit_session_open(&ses, model, p->tmpl, o->cache_dir));
            z = pn_malloc_array((size_t)ses.e.r, sizeof *z);
            if (!z) { s = PN_ERR_NOMEM; goto fail; }
            PN_TRY(pn_edit_session_code(&ses, p->full, z));
            ses.e.frame = o->parent_frame ? PN_EDIT_FRAME_PARENT : PN_EDIT_FRAME_WORLD;
            PN_TRY(pn_edit_partial(&ses.e, NULL, z, 1.0, m,
                                   o->residual ? PN_EDIT_RESIDUAL : PN_EDIT_PLAIN, V));
        } else if (kind == METH_ARAP) {
            PN_TRY(pn_baseline_arap_partial(&X, &Y, m, V, NULL, NULL));
        } else {
            memcpy(V, X.V, 3 * (size_t)X.nv * sizeof *V);
        }
        double in, out;
        pn_mse_vertex_split(V, G.V, X.nv, vsel, &in, &out);
        pn_distortion dd = pn_mesh_distortion(V, G.V, X.F, X.nf, fsel);
        r->part_in[q] = in;
        acc[0] += in; acc[1] += out; acc[2] += dd.edge; acc[3] += dd.area; acc[4] += dd.normal_deg;
        n++;
        if (q == 0 && !r->fig_part) r->fig_part = copy_v(V, X.nv);
    fail:
        pn_mesh_free(&X); pn_mesh_free(&Y); pn_mesh_free(&G);
        pn_free(z); pn_free(V); pn_free(m); pn_free(vsel); pn_free(fsel);
        pn_edit_session_free(&ses);
        if (s != PN_OK) {
            pn_error_prefix("partial %s: ", p->name);
            return s;
        }
    }
    for (int k = 0; k < 5; k++) r->m[M_PART_IN + k] = n ? acc[k] / n : NAN;
    return PN_OK;
}

static pn_status eval_recon_identity(const items *it, result *r) {
    double s_mse = 0, s_cd = 0, s_hd = 0, s_sq = 0;
    int n = 0;
    for (int q = 0; q < it->n_rec; q++) {
        pn_mesh X = {0}, Y = {0};
        pn_status s = pn_mesh_read(&X, it->rec[q].tmpl);
        if (s == PN_OK) s = pn_mesh_read(&Y, it->rec[q].target);
        double *scr = s == PN_OK ? pn_malloc_array((size_t)X.nv * 6, sizeof *scr) : NULL;
        if (s == PN_OK && !scr) s = PN_ERR_NOMEM;
        if (s == PN_OK && Y.nv != X.nv)
            s = PN_FAIL(PN_ERR_INVALID, "%s: not registered to %s", it->rec[q].target, it->rec[q].tmpl);
        if (s == PN_OK) {
            double mse = pn_mse_vertex(X.V, Y.V, X.nv, 1);
            r->rec_mse[q] = mse;
            s_mse += mse;
            s_sq += mse * mse;
            s_cd += chamfer_centred(X.V, Y.V, X.nv, scr);
            double *a = scr, *b = scr + 3L * X.nv;   /* centred by chamfer_centred */
            s_hd += pn_hausdorff_distance(a, X.nv, b, X.nv);
            n++;
        }
        pn_free(scr);
        pn_mesh_free(&X);
        pn_mesh_free(&Y);
        if (s != PN_OK) return s;
    }
    if (n) {
        r->m[M_REC_MSE] = s_mse / n;
        r->m[M_REC_CD] = s_cd / n;
        r->m[M_REC_HD] = s_hd / n;
        double var = n > 1 ? (s_sq - s_mse * s_mse / n) / (n - 1) : 0;
        r->m[M_REC_SD] = sqrt(var > 0 ? var : 0);
    }
    return PN_OK;
}

static pn_status eval_recon_model(const char *model, const pn_experiment_options *o,
                                  const items *it, result *r) {
    pn_model M;
    pn_eval_options eo;
    pn_eval_report rep;
    pn_status s;
    if ((s = pn_model_load(&M, model, NULL)) != PN_OK) return s;
    pn_eval_options_default(&eo);
    eo.data_dir = o->data_dir;
    eo.subjects[PN_SPLIT_TRAIN] = o->train_ids;
    eo.subjects[PN_SPLIT_TEST] = o->test_ids;
    eo.cache_dir = o->cache_dir;
    s = pn_evaluate(&M, &eo, &rep);
    pn_model_free(&M);
    if (s != PN_OK) return s;
    if (rep.n > 0) {
        r->m[M_REC_MSE] = rep.mean.mse_vertex;
        r->m[M_REC_CD] = rep.mean.chamfer;
        r->m[M_REC_HD] = rep.mean.hausdorff;
        double v = 0;
        for (int i = 0; i < rep.n; i++)
            v += (rep.rows[i].mse_vertex - rep.mean.mse_vertex) *
                 (rep.rows[i].mse_vertex - rep.mean.mse_vertex);
        r->m[M_REC_SD] = rep.n > 1 ? sqrt(v / (rep.n - 1)) : 0;
        for (int q = 0, i = 0; q < it->n_rec; q++)   /* rows by name (both in dataset order) */
            for (int k = 0; k < rep.n; k++, i = (i + 1) % rep.n)
                if (!strcmp(rep.rows[i].name, it->rec[q].name)) {
                    r->rec_mse[q] = rep.rows[i].mse_vertex;
                    break;
                }
    }
    pn_eval_report_free(&rep);
    return PN_OK;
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
    if (file_exists(done) && file_exists(model)) return read_done(done, ri);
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
    to.resume = file_exists(state);   /* an interrupted run continues exactly */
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

/* ---- methods and their runs ----------------------------------------------------------------- */

typedef struct {
    const char *name, *what, *option;
    int         kind;      /* METH_* */
    int         n_runs;    /* seeds (1 for baselines) */
    result     *runs;
} method;

/* mean and sample standard deviation of metric k over a method's runs (NaN-free runs only) */
static void stat_of(const method *m, int k, double *mean, double *sd, int *n) {
    double s = 0, q = 0;
    int c = 0;
    for (int i = 0; i < m->n_runs; i++) {
        double x = m->runs[i].m[k];
        if (!isfinite(x)) continue;
        s += x; q += x * x; c++;
    }
    *n = c;
    *mean = c ? s / c : NAN;
    double v = c > 1 ? (q - s * s / c) / (c - 1) : NAN;
    *sd = c > 1 ? sqrt(v > 0 ? v : 0) : NAN;
}

static void fmt_stat(char *buf, size_t n, const method *m, int k, const char *f) {
    double mean, sd;
    int c;
    stat_of(m, k, &mean, &sd, &c);
    char a[40], b[40];
    if (!c) { snprintf(buf, n, "—"); return; }
    snprintf(a, sizeof a, f, mean);
    if (c > 1) { snprintf(b, sizeof b, f, sd); snprintf(buf, n, "%s ± %s", a, b); }
    else snprintf(buf, n, "%s", a);
}

static double mean_of(const method *m, int k) {
    double mean, sd;
    int c;
    stat_of(m, k, &mean, &sd, &c);
    return mean;
}

static const char *ratio(char *buf, size_t n, double a, double b) {
    double r = a / b;
    if (isfinite(r)) snprintf(buf, n, "%.3f", r);
    else snprintf(buf, n, "—");
    return buf;
}

static void machine(int *nproc, char *cpu, size_t n) {
    *nproc = (int)sysconf(_SC_NPROCESSORS_ONLN);
    snprintf(cpu, n, "unknown");
    FILE *f = fopen("/proc/cpuinfo", "r");
    if (!f) return;
    char line[512];
    while (fgets(line, sizeof line, f))
        if (!strncmp(line, "model name", 10)) {
            char *c = strchr(line, ':');
            if (c) {
                c++;
                while (*c == ' ') c++;
                c[strcspn(c, "\n")] = 0;
                snprintf(cpu, n, "%s", c);
            }
            break;
        }
    fclose(f);
}

static pn_status write_report_md(const pn_experiment_options *o, const items *it,
                                 const method *ms, int nm, double lr, const char *path) {
    pn_atomic_file a;
    pn_status s = pn_atomic_open(&a, path);
    if (s != PN_OK) return s;
    FILE *f = a.f;
    int nproc;
    char rb[32], cpu[256], c1[160], c2[160], c3[160], c4[160], c5[160];
    machine(&nproc, cpu, sizeof cpu);
    time_t now = time(NULL);
    char date[64];
    strftime(date, sizeof date, "%Y-%m-%d %H:%M UTC", gmtime(&now));
    pn_model_config b = base_config(o);
    fprintf(f, "# Experiment report\n\n");
    fprintf(f, "- data: `%s`; train subjects: %s; test subjects: %s\n", o->data_dir,
            o->train_ids ? o->train_ids : "(dataset splits)", o->test_ids ? o->test_ids : "(dataset splits)");
    fprintf(f, "- budget per configuration and seed: ");
    if (o->steps) fprintf(f, "%ld steps", o->steps);
    if (o->steps && o->budget > 0) fprintf(f, " or ");
    if (o->budget > 0) fprintf(f, "%.0f s", o->budget);
    fprintf(f, " (whichever first), batch %d, lr %g, Adam; seeds: %d\n", o->batch, lr, o->seeds);
    fprintf(f, "- model size: %s (width %d, %d blocks, K %d, latent %d, decoder %d x %d, dropout %g)\n",
            o->small ? "small" : "paper", b.width, b.n_block, b.k_eig, b.latent, b.dec_width,
            b.dec_layers, b.dropout);
    fprintf(f, "- machine: %d CPUs, %s; commit %s; %s\n", nproc, cpu, o->commit ? o->commit : "unknown",
            date);
    fprintf(f, "- test items: %d reconstruction targets, %d sequences (%d frames), %d partial poses\n",
            it->n_rec, it->n_seq, it->n_frames, it->n_part);
    fprintf(f, "- every error in squared mesh units (m² for the MakeHuman sets) unless marked; "
               "definitions in docs/metrics.md; values: mean ± sample sd over seeds\n\n");

    fprintf(f, "## Table 1 — reconstruction of the test poses\n\n");
    fprintf(f, "| method | MSE per vertex | × identity | Chamfer | Hausdorff (m) | pose sd of MSE | steps | train s |\n");
    fprintf(f, "|---|---|---|---|---|---|---|---|\n");
    double id_rec = mean_of(&ms[0], M_REC_MSE), id_int = mean_of(&ms[0], M_INT_MSE);
    double id_part = mean_of(&ms[0], M_PART_IN);
    for (int i = 0; i < nm; i++) {
        if (ms[i].kind == METH_LINEAR || ms[i].kind == METH_ARAP) continue;
        fmt_stat(c1, sizeof c1, &ms[i], M_REC_MSE, "%.3e");
        fmt_stat(c2, sizeof c2, &ms[i], M_REC_CD, "%.3e");
        fmt_stat(c3, sizeof c3, &ms[i], M_REC_HD, "%.4f");
        fmt_stat(c4, sizeof c4, &ms[i], M_REC_SD, "%.2e");
        fmt_stat(c5, sizeof c5, &ms[i], M_STEPS, "%.0f");
        char c6[160];
        fmt_stat(c6, sizeof c6, &ms[i], M_SECONDS, "%.0f");
        fprintf(f, "| %s | %s | %s | %s | %s | %s | %s | %s |\n", ms[i].name, c1,
                ratio(rb, sizeof rb, mean_of(&ms[i], M_REC_MSE), id_rec), c2, c3, c4, c5, c6);
    }
    fprintf(f, "\n## Tables 2–3 — interpolation against the ground-truth frames\n\n");
    fprintf(f, "Latent interpolation from the first frame (the template: code 0, or a pose: its "
               "code) to the last frame, decoded at each frame's t (%s decoding); linear = "
               "(1 - t) first + t last; errors (centred shapes) averaged over the intermediate "
               "frames (strictly between the first and the last) of every sequence.\n\n",
            o->residual ? "residual: X + D(f, Z) - D(f, 0)" : "plain: D(f, Z), the paper's");
    fprintf(f, "| method | MSE per vertex | × identity | Chamfer |");
    for (int q = 0; q < it->n_seq; q++) fprintf(f, " %s |", it->seq[q].name);
    fprintf(f, "\n|---|---|---|---|");
    for (int q = 0; q < it->n_seq; q++) fprintf(f, "---|");
    fprintf(f, "\n");
    for (int i = 0; i < nm; i++) {
        if (ms[i].kind == METH_ARAP) continue;
        fmt_stat(c1, sizeof c1, &ms[i], M_INT_MSE, "%.3e");
        fmt_stat(c2, sizeof c2, &ms[i], M_INT_CD, "%.3e");
        fprintf(f, "| %s | %s | %s | %s |", ms[i].name, c1,
                ratio(rb, sizeof rb, mean_of(&ms[i], M_INT_MSE), id_int), c2);
        for (int q = 0; q < it->n_seq; q++) {
            double s_ = 0;
            int c = 0;
            for (int k = 0; k < ms[i].n_runs; k++)
                if (isfinite(ms[i].runs[k].seq_mse[q])) { s_ += ms[i].runs[k].seq_mse[q]; c++; }
            fprintf(f, " %s |", c ? (snprintf(c3, sizeof c3, "%.2e", s_ / c), c3) : "—");
        }
        fprintf(f, "\n");
    }
    fprintf(f, "\n## Partial deformation against ground truth\n\n");
    fprintf(f, "partial(X → full pose, part mask) (%s decoding, %s frame, anchored on the unmasked region) "
               "against the pose with only that part's joints rotated; MSE inside / outside the mask (vertices of masked faces / the others, not "
               "centred); distortion on the masked faces against the true pose: mean |edge-length "
               "ratio − 1|, mean |area ratio − 1|, mean normal-angle change (degrees).\n\n",
            o->residual ? "residual" : "plain",
            o->parent_frame ? "parent (docs/model.md)" : "world (the paper's)");
    fprintf(f, "| method | MSE inside | × identity | MSE outside | edge ratio err | area ratio err | normal angle (°) |\n");
    fprintf(f, "|---|---|---|---|---|---|---|\n");
    for (int i = 0; i < nm; i++) {
        if (ms[i].kind == METH_LINEAR) continue;
        char c6[160];
        fmt_stat(c1, sizeof c1, &ms[i], M_PART_IN, "%.3e");
        fmt_stat(c2, sizeof c2, &ms[i], M_PART_OUT, "%.3e");
        fmt_stat(c3, sizeof c3, &ms[i], M_PART_EDGE, "%.4f");
        fmt_stat(c4, sizeof c4, &ms[i], M_PART_AREA, "%.4f");
        fmt_stat(c6, sizeof c6, &ms[i], M_PART_NORMAL, "%.2f");
        fprintf(f, "| %s | %s | %s | %s | %s | %s | %s |\n", ms[i].name, c1,
                ratio(rb, sizeof rb, mean_of(&ms[i], M_PART_IN), id_part), c2, c3, c4, c6);
    }
    fprintf(f, "\n## Ablation (same budget and seeds for every row)\n\n");
    fprintf(f, "| configuration | what | `pandas train` option | recon MSE | interp MSE | partial MSE inside |\n");
    fprintf(f, "|---|---|---|---|---|---|\n");
    for (int i = 0; i < nm; i++) {
        if (ms[i].kind != METH_MODEL) continue;
        fmt_stat(c1, sizeof c1, &ms[i], M_REC_MSE, "%.3e");
        fmt_stat(c2, sizeof c2, &ms[i], M_INT_MSE, "%.3e");
        fmt_stat(c3, sizeof c3, &ms[i], M_PART_IN, "%.3e");
        fprintf(f, "| %s | %s | `%s` | %s | %s | %s |\n", ms[i].name, ms[i].what,
                *ms[i].option ? ms[i].option : "(defaults)", c1, c2, c3);
    }
    fprintf(f, "\nSteps cost differently per configuration (the DiffusionNet decoder about 1.7x "
               "ours): with --steps every row has the same number of updates, with --budget the "
               "same seconds.\n");
    if (o->figures)
        fprintf(f, "\nFigures: `figures/interp_error.png` (MSE per frame), "
                   "`figures/interp_heatmap.png` (a middle frame, per-vertex error), "
                   "`figures/partial_heatmap.png` (the first partial pose, per-vertex error).\n");
    return pn_atomic_commit(&a);
}

static cJSON *json_array(const double *x, int n) {
    cJSON *a = cJSON_CreateArray();
    for (int i = 0; a && i < n; i++)
        cJSON_AddItemToArray(a, isfinite(x[i]) ? cJSON_CreateNumber(x[i]) : cJSON_CreateNull());
    return a;
}

static pn_status write_report_json(const pn_experiment_options *o, const items *it,
                                   const method *ms, int nm, double lr, const char *path) {
    cJSON *root = cJSON_CreateObject();
    if (!root) return PN_ERR_NOMEM;
    int nproc;
    char cpu[256];
    machine(&nproc, cpu, sizeof cpu);
    cJSON_AddStringToObject(root, "data", o->data_dir);
    cJSON_AddStringToObject(root, "train", o->train_ids ? o->train_ids : "");
    cJSON_AddStringToObject(root, "test", o->test_ids ? o->test_ids : "");
    cJSON_AddNumberToObject(root, "steps", (double)o->steps);
    cJSON_AddNumberToObject(root, "budget_seconds", o->budget);
    cJSON_AddNumberToObject(root, "seeds", o->seeds);
    cJSON_AddNumberToObject(root, "lr", lr);
    cJSON_AddNumberToObject(root, "batch", o->batch);
    cJSON_AddStringToObject(root, "model_size", o->small ? "small" : "paper");
    cJSON_AddStringToObject(root, "decoding", o->residual ? "residual" : "plain");
    cJSON_AddStringToObject(root, "partial_frame", o->parent_frame ? "parent" : "world");
    cJSON_AddNumberToObject(root, "nproc", nproc);
    cJSON_AddStringToObject(root, "cpu", cpu);
    cJSON_AddStringToObject(root, "commit", o->commit ? o->commit : "unknown");
    cJSON *seqs = cJSON_AddArrayToObject(root, "sequences");
    for (int q = 0; q < it->n_seq; q++) {
        cJSON *s = cJSON_CreateObject();
        cJSON_AddStringToObject(s, "name", it->seq[q].name);
        cJSON_AddItemToObject(s, "t", json_array(it->seq[q].t, it->seq[q].n));
        cJSON_AddItemToArray(seqs, s);
    }
    cJSON *parts = cJSON_AddArrayToObject(root, "partials");
    for (int q = 0; q < it->n_part; q++) {
        cJSON *p = cJSON_CreateObject();
        cJSON_AddStringToObject(p, "target", it->part[q].name);
        cJSON_AddStringToObject(p, "full", it->part[q].full);
        cJSON_AddStringToObject(p, "mask", it->part[q].mask);
        cJSON_AddItemToArray(parts, p);
    }
    cJSON_AddNumberToObject(root, "recon_targets", it->n_rec);
    cJSON *rp = cJSON_AddArrayToObject(root, "recon_poses");
    for (int q = 0; rp && q < it->n_rec; q++) cJSON_AddItemToArray(rp, cJSON_CreateString(it->rec[q].name));
    cJSON *meths = cJSON_AddArrayToObject(root, "methods");
    for (int i = 0; i < nm; i++) {
        cJSON *m = cJSON_CreateObject();
        cJSON_AddStringToObject(m, "name", ms[i].name);
        cJSON_AddStringToObject(m, "what", ms[i].what);
        cJSON_AddStringToObject(m, "option", ms[i].option);
        cJSON *mean = cJSON_AddObjectToObject(m, "mean"), *sd = cJSON_AddObjectToObject(m, "sd");
        for (int k = 0; k < M_N; k++) {
            double a, b;
            int c;
            stat_of(&ms[i], k, &a, &b, &c);
            cJSON_AddItemToObject(mean, metric_key[k], isfinite(a) ? cJSON_CreateNumber(a) : cJSON_CreateNull());
            cJSON_AddItemToObject(sd, metric_key[k], isfinite(b) ? cJSON_CreateNumber(b) : cJSON_CreateNull());
        }
        cJSON *runs = cJSON_AddArrayToObject(m, "runs");
        for (int r = 0; r < ms[i].n_runs; r++) {
            const result *x = &ms[i].runs[r];
            cJSON *o2 = cJSON_CreateObject();
            for (int k = 0; k < M_N; k++)
                cJSON_AddItemToObject(o2, metric_key[k], isfinite(x->m[k]) ? cJSON_CreateNumber(x->m[k]) : cJSON_CreateNull());
            cJSON_AddItemToObject(o2, "frame_mse", json_array(x->frame_mse, it->n_frames));
            cJSON_AddItemToObject(o2, "frame_chamfer", json_array(x->frame_cd, it->n_frames));
            cJSON_AddItemToObject(o2, "sequence_mse", json_array(x->seq_mse, it->n_seq));
            cJSON_AddItemToObject(o2, "partial_mse_inside", json_array(x->part_in, it->n_part));
            cJSON_AddItemToObject(o2, "recon_pose_mse", json_array(x->rec_mse, it->n_rec));
            cJSON_AddItemToArray(runs, o2);
        }
        cJSON_AddItemToArray(meths, m);
    }
    char *txt = cJSON_Print(root);
    cJSON_Delete(root);
    if (!txt) return PN_ERR_NOMEM;
    pn_atomic_file a;
    pn_status s = pn_atomic_open(&a, path);
    if (s == PN_OK) {
        fputs(txt, a.f);
        fputc('\n', a.f);
        s = pn_atomic_commit(&a);
    }
    cJSON_free(txt);
    return s;
}

/* ---- figures -------------------------------------------------------------------------------- */

static void plot_line(pn_image *im, double x0, double y0, double x1, double y1, const uint8_t c[4]) {
    double L = fmax(fabs(x1 - x0), fabs(y1 - y0));
    int n = (int)(2 * L) + 1;
    for (int i = 0; i <= n; i++) {
        double u = (double)i / n;
        pn_image_fill_rect(im, (int)(x0 + u * (x1 - x0)) - 1, (int)(y0 + u * (y1 - y0)) - 1, 3, 3, c);
    }
}

/* MSE per frame of the first sequence's frame count, averaged over the sequences with that
 * count and over the runs, one line per method (log scale when the range spans > 10x). */
static pn_status figure_interp(const items *it, const method *ms, int nm, const char *path) {
    if (it->n_seq == 0) return PN_OK;
    const int nfr = it->seq[0].n, W = 900, H = 520, L = 110, R = 230, T = 40, B = 60;
    double *y = pn_calloc((size_t)nm * nfr, sizeof *y);
    if (!y) return PN_ERR_NOMEM;
    double lo = INFINITY, hi = 0;
    for (int i = 0; i < nm; i++) {
        if (ms[i].kind == METH_ARAP) continue;
        for (int k = 0; k < nfr; k++) {
            double s = 0;
            int c = 0, f0 = 0;
            for (int q = 0; q < it->n_seq; q++) {
                if (it->seq[q].n == nfr)
                    for (int r = 0; r < ms[i].n_runs; r++)
                        if (isfinite(ms[i].runs[r].frame_mse[f0 + k])) { s += ms[i].runs[r].frame_mse[f0 + k]; c++; }
                f0 += it->seq[q].n;
            }
            y[(long)i * nfr + k] = c ? s / c : NAN;
            if (c && s / c > 0) { lo = fmin(lo, s / c); hi = fmax(hi, s / c); }
        }
    }
    if (!(hi > 0)) { pn_free(y); return PN_OK; }
    int logy = hi / lo > 10;
    if (logy) { lo = log10(lo); hi = log10(hi); } else lo = 0;
    if (hi <= lo) hi = lo + 1;
    const uint8_t white[4] = {255, 255, 255, 255}, black[4] = {40, 40, 40, 255};
    const uint8_t grey[4] = {220, 220, 220, 255};
    pn_image im;
    pn_status s = pn_image_init(&im, W, H, white);
    if (s != PN_OK) { pn_free(y); return s; }
    char buf[64];
    for (int g = 0; g <= 4; g++) {
        double v = lo + (hi - lo) * g / 4;
        int py = T + (int)((H - T - B) * (1 - (double)g / 4));
        pn_image_fill_rect(&im, L, py, W - L - R, 1, grey);
        snprintf(buf, sizeof buf, "%.2e", logy ? pow(10, v) : v);
        pn_image_draw_text(&im, 8, py - 8, buf, 2, black);
    }
    for (int k = 0; k < nfr; k++) {
        int px = L + (int)((W - L - R) * (nfr > 1 ? (double)k / (nfr - 1) : 0));
        snprintf(buf, sizeof buf, "%.2f", it->seq[0].t[k]);
        pn_image_draw_text(&im, px - 20, H - B + 10, buf, 2, black);
    }
    pn_image_fill_rect(&im, L, T, 2, H - T - B, black);
    pn_image_fill_rect(&im, L, H - B, W - L - R, 2, black);
    pn_image_draw_text(&im, L, 8, "interpolation MSE per frame (t)", 2, black);
    int leg = 0;
    for (int i = 0; i < nm; i++) {
        if (ms[i].kind == METH_ARAP) continue;
        uint8_t rgb[3], c[4];
        pn_palette_rgb(leg, rgb);
        c[0] = rgb[0]; c[1] = rgb[1]; c[2] = rgb[2]; c[3] = 255;
        double px0 = 0, py0 = 0;
        int have = 0;
        for (int k = 0; k < nfr; k++) {
            double v = y[(long)i * nfr + k];
            if (!isfinite(v) || v <= 0) { have = 0; continue; }
            double vv = logy ? log10(v) : v;
            double px = L + (W - L - R) * (nfr > 1 ? (double)k / (nfr - 1) : 0);
            double py = T + (H - T - B) * (1 - (vv - lo) / (hi - lo));
            if (have) plot_line(&im, px0, py0, px, py, c);
            pn_image_fill_rect(&im, (int)px - 3, (int)py - 3, 7, 7, c);
            px0 = px; py0 = py; have = 1;
        }
        pn_image_fill_rect(&im, W - R + 15, T + 24 * leg + 6, 20, 6, c);
        pn_image_draw_text(&im, W - R + 42, T + 24 * leg, ms[i].name, 2, black);
        leg++;
    }
    s = pn_image_write_png(&im, path);
    pn_image_free(&im);
    pn_free(y);
    return s;
}

/* Panels: the true shape, then every method's result (fig_part or fig_interp of its first run)
 * coloured by the per-vertex distance to the true shape (centred first when `centre`). */
static pn_status figure_heatmap(const char *tmpl, const char *truth, const method *ms, int nm,
                                int which, int centre, const char *path) {
    pn_mesh X = {0}, G = {0};
    pn_status s;
    if ((s = pn_mesh_read(&X, tmpl)) != PN_OK) return s;
    if ((s = pn_mesh_read(&G, truth)) != PN_OK) { pn_mesh_free(&X); return s; }
    pn_mesh *meshes = pn_calloc((size_t)nm + 1, sizeof *meshes);
    double *err = pn_calloc(((size_t)nm + 1) * X.nv, sizeof *err);
    pn_render_item *items_ = pn_calloc((size_t)nm + 1, sizeof *items_);
    if (!meshes || !err || !items_) { s = PN_ERR_NOMEM; goto done; }
    int n = 0;
    double cg[3] = {0, 0, 0};
    for (int v = 0; v < G.nv; v++)
        for (int k = 0; k < 3; k++) cg[k] += G.V[3 * v + k] / G.nv;
    items_[n].mesh = &G;
    items_[n].caption = "truth";
    n++;
    for (int i = 0; i < nm; i++) {
        const double *V = ms[i].n_runs ? (which ? ms[i].runs[0].fig_interp : ms[i].runs[0].fig_part) : NULL;
        if (!V) continue;
        pn_mesh *m = &meshes[n];
        m->nv = X.nv; m->nf = X.nf; m->F = X.F;
        m->V = pn_malloc_array((size_t)X.nv * 3, sizeof *m->V);
        if (!m->V) { s = PN_ERR_NOMEM; goto done; }
        double c[3] = {0, 0, 0};
        if (centre)
            for (int v = 0; v < X.nv; v++)
                for (int k = 0; k < 3; k++) c[k] += V[3 * v + k] / X.nv;
        for (int v = 0; v < X.nv; v++) {
            double d2 = 0;
            for (int k = 0; k < 3; k++) {
                m->V[3 * v + k] = centre ? V[3 * v + k] - c[k] + cg[k] : V[3 * v + k];
                double d = m->V[3 * v + k] - G.V[3 * v + k];
                d2 += d * d;
            }
            err[(long)n * X.nv + v] = sqrt(d2);
        }
        items_[n].mesh = m;
        items_[n].vscalar = err + (long)n * X.nv;
        items_[n].caption = ms[i].name;
        n++;
    }
    if (n > 1) {
        pn_render_opts ro;
        pn_render_opts_default(&ro);
        ro.width = ro.height = 260;
        ro.colormap = PN_RENDER_VIRIDIS;
        ro.colorbar_label = "error (mesh units)";
        s = pn_render_grid(path, items_, n, n > 5 ? (n + 1) / 2 : n, &ro);
    }
done:
    for (int i = 0; meshes && i <= nm; i++) pn_free(meshes[i].V);
    pn_free(meshes); pn_free(err); pn_free(items_);
    pn_mesh_free(&X); pn_mesh_free(&G);
    return s;
}

/* ---- the run -------------------------------------------------------------------------------- */

static int config_index(const char *name, size_t n) {
    for (int k = 0; k < N_CONFIGS; k++)
        if (strlen(configs[k].name) == n && !strncmp(configs[k].name, name, n)) return k;
    return -1;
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
    const char *list = o->configs ? o->configs : pn_experiment_config_names();
    for (const char *p = list; *p;) {
        size_t n = strcspn(p, ",");
        if (n > 0) {
            int k = config_index(p, n);
            if (k < 0)
                return PN_FAIL(PN_ERR_INVALID, "experiment: unknown configuration '%.*s' (known: %s)",
                               (int)n, p, pn_experiment_config_names());
            int dup = 0;
            for (int j = 0; j < nsel; j++) dup |= sel[j] == k;
            if (!dup) sel[nsel++] = k;
        }
        p += n + (p[n] == ',');
    }
    const double lr = o->lr > 0 ? o->lr : o->small ? 1e-3 : 1e-4;
    if ((s = pn_dataset_open(&d, o->data_dir, NULL)) != PN_OK) return s;
    const char *lists[3] = {o->train_ids, NULL, o->test_ids};
    PN_TRY(pn_dataset_override_splits(&d, lists, PN_SPLIT_NONE));
    PN_TRY(collect_items(&d, &it));
    if (it.n_rec == 0) {
        s = PN_FAIL(PN_ERR_INVALID, "experiment: %s: no test subject (give --test IDS or a test split)",
                    o->data_dir);
        goto fail;
    }
    char path[4096];
    snprintf(path, sizeof path, "%s/models", o->out_dir);
    PN_TRY(pn_mkdir_p(path));
    if (o->figures) {
        snprintf(path, sizeof path, "%s/figures", o->out_dir);
        PN_TRY(pn_mkdir_p(path));
    }
    /* baselines */
    static const struct { const char *name, *what; int kind; } bl[3] = {
        {"identity", "y = X", METH_IDENTITY},
        {"linear", "(1 - t) X + t Y (sequences)", METH_LINEAR},
        {"arap", "ARAP, handle = farthest 10 % of the mask (partial)", METH_ARAP}};
    for (int b = 0; b < 3; b++) {
        method *m = &ms[nm++];
        m->name = bl[b].name;
        m->what = bl[b].what;
        m->option = "";
        m->kind = bl[b].kind;
        m->runs = pn_calloc(1, sizeof *m->runs);
        if (!m->runs) { s = PN_ERR_NOMEM; goto fail; }
        m->n_runs = 1;
        PN_TRY(result_init(&m->runs[0], &it));
        if (m->kind == METH_IDENTITY) PN_TRY(eval_recon_identity(&it, &m->runs[0]));
        if (m->kind != METH_ARAP) PN_TRY(eval_sequences(m->kind, NULL, o, &it, &m->runs[0]));
        if (m->kind != METH_LINEAR) PN_TRY(eval_partials(m->kind, NULL, o, &it, &m->runs[0]));
    }
    pn_progress pr;
    pn_progress_init(&pr, "experiment", (long)nsel * o->seeds);
    long done_runs = 0;
    for (int j = 0; j < nsel; j++) {
        const int k = sel[j];
        method *m = &ms[nm++];
        m->name = configs[k].name;
        m->what = configs[k].what;
        m->option = configs[k].option;
        m->kind = METH_MODEL;
        m->runs = pn_calloc((size_t)o->seeds, sizeof *m->runs);
        if (!m->runs) { s = PN_ERR_NOMEM; goto fail; }
        pn_model_config c = config_of(o, k);
        for (int seed = 0; seed < o->seeds; seed++) {
            result *r = &m->runs[m->n_runs++];
            PN_TRY(result_init(r, &it));
            char model[4096];
            snprintf(model, sizeof model, "%s/models/%s-seed%d-%016llx.safetensors", o->out_dir,
                     configs[k].name, seed, (unsigned long long)run_hash(o, &c, &d, seed, lr));
            char extra[128];
            snprintf(extra, sizeof extra, "%s seed %d", configs[k].name, seed);
            pn_progress_update(&pr, done_runs, extra);
            run_info ri;
            if ((s = train_one(o, &c, seed, lr, model, &ri)) != PN_OK) {
                pn_error_prefix("experiment %s seed %d: ", configs[k].name, seed);
                goto fail;
            }
            r->m[M_STEPS] = (double)ri.steps;
            r->m[M_SECONDS] = ri.seconds;
            PN_TRY(eval_recon_model(model, o, &it, r));
            PN_TRY(eval_sequences(METH_MODEL, model, o, &it, r));
            PN_TRY(eval_partials(METH_MODEL, model, o, &it, r));
            done_runs++;
        }
    }
    pn_progress_finish(&pr, NULL);
    snprintf(path, sizeof path, "%s/report.md", o->out_dir);
    PN_TRY(write_report_md(o, &it, ms, nm, lr, path));
    snprintf(path, sizeof path, "%s/report.json", o->out_dir);
    PN_TRY(write_report_json(o, &it, ms, nm, lr, path));
    if (o->figures) {
        snprintf(path, sizeof path, "%s/figures/interp_error.png", o->out_dir);
        PN_TRY(figure_interp(&it, ms, nm, path));
        if (it.n_seq > 0) {
            const seq_item *q = &it.seq[0];
            int mid = 1;
            while (mid < q->n - 1 && 2 * mid < q->n - 1) mid++;
            snprintf(path, sizeof path, "%s/figures/interp_heatmap.png", o->out_dir);
            PN_TRY(figure_heatmap(q->tmpl, q->file[mid], ms, nm, 1, 1, path));
        }
        if (it.n_part > 0) {
            snprintf(path, sizeof path, "%s/figures/partial_heatmap.png", o->out_dir);
            PN_TRY(figure_heatmap(it.part[0].tmpl, it.part[0].gt, ms, nm, 0, 0, path));
        }
    }
    s = PN_OK;
fail:
    for (int i = 0; i < nm; i++) {
        for (int r = 0; r < ms[i].n_runs; r++) result_free(&ms[i].runs[r]);
        pn_free(ms[i].runs);
    }
    items_free(&it);
    pn_dataset_free(&d);
    return s;
}
