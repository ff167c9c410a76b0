/* fuzz/fuzz_manifest.c — the dataset.json manifest parser (data/dataset.h). */
#include "fuzz_util.h"
#include "data/dataset.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    unsigned char *b = fuzz_nul_copy(data, size);
    fuzz_begin(size);
    pn_dataset d;
    if (pn_manifest_parse(&d, "dataset.json", (const char *)b) == PN_OK) pn_dataset_free(&d);
    fuzz_end();
    free(b);
    return 0;
}
