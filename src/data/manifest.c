/* src/data/manifest.c — dataset.json (version 1) to and from pn_dataset, with cJSON.
 *
 * Structure problems (wrong types, a split or sequence naming an unknown subject, a subject in two
 * splits) fail the parse with the entry named; file problems (missing meshes, bad registration)
 * are left to pn_dataset_check, which reports them per file.  Format: docs/formats.md.
 */
#include "data/dataset.h"
#include "core/fileio.h"
#include "data/import.h"

#include <cjson/cJSON.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

/* Stem of a path: base name without its last extension. */
static char *stem_of(const char *path) {
    const char *b = strrchr(path, '/');
    b = b ? b + 1 : path;
    const char *dot = strrchr(b, '.');
    size_t n = dot && dot != b ? (size_t)(dot - b) : strlen(b);
    char *s = pn_malloc(n + 1);
    if (s) { memcpy(s, b, n); s[n] = 0; }
    return s;
}

static pn_status item_from_path(pn_dataset_item *it, const char *path) {
    memset(it, 0, sizeof *it);
    it->path = pn_strdup(path);
    it->name = stem_of(path);
    return it->path && it->name ? PN_OK : PN_ERR_NOMEM;
}

/* Optional string member: *out = copy or NULL.  Fails when present but not a string. */
static pn_status opt_string(const cJSON *o, const char *key, char **out, const char *name,
                            const char *where) {
    *out = NULL;
    const cJSON *v = cJSON_GetObjectItemCaseSensitive(o, key);
    if (!v || cJSON_IsNull(v)) return PN_OK;
    if (!cJSON_IsString(v))
        return PN_FAIL(PN_ERR_FORMAT, "%s: %s\"%s\" must be a string", name, where, key);
    return (*out = pn_strdup(v->valuestring)) ? PN_OK : PN_ERR_NOMEM;
}

static int find_subject(const pn_dataset *d, const char *id) {
    for (int i = 0; i < d->n_subjects; i++)
        if (!strcmp(d->subjects[i].id, id)) return i;
    return -1;
}

static pn_status parse_subjects(pn_dataset *d, const char *name, const cJSON *arr) {
    if (!cJSON_IsArray(arr)) return PN_FAIL(PN_ERR_FORMAT, "%s: \"subjects\" must be an array", name);
    int n = cJSON_GetArraySize(arr);
    if (!(d->subjects = pn_calloc((size_t)(n ? n : 1), sizeof *d->subjects))) return PN_ERR_NOMEM;
    pn_status s;
    for (int i = 0; i < n; i++) {
        const cJSON *o = cJSON_GetArrayItem(arr, i);
        pn_dataset_subject *sub = &d->subjects[i];
        d->n_subjects = i + 1;
        sub->split = PN_SPLIT_NONE;
        char where[48];
        snprintf(where, sizeof where, "subjects[%d]: ", i);
        if (!cJSON_IsObject(o)) return PN_FAIL(PN_ERR_FORMAT, "%s: %snot an object", name, where);
        if ((s = opt_string(o, "id", &sub->id, name, where)) != PN_OK) return s;
        if (!sub->id) return PN_FAIL(PN_ERR_FORMAT, "%s: %sno \"id\"", name, where);
        if (find_subject(d, sub->id) != i)
            return PN_FAIL(PN_ERR_FORMAT, "%s: %ssubject \"%s\" listed twice", name, where, sub->id);
        char *tp;
        if ((s = opt_string(o, "template", &tp, name, where)) != PN_OK) return s;
        if (!tp) return PN_FAIL(PN_ERR_FORMAT, "%s: %ssubject \"%s\" has no template", name, where, sub->id);
        s = item_from_path(&sub->tmpl, tp);
        pn_free(tp);
        if (s != PN_OK) return s;
        if ((s = opt_string(o, "labels", &sub->labels, name, where)) != PN_OK) return s;
        const cJSON *ts = cJSON_GetObjectItemCaseSensitive(o, "targets");
        if (ts && !cJSON_IsArray(ts))
            return PN_FAIL(PN_ERR_FORMAT, "%s: %s\"targets\" must be an array", name, where);
        int nt = ts ? cJSON_GetArraySize(ts) : 0;
        if (!(sub->targets = pn_calloc((size_t)(nt ? nt : 1), sizeof *sub->targets))) return PN_ERR_NOMEM;
        for (int k = 0; k < nt; k++) {
            const cJSON *t = cJSON_GetArrayItem(ts, k);
            if (!cJSON_IsString(t))
                return PN_FAIL(PN_ERR_FORMAT, "%s: %stargets[%d] must be a string", name, where, k);
            sub->n_targets = k + 1;   /* counted first: a half-made item is freed too */
            if ((s = item_from_path(&sub->targets[k], t->valuestring)) != PN_OK) return s;
        }
    }
    return PN_OK;
}

