/* tests/test_nn_grad.c — finite-difference gradient checks of every layer (double build only).
 *
 * Per STYLE §6: loss L = sum_i w_i y_i with seeded random weights w, central differences in
 * double with h = 1e-6 max(1, |x|), relative error |g - fd| / max(1e-10, |g| + |fd|) <= 1e-6,
 * every coordinate of a tensor when it has <= 200 else a seeded subset, coordinates whose
 * evaluations differ in ReLU sign pattern skipped (details, incl. the round-off floor, in
 * test_nn_util.h).  Dropout runs in training mode with the RNG
 * reseeded at every evaluation, so the mask is fixed and part of the checked function.
 * Shape legend: n rows / vertices, C channels, K eigenpairs.
 */
#include "test_nn_util.h"
#include "core/rng.h"
#include "nn/act.h"
#include "nn/diffnet.h"
#include "nn/diffusion.h"
#include "nn/gradfeat.h"
#include "nn/groupnorm.h"
#include "nn/linear.h"
#include "nn/mlp.h"

#ifdef _OPENMP
#include <omp.h>
#endif
#include <math.h>
#include <stdio.h>
#include <string.h>

#if PN_REAL_IS_DOUBLE

#define TOL 1e-6

static void fill(pn_real *x, long n, pn_rng *r, double lo, double hi) {
    for (long i = 0; i < n; i++) x[i] = (pn_real)pn_rng_range(r, lo, hi);
}
#define dot pn_fd_dot

/* ---- linear, activations, GroupNorm -----------------------------------------------------------
 */

enum { LN = 4, LI = 5, LO = 3 };
typedef struct {
    pn_real x[LN * LI], W[LO * LI], b[LO], w[LN * LO], y[LN * LO];
} lin_ctx;
static double lin_loss(void *p) {
    lin_ctx *c = p;
    pn_linear_forward(c->y, c->x, c->W, c->b, LN, LI, LO);
    return dot(c->y, c->w, LN * LO);
}
PN_TEST_F64(grad, linear) {
    lin_ctx c;
    pn_rng r;
    pn_rng_init(&r, 1);
    fill(c.x, LN * LI, &r, -1, 1);
    fill(c.W, LO * LI, &r, -1, 1);
    fill(c.b, LO, &r, -1, 1);
    fill(c.w, LN * LO, &r, -1, 1);
    pn_real dx[LN * LI] = {0}, dW[LO * LI] = {0}, db[LO] = {0};
    lin_loss(&c);
    pn_linear_backward(dx, dW, db, c.w, c.x, c.W, LN, LI, LO);
    pn_fd_check(t, "dx", lin_loss, &c, c.x, dx, LN * LI, 0, TOL, 1, NULL);
    pn_fd_check(t, "dW", lin_loss, &c, c.W, dW, LO * LI, 0, TOL, 1, NULL);
    pn_fd_check(t, "db", lin_loss, &c, c.b, db, LO, 0, TOL, 1, NULL);
}

typedef struct {
    pn_real x[40], y[40], w[40];
    int kind;
} act_ctx;
static double act_loss(void *p) {
    act_ctx *c = p;
    if (c->kind == 0)
        pn_relu_forward(c->y, c->x, 40);
    else
        pn_tanh_forward(c->y, c->x, 40);
    return dot(c->y, c->w, 40);
}
static uint64_t act_pattern(void *p) { return pn_sign_hash(1, ((act_ctx *)p)->x, 40); }
PN_TEST_F64(grad, relu_tanh) {
    for (int kind = 0; kind < 2; kind++) {
        act_ctx c;
        c.kind = kind;
        pn_rng r;
        pn_rng_init(&r, 2);
        fill(c.x, 40, &r, -2, 2);
        fill(c.w, 40, &r, -1, 1);
        pn_real dx[40] = {0};
        act_loss(&c);
        if (kind == 0)
            pn_relu_backward(dx, c.w, c.y, 40);
        else
            pn_tanh_backward(dx, c.w, c.y, 40);
        pn_fd_check(t, kind ? "tanh dx" : "relu dx", act_loss, &c, c.x, dx, 40, 0, TOL, 2,
                    act_pattern);
    }
}

