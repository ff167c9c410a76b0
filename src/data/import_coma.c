/* src/data/import_coma.c — COMA layout SRC/<subject>/<expression>/<frame>.ply, read in place.
 *
 * Frame selection per expression: every k-th frame, then at most m of those at positions
 * round(j (n - 1) / (m - 1)), j = 0..m-1.  Component removal: union-find over the faces of the
 * first subject's neutral mesh; a component is kept when its vertex count >= fraction x the
 * largest; the same re-indexing (kept vertices in their original order) is applied to every mesh.
 */
#include "data/import.h"
#include "mesh/mesh.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static int uf_find(int *parent, int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
}

pn_status pn_mesh_component_remap(const pn_mesh *m, double fraction, int *remap, int *n_kept,
                                  int *n_dropped_components) {
    int *parent = pn_malloc_array((size_t)m->nv, sizeof *parent);
    int *size = pn_calloc((size_t)m->nv, sizeof *size);
    uint8_t *used = pn_calloc((size_t)m->nv, 1);
    if (!parent || !size || !used) { pn_free(parent); pn_free(size); pn_free(used); return PN_ERR_NOMEM; }
    for (int i = 0; i < m->nv; i++) parent[i] = i;
    for (int f = 0; f < m->nf; f++) {
        const int32_t *t = m->F + 3 * f;
        for (int k = 0; k < 3; k++) used[t[k]] = 1;
        for (int k = 1; k < 3; k++) {
            int a = uf_find(parent, t[0]), b = uf_find(parent, t[k]);
            if (a != b) parent[a] = b;
        }
    }
    int largest = 0, ncomp = 0, nkept_comp = 0;
    for (int i = 0; i < m->nv; i++)
        if (used[i]) size[uf_find(parent, i)]++;
    for (int i = 0; i < m->nv; i++) {
        if (size[i] > largest) largest = size[i];
        ncomp += size[i] > 0;
    }
    double min_size = fraction * largest;
    int kept = 0;
    for (int i = 0; i < m->nv; i++) {
        int r = uf_find(parent, i);
        remap[i] = used[i] && size[r] >= min_size ? kept++ : -1;
    }
    for (int i = 0; i < m->nv; i++) nkept_comp += size[i] > 0 && size[i] >= min_size;
    if (n_kept) *n_kept = kept;
    if (n_dropped_components) *n_dropped_components = ncomp - nkept_comp;
    pn_free(parent);
    pn_free(size);
    pn_free(used);
    return PN_OK;
}

/* Copy of s with '_' and '.' replaced by '-' (the subject-key rule keeps '_' for its own use). */
static char *sanitized(const char *s) {
    char *r = pn_strdup(s);
    for (char *p = r; p && *p; p++)
        if (*p == '_' || *p == '.') *p = '-';
    return r;
}

/* Stem of a frame file without extension, and without a leading "<expression>." (COMA names
 * frames "bareteeth.000001.ply"). */
static void frame_stem(const char *file, const char *expr, char *out, size_t n) {
    size_t el = strlen(expr);
    const char *p = (!strncmp(file, expr, el) && file[el] == '.') ? file + el + 1 : file;
    snprintf(out, n, "%s", p);
    char *dot = strrchr(out, '.');
    if (dot) *dot = 0;
}

static pn_status make_item(pn_dataset_item *it, const char *subj, const char *expr,
                           const char *file, const char *sid) {
    char rel[4096], stem[1024], name[4096];
    memset(it, 0, sizeof *it);
    frame_stem(file, expr, stem, sizeof stem);
    char *e = sanitized(expr), *st = sanitized(stem);
    if (!e || !st) { pn_free(e); pn_free(st); return PN_ERR_NOMEM; }
    snprintf(name, sizeof name, "%s_%s-%s", sid, e, st);
    pn_free(e);
    pn_free(st);
    if (snprintf(rel, sizeof rel, "%s/%s/%s", subj, expr, file) >= (int)sizeof rel)
        return PN_FAIL(PN_ERR_INVALID, "path too long: %s/%s/%s", subj, expr, file);
    it->path = pn_strdup(rel);
    it->name = pn_strdup(name);
    return it->path && it->name ? PN_OK : PN_ERR_NOMEM;
}

/* Kept positions among n frames: every k-th, then at most m evenly spaced.  Returns the count. */
static int select_frames(int n, int every, int m, int *pos) {
    int c = 0;
    if (every < 1) every = 1;
    for (int i = 0; i < n; i += every) pos[c++] = i;
    if (m > 0 && c > m) {
        for (int j = 0; j < m; j++)
            pos[j] = pos[m == 1 ? 0 : (int)lround((double)j * (c - 1) / (m - 1))];
        c = m;
    }
    return c;
}

