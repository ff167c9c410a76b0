/* bench/bench_edit.c — latency of interactive editing: one decode from cached source encodings
 * (decoder + Poisson solve, residual mode: what moving a slider or repainting a mask costs), a
 * 10-step partial interpolation, and, for reference, the source encoding done once; on mh_hand
 * (800 v) and mh_body (2000 v) with the paper's model size (width 128, 4 blocks, K = 64,
 * l = r = 64, decoder 4 x 128; random weights: the cost does not depend on training).
 * Keys: edit/<mesh>/{decode_full,decode,partial10,encode_source,solve}: decode_full codes every
 * face, decode and partial10 use a sphere mask (the decoder runs on its faces only); solve: the
 * Poisson solve alone.  Medians (the machine is noisy).
 * GFLOP counts the decoder's dense products only (2 nf (2l w + (n-1) w^2 + 9 w)).
 */
#include "bench_util.h"

#include "edit/edit.h"
#include "edit/mask.h"

#include <stdio.h>
#include <string.h>

typedef struct {
    const pn_poisson *P;
    const double *J;
    double *U;
} solve_arg;

static void solve_fn(void *p) {
    solve_arg *a = p;
    pn_status st = pn_poisson_solve(a->P, a->J, a->U, 1);
    PN_ASSERT(st == PN_OK);
}

typedef struct {
    pn_edit *e;
    const pn_real *z;
    const double *m;
    double *V;
    int steps;
} dec_arg;

static void decode_fn(void *p) {
    dec_arg *a = p;
    for (int s = 0; s < a->steps; s++) {
        double alpha = a->steps == 1 ? 1.0 : (double)s / (a->steps - 1);
        pn_status st = pn_edit_partial(a->e, NULL, a->z, alpha, a->m, PN_EDIT_RESIDUAL, a->V);
        PN_ASSERT(st == PN_OK);
    }
}

static void bench_mesh(pn_bench_ctx *b, const char *rel, const char *name) {
    const char *path = pn_bench_shared_data(rel);
    if (!path) return;
    pn_mesh X = {0};
    pn_operators op = {0};
    pn_model M = {0};
    pn_edit e = {0};
    pn_model_config c = pn_model_config_default();
    c.dropout = 0;
    pn_operators_opts oo;
    pn_operators_opts_default(&oo);
    oo.K = c.k_eig;
    if (pn_mesh_read(&X, path) != PN_OK || pn_operators_init(&op, &X, &oo) != PN_OK ||
        pn_model_init(&M, &c, 1) != PN_OK) {
        pn_bench_fail(b, name);
        goto done;
    }
    /* a non-zero last layer, as a trained model has */
    int last = M.n_lin - 1;
    for (long i = 0; i < 9L * M.dims[last]; i++)
        M.P.data[M.dec_w[last] + i] = (pn_real)(1e-3 * ((i * 7919) % 200 - 100));
    double t0 = pn_now();
    if (pn_edit_init(&e, &M, &X, &op) != PN_OK) { pn_bench_fail(b, name); goto done; }
    double enc_ms = 1e3 * (pn_now() - t0);
    pn_real z[64];
    for (int k = 0; k < c.latent; k++) z[k] = (pn_real)(0.1 * ((k % 7) - 3));
    double *m = pn_malloc_array((size_t)X.nf, sizeof *m);
    double *V = pn_malloc_array((size_t)X.nv * 3, sizeof *V);
    if (!m || !V) { pn_bench_fail(b, name); pn_free(m); pn_free(V); goto done; }
    const double centre[3] = {X.V[0], X.V[1], X.V[2]};
    double lo[3] = {1e30, 1e30, 1e30}, hi[3] = {-1e30, -1e30, -1e30};
    for (int v = 0; v < X.nv; v++)
        for (int k = 0; k < 3; k++) {
            if (X.V[3 * v + k] < lo[k]) lo[k] = X.V[3 * v + k];
            if (X.V[3 * v + k] > hi[k]) hi[k] = X.V[3 * v + k];
        }
    (void)pn_mask_sphere(&X, centre, 0.3 * (hi[0] - lo[0]), PN_MASK_MAJORITY, m);
    char key[128];
    const double w = c.dec_width, l = c.latent;
    double gflop = 2.0 * X.nf * (2 * l * w + (c.dec_layers - 1) * w * w + 9 * w) * 1e-9;
    /* a decode runs the decoder only on faces with a non-zero code (model.h): report the full
     * field (every face) and the masked one, whose cost scales with the mask */
    int nmask = 0;
    for (int t = 0; t < X.nf; t++) nmask += m[t] != 0;
    dec_arg full = {&e, z, NULL, V, 1};
    double ms = pn_bench_median_ms(decode_fn, &full, 15);
    snprintf(key, sizeof key, "edit/%s/decode_full", name);
    pn_bench_report(b, key, ms, gflop, pn_bench_peak_rss_mib());
    dec_arg a = {&e, z, m, V, 1};
    ms = pn_bench_median_ms(decode_fn, &a, 15);
    snprintf(key, sizeof key, "edit/%s/decode", name);
    printf("    mask: %d of %d faces\n", nmask, X.nf);
    pn_bench_report(b, key, ms, gflop * nmask / X.nf, pn_bench_peak_rss_mib());
    a.steps = 10;
    ms = pn_bench_median_ms(decode_fn, &a, 5);
    snprintf(key, sizeof key, "edit/%s/partial10", name);
    pn_bench_report(b, key, ms, 10 * gflop * nmask / X.nf, pn_bench_peak_rss_mib());
    snprintf(key, sizeof key, "edit/%s/encode_source", name);
    pn_bench_report(b, key, enc_ms, 0, pn_bench_peak_rss_mib());
    /* the Poisson solve alone (the rest of a decode is the decoder MLP) */
    double *J = pn_malloc_array((size_t)X.nf * 9, sizeof *J);
    if (J) {
        for (int t = 0; t < X.nf; t++)
            for (int k = 0; k < 9; k++) J[9 * t + k] = k % 4 == 0 ? 1.0 : 0.01 * (k - 4);
        solve_arg sa = {&op.poisson, J, V};
        ms = pn_bench_median_ms(solve_fn, &sa, 15);
        snprintf(key, sizeof key, "edit/%s/solve", name);
        pn_bench_report(b, key, ms, 0, pn_bench_peak_rss_mib());
        pn_free(J);
    }
    pn_free(m);
    pn_free(V);
done:
    pn_edit_free(&e);
    pn_model_free(&M);
    pn_operators_free(&op);
    pn_mesh_free(&X);
}

PN_BENCH(edit_hand) { bench_mesh(b, "mh_hand/templates/h01_rest.ply", "hand"); }
PN_BENCH(edit_body) { bench_mesh(b, "mh_body/templates/b01_rest.ply", "body"); }
