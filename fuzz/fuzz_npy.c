/* fuzz/fuzz_npy.c — the .npy reader: as stored and converted to each dtype the product asks for
 * (float64 masks, int32 labels and indices, uint8 flags, float32). */
#include "fuzz_util.h"
#include "core/npy.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    static const pn_npy_dtype want[] = {PN_NPY_AS_STORED, PN_NPY_FLOAT64, PN_NPY_INT32,
                                        PN_NPY_UINT8, PN_NPY_FLOAT32, PN_NPY_BOOL};
    fuzz_begin(size);
    for (size_t k = 0; k < sizeof want / sizeof *want; k++) {
        pn_npy a;
        if (pn_npy_parse(&a, "fuzz.npy", data, size, want[k]) == PN_OK) {
            size_t es = pn_npy_dtype_size(a.dtype);
            volatile unsigned char sink = 0; /* every element is readable (ASan checks) */
            for (int64_t i = 0; i < a.n; i++) sink ^= ((unsigned char *)a.data)[i * (int64_t)es];
            (void)sink;
            pn_npy_free(&a);
        }
    }
    fuzz_end();
    return 0;
}
