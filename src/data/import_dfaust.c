/* src/data/import_dfaust.c — DFAUST registrations (HDF5) read in place, via libhdf5.
 *
 * registrations_{m,f}.hdf5 hold one dataset "<subject>_<sequence>" of shape nv x 3 x T (float)
 * per motion and "faces" (nf x 3 int).  Frame f of a motion is the hyperslab [0:nv, 0:3, f],
 * which read as nv x 3 doubles is V row-major.  Frames kept: the first `first` (n = min(first,
 * T)), then `frames` of them at k * n / frames, k = 0..frames-1 (the paper: 20 of the first 100).
 */
#include "data/import.h"
#include "core/fileio.h"
#include "mesh/mesh.h"

#include <hdf5.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void pn_import_dfaust_options_default(pn_import_dfaust_options *o) {
    memset(o, 0, sizeof *o);
    o->first = 100;
    o->frames = 20;
}

/* HDF5's automatic error printing is switched off while we work (we report ourselves). */
typedef struct { H5E_auto2_t fn; void *data; } h5_quiet;
static void quiet_on(h5_quiet *q) {
    H5Eget_auto2(H5E_DEFAULT, &q->fn, &q->data);
    H5Eset_auto2(H5E_DEFAULT, NULL, NULL);
}
static void quiet_off(const h5_quiet *q) { H5Eset_auto2(H5E_DEFAULT, q->fn, q->data); }

/* Dims of dataset `name` (rank <= 3) into dims; returns the rank or -1 (with a message). */
static int dataset_dims(hid_t file, const char *path, const char *name, hsize_t dims[3]) {
    hid_t ds = H5Dopen2(file, name, H5P_DEFAULT);
    if (ds < 0) { PN_FAIL(PN_ERR_FORMAT, "%s: no dataset \"%s\"", path, name); return -1; }
    hid_t sp = H5Dget_space(ds);
    int rank = sp >= 0 ? H5Sget_simple_extent_ndims(sp) : -1;
    if (rank > 3 || rank < 1) {
        PN_FAIL(PN_ERR_FORMAT, "%s: dataset \"%s\" has %d dimensions, expected %s", path, name,
                rank, strcmp(name, "faces") ? "vertices x 3 x frames" : "faces x 3");
        rank = -1;
    } else {
        H5Sget_simple_extent_dims(sp, dims, NULL);
    }
    if (sp >= 0) H5Sclose(sp);
    H5Dclose(ds);
    return rank;
}

static pn_status read_faces(hid_t file, const char *path, pn_mesh *m, int nv) {
    hsize_t dims[3];
    int rank = dataset_dims(file, path, "faces", dims);
    if (rank < 0) return PN_ERR_FORMAT;
    if (rank != 2 || dims[1] != 3 || dims[0] < 1 || dims[0] > INT32_MAX / 3)
        return PN_FAIL(PN_ERR_FORMAT, "%s: dataset \"faces\" has shape %llu x %llu, expected faces "
                       "x 3", path, (unsigned long long)dims[0],
                       (unsigned long long)(rank > 1 ? dims[1] : 0));
    int nf = (int)dims[0];
    m->F = pn_malloc_array((size_t)nf * 3, sizeof *m->F);
    if (!m->F) return PN_ERR_NOMEM;
    m->nf = nf;
    hid_t ds = H5Dopen2(file, "faces", H5P_DEFAULT);
    herr_t e = H5Dread(ds, H5T_NATIVE_INT32, H5S_ALL, H5S_ALL, H5P_DEFAULT, m->F);
    H5Dclose(ds);
    if (e < 0) return PN_FAIL(PN_ERR_FORMAT, "%s: cannot read \"faces\" as integers", path);
    for (int f = 0; f < 3 * nf; f++)
        if (m->F[f] < 0 || m->F[f] >= nv)
            return PN_FAIL(PN_ERR_FORMAT, "%s: faces[%d] has vertex index %ld, outside [0, %d) "
                           "(the registrations have %d vertices)", path, f / 3, (long)m->F[f], nv, nv);
    return PN_OK;
}

