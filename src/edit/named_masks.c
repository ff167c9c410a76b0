/* src/edit/named_masks.c — the masks a dataset names for one of its subjects: a part of its label
 * file, or a named mask of its manifest (edit/mask.h pn_mask_from_dataset): the one lookup of
 * `pandas mask --part/--named` and of the editor's fills. */
#include "edit/mask.h"
#include "core/npy.h"
#include "data/dataset.h"

#include <stdio.h>
#include <string.h>

/* Faces of part `value` of the subject's label file (labels nf int32, one per face of X). */
static pn_status part_faces(const pn_dataset *d, const pn_dataset_subject *sb, int value,
                            const pn_mesh *X, double *m) {
    char path[4096];
    snprintf(path, sizeof path, "%s%s%s", d->root, d->root[0] ? "/" : "", sb->labels);
    pn_npy a;
    pn_status s = pn_npy_read_int32(&a, path);
    if (s != PN_OK) return s;
    if (a.n != X->nf)
        s = PN_FAIL(PN_ERR_INVALID, "%s: %lld labels, the mesh has %d faces", path,
                    (long long)a.n, X->nf);
    else pn_mask_from_labels(a.data, X->nf, value, m);
    pn_npy_free(&a);
    return s;
}

pn_status pn_mask_from_dataset(const pn_dataset *d, int subject, const char *name, int part,
                               const pn_mesh *X, double *m, int *file_error) {
    if (file_error) *file_error = 0;
    PN_ASSERT(subject >= 0 && subject < d->n_subjects);
    const pn_dataset_subject *sb = &d->subjects[subject];
    if (part) {
        int value = -1;
        for (int i = 0; i < d->n_parts; i++)
            if (!strcmp(d->parts[i], name)) value = i;
        if (value < 0) return PN_FAIL(PN_ERR_INVALID, "no part named '%s'", name);
        if (!sb->labels)
            return PN_FAIL(PN_ERR_INVALID, "subject %s has no part labels", sb->id);
        pn_status s = part_faces(d, sb, value, X, m);
        if (file_error) *file_error = s != PN_OK;
        return s;
    }
    int mi = -1;
    for (int i = 0; i < d->n_masks && mi < 0; i++)
        if (!strcmp(d->masks[i].name, name) && !strcmp(d->masks[i].subject_id, sb->id)) mi = i;
    if (mi < 0) return PN_FAIL(PN_ERR_INVALID, "no mask '%s' for subject %s", name, sb->id);
    char path[4096];
    snprintf(path, sizeof path, "%s%s%s", d->root, d->root[0] ? "/" : "", d->masks[mi].file);
    pn_status s = pn_mask_read(path, X, 0, PN_MASK_MAJORITY, NULL, 0, m);
    if (file_error) *file_error = s != PN_OK;
    return s;
}
