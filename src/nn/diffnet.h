/* src/nn/diffnet.h — the DiffusionNet block and network (docs/design.md §3.4-3.5, §4.3).
 *
 * Block (x_in: nv x C):  x_d = Diffusion(x_in);  u = gradX x_d, v = gradY x_d;
 *   g = GradFeatures(u, v);  h = [x_in | x_d | g] (nv x 3C, in that order);
 *   out = MiniMLP([3C, C, C, C])(h) + x_in.
 * Network (x: nv x C_in):  x0 = first_lin(x);  x_{b+1} = Block_b(x_b);  y = last_lin(x_N)
 *   (nv x C_out), then outputs at
 *     vertices     y                                      nv x C_out
 *     faces        mean of the 3 corners of each face     nf x C_out
 *     global mean  sum_v m_v y_v / sum_v m_v              C_out
 *     spectral     the paper's aggregation: g_t = face output, e^k_t = mean over the corners of
 *                  sqrt(sum_v m_v) Phi_k (k < s, eigenvector signs as the operator bundle fixed
 *                  them), p_k = (1/Area) sum_t A_t g_t e^k_t, P = [p_0 | ... | p_{s-1}] (s C_out),
 *                  z = spectral_agg(P) = P W^T + b, W: C_out x (s C_out)        C_out
 * Parameter names (prefix + ...) mirror the reference modules: first_lin.{weight,bias},
 * block_<i>.diffusion.diffusion_time, block_<i>.gradient_features.A_re.weight / A_im.weight
 * (A.weight without rotations), block_<i>.mlp.miniMLP_mlp_layer_00<j>.{weight,bias},
 * last_lin.{weight,bias}, spectral_agg.{weight,bias} (spectral outputs only; not in the reference).
 * Backward: the forward read in reverse (docs/math.md "DiffusionNet block", "Outputs").
 * Shape legend: nv vertices, nf faces, K eigenpairs, C = C_width, s aggregation eigenvectors.
 */
#ifndef PN_NN_DIFFNET_H
#define PN_NN_DIFFNET_H

#include "core/rng.h"
#include "nn/checkpoint.h"
#include "nn/params.h"
#include "nn/mlp.h"
#include "nn/nnops.h"

typedef enum pn_outputs_at {
    PN_OUTPUTS_AT_VERTICES = 0,
    PN_OUTPUTS_AT_FACES = 1,
    PN_OUTPUTS_AT_GLOBAL_MEAN = 2,
    PN_OUTPUTS_AT_SPECTRAL = 3,
} pn_outputs_at;

typedef struct pn_diffnet_config {
    int C_in;                    /* 3 (xyz) or 6 (xyz + normals) */
    int C_width;                 /* 128 */
    int C_out;                   /* 64 */
    int n_block;                 /* 4 */
    int with_gradient_rotations; /* 1: A_re/A_im; 0: one A */
    double dropout_p;            /* 0.5 (reference); 0 disables dropout */
    pn_outputs_at outputs_at;
    int spectral_s; /* eigenvectors of the aggregation (4); spectral only */
    int pointwise;  /* 1: no spatial operator (the "MLP encoder" ablation): every block takes
                       x_d = x_in and g = 0, so it is a per-vertex residual MLP on [x | x | 0]
                       (the diffusion and gradient tensors stay registered, unused); 0: default */
} pn_diffnet_config;

/* The reference defaults: C_width 128, 4 blocks, rotations on, dropout 0.5, outputs at vertices,
 * s = 4, with the given C_in and C_out. */
pn_diffnet_config pn_diffnet_config_default(int C_in, int C_out);

typedef struct pn_diffnet_block_layout {
    long t;          /* C */
    long Are, Aim;   /* C x C each; Aim = -1 without rotations (Are is then A) */
    long W[3], b[3]; /* MiniMLP [3C, C, C, C] */
    int pointwise;   /* cfg.pointwise: x_d = x_in, g = 0 */
} pn_diffnet_block_layout;

#define PN_DIFFNET_MAX_BLOCKS 16

typedef struct pn_diffnet {
    pn_diffnet_config cfg;
    long first_w, first_b, last_w, last_b; /* offsets into the params */
    long agg_w, agg_b;                     /* -1 unless spectral */
    pn_diffnet_block_layout blk[PN_DIFFNET_MAX_BLOCKS];
    long n_params;
} pn_diffnet;

/* Registers the network's tensors in P under prefix (e.g. "encoder."; "" for none) and fills net.
 * Fails with PN_ERR_INVALID on a bad configuration (message names the field) or PN_ERR_NOMEM;
 * P may then hold part of the network's tensors (free it with pn_params_free). */
