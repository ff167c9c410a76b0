/* src/nn/checkpoint.c — safetensors writer and reader over the flat parameter buffer.
 *
 * Format: checkpoint.h.  The JSON header goes through cJSON both ways; tensor values are
 * converted to little-endian explicitly (alignment-free byte stores), so files are portable.
 * Shape legend: P->n tensors, P->total scalars.
 */
#include "nn/checkpoint.h"
#include "core/fileio.h"

#include <cjson/cJSON.h>
#include <inttypes.h>
#include <stdio.h>
#include <stdlib.h>
#include <math.h>
#include <string.h>

#define CKPT_MAX_BYTES  ((size_t)1 << 36)
#define CKPT_MAX_HEADER ((uint64_t)100 << 20)

/* ---- metadata ------------------------------------------------------------------------------- */

pn_status pn_ckpt_meta_set(pn_ckpt_meta *m, const char *key, const char *val) {
    for (int i = 0; i < m->n; i++)
        if (strcmp(m->key[i], key) == 0) {
            char *v = pn_strdup(val);
            if (!v) return PN_ERR_NOMEM;
            pn_free(m->val[i]);
            m->val[i] = v;
            return PN_OK;
        }
    if (m->n == m->cap) {
        int cap = m->cap ? 2 * m->cap : 16;
        char **k = pn_realloc(m->key, (size_t)cap * sizeof *k);
        if (!k) return PN_ERR_NOMEM;
        m->key = k;
        char **v = pn_realloc(m->val, (size_t)cap * sizeof *v);
        if (!v) return PN_ERR_NOMEM;
        m->val = v;
        m->cap = cap;
    }
    char *k = pn_strdup(key), *v = pn_strdup(val);
    if (!k || !v) {
        pn_free(k);
        pn_free(v);
        return PN_ERR_NOMEM;
    }
    m->key[m->n] = k;
    m->val[m->n] = v;
    m->n++;
    return PN_OK;
}

pn_status pn_ckpt_meta_set_int(pn_ckpt_meta *m, const char *key, long val) {
    char buf[32];
    snprintf(buf, sizeof buf, "%ld", val);
    return pn_ckpt_meta_set(m, key, buf);
}

pn_status pn_ckpt_meta_set_double(pn_ckpt_meta *m, const char *key, double val) {
    char buf[40];
    snprintf(buf, sizeof buf, "%.17g", val);
    return pn_ckpt_meta_set(m, key, buf);
}

const char *pn_ckpt_meta_get(const pn_ckpt_meta *m, const char *key) {
    for (int i = 0; i < m->n; i++)
        if (strcmp(m->key[i], key) == 0) return m->val[i];
    return NULL;
}

void pn_ckpt_meta_free(pn_ckpt_meta *m) {
    if (!m) return;
    for (int i = 0; i < m->n; i++) {
        pn_free(m->key[i]);
        pn_free(m->val[i]);
    }
    pn_free(m->key);
    pn_free(m->val);
    memset(m, 0, sizeof *m);
}

/* ---- writing -------------------------------------------------------------------------------- */

static const char *real_dtype(void) { return PN_REAL_IS_DOUBLE ? "F64" : "F32"; }

static char *header_json(const pn_params *P, const pn_ckpt_meta *meta) {
    cJSON *root = cJSON_CreateObject();
    if (!root) return NULL;
    if (meta && meta->n > 0) {
        cJSON *md = cJSON_AddObjectToObject(root, "__metadata__");
        for (int i = 0; md && i < meta->n; i++)
            if (!cJSON_AddStringToObject(md, meta->key[i], meta->val[i])) md = NULL;
        if (!md) {
            cJSON_Delete(root);
            return NULL;
        }
    }
    const size_t es = sizeof(pn_real);
    for (int i = 0; i < P->n; i++) {
        const pn_param_tensor *t = &P->t[i];
        cJSON *o = cJSON_AddObjectToObject(root, t->name);
        if (!o || !cJSON_AddStringToObject(o, "dtype", real_dtype())) goto fail;
        cJSON *sh = cJSON_AddArrayToObject(o, "shape");
        cJSON *off = cJSON_AddArrayToObject(o, "data_offsets");
        if (!sh || !off) goto fail;
        for (int d = 0; d < t->ndim; d++)
            if (!cJSON_AddItemToArray(sh, cJSON_CreateNumber(t->shape[d]))) goto fail;
        if (!cJSON_AddItemToArray(off, cJSON_CreateNumber((double)(t->offset * (long)es))) ||
            !cJSON_AddItemToArray(off,
                                  cJSON_CreateNumber((double)((t->offset + t->numel) * (long)es))))
            goto fail;
    }
    char *txt = cJSON_PrintUnformatted(root);
    cJSON_Delete(root);
    return txt;
fail:
    cJSON_Delete(root);
    return NULL;
}

