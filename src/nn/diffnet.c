/* src/nn/diffnet.c — DiffusionNet block and network: layout, workspace, forward, backward (the
 * configuration's checkpoint metadata: diffnet_meta.c).
 *
 * Shape legend: nv vertices, nf faces, K eigenpairs, C = C_width, Co = C_out, s = spectral_s,
 * N = n_block.  The math is in diffnet.h; each backward step is commented with the forward line
 * it differentiates.
 */
#include "nn/diffnet.h"
#include "core/simd.h"
#include "nn/act.h"
#include "nn/gemm.h"
#include "nn/diffusion.h"
#include "nn/gradfeat.h"
#include "nn/linear.h"

#ifdef _OPENMP
#include <omp.h>
#endif

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

pn_diffnet_config pn_diffnet_config_default(int C_in, int C_out) {
    pn_diffnet_config c = {0};
    c.C_in = C_in;
    c.C_width = 128;
    c.C_out = C_out;
    c.n_block = 4;
    c.with_gradient_rotations = 1;
    c.dropout_p = 0.5;
    c.outputs_at = PN_OUTPUTS_AT_VERTICES;
    c.spectral_s = 4;
    return c;
}

static pn_status add(pn_params *P, const char *prefix, const char *name, int d0, int d1,
                     pn_param_init init, int fan_in, long *off) {
    char full[256];
    snprintf(full, sizeof full, "%s%s", prefix, name);
    int shape[2] = {d0, d1};
    return pn_params_add(P, full, d1 > 0 ? 2 : 1, shape, init, fan_in, off);
}

/* nn.Linear(in -> out) with bias: weight out x in, bias out, both U(+-1/sqrt(in)). */
static pn_status add_linear(pn_params *P, const char *prefix, const char *name, int in, int out,
                            int bias, long *w, long *b) {
    char nm[200];
    pn_status s;
    snprintf(nm, sizeof nm, "%s.weight", name);
    if ((s = add(P, prefix, nm, out, in, PN_PARAM_INIT_UNIFORM, in, w)) != PN_OK) return s;
    if (!bias) return PN_OK;
    snprintf(nm, sizeof nm, "%s.bias", name);
    return add(P, prefix, nm, out, 0, PN_PARAM_INIT_UNIFORM, in, b);
}

pn_status pn_diffnet_init(pn_diffnet *net, const pn_diffnet_config *cfg, pn_params *P,
                          const char *prefix) {
    pn_status s;
    memset(net, 0, sizeof *net);
    net->cfg = *cfg;
    net->agg_w = net->agg_b = -1;
    if (cfg->C_in < 1 || cfg->C_width < 1 || cfg->C_out < 1)
        return PN_FAIL(PN_ERR_INVALID, "diffusionnet: C_in %d, C_width %d, C_out %d must be >= 1",
                       cfg->C_in, cfg->C_width, cfg->C_out);
    if (cfg->n_block < 1 || cfg->n_block > PN_DIFFNET_MAX_BLOCKS)
        return PN_FAIL(PN_ERR_INVALID, "diffusionnet: n_block %d not in [1, %d]", cfg->n_block,
                       PN_DIFFNET_MAX_BLOCKS);
    if (!(cfg->dropout_p >= 0 && cfg->dropout_p < 1))
        return PN_FAIL(PN_ERR_INVALID, "diffusionnet: dropout %g not in [0, 1)", cfg->dropout_p);
    if (cfg->outputs_at < PN_OUTPUTS_AT_VERTICES || cfg->outputs_at > PN_OUTPUTS_AT_SPECTRAL)
        return PN_FAIL(PN_ERR_INVALID, "diffusionnet: unknown outputs_at %d", (int)cfg->outputs_at);
    if (cfg->outputs_at == PN_OUTPUTS_AT_SPECTRAL && cfg->spectral_s < 1)
        return PN_FAIL(PN_ERR_INVALID, "diffusionnet: spectral_s %d must be >= 1", cfg->spectral_s);
    const int C = cfg->C_width;
    const long before = P->total;
    if (!prefix) prefix = "";
    PN_TRY(add_linear(P, prefix, "first_lin", cfg->C_in, C, 1, &net->first_w, &net->first_b));
    for (int b = 0; b < cfg->n_block; b++) {
        pn_diffnet_block_layout *L = &net->blk[b];
        L->pointwise = cfg->pointwise != 0;
        char nm[128];
        snprintf(nm, sizeof nm, "block_%d.diffusion.diffusion_time", b);
        PN_TRY(add(P, prefix, nm, C, 0, PN_PARAM_INIT_ZEROS, 0, &L->t));
        if (cfg->with_gradient_rotations) {
            snprintf(nm, sizeof nm, "block_%d.gradient_features.A_re", b);
            PN_TRY(add_linear(P, prefix, nm, C, C, 0, &L->Are, NULL));
            snprintf(nm, sizeof nm, "block_%d.gradient_features.A_im", b);
            PN_TRY(add_linear(P, prefix, nm, C, C, 0, &L->Aim, NULL));
        } else {
            snprintf(nm, sizeof nm, "block_%d.gradient_features.A", b);
            PN_TRY(add_linear(P, prefix, nm, C, C, 0, &L->Are, NULL));
            L->Aim = -1;
        }
        const int dims[4] = {3 * C, C, C, C};
        for (int j = 0; j < 3; j++) {
            snprintf(nm, sizeof nm, "block_%d.mlp.miniMLP_mlp_layer_%03d", b, j);
            PN_TRY(add_linear(P, prefix, nm, dims[j], dims[j + 1], 1, &L->W[j], &L->b[j]));
        }
    }
    PN_TRY(add_linear(P, prefix, "last_lin", C, cfg->C_out, 1, &net->last_w, &net->last_b));
    if (cfg->outputs_at == PN_OUTPUTS_AT_SPECTRAL)
        PN_TRY(add_linear(P, prefix, "spectral_agg", cfg->spectral_s * cfg->C_out, cfg->C_out, 1,
                          &net->agg_w, &net->agg_b));
    net->n_params = P->total - before;
    return PN_OK;
fail:
    return s;
}