static pn_status parse_splits(pn_dataset *d, const char *name, const cJSON *o) {
    if (!o) return PN_OK;
    if (!cJSON_IsObject(o)) return PN_FAIL(PN_ERR_FORMAT, "%s: \"splits\" must be an object", name);
    for (int sp = PN_SPLIT_TRAIN; sp <= PN_SPLIT_TEST; sp++) {
        const cJSON *a = cJSON_GetObjectItemCaseSensitive(o, pn_split_name((pn_split)sp));
        if (!a && sp == PN_SPLIT_VAL) a = cJSON_GetObjectItemCaseSensitive(o, "validation");
        if (!a) continue;
        if (!cJSON_IsArray(a))
            return PN_FAIL(PN_ERR_FORMAT, "%s: splits.%s must be an array of subject ids", name,
                           pn_split_name((pn_split)sp));
        const cJSON *e;
        cJSON_ArrayForEach(e, a) {
            if (!cJSON_IsString(e))
                return PN_FAIL(PN_ERR_FORMAT, "%s: splits.%s: entries must be strings", name,
                               pn_split_name((pn_split)sp));
            int k = find_subject(d, e->valuestring);
            if (k < 0)
                return PN_FAIL(PN_ERR_INVALID, "%s: splits.%s: subject \"%s\" is not in "
                               "\"subjects\"", name, pn_split_name((pn_split)sp), e->valuestring);
            if (d->subjects[k].split != PN_SPLIT_NONE)
                return PN_FAIL(PN_ERR_INVALID, "%s: subject \"%s\" is in splits %s and %s", name,
                               e->valuestring, pn_split_name(d->subjects[k].split),
                               pn_split_name((pn_split)sp));
            d->subjects[k].split = (pn_split)sp;
        }
    }
    return PN_OK;
}

/* Index of file among the subject's template (-1) and targets (>= 0); -2 when absent. */
static int frame_target(const pn_dataset_subject *sub, const char *file) {
    if (!strcmp(sub->tmpl.path, file)) return -1;
    for (int k = 0; k < sub->n_targets; k++)
        if (!strcmp(sub->targets[k].path, file)) return k;
    return -2;
}

static pn_status parse_sequences(pn_dataset *d, const char *name, const cJSON *arr) {
    if (!arr) return PN_OK;
    if (!cJSON_IsArray(arr)) return PN_FAIL(PN_ERR_FORMAT, "%s: \"sequences\" must be an array", name);
    int n = cJSON_GetArraySize(arr);
    if (!(d->sequences = pn_calloc((size_t)(n ? n : 1), sizeof *d->sequences))) return PN_ERR_NOMEM;
    pn_status s;
    for (int i = 0; i < n; i++) {
        const cJSON *o = cJSON_GetArrayItem(arr, i);
        pn_dataset_sequence *q = &d->sequences[i];
        d->n_sequences = i + 1;
        char where[48];
        snprintf(where, sizeof where, "sequences[%d]: ", i);
        if (!cJSON_IsObject(o)) return PN_FAIL(PN_ERR_FORMAT, "%s: %snot an object", name, where);
        if ((s = opt_string(o, "name", &q->name, name, where)) != PN_OK) return s;
        if ((s = opt_string(o, "subject", &q->subject_id, name, where)) != PN_OK) return s;
        if (!q->name || !q->subject_id)
            return PN_FAIL(PN_ERR_FORMAT, "%s: %sneeds \"name\" and \"subject\"", name, where);
        if ((q->subject = find_subject(d, q->subject_id)) < 0)
            return PN_FAIL(PN_ERR_INVALID, "%s: %ssubject \"%s\" is not in \"subjects\"", name,
                           where, q->subject_id);
        const cJSON *fr = cJSON_GetObjectItemCaseSensitive(o, "frames");
        if (!cJSON_IsArray(fr)) return PN_FAIL(PN_ERR_FORMAT, "%s: %s\"frames\" must be an array", name, where);
        int nf = cJSON_GetArraySize(fr);
        if (!(q->frames = pn_calloc((size_t)(nf ? nf : 1), sizeof *q->frames))) return PN_ERR_NOMEM;
        for (int k = 0; k < nf; k++) {
            const cJSON *f = cJSON_GetArrayItem(fr, k);
            const cJSON *file = cJSON_GetObjectItemCaseSensitive(f, "file");
            const cJSON *t = cJSON_GetObjectItemCaseSensitive(f, "t");
            if (!cJSON_IsString(file) || !cJSON_IsNumber(t))
                return PN_FAIL(PN_ERR_FORMAT, "%s: %sframes[%d] needs \"file\" (string) and \"t\" "
                               "(number)", name, where, k);
            if (!(q->frames[k].file = pn_strdup(file->valuestring))) return PN_ERR_NOMEM;
            q->frames[k].t = t->valuedouble;
            q->frames[k].target = frame_target(&d->subjects[q->subject], file->valuestring);
            q->n_frames = k + 1;
        }
    }
    return PN_OK;
}

