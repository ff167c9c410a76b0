/* fuzz/fuzz_util.h — what every libFuzzer harness shares (docs/reliability.md).
 *
 * A harness fuzz/fuzz_<name>.c defines LLVMFuzzerTestOneInput and brackets the work on one input
 * with fuzz_begin / fuzz_end:
 *   - allocation rule: while the input is processed, the bytes held through pn_malloc & co. never
 *     exceed FUZZ_ALLOC_BASE + FUZZ_ALLOC_PER_BYTE x the input size (a reader must check what a
 *     header announces against the bytes it has before allocating); over it, the allocator
 *     aborts (src/core/alloc.c, PN_FUZZING build only) and libFuzzer keeps the input;
 *   - leaks: every pn_malloc block allocated for the input is freed (pn_alloc_live() is back to
 *     its value at fuzz_begin), otherwise abort (LeakSanitizer covers the other allocations).
 * Readers that only take a path get the input through fuzz_temp_file.
 */
#ifndef PN_FUZZ_UTIL_H
#define PN_FUZZ_UTIL_H

#include "core/pn.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define FUZZ_ALLOC_BASE     ((size_t)4 << 20)
#define FUZZ_ALLOC_PER_BYTE 64

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static long fuzz_live_at_begin;

/* base: bytes the harness itself holds across inputs (fixtures) are not counted against it. */
static inline void fuzz_begin(size_t size) {
    fuzz_live_at_begin = pn_alloc_live();
    pn_fuzz_alloc_limit(pn_fuzz_alloc_live_bytes() + FUZZ_ALLOC_BASE + FUZZ_ALLOC_PER_BYTE * size);
    pn_error_clear();
}

static inline void fuzz_end(void) {
    pn_fuzz_alloc_limit(0);
    long leaked = pn_alloc_live() - fuzz_live_at_begin;
    if (leaked != 0) {
        fprintf(stderr, "fuzz: %ld pn_malloc blocks not freed after this input\n", leaked);
        abort();
    }
    pn_error_clear();
}

/* Copies data into a new buffer with a NUL after the last byte (as pn_read_file does), for the
 * parsers that need data[size] == 0.  Plain malloc: not counted. */
static inline unsigned char *fuzz_nul_copy(const uint8_t *data, size_t size) {
    unsigned char *b = malloc(size + 1);
    if (!b) abort();
    if (size) memcpy(b, data, size);
    b[size] = 0;
    return b;
}

/* Writes data to this process's temporary file with the given extension (".ply"); returns its
 * path (static buffer).  $TMPDIR, else /dev/shm (memory: five times faster here), else /tmp.
 * The files are removed at exit. */
static char fuzz_temp_paths[4][512];
static void fuzz_temp_remove(void) {
    for (int i = 0; i < 4; i++)
        if (fuzz_temp_paths[i][0]) remove(fuzz_temp_paths[i]);
}
static inline const char *fuzz_temp_file(const uint8_t *data, size_t size, const char *ext) {
    static char path[512];
    static int registered;
    const char *dir = getenv("TMPDIR");
    if (!dir || !*dir) dir = access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp";
    snprintf(path, sizeof path, "%s/pn-fuzz-%ld%s", dir, (long)getpid(), ext);
    if (!registered) { atexit(fuzz_temp_remove); registered = 1; }
    for (int i = 0; i < 4; i++) {
        if (strcmp(fuzz_temp_paths[i], path) == 0) break;
        if (!fuzz_temp_paths[i][0]) { memcpy(fuzz_temp_paths[i], path, sizeof path); break; }
    }
    FILE *f = fopen(path, "wb");
    if (!f || (size && fwrite(data, 1, size, f) != size) || fclose(f) != 0) {
        perror(path);
        abort();
    }
    return path;
}

#endif
