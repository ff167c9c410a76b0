/* src/data/dataset.c — opening datasets: reference-layout and flat scans, generated splits and
 * sequences, reading items (files or HDF5 frames, with the optional vertex re-indexing).
 *
 * Subject key of "h01_fist-t025.ply" = "h01" (text before the first '_'); a sequence frame
 * "<base>-tNNN" has t = NNN read as d.dd (first digit the integer part): t025 -> 0.25.
 */
#include "data/dataset.h"
#include "data/import.h"
#include "mesh/mesh.h"

#include <dirent.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>

const char *pn_split_name(pn_split s) {
    switch (s) {
    case PN_SPLIT_TRAIN: return "train";
    case PN_SPLIT_VAL: return "val";
    case PN_SPLIT_TEST: return "test";
    case PN_SPLIT_ALL: return "all";
    default: return "none";
    }
}

static void item_free(pn_dataset_item *it) {
    pn_free(it->name);
    pn_free(it->path);
    pn_free(it->h5_dataset);
    memset(it, 0, sizeof *it);
}

void pn_dataset_free(pn_dataset *d) {
    if (!d) return;
    for (int i = 0; d->subjects && i < d->n_subjects; i++) {
        pn_dataset_subject *s = &d->subjects[i];
        pn_free(s->id);
        item_free(&s->tmpl);
        for (int k = 0; s->targets && k < s->n_targets; k++) item_free(&s->targets[k]);
        pn_free(s->targets);
        pn_free(s->labels);
    }
    pn_free(d->subjects);
    for (int i = 0; d->sequences && i < d->n_sequences; i++) {
        pn_dataset_sequence *q = &d->sequences[i];
        for (int k = 0; q->frames && k < q->n_frames; k++) pn_free(q->frames[k].file);
        pn_free(q->frames);
        pn_free(q->name);
        pn_free(q->subject_id);
    }
    pn_free(d->sequences);
    for (int i = 0; d->parts && i < d->n_parts; i++) pn_free(d->parts[i]);
    pn_free(d->parts);
    for (int i = 0; d->masks && i < d->n_masks; i++) {
        pn_free(d->masks[i].name);
        pn_free(d->masks[i].subject_id);
        pn_free(d->masks[i].file);
    }
    pn_free(d->masks);
    pn_free(d->root);
    pn_free(d->name);
    pn_free(d->units);
    pn_free(d->templates_dir);
    pn_free(d->targets_dir);
    pn_free(d->generator_json);
    pn_free(d->remap);
    memset(d, 0, sizeof *d);
}

/* ---- paths and folder listing ------------------------------------------------------------- */

pn_status pn_path_join(char *buf, size_t n, const char *a, const char *b) {
    int len;
    if (!a || !*a || b[0] == '/') len = snprintf(buf, n, "%s", b);
    else len = snprintf(buf, n, "%s%s%s", a, a[strlen(a) - 1] == '/' ? "" : "/", b);
    if (len < 0 || (size_t)len >= n)
        return PN_FAIL(PN_ERR_INVALID, "path too long: %s/%s", a ? a : "", b);
    return PN_OK;
}

pn_status pn_dataset_item_path(const pn_dataset *d, const pn_dataset_item *it, char *buf, size_t n) {
    return pn_path_join(buf, n, d->root, it->path);
}

int pn_is_dir(const char *path) {
    struct stat st;
    return stat(path, &st) == 0 && S_ISDIR(st.st_mode);
}

static int cmp_str(const void *a, const void *b) {
    return strcmp(*(char *const *)a, *(char *const *)b);
}

static int cmp_subject_id(const void *a, const void *b) {
    return strcmp(((const pn_dataset_subject *)a)->id, ((const pn_dataset_subject *)b)->id);
}

static int is_mesh_name(const char *n) {
    size_t k = strlen(n);
    return n[0] != '.' && k > 4 && (!strcasecmp(n + k - 4, ".ply") || !strcasecmp(n + k - 4, ".obj"));
}

void pn_name_list_free(char **names, int n) {
    for (int i = 0; names && i < n; i++) pn_free(names[i]);
    pn_free(names);
}