pn_status pn_diffnet_init(pn_diffnet *net, const pn_diffnet_config *cfg, pn_params *P,
                          const char *prefix);
/* Number of scalars the network's outputs hold for a mesh (nv x C_out, nf x C_out or C_out). */
long pn_diffnet_out_size(const pn_diffnet *net, int nv, int nf);

/* Saved activations of one block application (pointers into a workspace).  Always kept: the
 * spectral coefficients, the rotated gradients b_re / b_im (four C x C products to rebuild), and
 * the MiniMLP's dropout outputs (not the masks: a unit passed ReLU and dropout exactly where
 * drop > 0).  x_d, u, v, g are kept too when the workspace keeps them (xd != NULL: small meshes,
 * see pn_diffnet_ws.keep_max_bytes); otherwise the backward rebuilds them in its scratch from the
 * spectral coefficients (x_d = Phi S' is one nv x K x C product, u and v two sparse products, g
 * an element-wise tanh) — the same values, bit for bit.  The block input x_in is the network's
 * X[b]; h = [x_in | x_d | g] is never formed: the first MiniMLP layer runs as three products
 * with the column blocks of its weight (docs/perf-log.md "`make bench` after session 5"). */
typedef struct pn_diffnet_block_cache {
    pn_real *spec;          /* 2 x K x C: S = (m Phi)^T x, S' = exp(-lambda t) S */
    pn_real *bre, *bim;     /* nv x C each, or NULL (pn_diffnet_ws.rebuild_b: rebuilt) */
    pn_real *xd, *u, *v, *g; /* nv x C each when kept, else NULL (rebuilt by the backward) */
    pn_mlp_cache mlp;       /* drop[0..1] nv x C (keep unused), p_used */
} pn_diffnet_block_cache;

/* Default bound on the bytes of x_d, u, v, g one block keeps (4 nv C values): 8 MiB, i.e. up to
 * 4096 vertices at C = 128 (mh_hand 800 v: 1.6 MiB a block, mh_body 2000 v: 3.9 MiB; the
 * 7994-vertex body, 15.6 MiB a block, rebuilds them).  Keeping them saves one nv x K x C GEMM,
 * two SpMMs and a tanh per block backward; on the big meshes the memory matters more (the three
 * networks of a step would keep 12 x 15.6 MiB more at 7994 vertices). */
#define PN_DIFFNET_KEEP_MAX_BYTES (8L << 20)

/* Activations and scratch for one forward/backward of one network on one mesh.  Reserve before
 * use; reserving only ever grows it (nothing is allocated per step).
 * Scratch (transient buffers of one block's forward or backward, pn_diffnet_scratch_size values)
 * may be shared: set scratch_from to another workspace before reserving, and this one uses (and
 * grows, at reserve) that one's scratch instead of its own; the owner must outlive it and the two
 * must not run at the same time.  A zeroed workspace owns its scratch. */
typedef struct pn_diffnet_ws {
    pn_diffnet_config cfg; /* configuration it was laid out for (widths, blocks, outputs) */
    long keep_max_bytes;   /* set before reserving: the blocks keep x_d, u, v, g when those take
                              at most this many bytes a block at nv_cap vertices; 0 (a zeroed
                              workspace) = PN_DIFFNET_KEEP_MAX_BYTES, < 0 = never (always rebuilt) */
    int keeps;             /* whether the current layout keeps them (set by reserve) */
    int rebuild_b;         /* set before reserving: 1 = where x_d, u, v, g are rebuilt (keeps
                              0), b_re and b_im are rebuilt too (four C x C products a block in
                              the backward, 2 nv C values a block less kept); 0 = always kept */
    int keeps_b;           /* whether the current layout keeps b_re, b_im (set by reserve) */
    int nv_cap, nf_cap, K_cap;
    int nv, nf, K;       /* sizes of the last forward */
    const pn_real *x_in; /* input of the last forward (borrowed; must outlive the
                            backward, which needs it for dW of first_lin) */
    pn_real *arena;
    uint8_t *keep_arena;
    pn_real *X; /* (n_block + 1) x nv x C: x_0 .. x_N */
    pn_diffnet_block_cache blk[PN_DIFFNET_MAX_BLOCKS];
    pn_real *yv;        /* nv x C_out (last_lin output) */
    pn_real *yf;        /* nf x C_out (spectral outputs only) */
    pn_real *ef;        /* nf x s */
    pn_real *P, *dP;    /* s x C_out */
    pn_real *dyv, *dyf; /* nv x C_out, nf x C_out (dyf: spectral outputs only) */
    pn_real *scratch;   /* owned: pn_diffnet_scratch_size(C, nv_cap, K_cap) values (or NULL) */
    long scratch_cap;
    struct pn_diffnet_ws *scratch_from; /* NULL: own scratch; else borrowed from that one */
} pn_diffnet_ws;