/* Checks a motion dataset's shape; *nv, *T receive vertices and frames. */
static pn_status motion_shape(hid_t file, const char *path, const char *name, int *nv, int *T) {
    hsize_t dims[3];
    int rank = dataset_dims(file, path, name, dims);
    if (rank < 0) return PN_ERR_FORMAT;
    if (rank != 3 || dims[1] != 3 || dims[0] < 1 || dims[2] < 1 || dims[0] > INT32_MAX / 3 ||
        dims[2] > INT32_MAX) {
        char sh[96] = "";
        for (int k = 0; k < rank; k++)
            snprintf(sh + strlen(sh), sizeof sh - strlen(sh), "%s%llu", k ? " x " : "",
                     (unsigned long long)dims[k]);
        return PN_FAIL(PN_ERR_FORMAT, "%s: dataset \"%s\" has shape %s, expected vertices x 3 x "
                       "frames", path, name, sh);
    }
    *nv = (int)dims[0];
    *T = (int)dims[2];
    return PN_OK;
}

pn_status pn_dfaust_frame_read(pn_mesh *m, const char *h5path, const char *dataset, int frame) {
    memset(m, 0, sizeof *m);
    h5_quiet q;
    quiet_on(&q);
    pn_status s = PN_OK;
    hid_t ds = -1, fsp = -1, msp = -1;
    if ((s = pn_regular_file_check(h5path)) != PN_OK) { quiet_off(&q); return s; }
    hid_t file = H5Fopen(h5path, H5F_ACC_RDONLY, H5P_DEFAULT);
    if (file < 0) { s = PN_FAIL(PN_ERR_IO, "%s: cannot open as HDF5", h5path); goto done; }
    int nv, T;
    PN_TRY(motion_shape(file, h5path, dataset, &nv, &T));
    if (frame < 0 || frame >= T) {
        s = PN_FAIL(PN_ERR_INVALID, "%s: dataset \"%s\": frame %d outside [0, %d)", h5path, dataset,
                    frame, T);
        goto fail;
    }
    PN_TRY(read_faces(file, h5path, m, nv));
    if (!(m->V = pn_malloc_array((size_t)nv * 3, sizeof *m->V))) { s = PN_ERR_NOMEM; goto fail; }
    m->nv = nv;
    ds = H5Dopen2(file, dataset, H5P_DEFAULT);
    fsp = H5Dget_space(ds);
    hsize_t start[3] = {0, 0, (hsize_t)frame}, count[3] = {(hsize_t)nv, 3, 1};
    hsize_t mdims[1] = {(hsize_t)nv * 3};
    msp = H5Screate_simple(1, mdims, NULL);
    if (H5Sselect_hyperslab(fsp, H5S_SELECT_SET, start, NULL, count, NULL) < 0 ||
        H5Dread(ds, H5T_NATIVE_DOUBLE, msp, fsp, H5P_DEFAULT, m->V) < 0) {
        s = PN_FAIL(PN_ERR_FORMAT, "%s: dataset \"%s\": cannot read frame %d as numbers", h5path,
                    dataset, frame);
        goto fail;
    }
    s = pn_mesh_validate(m, h5path);
    if (s != PN_OK) pn_error_prefix("dataset \"%s\" frame %d: ", dataset, frame);
fail:
    if (msp >= 0) H5Sclose(msp);
    if (fsp >= 0) H5Sclose(fsp);
    if (ds >= 0) H5Dclose(ds);
    H5Fclose(file);
    if (s != PN_OK) pn_mesh_free(m);
done:
    quiet_off(&q);
    return s;
}

/* ---- opening ------------------------------------------------------------------------------ */

typedef struct { char **names; int n, cap; } name_list;

static herr_t collect(hid_t g, const char *name, const H5L_info_t *info, void *op) {
    name_list *l = op;
    (void)g; (void)info;
    if (!strcmp(name, "faces")) return 0;
    if (l->n == l->cap) {
        l->cap = l->cap ? 2 * l->cap : 64;
        char **nn = pn_realloc(l->names, (size_t)l->cap * sizeof *nn);
        if (!nn) return -1;
        l->names = nn;
    }
    return (l->names[l->n++] = pn_strdup(name)) ? 0 : -1;
}