pn_status pn_checkpoint_write(const char *path, const pn_params *P, const pn_ckpt_meta *meta) {
    PN_ASSERT(P->data);
    char *json = header_json(P, meta);
    if (!json) return PN_FAIL(PN_ERR_NOMEM, "%s: cannot build the safetensors header", path);
    size_t n = strlen(json), padded = (8 + n + 7) / 8 * 8 - 8;
    pn_atomic_file af;
    pn_status s = pn_atomic_open(&af, path);
    if (s != PN_OK) {
        cJSON_free(json);
        return s;
    }
    unsigned char len8[8];
    pn_put_le64(len8, (uint64_t)padded);
    fwrite(len8, 1, 8, af.f);
    fwrite(json, 1, n, af.f);
    for (size_t i = n; i < padded; i++) fputc(' ', af.f);
    cJSON_free(json);
    unsigned char buf[4096];
    size_t fill = 0;
    for (long i = 0; i < P->total; i++) {
#if PN_REAL_IS_DOUBLE
        uint64_t u;
        memcpy(&u, &P->data[i], 8);
        pn_put_le64(buf + fill, u);
        fill += 8;
#else
        uint32_t u;
        memcpy(&u, &P->data[i], 4);
        pn_put_le32(buf + fill, u);
        fill += 4;
#endif
        if (fill == sizeof buf) {
            fwrite(buf, 1, fill, af.f);
            fill = 0;
        }
    }
    if (fill) fwrite(buf, 1, fill, af.f);
    s = pn_atomic_commit(&af);
    if (s != PN_OK) pn_error_prefix("%s: ", path);
    return s;
}

/* ---- reading -------------------------------------------------------------------------------- */

typedef struct loaded {
    unsigned char *bytes;
    size_t size;
    cJSON *root;
    const unsigned char *data; /* start of the tensor data */
    size_t data_len;
} loaded;

static void loaded_free(loaded *L) {
    pn_free(L->bytes);
    cJSON_Delete(L->root);
    memset(L, 0, sizeof *L);
}

static pn_status load(loaded *L, const char *path) {
    memset(L, 0, sizeof *L);
    pn_status s = pn_read_file(path, CKPT_MAX_BYTES, &L->bytes, &L->size);
    if (s != PN_OK) return s;
    if (L->size < 8) {
        s = PN_FAIL(PN_ERR_FORMAT,
                    "%s: truncated safetensors file (%zu bytes, header length "
                    "needs 8)",
                    path, L->size);
        goto fail;
    }
    uint64_t n = pn_le64(L->bytes);
    if (n > CKPT_MAX_HEADER || n > L->size - 8) {
        s = PN_FAIL(PN_ERR_FORMAT,
                    "%s: header length %" PRIu64 " exceeds the file (%zu bytes): "
                    "truncated or not a safetensors file",
                    path, n, L->size);
        goto fail;
    }
    L->root = cJSON_ParseWithLength((const char *)L->bytes + 8, (size_t)n);
    if (!L->root || !cJSON_IsObject(L->root)) {
        s = PN_FAIL(PN_ERR_FORMAT, "%s: the safetensors header is not a JSON object", path);
        goto fail;
    }
    L->data = L->bytes + 8 + n;
    L->data_len = L->size - 8 - (size_t)n;
    /* a file cut short (an interrupted copy) is named as such, before any tensor or size check
     * can blame its metadata */
    double need = 0, first = INFINITY;   /* the end of all data; the first tensor cut */
    const char *cut = NULL;
    for (const cJSON *t = L->root->child; t; t = t->next) {
        const cJSON *off = cJSON_GetObjectItemCaseSensitive(t, "data_offsets");
        const cJSON *end = cJSON_IsArray(off) ? cJSON_GetArrayItem(off, 1) : NULL;
        if (!cJSON_IsNumber(end)) continue;
        if (end->valuedouble > need) need = end->valuedouble;
        if (end->valuedouble > (double)L->data_len && end->valuedouble < first) {
            first = end->valuedouble;
            cut = t->string;
        }
    }
    if (cut) {
        s = PN_FAIL(PN_ERR_FORMAT, "%s: the file was cut short (truncated): %zu bytes, its header "
                    "describes %.0f; tensor %s and those after it are missing (copy the file "
                    "again)", path, L->size, 8.0 + (double)n + need, cut);
        goto fail;
    }
    return PN_OK;
fail:
    loaded_free(L);
    return s;
}

