/* tests/test_reader_regress.c — regression tests for the defects the fuzz harnesses (fuzz/,
 * docs/reliability.md) found in the readers, each built from the failing input. */
#include "test_util.h"
#include "nn/checkpoint.h"
#include "model/model.h"
#include "model/model_io.h"

#include <string.h>

/* A tiny model's checkpoint whose metadata is edited (key = value) before it is written: the
 * tensors stay those of the tiny model. */
static bool edited_checkpoint(pn_test_ctx *t, const char *path, const char *const *kv, int n) {
    pn_model_config c = pn_model_config_default();
    c.width = 4; c.n_block = 1; c.k_eig = 4; c.latent = 4; c.spectral_s = 2;
    c.dec_width = 4; c.dec_layers = 1; c.dec_groups = 2; c.dropout = 0;
    pn_model M;
    pn_ckpt_meta meta = {0};
    CHECK_OK(t, pn_model_init(&M, &c, 7));
    CHECK_OK(t, pn_model_config_to_meta(&c, &meta));
    for (int i = 0; i < n; i++) CHECK_OK(t, pn_ckpt_meta_set(&meta, kv[2 * i], kv[2 * i + 1]));
    pn_status s = pn_model_save(&M, path, &meta);
    CHECK(t, s == PN_OK, "save: %s", pn_last_error());
    pn_ckpt_meta_free(&meta);
    pn_model_free(&M);
    return s == PN_OK;
}

/* fuzz_safetensors: a 5 KB checkpoint whose metadata announces a decoder 30000 wide (7 layers:
 * 6.3e9 parameters) made pn_model_load allocate 50 GB (out of memory under the fuzzer's 2 GB)
 * before reading a tensor; and spectral_s = k_eig = 10^6 made it allocate 64 MB.  The model the
 * metadata describes must fit the file (4 bytes per parameter at least): refused first. */
PN_TEST(regress, checkpoint_metadata_bigger_than_the_file) {
    const char *const wide[] = {"config.dec_width", "30000", "config.dec_layers", "7"};
    const char *const spectral[] = {"config.k_eig", "1000000", "config.spectral_s", "1000000"};
    const char *const *cases[2] = {wide, spectral};
    for (int k = 0; k < 2; k++) {
        const char *path = pn_test_tmp_path(t, k ? "spectral.safetensors" : "wide.safetensors");
        if (!edited_checkpoint(t, path, cases[k], 2)) return;
        pn_model L;
        long live = pn_alloc_live();
        CHECK_FAILS(t, pn_model_load(&L, path, NULL), PN_ERR_FORMAT, "the metadata does not match");
        CHECK(t, strstr(pn_last_error(), path) && strstr(pn_last_error(), "parameters, more than"),
              "message: %s", pn_last_error());
        CHECK(t, pn_alloc_live() == live, "blocks left after the refusal");
    }
    /* the unedited checkpoint still loads */
    const char *ok = pn_test_tmp_path(t, "ok.safetensors");
    if (!edited_checkpoint(t, ok, NULL, 0)) return;
    pn_model L;
    CHECK_OK(t, pn_model_load(&L, ok, NULL));
    pn_model_free(&L);
}
