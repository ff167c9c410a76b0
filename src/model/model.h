/* src/model/model.h — the PaNDaS model: encoders, feature field, per-face decoder, Poisson solve,
 * losses, and the hand-written backward of all of it (docs/design.md §4–§5 and "Decisions").
 *
 * Forward for a source X (template) and a target Y registered to it:
 *   f  = F(X)                 DiffusionNet "encoder", outputs at faces          nf x l
 *   zX = Enc_D(X), zY = Enc_D(Y)  DiffusionNet "encoder_def", spectral aggregation (paper, default)
 *                             or mass-weighted mean (reference code)           r
 *   z  = zY - zX;  field_t = [f_t, Z_t] with Z_t = z (or any per-face code, inference)   nf x (l+r)
 *   o  = D(field)             per-face MLP: n_dec x [Linear -> GroupNorm(G) -> ReLU], Linear -> 9
 *                             (last layer zero-initialised)                     nf x 9
 *                             (--decoder diffusionnet: a DiffusionNet on X from field averaged at
 *                             the vertices, outputs at faces; model/variants.h)
 *   J  = I + o                (J[f][3i+j], rows = output coordinates; docs/design.md D3 "map")
 *   U  = Poisson(J)           translation-free (centred per component, geom/poisson.h)  nv x 3
 *   Y^ = U + anchor           D4: + centroid of X for full deformations, or the translation that
 *                             best fits weighted vertices to X (partial edits)
 * so an untrained model returns X exactly (up to round-off).
 * Loss (D5): per-vertex MSE on centred shapes, (1/n) sum_v |U_v - (Y_v - mean Y)|^2 (or the
 * reference's per-coordinate mean, 3x smaller), + lambda_n * (1/nf) sum_t (1 - n_Y,t . n_J,t) with
 * n_J,t = normalize((J_t b1_t) x (J_t b2_t)) from the Jacobians before the solve (§5.9),
 * + lambda_a * (1/nf) sum_t |J_t B_t - Q_t|_F^2 (ARAP term, optional; Q_t the closest matrix with
 * orthonormal columns to J_t B_t, B_t = [b1_t b2_t]; model/variants.h).
 * The backward is derived in docs/math.md ("PaNDaS model").
 *
 * Shape legend: nv, nf of the source; l = r = latent; C_in = 3 or 6; B targets per step.
 * Ownership: pn_model owns its parameters; pn_model_mesh borrows its mesh and operators (they must
 * outlive it) and owns its pn_real copies; pn_model_ws owns its buffers (grown, never shrunk).
 */
#ifndef PN_MODEL_MODEL_H
#define PN_MODEL_MODEL_H

#include "core/rng.h"
#include "geom/operators.h"
#include "mesh/mesh.h"
#include "nn/params.h"
#include "nn/diffnet.h"

#define PN_MODEL_MAX_DEC 8

/* Source networks side by side: when a DiffusionNet scratch on the source takes at most this
 * many bytes, Enc_D(X) gets a scratch of its own and a step runs F(X) and Enc_D(X) (forward,
 * and backward) on two threads at once, one network each (mh_hand 3.9 MiB, mh_body 9.8 MiB;
 * the 7994-vertex body, 39 MiB, runs them one after the other, each on all threads). */
#define PN_MODEL_PAIR_SCRATCH_MAX_BYTES (16L << 20)

typedef enum pn_aggregation { PN_AGG_SPECTRAL = 0, PN_AGG_MEAN = 1 } pn_aggregation;
typedef enum pn_loss_kind { PN_LOSS_MSE_VERTEX = 0, PN_LOSS_MSE_COORD = 1 } pn_loss_kind;
/* Ablation variants (src/model/variants.h, docs/model.md "Variants"): the per-face features f of
 * the decoder input — F(X) learned by the DiffusionNet encoder (paper) or fixed geometry of X
 * (face centroid, normal, area: the global-code NJF-style baseline, no learned feature field) —
 * and what the decoder outputs — Jacobians solved by Poisson (paper) or the displacements of each
 * face's 3 corners, averaged at the vertices (no Jacobians, no Poisson) — or which network maps
 * the field to Jacobians: the per-face MLP (paper) or a DiffusionNet on X (the "decoder
 * DiffusionNet" ablation: input [f, Z] averaged at the vertices, outputs at faces). */