static pn_status parse_parts_masks(pn_dataset *d, const char *name, const cJSON *parts,
                                   const cJSON *masks) {
    if (parts) {
        if (!cJSON_IsArray(parts)) return PN_FAIL(PN_ERR_FORMAT, "%s: \"parts\" must be an array", name);
        int n = cJSON_GetArraySize(parts);
        if (!(d->parts = pn_calloc((size_t)(n ? n : 1), sizeof *d->parts))) return PN_ERR_NOMEM;
        for (int i = 0; i < n; i++) {
            const cJSON *e = cJSON_GetArrayItem(parts, i);
            if (!cJSON_IsString(e)) return PN_FAIL(PN_ERR_FORMAT, "%s: parts[%d] must be a string", name, i);
            if (!(d->parts[i] = pn_strdup(e->valuestring))) return PN_ERR_NOMEM;
            d->n_parts = i + 1;
        }
    }
    if (!masks) return PN_OK;
    if (!cJSON_IsObject(masks))
        return PN_FAIL(PN_ERR_FORMAT, "%s: \"masks\" must be an object {name: {subject: file}}", name);
    int total = 0;
    const cJSON *m, *e;
    cJSON_ArrayForEach(m, masks) total += cJSON_GetArraySize(m);
    if (!(d->masks = pn_calloc((size_t)(total ? total : 1), sizeof *d->masks))) return PN_ERR_NOMEM;
    cJSON_ArrayForEach(m, masks) {
        if (!cJSON_IsObject(m))
            return PN_FAIL(PN_ERR_FORMAT, "%s: masks.%s must be an object {subject: file}", name, m->string);
        cJSON_ArrayForEach(e, m) {
            if (!cJSON_IsString(e))
                return PN_FAIL(PN_ERR_FORMAT, "%s: masks.%s.%s must be a file name", name, m->string, e->string);
            if (find_subject(d, e->string) < 0)
                return PN_FAIL(PN_ERR_INVALID, "%s: masks.%s: subject \"%s\" is not in \"subjects\"",
                               name, m->string, e->string);
            pn_dataset_mask *k = &d->masks[d->n_masks++];
            k->name = pn_strdup(m->string);
            k->subject_id = pn_strdup(e->string);
            k->file = pn_strdup(e->valuestring);
            if (!k->name || !k->subject_id || !k->file) return PN_ERR_NOMEM;
        }
    }
    return PN_OK;
}