pn_status pn_list_dir(const char *dir, int want_dirs, char ***names, int *n) {
    *names = NULL;
    *n = 0;
    DIR *dp = opendir(dir);
    if (!dp) return PN_FAIL(PN_ERR_IO, "%s: cannot open folder: %s", dir, strerror(errno));
    int cap = 0;
    pn_status s = PN_OK;
    struct dirent *e;
    while ((e = readdir(dp)) != NULL) {
        if (e->d_name[0] == '.') continue;
        if (want_dirs) {
            char p[4096];
            if (pn_path_join(p, sizeof p, dir, e->d_name) != PN_OK || !pn_is_dir(p)) continue;
        } else if (!is_mesh_name(e->d_name)) {
            continue;
        }
        if (*n == cap) {
            cap = cap ? 2 * cap : 64;
            char **nn = pn_realloc(*names, (size_t)cap * sizeof *nn);
            if (!nn) { s = PN_ERR_NOMEM; break; }
            *names = nn;
        }
        if (!((*names)[*n] = pn_strdup(e->d_name))) { s = PN_ERR_NOMEM; break; }
        (*n)++;
    }
    closedir(dp);
    if (s != PN_OK) { pn_name_list_free(*names, *n); *names = NULL; *n = 0; return s; }
    if (*n) qsort(*names, (size_t)*n, sizeof **names, cmp_str);
    return PN_OK;
}

/* Subject key of a file name: up to the first '_' (the whole stem when there is none). */
static void key_of(const char *fname, char *key, size_t n) {
    size_t k = strcspn(fname, "_.");
    if (fname[k] == '.' && strchr(fname + k, '_')) k = strcspn(fname, "_");
    if (k >= n) k = n - 1;
    memcpy(key, fname, k);
    key[k] = 0;
}

static pn_status set_item(pn_dataset_item *it, const char *rel_dir, const char *fname) {
    char p[4096];
    pn_status s = pn_path_join(p, sizeof p, rel_dir, fname);
    if (s != PN_OK) return s;
    it->path = pn_strdup(p);
    size_t k = strlen(fname) - 4;
    it->name = pn_malloc(k + 1);
    if (!it->path || !it->name) return PN_ERR_NOMEM;
    memcpy(it->name, fname, k);
    it->name[k] = 0;
    return PN_OK;
}

/* Scans templates (tdir_full) and targets (pdir_full) folders; paths recorded relative to the
 * root as tdir_rel/<file>, pdir_rel/<file>. */
static pn_status scan(pn_dataset *d, const char *tdir_full, const char *pdir_full,
                      const char *tdir_rel, const char *pdir_rel) {
    char **tn = NULL, **pn = NULL;
    int nt = 0, np = 0;
    pn_status s;
    PN_TRY(pn_list_dir(tdir_full, 0, &tn, &nt));
    if (nt == 0) {
        s = PN_FAIL(PN_ERR_INVALID, "%s: no template meshes (*.ply, *.obj) in the folder", tdir_full);
        goto fail;
    }
    PN_TRY(pn_list_dir(pdir_full, 0, &pn, &np));
    if (!(d->subjects = pn_calloc((size_t)nt, sizeof *d->subjects))) { s = PN_ERR_NOMEM; goto fail; }
    for (int i = 0; i < nt; i++) {
        char key[256];
        key_of(tn[i], key, sizeof key);
        for (int j = 0; j < d->n_subjects; j++)
            if (!strcmp(d->subjects[j].id, key)) {
                s = PN_FAIL(PN_ERR_INVALID, "%s/%s: a second template for subject \"%s\" (the "
                            "first is %s)", tdir_full, tn[i], key, d->subjects[j].tmpl.path);
                goto fail;
            }
        pn_dataset_subject *sub = &d->subjects[d->n_subjects++];
        sub->split = PN_SPLIT_NONE;
        if (!(sub->id = pn_strdup(key))) { s = PN_ERR_NOMEM; goto fail; }
        PN_TRY(set_item(&sub->tmpl, tdir_rel, tn[i]));
    }
    qsort(d->subjects, (size_t)d->n_subjects, sizeof *d->subjects, cmp_subject_id);
    /* targets: count per subject first, then fill (in sorted file-name order) */
    int *owner = pn_malloc_array((size_t)(np ? np : 1), sizeof *owner);
    if (!owner) { s = PN_ERR_NOMEM; goto fail; }
    for (int k = 0; k < np; k++) {
        char key[256];
        key_of(pn[k], key, sizeof key);
        owner[k] = -1;
        for (int i = 0; i < d->n_subjects; i++)
            if (!strcmp(d->subjects[i].id, key)) { owner[k] = i; break; }
        if (owner[k] < 0) {
            s = PN_FAIL(PN_ERR_INVALID, "%s/%s: subject \"%s\" has no template in %s (subject key = "
                        "the file name up to its first '_', matched exactly)", pdir_full, pn[k],
                        key, tdir_full);
            pn_free(owner);
            goto fail;
        }
        d->subjects[owner[k]].n_targets++;
    }
    for (int i = 0; i < d->n_subjects; i++) {
        pn_dataset_subject *sub = &d->subjects[i];
        sub->targets = pn_calloc((size_t)(sub->n_targets ? sub->n_targets : 1), sizeof *sub->targets);
        if (!sub->targets) { s = PN_ERR_NOMEM; pn_free(owner); goto fail; }
        sub->n_targets = 0;
    }
    for (int k = 0; k < np; k++) {
        pn_dataset_subject *sub = &d->subjects[owner[k]];
        if ((s = set_item(&sub->targets[sub->n_targets++], pdir_rel, pn[k])) != PN_OK) {
            pn_free(owner);
            goto fail;
        }
    }
    pn_free(owner);
    if (!(d->templates_dir = pn_strdup(tdir_rel)) || !(d->targets_dir = pn_strdup(pdir_rel))) {
        s = PN_ERR_NOMEM;
        goto fail;
    }
    PN_TRY(pn_dataset_generate_splits_sequences(d));
    pn_name_list_free(tn, nt);
    pn_name_list_free(pn, np);
    return PN_OK;
fail:
    pn_name_list_free(tn, nt);
    pn_name_list_free(pn, np);
    return s;
}