long pn_diffnet_out_size(const pn_diffnet *net, int nv, int nf) {
    switch (net->cfg.outputs_at) {
    case PN_OUTPUTS_AT_VERTICES:
        return (long)nv * net->cfg.C_out;
    case PN_OUTPUTS_AT_FACES:
        return (long)nf * net->cfg.C_out;
    default:
        return net->cfg.C_out;
    }
}

/* ---- workspace ------------------------------------------------------------------------------ */

/* A block's scratch: 11 nv C values (pn_diffnet_block_backward's layout); the gradient of the
 * block chain (one nv x C buffer, each block backward runs in place on it) follows. */
#define BLOCK_SCRATCH_VC 11

long pn_diffnet_scratch_size(int C, int nv, int K) {
    (void)K;   /* K <= nv: the diffusion's K x C scratch fits in one nv x C buffer */
    return (BLOCK_SCRATCH_VC + 1L) * nv * C;
}

/* The forward's two dropout masks (nv C bytes each) in the scratch, after x_d, u, v, g (which the
 * forward uses; the backward, which reuses that room, no longer needs the masks). */
static uint8_t *scratch_keep(pn_real *scratch, long vc) { return (uint8_t *)(scratch + 4 * vc); }

/* Whether a block on nv vertices keeps x_d, u, v, g under the workspace's bound. */
static int keeps_activations(const pn_diffnet_ws *ws, int C, int nv) {
    const long lim = ws->keep_max_bytes ? ws->keep_max_bytes : PN_DIFFNET_KEEP_MAX_BYTES;
    return lim > 0 && 4.0 * nv * C * sizeof(pn_real) <= (double)lim;
}

/* Assigns the workspace pointers from base (or only counts when base == NULL); returns the number
 * of pn_real used.  keep arrays are counted in *nkeep bytes.  keeps: x_d, u, v, g kept per block
 * (else their pointers are NULL). */
static long ws_layout(pn_diffnet_ws *ws, const pn_diffnet *net, int nv, int nf, int K, int keeps,
                      pn_real *base, uint8_t *kbase, long *nkeep) {
    const int C = net->cfg.C_width, Co = net->cfg.C_out, N = net->cfg.n_block;
    const int s = net->cfg.outputs_at == PN_OUTPUTS_AT_SPECTRAL ? net->cfg.spectral_s : 0;
    const long vc = (long)nv * C;
    long at = 0, kat = 0;
#define TAKE(ptr, count)                                                                           \
    do {                                                                                           \
        if (base) (ptr) = base + at;                                                               \
        at += (count);                                                                             \
    } while (0)
#define TAKEK(ptr, count)                                                                          \
    do {                                                                                           \
        if (kbase) (ptr) = kbase + kat;                                                            \
        kat += (count);                                                                            \
    } while (0)
    TAKE(ws->X, (N + 1) * vc);
    for (int b = 0; b < N; b++) {
        pn_diffnet_block_cache *c = &ws->blk[b];
        TAKE(c->spec, 2L * K * C);
        c->bre = c->bim = NULL;
        if (keeps || !ws->rebuild_b) {
            TAKE(c->bre, vc);
            TAKE(c->bim, vc);
        }
        for (int j = 0; j < 2; j++) TAKE(c->mlp.drop[j], vc); /* masks: re-drawn (mask_rng) */
        c->xd = c->u = c->v = c->g = NULL;
        if (keeps) {
            TAKE(c->xd, vc);
            TAKE(c->u, vc);
            TAKE(c->v, vc);
            TAKE(c->g, vc);
        }
    }
    TAKE(ws->yv, (long)nv * Co);
    const long nfs = s ? (long)nf * Co : 0; /* face outputs: written to out, read from dout */
    TAKE(ws->yf, nfs);
    TAKE(ws->ef, (long)nf * s);
    TAKE(ws->P, (long)s * Co);
    TAKE(ws->dP, (long)s * Co);
    TAKE(ws->dyv, (long)nv * Co);
    TAKE(ws->dyf, nfs);
#undef TAKE
#undef TAKEK
    *nkeep = kat;
    return at;
}