pn_status pn_manifest_parse(pn_dataset *d, const char *name, const char *json) {
    pn_status s = PN_OK;
    memset(d, 0, sizeof *d);
    cJSON *root = cJSON_Parse(json);
    if (!root) {
        const char *at = cJSON_GetErrorPtr();
        int line = 1;
        for (const char *p = json; at && p < at && *p; p++) line += *p == '\n';
        return PN_FAIL(PN_ERR_FORMAT, "%s: line %d: malformed JSON", name, line);
    }
    if (!cJSON_IsObject(root)) { s = PN_FAIL(PN_ERR_FORMAT, "%s: not a JSON object", name); goto fail; }
    const cJSON *fmt = cJSON_GetObjectItemCaseSensitive(root, "format");
    if (fmt && (!cJSON_IsString(fmt) || strcmp(fmt->valuestring, "pandas-dataset"))) {
        s = PN_FAIL(PN_ERR_FORMAT, "%s: \"format\" is not \"pandas-dataset\"", name);
        goto fail;
    }
    const cJSON *ver = cJSON_GetObjectItemCaseSensitive(root, "version");
    if (ver && (!cJSON_IsNumber(ver) || ver->valueint > PN_MANIFEST_VERSION || ver->valueint < 1)) {
        s = PN_FAIL(PN_ERR_FORMAT, "%s: manifest version %g is not supported (this build reads "
                    "version %d)", name, cJSON_IsNumber(ver) ? ver->valuedouble : -1.0,
                    PN_MANIFEST_VERSION);
        goto fail;
    }
    PN_TRY(opt_string(root, "name", &d->name, name, ""));
    PN_TRY(opt_string(root, "units", &d->units, name, ""));
    PN_TRY(opt_string(root, "targets_dir", &d->targets_dir, name, ""));
    PN_TRY(opt_string(root, "templates_dir", &d->templates_dir, name, ""));
    const cJSON *subs = cJSON_GetObjectItemCaseSensitive(root, "subjects");
    if (!subs) { s = PN_FAIL(PN_ERR_FORMAT, "%s: no \"subjects\"", name); goto fail; }
    PN_TRY(parse_subjects(d, name, subs));
    PN_TRY(parse_splits(d, name, cJSON_GetObjectItemCaseSensitive(root, "splits")));
    PN_TRY(parse_sequences(d, name, cJSON_GetObjectItemCaseSensitive(root, "sequences")));
    PN_TRY(parse_parts_masks(d, name, cJSON_GetObjectItemCaseSensitive(root, "parts"),
                             cJSON_GetObjectItemCaseSensitive(root, "masks")));
    const cJSON *gen = cJSON_GetObjectItemCaseSensitive(root, "generator");
    if (gen) {
        char *txt = cJSON_PrintUnformatted(gen);
        if (!txt || !(d->generator_json = pn_strdup(txt))) s = PN_ERR_NOMEM;
        cJSON_free(txt);
        if (s != PN_OK) goto fail;
    }
    d->from_manifest = 1;
    cJSON_Delete(root);
    return PN_OK;
fail:
    cJSON_Delete(root);
    pn_dataset_free(d);
    return s;
}

pn_status pn_manifest_read(pn_dataset *d, const char *path) {
    unsigned char *data;
    size_t size;
    memset(d, 0, sizeof *d);
    pn_status s = pn_read_file(path, PN_MANIFEST_MAX_BYTES, &data, &size);
    if (s != PN_OK) return s;
    s = pn_manifest_parse(d, path, (const char *)data);
    pn_free(data);
    return s;
}

pn_status pn_dataset_splits_from_meta(pn_dataset *d, const char *dir) {
    char path[4096];
    struct stat st;
    pn_status s = pn_path_join(path, sizeof path, dir, "meta.json");
    if (s != PN_OK) return s;
    if (stat(path, &st) != 0 || !S_ISREG(st.st_mode) || (size_t)st.st_size > PN_MANIFEST_MAX_BYTES)
        return PN_OK;
    unsigned char *data;
    size_t size;
    if ((s = pn_read_file(path, PN_MANIFEST_MAX_BYTES, &data, &size)) != PN_OK) return s;
    cJSON *root = cJSON_Parse((const char *)data);
    pn_free(data);
    const cJSON *o = root ? cJSON_GetObjectItemCaseSensitive(root, "split") : NULL;
    if (!o) o = root ? cJSON_GetObjectItemCaseSensitive(root, "splits") : NULL;
    if (o) {   /* not JSON, or no split: somebody else's metadata, the generated splits stand */
        pn_split *keep = pn_malloc((size_t)d->n_subjects * sizeof *keep + 1);
        if (!keep) { cJSON_Delete(root); return PN_ERR_NOMEM; }
        for (int i = 0; i < d->n_subjects; i++) {
            keep[i] = d->subjects[i].split;
            d->subjects[i].split = PN_SPLIT_NONE;
        }
        s = parse_splits(d, path, o);
        for (int i = 0; s != PN_OK && i < d->n_subjects; i++) d->subjects[i].split = keep[i];
        if (s == PN_OK) d->splits_from_meta = 1;
        pn_free(keep);
    }
    cJSON_Delete(root);
    return s;
}

/* ---- writing ---------------------------------------------------------------------------- */

static int add_str(cJSON *o, const char *key, const char *v) {
    return !v || cJSON_AddStringToObject(o, key, v) != NULL;
}

