/* src/api/api_abi.c — what a binding checks about the library it loaded (include/pandas.h): the
 * layout of the public structs as this library was compiled, and how it was built. */
#include "api/api.h"
#include "core/simd.h"

#include <pthread.h>
#include <stdio.h>

#define ROW(T, m)  {#T, #m, offsetof(T, m), sizeof(((T *)0)->m)}
#define SIZE(T)    {#T, NULL, sizeof(T), 0}

/* Every member of every struct of include/pandas.h, in declaration order, then its size.  A
 * member added to a struct there must be added here (api/abi_layout checks the rows against
 * the structs' sizes: a missing member leaves a gap or a short struct). */
static const pandas_abi_row layout[] = {
    ROW(pandas_render_options, width), ROW(pandas_render_options, height),
    ROW(pandas_render_options, azimuth_deg), ROW(pandas_render_options, elevation_deg),
    ROW(pandas_render_options, up_axis), SIZE(pandas_render_options),

    ROW(pandas_train_options, data_dir), ROW(pandas_train_options, out),
    ROW(pandas_train_options, epochs), ROW(pandas_train_options, steps),
    ROW(pandas_train_options, lr), ROW(pandas_train_options, batch),
    ROW(pandas_train_options, seed), ROW(pandas_train_options, resume),
    ROW(pandas_train_options, reference_code), ROW(pandas_train_options, width),
    ROW(pandas_train_options, n_block), ROW(pandas_train_options, k_eig),
    ROW(pandas_train_options, latent), ROW(pandas_train_options, dec_width),
    ROW(pandas_train_options, dec_layers), ROW(pandas_train_options, cache_dir),
    SIZE(pandas_train_options),

    ROW(pandas_train_result, steps), ROW(pandas_train_result, epochs),
    ROW(pandas_train_result, seconds), ROW(pandas_train_result, first_loss),
    ROW(pandas_train_result, last_loss), ROW(pandas_train_result, best_val_mse),
    SIZE(pandas_train_result),

    ROW(pandas_eval_result, n), ROW(pandas_eval_result, mse_vertex),
    ROW(pandas_eval_result, mse_coord), ROW(pandas_eval_result, identity_mse_vertex),
    ROW(pandas_eval_result, identity_mse_coord), ROW(pandas_eval_result, hausdorff),
    ROW(pandas_eval_result, chamfer), SIZE(pandas_eval_result),

    {NULL, NULL, 0, 0}};

const pandas_abi_row *pandas_abi_layout(void) { return layout; }

static char build_info[512];
static pthread_once_t build_info_once = PTHREAD_ONCE_INIT;

static void build_info_init(void) {
    snprintf(build_info, sizeof build_info, "pandas %s (revision %s); build: %s; vectorised "
             "loops: %s", PANDAS_VERSION_STRING, pn_git_revision(), pn_build_flags(),
             pn_simd_variant());
}

const char *pandas_build_info(void) {
    pthread_once(&build_info_once, build_info_init);
    return build_info;
}