/* Whether a workspace laid out for configuration a fits a network of configuration b. */
static int same_layout(const pn_diffnet_config *a, const pn_diffnet_config *b) {
    return a->C_width == b->C_width && a->C_out == b->C_out && a->n_block == b->n_block &&
           a->outputs_at == b->outputs_at && a->spectral_s == b->spectral_s;
}

/* The scratch a workspace uses (its own or the one it borrows). */
static pn_real *ws_scratch(const pn_diffnet_ws *ws, long need) {
    const pn_diffnet_ws *o = ws->scratch_from ? ws->scratch_from : ws;
    PN_ASSERT(o->scratch && o->scratch_cap >= need);
    return o->scratch;
}

pn_status pn_diffnet_ws_reserve(pn_diffnet_ws *ws, const pn_diffnet *net, int nv, int nf, int K) {
    pn_diffnet_ws *so = ws->scratch_from ? ws->scratch_from : ws;
    const long need = pn_diffnet_scratch_size(net->cfg.C_width, nv, K);
    if (so->scratch_cap < need) {
        pn_free(so->scratch);
        so->scratch_cap = 0;
        if (!(so->scratch = pn_malloc_array((size_t)need, sizeof *so->scratch)))
            return PN_FAIL(PN_ERR_NOMEM, "diffusionnet scratch: %ld values for %d vertices", need,
                           nv);
        so->scratch_cap = need;
    }
    if (ws->arena && same_layout(&ws->cfg, &net->cfg) && nv <= ws->nv_cap && nf <= ws->nf_cap &&
        K <= ws->K_cap && ws->keeps_b == (ws->keeps || !ws->rebuild_b))
        return PN_OK;
    int nvc = nv > ws->nv_cap ? nv : ws->nv_cap;
    int nfc = nf > ws->nf_cap ? nf : ws->nf_cap;
    int Kc = K > ws->K_cap ? K : ws->K_cap;
    pn_free(ws->arena);
    pn_free(ws->keep_arena);
    ws->arena = NULL;
    ws->keep_arena = NULL;
    ws->nv_cap = ws->nf_cap = ws->K_cap = 0;
    const int keeps = keeps_activations(ws, net->cfg.C_width, nvc);
    long nk, n = ws_layout(ws, net, nvc, nfc, Kc, keeps, NULL, NULL, &nk);
    ws->arena = pn_malloc_array((size_t)n + 1, sizeof *ws->arena);
    ws->keep_arena = pn_malloc_array((size_t)nk + 1, 1);
    if (!ws->arena || !ws->keep_arena) {
        pn_diffnet_ws_free(ws);
        return PN_FAIL(PN_ERR_NOMEM, "diffusionnet workspace: %ld values for %d vertices", n, nv);
    }
    ws->nv_cap = nvc;
    ws->nf_cap = nfc;
    ws->K_cap = Kc;
    ws->cfg = net->cfg;
    ws->keeps = keeps;
    ws->keeps_b = keeps || !ws->rebuild_b;
    ws_layout(ws, net, nvc, nfc, Kc, keeps, ws->arena, ws->keep_arena, &nk);
    return PN_OK;
}

void pn_diffnet_ws_free(pn_diffnet_ws *ws) {
    if (!ws) return;
    const long keep_max = ws->keep_max_bytes; /* settings, not allocations: they survive */
    const int rebuild_b = ws->rebuild_b;
    pn_free(ws->arena);
    pn_free(ws->keep_arena);
    pn_free(ws->scratch);
    memset(ws, 0, sizeof *ws);
    ws->keep_max_bytes = keep_max;
    ws->rebuild_b = rebuild_b;
}

/* ---- block ---------------------------------------------------------------------------------- */

/* x_d = Diffusion(x_in) from the saved S' (x_d = Phi S'), u = gradX x_d, v = gradY x_d,
 * g = tanh(u . b_re + v . b_im): what the forward computed, rebuilt from the cache. */
/* The row ranges of a block's row-wise passes: one per OpenMP thread (one inside a parallel
 * region), *rows rows each (a multiple of 16; the last range shorter); returns their count.
 * The forward, its rebuild and the backward use the same ranges, so the rebuild repeats the
 * forward's products exactly. */
static int block_tiles(int nv, int *rows) {
    const int nth = pn_row_range_threads();
    *rows = ((nv + nth - 1) / nth + 15) / 16 * 16;
    return (nv + *rows - 1) / *rows;
}

