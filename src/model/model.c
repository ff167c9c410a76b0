/* src/model/model.c — the PaNDaS model's set-up (parameters, the diffusion-time projection,
 * prepared meshes, the workspace), its training forward, losses and hand-written backward
 * (model.h; the configuration: model_config.c, the decoder: model_decoder.c, inference:
 * model_decode.c).
 *
 * Shape legend: nv, nf of the source; l = r = latent; W decoder width; B targets.
 * The backward of pn_model_step is the forward read in reverse; each line names what it
 * differentiates.  Derivations: docs/math.md, "PaNDaS model".
 */
#include "model/model.h"
#include "model/model_impl.h"
#include "core/vec3.h"
#include "model/variants.h"
#include "nn/act.h"
#include "nn/diffusion.h"
#include "nn/gemm.h"
#include "nn/groupnorm.h"
#include "nn/linear.h"

#include <limits.h>
#ifdef _OPENMP
#include <omp.h>
#endif
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

const char *const pn_model_phase_names[PN_MODEL_NPHASE] = {
    "source encoders forward", "Enc_D(Y) forward", "decoder forward", "Poisson solve + losses",
    "adjoint solve", "decoder backward", "Enc_D(Y) backward", "source encoders backward"};

/* Profile: the seconds since the last mark go to phase i (nothing unless ws->tune.phase_on). */
static void phase_mark(pn_model_ws *ws, int i) {
    if (!ws->tune.phase_on) return;
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    const double t = ts.tv_sec + 1e-9 * ts.tv_nsec;
    if (i >= 0) ws->tune.phase_s[i] += t - ws->tune.phase_t;
    ws->tune.phase_t = t;
}

/* Faces per partial column sum of layer 0's gradient (target_pass). */
#define CS_ROWS 256

static pn_status add_tensor(pn_params *P, const char *name, int d0, int d1, pn_param_init init,
                            int fan_in, long *off) {
    int shape[2] = {d0, d1};
    return pn_params_add(P, name, d1 > 0 ? 2 : 1, shape, init, fan_in, off);
}

/* Registers the per-face MLP decoder's tensors (decoder.<3i>.*, decoder.<3i+1>.*) and fills
 * M->n_lin, dims, dec_w/dec_b, gn_w/gn_b from M->cfg. */
static pn_status mlp_decoder_register(pn_model *M) {
    pn_status s;
    const int l = M->cfg.latent;
    M->n_lin = M->cfg.dec_layers + 1;
    M->dims[0] = 2 * l;
    for (int i = 1; i < M->n_lin; i++) M->dims[i] = M->cfg.dec_width;
    M->dims[M->n_lin] = 9;
    char name[64];
#define ADD(...) do { if ((s = add_tensor(__VA_ARGS__)) != PN_OK) return s; } while (0)
    for (int i = 0; i < M->n_lin; i++) {
        int last = i == M->n_lin - 1, in = M->dims[i], out = M->dims[i + 1];
        pn_param_init init = last ? PN_PARAM_INIT_ZEROS : PN_PARAM_INIT_UNIFORM;
        snprintf(name, sizeof name, "decoder.%d.weight", 3 * i);
        ADD(&M->P, name, out, in, init, in, &M->dec_w[i]);
        snprintf(name, sizeof name, "decoder.%d.bias", 3 * i);
        ADD(&M->P, name, out, 0, init, in, &M->dec_b[i]);
        if (last) break;
        snprintf(name, sizeof name, "decoder.%d.weight", 3 * i + 1);
        ADD(&M->P, name, out, 0, PN_PARAM_INIT_ONES, 0, &M->gn_w[i]);
        snprintf(name, sizeof name, "decoder.%d.bias", 3 * i + 1);
        ADD(&M->P, name, out, 0, PN_PARAM_INIT_ZEROS, 0, &M->gn_b[i]);
    }
#undef ADD
    return PN_OK;
}

pn_status pn_model_init(pn_model *M, const pn_model_config *cfg, uint64_t seed) {
    return pn_model_init_at_most(M, cfg, seed, LONG_MAX);
}