pn_status pn_dataset_scan_flat(pn_dataset *d, const char *templates_dir, const char *targets_dir) {
    memset(d, 0, sizeof *d);
    pn_status s;
    if (!(d->root = pn_strdup(""))) return PN_ERR_NOMEM;
    if ((s = scan(d, templates_dir, targets_dir, templates_dir, targets_dir)) != PN_OK)
        pn_dataset_free(d);
    return s;
}

static pn_status scan_masks(pn_dataset *d, const char *dir);

pn_status pn_dataset_open(pn_dataset *d, const char *dir, const pn_dataset_options *opt) {
    static const pn_dataset_options none = {0};
    if (!opt) opt = &none;
    memset(d, 0, sizeof *d);
    pn_status s;
    char mpath[4096], tfull[4096], pfull[4096];
    if (!pn_is_dir(dir)) return PN_FAIL(PN_ERR_IO, "%s: not a folder", dir);
    PN_TRY(pn_path_join(mpath, sizeof mpath, dir, "dataset.json"));
    struct stat st;
    if (!opt->ignore_manifest && stat(mpath, &st) == 0) {
        PN_TRY(pn_manifest_read(d, mpath));
        if (!(d->root = pn_strdup(dir))) { s = PN_ERR_NOMEM; goto fail; }
        return PN_OK;
    }
    const char *tdir = opt->templates_dir ? opt->templates_dir : "templates";
    PN_TRY(pn_path_join(tfull, sizeof tfull, dir, tdir));
    if (!pn_is_dir(tfull)) {
        s = PN_FAIL(PN_ERR_INVALID, "%s: no %s/ folder and no dataset.json (expected the "
                    "reference layout templates/<subject>_<name>.ply + poses/<subject>_<pose>.ply)",
                    dir, tdir);
        goto fail;
    }
    const char *pdir = opt->targets_dir;
    static const char *guesses[] = {"poses", "expressions", "targets"};
    for (int i = 0; !pdir && i < 3; i++) {
        PN_TRY(pn_path_join(pfull, sizeof pfull, dir, guesses[i]));
        if (pn_is_dir(pfull)) pdir = guesses[i];
    }
    if (!pdir) {
        s = PN_FAIL(PN_ERR_INVALID, "%s: no targets folder (poses/, expressions/ or targets/; name "
                    "another with " PN_PARAM("targets_dir") " or in dataset.json)", dir);
        goto fail;
    }
    PN_TRY(pn_path_join(pfull, sizeof pfull, dir, pdir));
    if (!pn_is_dir(pfull)) { s = PN_FAIL(PN_ERR_IO, "%s: not a folder", pfull); goto fail; }
    if (!(d->root = pn_strdup(dir))) { s = PN_ERR_NOMEM; goto fail; }
    PN_TRY(scan(d, tfull, pfull, tdir, pdir));
    PN_TRY(pn_dataset_splits_from_meta(d, dir));
    PN_TRY(scan_masks(d, dir));
    return PN_OK;
fail:
    pn_dataset_free(d);
    return s;
}

