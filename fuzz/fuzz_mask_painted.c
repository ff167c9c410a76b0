/* fuzz/fuzz_mask_painted.c — painted-colour masks: a PLY (or OBJ) copy of a fixed mesh in
 * vertex colours, read by pn_mask_read as a face mask: inputs of even size by the
 * most-frequent-colour rule, odd size by an explicit colour (red) within a tolerance of 16. */
#include "fuzz_util.h"
#include "fuzz_fixtures.h"
#include "edit/mask.h"

static pn_mesh X;

int LLVMFuzzerInitialize(int *argc, char ***argv);
int LLVMFuzzerInitialize(int *argc, char ***argv) {
    if (fuzz_mesh(&X) != PN_OK) abort();
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    int ply = size >= 3 && memcmp(data, "ply", 3) == 0;
    const char *path = fuzz_temp_file(data, size, ply ? ".ply" : ".obj");
    static const uint8_t red[3] = {255, 0, 0};
    double *m = malloc((size_t)X.nf * sizeof *m);
    if (!m) abort();
    fuzz_begin(size);
    int k = (int)(size & 1);   /* the rule: one read per input (each read is a file) */
    if (pn_mask_read(path, &X, 0, k ? PN_MASK_ALL : PN_MASK_ANY, k ? red : NULL, k ? 16 : 0, m) ==
        PN_OK)
        for (int f = 0; f < X.nf; f++)
            if (!(m[f] >= 0 && m[f] <= 1)) abort();
    fuzz_end();
    free(m);
    return 0;
}