pn_status pn_model_init_at_most(pn_model *M, const pn_model_config *cfg, uint64_t seed,
                                long max_params) {
    pn_status s;
    memset(M, 0, sizeof *M);
    if ((s = pn_model_config_check(cfg)) != PN_OK) return s;
    M->cfg = *cfg;
    const int l = cfg->latent, C_in = cfg->input_normals ? 6 : 3;
    pn_diffnet_config e = pn_diffnet_config_default(C_in, l);
    e.C_width = cfg->width;
    e.n_block = cfg->n_block;
    e.dropout_p = cfg->dropout;
    e.pointwise = cfg->encoder == PN_ENCODER_MLP;
    e.outputs_at = PN_OUTPUTS_AT_FACES;
    if (cfg->features == PN_FEATURES_LEARNED)   /* geometry: fixed features, no encoder F */
        PN_TRY(pn_diffnet_init(&M->enc, &e, &M->P, "encoder."));
    e.outputs_at = cfg->aggregation == PN_AGG_SPECTRAL ? PN_OUTPUTS_AT_SPECTRAL
                                                        : PN_OUTPUTS_AT_GLOBAL_MEAN;
    e.spectral_s = cfg->spectral_s;
    PN_TRY(pn_diffnet_init(&M->enc_def, &e, &M->P, "encoder_def."));
    if (cfg->decoder == PN_DECODER_DIFFUSIONNET) {   /* variants.h; no MLP decoder (n_lin = 0) */
        pn_diffnet_config d = pn_variant_decoder_diffnet_config(cfg);
        PN_TRY(pn_diffnet_init(&M->dec_net, &d, &M->P, "decoder."));
    } else {
        PN_TRY(mlp_decoder_register(M));
    }
    if (M->P.total > max_params) {
        s = PN_FAIL(PN_ERR_FORMAT, "model: the configuration has %ld parameters, more than the %ld "
                    "allowed", M->P.total, max_params);
        goto fail;
    }
    PN_TRY(pn_params_alloc(&M->P));
    pn_params_init_values(&M->P, seed);
    if (cfg->decoder == PN_DECODER_DIFFUSIONNET) {   /* zero last layer: J = I, untrained = X */
        const pn_diffnet *d = &M->dec_net;
        memset(M->P.data + d->last_w, 0, (size_t)d->cfg.C_out * d->cfg.C_width * sizeof *M->P.data);
        memset(M->P.data + d->last_b, 0, (size_t)d->cfg.C_out * sizeof *M->P.data);
    }
    pn_model_clamp_diffusion_times(M);
    return PN_OK;
fail:
    pn_model_free(M);
    return s;
}

void pn_model_clamp_diffusion_times(pn_model *M) {
    const pn_diffnet *nets[3] = {&M->enc, &M->enc_def, &M->dec_net};   /* unused ones: 0 blocks */
    for (int k = 0; k < 3; k++)
        for (int b = 0; b < nets[k]->cfg.n_block; b++)
            pn_diffusion_clamp_times(M->P.data + nets[k]->blk[b].t, nets[k]->cfg.C_width);
}

void pn_model_free(pn_model *M) {
    if (!M) return;
    pn_params_free(&M->P);
    memset(M, 0, sizeof *M);
}

/* ---- prepared meshes ------------------------------------------------------------------------ */

pn_status pn_model_mesh_init(pn_model_mesh *mm, const pn_model *M, const pn_mesh *mesh,
                             const pn_operators *op) {
    memset(mm, 0, sizeof *mm);
    if (op->nv != mesh->nv || op->nf != mesh->nf)
        return PN_FAIL(PN_ERR_INVALID, "model: operators of a %d-vertex, %d-face mesh given for a "
                       "%d-vertex, %d-face mesh", op->nv, op->nf, mesh->nv, mesh->nf);
    int need = M->cfg.aggregation == PN_AGG_SPECTRAL ? M->cfg.spectral_s : 1;
    if (op->K < need)
        return PN_FAIL(PN_ERR_INVALID, "model: needs at least %d eigenpairs, the operators have %d",
                       need, op->K);
    pn_status s = pn_nn_ops_init(&mm->nn, op->nv, op->K, op->evals, op->evecs, op->mass,
                                 &op->gradX, &op->gradY, op->nf, mesh->F, op->face_area);
    if (s != PN_OK) return s;
    mm->C_in = M->cfg.input_normals ? 6 : 3;
    mm->x = pn_malloc_array((size_t)mesh->nv * mm->C_in, sizeof *mm->x);
    if (!mm->x) { pn_model_mesh_free(mm); return PN_ERR_NOMEM; }
    for (int v = 0; v < mesh->nv; v++)
        for (int k = 0; k < mm->C_in; k++)
            mm->x[(long)v * mm->C_in + k] =
                (pn_real)(k < 3 ? mesh->V[3 * v + k] : op->vertex_normal[3 * v + k - 3]);
    mm->mesh = mesh;
    mm->op = op;
    return PN_OK;
}

void pn_model_mesh_free(pn_model_mesh *mm) {
    if (!mm) return;
    pn_nn_ops_free(&mm->nn);
    pn_free(mm->x);
    memset(mm, 0, sizeof *mm);
}

int pn_model_mesh_align_signs(pn_model_mesh *tgt, const pn_model_mesh *src) {
    /* registered = the identical face list, not merely the vertex count (a shuffled vertex
     * order would pair unrelated vertices) */
    if (!tgt->mesh || !src->mesh || !pn_mesh_registered(src->mesh, tgt->mesh) ||
        tgt->nn.K > src->nn.K)
        return 0;
    return pn_nn_ops_align_signs(&tgt->nn, &src->nn);
}

/* ---- workspace ------------------------------------------------------------------------------ */