/* Adds a mask entry (copies of the strings); PN_OK or PN_ERR_NOMEM. */
static pn_status add_mask(pn_dataset *d, int *cap, const char *name, const char *subject,
                          const char *file) {
    if (d->n_masks == *cap) {
        int nc = *cap ? 2 * *cap : 16;
        pn_dataset_mask *p = pn_realloc(d->masks, (size_t)nc * sizeof *p);
        if (!p) return PN_FAIL(PN_ERR_NOMEM, "out of memory");
        d->masks = p;
        *cap = nc;
    }
    pn_dataset_mask *m = &d->masks[d->n_masks++];
    m->name = pn_strdup(name);
    m->subject_id = pn_strdup(subject);
    m->file = pn_strdup(file);
    return m->name && m->subject_id && m->file ? PN_OK : PN_FAIL(PN_ERR_NOMEM, "out of memory");
}

/* A scanned dataset (no manifest) with a masks/ folder: masks/<subject>_<name>.npy is mask
 * <name> of that subject, any other masks/<name>.npy a mask of every subject (the shipped
 * mh_* sets: masks/index.npy), as a manifest would list them.  Sorted by file name. */
static pn_status scan_masks(pn_dataset *d, const char *dir) {
    char mdir[4096];
    pn_status s = pn_path_join(mdir, sizeof mdir, dir, "masks");
    if (s != PN_OK || !pn_is_dir(mdir)) return s;
    struct dirent **ents = NULL;
    int n = scandir(mdir, &ents, NULL, alphasort), cap = 0;
    for (int i = 0; i < n; i++) {
        const char *f = ents[i]->d_name;
        size_t len = strlen(f);
        char name[256], file[300];
        if (s != PN_OK || len <= 4 || len >= sizeof name || strcmp(f + len - 4, ".npy") || f[0] == '.')
            continue;
        snprintf(file, sizeof file, "masks/%s", f);
        int own = -1;
        for (int k = 0; k < d->n_subjects && own < 0; k++) {
            size_t l = strlen(d->subjects[k].id);
            if (!strncmp(f, d->subjects[k].id, l) && f[l] == '_' && len > l + 5) own = k;
        }
        if (own >= 0) {
            size_t l = strlen(d->subjects[own].id) + 1;
            snprintf(name, sizeof name, "%.*s", (int)(len - 4 - l), f + l);
            s = add_mask(d, &cap, name, d->subjects[own].id, file);
        } else {
            snprintf(name, sizeof name, "%.*s", (int)(len - 4), f);
            for (int k = 0; k < d->n_subjects && s == PN_OK; k++)
                s = add_mask(d, &cap, name, d->subjects[k].id, file);
        }
    }
    for (int i = 0; i < n; i++) free(ents[i]);
    free(ents);
    return s;
}

/* ---- generated splits and sequences ----------------------------------------------------- */

/* If name = "<id>_<base>-t<digits>", returns the length of "<id>_<base>" and sets *t. */
static size_t frame_suffix(const char *name, double *t) {
    const char *p = strrchr(name, '-');
    if (!p || p[1] != 't' || !p[2]) return 0;
    double v = 0, scale = 1;
    int nd = 0;
    for (const char *q = p + 2; *q; q++, nd++) {
        if (*q < '0' || *q > '9') return 0;
        v = 10 * v + (*q - '0');
        if (nd) scale *= 10;
    }
    *t = v / scale;
    return (size_t)(p - name);
}

static int cmp_frame(const void *a, const void *b) {
    double x = ((const pn_dataset_frame *)a)->t, y = ((const pn_dataset_frame *)b)->t;
    return (x > y) - (x < y);
}

void pn_dataset_generate_splits(pn_dataset *d) {
    int n = d->n_subjects;
    for (int i = 0; i < n; i++) {
        pn_split sp = PN_SPLIT_TRAIN;
        if (n == 2 && i == 1) sp = PN_SPLIT_TEST;
        if (n >= 3 && i == n - 1) sp = PN_SPLIT_TEST;
        if (n >= 3 && i == n - 2) sp = PN_SPLIT_VAL;
        d->subjects[i].split = sp;
    }
}