typedef enum pn_features_kind { PN_FEATURES_LEARNED = 0, PN_FEATURES_GEOMETRY = 1 } pn_features_kind;
typedef enum pn_decoder_kind {
    PN_DECODER_JACOBIANS = 0,      /* per-face MLP -> Jacobians -> Poisson (paper) */
    PN_DECODER_DISPLACEMENTS = 1,  /* per-face MLP -> corner displacements, no Poisson */
    PN_DECODER_DIFFUSIONNET = 2,   /* DiffusionNet on X -> Jacobians -> Poisson (variants.h) */
} pn_decoder_kind;
/* The encoders F and Enc_D: DiffusionNet (paper) or the same network without its spatial
 * operators — a per-vertex residual MLP (nn/diffnet.h pointwise; the "encoder MLP" ablation). */
typedef enum pn_encoder_kind { PN_ENCODER_DIFFUSIONNET = 0, PN_ENCODER_MLP = 1 } pn_encoder_kind;

typedef struct pn_model_config {
    int            input_normals;  /* 1: xyz + vertex normals (C_in 6, paper); 0: xyz (code) */
    int            width;          /* DiffusionNet C_width (128) */
    int            n_block;        /* DiffusionNet blocks (4) */
    int            k_eig;          /* eigenpairs the operators must have (64) */
    int            latent;         /* l = r (64) */
    pn_aggregation aggregation;    /* spectral (paper) or mean (code) */
    int            spectral_s;     /* eigenvectors of the aggregation (4) */
    int            dec_width;      /* decoder hidden width (128) */
    int            dec_layers;     /* decoder hidden layers (4) */
    int            dec_groups;     /* GroupNorm groups (4) */
    double         dropout;        /* DiffusionNet MiniMLP dropout in training (0.5, reference) */
    double         normal_loss;    /* lambda_n (1e-5); 0 disables */
    pn_loss_kind   loss;
    pn_features_kind features;     /* learned (paper) | geometry (global-code baseline; latent >= 7) */
    pn_decoder_kind  decoder;      /* jacobians (paper) | displacements (needs normal_loss = 0 and
                                    * arap_loss = 0: both act on Jacobians) | diffusionnet
                                    * (dec_width, dec_layers = its width and blocks; no GroupNorm,
                                    * dec_groups unused) */
    double         arap_loss;      /* lambda_a of the ARAP term on the Jacobians (0 = off) */
    pn_encoder_kind  encoder;      /* diffusionnet (paper) | mlp (no spatial operators) */
    int            zero_exact;     /* 1: J = I + D(f, z) - D(f, 0) (the per-face MLP decoder
                                    * only): the zero code is the identity by construction, so
                                    * X -> X returns X and unmasked faces of a partial edit keep
                                    * J = I; 0: J = I + D(f, z) (the paper) */
    double         code_scale;     /* g: the code is z = g (Enc_D(Y) - Enc_D(X)) (1, the paper).
                                    * On sets that move by millimetres (faces) the codes of a
                                    * trained model are 10-100x smaller than on hands, and Adam
                                    * must grow the encoder's weights step by step to reach
                                    * them; g > 1 starts the code at a usable size */
} pn_model_config;

/* The paper's configuration (docs/design.md D2, D5, D6, D10). */
pn_model_config pn_model_config_default(void);
/* The public reference code's configuration: xyz input, mean aggregation, per-coordinate MSE,
 * no normal loss (the Laplacian differs too, which we do not reproduce: docs/design.md §0). */
pn_model_config pn_model_config_reference_code(void);
/* Checks ranges; fails with PN_ERR_INVALID naming the field. */
pn_status pn_model_config_check(const pn_model_config *c);

typedef struct pn_model {
    pn_model_config cfg;
    pn_params       P;
    pn_diffnet      enc;        /* F: "encoder.", outputs at faces, C_out = l */
    pn_diffnet      enc_def;    /* Enc_D: "encoder_def.", spectral / global mean, C_out = r */
    pn_diffnet      dec_net;    /* decoder DiffusionNet "decoder." (cfg.decoder diffusionnet only;
                                   the MLP fields below are then n_lin = 0 and unused) */
    int             n_lin;      /* decoder linear layers = dec_layers + 1 */
    int             dims[PN_MODEL_MAX_DEC + 1];   /* decoder widths: l+r, w, ..., w, 9 */
    long            dec_w[PN_MODEL_MAX_DEC], dec_b[PN_MODEL_MAX_DEC];   /* offsets */
    long            gn_w[PN_MODEL_MAX_DEC], gn_b[PN_MODEL_MAX_DEC];
} pn_model;