static char *dash(const char *s) {
    char *r = pn_strdup(s);
    for (char *p = r; p && *p; p++)
        if (*p == '_') *p = '-';
    return r;
}

static int find_subject(const pn_dataset *d, const char *id) {
    for (int i = 0; i < d->n_subjects; i++)
        if (!strcmp(d->subjects[i].id, id)) return i;
    return -1;
}

static pn_status set_item(pn_dataset_item *it, const char *path, const char *ds, int frame,
                          const char *sid, const char *seq) {
    char name[1024];
    char *sq = dash(seq);
    if (!sq) return PN_ERR_NOMEM;
    snprintf(name, sizeof name, "%s_%s-f%04d", sid, sq, frame);
    pn_free(sq);
    it->name = pn_strdup(name);
    it->path = pn_strdup(path);
    it->h5_dataset = pn_strdup(ds);
    it->h5_frame = frame;
    return it->name && it->path && it->h5_dataset ? PN_OK : PN_ERR_NOMEM;
}

/* Adds every motion of one HDF5 file. */
static pn_status open_file(pn_dataset *d, const char *path, const pn_import_dfaust_options *o,
                           int *nv_seen) {
    name_list l = {0};
    pn_status s = pn_regular_file_check(path);   /* a FIFO would block H5Fopen */
    if (s != PN_OK) return s;
    hid_t file = H5Fopen(path, H5F_ACC_RDONLY, H5P_DEFAULT);
    if (file < 0) return PN_FAIL(PN_ERR_IO, "%s: cannot open as HDF5", path);
    if (H5Literate(file, H5_INDEX_NAME, H5_ITER_INC, NULL, collect, &l) < 0) {
        s = PN_FAIL(PN_ERR_FORMAT, "%s: cannot list datasets", path);
        goto fail;
    }
    pn_mesh fm = {0};
    int nv = 0, T = 0;
    if (l.n == 0) { s = PN_FAIL(PN_ERR_FORMAT, "%s: no motion datasets", path); goto fail; }
    PN_TRY(motion_shape(file, path, l.names[0], &nv, &T));
    s = read_faces(file, path, &fm, nv);
    pn_mesh_free(&fm);
    if (s != PN_OK) goto fail;
    if (*nv_seen && nv != *nv_seen) {
        s = PN_FAIL(PN_ERR_FORMAT, "%s: %d vertices, but the other file has %d", path, nv, *nv_seen);
        goto fail;
    }
    *nv_seen = nv;
    for (int i = 0; i < l.n; i++) {
        const char *nm = l.names[i];
        int nvi;
        PN_TRY(motion_shape(file, path, nm, &nvi, &T));
        if (nvi != nv) {
            s = PN_FAIL(PN_ERR_FORMAT, "%s: dataset \"%s\" has %d vertices, \"%s\" has %d", path, nm,
                        nvi, l.names[0], nv);
            goto fail;
        }
        const char *us = strchr(nm, '_');
        if (!us || us == nm || !us[1]) {
            s = PN_FAIL(PN_ERR_FORMAT, "%s: dataset \"%s\" is not named <subject>_<sequence>", path, nm);
            goto fail;
        }
        char sid[256];
        snprintf(sid, sizeof sid, "%.*s", (int)(us - nm), nm);
        const char *seq = us + 1;
        int si = find_subject(d, sid);
        if (si < 0) {
            pn_dataset_subject *ns = pn_realloc(d->subjects, (size_t)(d->n_subjects + 1) * sizeof *ns);
            if (!ns) { s = PN_ERR_NOMEM; goto fail; }
            d->subjects = ns;
            si = d->n_subjects++;
            memset(&ns[si], 0, sizeof ns[si]);
            ns[si].split = PN_SPLIT_NONE;
            if (!(ns[si].id = pn_strdup(sid))) { s = PN_ERR_NOMEM; goto fail; }
        }
        pn_dataset_subject *sub = &d->subjects[si];
        /* neutral: "SEQ" or "SEQ:FRAME" matching this motion, or the first motion */
        if (!sub->tmpl.path) {
            int nf0 = -1;
            if (!o->neutral) nf0 = 0;
            else {
                const char *c = strrchr(o->neutral, ':');
                size_t len = c ? (size_t)(c - o->neutral) : strlen(o->neutral);
                if (strlen(seq) == len && !strncmp(seq, o->neutral, len)) nf0 = c ? atoi(c + 1) : 0;
            }
            if (nf0 >= T) {
                s = PN_FAIL(PN_ERR_INVALID, "%s: dataset \"%s\": neutral frame %d outside [0, %d)",
                            path, nm, nf0, T);
                goto fail;
            }
            if (nf0 >= 0) PN_TRY(set_item(&sub->tmpl, path, nm, nf0, sid, seq));
        }
        int n = o->first > 0 && o->first < T ? o->first : T;
        int nk = o->frames > 0 && o->frames < n ? o->frames : n;
        char *sq = dash(seq);
        pn_dataset_sequence *q = NULL;
        s = sq ? pn_dataset_sequence_begin(d, si, sq, nk, &q) : PN_ERR_NOMEM;
        pn_free(sq);
        if (s != PN_OK) goto fail;
        for (int k = 0; k < nk; k++) {
            int fr = (int)((long long)k * n / nk);
            pn_dataset_item *it = &sub->targets[sub->n_targets];
            memset(it, 0, sizeof *it);
            sub->n_targets++;
            PN_TRY(set_item(it, path, nm, fr, sid, seq));
            PN_TRY(pn_dataset_sequence_add_frame(q, nk, it->name, sub->n_targets - 1));
        }
    }
fail:
    for (int i = 0; i < l.n; i++) pn_free(l.names[i]);
    pn_free(l.names);
    H5Fclose(file);
    return s;
}