pn_status pn_dataset_generate_splits_sequences(pn_dataset *d) {
    pn_dataset_generate_splits(d);
    return pn_dataset_generate_sequences(d);
}

pn_status pn_dataset_generate_sequences(pn_dataset *d) {
    int n = d->n_subjects;
    for (int i = 0; i < n; i++) {
        pn_dataset_subject *sub = &d->subjects[i];
        for (int b = 0; b < sub->n_targets; b++) {
            const char *base = sub->targets[b].name;
            size_t bl = strlen(base);
            int nfr = 0;
            double t;
            for (int k = 0; k < sub->n_targets; k++)
                nfr += frame_suffix(sub->targets[k].name, &t) == bl &&
                       !strncmp(sub->targets[k].name, base, bl);
            if (!nfr) continue;
            pn_dataset_sequence *q = pn_realloc(d->sequences, (size_t)(d->n_sequences + 1) * sizeof *q);
            if (!q) return PN_ERR_NOMEM;
            d->sequences = q;
            q = &d->sequences[d->n_sequences++];
            memset(q, 0, sizeof *q);
            q->subject = i;
            const char *us = strchr(base, '_');
            size_t nl = strlen(sub->id) + 1 + strlen(us ? us + 1 : base) + 1;
            q->name = pn_malloc(nl);
            q->subject_id = pn_strdup(sub->id);
            q->frames = pn_calloc((size_t)nfr + 2, sizeof *q->frames);
            if (!q->name || !q->subject_id || !q->frames) return PN_ERR_NOMEM;
            snprintf(q->name, nl, "%s-%s", sub->id, us ? us + 1 : base);
            q->frames[0] = (pn_dataset_frame){pn_strdup(sub->tmpl.path), 0.0, -1};
            q->n_frames = 1;
            if (!q->frames[0].file) return PN_ERR_NOMEM;
            for (int k = 0; k < sub->n_targets; k++) {
                if (frame_suffix(sub->targets[k].name, &t) != bl || strncmp(sub->targets[k].name, base, bl))
                    continue;
                pn_dataset_frame *f = &q->frames[q->n_frames++];
                *f = (pn_dataset_frame){pn_strdup(sub->targets[k].path), t, k};
                if (!f->file) return PN_ERR_NOMEM;
            }
            qsort(q->frames + 1, (size_t)nfr, sizeof *q->frames, cmp_frame);
            pn_dataset_frame *f = &q->frames[q->n_frames++];
            *f = (pn_dataset_frame){pn_strdup(sub->targets[b].path), 1.0, b};
            if (!f->file) return PN_ERR_NOMEM;
        }
    }
    return PN_OK;
}

void pn_dataset_counts(const pn_dataset *d, int subjects[4], int targets[4]) {
    int s4[4] = {0}, t4[4] = {0};
    for (int i = 0; i < d->n_subjects; i++) {
        int k = d->subjects[i].split == PN_SPLIT_NONE ? 3 : (int)d->subjects[i].split;
        s4[k]++;
        t4[k] += d->subjects[i].n_targets;
    }
    if (subjects) memcpy(subjects, s4, sizeof s4);
    if (targets) memcpy(targets, t4, sizeof t4);
}

/* ---- reading items ----------------------------------------------------------------------- */

pn_status pn_mesh_remap_apply(pn_mesh *out, const pn_mesh *in, const int *remap) {
    int nv = 0, nf = 0;
    for (int i = 0; i < in->nv; i++) nv = remap[i] >= nv ? remap[i] + 1 : nv;
    for (int f = 0; f < in->nf; f++) {
        const int32_t *t = in->F + 3 * f;
        nf += remap[t[0]] >= 0 && remap[t[1]] >= 0 && remap[t[2]] >= 0;
    }
    pn_status s = pn_mesh_alloc(out, nv, nf, in->vcolor != NULL);
    if (s != PN_OK) return s;
    for (int i = 0; i < in->nv; i++) {
        if (remap[i] < 0) continue;
        memcpy(out->V + 3 * remap[i], in->V + 3 * i, 3 * sizeof *in->V);
        if (in->vcolor) memcpy(out->vcolor + 3 * remap[i], in->vcolor + 3 * i, 3);
    }
    nf = 0;
    for (int f = 0; f < in->nf; f++) {
        const int32_t *t = in->F + 3 * f;
        if (remap[t[0]] < 0 || remap[t[1]] < 0 || remap[t[2]] < 0) continue;
        for (int k = 0; k < 3; k++) out->F[3 * nf + k] = remap[t[k]];
        nf++;
    }
    return PN_OK;
}

