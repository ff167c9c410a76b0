/* tests/test_nn_ref.c — the C network against the PyTorch reference (tests/data/ref_*.bin).
 *
 * tools/make_reference.py computes the reference in float64 from float32-representable inputs.
 * The float build compares at float tolerance: rtol 1e-4 plus atol 1e-5 x (largest |value| of the
 * array) — float32 carries ~6e-8 relative round-off per operation and these outputs go through
 * ~15 dependent layers with sums of up to 3C = 24 terms and tanh/exp, so errors of a few 1e-6 of
 * the array's scale are expected and 1e-5 leaves a margin while still catching any wrong term
 * (which shows up at 1e-2..1).  The double build (pn_tests_f64) runs the same comparisons at
 * rtol 1e-9, atol 1e-11 x scale: only round-off separates the two implementations there.
 * Shape legend: nv vertices, nf faces, C_out outputs.
 */
#include "test_nn_util.h"
#include "nn/adam.h"
#include "nn/diffnet.h"
#include "nn/groupnorm.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#if PN_REAL_IS_DOUBLE
#define REF_TEST   PN_TEST_F64
#define RTOL       1e-9
#define ATOL_SCALE 1e-11
#else
#define REF_TEST   PN_TEST
#define RTOL       1e-4
#define ATOL_SCALE 1e-5
#endif

static double max_abs(const double *x, long n) {
    double m = 0;
    for (long i = 0; i < n; i++) m = fmax(m, fabs(x[i]));
    return m;
}

static bool cmp(pn_test_ctx *t, const char *what, const pn_real *got, const pn_ref_array *want) {
    return pn_check_close_real(t, what, got, want->f, want->n, RTOL,
                               ATOL_SCALE * fmax(max_abs(want->f, want->n), 1e-30));
}

static void run_net(pn_test_ctx *t, const char *tag, const char *mode) {
    pn_ref r;
    if (!pn_ref_load(t, &r, "ref_nn.bin")) return;
    pn_nn_ops ops;
    pn_params P = {0};
    pn_diffnet net;
    pn_diffnet_ws ws = {0};
    pn_real *x = NULL, *out = NULL, *dout = NULL, *dx = NULL, *theta0 = NULL;
    char nm[300];
    if (!pn_ref_ops(t, &r, &ops)) goto done;
    snprintf(nm, sizeof nm, "%s/config", tag);
    const pn_ref_array *cf = pn_ref_get(t, &r, nm);
    snprintf(nm, sizeof nm, "%s/x", tag);
    const pn_ref_array *xa = pn_ref_get(t, &r, nm);
    if (!cf || !xa) goto done;
    pn_diffnet_config c = pn_diffnet_config_default(cf->i[0], cf->i[2]);
    c.C_width = cf->i[1];
    c.n_block = cf->i[3];
    c.with_gradient_rotations = cf->i[4];
    c.spectral_s = cf->i[5];
    c.outputs_at = strcmp(mode, "faces") == 0         ? PN_OUTPUTS_AT_FACES
                   : strcmp(mode, "global_mean") == 0 ? PN_OUTPUTS_AT_GLOBAL_MEAN
                   : strcmp(mode, "spectral") == 0    ? PN_OUTPUTS_AT_SPECTRAL
                                                      : PN_OUTPUTS_AT_VERTICES;
    CHECK_OK(t, pn_diffnet_init(&net, &c, &P, ""));
    CHECK_OK(t, pn_params_alloc(&P));
    if (!pn_ref_params(t, &r, tag, &P)) goto done;
    int below = 0; /* times the reference's in-place clamp changes (ours reads them as 1e-8) */
    for (int b = 0; b < c.n_block; b++)
        for (int k = 0; k < c.C_width; k++) below += P.data[net.blk[b].t + k] < (pn_real)1e-8;
    if (strcmp(tag, "B") == 0) CHECK(t, below >= 2, "fixture B should hold times below 1e-8");
    CHECK_OK(t, pn_diffnet_ws_reserve(&ws, &net, ops.nv, ops.nf, ops.K));
    long no = pn_diffnet_out_size(&net, ops.nv, ops.nf);
    x = pn_malloc_array((size_t)xa->n, sizeof *x);
    out = pn_malloc_array((size_t)no, sizeof *out);
    dout = pn_malloc_array((size_t)no, sizeof *dout);
    dx = pn_calloc((size_t)xa->n, sizeof *dx);
    for (long i = 0; i < xa->n; i++) x[i] = (pn_real)xa->f[i];
    const size_t bytes = (size_t)P.total * sizeof *P.data;
    theta0 = pn_malloc(bytes);
    if (!theta0) goto done;
    memcpy(theta0, P.data, bytes);
    pn_diffnet_forward(&net, P.data, &ws, x, &ops, NULL, out);
    snprintf(nm, sizeof nm, "%s/%s/out", tag, mode);
    const pn_ref_array *o = pn_ref_get(t, &r, nm);
    snprintf(nm, sizeof nm, "%s/%s/w", tag, mode);
    const pn_ref_array *w = pn_ref_get(t, &r, nm);
    if (!o || !w || !CHECK(t, o->n == no, "%s: %ld outputs, reference %ld", mode, no, o->n))
        goto done;
    cmp(t, "forward output", out, o);
    for (long i = 0; i < no; i++) dout[i] = (pn_real)w->f[i];
    pn_params_zero_grad(&P);
    pn_diffnet_backward(&net, P.data, P.grad, &ws, dout, &ops, dx);
    snprintf(nm, sizeof nm, "%s/%s/dx", tag, mode);
    const pn_ref_array *dxa = pn_ref_get(t, &r, nm);
    if (dxa) cmp(t, "input gradient", dx, dxa);
    for (int i = 0; i < P.n; i++) {
        snprintf(nm, sizeof nm, "%s/%s/grad/%s", tag, mode, P.t[i].name);
        const pn_ref_array *g = pn_ref_get(t, &r, nm);
        if (g && CHECK(t, g->n == P.t[i].numel, "%s size", nm))
            cmp(t, P.t[i].name, P.grad + P.t[i].offset, g);
    }
    /* the reference clamps the diffusion times in place; ours reads them as max(t, 1e-8) and
     * writes nothing (the model keeps the bound: model.h pn_model_clamp_diffusion_times) */
    CHECK(t, !memcmp(theta0, P.data, bytes), "the forward and backward wrote the parameters");
done:
    pn_free(theta0);
    pn_free(x);
    pn_free(out);
    pn_free(dout);
    pn_free(dx);
    pn_diffnet_ws_free(&ws);
    pn_params_free(&P);
    pn_nn_ops_free(&ops);
    pn_ref_free(&r);
}