static pn_status meta_from_json(pn_ckpt_meta *meta, const cJSON *root, const char *path) {
    memset(meta, 0, sizeof *meta);
    const cJSON *md = cJSON_GetObjectItemCaseSensitive(root, "__metadata__");
    if (!md) return PN_OK;
    if (!cJSON_IsObject(md))
        return PN_FAIL(PN_ERR_FORMAT, "%s: __metadata__ is not an object", path);
    for (const cJSON *it = md->child; it; it = it->next) {
        if (!cJSON_IsString(it)) {
            pn_ckpt_meta_free(meta);
            return PN_FAIL(PN_ERR_FORMAT, "%s: __metadata__ value of %s is not a string", path,
                           it->string);
        }
        pn_status s = pn_ckpt_meta_set(meta, it->string, it->valuestring);
        if (s != PN_OK) {
            pn_ckpt_meta_free(meta);
            return s;
        }
    }
    return PN_OK;
}

pn_status pn_checkpoint_read_meta(const char *path, pn_ckpt_meta *meta) {
    loaded L;
    memset(meta, 0, sizeof *meta);
    pn_status s = load(&L, path);
    if (s != PN_OK) return s;
    s = meta_from_json(meta, L.root, path);
    loaded_free(&L);
    return s;
}

static int json_uint(const cJSON *x, uint64_t *v) {
    if (!cJSON_IsNumber(x) || x->valuedouble < 0 || x->valuedouble > 9007199254740992.0 ||
        x->valuedouble != (double)(uint64_t)x->valuedouble)
        return 0;
    *v = (uint64_t)x->valuedouble;
    return 1;
}

static pn_status read_tensor(const loaded *L, const char *path, const pn_param_tensor *t,
                             pn_real *dst) {
    const cJSON *o = cJSON_GetObjectItemCaseSensitive(L->root, t->name);
    if (!o) return PN_FAIL(PN_ERR_FORMAT, "%s: tensor %s missing", path, t->name);
    const cJSON *dt = cJSON_GetObjectItemCaseSensitive(o, "dtype");
    const cJSON *sh = cJSON_GetObjectItemCaseSensitive(o, "shape");
    const cJSON *off = cJSON_GetObjectItemCaseSensitive(o, "data_offsets");
    if (!cJSON_IsString(dt) || !cJSON_IsArray(sh) || !cJSON_IsArray(off) ||
        cJSON_GetArraySize(off) != 2)
        return PN_FAIL(PN_ERR_FORMAT,
                       "%s: tensor %s: malformed entry (dtype, shape, "
                       "data_offsets)",
                       path, t->name);
    size_t es;
    if (strcmp(dt->valuestring, "F32") == 0)
        es = 4;
    else if (strcmp(dt->valuestring, "F64") == 0)
        es = 8;
    else
        return PN_FAIL(PN_ERR_FORMAT, "%s: tensor %s: dtype %s, expected F32 or F64", path, t->name,
                       dt->valuestring);
    char want[96] = "", got[96] = "";
    int ok = cJSON_GetArraySize(sh) == t->ndim;
    for (int d = 0; d < t->ndim; d++)
        snprintf(want + strlen(want), sizeof want - strlen(want), "%s%d", d ? ", " : "",
                 t->shape[d]);
    int d = 0;
    for (const cJSON *e = sh->child; e; e = e->next, d++) {
        uint64_t v = 0;
        if (!json_uint(e, &v))
            return PN_FAIL(PN_ERR_FORMAT, "%s: tensor %s: bad shape", path, t->name);
        snprintf(got + strlen(got), sizeof got - strlen(got), "%s%" PRIu64, d ? ", " : "", v);
        if (d < t->ndim && v != (uint64_t)t->shape[d]) ok = 0;
    }
    if (!ok)
        return PN_FAIL(PN_ERR_FORMAT, "%s: tensor %s has shape [%s], the model expects [%s]", path,
                       t->name, got, want);
    uint64_t b, e;
    if (!json_uint(cJSON_GetArrayItem(off, 0), &b) || !json_uint(cJSON_GetArrayItem(off, 1), &e) ||
        e < b || e - b != (uint64_t)t->numel * es)
        return PN_FAIL(PN_ERR_FORMAT,
                       "%s: tensor %s: data_offsets do not match %ld values of %zu "
                       "bytes",
                       path, t->name, t->numel, es);
    if (e > L->data_len)
        return PN_FAIL(PN_ERR_FORMAT,
                       "%s: tensor %s: data ends at byte %" PRIu64 " but the file "
                       "has %zu data bytes (truncated)",
                       path, t->name, e, L->data_len);
    const unsigned char *p = L->data + b;
    for (long i = 0; i < t->numel; i++) {
        if (es == 4) {
            uint32_t u = pn_le32(p + 4 * i);
            float f;
            memcpy(&f, &u, 4);
            dst[i] = (pn_real)f;
        } else {
            uint64_t u = pn_le64(p + 8 * i);
            double x;
            memcpy(&x, &u, 8);
            dst[i] = (pn_real)x;
        }
    }
    return PN_OK;
}