/* Values of scratch a network of width C needs on nv vertices and K <= nv eigenpairs
 * (10 nv C: a block's buffers (9 nv C; the forward's transient dropout mask bytes among them)
 * and the gradient of the block chain). */
long pn_diffnet_scratch_size(int C, int nv, int K);

pn_status pn_diffnet_ws_reserve(pn_diffnet_ws *ws, const pn_diffnet *net, int nv, int nf, int K);
void pn_diffnet_ws_free(pn_diffnet_ws *ws);

/* One block: out (nv x C, overwritten, distinct from x_in) = Block(x_in); theta: the params data
 * (only the block's tensors are read).  rng NULL = eval (no dropout).  scratch:
 * pn_diffnet_scratch_size(C, nv, K) values (x_d, u, v, g unless kept, the two dropout masks).
 * The row-wise part (gradient features, MiniMLP) runs as one range of rows per OpenMP thread. */
void pn_diffnet_block_forward(pn_real *out, pn_diffnet_block_cache *c, const pn_real *x_in,
                              const pn_real *theta, const pn_diffnet_block_layout *L,
                              const pn_nn_ops *ops, int C, double p, pn_rng *rng,
                              pn_real *scratch);
/* Accumulates dx_in (nv x C) and the block's gradients in dtheta; takes x_d, u, v, g from the
 * cache, or recomputes them in the scratch where the cache does not keep them.  dx_in may be
 * dout itself (in place: it then ends as dout + the rest, which is how the network chains its
 * blocks).  scratch: 9 nv C values (K <= nv). */
void pn_diffnet_block_backward(pn_real *dx_in, pn_real *dtheta, const pn_real *dout,
                               const pn_diffnet_block_cache *c, const pn_real *x_in,
                               const pn_real *theta, const pn_diffnet_block_layout *L,
                               const pn_nn_ops *ops, int C, pn_real *scratch);

/* Whole network.  theta: the params data, only read: the diffusion times in it are used as
 * max(t, 1e-8) (the reference clamps them in place at every forward; here the owner of the
 * parameters projects them, model.h pn_model_clamp_diffusion_times).  x: nv x C_in.  out: see
 * pn_diffnet_out_size.  ws reserved for (ops->nv, ops->nf, ops->K) (asserted).  Faces
 * (ops->F) are needed for faces/spectral outputs, ops->farea and K >= s for spectral (asserted). */
void pn_diffnet_forward(const pn_diffnet *net, const pn_real *theta, pn_diffnet_ws *ws,
                        const pn_real *x, const pn_nn_ops *ops, pn_rng *rng, pn_real *out);
/* Accumulates the gradients of all tensors of the network into dtheta (mirrors theta) and, when
 * dx != NULL, into dx (nv x C_in).  dout: like out.  Uses the activations the last forward left
 * in ws (same ops). */
void pn_diffnet_backward(const pn_diffnet *net, const pn_real *theta, pn_real *dtheta,
                         pn_diffnet_ws *ws, const pn_real *dout, const pn_nn_ops *ops, pn_real *dx);

/* The configuration as checkpoint metadata: keys prefix + C_in, C_width, C_out, n_block,
 * with_gradient_rotations (0/1), dropout, outputs_at (vertices | faces | global_mean | spectral),
 * spectral_s (e.g. "encoder.C_width" = "128"). */
pn_status pn_diffnet_config_to_meta(const pn_diffnet_config *cfg, const char *prefix,
                                    pn_ckpt_meta *meta);
/* Reads the keys written by pn_diffnet_config_to_meta; PN_ERR_FORMAT naming the key when one is
 * missing or malformed. */
pn_status pn_diffnet_config_from_meta(pn_diffnet_config *cfg, const char *prefix,
                                      const pn_ckpt_meta *meta);
/* "vertices", "faces", "global_mean", "spectral". */
const char *pn_outputs_at_name(pn_outputs_at at);

/* FLOPs of one forward (backward = 0) or one backward (backward = 1) by docs/design.md §9.1's
 * formulas, with grad_nnz = nnz(gradX) (= nnz(gradY)) on this mesh. */
double pn_diffnet_flops(const pn_diffnet *net, int nv, int nf, int K, long grad_nnz, int backward);

#endif