REF_TEST(nn, ref_diffnet_vertices) { run_net(t, "A", "vertices"); }
REF_TEST(nn, ref_diffnet_faces) { run_net(t, "A", "faces"); }
REF_TEST(nn, ref_diffnet_global_mean) { run_net(t, "A", "global_mean"); }
REF_TEST(nn, ref_diffnet_spectral) { run_net(t, "A", "spectral"); }
REF_TEST(nn, ref_diffnet_norot_clamp) { run_net(t, "B", "vertices"); }

REF_TEST(nn, ref_groupnorm) {
    pn_ref r;
    if (!pn_ref_load(t, &r, "ref_nn.bin")) return;
    const pn_ref_array *x = pn_ref_get(t, &r, "gn/x"), *ga = pn_ref_get(t, &r, "gn/gamma"),
                       *be = pn_ref_get(t, &r, "gn/beta"), *y = pn_ref_get(t, &r, "gn/y"),
                       *w = pn_ref_get(t, &r, "gn/w"), *dx = pn_ref_get(t, &r, "gn/dx"),
                       *dg = pn_ref_get(t, &r, "gn/dgamma"), *db = pn_ref_get(t, &r, "gn/dbeta");
    if (x && ga && be && y && w && dx && dg && db) {
        const int n = x->dims[0], C = x->dims[1], G = 4;
        pn_real xs[5 * 16], gs[16], bs[16], ys[5 * 16], xh[5 * 16], rs[5 * 4], ws[5 * 16];
        pn_real dxs[5 * 16] = {0}, dgs[16] = {0}, dbs[16] = {0};
        PN_ASSERT(n * C <= 80 && C == 16);
        for (int i = 0; i < n * C; i++) {
            xs[i] = (pn_real)x->f[i];
            ws[i] = (pn_real)w->f[i];
        }
        for (int i = 0; i < C; i++) {
            gs[i] = (pn_real)ga->f[i];
            bs[i] = (pn_real)be->f[i];
        }
        pn_groupnorm_forward(ys, xh, rs, xs, gs, bs, n, C, G, 1e-5);
        cmp(t, "groupnorm y", ys, y);
        pn_groupnorm_backward(dxs, dgs, dbs, ws, xh, rs, gs, n, C, G);
        cmp(t, "groupnorm dx", dxs, dx);
        cmp(t, "groupnorm dgamma", dgs, dg);
        cmp(t, "groupnorm dbeta", dbs, db);
    }
    pn_ref_free(&r);
}

static void run_adam(pn_test_ctx *t, const char *name, int decoupled) {
    pn_ref r;
    if (!pn_ref_load(t, &r, "ref_adam.bin")) return;
    char nm[64];
    snprintf(nm, sizeof nm, "%s/hyper", name);
    const pn_ref_array *hy = pn_ref_get(t, &r, nm), *x0 = pn_ref_get(t, &r, "x0"),
                       *gr = pn_ref_get(t, &r, "grads");
    snprintf(nm, sizeof nm, "%s/%s", name, PN_REAL_IS_DOUBLE ? "f64" : "f32");
    const pn_ref_array *traj = pn_ref_get(t, &r, nm);
    if (hy && x0 && gr && traj) {
        const long n = x0->n;
        const int steps = gr->dims[0];
        pn_adam a;
        CHECK_OK(t,
                 pn_adam_init(&a, n, hy->f[0], hy->f[1], hy->f[2], hy->f[3], hy->f[4], decoupled));
        pn_real *x = pn_malloc_array((size_t)n, sizeof *x),
                *g = pn_malloc_array((size_t)n, sizeof *g);
        for (long i = 0; i < n; i++) x[i] = (pn_real)x0->f[i];
        for (int s = 0; s < steps; s++) {
            for (long i = 0; i < n; i++) g[i] = (pn_real)gr->f[(long)s * n + i];
            pn_adam_step(&a, x, g);
            char what[64];
            snprintf(what, sizeof what, "%s step %d", name, s + 1);
            /* same arithmetic as torch in the same precision: only libm/FMA round-off differs */
            pn_check_close_real(t, what, x, traj->f + (long)s * n, n,
                                PN_REAL_IS_DOUBLE ? 1e-13 : 2e-6, PN_REAL_IS_DOUBLE ? 1e-15 : 1e-7);
        }
        pn_free(x);
        pn_free(g);
        pn_adam_free(&a);
    }
    pn_ref_free(&r);
}

REF_TEST(nn, ref_adam) { run_adam(t, "adam", 0); }
REF_TEST(nn, ref_adam_l2) { run_adam(t, "adam_wd", 0); }
REF_TEST(nn, ref_adamw) { run_adam(t, "adamw", 1); }