enum { GN = 3, GC = 12, GG = 4 };
typedef struct {
    pn_real x[GN * GC], g[GC], b[GC], w[GN * GC], y[GN * GC], xh[GN * GC], rs[GN * GG];
} gn_ctx;
static double gn_loss(void *p) {
    gn_ctx *c = p;
    pn_groupnorm_forward(c->y, c->xh, c->rs, c->x, c->g, c->b, GN, GC, GG, 1e-5);
    return dot(c->y, c->w, GN * GC);
}
PN_TEST_F64(grad, groupnorm) {
    gn_ctx c;
    pn_rng r;
    pn_rng_init(&r, 3);
    fill(c.x, GN * GC, &r, -1, 2);
    fill(c.g, GC, &r, 0.5, 1.5);
    fill(c.b, GC, &r, -1, 1);
    fill(c.w, GN * GC, &r, -1, 1);
    pn_real dx[GN * GC] = {0}, dg[GC] = {0}, db[GC] = {0};
    gn_loss(&c);
    pn_groupnorm_backward(dx, dg, db, c.w, c.xh, c.rs, c.g, GN, GC, GG);
    pn_fd_check(t, "dx", gn_loss, &c, c.x, dx, GN * GC, 0, TOL, 3, NULL);
    pn_fd_check(t, "dgamma", gn_loss, &c, c.g, dg, GC, 0, TOL, 3, NULL);
    pn_fd_check(t, "dbeta", gn_loss, &c, c.b, db, GC, 0, TOL, 3, NULL);
}

/* fused GroupNorm + ReLU + dropout (the decoder's kernel): every coordinate, dropout on */
typedef struct {
    gn_ctx g;
    uint8_t keep[GN * GC];
    pn_real ys[GN * GC];
} gnr_ctx;
static double gnr_loss(void *p) {
    gnr_ctx *c = p;
    pn_rng r;
    pn_rng_init(&r, 41); /* the same mask every time */
    pn_groupnorm_relu_forward(c->g.y, c->g.xh, c->g.rs, c->g.x, c->g.g, c->g.b, c->keep, 0.3, &r,
                              GN, GC, GG, 1e-5);
    return dot(c->g.y, c->g.w, GN * GC);
}
static uint64_t gnr_pattern(void *p) {
    gnr_ctx *c = p;
    for (int i = 0; i < GN * GC; i++) /* the pre-ReLU value's sign */
        c->ys[i] = c->g.g[i % GC] * c->g.xh[i] + c->g.b[i % GC];
    return pn_sign_hash(1, c->ys, GN * GC);
}
PN_TEST_F64(grad, groupnorm_relu_dropout) {
    gnr_ctx c;
    pn_rng r;
    pn_rng_init(&r, 13);
    fill(c.g.x, GN * GC, &r, -1, 2);
    fill(c.g.g, GC, &r, 0.5, 1.5);
    fill(c.g.b, GC, &r, -0.5, 0.5);
    fill(c.g.w, GN * GC, &r, -1, 1);
    pn_real dx[GN * GC], dg[GC] = {0}, db[GC] = {0};
    gnr_loss(&c);
    long kept = 0, pos = 0;
    gnr_pattern(&c);
    for (int i = 0; i < GN * GC; i++) { kept += c.keep[i]; pos += c.ys[i] > 0; }
    CHECK(t, kept > 0 && kept < GN * GC && pos > 0 && pos < GN * GC,
          "kept %ld, positive %ld of %d: the check must see both branches", kept, pos, GN * GC);
    pn_groupnorm_relu_backward(dx, dg, db, c.g.w, c.g.xh, c.g.rs, c.g.g, c.g.b, c.keep, 0.3, GN,
                               GC, GG);
    pn_fd_check(t, "dx", gnr_loss, &c, c.g.x, dx, GN * GC, 0, TOL, 3, gnr_pattern);
    pn_fd_check(t, "dgamma", gnr_loss, &c, c.g.g, dg, GC, 0, TOL, 3, gnr_pattern);
    pn_fd_check(t, "dbeta", gnr_loss, &c, c.g.b, db, GC, 0, TOL, 3, gnr_pattern);
}