/* x_d = Diffusion(x_in) from the saved S' (x_d = Phi S'), u = gradX x_d, v = gradY x_d,
 * g = tanh(u . b_re + v . b_im), and b_re, b_im themselves when the cache does not keep them
 * (bre, bim: where to put them, else NULL): what the forward computed, rebuilt from the cache,
 * on the forward's row ranges. */
static void block_rebuild(pn_real *xd, pn_real *u, pn_real *v, pn_real *g, pn_real *rbre,
                          pn_real *rbim, const pn_diffnet_block_cache *c, const pn_real *Are,
                          const pn_real *Aim, const pn_nn_ops *ops, int C) {
    const int nv = ops->nv, K = ops->K;
    pn_nn_gemm(0, 0, nv, C, K, 1, ops->evecs, K, c->spec + (long)K * C, C, 0, xd, C);
    const pn_real *bre = c->bre ? c->bre : rbre, *bim = c->bim ? c->bim : rbim;
    int rows;
    const int ntile = block_tiles(nv, &rows);
#pragma omp parallel for schedule(static) if (ntile > 1)
    for (int q = 0; q < ntile; q++) {
        const int r0 = q * rows, m = nv - r0 < rows ? nv - r0 : rows;
        const long a = (long)r0 * C, e = a + (long)m * C;
        pn_nn_spmm2_rows(&ops->gxy, xd, u, v, C, r0, r0 + m);
        if (!c->bre) { /* b_re, b_im and g as the forward made them */
            pn_gradfeat_forward(g + a, rbre + a, rbim + a, u + a, v + a, Are, Aim, m, C);
            continue;
        }
#pragma omp simd
        for (long i = a; i < e; i++) g[i] = pn_tanh_real(u[i] * bre[i] + v[i] * bim[i]);
    }
}

/* y (n x C) = relu(y + b) * keep / (1 - p), in place (b: C, broadcast over the rows), with the
 * mask keep drawn beforehand (pn_dropout_mask; p = 0 or keep NULL: keep everything). */
PN_SIMD_CLONES
static void bias_relu_dropout(pn_real *y, const pn_real *b, const uint8_t *keep, int n, int C,
                              double p) {
    const pn_real scale = keep && p != 0 ? (pn_real)(1.0 / (1.0 - p)) : 1;
    for (int i = 0; i < n; i++) {
        pn_real *restrict r = y + (long)i * C;
        if (!keep || p == 0) {
#pragma omp simd
            for (int j = 0; j < C; j++) {
                const pn_real t = r[j] + b[j];
                r[j] = t > 0 ? t : 0;
            }
        } else {
            const uint8_t *restrict k = keep + (long)i * C;
#pragma omp simd
            for (int j = 0; j < C; j++) {
                const pn_real t = r[j] + b[j];
                r[j] = k[j] && t > 0 ? t * scale : 0;
            }
        }
    }
}

/* d (n values) = d * keep / (1 - p) * [drop > 0], in place, on the calling thread: back through
 * dropout and ReLU given the dropout output drop (drop > 0 exactly where the ReLU passed and the
 * unit was kept, so the mask itself is not needed: dropped units have drop = 0). */
PN_SIMD_CLONES
static void relu_dropout_backward_rows(pn_real *d, const pn_real *drop, long n, double p) {
    const pn_real scale = (pn_real)(1.0 / (1.0 - p));
#pragma omp simd
    for (long i = 0; i < n; i++) d[i] = drop[i] > 0 ? d[i] * scale : 0;
}

/* The MiniMLP's first layer takes h = [x_in | x_d | g] (nv x 3C); it is never formed:
 * h W0^T = x_in W0a^T + x_d W0b^T + g W0c^T with W0 = [W0a | W0b | W0c] (C x 3C, column blocks
 * of C, leading dimension 3C), and its backward splits the same way. */