/* Frees the per-mesh arrays and the eval cache (pointers NULL, capacities 0); the networks'
 * workspaces and the settings (ws->tune) and profile stay. */
static void ws_free_arrays(pn_model_ws *ws) {
#define FREE(p) (pn_free(p), (p) = NULL)
    FREE(ws->dec_x); FREE(ws->dec_dx); FREE(ws->dec_do); FREE(ws->dec_vw);
    FREE(ws->f); FREE(ws->df); FREE(ws->zX); FREE(ws->zY); FREE(ws->dz); FREE(ws->dzX);
    FREE(ws->field); FREE(ws->P0); FREE(ws->dP0); FREE(ws->o9); FREE(ws->zw); FREE(ws->cs);
    FREE(ws->cs_part);
    for (int i = 0; i < PN_MODEL_MAX_DEC; i++) { FREE(ws->xhat[i]); FREE(ws->rstd[i]); }
    for (int i = 0; i < PN_MODEL_MAX_DEC; i++) { FREE(ws->xhat0[i]); FREE(ws->rstd0[i]); }
    FREE(ws->o0); FREE(ws->dJ0);
    FREE(ws->ga); FREE(ws->gb); FREE(ws->gc); FREE(ws->J); FREE(ws->dJ); FREE(ws->Jfield);
    FREE(ws->U); FREE(ws->dU); FREE(ws->Yc); FREE(ws->cacc); FREE(ws->active);
    FREE(ws->eval_theta); FREE(ws->eval_x); FREE(ws->eval_evecs);
#undef FREE
    ws->nv_cap = ws->nf_cap = 0;
    ws->eval_valid = 0;
    ws->eval_ntheta = ws->eval_nx = ws->eval_nevecs = 0;
}

void pn_model_ws_free(pn_model_ws *ws) {
    if (!ws) return;
    pn_diffnet_ws_free(&ws->wsF);
    pn_diffnet_ws_free(&ws->wsDX);
    pn_diffnet_ws_free(&ws->wsDY);
    pn_diffnet_ws_free(&ws->wsDec);
    ws_free_arrays(ws);
    memset(ws, 0, sizeof *ws);
}

pn_status pn_model_ws_reserve(pn_model_ws *ws, const pn_model *M, const pn_model_mesh *src) {
    pn_status s;
    const pn_nn_ops *o = &src->nn;
    /* the source networks live through the whole step (the targets' passes run between their
     * forward and backward): above the keep bound they rebuild b_re, b_im too (docs/nn.md
     * "Memory"); the target's Enc_D(Y) runs its backward right after its forward and keeps them */
    ws->wsF.rebuild_b = ws->wsDX.rebuild_b = 1;
    /* the networks run one after the other and share wsF's scratch, except Enc_D(X) beside
     * F(X) on small meshes (source_pair_concurrent) */
    const long pair_bytes =
        pn_diffnet_scratch_size(M->enc_def.cfg.C_width, o->nv, o->K) * (long)sizeof(pn_real);
    ws->wsDX.scratch_from = M->cfg.features == PN_FEATURES_LEARNED && !ws->tune.no_pair &&
                                    pair_bytes <= PN_MODEL_PAIR_SCRATCH_MAX_BYTES
                                ? NULL
                                : &ws->wsF;
    ws->wsDY.scratch_from = &ws->wsF;
    ws->wsDec.scratch_from = &ws->wsF;
    if (M->cfg.features == PN_FEATURES_LEARNED &&   /* geometry: no F (wsDX reserves the scratch) */
        (s = pn_diffnet_ws_reserve(&ws->wsF, &M->enc, o->nv, o->nf, o->K)) != PN_OK) return s;
    if ((s = pn_diffnet_ws_reserve(&ws->wsDX, &M->enc_def, o->nv, o->nf, o->K)) != PN_OK) return s;
    if (M->cfg.decoder == PN_DECODER_DIFFUSIONNET &&
        (s = pn_diffnet_ws_reserve(&ws->wsDec, &M->dec_net, o->nv, o->nf, o->K)) != PN_OK) return s;
    if (ws->f && o->nv <= ws->nv_cap && o->nf <= ws->nf_cap) return PN_OK;
    int nv = o->nv > ws->nv_cap ? o->nv : ws->nv_cap, nf = o->nf > ws->nf_cap ? o->nf : ws->nf_cap;
    ws_free_arrays(ws);   /* (also drops the eval cache) */
    const int l = M->cfg.latent, w = M->cfg.dec_width > 9 ? M->cfg.dec_width : 9;
    const int G = M->cfg.dec_groups, W1 = M->dims[1] > 0 ? M->dims[1] : 1;  /* 0: DiffusionNet */
    const size_t R = sizeof(pn_real), D = sizeof(double);
    int ok = 1;
#define GET(ptr, n, sz) ok &= ((ptr) = pn_malloc_array((size_t)(n), (sz))) != NULL
    GET(ws->f, (long)nf * l, R); GET(ws->df, (long)nf * l, R);
    GET(ws->zX, l, R); GET(ws->zY, l, R); GET(ws->dz, l, R); GET(ws->dzX, l, R);
    GET(ws->field, (long)nf * l, R);
    GET(ws->P0, (long)nf * W1, R); GET(ws->dP0, (long)nf * W1, R); GET(ws->o9, (long)nf * 9, R);
    GET(ws->zw, W1, R); GET(ws->cs, W1, D);
    GET(ws->cs_part, (long)((nf + CS_ROWS - 1) / CS_ROWS) * W1, D);
    for (int i = 0; i < M->n_lin - 1; i++) {
        GET(ws->xhat[i], (long)nf * M->dims[i + 1], R);
        GET(ws->rstd[i], (long)nf * G, R);
        if (M->cfg.zero_exact) {
            GET(ws->xhat0[i], (long)nf * M->dims[i + 1], R);
            GET(ws->rstd0[i], (long)nf * G, R);
        }
    }
    if (M->cfg.zero_exact) { GET(ws->o0, (long)nf * 9, R); GET(ws->dJ0, (long)nf * 9, D); }
    /* the decoder's three nf x w buffers: inside the DiffusionNet scratch when it is large enough
     * (the decoder never runs while a network does), else owned */
    if (3L * nf * w > pn_diffnet_scratch_size(M->cfg.width, nv, o->K)) {
        GET(ws->ga, (long)nf * w, R); GET(ws->gb, (long)nf * w, R); GET(ws->gc, (long)nf * w, R);
    }
    GET(ws->J, (long)nf * 9, D); GET(ws->dJ, (long)nf * 9, D); GET(ws->Jfield, (long)nf * 9, D);
    GET(ws->U, (long)nv * 3, D); GET(ws->dU, (long)nv * 3, D); GET(ws->Yc, (long)nv * 3, D);
    GET(ws->cacc, (long)nv * 6, D);   /* per-component sums: centring (3 ncomp), anchor (8 ncomp) */
    GET(ws->active, nf, sizeof(int));
    GET(ws->dec_x, (long)nv * 2 * l, R); GET(ws->dec_dx, (long)nv * 2 * l, R);
    GET(ws->dec_do, (long)nf * 9, R); GET(ws->dec_vw, nv, D);
#undef GET
    if (!ok) {
        pn_model_ws_free(ws);
        return PN_FAIL(PN_ERR_NOMEM, "model workspace for %d vertices, %d faces", nv, nf);
    }
    ws->nv_cap = nv;
    ws->nf_cap = nf;
    return PN_OK;
}

