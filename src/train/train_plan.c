/* src/train/train_plan.c — the plan of one epoch: its pairs shuffled by (seed, epoch) and cut
 * into batches of one subject or mixed (train_impl.h). */
#include "train/train_impl.h"
#include "core/fileio.h"
#include "core/progress.h"
#include "data/loader.h"
#include "geom/operators.h"
#include "model/model_io.h"
#include "nn/adam.h"
#include "nn/diffusion.h"
#include "train/dist.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- the plan of one epoch -------------------------------------------------------------- */


void pn_train_plan_free(epoch_plan *p) {
    pn_free(p->start); pn_free(p->len); pn_free(p->pairs);
    memset(p, 0, sizeof *p);
}


pn_status pn_train_plan_epoch(epoch_plan *p, const pn_loader *L, int B, int mix, uint64_t seed,
                            long epoch) {
    pn_train_plan_free(p);
    const int n = L->n_pairs, ns = L->d->n_subjects;
    p->pairs = pn_malloc_array((size_t)n, sizeof *p->pairs);
    p->start = pn_malloc_array((size_t)n, sizeof *p->start);
    p->len = pn_malloc_array((size_t)n, sizeof *p->len);
    int *sub = pn_malloc_array((size_t)n, sizeof *sub), *bs = pn_malloc_array((size_t)n, sizeof *bs);
    int *bl = pn_malloc_array((size_t)n, sizeof *bl), *order = pn_malloc_array((size_t)n, sizeof *order);
    if (!p->pairs || !p->start || !p->len || !sub || !bs || !bl || !order) {
        pn_free(sub); pn_free(bs); pn_free(bl); pn_free(order);
        pn_train_plan_free(p);
        return PN_ERR_NOMEM;
    }
    pn_rng r;
    pn_rng_init(&r, mix64(seed, (uint64_t)epoch + 1));
    int pos = 0, nb = 0;
    if (mix == PN_BATCH_MIXED) {            /* all pairs shuffled, cut into batches */
        for (int i = 0; i < n; i++) p->pairs[i] = i;
        pn_rng_shuffle_int(&r, p->pairs, n);
        for (int a = 0; a < n; a += B, nb++) {
            p->start[nb] = a;
            p->len[nb] = n - a < B ? n - a : B;
        }
        p->n_batches = nb;
        pn_free(sub); pn_free(bs); pn_free(bl); pn_free(order);
        return PN_OK;
    }
    for (int s = 0; s < ns; s++) {          /* each subject's pairs, shuffled, cut into batches */
        int k = 0;
        for (int i = 0; i < n; i++) if (L->pair_subject[i] == s) sub[k++] = i;
        pn_rng_shuffle_int(&r, sub, k);
        for (int a = 0; a < k; a += B) {
            bs[nb] = pos + a;
            bl[nb] = k - a < B ? k - a : B;
            nb++;
        }
        memcpy(p->pairs + pos, sub, (size_t)k * sizeof *sub);
        pos += k;
    }
    for (int i = 0; i < nb; i++) order[i] = i;
    pn_rng_shuffle_int(&r, order, nb);      /* batches of all subjects in random order */
    for (int i = 0; i < nb; i++) { p->start[i] = bs[order[i]]; p->len[i] = bl[order[i]]; }
    p->n_batches = nb;
    pn_free(sub); pn_free(bs); pn_free(bl); pn_free(order);
    return PN_OK;
}

