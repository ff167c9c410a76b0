/* fuzz/fuzz_train_state.c — the training state reader (OUT.state, `--resume`) for a fixed tiny
 * model and its optimiser. */
#include "fuzz_util.h"
#include "fuzz_fixtures.h"
#include "train/train.h"

static pn_model M;
static pn_adam A;

int LLVMFuzzerInitialize(int *argc, char ***argv);
int LLVMFuzzerInitialize(int *argc, char ***argv) {
    pn_model_config c = fuzz_model_config();
    if (pn_model_init(&M, &c, FUZZ_SEED) != PN_OK) abort();
    if (pn_adam_init(&A, M.P.total, 1e-3, 0.9, 0.999, 1e-8, 0, 0) != PN_OK) abort();
    return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    fuzz_begin(size);
    pn_train_state st;
    (void)pn_train_state_parse(&st, &M, &A, FUZZ_SEED, 0, 1, "fuzz.state", data, size);
    fuzz_end();
    return 0;
}