/* ---- losses --------------------------------------------------------------------------------- */

/* Normal loss (1/nf) sum_t (1 - nY.nJ); adds weight * its gradient to dJ.  Returns the loss. */
static double normal_loss(const pn_operators *op, const int32_t *F, const double *Y,
                          const double *J, double *dJ, double weight, int nf) {
    double sum = 0;
    for (int t = 0; t < nf; t++) {
        const double *Jt = J + 9L * t, *b1 = op->face_basis + 9L * t, *b2 = b1 + 3;
        double a[3], b[3], c[3], e1[3], e2[3], cy[3];
        for (int i = 0; i < 3; i++) {
            a[i] = Jt[3 * i] * b1[0] + Jt[3 * i + 1] * b1[1] + Jt[3 * i + 2] * b1[2];   /* J b1 */
            b[i] = Jt[3 * i] * b2[0] + Jt[3 * i + 1] * b2[1] + Jt[3 * i + 2] * b2[2];   /* J b2 */
        }
        pn_vec3_cross(a, b, c);
        double nc = sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]) + 1e-12;
        const double *ya = Y + 3 * F[3 * t], *yb = Y + 3 * F[3 * t + 1], *yc = Y + 3 * F[3 * t + 2];
        for (int i = 0; i < 3; i++) { e1[i] = yb[i] - ya[i]; e2[i] = yc[i] - ya[i]; }
        pn_vec3_cross(e1, e2, cy);
        double ny = sqrt(cy[0] * cy[0] + cy[1] * cy[1] + cy[2] * cy[2]) + 1e-12;
        double n[3] = {c[0] / nc, c[1] / nc, c[2] / nc}, y[3] = {cy[0] / ny, cy[1] / ny, cy[2] / ny};
        double dot = n[0] * y[0] + n[1] * y[1] + n[2] * y[2];
        sum += 1 - dot;
        if (!dJ) continue;
        /* dL/dc = -(y - (n.y) n) / nc;  dL/da = b x g;  dL/db = g x a;  J b1 = a, J b2 = b */
        double gc[3], da[3], db[3];
        for (int i = 0; i < 3; i++) gc[i] = -(y[i] - dot * n[i]) / nc * weight / nf;
        pn_vec3_cross(b, gc, da);
        pn_vec3_cross(gc, a, db);
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) dJ[9L * t + 3 * i + j] += da[i] * b1[j] + db[i] * b2[j];
    }
    return sum / nf;
}

