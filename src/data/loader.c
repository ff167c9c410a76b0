/* src/data/loader.c — the (template, target) pair iterator: split selection, seeded per-epoch
 * shuffle, RAM budget for targets, operator bundles through the cache of geom/operators.h.
 *
 * Epoch order: identity permutation shuffled by Fisher-Yates with pn_rng seeded by
 * seed + 0x9e3779b97f4a7c15 * (epoch + 1) (splitmix-style spread of the epoch number).
 */
#include "data/loader.h"
#include "mesh/mesh.h"

#include <stdio.h>
#include <string.h>

static size_t csr_bytes(const pn_csr *A) {
    return A->rowptr ? (size_t)(A->rows + 1) * sizeof(long) + (size_t)A->nnz * (sizeof(int) + sizeof(double)) : 0;
}

size_t pn_loader_bundle_bytes(const pn_operators *op) {
    if (!op || !op->nv) return 0;
    size_t nv = (size_t)op->nv, nf = (size_t)op->nf, K = (size_t)op->K;
    size_t b = sizeof(double) * (nf + 3 * nf + 3 * nv + 9 * nv + nv + K + nv * K + 9 * nf);
    b += csr_bytes(&op->L) + csr_bytes(&op->gradX) + csr_bytes(&op->gradY);
    const pn_poisson *P = &op->poisson;
    if (P->F) {
        b += csr_bytes(&P->G) + sizeof(double) * 10 * nf + sizeof(int32_t) * 3 * nf +
             sizeof(int) * (3 * nv) + (size_t)P->chol.factor_nnz * (sizeof(double) + sizeof(int));
    }
    return b;
}

static size_t mesh_bytes(const pn_mesh *m) {
    return (size_t)m->nv * 3 * sizeof(double) + (size_t)m->nf * 3 * sizeof(int32_t) +
           (m->vcolor ? (size_t)m->nv * 3 : 0);
}

void pn_loader_free(pn_loader *L) {
    if (!L) return;
    if (L->d) {
        for (int i = 0; L->X && i < L->d->n_subjects; i++) pn_mesh_free(&L->X[i]);
        for (int i = 0; L->ops_X && i < L->d->n_subjects; i++) pn_operators_free(&L->ops_X[i]);
    }
    for (int i = 0; L->Yc && i < L->n_pairs; i++) pn_mesh_free(&L->Yc[i]);
    for (int i = 0; L->ops_Yc && i < L->n_pairs; i++) pn_operators_free(&L->ops_Yc[i]);
    pn_free(L->X);
    pn_free(L->ops_X);
    pn_free(L->Yc);
    pn_free(L->ops_Yc);
    pn_mesh_free(&L->Ycur);
    pn_operators_free(&L->ops_Ycur);
    pn_free(L->pair_subject);
    pn_free(L->pair_target);
    pn_free(L->order);
    pn_free(L->cache_dir);
    memset(L, 0, sizeof *L);
}

static int in_split(const pn_loader *L, int s) {
    return L->opt.split == PN_SPLIT_ALL || L->d->subjects[s].split == L->opt.split;
}

/* Bundle of m through the cache (or built without one). */
static pn_status bundle(pn_loader *L, pn_operators *op, const pn_mesh *m, int poisson) {
    pn_operators_opts o;
    if (L->opt.ops_opts) o = *L->opt.ops_opts;
    else pn_operators_opts_default(&o);
    if (!poisson) o.poisson = 0;
    int loaded = 0;
    pn_status s = pn_operators_load_or_build(op, m, &o, L->cache_dir, &loaded);
    if (s == PN_OK) {
        if (loaded) L->stats.ops_loaded++;
        else L->stats.ops_built++;
    }
    return s;
}

