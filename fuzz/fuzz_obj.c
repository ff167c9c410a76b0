/* fuzz/fuzz_obj.c — the OBJ reader (v, f with v/vt/vn and negative indices, vertex colours). */
#include "fuzz_util.h"
#include "mesh/mesh.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    unsigned char *b = fuzz_nul_copy(data, size);
    fuzz_begin(size);
    pn_mesh m;
    if (pn_obj_parse(&m, "fuzz.obj", b, size) == PN_OK) {
        if (pn_mesh_validate(&m, "fuzz.obj") != PN_OK) abort(); /* the reader promises it */
        pn_mesh_free(&m);
    }
    fuzz_end();
    free(b);
    return 0;
}