/* Registers and initialises every parameter (PyTorch defaults from `seed`, last decoder layer
 * zeroed).  Tensor names: encoder.*, encoder_def.* (diffnet.h), decoder.<3i>.{weight,bias}
 * (Linear), decoder.<3i+1>.{weight,bias} (GroupNorm), decoder.<3n>.{weight,bias} (last Linear),
 * the indices of the reference's nn.Sequential; with the DiffusionNet decoder decoder.first_lin.*,
 * decoder.block_<i>.*, decoder.last_lin.* (last_lin zeroed) instead.  Free with pn_model_free. */
pn_status pn_model_init(pn_model *M, const pn_model_config *cfg, uint64_t seed);
/* pn_model_init, but a configuration of more than max_params parameters is refused
 * (PN_ERR_FORMAT "model: the configuration has N parameters, more than the M allowed") before
 * anything is allocated: a loader bounds what a file's metadata may ask for by the file's size. */
pn_status pn_model_init_at_most(pn_model *M, const pn_model_config *cfg, uint64_t seed,
                                long max_params);
void pn_model_free(pn_model *M);

/* The constraint t >= 1e-8 on the learned diffusion times (nn/diffusion.h), the model's to keep:
 * projects the times of every network (F, Enc_D and the DiffusionNet decoder's) onto it, in
 * place.  pn_model_init and pn_model_load (model_io.h) apply it; whoever changes the parameters
 * (an optimiser step, a rank's copy of another's parameters) calls it after.  The forward passes
 * read max(t, 1e-8) without writing, so encoding and decoding only read the model (several
 * threads may decode with one model at once). */
void pn_model_clamp_diffusion_times(pn_model *M);

/* A mesh prepared for the network: its operators in pn_real and its input features. */
typedef struct pn_model_mesh {
    const pn_mesh      *mesh;   /* borrowed */
    const pn_operators *op;     /* borrowed; op->K >= cfg.k_eig is not required, >= spectral_s is */
    pn_nn_ops           nn;
    pn_real            *x;      /* nv x C_in: xyz (+ vertex normals) */
    int                 C_in;
} pn_model_mesh;

/* Fails with PN_ERR_INVALID when op does not belong to mesh (sizes) or has fewer than spectral_s
 * eigenpairs ("needs at least 4 eigenpairs, the operators have 2"). */
pn_status pn_model_mesh_init(pn_model_mesh *mm, const pn_model *M, const pn_mesh *mesh,
                             const pn_operators *op);
void pn_model_mesh_free(pn_model_mesh *mm);
/* Registered target: flips the target's eigenvectors whose M_X-inner product with the source's
 * is negative (pn_nn_ops_align_signs), so the spectral code compares like with like
 * (docs/design.md §4.3; the diffusion layers do not depend on the signs).  Does nothing when the
 * target is not registered to the source (pn_mesh_registered: another vertex count or another
 * face list; the bundle's own sign rule stands).  Returns the number of
 * flipped vectors. */
int pn_model_mesh_align_signs(pn_model_mesh *tgt, const pn_model_mesh *src);

/* Workspace for one source mesh size; grows as needed.  Zero it before first use.  The decoder
 * keeps, per hidden layer, only the normalised xhat (and rstd): its ReLU output is rebuilt by the
 * backward.  Its first layer is split into the source part P0 = f W0f^T + b0 (once per step) and
 * the code part (one vector per target), see model.c. */
/* Phases of a training step, for profiles (pn_model_ws.tune.phase_on). */
enum {
    PN_PHASE_SOURCE_FWD,   /* step_begin: F(X), Enc_D(X), decoder layer 0 on f */
    PN_PHASE_TARGET_ENC_FWD, /* Enc_D(Y) forward */
    PN_PHASE_DECODER_FWD,  /* decoder forward (layers 1.., J) */
    PN_PHASE_SOLVE_LOSS,   /* Poisson solve, centring, losses */
    PN_PHASE_ADJOINT,      /* adjoint solve */
    PN_PHASE_DECODER_BWD,  /* decoder backward (and layer 0's code part) */
    PN_PHASE_TARGET_ENC_BWD, /* Enc_D(Y) backward */
    PN_PHASE_SOURCE_BWD,   /* step_end: layer 0 on f, Enc_D(X), F(X) backward, finite check */
    PN_MODEL_NPHASE
};
/* Their names, for printing ("source encoders forward", ...). */
extern const char *const pn_model_phase_names[PN_MODEL_NPHASE];