pn_status pn_loader_init(pn_loader *L, const pn_dataset *d, const pn_loader_options *o) {
    static const pn_loader_options defaults = {0};
    pn_status s = PN_OK;
    memset(L, 0, sizeof *L);
    L->d = d;
    L->opt = o ? *o : defaults;
    PN_ASSERT(L->opt.split >= PN_SPLIT_TRAIN && L->opt.split <= PN_SPLIT_ALL);
    if (L->opt.with_operators) {
        if (!L->opt.cache_dir) {
            char buf[4096];
            PN_TRY(pn_operators_cache_dir_default(buf, sizeof buf));
            if (!(L->cache_dir = pn_strdup(buf))) { s = PN_ERR_NOMEM; goto fail; }
        } else if (L->opt.cache_dir[0]) {
            if (!(L->cache_dir = pn_strdup(L->opt.cache_dir))) { s = PN_ERR_NOMEM; goto fail; }
        }
    }
    for (int i = 0; i < d->n_subjects; i++)
        if (in_split(L, i)) L->n_pairs += d->subjects[i].n_targets;
    if (L->n_pairs == 0) {
        s = PN_FAIL(PN_ERR_INVALID, "%s: dataset has no targets in split %s",
                    d->root && d->root[0] ? d->root : "dataset", pn_split_name(L->opt.split));
        goto fail;
    }
    size_t np = (size_t)L->n_pairs, ns = (size_t)(d->n_subjects ? d->n_subjects : 1);
    L->pair_subject = pn_malloc_array(np, sizeof(int));
    L->pair_target = pn_malloc_array(np, sizeof(int));
    L->order = pn_malloc_array(np, sizeof(int));
    L->X = pn_calloc(ns, sizeof *L->X);
    L->Yc = pn_calloc(np, sizeof *L->Yc);
    if (L->opt.with_operators) {
        L->ops_X = pn_calloc(ns, sizeof *L->ops_X);
        L->ops_Yc = pn_calloc(np, sizeof *L->ops_Yc);
    }
    if (!L->pair_subject || !L->pair_target || !L->order || !L->X || !L->Yc ||
        (L->opt.with_operators && (!L->ops_X || !L->ops_Yc))) {
        s = PN_ERR_NOMEM;
        goto fail;
    }
    int k = 0;
    for (int i = 0; i < d->n_subjects; i++) {
        if (!in_split(L, i)) continue;
        for (int t = 0; t < d->subjects[i].n_targets; t++, k++) {
            L->pair_subject[k] = i;
            L->pair_target[k] = t;
        }
        PN_TRY(pn_dataset_item_read(d, &d->subjects[i].tmpl, &L->X[i]));
        if (L->opt.with_operators) {
            s = bundle(L, &L->ops_X[i], &L->X[i], 1);
            if (s != PN_OK) { pn_error_prefix("%s: ", d->subjects[i].tmpl.path); goto fail; }
        }
    }
    pn_loader_epoch(L, 0);
    return PN_OK;
fail:
    pn_loader_free(L);
    return s;
}

void pn_loader_epoch(pn_loader *L, int epoch) {
    L->epoch = epoch;
    L->pos = 0;
    for (int i = 0; i < L->n_pairs; i++) L->order[i] = i;
    if (L->opt.shuffle) {
        pn_rng r;
        pn_rng_init(&r, L->opt.seed + 0x9e3779b97f4a7c15ull * ((uint64_t)epoch + 1));
        pn_rng_shuffle_int(&r, L->order, L->n_pairs);
    }
}

pn_status pn_loader_get(pn_loader *L, int i, pn_pair *p) {
    PN_ASSERT(i >= 0 && i < L->n_pairs);
    const pn_dataset *d = L->d;
    int si = L->pair_subject[i], ti = L->pair_target[i];
    const pn_dataset_subject *sub = &d->subjects[si];
    const pn_dataset_item *it = &sub->targets[ti];
    pn_mesh *Y = &L->Yc[i];
    pn_operators *opsY = L->ops_Yc ? &L->ops_Yc[i] : NULL;
    pn_status s = PN_OK;
    if (Y->nv) {
        L->stats.hits++;
    } else {
        pn_mesh_free(&L->Ycur);
        pn_operators_free(&L->ops_Ycur);
        pn_mesh m;
        if ((s = pn_dataset_item_read(d, it, &m)) != PN_OK) return s;
        L->stats.reads++;
        char path[4096];
        pn_dataset_item_path(d, it, path, sizeof path);
        if ((s = pn_mesh_same_connectivity(&L->X[si], &m, path)) != PN_OK) {
            pn_error_prefix("target not registered to its template %s: ", sub->tmpl.path);
            pn_mesh_free(&m);
            return s;
        }
        pn_operators ops;
        memset(&ops, 0, sizeof ops);
        if (L->opt.with_operators && (s = bundle(L, &ops, &m, 0)) != PN_OK) {
            pn_error_prefix("%s: ", path);
            pn_mesh_free(&m);
            return s;
        }
        size_t bytes = mesh_bytes(&m) + pn_loader_bundle_bytes(&ops);
        if (L->opt.budget_bytes == PN_LOADER_KEEP_ALL ||
            L->stats.bytes_cached + bytes <= L->opt.budget_bytes) {
            *Y = m;
            if (opsY) *opsY = ops;
            L->stats.bytes_cached += bytes;
        } else {
            L->Ycur = m;
            L->ops_Ycur = ops;
            Y = &L->Ycur;
            opsY = L->opt.with_operators ? &L->ops_Ycur : NULL;
        }
    }
    p->index = i;
    p->subject = si;
    p->target = ti;
    p->subject_id = sub->id;
    p->name = it->name;
    p->X = &L->X[si];
    p->Y = Y;
    p->ops_X = L->ops_X ? &L->ops_X[si] : NULL;
    p->ops_Y = opsY;
    return s;
}

pn_status pn_loader_next(pn_loader *L, pn_pair *p, int *has) {
    *has = 0;
    if (L->pos >= L->n_pairs) return PN_OK;
    pn_status s = pn_loader_get(L, L->order[L->pos], p);
    if (s != PN_OK) return s;
    L->pos++;
    *has = 1;
    return PN_OK;
}