/* Yc = Y minus the mean of Y over each connected component (the Poisson output is centred the
 * same way).  acc: scratch of 3 x ncomp doubles. */
static void centre_per_component(const pn_poisson *P, const double *Y, double *Yc, double *acc,
                                 int nv) {
    memset(acc, 0, sizeof(double) * 3 * (size_t)P->ncomp);
    for (int v = 0; v < nv; v++)
        for (int k = 0; k < 3; k++) acc[3 * P->comp[v] + k] += Y[3 * v + k];
    for (int v = 0; v < nv; v++)
        for (int k = 0; k < 3; k++)
            Yc[3 * v + k] = Y[3 * v + k] - acc[3 * P->comp[v] + k] / P->comp_size[P->comp[v]];
}

int pn_model_all_finite(const pn_real *x, long n) {
    int bad = 0;
#pragma omp parallel for simd schedule(static) reduction(| : bad) if (n > 65536)
    for (long i = 0; i < n; i++) bad |= !isfinite((double)x[i]);
    return !bad;
}

/* ---- training step -------------------------------------------------------------------------- */

/* Whether F(X) and Enc_D(X) run side by side, one OpenMP thread each: learned features, a
 * scratch of Enc_D(X)'s own (pn_model_ws_reserve: small meshes), two threads and not already inside a
 * parallel region.  Each network then runs on its thread alone (the GEMM library and the
 * loops inside a parallel region run one thread): no fork/join inside the networks. */
static int source_pair_concurrent(const pn_model *M, const pn_model_ws *ws) {
    if (M->cfg.features != PN_FEATURES_LEARNED || ws->wsDX.scratch_from || !ws->wsDX.scratch)
        return 0;
#ifdef _OPENMP
    return omp_get_max_threads() >= 2 && !omp_in_parallel();
#else
    return 0;
#endif
}

pn_status pn_model_step_begin(pn_model *M, pn_model_ws *ws, const pn_model_mesh *src, int B,
                              pn_rng *rng) {
    pn_status s;
    PN_ASSERT(B >= 1);
    if ((s = pn_model_ws_reserve(ws, M, src)) != PN_OK) return s;
    phase_mark(ws, -1);
    ws->eval_valid = 0;
    const int nf = src->nn.nf, l = M->cfg.latent;
    pn_real *th = M->P.data;
    /* the two source networks' dropout streams: keyed from rng in a fixed order, so that side
     * by side or one after the other they draw the same masks */
    pn_rng rF, rD, *pF = NULL, *pD = NULL;
    if (rng) {
        pn_rng_init(&rF, pn_rng_u64(rng));
        pn_rng_init(&rD, pn_rng_u64(rng));
        pF = &rF;
        pD = &rD;
    }
    if (source_pair_concurrent(M, ws)) {
#pragma omp parallel sections num_threads(2)
        {
#pragma omp section
            pn_diffnet_forward(&M->enc, th, &ws->wsF, src->x, &src->nn, pF, ws->f); /* f = F(X) */
#pragma omp section
            pn_diffnet_forward(&M->enc_def, th, &ws->wsDX, src->x, &src->nn, pD, ws->zX); /* zX */
        }
    } else {
        if (M->cfg.features == PN_FEATURES_GEOMETRY) pn_variant_geometry_features(src, ws->f, l);
        else pn_diffnet_forward(&M->enc, th, &ws->wsF, src->x, &src->nn, pF, ws->f); /* f = F(X) */
        pn_diffnet_forward(&M->enc_def, th, &ws->wsDX, src->x, &src->nn, pD, ws->zX); /* zX */
    }
    if (M->cfg.decoder == PN_DECODER_DIFFUSIONNET) {   /* df summed over the targets */
        memset(ws->df, 0, (size_t)nf * l * sizeof *ws->df);
    } else {
        pn_model_decoder_first_source(M, ws->f, nf, ws->P0);              /* P0 = f W0f^T + b0 */
        memset(ws->dP0, 0, (size_t)nf * M->dims[1] * sizeof *ws->dP0);
        if (M->cfg.zero_exact) pn_model_zero_pass_forward(M, ws, nf);       /* o0 = D(f, 0) */
    }
    memset(ws->dzX, 0, (size_t)l * sizeof *ws->dzX);
    ws->src = src;
    ws->B = B;
    ws->done = 0;
    phase_mark(ws, PN_PHASE_SOURCE_FWD);
    return PN_OK;
}