pn_status pn_manifest_write(const pn_dataset *d, const char *path) {
    pn_status s = PN_ERR_NOMEM;
    char *text = NULL;
    cJSON *root = cJSON_CreateObject();
    if (!root) return PN_FAIL(PN_ERR_NOMEM, "%s: out of memory", path);
    int ok = add_str(root, "format", "pandas-dataset") &&
             cJSON_AddNumberToObject(root, "version", PN_MANIFEST_VERSION) &&
             add_str(root, "name", d->name) && add_str(root, "units", d->units) &&
             add_str(root, "templates_dir", d->templates_dir) &&
             add_str(root, "targets_dir", d->targets_dir);
    cJSON *subs = ok ? cJSON_AddArrayToObject(root, "subjects") : NULL;
    for (int i = 0; subs && ok && i < d->n_subjects; i++) {
        const pn_dataset_subject *sub = &d->subjects[i];
        if (sub->tmpl.h5_dataset) {
            s = PN_FAIL(PN_ERR_INVALID, "%s: subject %s is read in place from HDF5 (%s); import it "
                        "to a folder first (pandas import dfaust)", path, sub->id, sub->tmpl.path);
            goto fail;
        }
        cJSON *o = cJSON_CreateObject();
        ok = o && cJSON_AddItemToArray(subs, o) && add_str(o, "id", sub->id) &&
             add_str(o, "template", sub->tmpl.path);
        cJSON *ts = ok ? cJSON_AddArrayToObject(o, "targets") : NULL;
        for (int k = 0; ts && ok && k < sub->n_targets; k++)
            ok = cJSON_AddItemToArray(ts, cJSON_CreateString(sub->targets[k].path));
        ok = ok && ts && add_str(o, "labels", sub->labels);
    }
    cJSON *splits = ok && subs ? cJSON_AddObjectToObject(root, "splits") : NULL;
    for (int sp = PN_SPLIT_TRAIN; splits && ok && sp <= PN_SPLIT_TEST; sp++) {
        cJSON *a = cJSON_AddArrayToObject(splits, pn_split_name((pn_split)sp));
        ok = a != NULL;
        for (int i = 0; ok && i < d->n_subjects; i++)
            if (d->subjects[i].split == (pn_split)sp)
                ok = cJSON_AddItemToArray(a, cJSON_CreateString(d->subjects[i].id));
    }
    cJSON *seqs = ok && splits ? cJSON_AddArrayToObject(root, "sequences") : NULL;
    for (int i = 0; seqs && ok && i < d->n_sequences; i++) {
        const pn_dataset_sequence *q = &d->sequences[i];
        cJSON *o = cJSON_CreateObject();
        ok = o && cJSON_AddItemToArray(seqs, o) && add_str(o, "name", q->name) &&
             add_str(o, "subject", q->subject_id);
        cJSON *fr = ok ? cJSON_AddArrayToObject(o, "frames") : NULL;
        for (int k = 0; fr && ok && k < q->n_frames; k++) {
            cJSON *f = cJSON_CreateObject();
            ok = f && cJSON_AddItemToArray(fr, f) && add_str(f, "file", q->frames[k].file) &&
                 cJSON_AddNumberToObject(f, "t", q->frames[k].t);
        }
        ok = ok && fr;
    }
    if (ok && seqs && d->n_parts) {
        cJSON *p = cJSON_AddArrayToObject(root, "parts");
        ok = p != NULL;
        for (int i = 0; ok && i < d->n_parts; i++)
            ok = cJSON_AddItemToArray(p, cJSON_CreateString(d->parts[i]));
    }
    if (ok && seqs && d->n_masks) {
        cJSON *m = cJSON_AddObjectToObject(root, "masks");
        ok = m != NULL;
        for (int i = 0; ok && i < d->n_masks; i++) {
            cJSON *byname = cJSON_GetObjectItemCaseSensitive(m, d->masks[i].name);
            if (!byname) ok = (byname = cJSON_AddObjectToObject(m, d->masks[i].name)) != NULL;
            ok = ok && add_str(byname, d->masks[i].subject_id, d->masks[i].file);
        }
    }
    if (ok && seqs && d->generator_json) {
        cJSON *g = cJSON_Parse(d->generator_json);
        ok = g && cJSON_AddItemToObject(root, "generator", g);
    }
    if (!ok || !seqs || !(text = cJSON_Print(root))) {
        s = PN_FAIL(PN_ERR_NOMEM, "%s: out of memory building the manifest", path);
        goto fail;
    }
    pn_atomic_file af;
    if ((s = pn_atomic_open(&af, path)) != PN_OK) goto fail;
    fputs(text, af.f);
    fputc('\n', af.f);
    s = pn_atomic_commit(&af);
fail:
    cJSON_free(text);
    cJSON_Delete(root);
    return s;
}
