/* src/core/alloc.c — counted allocation with failure injection (CSparse's malloc_count idea).
 * Live-block counting is atomic so threaded code may allocate; injection is for tests only. */
#include "core/pn.h"

#include <stdlib.h>
#include <string.h>
#include <time.h>

static long live_blocks;   /* accessed with __atomic builtins */
static long fail_countdown; /* 0 = disabled */

#ifdef PN_FUZZING
/* Fuzzing build only (Makefile FUZZ_CFLAGS; never in the product): the bytes held through the
 * counted allocator are summed, and going over the limit a harness sets for the current input
 * aborts (libFuzzer reports it as a crash with the input that caused it). */
#include <malloc.h>
#include <stdio.h>
static size_t fuzz_live_bytes, fuzz_limit;
void pn_fuzz_alloc_limit(size_t bytes) { fuzz_limit = bytes; }
size_t pn_fuzz_alloc_live_bytes(void) { return fuzz_live_bytes; }
static void fuzz_add(void *p) {
    if (!p) return;
    fuzz_live_bytes += malloc_usable_size(p);
    if (fuzz_limit && fuzz_live_bytes > fuzz_limit) {
        fprintf(stderr, "pn_fuzz: %zu bytes held, over the limit of %zu for this input\n",
                fuzz_live_bytes, fuzz_limit);
        abort();
    }
}
static void fuzz_sub(void *p) { if (p) fuzz_live_bytes -= malloc_usable_size(p); }
#else
#define fuzz_add(p) ((void)0)
#define fuzz_sub(p) ((void)0)
#endif

static bool inject_failure(void) {
    long c = __atomic_load_n(&fail_countdown, __ATOMIC_RELAXED);
    if (c <= 0) return false;
    return __atomic_sub_fetch(&fail_countdown, 1, __ATOMIC_RELAXED) == 0;
}

static void *counted(void *p, size_t size) {
    if (!p) {
        PN_FAIL(PN_ERR_NOMEM, "out of memory (allocating %zu bytes)", size);
        return NULL;
    }
    __atomic_add_fetch(&live_blocks, 1, __ATOMIC_RELAXED);
    fuzz_add(p);
    return p;
}

void *pn_malloc(size_t size) {
    if (inject_failure()) return counted(NULL, size);
    return counted(malloc(size ? size : 1), size);
}

void *pn_calloc(size_t n, size_t size) {
    if (size && n > SIZE_MAX / size) {
        PN_FAIL(PN_ERR_NOMEM, "out of memory (allocation of %zu x %zu bytes overflows)", n, size);
        return NULL;
    }
    if (inject_failure()) return counted(NULL, n * size);
    return counted(calloc(n ? n : 1, size ? size : 1), n * size);
}

void *pn_malloc_array(size_t n, size_t size) {
    if (size && n > SIZE_MAX / size) {
        PN_FAIL(PN_ERR_NOMEM, "out of memory (allocation of %zu x %zu bytes overflows)", n, size);
        return NULL;
    }
    return pn_malloc(n * size);
}

void *pn_realloc(void *p, size_t size) {
    if (!p) return pn_malloc(size);
    if (inject_failure()) {
        PN_FAIL(PN_ERR_NOMEM, "out of memory (reallocating to %zu bytes)", size);
        return NULL;
    }
#ifdef PN_FUZZING
    size_t old = malloc_usable_size(p);
#endif
    void *q = realloc(p, size ? size : 1);
    if (!q) PN_FAIL(PN_ERR_NOMEM, "out of memory (reallocating to %zu bytes)", size);
#ifdef PN_FUZZING
    if (q) { fuzz_live_bytes -= old; fuzz_add(q); }
#endif
    return q;   /* on failure p stays valid and counted */
}

void pn_free(void *p) {
    if (!p) return;
    __atomic_sub_fetch(&live_blocks, 1, __ATOMIC_RELAXED);
    fuzz_sub(p);
    free(p);
}

char *pn_strdup(const char *s) {
    size_t n = strlen(s) + 1;
    char *d = pn_malloc(n);
    if (d) memcpy(d, s, n);
    return d;
}

pn_status pn_reserve(void **p, long *cap, long need, size_t elem) {
    if (need <= *cap) return PN_OK;
    long nc = *cap ? *cap : 1024;
    while (nc < need) nc *= 2;
    void *q = pn_realloc(*p, (size_t)nc * elem);
    if (!q) return PN_ERR_NOMEM;
    *p = q;
    *cap = nc;
    return PN_OK;
}

long pn_alloc_live(void) { return __atomic_load_n(&live_blocks, __ATOMIC_RELAXED); }
void pn_alloc_fail_after(long n) { __atomic_store_n(&fail_countdown, n, __ATOMIC_RELAXED); }

double pn_now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

uint64_t pn_hash64(uint64_t h, const void *data, size_t n) {
    const unsigned char *p = data;
    for (size_t i = 0; i < n; i++) {
        h ^= p[i];
        h *= 0x100000001b3ull;
    }
    return h;
}