typedef struct span { uint64_t b, e; const char *name; } span;

static int span_cmp(const void *x, const void *y) {
    const span *a = x, *b = y;
    return (a->b > b->b) - (a->b < b->b);
}

/* The safetensors rule: the tensors' byte ranges tile the data buffer exactly — sorted by start,
 * the first at 0, each starting where the previous ends (no overlap, no gap), the last ending at
 * the end of the file.  Fails naming the two tensors (or the tensor and the gap). */
static pn_status check_layout(const loaded *L, const char *path) {
    int n = 0;
    for (const cJSON *it = L->root->child; it; it = it->next) n += strcmp(it->string, "__metadata__") != 0;
    span *sp = pn_malloc_array((size_t)(n ? n : 1), sizeof *sp);
    if (!sp) return PN_FAIL(PN_ERR_NOMEM, "%s: out of memory", path);
    int k = 0;
    pn_status s = PN_OK;
    for (const cJSON *it = L->root->child; it && s == PN_OK; it = it->next) {
        if (!strcmp(it->string, "__metadata__")) continue;
        const cJSON *off = cJSON_GetObjectItemCaseSensitive(it, "data_offsets");
        if (!cJSON_IsArray(off) || cJSON_GetArraySize(off) != 2 ||
            !json_uint(cJSON_GetArrayItem(off, 0), &sp[k].b) ||
            !json_uint(cJSON_GetArrayItem(off, 1), &sp[k].e) || sp[k].e < sp[k].b)
            s = PN_FAIL(PN_ERR_FORMAT, "%s: tensor %s: malformed data_offsets", path, it->string);
        sp[k++].name = it->string;
    }
    if (s == PN_OK) qsort(sp, (size_t)k, sizeof *sp, span_cmp);
    uint64_t at = 0;
    for (int i = 0; i < k && s == PN_OK; i++) {
        if (sp[i].b < at)
            s = PN_FAIL(PN_ERR_FORMAT, "%s: tensors %s and %s overlap (bytes %" PRIu64 "..%" PRIu64
                        " of the data): not a valid safetensors file", path, sp[i - 1].name,
                        sp[i].name, sp[i].b, at);
        else if (sp[i].b > at)
            s = PN_FAIL(PN_ERR_FORMAT, "%s: a gap of %" PRIu64 " bytes before tensor %s (at byte %"
                        PRIu64 " of the data): not a valid safetensors file", path, sp[i].b - at,
                        sp[i].name, at);
        at = sp[i].e > at ? sp[i].e : at;
    }
    if (s == PN_OK && at != L->data_len)
        s = PN_FAIL(PN_ERR_FORMAT, "%s: the tensors cover %" PRIu64 " of the %zu data bytes "
                    "(%s): not a valid safetensors file", path, at, L->data_len,
                    at < L->data_len ? "trailing bytes" : "truncated");
    pn_free(sp);
    return s;
}

pn_status pn_checkpoint_read(const char *path, pn_params *P, const pn_ckpt_meta *expect) {
    PN_ASSERT(P->data);
    loaded L;
    pn_ckpt_meta meta = {0};
    pn_status s = load(&L, path);
    if (s != PN_OK) return s;
    PN_TRY(meta_from_json(&meta, L.root, path));
    for (int i = 0; expect && i < expect->n; i++) {
        const char *v = pn_ckpt_meta_get(&meta, expect->key[i]);
        if (!v) {
            s = PN_FAIL(PN_ERR_INVALID,
                        "%s: configuration %s missing from the metadata (the "
                        "model expects %s)",
                        path, expect->key[i], expect->val[i]);
            goto fail;
        }
        if (strcmp(v, expect->val[i]) != 0) {
            s = PN_FAIL(PN_ERR_INVALID,
                        "%s: configuration %s is %s in the file, the model "
                        "expects %s",
                        path, expect->key[i], v, expect->val[i]);
            goto fail;
        }
    }
    for (const cJSON *it = L.root->child; it; it = it->next) {
        if (strcmp(it->string, "__metadata__") == 0) continue;
        if (!pn_params_find(P, it->string)) {
            s = PN_FAIL(PN_ERR_FORMAT, "%s: unexpected tensor %s (not part of this model)", path,
                        it->string);
            goto fail;
        }
    }
    for (int i = 0; i < P->n; i++)
        PN_TRY(read_tensor(&L, path, &P->t[i], P->data + P->t[i].offset));
    PN_TRY(check_layout(&L, path));
    s = PN_OK;
fail:
    pn_ckpt_meta_free(&meta);
    loaded_free(&L);
    return s;
}