void pn_diffnet_block_forward(pn_real *out, pn_diffnet_block_cache *c, const pn_real *x_in,
                              const pn_real *theta, const pn_diffnet_block_layout *L,
                              const pn_nn_ops *ops, int C, double p, pn_rng *rng,
                              pn_real *scratch) {
    const int nv = ops->nv;
    const long vc = (long)nv * C;
    PN_ASSERT(out != x_in);
    /* x_d, u, v, g: in the cache where it keeps them, else transient (scratch; the backward
     * rebuilds them).  Pointwise blocks: x_d = x_in, no u, v, g. */
    pn_real *xd = c->xd ? c->xd : scratch, *u = c->xd ? c->u : scratch + vc,
            *v = c->xd ? c->v : scratch + 2 * vc, *g = c->xd ? c->g : scratch + 3 * vc;
    if (L->pointwise)
        xd = (pn_real *)x_in;   /* read only */
    else
        pn_diffusion_forward(xd, c->spec, x_in, theta + L->t, ops, C); /* x_d */
    c->mlp.p_used = rng ? p : 0;
    pn_real *a0 = c->mlp.drop[0], *a1 = c->mlp.drop[1];
    /* the two dropout masks, drawn in the order the layers use them (one stream) */
    uint8_t *keep0 = NULL, *keep1 = NULL;
    if (c->mlp.p_used > 0) {
        keep0 = scratch_keep(scratch, vc);
        keep1 = keep0 + vc;
        pn_dropout_mask(keep0, vc, p, rng);
        pn_dropout_mask(keep1, vc, p, rng);
    }
    /* the rest is row by row: one range of rows per OpenMP thread, each through the gradient
     * (u, v of its rows from all of x_d), the gradient features and the MiniMLP on its thread
     * (the GEMM library runs one thread inside a parallel region): one fork/join per block */
    int rows;
    const int ntile = block_tiles(nv, &rows);
    const pn_real *Are = theta + L->Are, *Aim = L->Aim >= 0 ? theta + L->Aim : NULL;
    const pn_real *W0 = theta + L->W[0];
    /* b_re, b_im: kept, or transient (scratch slots 5, 6; the backward rebuilds them) */
    pn_real *bre = c->bre ? c->bre : scratch + 5 * vc, *bim = c->bim ? c->bim : scratch + 6 * vc;
#pragma omp parallel for schedule(static) if (ntile > 1)
    for (int q = 0; q < ntile; q++) {
        const long o = (long)q * rows * C;   /* first value of the tile */
        const int m = nv - q * rows < rows ? nv - q * rows : rows;
        /* a0 = x_in W0a^T + x_d W0b^T (+ g W0c^T) */
        pn_nn_gemm(0, 1, m, C, C, 1, x_in + o, C, W0, 3 * C, 0, a0 + o, C);
        pn_nn_gemm(0, 1, m, C, C, 1, xd + o, C, W0 + C, 3 * C, 1, a0 + o, C);
        if (!L->pointwise) {
            pn_nn_spmm2_rows(&ops->gxy, xd, u, v, C, q * rows, q * rows + m); /* u, v */
            pn_gradfeat_forward(g + o, bre + o, bim + o, u + o, v + o, Are, Aim, m, C); /* g */
            pn_nn_gemm(0, 1, m, C, C, 1, g + o, C, W0 + 2 * C, 3 * C, 1, a0 + o, C);
        }
        bias_relu_dropout(a0 + o, theta + L->b[0], keep0 ? keep0 + o : NULL, m, C,
                          c->mlp.p_used);
        pn_nn_gemm(0, 1, m, C, C, 1, a0 + o, C, theta + L->W[1], C, 0, a1 + o, C);
        bias_relu_dropout(a1 + o, theta + L->b[1], keep1 ? keep1 + o : NULL, m, C,
                          c->mlp.p_used);
        pn_nn_gemm(0, 1, m, C, C, 1, a1 + o, C, theta + L->W[2], C, 0, out + o, C);
        const pn_real *restrict b2 = theta + L->b[2];
        for (int i = 0; i < m; i++) { /* + b2 + x_in */
            pn_real *restrict ot = out + o + (long)i * C;
            const pn_real *restrict xt = x_in + o + (long)i * C;
#pragma omp simd
            for (int j = 0; j < C; j++) ot[j] += b2[j] + xt[j];
        }
    }
}

