/* src/train/evaluate.c — the evaluation loop behind `pandas eval` (see evaluate.h). */
#include "train/evaluate.h"
#include "data/loader.h"
#include "model/metrics.h"

#include <fnmatch.h>
#include <math.h>
#include <string.h>

void pn_eval_options_default(pn_eval_options *o) {
    memset(o, 0, sizeof *o);
    o->split = PN_SPLIT_TEST;
}

void pn_eval_report_free(pn_eval_report *r) {
    if (!r) return;
    for (int i = 0; i < r->n; i++) pn_free(r->rows[i].name);
    pn_free(r->rows);
    for (int i = 0; r->subject_ids && i < r->n_subjects; i++) pn_free(r->subject_ids[i]);
    pn_free(r->subject_ids);
    memset(r, 0, sizeof *r);
}

static const char *pose_name(const pn_pair *p) {
    size_t n = strlen(p->subject_id);
    return !strncmp(p->name, p->subject_id, n) && p->name[n] == '_' ? p->name + n + 1 : p->name;
}

/* Whether pair i of L passes --poses, from the dataset's names (before reading the target). */
static int pose_selected(const pn_eval_options *o, const pn_loader *L, int i) {
    if (!o->poses) return 1;
    const pn_dataset_subject *sj = &L->d->subjects[L->pair_subject[i]];
    pn_pair p = {0};
    p.subject_id = sj->id;
    p.name = sj->targets[L->pair_target[i]].name;
    return fnmatch(o->poses, pose_name(&p), 0) == 0;
}

static int ends_with(const char *s, const char *suffix) {
    size_t n = strlen(s), k = strlen(suffix);
    return n >= k && !strcmp(s + n - k, suffix);
}

pn_pose_family pn_pose_family_of(const char *pose) {
    const char *t = strrchr(pose, '-');
    if (t && t > pose && t[1] == 't' && t[2]) {
        const char *q = t + 2;
        while (*q >= '0' && *q <= '9') q++;
        if (!*q) return PN_FAMILY_SEQUENCE;
    }
    if (ends_with(pose, "-flex") || ends_with(pose, "only")) return PN_FAMILY_PART;
    if (!strncmp(pose, "rnd", 3) && pose[3]) {
        const char *q = pose + 3;
        while (*q >= '0' && *q <= '9') q++;
        if (!*q) return PN_FAMILY_RANDOM;
    }
    return PN_FAMILY_PUBLIC;
}

const char *pn_pose_family_name(pn_pose_family f) {
    static const char *const names[PN_FAMILY_COUNT] = {"public", "random", "part", "sequence"};
    return f >= 0 && f < PN_FAMILY_COUNT ? names[f] : "?";
}

/* The residual prediction of one source: R (nv x 3) = Xc - U0c, X and D(f, 0) centred per
 * component, so that the residual y^ = X + D(f, z) - D(f, 0) centred is Uc + R. */
static pn_status residual_offset(pn_model *M, pn_model_ws *ws, pn_model_mesh *mX, double **R) {
    pn_model_losses l;
    const int nv = mX->mesh->nv;
    pn_status s = pn_model_eval(M, ws, mX, mX, &l);   /* z = 0: ws->U = D(f, 0), ws->Yc = X */
    if (s != PN_OK) return s;
    if (!(*R = pn_malloc_array((size_t)nv * 3, sizeof **R))) return PN_ERR_NOMEM;
    for (long k = 0; k < 3L * nv; k++) (*R)[k] = ws->Yc[k] - ws->U[k];
    return PN_OK;
}

/* The placed errors of a row (evaluate.h): U (nv x 3) the centred prediction, mX the source, Y
 * the true pose.  PN_OK or PN_ERR_NOMEM. */
static pn_status placed_errors(const pn_model_mesh *mX, const double *U, const pn_mesh *Y,
                               pn_eval_row *row) {
    const int nv = Y->nv;
    const double *X = mX->mesh->V;
    double *P = pn_malloc_array((size_t)nv * 3, sizeof *P);
    double *acc = pn_malloc_array(8 * (size_t)mX->op->poisson.ncomp + 8, sizeof *acc);
    pn_status s = P && acc ? PN_OK : PN_FAIL(PN_ERR_NOMEM, "out of memory");
    if (s == PN_OK) {
        double e = 0, ei = 0;
        memcpy(P, U, (size_t)nv * 3 * sizeof *P);
        pn_poisson_anchor(&mX->op->poisson, X, NULL, P, acc);   /* as pn_model_decode, w NULL */
        for (long k = 0; k < 3L * nv; k++) {
            e += (P[k] - Y->V[k]) * (P[k] - Y->V[k]);
            ei += (X[k] - Y->V[k]) * (X[k] - Y->V[k]);
        }
        row->mse_vertex_placed = e / nv;
        row->identity_mse_vertex_placed = ei / nv;
    }
    pn_free(P);
    pn_free(acc);
    return s;
}

/* Reconstructs one pair and fills its row (name excluded); R: the source's residual offset
 * (residual decoding) or NULL (plain). */
