/* src/train/experiment_eval.c — the experiment's evaluation: the test items of a dataset
 * (reconstruction targets, sequences, ground-truth partial poses) and the metrics of every method
 * (the baselines, a trained model) on them (experiment_impl.h).
 */
#include "train/experiment_impl.h"
#include "edit/session.h"
#include "model/metrics.h"
#include "model/model_io.h"
#include "train/baselines.h"
#include "train/evaluate.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

/* ---- evaluation items ----------------------------------------------------------------------- */

void pn_exp_items_free(items *it) {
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

int pn_exp_file_exists(const char *p) {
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
        if (pn_exp_file_exists(buf)) return pn_strdup(buf);
    }
    snprintf(buf, sizeof buf, "%s%smasks/%s.npy", d->root, *d->root ? "/" : "", part);
    if (pn_exp_file_exists(buf)) return pn_strdup(buf);
    snprintf(buf, sizeof buf, "%s%smasks/%s_%s.npy", d->root, *d->root ? "/" : "", sid, part);
    if (pn_exp_file_exists(buf)) return pn_strdup(buf);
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

pn_status pn_exp_items_collect(const pn_dataset *d, items *it) {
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

pn_status pn_exp_result_init(result *r, const items *it) {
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

void pn_exp_result_free(result *r) {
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

/* ---- the methods on the items ---------------------------------------------------------------- */

pn_status pn_exp_eval_sequences(int kind, const char *model, const pn_experiment_options *o,
                                const items *it, result *r) {
    pn_status s = PN_OK;
    int f0 = 0;
    double sum_mse = 0, sum_cd = 0, sum_placed = 0;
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
            const double placed = pn_mse_vertex(V, G.V, X.nv, 0);
            r->frame_mse[f0 + k] = mse;
            r->frame_cd[f0 + k] = cd;
            if (si->t[k] > t0 && si->t[k] < tl) {
                seq_sum += mse;
                seq_n++;
                sum_mse += mse;
                sum_placed += placed;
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
    r->m[M_INT_PLACED] = n_mid ? sum_placed / n_mid : NAN;
    return PN_OK;
}

pn_status pn_exp_eval_partials(int kind, const char *model, const pn_experiment_options *o,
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

pn_status pn_exp_eval_recon_identity(const items *it, result *r) {
    double s_mse = 0, s_cd = 0, s_hd = 0, s_sq = 0, s_placed = 0;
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
            s_placed += pn_mse_vertex(X.V, Y.V, X.nv, 0);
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
        r->m[M_REC_PLACED] = s_placed / n;
        r->m[M_REC_CD] = s_cd / n;
        r->m[M_REC_HD] = s_hd / n;
        double var = n > 1 ? (s_sq - s_mse * s_mse / n) / (n - 1) : 0;
        r->m[M_REC_SD] = sqrt(var > 0 ? var : 0);
    }
    return PN_OK;
}

pn_status pn_exp_eval_recon_model(const char *model, const pn_experiment_options *o,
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
        r->m[M_REC_PLACED] = rep.mean.mse_vertex_placed;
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