void pn_diffnet_block_backward(pn_real *dx_in, pn_real *dtheta, const pn_real *dout,
                               const pn_diffnet_block_cache *c, const pn_real *x_in,
                               const pn_real *theta, const pn_diffnet_block_layout *L,
                               const pn_nn_ops *ops, int C, pn_real *scratch) {
    const int nv = ops->nv;
    const long vc = (long)nv * C;
    PN_ASSERT(ops->K <= nv);
    /* scratch (BLOCK_SCRATCH_VC = 11 vc), by slot of vc values: 0-3 x_d u v g (rebuilt unless
     * kept); 4 d1, then dg, then the diffusion's K C; 5 d0, then du; 6 dv; 7-8 the gradient
     * features' two products; 9-10 b_re, b_im when rebuilt.  dx_d takes slot 0 once x_d is
     * spent (the kept x_d is not in the scratch: then slot 0 is free all along).  A row's d0
     * turns into its du only after that row's products with d0 are done (same thread, same
     * tile). */
    pn_real *d1 = scratch + 4 * vc, *d0 = scratch + 5 * vc, *dxd = scratch;
    pn_real *dg = d1, *du = d0, *dv = scratch + 6 * vc, *dbre = scratch + 7 * vc,
            *dbim = scratch + 8 * vc, *dtmp = d1;
    const pn_real *Are = theta + L->Are, *Aim = L->Aim >= 0 ? theta + L->Aim : NULL;
    const pn_real *xd, *u = NULL, *v = NULL, *g = NULL, *bre = c->bre, *bim = c->bim;
    if (L->pointwise) {
        xd = x_in;
    } else if (c->xd) { /* kept by the forward */
        xd = c->xd;
        u = c->u;
        v = c->v;
        g = c->g;
    } else {
        pn_real *rxd = scratch, *ru = rxd + vc, *rv = ru + vc, *rg = rv + vc;
        pn_real *rbre = scratch + 9 * vc, *rbim = scratch + 10 * vc;
        block_rebuild(rxd, ru, rv, rg, rbre, rbim, c, Are, Aim, ops, C);
        xd = rxd;
        u = ru;
        v = rv;
        g = rg;
        if (!c->bre) {
            bre = rbre;
            bim = rbim;
        }
    }
    const pn_real *a0 = c->mlp.drop[0], *a1 = c->mlp.drop[1];
    const double p = c->mlp.p_used;
    pn_real *dW0 = dtheta + L->W[0];
    const pn_real *W0 = theta + L->W[0], *W1 = theta + L->W[1], *W2 = theta + L->W[2];
    /* The row-local chain runs as one range of rows per OpenMP thread (as the forward), in two
     * passes around the weight gradients, which sum over all rows (library-threaded GEMMs). */
    int rows;
    const int ntile = block_tiles(nv, &rows);
    /* pass 1: out = a1 W2^T + b2 + x_in, a1 = drop(relu(a0 W1^T + b1)), a0 = drop(relu(...)) */
#pragma omp parallel for schedule(static) if (ntile > 1)
    for (int q = 0; q < ntile; q++) {
        const long o = (long)q * rows * C;
        const int m = nv - q * rows < rows ? nv - q * rows : rows;
        pn_nn_gemm(0, 0, m, C, C, 1, dout + o, C, W2, C, 0, d1 + o, C); /* d a1 = dout W2 */
        relu_dropout_backward_rows(d1 + o, a1 + o, (long)m * C, p);
        pn_nn_gemm(0, 0, m, C, C, 1, d1 + o, C, W1, C, 0, d0 + o, C);   /* d a0 = d1 W1 */
        relu_dropout_backward_rows(d0 + o, a0 + o, (long)m * C, p);
    }
    pn_linear_backward(NULL, dtheta + L->W[2], dtheta + L->b[2], dout, a1, NULL, nv, C, C);
    pn_linear_backward(NULL, dtheta + L->W[1], dtheta + L->b[1], d1, a0, NULL, nv, C, C);
    /* a0 = x_in W0a^T + x_d W0b^T + g W0c^T + b0 */
    pn_linear_backward(NULL, NULL, dtheta + L->b[0], d0, NULL, NULL, nv, C, C);
    pn_nn_gemm(1, 0, C, C, nv, 1, d0, C, x_in, C, 1, dW0, 3 * C);          /* dW0a += d0^T x_in */
    pn_nn_gemm(1, 0, C, C, nv, 1, d0, C, xd, C, 1, dW0 + C, 3 * C);        /* dW0b += d0^T x_d */
    if (!L->pointwise)
        pn_nn_gemm(1, 0, C, C, nv, 1, d0, C, g, C, 1, dW0 + 2 * C, 3 * C); /* dW0c += d0^T g */
    /* pass 2: dx_in, dx_d, dg from d0; then the gradient features' backward (d1, x_d spent) */
#pragma omp parallel for schedule(static) if (ntile > 1)
    for (int q = 0; q < ntile; q++) {
        const long o = (long)q * rows * C;
        const int m = nv - q * rows < rows ? nv - q * rows : rows;
        const long mc = (long)m * C;
        if (dx_in != dout) { /* out += x_in (in place, dx_in already holds dout) */
            pn_real *restrict dx = dx_in + o;
            const pn_real *restrict dy = dout + o;
#pragma omp simd
            for (long k = 0; k < mc; k++) dx[k] += dy[k];
        }
        pn_nn_gemm(0, 0, m, C, C, 1, d0 + o, C, W0, 3 * C, 1, dx_in + o, C); /* dx_in += d0 W0a */
        if (L->pointwise) {                               /* x_d = x_in: dx_in += d0 W0b; g = 0 */
            pn_nn_gemm(0, 0, m, C, C, 1, d0 + o, C, W0 + C, 3 * C, 1, dx_in + o, C);
            continue;
        }
        pn_nn_gemm(0, 0, m, C, C, 1, d0 + o, C, W0 + C, 3 * C, 0, dxd + o, C);   /* dx_d = d0 W0b */
        pn_nn_gemm(0, 0, m, C, C, 1, d0 + o, C, W0 + 2 * C, 3 * C, 0, dg + o, C); /* dg = d0 W0c */
        pn_gradfeat_backward_rows(du + o, dv + o, dbre + o, dbim + o, dg + o, g + o, bre + o,
                                  bim + o, u + o, v + o, Are, Aim, m, C); /* g */
    }
    if (L->pointwise) return;
    pn_gradfeat_backward_weights(dtheta + L->Are, Aim ? dtheta + L->Aim : NULL, dbre, dbim, u, v,
                                 nv, C);
    pn_nn_spmm2_acc(&ops->gxyT, du, dv, dxd, C); /* dx_d += gradX^T du + gradY^T dv */
    pn_diffusion_backward(dx_in, dtheta + L->t, dxd, c->spec, theta + L->t, ops, C, dtmp);
}