/* Forward of one target and its losses; with backward = 1 also its backward (see step_target). */
static pn_status target_pass(pn_model *M, pn_model_ws *ws, const pn_model_mesh *Y, pn_rng *rng,
                             pn_model_losses *loss, int backward) {
    pn_status s;
    const pn_model_mesh *src = ws->src;
    PN_ASSERT(src && ws->done < ws->B);
    const int nv = src->nn.nv, nf = src->nn.nf, l = M->cfg.latent, B = ws->B, b = ws->done;
    const pn_poisson *P = &src->op->poisson;
    pn_real *th = M->P.data, *g = M->P.grad;
    const double wrec = M->cfg.loss == PN_LOSS_MSE_VERTEX ? 1.0 / nv : 1.0 / (3.0 * nv);
    if (Y->mesh->nv != nv || Y->mesh->nf != nf)
        return PN_FAIL(PN_ERR_INVALID, "target %d: %d vertices and %d faces, the source has %d and "
                       "%d (training targets must be registered to their template)", b,
                       Y->mesh->nv, Y->mesh->nf, nv, nf);
    if ((s = pn_diffnet_ws_reserve(&ws->wsDY, &M->enc_def, Y->nn.nv, Y->nn.nf, Y->nn.K)))
        return s;
    phase_mark(ws, -1);
    pn_diffnet_forward(&M->enc_def, th, &ws->wsDY, Y->x, &Y->nn, rng, ws->zY);      /* zY */
    phase_mark(ws, PN_PHASE_TARGET_ENC_FWD);
    const int W1 = M->dims[1], dnet = M->cfg.decoder == PN_DECODER_DIFFUSIONNET;
    pn_model_code_from_encodings(ws->zY, ws->zX, l, M->cfg.code_scale);         /* zY now holds z */
    if (dnet) {
        pn_model_decoder_diffnet_forward(M, ws, src, ws->f, ws->zY, 0, rng);    /* J = I + D(field) */
    } else {
        pn_model_decoder_first_code(M, ws->zY, ws->zw);                          /* zw = W0z z */
#pragma omp parallel for schedule(static) if ((long)nf * W1 > 65536)
        for (int t = 0; t < nf; t++)                      /* lin0 = P0 + zw (field = [f_t, z]) */
            for (int o = 0; o < W1; o++)
                ws->xhat[0][(long)t * W1 + o] = ws->P0[(long)t * W1 + o] + ws->zw[o];
        pn_model_decoder_forward(M, ws, nf, NULL, NULL, NULL);                   /* J = I + D(field) */
        if (M->cfg.zero_exact)                                   /* J = I + D(f, z) - D(f, 0) */
            for (long k = 0; k < 9L * nf; k++) ws->J[k] -= (double)ws->o0[k];
    }
    phase_mark(ws, PN_PHASE_DECODER_FWD);
    if ((s = pn_variant_solve(M, src, ws->J, ws->U)) != PN_OK) {        /* U = Poisson(J) */
        pn_error_prefix("target %d: ", b);
        return s;
    }
    centre_per_component(P, Y->mesh->V, ws->Yc, ws->cacc, nv);
    double sq = 0;
    for (long k = 0; k < 3L * nv; k++) {
        double d = ws->U[k] - ws->Yc[k];
        sq += d * d;
        ws->dU[k] = 2.0 * d * wrec / B;                                  /* d rec / dU */
    }
    memset(ws->dJ, 0, 9L * nf * sizeof *ws->dJ);
    double ln = 0;
    if (M->cfg.normal_loss > 0)
        ln = normal_loss(src->op, src->mesh->F, Y->mesh->V, ws->J, ws->dJ,
                         M->cfg.normal_loss / B, nf);
    double la = 0;
    if (M->cfg.arap_loss > 0)
        la = pn_variant_arap_term(src->op, ws->J, ws->dJ, M->cfg.arap_loss / B, nf);
    double rec = sq * wrec, total = rec + M->cfg.normal_loss * ln + M->cfg.arap_loss * la;
    if (!isfinite(total)) return PN_FAIL(PN_ERR_NUMERIC, "target %d: non-finite loss (%g)", b, total);
    loss->rec += rec / B;
    loss->normal += ln / B;
    loss->total += total / B;
    loss->mse_vertex += sq / nv / B;
    loss->mse_coord += sq / (3.0 * nv) / B;
    phase_mark(ws, PN_PHASE_SOLVE_LOSS);
    if (!backward) {
        ws->done++;
        return PN_OK;
    }
    if ((s = pn_variant_solve_adjoint(M, src, ws->dU, ws->dJ)) != PN_OK) { /* dJ += adjoint */
        pn_error_prefix("target %d: ", b);
        return s;
    }
    phase_mark(ws, PN_PHASE_ADJOINT);
    if (dnet) {
        pn_model_decoder_diffnet_backward(M, ws, src);                /* d decoder; df += (step_end), dz */
    } else {
        if (M->cfg.zero_exact)   /* the zero-code pass's share: dJ0 -= dJ (step_end) */
            for (long k = 0; k < 9L * nf; k++) ws->dJ0[k] -= ws->dJ[k];
        const pn_real *dlin0 = pn_model_decoder_backward(M, ws, nf);                 /* d decoder */
        /* lin0 = P0 + 1 (W0z z)^T: dP0 += dlin0 (f side, summed over targets, see step_end);
         * cs = column sums; dW0z += cs z^T; dz = W0z^T cs */
        double *csd = ws->cs;
        memset(csd, 0, (size_t)W1 * sizeof *csd);
        /* rows on the OpenMP threads; the column sums in chunks of CS_ROWS faces, one partial
         * sum per chunk, the chunks then added in order (the same bytes at any thread count) */
        const int nch = (nf + CS_ROWS - 1) / CS_ROWS;
        double *part = ws->cs_part;
#pragma omp parallel for schedule(static) if ((long)nf * W1 > 65536)
        for (int ch = 0; ch < nch; ch++) {
            double *restrict pc = part + (long)ch * W1;
            for (int o = 0; o < W1; o++) pc[o] = 0;
            const int t1 = (ch + 1) * CS_ROWS < nf ? (ch + 1) * CS_ROWS : nf;
            for (int t = ch * CS_ROWS; t < t1; t++) {
                const pn_real *restrict d = dlin0 + (long)t * W1;
                pn_real *restrict acc = ws->dP0 + (long)t * W1;
#pragma omp simd
                for (int o = 0; o < W1; o++) {
                    acc[o] += d[o];
                    pc[o] += d[o];
                }
            }
        }
        for (int ch = 0; ch < nch; ch++)
            for (int o = 0; o < W1; o++) csd[o] += part[(long)ch * W1 + o];
        pn_real *gW0 = g + M->dec_w[0];
        const pn_real *W0 = th + M->dec_w[0];
        for (int o = 0; o < W1; o++) {
            for (int c = 0; c < l; c++)
                gW0[(long)o * 2 * l + l + c] += (pn_real)(csd[o] * ws->zY[c]);
        }
        for (int c = 0; c < l; c++) {
            double acc = 0;
            for (int o = 0; o < W1; o++) acc += (double)W0[(long)o * 2 * l + l + c] * csd[o];
            ws->dz[c] = (pn_real)acc;                                       /* z is on every face */
        }
    }
    for (int c = 0; c < l; c++) ws->dz[c] *= (pn_real)M->cfg.code_scale;   /* now d/d Enc_D(Y) */
    for (int c = 0; c < l; c++) ws->dzX[c] -= ws->dz[c];               /* z = g (zY - zX) */
    phase_mark(ws, PN_PHASE_DECODER_BWD);
    pn_diffnet_backward(&M->enc_def, th, g, &ws->wsDY, ws->dz, &Y->nn, NULL);
    phase_mark(ws, PN_PHASE_TARGET_ENC_BWD);
    ws->done++;
    return PN_OK;
}