static int cmp_subject(const void *a, const void *b) {
    return strcmp(((const pn_dataset_subject *)a)->id, ((const pn_dataset_subject *)b)->id);
}

pn_status pn_import_dfaust_open(pn_dataset *d, const char *src, const pn_import_dfaust_options *o) {
    pn_import_dfaust_options def;
    if (!o) { pn_import_dfaust_options_default(&def); o = &def; }
    memset(d, 0, sizeof *d);
    h5_quiet q;
    quiet_on(&q);
    pn_status s = PN_OK;
    char files[2][4096];
    int nfiles = 0, nv = 0;
    if (pn_is_dir(src)) {
        static const char *names[2] = {"registrations_f.hdf5", "registrations_m.hdf5"};
        for (int i = 0; i < 2; i++) {
            PN_TRY(pn_path_join(files[nfiles], sizeof files[0], src, names[i]));
            FILE *f = fopen(files[nfiles], "rb");
            if (f) { fclose(f); nfiles++; }
        }
        if (!nfiles) {
            s = PN_FAIL(PN_ERR_IO, "%s: neither registrations_m.hdf5 nor registrations_f.hdf5", src);
            goto fail;
        }
    } else {
        snprintf(files[0], sizeof files[0], "%s", src);
        nfiles = 1;
    }
    if (!(d->root = pn_strdup("")) || !(d->generator_json = pn_strdup("{\"importer\":\"dfaust\"}"))) {
        s = PN_ERR_NOMEM;
        goto fail;
    }
    for (int i = 0; i < nfiles; i++) PN_TRY(open_file(d, files[i], o, &nv));
    for (int i = 0; i < d->n_subjects; i++)
        if (!d->subjects[i].tmpl.path) {
            s = PN_FAIL(PN_ERR_INVALID, "%s: subject %s has no sequence \"%s\" for the neutral mesh "
                        "(" PN_PARAM("neutral") ")", src, d->subjects[i].id,
                        o->neutral ? o->neutral : "");
            goto fail;
        }
    /* subjects sorted by id; sequences point at subjects by index, so re-point them */
    qsort(d->subjects, (size_t)d->n_subjects, sizeof *d->subjects, cmp_subject);
    for (int k = 0; k < d->n_sequences; k++)
        d->sequences[k].subject = find_subject(d, d->sequences[k].subject_id);
    pn_dataset_generate_splits(d);
    quiet_off(&q);
    return PN_OK;
fail:
    pn_dataset_free(d);
    quiet_off(&q);
    return s;
}
