/* src/data/check.c — pn_dataset_check: read every file a dataset names and report per file.
 *
 * A target is registered to its template when it has the same vertex count and the identical
 * face list (pn_mesh_same_connectivity); labels are one int per template face in [0, n_parts);
 * masks are checked by the caller's reader (pn_dataset_check_masks), else only read as .npy.
 */
#include "data/import.h"
#include "core/npy.h"
#include "core/progress.h"
#include "mesh/mesh.h"

#include <stdio.h>
#include <string.h>

void pn_dataset_report_free(pn_dataset_report *r) {
    if (!r) return;
    for (int i = 0; r->problems && i < r->n_problems; i++) {
        pn_free(r->problems[i].file);
        pn_free(r->problems[i].message);
    }
    pn_free(r->problems);
    pn_free(r->subject_nv);
    pn_free(r->subject_nf);
    memset(r, 0, sizeof *r);
}

/* Records the outcome of one checked file: s = PN_OK counts it ok, otherwise the last error is
 * the problem.  Returns PN_ERR_NOMEM only when the report itself cannot grow. */
static pn_status record(pn_dataset_report *r, const char *file, pn_status s) {
    r->n_checked++;
    if (s == PN_OK) { r->n_ok++; return PN_OK; }
    if (s == PN_ERR_NOMEM) return s;
    pn_dataset_problem *p = pn_realloc(r->problems, (size_t)(r->n_problems + 1) * sizeof *p);
    if (!p) return PN_ERR_NOMEM;
    r->problems = p;
    p = &r->problems[r->n_problems];
    p->file = pn_strdup(file);
    p->message = pn_strdup(pn_last_error());
    p->status = s;
    if (!p->file || !p->message) { pn_free(p->file); pn_free(p->message); return PN_ERR_NOMEM; }
    r->n_problems++;
    return PN_OK;
}

static pn_status check_labels(const pn_dataset *d, const char *rel, int nf) {
    char p[4096];
    pn_npy a;
    pn_status s = pn_path_join(p, sizeof p, d->root, rel);
    if (s != PN_OK) return s;
    if ((s = pn_npy_read_int32(&a, p)) != PN_OK) return s;
    if (a.ndim != 1 || a.n != nf) {
        s = PN_FAIL(PN_ERR_INVALID, "%s: %lld labels, expected one per template face (%d)", p,
                    (long long)a.n, nf);
    } else {
        const int32_t *l = a.data;
        for (int f = 0; f < nf; f++)
            if (l[f] < 0 || (d->n_parts && l[f] >= d->n_parts)) {
                s = PN_FAIL(PN_ERR_INVALID, "%s: face %d has label %d, outside [0, %d) (the "
                            "manifest names %d parts)", p, f, (int)l[f], d->n_parts, d->n_parts);
                break;
            }
    }
    pn_npy_free(&a);
    return s;
}

pn_status pn_dataset_check(const pn_dataset *d, pn_dataset_report *r, const char *progress) {
    return pn_dataset_check_masks(d, r, progress, NULL);
}

pn_status pn_dataset_check_masks(const pn_dataset *d, pn_dataset_report *r, const char *progress,
                                 pn_dataset_mask_check mask_check) {
    pn_status s = PN_OK;
    memset(r, 0, sizeof *r);
    r->subject_nv = pn_calloc((size_t)(d->n_subjects ? d->n_subjects : 1), sizeof *r->subject_nv);
    r->subject_nf = pn_calloc((size_t)(d->n_subjects ? d->n_subjects : 1), sizeof *r->subject_nf);
    if (!r->subject_nv || !r->subject_nf) { s = PN_ERR_NOMEM; goto fail; }
    long total = 0, done = 0;
    for (int i = 0; i < d->n_subjects; i++) total += 1 + d->subjects[i].n_targets;
    pn_progress bar;
    if (progress) pn_progress_init(&bar, progress, total);
    for (int i = 0; i < d->n_subjects; i++) {
        const pn_dataset_subject *sub = &d->subjects[i];
        pn_mesh X, Y;
        char p[4096];
        pn_status st = pn_dataset_item_read(d, &sub->tmpl, &X);
        PN_TRY(record(r, sub->tmpl.path, st));
        int have_x = st == PN_OK;
        if (have_x) { r->subject_nv[i] = X.nv; r->subject_nf[i] = X.nf; }
        for (int k = 0; k < sub->n_targets; k++) {
            const pn_dataset_item *it = &sub->targets[k];
            st = pn_dataset_item_read(d, it, &Y);
            if (st == PN_OK && have_x) {
                pn_dataset_item_path(d, it, p, sizeof p);
                st = pn_mesh_same_connectivity(&X, &Y, p);
                if (st != PN_OK)
                    pn_error_prefix("not registered to its template %s: ", sub->tmpl.path);
            } else if (st == PN_OK) {
                st = PN_FAIL(PN_ERR_INVALID, "%s: not checked (its template %s is unreadable)",
                             it->path, sub->tmpl.path);
            }
            pn_mesh_free(&Y);
            if ((s = record(r, it->path, st)) != PN_OK) { pn_mesh_free(&X); goto fail; }
            if (progress) pn_progress_update(&bar, ++done, NULL);
        }
        if (progress) pn_progress_update(&bar, ++done, NULL);
        if (sub->labels) {
            st = have_x ? check_labels(d, sub->labels, X.nf)
                        : PN_FAIL(PN_ERR_INVALID, "%s: not checked (template unreadable)", sub->labels);
            if ((s = record(r, sub->labels, st)) != PN_OK) { pn_mesh_free(&X); goto fail; }
        }
        for (int m = 0; m < d->n_masks; m++) {
            const pn_dataset_mask *mk = &d->masks[m];
            if (strcmp(mk->subject_id, sub->id)) continue;
            if (!have_x) {
                st = PN_FAIL(PN_ERR_INVALID, "%s: not checked (template unreadable)", mk->file);
            } else if ((st = pn_path_join(p, sizeof p, d->root, mk->file)) == PN_OK) {
                if (mask_check) {
                    st = mask_check(p, &X);
                } else {
                    pn_npy a;
                    if ((st = pn_npy_read(&a, p, PN_NPY_FLOAT64)) == PN_OK) pn_npy_free(&a);
                }
                if (st != PN_OK && st != PN_ERR_NOMEM) pn_error_prefix("mask \"%s\": ", mk->name);
            }
            if ((s = record(r, mk->file, st)) != PN_OK) { pn_mesh_free(&X); goto fail; }
        }
        pn_mesh_free(&X);
    }
    for (int q = 0; q < d->n_sequences; q++) {
        const pn_dataset_sequence *sq = &d->sequences[q];
        for (int k = 0; k < sq->n_frames; k++) {
            if (sq->frames[k].target != -2) continue;
            pn_status st = PN_FAIL(PN_ERR_INVALID, "sequence \"%s\": frame %d (%s) is neither the "
                                   "template nor a target of subject %s", sq->name, k,
                                   sq->frames[k].file, sq->subject_id);
            PN_TRY(record(r, sq->frames[k].file, st));
        }
    }
    if (progress) pn_progress_finish(&bar, NULL);
    pn_error_clear();
    return PN_OK;
fail:
    pn_dataset_report_free(r);
    return PN_FAIL(PN_ERR_NOMEM, "dataset check: out of memory");
}