static pn_status eval_pair(pn_model *M, pn_model_ws *ws, pn_model_mesh *mX, const pn_pair *p,
                           const double *R, pn_eval_row *row) {
    pn_status s;
    pn_model_mesh mY;
    pn_model_losses l, li;
    if ((s = pn_model_mesh_init(&mY, M, p->Y, p->ops_Y)) != PN_OK) return s;
    pn_model_mesh_align_signs(&mY, mX);
    s = pn_model_eval(M, ws, mX, &mY, &l);
    if (s == PN_OK) {   /* after pn_model_eval: ws->U the centred prediction, ws->Yc the target */
        const int nv = p->Y->nv;
        if (R) {
            double e = 0;
            for (long k = 0; k < 3L * nv; k++) {
                ws->U[k] += R[k];
                e += (ws->U[k] - ws->Yc[k]) * (ws->U[k] - ws->Yc[k]);
            }
            l.mse_vertex = e / nv;
            l.mse_coord = e / (3.0 * nv);
        }
        row->hausdorff = pn_hausdorff_distance(ws->U, nv, ws->Yc, nv);
        row->chamfer = pn_chamfer_distance(ws->U, nv, ws->Yc, nv);
        s = placed_errors(mX, ws->U, p->Y, row);
        pn_model_identity_losses(M, mX, &mY, &li);
        row->mse_vertex = l.mse_vertex;
        row->mse_coord = l.mse_coord;
        row->identity_mse_vertex = li.mse_vertex;
        row->identity_mse_coord = li.mse_coord;
        row->subject = p->subject;
    } else {
        pn_error_prefix("%s: ", p->name);
    }
    pn_model_mesh_free(&mY);
    return s;
}

/* Means over the rows of family f (f < 0: all rows) into *m; returns their count. */
static int rows_mean(const pn_eval_report *r, int f, pn_eval_row *m) {
    memset(m, 0, sizeof *m);
    m->subject = -1;
    m->family = f;
    int n = 0;
    for (int i = 0; i < r->n; i++) n += f < 0 || r->rows[i].family == f;
    for (int i = 0; i < r->n; i++) {
        const pn_eval_row *w = &r->rows[i];
        if (f >= 0 && w->family != f) continue;
        m->mse_vertex += w->mse_vertex / n;
        m->mse_coord += w->mse_coord / n;
        m->identity_mse_vertex += w->identity_mse_vertex / n;
        m->identity_mse_coord += w->identity_mse_coord / n;
        m->hausdorff += w->hausdorff / n;
        m->chamfer += w->chamfer / n;
        m->mse_vertex_placed += w->mse_vertex_placed / n;
        m->identity_mse_vertex_placed += w->identity_mse_vertex_placed / n;
    }
    return n;
}

static void report_means(pn_eval_report *r) {
    rows_mean(r, -1, &r->mean);
    for (int f = 0; f < PN_FAMILY_COUNT; f++) r->family_n[f] = rows_mean(r, f, &r->family_mean[f]);
}

pn_status pn_evaluate(pn_model *M, const pn_eval_options *o, pn_eval_report *r) {
    pn_status s;
    pn_dataset d;
    pn_loader L;
    pn_model_ws ws = {0};
    pn_model_mesh *mX = NULL;
    double **R = NULL;   /* per subject: the residual offset (residual decoding) */
    memset(r, 0, sizeof *r);
    if ((s = pn_dataset_open(&d, o->data_dir, NULL)) != PN_OK) return s;
    memset(&L, 0, sizeof L);
    PN_TRY(pn_dataset_override_splits(&d, o->subjects, PN_SPLIT_NONE));
    pn_operators_opts oo;
    pn_operators_opts_default(&oo);
    oo.K = M->cfg.k_eig;
    pn_loader_options lo = {0};
    lo.split = o->split;
    lo.with_operators = 1;
    lo.ops_opts = &oo;
    lo.cache_dir = o->cache_dir;
    PN_TRY(pn_loader_init(&L, &d, &lo));
    mX = pn_calloc((size_t)d.n_subjects + 1, sizeof *mX);
    r->rows = pn_calloc((size_t)L.n_pairs + 1, sizeof *r->rows);
    r->subject_ids = pn_calloc((size_t)d.n_subjects + 1, sizeof *r->subject_ids);
    R = pn_calloc((size_t)d.n_subjects + 1, sizeof *R);
    if (!mX || !r->rows || !r->subject_ids || !R) { s = PN_ERR_NOMEM; goto fail; }
    r->n_subjects = d.n_subjects;
    for (int i = 0; i < d.n_subjects; i++)
        if (!(r->subject_ids[i] = pn_strdup(d.subjects[i].id))) { s = PN_ERR_NOMEM; goto fail; }
    for (int i = 0; i < L.n_pairs; i++) {
        pn_pair p;
        if (!pose_selected(o, &L, i)) continue;   /* before reading: no operators built */
        PN_TRY(pn_loader_get(&L, i, &p));
        if (!mX[p.subject].x) PN_TRY(pn_model_mesh_init(&mX[p.subject], M, p.X, p.ops_X));
        if (o->residual && !R[p.subject])
            PN_TRY(residual_offset(M, &ws, &mX[p.subject], &R[p.subject]));
        pn_eval_row *row = &r->rows[r->n];
        PN_TRY(eval_pair(M, &ws, &mX[p.subject], &p, R[p.subject], row));
        if (!(row->name = pn_strdup(p.name))) { s = PN_ERR_NOMEM; goto fail; }
        row->family = (int)pn_pose_family_of(pose_name(&p));
        r->n++;
    }
    report_means(r);
    s = PN_OK;
fail:
    for (int i = 0; mX && i < d.n_subjects; i++) pn_model_mesh_free(&mX[i]);
    for (int i = 0; R && i < d.n_subjects; i++) pn_free(R[i]);
    pn_free(R);
    pn_free(mX);
    pn_model_ws_free(&ws);
    pn_loader_free(&L);
    pn_dataset_free(&d);
    if (s != PN_OK) pn_eval_report_free(r);
    return s;
}