pn_status pn_model_step_target(pn_model *M, pn_model_ws *ws, const pn_model_mesh *Y, pn_rng *rng,
                               pn_model_losses *loss) {
    return target_pass(M, ws, Y, rng, loss, 1);
}

/* Copies x (n values) into *dst (grown to *cap); returns 0 on NOMEM. */
static int keep_copy(pn_real **dst, long *cap, const pn_real *x, long n) {
    if (*cap != n) {
        pn_free(*dst);
        *cap = 0;
        if (!(*dst = pn_malloc_array((size_t)n + 1, sizeof **dst))) return 0;
        *cap = n;
    }
    memcpy(*dst, x, (size_t)n * sizeof *x);
    return 1;
}

/* Whether ws's eval cache holds the encodings of src under the current parameters. */
static int eval_cache_hit(const pn_model *M, const pn_model_ws *ws, const pn_model_mesh *src) {
    const long nx = (long)src->nn.nv * src->C_in, ne = (long)src->nn.nv * src->nn.K;
    return ws->eval_valid && ws->eval_ntheta == M->P.total && ws->eval_nx == nx &&
           ws->eval_nevecs == ne && ws->nv_cap >= src->nn.nv &&
           !memcmp(ws->eval_x, src->x, (size_t)nx * sizeof *src->x) &&
           !memcmp(ws->eval_evecs, src->nn.evecs, (size_t)ne * sizeof *src->nn.evecs) &&
           !memcmp(ws->eval_theta, M->P.data, (size_t)M->P.total * sizeof *M->P.data);
}