pn_status pn_dataset_item_read(const pn_dataset *d, const pn_dataset_item *it, pn_mesh *m) {
    char p[4096];
    memset(m, 0, sizeof *m);
    pn_status s = pn_dataset_item_path(d, it, p, sizeof p);
    if (s != PN_OK) return s;
    pn_mesh raw;
    if (it->h5_dataset) s = pn_dfaust_frame_read(&raw, p, it->h5_dataset, it->h5_frame);
    else s = pn_mesh_read(&raw, p);
    if (s != PN_OK) return s;
    if (!it->h5_dataset && (s = pn_mesh_validate(&raw, p)) != PN_OK) { pn_mesh_free(&raw); return s; }
    if (!d->remap) { *m = raw; return PN_OK; }
    if (raw.nv != d->remap_nv_in) {
        s = PN_FAIL(PN_ERR_INVALID, "%s: %d vertices, expected %d (the component removal was "
                    "computed on a mesh of that size)", p, raw.nv, d->remap_nv_in);
    } else {
        s = pn_mesh_remap_apply(m, &raw, d->remap);
    }
    pn_mesh_free(&raw);
    return s;
}

pn_status pn_dataset_override_splits(pn_dataset *d, const char *const lists[3], pn_split rest) {
    if (!lists[0] && !lists[1] && !lists[2]) return PN_OK;
    int *seen = pn_calloc((size_t)d->n_subjects + 1, sizeof *seen);
    if (!seen) return PN_ERR_NOMEM;
    for (int i = 0; i < d->n_subjects; i++) d->subjects[i].split = rest;
    pn_status s = PN_OK;
    for (int k = 0; k < 3 && s == PN_OK; k++) {
        for (const char *p = lists[k]; p && *p && s == PN_OK;) {
            const char *e = strchr(p, ',');
            size_t n = e ? (size_t)(e - p) : strlen(p);
            int found = -1;
            for (int i = 0; n && i < d->n_subjects; i++)
                if (strlen(d->subjects[i].id) == n && !strncmp(d->subjects[i].id, p, n)) found = i;
            if (n && found < 0)
                s = PN_FAIL(PN_ERR_INVALID, "\036%s\037: no subject '%.*s' in the dataset",
                            pn_split_name((pn_split)k), (int)n, p);
            else if (n && seen[found])
                s = PN_FAIL(PN_ERR_INVALID, "\036%s\037: subject '%.*s' is listed twice",
                            pn_split_name((pn_split)k), (int)n, p);
            else if (n) {
                seen[found] = 1;
                d->subjects[found].split = (pn_split)k;
            }
            p += n + (e != NULL);
        }
    }
    pn_free(seen);
    return s;
}

pn_status pn_dataset_sequence_begin(pn_dataset *d, int si, const char *part, int nk,
                                    pn_dataset_sequence **out) {
    pn_dataset_subject *sub = &d->subjects[si];
    pn_dataset_item *t = pn_realloc(sub->targets, (size_t)(sub->n_targets + nk) * sizeof *t);
    if (t) sub->targets = t;
    pn_dataset_sequence *q = pn_realloc(d->sequences, (size_t)(d->n_sequences + 1) * sizeof *q);
    if (q) d->sequences = q;
    if (!t || !q) return PN_ERR_NOMEM;
    q = &d->sequences[d->n_sequences++];
    memset(q, 0, sizeof *q);
    q->subject = si;
    size_t nl = strlen(sub->id) + strlen(part) + 2;
    q->subject_id = pn_strdup(sub->id);
    q->name = pn_malloc(nl);
    q->frames = pn_calloc((size_t)nk + 1, sizeof *q->frames);
    if (!q->subject_id || !q->name || !q->frames) return PN_ERR_NOMEM;
    snprintf(q->name, nl, "%s-%s", sub->id, part);
    *out = q;
    return PN_OK;
}

pn_status pn_dataset_sequence_add_frame(pn_dataset_sequence *q, int nk, const char *file,
                                        int target) {
    int j = q->n_frames;
    q->frames[j] = (pn_dataset_frame){pn_strdup(file), nk > 1 ? (double)j / (nk - 1) : 0.0, target};
    if (!q->frames[j].file) return PN_ERR_NOMEM;
    q->n_frames = j + 1;
    return PN_OK;
}
