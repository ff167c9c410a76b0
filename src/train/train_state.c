/* src/train/train_state.c — the binary training state (MODEL.state): written atomically after
 * each checkpoint, read for an exact resume (train.h, docs/formats.md "Training state"). */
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
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define STATE_MAGIC   "PNTRAIN1"
#define STATE_VERSION 2u   /* 2: + global batch and ranks; version 1 files are read too */

/* ---- training state --------------------------------------------------------------------- */


static void put_u64(FILE *f, uint64_t v) {
    unsigned char b[8];
    pn_put_le64(b, v);
    fwrite(b, 1, 8, f);
}
static void put_f64(FILE *f, double x) { uint64_t u; memcpy(&u, &x, 8); put_u64(f, u); }


pn_status pn_train_state_write(const char *path, const train_state *st, const pn_model *M,
                             const pn_adam *A, uint64_t seed, int gbatch, int ranks) {
    pn_atomic_file a;
    pn_status s = pn_atomic_open(&a, path);
    if (s != PN_OK) return s;
    unsigned char hdr[8];
    memcpy(hdr, STATE_MAGIC, 8);
    fwrite(hdr, 1, 8, a.f);
    uint64_t h = PN_HASH_INIT;
    uint64_t head[10] = {STATE_VERSION, sizeof(pn_real), seed, (uint64_t)st->step,
                         (uint64_t)st->epoch, (uint64_t)st->batch_pos, (uint64_t)A->t,
                         (uint64_t)M->P.total, (uint64_t)gbatch, (uint64_t)ranks};
    double dh[2] = {st->best_val, st->seconds};
    for (int i = 0; i < 10; i++) put_u64(a.f, head[i]);
    for (int i = 0; i < 4; i++) put_u64(a.f, st->rng.s[i]);
    for (int i = 0; i < 2; i++) put_f64(a.f, dh[i]);
    h = pn_hash64(h, head, sizeof head);
    h = pn_hash64(h, st->rng.s, sizeof st->rng.s);
    h = pn_hash64(h, dh, sizeof dh);
    fwrite(M->P.data, sizeof(pn_real), (size_t)M->P.total, a.f);   /* host order: little endian */
#ifdef PN_TEST_HOOKS
    /* Test hook, compiled only into the test build's `pandas-hooks` (tests/test_train.c): die by
     * SIGKILL halfway through the write of the state of step N, to prove that an interrupted
     * checkpoint never corrupts the previous one. */
    const char *kill_at = getenv("PANDAS_TEST_KILL_IN_STATE_WRITE");
    if (kill_at && atol(kill_at) == st->step) {
        fflush(a.f);
        raise(SIGKILL);
    }
#endif
    fwrite(A->m, sizeof(pn_real), (size_t)M->P.total, a.f);
    fwrite(A->v, sizeof(pn_real), (size_t)M->P.total, a.f);
    h = hash_reals(h, M->P.data, M->P.total);
    h = hash_reals(h, A->m, M->P.total);
    h = hash_reals(h, A->v, M->P.total);
    put_u64(a.f, h);
    return pn_atomic_commit(&a);
}

/* gbatch, ranks: this run's global batch and ranks; a state of another global batch is refused
 * (the position in the epoch counts global batches), another number of ranks is fine. */
pn_status pn_train_state_read(const char *path, train_state *st, pn_model *M, pn_adam *A,
                            uint64_t seed, int gbatch, int ranks) {
    unsigned char *d;
    size_t n;
    pn_status s = pn_read_file(path, (size_t)1 << 36, &d, &n);
    if (s != PN_OK) {
        pn_error_prefix(PN_PARAM("resume") ": ");
        return s;
    }
    s = pn_train_state_parse(st, M, A, seed, gbatch, ranks, path, d, n);
    pn_free(d);
    return s;
}