static pn_status open_subject(pn_dataset *d, const char *src, const char *subj,
                              const pn_import_coma_options *o) {
    char sdir[4096], edir[4096];
    char **ex = NULL, **fr = NULL;
    int ne = 0, nfr = 0, *pos = NULL;
    pn_status s;
    pn_dataset_subject *sub = &d->subjects[d->n_subjects];
    memset(sub, 0, sizeof *sub);
    sub->split = PN_SPLIT_NONE;
    d->n_subjects++;
    if (!(sub->id = sanitized(subj))) return PN_ERR_NOMEM;
    PN_TRY(pn_path_join(sdir, sizeof sdir, src, subj));
    PN_TRY(pn_list_dir(sdir, 1, &ex, &ne));
    if (ne == 0) { s = PN_FAIL(PN_ERR_INVALID, "%s: no expression folders", sdir); goto fail; }
    char want_e[1024] = "", want_f[1024] = "";
    if (o->neutral) {
        snprintf(want_e, sizeof want_e, "%s", o->neutral);
        char *sl = strchr(want_e, '/');
        if (sl) { *sl = 0; snprintf(want_f, sizeof want_f, "%s", sl + 1); }
    }
    int found = 0;
    for (int e = 0; e < ne; e++) {
        PN_TRY(pn_path_join(edir, sizeof edir, sdir, ex[e]));
        PN_TRY(pn_list_dir(edir, 0, &fr, &nfr));
        if (nfr == 0) { s = PN_FAIL(PN_ERR_INVALID, "%s: no frames (*.ply, *.obj)", edir); goto fail; }
        /* neutral */
        if (!found && (!o->neutral || !strcmp(ex[e], want_e))) {
            int k = 0;
            if (want_f[0]) {
                for (k = 0; k < nfr; k++) {
                    char st[1024];
                    snprintf(st, sizeof st, "%s", fr[k]);
                    *strrchr(st, '.') = 0;
                    if (!strcmp(st, want_f)) break;
                }
                if (k == nfr) {
                    s = PN_FAIL(PN_ERR_INVALID, "%s: no frame \"%s\" for the neutral mesh ("
                                PN_PARAM("neutral") " %s)", edir, want_f, o->neutral);
                    goto fail;
                }
            }
            PN_TRY(make_item(&sub->tmpl, subj, ex[e], fr[k], sub->id));
            found = 1;
        }
        pn_free(pos);
        if (!(pos = pn_malloc_array((size_t)nfr, sizeof *pos))) { s = PN_ERR_NOMEM; goto fail; }
        int nk = select_frames(nfr, o->every, o->max_frames, pos);
        char *es = sanitized(ex[e]);
        pn_dataset_sequence *q = NULL;
        s = es ? pn_dataset_sequence_begin(d, d->n_subjects - 1, es, nk, &q) : PN_ERR_NOMEM;
        pn_free(es);
        if (s != PN_OK) goto fail;
        for (int j = 0; j < nk; j++) {
            pn_dataset_item *it = &sub->targets[sub->n_targets++];   /* counted first: freed
                                                                        even when half made */
            PN_TRY(make_item(it, subj, ex[e], fr[pos[j]], sub->id));
            PN_TRY(pn_dataset_sequence_add_frame(q, nk, it->path, sub->n_targets - 1));
        }
        pn_name_list_free(fr, nfr);
        fr = NULL;
        nfr = 0;
    }
    if (!found) {
        s = PN_FAIL(PN_ERR_INVALID, "%s: no expression \"%s\" for the neutral mesh ("
                    PN_PARAM("neutral") " %s)",
                    sdir, want_e, o->neutral);
        goto fail;
    }
    s = PN_OK;
fail:
    pn_free(pos);
    pn_name_list_free(ex, ne);
    pn_name_list_free(fr, nfr);
    return s;
}

pn_status pn_import_coma_open(pn_dataset *d, const char *src, const pn_import_coma_options *o) {
    static const pn_import_coma_options defaults = {0};
    if (!o) o = &defaults;
    memset(d, 0, sizeof *d);
    char **subs = NULL;
    int ns = 0;
    pn_status s;
    if (!pn_is_dir(src)) return PN_FAIL(PN_ERR_IO, "%s: not a folder", src);
    PN_TRY(pn_list_dir(src, 1, &subs, &ns));
    if (ns == 0) {
        s = PN_FAIL(PN_ERR_INVALID, "%s: no subject folders (expected <subject>/<expression>/"
                    "<frame>.ply)", src);
        goto fail;
    }
    if (!(d->root = pn_strdup(src)) || !(d->subjects = pn_calloc((size_t)ns, sizeof *d->subjects)) ||
        !(d->generator_json = pn_strdup("{\"importer\":\"coma\"}"))) {
        s = PN_ERR_NOMEM;
        goto fail;
    }
    for (int i = 0; i < ns; i++) {
        PN_TRY(open_subject(d, src, subs[i], o));
        for (int j = 0; j < i; j++)
            if (!strcmp(d->subjects[j].id, d->subjects[i].id)) {
                s = PN_FAIL(PN_ERR_INVALID, "%s: subjects \"%s\" and \"%s\" have the same key \"%s\" "
                            "once '_' is replaced by '-'", src, subs[j], subs[i], d->subjects[i].id);
                goto fail;
            }
    }
    pn_dataset_generate_splits(d);
    if (o->min_component_fraction > 0) {
        pn_mesh m;
        PN_TRY(pn_dataset_item_read(d, &d->subjects[0].tmpl, &m));
        d->remap_nv_in = m.nv;
        int kept = 0, dropped = 0;
        d->remap = pn_malloc_array((size_t)m.nv, sizeof *d->remap);
        s = d->remap ? pn_mesh_component_remap(&m, o->min_component_fraction, d->remap, &kept, &dropped)
                     : PN_ERR_NOMEM;
        pn_mesh_free(&m);
        if (s != PN_OK) goto fail;
        char g[256];
        snprintf(g, sizeof g, "{\"importer\":\"coma\",\"min_component_fraction\":%g,"
                 "\"vertices_in\":%d,\"vertices_kept\":%d,\"components_dropped\":%d}",
                 o->min_component_fraction, d->remap_nv_in, kept, dropped);
        pn_free(d->generator_json);
        if (!(d->generator_json = pn_strdup(g))) { s = PN_ERR_NOMEM; goto fail; }
    }
    pn_name_list_free(subs, ns);
    return PN_OK;
fail:
    pn_name_list_free(subs, ns);
    pn_dataset_free(d);
    return s;
}