/* ---- diffusion and gradient features on random operators --------------------------------------
 */

enum { DV = 10, DC = 3, DK = 5 };
typedef struct {
    pn_nn_ops ops;
    pn_real x[DV * DC], tm[DC], w[DV * DC], y[DV * DC], spec[2 * DK * DC];
} dif_ctx;
static double dif_loss(void *p) {
    dif_ctx *c = p;
    pn_diffusion_forward(c->y, c->spec, c->x, c->tm, &c->ops, DC);
    return dot(c->y, c->w, DV * DC);
}
PN_TEST_F64(grad, diffusion) {
    dif_ctx c;
    CHECK_OK(t, pn_test_random_ops(&c.ops, DV, 8, DK, 3, 4));
    pn_rng r;
    pn_rng_init(&r, 4);
    fill(c.x, DV * DC, &r, -1, 1);
    fill(c.tm, DC, &r, 0.05, 1.0);
    fill(c.w, DV * DC, &r, -1, 1);
    pn_real dx[DV * DC] = {0}, dt[DC] = {0}, scratch[DK * DC];
    dif_loss(&c);
    pn_diffusion_backward(dx, dt, c.w, c.spec, c.tm, &c.ops, DC, scratch);
    pn_fd_check(t, "dx", dif_loss, &c, c.x, dx, DV * DC, 0, TOL, 4, NULL);
    pn_fd_check(t, "dt (diffusion time)", dif_loss, &c, c.tm, dt, DC, 0, TOL, 4, NULL);
    pn_nn_ops_free(&c.ops);
}

enum { FN = 6, FC = 4 };
typedef struct {
    pn_real u[FN * FC], v[FN * FC], Are[FC * FC], Aim[FC * FC], w[FN * FC];
    pn_real g[FN * FC], bre[FN * FC], bim[FN * FC];
    int rot;
} gf_ctx;
static double gf_loss(void *p) {
    gf_ctx *c = p;
    pn_gradfeat_forward(c->g, c->bre, c->bim, c->u, c->v, c->Are, c->rot ? c->Aim : NULL, FN, FC);
    return dot(c->g, c->w, FN * FC);
}
PN_TEST_F64(grad, gradfeat) {
    for (int rot = 1; rot >= 0; rot--) {
        gf_ctx c;
        c.rot = rot;
        pn_rng r;
        pn_rng_init(&r, 5);
        fill(c.u, FN * FC, &r, -1, 1);
        fill(c.v, FN * FC, &r, -1, 1);
        fill(c.Are, FC * FC, &r, -0.7, 0.7);
        fill(c.Aim, FC * FC, &r, -0.7, 0.7);
        fill(c.w, FN * FC, &r, -1, 1);
        pn_real du[FN * FC] = {0}, dv[FN * FC] = {0}, dAre[FC * FC] = {0}, dAim[FC * FC] = {0};
        pn_real scratch[2 * FN * FC];
        gf_loss(&c);
        pn_gradfeat_backward(du, dv, dAre, dAim, c.w, c.g, c.bre, c.bim, c.u, c.v, c.Are,
                             rot ? c.Aim : NULL, FN, FC, scratch);
        pn_fd_check(t, rot ? "du" : "du (no rotations)", gf_loss, &c, c.u, du, FN * FC, 0, TOL, 5,
                    NULL);
        pn_fd_check(t, rot ? "dv" : "dv (no rotations)", gf_loss, &c, c.v, dv, FN * FC, 0, TOL, 5,
                    NULL);
        pn_fd_check(t, rot ? "dA_re" : "dA", gf_loss, &c, c.Are, dAre, FC * FC, 0, TOL, 5, NULL);
        if (rot) pn_fd_check(t, "dA_im", gf_loss, &c, c.Aim, dAim, FC * FC, 0, TOL, 5, NULL);
    }
}