/* ---- network -------------------------------------------------------------------------------- */

void pn_diffnet_forward(const pn_diffnet *net, const pn_real *theta, pn_diffnet_ws *ws,
                        const pn_real *x, const pn_nn_ops *ops, pn_rng *rng, pn_real *out) {
    const pn_diffnet_config *cf = &net->cfg;
    const int nv = ops->nv, nf = ops->nf, C = cf->C_width, Co = cf->C_out, N = cf->n_block;
    const long vc = (long)nv * C;
    PN_ASSERT(ws->arena && same_layout(&ws->cfg, cf) && nv <= ws->nv_cap && nf <= ws->nf_cap &&
              ops->K <= ws->K_cap);
    ws->nv = nv;
    ws->nf = nf;
    ws->K = ops->K;
    ws->x_in = x;

    pn_linear_forward(ws->X, x, theta + net->first_w, theta + net->first_b, nv, cf->C_in, C);
    pn_real *scratch = ws_scratch(ws, pn_diffnet_scratch_size(C, nv, ops->K));
    for (int b = 0; b < N; b++)
        pn_diffnet_block_forward(ws->X + (b + 1) * vc, &ws->blk[b], ws->X + b * vc, theta,
                                 &net->blk[b], ops, C, cf->dropout_p, rng, scratch);
    pn_linear_forward(ws->yv, ws->X + N * vc, theta + net->last_w, theta + net->last_b, nv, C, Co);

    switch (cf->outputs_at) {
    case PN_OUTPUTS_AT_VERTICES:
        memcpy(out, ws->yv, (size_t)nv * Co * sizeof *out);
        return;
    case PN_OUTPUTS_AT_GLOBAL_MEAN:
        for (int c = 0; c < Co; c++) {
            double acc = 0;
            for (int v = 0; v < nv; v++) acc += (double)ops->mass[v] * ws->yv[(long)v * Co + c];
            out[c] = (pn_real)(acc / ops->mass_sum); /* sum m y / sum m */
        }
        return;
    case PN_OUTPUTS_AT_FACES:
    case PN_OUTPUTS_AT_SPECTRAL:
        break;
    }
    PN_ASSERT(nf > 0 && ops->F);
    pn_real *yf = cf->outputs_at == PN_OUTPUTS_AT_FACES ? out : ws->yf;
#pragma omp parallel for schedule(static) if ((long)nf * Co > 65536)
    for (int f = 0; f < nf; f++) { /* mean of the 3 corners */
        const pn_real *a = ws->yv + (long)ops->F[3 * f] * Co,
                      *b = ws->yv + (long)ops->F[3 * f + 1] * Co,
                      *c = ws->yv + (long)ops->F[3 * f + 2] * Co;
        for (int k = 0; k < Co; k++) yf[(long)f * Co + k] = (a[k] + b[k] + c[k]) / 3;
    }
    if (cf->outputs_at == PN_OUTPUTS_AT_FACES) return;

    const int s = cf->spectral_s, K = ops->K;
    PN_ASSERT(ops->farea && K >= s);
    const double scale = sqrt(ops->mass_sum); /* e~ = sqrt(sum m) Phi */
    for (int f = 0; f < nf; f++)
        for (int k = 0; k < s; k++) {
            double e = (double)ops->evecs[(long)ops->F[3 * f] * K + k] +
                       ops->evecs[(long)ops->F[3 * f + 1] * K + k] +
                       ops->evecs[(long)ops->F[3 * f + 2] * K + k];
            ws->ef[(long)f * s + k] = (pn_real)(scale * e / 3); /* e^k_t */
        }
    /* p_k = sum A g e^k / Area: s Co double sums (each summed over f in order; the s of them on
     * the OpenMP threads) in the scratch, which is idle after the blocks */
    double *acc = (double *)ws_scratch(ws, pn_diffnet_scratch_size(C, nv, ops->K));
    PN_ASSERT(2L * s * Co <= pn_diffnet_scratch_size(C, nv, ops->K));
    memset(acc, 0, sizeof(double) * (size_t)s * Co);
#pragma omp parallel for schedule(static) if ((long)nf * Co > 65536)
    for (int k = 0; k < s; k++) {   /* each p_k on one thread, its sum over f in order */
        double *ak = acc + (long)k * Co;
        for (int f = 0; f < nf; f++) {
            const pn_real *yr = ws->yf + (long)f * Co;
            const double w = ops->farea[f];
            const pn_real e = ws->ef[(long)f * s + k];
            for (int c = 0; c < Co; c++) ak[c] += w * yr[c] * e;
        }
    }
    for (long i = 0; i < (long)s * Co; i++) ws->P[i] = (pn_real)(acc[i] / ops->area_sum);
    pn_linear_forward(out, ws->P, theta + net->agg_w, theta + net->agg_b, 1, s * Co, Co);
}

