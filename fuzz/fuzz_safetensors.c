/* fuzz/fuzz_safetensors.c — the safetensors checkpoint reader: pn_model_load (the metadata, the
 * model it describes, then its tensors) and the tensors of a fixed tiny model. */
#include "fuzz_util.h"
#include "fuzz_fixtures.h"
#include "nn/checkpoint.h"
#include "model/model_io.h"

static pn_model M;

int LLVMFuzzerInitialize(int *argc, char ***argv);
int LLVMFuzzerInitialize(int *argc, char ***argv) {
    pn_model_config c = fuzz_model_config();
    if (pn_model_init(&M, &c, FUZZ_SEED) != PN_OK) abort();
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    const char *path = fuzz_temp_file(data, size, ".safetensors");
    fuzz_begin(size);
    pn_ckpt_meta meta = {0};
    (void)pn_checkpoint_read(path, &M.P, NULL);
    pn_model L;
    if (pn_model_load(&L, path, &meta) == PN_OK) {
        pn_ckpt_meta_free(&meta);
        pn_model_free(&L);
    }
    fuzz_end();
    return 0;
}