/* ---- MiniMLP with dropout ---------------------------------------------------------------------
 */

enum { MN = 5, M0 = 6, M1 = 7, M2 = 5, M3 = 4 };
typedef struct {
    pn_real x[MN * M0], W0[M1 * M0], b0[M1], W1[M2 * M1], b1[M2], W2[M3 * M2], b2[M3];
    pn_real d0[MN * M1], d1[MN * M2], y[MN * M3], w[MN * M3];
    uint8_t k0[MN * M1], k1[MN * M2];
    pn_mlp_cache cache;
} mlp_ctx;
static const int mlp_dims[4] = {M0, M1, M2, M3};
static double mlp_loss(void *p) {
    mlp_ctx *c = p;
    const pn_real *W[3] = {c->W0, c->W1, c->W2}, *b[3] = {c->b0, c->b1, c->b2};
    pn_rng r;
    pn_rng_init(&r, 77); /* the same dropout mask every time */
    pn_mlp_forward(c->y, &c->cache, c->x, W, b, mlp_dims, 3, MN, 0.5, &r);
    return dot(c->y, c->w, MN * M3);
}
static uint64_t mlp_pattern(void *p) {
    mlp_ctx *c = p;
    return pn_sign_hash(pn_sign_hash(1, c->d0, MN * M1), c->d1, MN * M2); /* relu x keep */
}
PN_TEST_F64(grad, mlp_dropout) {
    mlp_ctx c;
    memset(&c, 0, sizeof c);
    c.cache.drop[0] = c.d0;
    c.cache.keep[0] = c.k0;
    c.cache.drop[1] = c.d1;
    c.cache.keep[1] = c.k1;
    pn_rng r;
    pn_rng_init(&r, 6);
    fill(c.x, MN * M0, &r, -1, 1);
    fill(c.W0, M1 * M0, &r, -0.6, 0.6);
    fill(c.b0, M1, &r, -0.3, 0.3);
    fill(c.W1, M2 * M1, &r, -0.6, 0.6);
    fill(c.b1, M2, &r, -0.3, 0.3);
    fill(c.W2, M3 * M2, &r, -0.6, 0.6);
    fill(c.b2, M3, &r, -0.3, 0.3);
    fill(c.w, MN * M3, &r, -1, 1);
    pn_real dx[MN * M0] = {0}, dW0[M1 * M0] = {0}, db0[M1] = {0}, dW1[M2 * M1] = {0}, db1[M2] = {0},
                    dW2[M3 * M2] = {0}, db2[M3] = {0}, scratch[2 * MN * M1];
    mlp_loss(&c);
    long dropped = 0;
    for (int i = 0; i < MN * M1; i++) dropped += !c.k0[i];
    CHECK(t, dropped > 0 && dropped < MN * M1, "dropout dropped %ld of %d", dropped, MN * M1);
    const pn_real *W[3] = {c.W0, c.W1, c.W2};
    pn_real *dW[3] = {dW0, dW1, dW2}, *db[3] = {db0, db1, db2};
    pn_mlp_backward(dx, dW, db, c.w, &c.cache, c.x, W, mlp_dims, 3, MN, scratch);
    pn_fd_check(t, "dx", mlp_loss, &c, c.x, dx, MN * M0, 0, TOL, 6, mlp_pattern);
    pn_fd_check(t, "dW0", mlp_loss, &c, c.W0, dW0, M1 * M0, 0, TOL, 6, mlp_pattern);
    pn_fd_check(t, "db0", mlp_loss, &c, c.b0, db0, M1, 0, TOL, 6, mlp_pattern);
    pn_fd_check(t, "dW1", mlp_loss, &c, c.W1, dW1, M2 * M1, 0, TOL, 6, mlp_pattern);
    pn_fd_check(t, "db1", mlp_loss, &c, c.b1, db1, M2, 0, TOL, 6, mlp_pattern);
    pn_fd_check(t, "dW2", mlp_loss, &c, c.W2, dW2, M3 * M2, 0, TOL, 6, mlp_pattern);
    pn_fd_check(t, "db2", mlp_loss, &c, c.b2, db2, M3, 0, TOL, 6, mlp_pattern);
}