void pn_diffnet_backward(const pn_diffnet *net, const pn_real *theta, pn_real *dtheta,
                         pn_diffnet_ws *ws, const pn_real *dout, const pn_nn_ops *ops,
                         pn_real *dx) {
    const pn_diffnet_config *cf = &net->cfg;
    const int nv = ops->nv, nf = ops->nf, C = cf->C_width, Co = cf->C_out, N = cf->n_block;
    const long vc = (long)nv * C;
    PN_ASSERT(ws->nv == nv && ws->nf == nf && ws->K == ops->K);
    pn_real *dyv = ws->dyv;
    switch (cf->outputs_at) {
    case PN_OUTPUTS_AT_VERTICES:
        memcpy(dyv, dout, (size_t)nv * Co * sizeof *dyv);
        break;
    case PN_OUTPUTS_AT_GLOBAL_MEAN:
        for (int v = 0; v < nv; v++) /* out = sum m y / sum m */
            for (int c = 0; c < Co; c++)
                dyv[(long)v * Co + c] = (pn_real)(ops->mass[v] / ops->mass_sum * dout[c]);
        break;
    case PN_OUTPUTS_AT_FACES:
    case PN_OUTPUTS_AT_SPECTRAL: {
        const pn_real *dyf = dout;
        if (cf->outputs_at == PN_OUTPUTS_AT_SPECTRAL) {
            const int s = cf->spectral_s;
            memset(ws->dP, 0, (size_t)s * Co * sizeof *ws->dP);
            pn_linear_backward(ws->dP, dtheta + net->agg_w, dtheta + net->agg_b, dout, ws->P,
                               theta + net->agg_w, 1, s * Co, Co); /* out = Lin(P) */
#pragma omp parallel for schedule(static) if ((long)nf * Co > 65536)
            for (int f = 0; f < nf; f++)                           /* P_kc = sum_f A yf e / Area */
                for (int c = 0; c < Co; c++) {
                    double acc = 0;
                    for (int k = 0; k < s; k++)
                        acc += (double)ws->dP[(long)k * Co + c] * ws->ef[(long)f * s + k];
                    ws->dyf[(long)f * Co + c] = (pn_real)(acc * ops->farea[f] / ops->area_sum);
                }
            dyf = ws->dyf;
        }
        /* yf = mean of corners: each vertex gathers its faces in increasing order (the order a
         * scatter over the faces adds in), vertices on the OpenMP threads */
#pragma omp parallel for schedule(static) if ((long)nv * Co > 65536)
        for (int v = 0; v < nv; v++) {
            pn_real *restrict d = dyv + (long)v * Co;
            for (int c = 0; c < Co; c++) d[c] = 0;
            for (long k = ops->vf_ptr[v]; k < ops->vf_ptr[v + 1]; k++) {
                const pn_real *restrict y = dyf + (long)ops->vf_face[k] * Co;
#pragma omp simd
                for (int c = 0; c < Co; c++) d[c] += y[c] / 3;
            }
        }
        break;
    }
    }
    pn_real *scratch = ws_scratch(ws, pn_diffnet_scratch_size(C, nv, ops->K));
    pn_real *g = scratch + BLOCK_SCRATCH_VC * vc; /* d x_N, then d x_b (in place) */
    memset(g, 0, (size_t)vc * sizeof *g);
    pn_linear_backward(g, dtheta + net->last_w, dtheta + net->last_b, dyv, ws->X + N * vc,
                       theta + net->last_w, nv, C, Co); /* y = last_lin(x_N) */
    for (int b = N - 1; b >= 0; b--) /* x_{b+1} = Block(x_b) */
        pn_diffnet_block_backward(g, dtheta, g, &ws->blk[b], ws->X + b * vc, theta, &net->blk[b],
                                  ops, C, scratch);
    pn_linear_backward(dx, dtheta + net->first_w, dtheta + net->first_b, g, ws->x_in,
                       theta + net->first_w, nv, cf->C_in, C); /* x_0 = first_lin(x) */
}

double pn_diffnet_flops(const pn_diffnet *net, int nv, int nf, int K, long grad_nnz, int backward) {
    const double V = nv, C = net->cfg.C_width, Co = net->cfg.C_out, Kd = K;
    const int N = net->cfg.n_block;
    double first = 2 * V * net->cfg.C_in * C, last = 2 * V * C * Co;
    double spec = N * (4 * V * Kd * C + V * C);
    double spmm = N * 4.0 * (double)grad_nnz * C;
    double gf = N * (8 * V * C * C + 5 * V * C);
    double mlp = N * (10 * V * C * C + 2 * V * C);
    (void)nf;
    if (!backward) return first + spec + spmm + gf + mlp + last;
    return first + spec + spmm + 2 * (gf + mlp + last);
}