pn_status pn_model_eval(pn_model *M, pn_model_ws *ws, const pn_model_mesh *src,
                        const pn_model_mesh *tgt, pn_model_losses *loss) {
    pn_status s;
    memset(loss, 0, sizeof *loss);
    if (eval_cache_hit(M, ws, src)) {   /* f, zX, P0 of this source are in ws */
        ws->src = src;
        ws->B = 1;
        ws->done = 0;
    } else {
        if ((s = pn_model_step_begin(M, ws, src, 1, NULL)) != PN_OK) return s;
        /* begin cleared the cache: the parameters and the source these encodings come from */
        ws->eval_valid =
            keep_copy(&ws->eval_theta, &ws->eval_ntheta, M->P.data, M->P.total) &&
            keep_copy(&ws->eval_x, &ws->eval_nx, src->x, (long)src->nn.nv * src->C_in) &&
            keep_copy(&ws->eval_evecs, &ws->eval_nevecs, src->nn.evecs,
                      (long)src->nn.nv * src->nn.K);
    }
    s = target_pass(M, ws, tgt, NULL, loss, 0);
    ws->src = NULL;
    return s;
}

pn_status pn_model_step_end(pn_model *M, pn_model_ws *ws) {
    const pn_model_mesh *src = ws->src;
    PN_ASSERT(src && ws->done == ws->B);
    pn_real *th = M->P.data, *g = M->P.grad;
    const int nf = src->nn.nf, l = M->cfg.latent, W1 = M->dims[1];
    phase_mark(ws, -1);
    if (M->cfg.decoder != PN_DECODER_DIFFUSIONNET) {   /* (DiffusionNet: df summed already) */
        if (M->cfg.zero_exact) pn_model_zero_pass_backward(M, ws, nf);   /* dP0 += its d lin0 */
        /* P0 = f W0f^T + b0 with dP0 = sum over the targets of d lin0 */
        pn_nn_gemm(1, 0, W1, l, nf, 1, ws->dP0, W1, ws->f, l, 1, g + M->dec_w[0], 2 * l); /* dW0f */
        pn_linear_backward(NULL, NULL, g + M->dec_b[0], ws->dP0, NULL, NULL, nf, l, W1);   /* db0 */
        pn_nn_gemm(0, 0, nf, l, W1, 1, ws->dP0, W1, th + M->dec_w[0], 2 * l, 0, ws->df, l); /* df */
    }
    if (source_pair_concurrent(M, ws)) { /* disjoint parameters: no shared gradient */
#pragma omp parallel sections num_threads(2)
        {
#pragma omp section
            pn_diffnet_backward(&M->enc_def, th, g, &ws->wsDX, ws->dzX, &src->nn, NULL);
#pragma omp section
            pn_diffnet_backward(&M->enc, th, g, &ws->wsF, ws->df, &src->nn, NULL);
        }
    } else {
        pn_diffnet_backward(&M->enc_def, th, g, &ws->wsDX, ws->dzX, &src->nn, NULL);
        if (M->cfg.features == PN_FEATURES_LEARNED)
            pn_diffnet_backward(&M->enc, th, g, &ws->wsF, ws->df, &src->nn, NULL);
    }
    ws->src = NULL;
    const int finite = pn_model_all_finite(g, M->P.total);
    phase_mark(ws, PN_PHASE_SOURCE_BWD);
    if (!finite) return PN_FAIL(PN_ERR_NUMERIC, "non-finite gradient");
    return PN_OK;
}

pn_status pn_model_step(pn_model *M, pn_model_ws *ws, const pn_model_mesh *src,
                        const pn_model_mesh *const *tgt, int B, pn_rng *rng,
                        pn_model_losses *loss) {
    pn_status s;
    memset(loss, 0, sizeof *loss);
    if ((s = pn_model_step_begin(M, ws, src, B, rng)) != PN_OK) return s;
    for (int b = 0; b < B; b++)
        if ((s = pn_model_step_target(M, ws, tgt[b], rng, loss)) != PN_OK) { ws->src = NULL; return s; }
    return pn_model_step_end(M, ws);
}

void pn_model_identity_losses(const pn_model *M, const pn_model_mesh *src,
                              const pn_model_mesh *tgt, pn_model_losses *loss) {
    const pn_poisson *P = &src->op->poisson;
    const int nv = src->mesh->nv, nc = P->ncomp;
    double sq = 0;
    memset(loss, 0, sizeof *loss);
    for (int c = 0; c < nc; c++) {   /* per component: sum |(x - mean x) - (y - mean y)|^2 */
        double mx[3] = {0, 0, 0}, sxy = 0;
        int n = 0;
        for (int v = 0; v < nv; v++) {
            if (P->comp[v] != c) continue;
            for (int k = 0; k < 3; k++) {
                double d = src->mesh->V[3 * v + k] - tgt->mesh->V[3 * v + k];
                mx[k] += d;
                sxy += d * d;
            }
            n++;
        }
        /* sum |d - mean d|^2 = sum |d|^2 - n |mean d|^2 */
        sq += sxy - (mx[0] * mx[0] + mx[1] * mx[1] + mx[2] * mx[2]) / (n ? n : 1);
    }
    loss->mse_vertex = sq / nv;
    loss->mse_coord = sq / (3.0 * nv);
    loss->rec = loss->total = M->cfg.loss == PN_LOSS_MSE_VERTEX ? loss->mse_vertex : loss->mse_coord;
}