typedef struct pn_model_ws {
    pn_diffnet_ws wsF, wsDX, wsDY;   /* wsDX, wsDY borrow wsF's scratch */
    pn_diffnet_ws wsDec;             /* decoder DiffusionNet (borrows wsF's scratch) */
    pn_real *dec_x, *dec_dx;         /* nv x 2l: its per-vertex input [f, z] and the gradient */
    pn_real *dec_do;                 /* nf x 9: dL/d(its output) */
    double  *dec_vw;                 /* nv: vertex area sums of the source (its input's weights) */
    int      nv_cap, nf_cap;
    pn_real *f, *df;                 /* nf x l */
    pn_real *zX, *zY, *dz, *dzX;     /* r each (zY holds the code z = zY - zX after the forward) */
    pn_real *field;                  /* nf x r: gathered per-face codes (decode) */
    pn_real *P0, *dP0;               /* nf x W: decoder layer 0 on f (+ bias); sum of its grads */
    pn_real *zw;                     /* W: W0z z */
    double  *cs;                     /* W: column sums of d lin0 */
    double  *cs_part;                /* ceil(nf / 256) x W: their partial sums per 256 faces */
    pn_real *xhat[PN_MODEL_MAX_DEC], *rstd[PN_MODEL_MAX_DEC];   /* nf x W, nf x G per hidden */
    /* zero_exact models: the step's zero-code pass D(f, 0) — its activations, its output o0
     * (nf x 9) and dJ0 (nf x 9) = minus the sum over the step's targets of dL/dJ */
    pn_real *xhat0[PN_MODEL_MAX_DEC], *rstd0[PN_MODEL_MAX_DEC], *o0;
    double  *dJ0;
    pn_real *o9;                     /* nf x 9: last linear output */
    pn_real *ga, *gb, *gc;           /* nf x max width: decoder scratch, NULL when it lives in
                                        wsF's DiffusionNet scratch (large enough, idle then) */
    double  *J, *dJ;                 /* nf x 9: decoder Jacobians (active faces) and gradient */
    double  *Jfield;                 /* nf x 9: a decode's full field of Jacobians */
    double  *U, *dU, *Yc;            /* nv x 3 */
    double  *cacc;                   /* 6 nv: per-component sums (centring, anchor) */
    int     *active;                 /* nf: faces a decode runs the decoder on */
    const struct pn_model_mesh *src; /* step in progress: its source (borrowed), B, targets done */
    int      B, done;
    /* pn_model_eval's source cache: f, zX, P0 hold eval-mode encodings of a source whose input
     * (x, eigenvectors, sizes) and parameters equal these copies (any training step clears it) */
    int      eval_valid;
    pn_real *eval_theta, *eval_x, *eval_evecs;
    long     eval_ntheta, eval_nx, eval_nevecs;
    /* The performance knobs of a workspace, in one place (docs/model.md "Performance: how a step
     * runs").  Set by the caller, kept when the workspace grows.  Their bounds are compile-time:
     * PN_MODEL_PAIR_SCRATCH_MAX_BYTES (above: the largest scratch F(X) and Enc_D(X) share when
     * they run side by side) and PN_DIFFNET_KEEP_MAX_BYTES (nn/diffnet.h: the activations a
     * DiffusionNet keeps for its backward instead of rebuilding them). */
    struct pn_model_ws_tuning {
        /* profile: with phase_on set, every step adds each phase's wall-clock seconds to
         * phase_s (the caller zeroes it; pn_model_ws_free does not) */
        int    phase_on;
        double phase_s[PN_MODEL_NPHASE], phase_t;
        /* set before the first step: 1 = F(X) and Enc_D(X) always one after the other (tests
         * and benchmarks of PN_MODEL_PAIR_SCRATCH_MAX_BYTES) */
        int    no_pair;
    } tune;
} pn_model_ws;
void pn_model_ws_free(pn_model_ws *ws);

/* Losses of one step (means over its targets). */
typedef struct pn_model_losses {
    double total, rec, normal;
    double mse_vertex, mse_coord;    /* (1/n) sum |.|^2 and (1/3n) sum |.|^2, centred */
} pn_model_losses;

/* One training step on B targets registered to src: forward, losses, and the backward, which
 * ACCUMULATES the gradient of the mean loss over the B targets into M->P.grad (zero it first).
 * Each target's eigenvector signs should have been aligned (pn_model_mesh_align_signs).  rng:
 * dropout stream (NULL = eval mode: no dropout).  Errors: PN_ERR_NUMERIC for a non-finite loss or
 * gradient (message names the target index), PN_ERR_NOMEM. */