pn_status pn_train_state_parse(pn_train_state *st, pn_model *M, pn_adam *A, uint64_t seed,
                               int gbatch, int ranks, const char *path, const unsigned char *d,
                               size_t n) {
    pn_status s = PN_OK;
    const long total = M->P.total;
    size_t need = 8 + 8 * 8 + 4 * 8 + 2 * 8 + 3 * (size_t)total * sizeof(pn_real) + 8;
    if (n < 8 || memcmp(d, STATE_MAGIC, 8) != 0) {
        s = PN_FAIL(PN_ERR_FORMAT, "%s: not a pandas training state", path);
        goto done;
    }
    const unsigned char *p = d + 8;
    uint64_t head[10] = {0};
    head[0] = n >= 16 ? pn_le64(p) : 0;
    const int nhead = head[0] == 1 ? 8 : 10;   /* version 1: no global batch, no ranks */
    for (int i = 1; i < nhead && n >= 8 + 8 * (size_t)(i + 1); i++) head[i] = pn_le64(p + 8 * i);
    need += 8 * (size_t)(nhead - 8);
    if (head[0] != STATE_VERSION && head[0] != 1) {
        s = PN_FAIL(PN_ERR_FORMAT, "%s: training state version %llu, this build reads %u", path,
                    (unsigned long long)head[0], STATE_VERSION);
        goto done;
    }
    if (head[1] != sizeof(pn_real) || head[7] != (uint64_t)total) {
        s = PN_FAIL(PN_ERR_INVALID, "%s: the state is of a model with %llu parameters (%llu-byte "
                    "reals); the model options give %ld (%zu-byte): resume with the same options",
                    path, (unsigned long long)head[7], (unsigned long long)head[1], total,
                    sizeof(pn_real));
        goto done;
    }
    if (n != need) {
        s = PN_FAIL(PN_ERR_FORMAT, "%s: %zu bytes, expected %zu (truncated?)", path, n, need);
        goto done;
    }
    if (head[2] != seed) {
        s = PN_FAIL(PN_ERR_INVALID, "%s: trained with " PN_PARAM("seed") " %llu, resumed with %llu",
                    path, (unsigned long long)head[2], (unsigned long long)seed);
        goto done;
    }
    if (gbatch > 0 && head[8] != 0 && head[8] != (uint64_t)gbatch) {
        s = PN_FAIL(PN_ERR_INVALID, "%s: trained with a global batch of %llu targets per step (%llu "
                    "rank(s) x " PN_PARAM("batch") " %llu); this run has %d rank(s) x "
                    PN_PARAM("batch") " %d = %d: the position in the epoch counts global batches, "
                    "so resume with ranks x " PN_PARAM("batch") " = %llu (any number of ranks that "
                    "divides it)", path, (unsigned long long)head[8],
                    (unsigned long long)head[9],
                    (unsigned long long)(head[9] ? head[8] / head[9] : head[8]), ranks,
                    gbatch / ranks, gbatch, (unsigned long long)head[8]);
        goto done;
    }
    p += 8 * (size_t)nhead;
    for (int i = 0; i < 4; i++) st->rng.s[i] = pn_le64(p + 8 * i);
    p += 32;
    double dh[2];
    for (int i = 0; i < 2; i++) { uint64_t u = pn_le64(p + 8 * i); memcpy(&dh[i], &u, 8); }
    p += 16;
    const size_t bytes = (size_t)total * sizeof(pn_real);
    memcpy(M->P.data, p, bytes);
    memcpy(A->m, p + bytes, bytes);
    memcpy(A->v, p + 2 * bytes, bytes);
    p += 3 * bytes;
    uint64_t h = PN_HASH_INIT;
    h = pn_hash64(h, head, sizeof head);
    h = pn_hash64(h, st->rng.s, sizeof st->rng.s);
    h = pn_hash64(h, dh, sizeof dh);
    h = hash_reals(h, M->P.data, total);
    h = hash_reals(h, A->m, total);
    h = hash_reals(h, A->v, total);
    if (h != pn_le64(p)) {
        s = PN_FAIL(PN_ERR_FORMAT, "%s: checksum mismatch (corrupt training state)", path);
        goto done;
    }
    st->step = (long)head[3];
    st->epoch = (long)head[4];
    st->batch_pos = (long)head[5];
    A->t = (long)head[6];
    st->best_val = dh[0];
    st->seconds = dh[1];
done:
    return s;
}