/* ---- whole DiffusionNet (and hence the block), every output mode, every tensor ----------------
 */

typedef struct {
    pn_diffnet net;
    pn_params P;
    pn_diffnet_ws ws;
    pn_nn_ops ops;
    pn_real *x, *out, *w;
    long nout;
    int train;
} net_ctx;

static double net_loss(void *p) {
    net_ctx *c = p;
    pn_rng r;
    pn_rng_init(&r, 99);
    pn_diffnet_forward(&c->net, c->P.data, &c->ws, c->x, &c->ops, c->train ? &r : NULL, c->out);
    return dot(c->out, c->w, c->nout);
}
static uint64_t net_pattern(void *p) {
    net_ctx *c = p;
    uint64_t h = 1;
    const long vc = (long)c->ops.nv * c->net.cfg.C_width;
    for (int b = 0; b < c->net.cfg.n_block; b++)
        for (int j = 0; j < 2; j++) h = pn_sign_hash(h, c->ws.blk[b].mlp.drop[j], vc);
    return h;
}

/* Vertices of the random operators check_net_keep builds (9: one row tile; more: several tiles,
 * see grad/diffnet_row_tiles), and whether its workspace rebuilds b_re, b_im where it rebuilds
 * x_d, u, v, g. */
static int net_nv = 9, net_rebuild_b = 0;

/* keep_max: the workspace's keep_max_bytes (0: default, the tiny mesh keeps x_d, u, v, g;
 * -1: the backward rebuilds them). */
static void check_net_keep(pn_test_ctx *t, pn_outputs_at at, int rot, int C_in, int train,
                           long keep_max) {
    net_ctx c;
    memset(&c, 0, sizeof c);
    c.train = train;
    c.ws.keep_max_bytes = keep_max;
    c.ws.rebuild_b = net_rebuild_b;
    pn_diffnet_config cf = pn_diffnet_config_default(C_in, 3);
    cf.C_width = 4;
    cf.n_block = 2;
    cf.with_gradient_rotations = rot;
    cf.outputs_at = at;
    cf.spectral_s = 2;
    CHECK_OK(t, pn_test_random_ops(&c.ops, net_nv, 11, 4, 3, 10 + (uint64_t)at));
    CHECK_OK(t, pn_diffnet_init(&c.net, &cf, &c.P, "enc."));
    CHECK_OK(t, pn_params_alloc(&c.P));
    pn_params_init_values(&c.P, 5);
    pn_rng r;
    pn_rng_init(&r, 8);
    for (int b = 0; b < cf.n_block; b++) /* times away from the clamp */
        fill(c.P.data + c.net.blk[b].t, cf.C_width, &r, 0.05, 1.0);
    CHECK_OK(t, pn_diffnet_ws_reserve(&c.ws, &c.net, c.ops.nv, c.ops.nf, c.ops.K));
    CHECK(t, c.ws.keeps == (keep_max >= 0), "workspace keeps = %d with keep_max_bytes %ld",
          c.ws.keeps, keep_max);
    c.nout = pn_diffnet_out_size(&c.net, c.ops.nv, c.ops.nf);
    const long nx = (long)c.ops.nv * C_in;
    c.x = pn_malloc_array((size_t)nx, sizeof *c.x);
    c.out = pn_malloc_array((size_t)c.nout, sizeof *c.out);
    c.w = pn_malloc_array((size_t)c.nout, sizeof *c.w);
    pn_real *dx = pn_calloc((size_t)nx, sizeof *dx);
    fill(c.x, nx, &r, -1, 1);
    fill(c.w, c.nout, &r, -1, 1);
    net_loss(&c);
    pn_params_zero_grad(&c.P);
    pn_diffnet_backward(&c.net, c.P.data, c.P.grad, &c.ws, c.w, &c.ops, dx);
    pn_fd_check(t, "dx", net_loss, &c, c.x, dx, nx, 60, TOL, 11, net_pattern);
    for (int i = 0; i < c.P.n; i++) {
        const pn_param_tensor *pt = &c.P.t[i];
        pn_fd_check(t, pt->name, net_loss, &c, c.P.data + pt->offset, c.P.grad + pt->offset,
                    pt->numel, 60, TOL, 12 + (uint64_t)i, net_pattern);
    }
    pn_free(c.x);
    pn_free(c.out);
    pn_free(c.w);
    pn_free(dx);
    pn_diffnet_ws_free(&c.ws);
    pn_params_free(&c.P);
    pn_nn_ops_free(&c.ops);
}

