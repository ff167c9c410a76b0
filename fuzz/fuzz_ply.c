/* fuzz/fuzz_ply.c — the PLY reader (ascii, binary little/big endian) on arbitrary bytes. */
#include "fuzz_util.h"
#include "mesh/mesh.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    unsigned char *b = fuzz_nul_copy(data, size);
    fuzz_begin(size);
    pn_mesh m;
    if (pn_ply_parse(&m, "fuzz.ply", b, size) == PN_OK) {
        if (pn_mesh_validate(&m, "fuzz.ply") != PN_OK) abort(); /* the reader promises it */
        pn_mesh_free(&m);
    }
    fuzz_end();
    free(b);
    return 0;
}
