/* src/data/export.c — pn_dataset_export: any dataset (scanned, from a manifest, or an importer's
 * in-place view) written as the reference layout + dataset.json.
 *
 * out/templates/<item name>.ply, out/poses/<item name>.ply (binary PLY via pn_mesh_write), the
 * label/mask .npy files copied to the same relative paths, sequences re-pointed to the new files.
 */
#include "data/import.h"
#include "core/fileio.h"
#include "core/progress.h"
#include "mesh/mesh.h"

#include <stdio.h>
#include <string.h>

static pn_status copy_file(const char *from, const char *to) {
    unsigned char *data;
    size_t size;
    pn_status s = pn_read_file(from, (size_t)1 << 32, &data, &size);
    if (s != PN_OK) return s;
    pn_atomic_file af;
    if ((s = pn_atomic_open(&af, to)) == PN_OK) {
        fwrite(data, 1, size, af.f);
        s = pn_atomic_commit(&af);
    }
    pn_free(data);
    return s;
}

/* Copies rel (relative to d->root) to out/rel, creating its folder. */
static pn_status copy_rel(const pn_dataset *d, const char *rel, const char *out) {
    char a[4096], b[4096];
    pn_status s;
    if ((s = pn_path_join(a, sizeof a, d->root, rel)) != PN_OK) return s;
    if (rel[0] == '/') return PN_FAIL(PN_ERR_INVALID, "%s: absolute paths cannot be exported", rel);
    if ((s = pn_path_join(b, sizeof b, out, rel)) != PN_OK) return s;
    char *slash = strrchr(b, '/');
    if (slash) {
        *slash = 0;
        s = pn_mkdir_p(b);
        *slash = '/';
        if (s != PN_OK) return s;
    }
    return copy_file(a, b);
}

static pn_status set_path(char **dst, const char *dir, const char *name) {
    size_t n = strlen(dir) + strlen(name) + 6;
    char *p = pn_malloc(n);
    if (!p) return PN_ERR_NOMEM;
    snprintf(p, n, "%s/%s.ply", dir, name);
    pn_free(*dst);
    *dst = p;
    return PN_OK;
}

/* Two items of one folder must not get one file name (importers replace '_' by '-', which could
 * merge "a_b" and "a-b"). */
static pn_status check_file_names(const pn_dataset *d) {
    for (int i = 0; i < d->n_subjects; i++) {
        const pn_dataset_subject *sub = &d->subjects[i];
        for (int j = 0; j < i; j++)
            if (!strcmp(d->subjects[j].tmpl.name, sub->tmpl.name))
                return PN_FAIL(PN_ERR_INVALID, "%s and %s would both be written as templates/%s.ply",
                               d->subjects[j].tmpl.path, sub->tmpl.path, sub->tmpl.name);
        for (int k = 0; k < sub->n_targets; k++)
            for (int j = 0; j < k; j++)
                if (!strcmp(sub->targets[j].name, sub->targets[k].name))
                    return PN_FAIL(PN_ERR_INVALID, "%s and %s would both be written as poses/%s.ply",
                                   sub->targets[j].path, sub->targets[k].path, sub->targets[k].name);
    }
    return PN_OK;
}

/* Subject `in` of d written under out (its template, its targets, its labels) and described in
 * os (of the output dataset, freed with it); bar (may be NULL) advanced per mesh from *done. */
static pn_status export_subject(const pn_dataset *d, const pn_dataset_subject *in,
                                pn_dataset_subject *os, const char *out, pn_progress *bar,
                                long *done) {
    pn_status s;
    char path[4096];
    os->split = in->split;
    if (!(os->id = pn_strdup(in->id)) || !(os->tmpl.name = pn_strdup(in->tmpl.name)))
        return PN_ERR_NOMEM;
    if ((s = set_path(&os->tmpl.path, "templates", in->tmpl.name)) != PN_OK) return s;
    os->targets = pn_calloc((size_t)(in->n_targets ? in->n_targets : 1), sizeof *os->targets);
    if (!os->targets) return PN_ERR_NOMEM;
    os->n_targets = in->n_targets;
    pn_mesh X, Y;
    if ((s = pn_dataset_item_read(d, &in->tmpl, &X)) != PN_OK) return s;
    s = pn_path_join(path, sizeof path, out, os->tmpl.path);
    if (s == PN_OK) s = pn_mesh_write(&X, path, NULL, NULL);
    if (s != PN_OK) { pn_mesh_free(&X); return s; }
    if (bar) pn_progress_update(bar, ++*done, NULL);
    for (int k = 0; k < in->n_targets && s == PN_OK; k++) {
        const pn_dataset_item *it = &in->targets[k];
        if (!(os->targets[k].name = pn_strdup(it->name))) { s = PN_ERR_NOMEM; break; }
        if ((s = set_path(&os->targets[k].path, "poses", it->name)) != PN_OK) break;
        if ((s = pn_dataset_item_read(d, it, &Y)) != PN_OK) break;
        char src[4096];
        pn_dataset_item_path(d, it, src, sizeof src);
        if (it->h5_dataset)
            snprintf(src + strlen(src), sizeof src - strlen(src), ":%s[%d]", it->h5_dataset,
                     it->h5_frame);
        s = pn_mesh_same_connectivity(&X, &Y, src);
        if (s == PN_OK) s = pn_path_join(path, sizeof path, out, os->targets[k].path);
        if (s == PN_OK) s = pn_mesh_write(&Y, path, NULL, NULL);
        pn_mesh_free(&Y);
        if (bar) pn_progress_update(bar, ++*done, NULL);
    }
    pn_mesh_free(&X);
    if (s != PN_OK) return s;
    if (in->labels) {
        if ((s = copy_rel(d, in->labels, out)) != PN_OK) return s;
        if (!(os->labels = pn_strdup(in->labels))) return PN_ERR_NOMEM;
    }
    return PN_OK;
}