static void check_net(pn_test_ctx *t, pn_outputs_at at, int rot, int C_in, int train) {
    check_net_keep(t, at, rot, C_in, train, 0);
}

PN_TEST_F64(grad, diffnet_vertices_train) { check_net(t, PN_OUTPUTS_AT_VERTICES, 1, 6, 1); }
/* 40 vertices on 2 OpenMP threads: the block's forward and backward run as two row ranges
 * (32 + 8 rows), and the gradient is checked through both, with dropout, x_d, u, v, g rebuilt. */
PN_TEST_F64(grad, diffnet_row_tiles) {
#ifdef _OPENMP
    const int threads = omp_get_max_threads();
    omp_set_num_threads(2);
#endif
    net_nv = 40;
    check_net_keep(t, PN_OUTPUTS_AT_VERTICES, 1, 6, 1, -1);
    check_net_keep(t, PN_OUTPUTS_AT_SPECTRAL, 1, 3, 1, 0);
    net_rebuild_b = 1; /* b_re, b_im rebuilt on the same two row ranges */
    check_net_keep(t, PN_OUTPUTS_AT_FACES, 1, 6, 1, -1);
    net_rebuild_b = 0;
    net_nv = 9;
#ifdef _OPENMP
    omp_set_num_threads(threads);
#endif
}
PN_TEST_F64(grad, diffnet_vertices_train_rebuilt) {
    check_net_keep(t, PN_OUTPUTS_AT_VERTICES, 1, 6, 1, -1);
}
PN_TEST_F64(grad, diffnet_vertices_train_rebuilt_b) { /* b_re, b_im rebuilt too */
    net_rebuild_b = 1;
    check_net_keep(t, PN_OUTPUTS_AT_VERTICES, 1, 6, 1, -1);
    check_net_keep(t, PN_OUTPUTS_AT_VERTICES, 0, 3, 1, -1); /* without rotations */
    net_rebuild_b = 0;
}
PN_TEST_F64(grad, diffnet_spectral_rebuilt) {
    check_net_keep(t, PN_OUTPUTS_AT_SPECTRAL, 0, 3, 1, -1);
}
PN_TEST_F64(grad, diffnet_faces) { check_net(t, PN_OUTPUTS_AT_FACES, 1, 6, 0); }
PN_TEST_F64(grad, diffnet_global_mean) { check_net(t, PN_OUTPUTS_AT_GLOBAL_MEAN, 1, 3, 1); }
PN_TEST_F64(grad, diffnet_spectral) { check_net(t, PN_OUTPUTS_AT_SPECTRAL, 1, 6, 1); }
PN_TEST_F64(grad, diffnet_no_rotations) { check_net(t, PN_OUTPUTS_AT_VERTICES, 0, 3, 0); }

#endif