pn_status pn_model_step(pn_model *M, pn_model_ws *ws, const pn_model_mesh *src,
                        const pn_model_mesh *const *tgt, int B, pn_rng *rng,
                        pn_model_losses *loss);
/* The same in three parts, so that targets can be read one at a time (the trainer's loader):
 * begin (source encoders forward), then B calls of target (forward + backward of one target,
 * losses ADDED into *loss as means over B; zero *loss before the first), then end (backward
 * through the source encoders).  Same errors as pn_model_step. */
pn_status pn_model_step_begin(pn_model *M, pn_model_ws *ws, const pn_model_mesh *src, int B,
                              pn_rng *rng);
pn_status pn_model_step_target(pn_model *M, pn_model_ws *ws, const pn_model_mesh *tgt,
                               pn_rng *rng, pn_model_losses *loss);
pn_status pn_model_step_end(pn_model *M, pn_model_ws *ws);
/* Losses of one registered target in eval mode (no dropout, no gradient): what validation and
 * the test metrics use.  The source's encodings are reused from the previous call when the
 * source (its input features and eigenvectors, compared by value) and the parameters (compared
 * by value) are the same, so evaluating many targets of one source runs the source encoders
 * once; a training step on ws invalidates them. */
pn_status pn_model_eval(pn_model *M, pn_model_ws *ws, const pn_model_mesh *src,
                        const pn_model_mesh *tgt, pn_model_losses *loss);

/* The identity baseline y^ = X measured like the model: per-vertex and per-coordinate MSE between
 * X and Y, both centred per connected component of src (mse_vertex, mse_coord; rec = the
 * configured loss; normal = 0). */
void pn_model_identity_losses(const pn_model *M, const pn_model_mesh *src,
                              const pn_model_mesh *tgt, pn_model_losses *loss);

/* ---- inference (eval mode) ------------------------------------------------------------------ */

/* Source encodings, computed once per source and reused by every decode (f: nf x l, zX: r), and
 * the Jacobians of the zero field D(f, 0) (J0: nf x 9): a decode runs the decoder only on the
 * faces whose code is not zero and takes J0 elsewhere, so a partial edit costs in proportion to
 * its mask. */
typedef struct pn_model_source {
    int      nf, l, r, W;
    pn_real *f;
    pn_real *zX;
    double  *J0;
    pn_real *P0;    /* nf x W: the decoder's first layer on f, f W0[:, :l]^T + b0 (cached);
                       NULL with W = 0 for the DiffusionNet decoder */
} pn_model_source;
pn_status pn_model_encode_source(const pn_model *M, pn_model_ws *ws, const pn_model_mesh *src,
                                 pn_model_source *out);
void pn_model_source_free(pn_model_source *s);
/* z (r, written) = Enc_D(tgt) - zX: the code of a target (any connectivity). */
pn_status pn_model_encode_code(const pn_model *M, pn_model_ws *ws, const pn_model_source *s,
                               const pn_model_mesh *tgt, pn_real *z);
/* Decodes the feature field [f_t, Z_t] (Z: nf x r, per-face codes) on the source (the decoder
 * only on faces with a non-zero Z_t; J0 on the others; the DiffusionNet decoder, which is not
 * per-face, runs on every face unless all of Z is zero).
 * V (nv x 3, written) = U + t with the anchor translation t (per connected component) that
 * minimises sum_v w_v |U_v + t - X_v|^2: w = NULL gives the centroid of X (full deformation),
 * a vertex weight (e.g. 1 outside an edited region) keeps that region in place.  J_out (nf x 9,
 * may be NULL) receives the Jacobians. */
pn_status pn_model_decode(const pn_model *M, pn_model_ws *ws, const pn_model_mesh *src,
                          const pn_model_source *s, const pn_real *Z, const double *w, double *V,
                          double *J_out);
/* The two halves of pn_model_decode, for callers that edit the Jacobians before the solve
 * (edit/frame.h):
 * J (nf x 9, written, the caller's; not ws->Jfield) = the decoder's Jacobians of the field Z. */
pn_status pn_model_field_jacobians(const pn_model *M, pn_model_ws *ws, const pn_model_mesh *src,
                                   const pn_model_source *s, const pn_real *Z, double *J);
/* V (nv x 3, written) = Poisson(J) + the anchor translation of w (as pn_model_decode). */
pn_status pn_model_vertices_from_jacobians(const pn_model *M, pn_model_ws *ws,
                                           const pn_model_mesh *src, const double *J,
                                           const double *w, double *V);

#endif