/* o's sequences: d's, their frames re-pointed to o's files. */
static pn_status export_sequences(const pn_dataset *d, pn_dataset *o) {
    for (int q = 0; q < d->n_sequences; q++) {
        const pn_dataset_sequence *in = &d->sequences[q];
        pn_dataset_sequence *os = &o->sequences[q];
        os->name = pn_strdup(in->name);
        os->subject_id = pn_strdup(in->subject_id);
        os->subject = in->subject;
        os->frames = pn_calloc((size_t)(in->n_frames ? in->n_frames : 1), sizeof *os->frames);
        if (!os->name || !os->subject_id || !os->frames) return PN_ERR_NOMEM;
        os->n_frames = in->n_frames;
        const pn_dataset_subject *sub = in->subject >= 0 ? &o->subjects[in->subject] : NULL;
        for (int k = 0; k < in->n_frames; k++) {
            const pn_dataset_frame *f = &in->frames[k];
            const char *file = !sub || f->target == -2 ? f->file
                             : f->target == -1 ? sub->tmpl.path : sub->targets[f->target].path;
            os->frames[k] = (pn_dataset_frame){pn_strdup(file), f->t, f->target};
            if (!os->frames[k].file) return PN_ERR_NOMEM;
        }
    }
    return PN_OK;
}

pn_status pn_dataset_export(const pn_dataset *d, const char *out, const char *progress) {
    pn_status s;
    char dir[4096], path[4096];
    pn_dataset o;
    memset(&o, 0, sizeof o);
    if ((s = check_file_names(d)) != PN_OK) return s;
    PN_TRY(pn_mkdir_p(out));
    PN_TRY(pn_path_join(dir, sizeof dir, out, "templates"));
    PN_TRY(pn_mkdir_p(dir));
    PN_TRY(pn_path_join(dir, sizeof dir, out, "poses"));
    PN_TRY(pn_mkdir_p(dir));

    /* the output dataset: same names, splits, parts, masks; new paths */
    o.n_subjects = d->n_subjects;
    o.subjects = pn_calloc((size_t)(d->n_subjects ? d->n_subjects : 1), sizeof *o.subjects);
    o.n_sequences = d->n_sequences;
    o.sequences = pn_calloc((size_t)(d->n_sequences ? d->n_sequences : 1), sizeof *o.sequences);
    if (!o.subjects || !o.sequences) { s = PN_ERR_NOMEM; goto fail; }
    o.name = d->name ? pn_strdup(d->name) : NULL;
    o.units = d->units ? pn_strdup(d->units) : NULL;
    o.templates_dir = pn_strdup("templates");
    o.targets_dir = pn_strdup("poses");
    o.generator_json = d->generator_json ? pn_strdup(d->generator_json) : NULL;
    if (!o.templates_dir || !o.targets_dir) { s = PN_ERR_NOMEM; goto fail; }

    long total = 0, done = 0;
    for (int i = 0; i < d->n_subjects; i++) total += 1 + d->subjects[i].n_targets;
    pn_progress bar;
    if (progress) pn_progress_init(&bar, progress, total);
    for (int i = 0; i < d->n_subjects; i++)
        PN_TRY(export_subject(d, &d->subjects[i], &o.subjects[i], out, progress ? &bar : NULL,
                              &done));
    if (progress) pn_progress_finish(&bar, NULL);
    PN_TRY(export_sequences(d, &o));
    if (d->n_parts) {
        if (!(o.parts = pn_calloc((size_t)d->n_parts, sizeof *o.parts))) { s = PN_ERR_NOMEM; goto fail; }
        for (; o.n_parts < d->n_parts; o.n_parts++)
            if (!(o.parts[o.n_parts] = pn_strdup(d->parts[o.n_parts]))) { s = PN_ERR_NOMEM; goto fail; }
    }
    if (d->n_masks) {
        if (!(o.masks = pn_calloc((size_t)d->n_masks, sizeof *o.masks))) { s = PN_ERR_NOMEM; goto fail; }
        for (; o.n_masks < d->n_masks; o.n_masks++) {
            const pn_dataset_mask *m = &d->masks[o.n_masks];
            PN_TRY(copy_rel(d, m->file, out));
            pn_dataset_mask *om = &o.masks[o.n_masks];
            om->name = pn_strdup(m->name);
            om->subject_id = pn_strdup(m->subject_id);
            om->file = pn_strdup(m->file);
            if (!om->name || !om->subject_id || !om->file) { o.n_masks++; s = PN_ERR_NOMEM; goto fail; }
        }
    }
    PN_TRY(pn_path_join(path, sizeof path, out, "dataset.json"));
    PN_TRY(pn_manifest_write(&o, path));
    pn_dataset_free(&o);
    return PN_OK;
fail:
    pn_dataset_free(&o);
    return s;
}
