/* fuzz/fuzz_opcache.c — the operator cache reader (<key>.pnops) for a fixed mesh.
 *
 * The header carries a checksum, the cache key and a mesh hash, which random bytes never match;
 * so the first input byte picks a mode: 0 = the rest is a whole file; otherwise the rest is a
 * payload, put behind a valid header for the fixed mesh (right length and checksum), which
 * fuzzes the payload parser and the checks that follow it (CSR structure, eigenpairs). */
#include "fuzz_util.h"
#include "fuzz_fixtures.h"
#include "core/fileio.h"

static pn_mesh X;
static pn_operators_opts opts;
static unsigned char header[64];

int LLVMFuzzerInitialize(int *argc, char ***argv);
int LLVMFuzzerInitialize(int *argc, char ***argv) {
    fuzz_ops_opts(&opts);
    pn_operators op;
    if (fuzz_mesh(&X) != PN_OK || pn_operators_init(&op, &X, &opts) != PN_OK) abort();
    const char *path = fuzz_temp_file((const uint8_t *)"", 0, ".pnops");
    unsigned char *d;
    size_t n;
    if (pn_operators_save(&op, path) != PN_OK || pn_read_file(path, 1 << 24, &d, &n) != PN_OK)
        abort();
    memcpy(header, d, sizeof header);
    pn_free(d);
    pn_operators_free(&op);
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    if (size < 1) return 0;
    size_t n = size - 1;
    unsigned char *img = malloc(n + sizeof header);
    if (!img) abort();
    if (data[0] == 0) {
        if (n) memcpy(img, data + 1, n);
    } else {
        memcpy(img, header, sizeof header);
        if (n) memcpy(img + sizeof header, data + 1, n);
        pn_put_le64(img + 24, (uint64_t)n);
        pn_put_le64(img + 32, pn_hash64(PN_HASH_INIT, img + sizeof header, n));
        n += sizeof header;
    }
    fuzz_begin(size);
    pn_operators op;
    if (pn_operators_parse(&op, &X, &opts, "fuzz.pnops", img, n) == PN_OK) pn_operators_free(&op);
    fuzz_end();
    free(img);
    return 0;
}
