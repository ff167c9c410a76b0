/* tests/test_model.c — the PaNDaS model: identity at initialisation, eigenvector sign alignment,
 * the whole-model gradient check (double build), zero loss for Y = X, the diffusion-time bound
 * kept by the model (decoding only reads it). */
#include "test_util.h"
#include "core/rng.h"
#include "geom/operators.h"
#include "geom/primitives.h"
#include "model/model.h"
#include "model/model_io.h"

#ifdef _OPENMP
#include <omp.h>
#endif
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Icosphere of `levels` subdivisions (src/geom/primitives.h), squashed to semi-axes 1, 0.8 and
 * `squash` (so the eigenvalues are not degenerate). */
static pn_status make_sphere(pn_mesh *m, int levels, double squash) {
    pn_status s = pn_icosphere(m, levels, 1.0);
    if (s != PN_OK) return s;
    for (int v = 0; v < m->nv; v++) {
        m->V[3 * v + 1] *= 0.8;
        m->V[3 * v + 2] *= squash;
    }
    return PN_OK;
}

/* A smooth non-rigid deformation: bend around z, twist, scale. */
static void deform(const pn_mesh *X, pn_mesh *Y, double amount) {
    for (int v = 0; v < X->nv; v++) {
        const double *p = X->V + 3 * v;
        double a = amount * p[1];
        Y->V[3 * v] = cos(a) * p[0] - sin(a) * p[2] + 0.1 * amount * p[1] * p[1];
        Y->V[3 * v + 1] = (1 + 0.2 * amount) * p[1];
        Y->V[3 * v + 2] = sin(a) * p[0] + cos(a) * p[2];
    }
}

static pn_model_config tiny_config(void) {
    pn_model_config c = pn_model_config_default();
    c.width = 4;
    c.n_block = 1;
    c.k_eig = 6;
    c.latent = 4;
    c.spectral_s = 2;
    c.dec_width = 8;
    c.dec_layers = 2;
    c.dec_groups = 2;
    c.dropout = 0;
    return c;
}

typedef struct {
    pn_mesh X, Y[2];
    pn_operators oX, oY[2];
    pn_model_mesh mX, mY[2];
} fixture;

static pn_status fixture_init(fixture *fx, const pn_model *M, int levels, int K) {
    pn_status s;
    memset(fx, 0, sizeof *fx);
    pn_operators_opts o;
    pn_operators_opts_default(&o);
    o.K = K;
    PN_TRY(make_sphere(&fx->X, levels, 0.6));
    PN_TRY(pn_operators_init(&fx->oX, &fx->X, &o));
    PN_TRY(pn_model_mesh_init(&fx->mX, M, &fx->X, &fx->oX));
    for (int b = 0; b < 2; b++) {
        PN_TRY(pn_mesh_copy(&fx->Y[b], &fx->X));
        deform(&fx->X, &fx->Y[b], 0.3 + 0.4 * b);
        PN_TRY(pn_operators_init(&fx->oY[b], &fx->Y[b], &o));
        PN_TRY(pn_model_mesh_init(&fx->mY[b], M, &fx->Y[b], &fx->oY[b]));
        pn_model_mesh_align_signs(&fx->mY[b], &fx->mX);
    }
    return PN_OK;
fail:
    return s;
}

static void fixture_free(fixture *fx) {
    pn_model_mesh_free(&fx->mX);
    pn_operators_free(&fx->oX);
    pn_mesh_free(&fx->X);
    for (int b = 0; b < 2; b++) {
        pn_model_mesh_free(&fx->mY[b]);
        pn_operators_free(&fx->oY[b]);
        pn_mesh_free(&fx->Y[b]);
    }
}

PN_TEST(model, untrained_returns_source_exactly) {
    pn_model M;
    pn_model_config c = tiny_config();
    c.dropout = 0.5;
    CHECK_OK(t, pn_model_init(&M, &c, 1));
    fixture fx;
    CHECK_OK(t, fixture_init(&fx, &M, 2, 8));
    pn_model_ws ws = {0};
    pn_model_source src;
    CHECK_OK(t, pn_model_encode_source(&M, &ws, &fx.mX, &src));
    pn_real z[4];
    CHECK_OK(t, pn_model_encode_code(&M, &ws, &src, &fx.mY[1], z));
    CHECK(t, fabs(z[0]) + fabs(z[1]) > 0, "a deformed target has a non-zero code");
    pn_real *Z = pn_malloc_array((size_t)fx.X.nf * 4, sizeof *Z);
    double *V = pn_malloc_array((size_t)fx.X.nv * 3, sizeof *V);
    for (int f = 0; f < fx.X.nf; f++) memcpy(Z + 4 * f, z, sizeof z);
    CHECK_OK(t, pn_model_decode(&M, &ws, &fx.mX, &src, Z, NULL, V, NULL));
    double scale = 0, err = 0;
    for (long k = 0; k < 3L * fx.X.nv; k++) {
        err = fmax(err, fabs(V[k] - fx.X.V[k]));
        scale = fmax(scale, fabs(fx.X.V[k]));
    }
    pn_test_note_error(t, "max |decode - X| / max |X|", err / scale);
    CHECK(t, err <= 1e-9 * scale, "untrained decode differs from X by %.3e (relative)", err / scale);
    /* anchoring on a vertex subset also returns X (J = I: the map is a translation of X) */
    double *w = pn_calloc((size_t)fx.X.nv, sizeof *w);
    for (int v = 0; v < 10; v++) w[v] = 1;
    CHECK_OK(t, pn_model_decode(&M, &ws, &fx.mX, &src, Z, w, V, NULL));
    err = 0;
    for (long k = 0; k < 3L * fx.X.nv; k++) err = fmax(err, fabs(V[k] - fx.X.V[k]));
    CHECK(t, err <= 1e-9 * scale, "anchored untrained decode differs by %.3e", err / scale);
    /* a training step on Y = X (eval mode) has zero loss at initialisation */
    const pn_model_mesh *tg[1] = {&fx.mX};
    pn_model_losses L;
    pn_params_zero_grad(&M.P);
    CHECK_OK(t, pn_model_step(&M, &ws, &fx.mX, tg, 1, NULL, &L));
    /* normal loss: 1 - n.n with the 1e-12 guards on norms of ~1e-3: round-off ~1e-9 at most */
    CHECK(t, L.rec < 1e-24 && L.normal < 1e-9, "Y = X: loss %.3e rec, %.3e normal", L.rec, L.normal);
    pn_free(w);
    pn_free(Z);
    pn_free(V);
    pn_model_source_free(&src);
    pn_model_ws_free(&ws);
    fixture_free(&fx);
    pn_model_free(&M);
}

PN_TEST(model, eigenvector_signs_aligned_to_source) {
    pn_model M;
    pn_model_config c = tiny_config();
    CHECK_OK(t, pn_model_init(&M, &c, 2));
    fixture fx;
    CHECK_OK(t, fixture_init(&fx, &M, 1, 6));
    pn_model_ws ws = {0};
    pn_model_source src;
    CHECK_OK(t, pn_model_encode_source(&M, &ws, &fx.mX, &src));
    pn_real z0[4], z1[4];
    CHECK_OK(t, pn_model_encode_code(&M, &ws, &src, &fx.mY[0], z0));
    /* flip eigenvector 1 of the target's copy: the code changes; re-aligning restores it */
    const int K = fx.mY[0].nn.K;
    for (int v = 0; v < fx.X.nv; v++) {
        fx.mY[0].nn.evecs[(long)v * K + 1] *= -1;
        fx.mY[0].nn.evecs_m[(long)v * K + 1] *= -1;
    }
    pn_operators *oy = &fx.oY[0];
    for (int v = 0; v < fx.X.nv; v++) oy->evecs[(long)v * oy->K + 1] *= -1;
    CHECK_OK(t, pn_model_encode_code(&M, &ws, &src, &fx.mY[0], z1));
    double d = 0;
    for (int k = 0; k < 4; k++) d += fabs((double)z0[k] - z1[k]);
    CHECK(t, d > 1e-6, "the spectral code depends on the sign (difference %g)", d);
    int flipped = pn_model_mesh_align_signs(&fx.mY[0], &fx.mX);
    CHECK(t, flipped == 1, "one vector flipped back (got %d)", flipped);
    CHECK_OK(t, pn_model_encode_code(&M, &ws, &src, &fx.mY[0], z1));
    d = 0;
    for (int k = 0; k < 4; k++) d += fabs((double)z0[k] - z1[k]);
    CHECK(t, d < 1e-5, "re-aligned code equals the original (difference %g)", d);
    pn_model_source_free(&src);
    pn_model_ws_free(&ws);
    fixture_free(&fx);
    pn_model_free(&M);
}

#if PN_REAL_IS_DOUBLE
static double step_loss(pn_model *M, pn_model_ws *ws, fixture *fx) {
    const pn_model_mesh *tg[2] = {&fx->mY[0], &fx->mY[1]};
    pn_model_losses L;
    pn_params_zero_grad(&M->P);
    if (pn_model_step(M, ws, &fx->mX, tg, 2, NULL, &L) != PN_OK) return NAN;
    return L.total;
}

static void gradient_check_config(pn_test_ctx *t, const pn_model_config *cfg) {
    pn_model M;
    pn_model_config c = *cfg;
    CHECK_OK(t, pn_model_init(&M, &c, 3));
    /* move away from the special initial point: random last layer, positive diffusion times */
    pn_rng r;
    pn_rng_init(&r, 99);
    for (int i = 0; i < M.P.n; i++) {
        const pn_param_tensor *T = &M.P.t[i];
        pn_real *x = M.P.data + T->offset;
        if (strstr(T->name, "diffusion_time"))
            for (long k = 0; k < T->numel; k++) x[k] = 0.05 + 0.1 * pn_rng_uniform(&r);
        else if (!strncmp(T->name, "decoder.", 8) || strstr(T->name, "bias"))
            for (long k = 0; k < T->numel; k++) x[k] += 0.2 * (pn_rng_uniform(&r) - 0.5);
        /* the exact zero code's Jacobians move with z only: codes of order 10 (not the
         * initialisation's 1e-2), so that the gradient stands well above the round-off of the
         * loss's parameter-independent part in a central difference */
        if (c.zero_exact && !strncmp(T->name, "encoder_def.last_lin.", 21))   /* (a code gain */
            for (long k = 0; k < T->numel; k++) x[k] *= 300 / c.code_scale;   /* keeps z ~ 10) */
        if (c.zero_exact && T->offset == M.dec_w[M.n_lin - 1])   /* the last layer: J - I ~ 0.1 */
            for (long k = 0; k < T->numel; k++) x[k] *= 10;
    }
    fixture fx;
    CHECK_OK(t, fixture_init(&fx, &M, 1, 6));
    pn_model_ws ws = {0};
    double L0 = step_loss(&M, &ws, &fx);
    CHECK(t, isfinite(L0), "loss %g", L0);
    /* Keep every decoder ReLU input at least 1e-3 away from its kink (STYLE §6: a central
     * difference across a kink measures nothing): re-draw the GroupNorm shift of a channel whose
     * pre-activations come too close, deterministically, then recompute. */
    for (int round = 0; round < 40; round++) {
        int moved = 0;
        /* every target's activations (a one-target step each), and the zero-code pass's */
        for (int b = 0; b < 2 && !moved; b++) {
            const pn_model_mesh *one[1] = {&fx.mY[b]};
            pn_model_losses Lb;
            pn_params_zero_grad(&M.P);
            if (pn_model_step(&M, &ws, &fx.mX, one, 1, NULL, &Lb) != PN_OK) break;
            for (int pass = 0; pass < (c.zero_exact ? 2 : 1); pass++)
                for (int i = 0; i + 1 < M.n_lin; i++) {
                    int C = M.dims[i + 1];
                    const pn_real *xh = pass ? ws.xhat0[i] : ws.xhat[i];
                    for (long k = 0; k < (long)fx.X.nf * C; k++) {
                        double y = M.P.data[M.gn_w[i] + k % C] * xh[k] +
                                   M.P.data[M.gn_b[i] + k % C];
                        if (fabs(y) < 1e-3) {
                            M.P.data[M.gn_b[i] + k % C] += 0.05 * (pn_rng_uniform(&r) - 0.5);
                            moved = 1;
                            break;
                        }
                    }
                }
        }
        L0 = step_loss(&M, &ws, &fx);
        if (!moved) break;
    }
    pn_real *grad = pn_malloc_array((size_t)M.P.total, sizeof *grad);
    memcpy(grad, M.P.grad, (size_t)M.P.total * sizeof *grad);
    /* Round-off in a central difference is about 1e-16 * |L| / h in absolute terms; coordinates
     * whose gradient is far below the largest one (e.g. ~0 by symmetry: a constant shift of the
     * encoder features cancels in z = zY - zX) are compared against that floor instead. */
    double gmax = 0;
    for (long k = 0; k < M.P.total; k++) gmax = fmax(gmax, fabs((double)M.P.grad[k]));
    double floor_abs = 1e-4 * gmax;
    /* the step: 1e-5, or 1e-4 for the exact zero code, whose gradients are ~1e-3 of the others'
     * at an equal loss (J - I moves with z only), so that the stencil's round-off (~1e-16 |L| / h)
     * stays below 1e-6 of the floor; the 4-point truncation, O(h^4), is still ~1e-16 */
    const double h_rel = c.zero_exact ? 1e-4 : 1e-5;
    double worst = 0;
    char worst_name[128] = "";
    long checked = 0;
    for (int i = 0; i < M.P.n; i++) {
        const pn_param_tensor *T = &M.P.t[i];
        int n = T->numel < 3 ? (int)T->numel : 3;
        for (int j = 0; j < n; j++) {
            long k = T->offset + (long)pn_rng_below(&r, (uint64_t)T->numel);
            /* four-point central difference (ggml's option): truncation O(h^4) */
            double x0 = M.P.data[k], h = h_rel * fmax(1.0, fabs(x0)), Lv[4];
            const double off[4] = {2, 1, -1, -2};
            for (int q = 0; q < 4; q++) {
                M.P.data[k] = x0 + off[q] * h;
                Lv[q] = step_loss(&M, &ws, &fx);
            }
            M.P.data[k] = x0;
            double fd = (-Lv[0] + 8 * Lv[1] - 8 * Lv[2] + Lv[3]) / (12 * h), an = grad[k];
            double e = fabs(an - fd) / fmax(floor_abs, fabs(an) + fabs(fd));
            if (e > worst) { worst = e; snprintf(worst_name, sizeof worst_name, "%s", T->name); }
            checked++;
        }
    }
    char what[160];
    snprintf(what, sizeof what, "worst rel err (%s)", worst_name);
    pn_test_note_error(t, what, worst);
    CHECK(t, worst < 1e-6, "whole-model gradient: worst relative error %.3e at %s (%ld coords)",
          worst, worst_name, checked);
    CHECK(t, checked >= 2 * M.P.n, "checked %ld coordinates of %d tensors", checked, M.P.n);
    pn_free(grad);
    pn_model_ws_free(&ws);
    fixture_free(&fx);
    pn_model_free(&M);
}

static void gradient_check(pn_test_ctx *t, pn_aggregation agg) {
    pn_model_config c = tiny_config();
    c.aggregation = agg;
    c.normal_loss = 0.05;   /* large enough that its gradient shows */
    gradient_check_config(t, &c);
}

PN_TEST_F64(model, gradient_check_spectral) { gradient_check(t, PN_AGG_SPECTRAL); }
PN_TEST_F64(model, gradient_check_mean) { gradient_check(t, PN_AGG_MEAN); }
/* The ablation variants (model/variants.h): every backward by finite differences. */
PN_TEST_F64(model, gradient_check_geometry_features) {
    pn_model_config c = tiny_config();
    c.features = PN_FEATURES_GEOMETRY;
    c.latent = 8;
    c.normal_loss = 0.05;
    gradient_check_config(t, &c);
}
PN_TEST_F64(model, gradient_check_displacement_decoder) {
    pn_model_config c = tiny_config();
    c.decoder = PN_DECODER_DISPLACEMENTS;
    c.normal_loss = 0;
    gradient_check_config(t, &c);
}
/* The exact zero code (J = I + D(f, z) - D(f, 0)): the zero-code pass's backward (dJ0 = minus
 * the targets' dJ, through the decoder once per step, into dP0). */
PN_TEST_F64(model, gradient_check_zero_exact) {
    pn_model_config c = tiny_config();
    c.zero_exact = 1;
    c.normal_loss = 0.05;
    gradient_check_config(t, &c);
}
/* The code gain z = g (Enc_D(Y) - Enc_D(X)): both encoder passes get g times the code's
 * gradient (with the exact zero code, as the face recipe trains it). */
PN_TEST_F64(model, gradient_check_code_scale) {
    pn_model_config c = tiny_config();
    c.zero_exact = 1;
    c.code_scale = 7;
    c.normal_loss = 0.05;
    gradient_check_config(t, &c);
}
PN_TEST_F64(model, gradient_check_mlp_encoder) {
    pn_model_config c = tiny_config();
    c.encoder = PN_ENCODER_MLP;
    c.normal_loss = 0.05;
    gradient_check_config(t, &c);
}
/* The decoder DiffusionNet (variants.h): its network backward, the face-to-vertex input's
 * adjoint (f side summed over the targets in step_end, z side per target), the normal loss on
 * its Jacobians. */
PN_TEST_F64(model, gradient_check_diffusionnet_decoder) {
    pn_model_config c = tiny_config();
    c.decoder = PN_DECODER_DIFFUSIONNET;
    c.normal_loss = 0.05;
    gradient_check_config(t, &c);
}
PN_TEST_F64(model, gradient_check_arap_term) {
    pn_model_config c = tiny_config();
    c.arap_loss = 0.05;
    c.normal_loss = 0;
    gradient_check_config(t, &c);
}
#endif

/* The step's shared source work (f, z_X, the decoder's first layer on f, whose gradient is
 * summed over the targets and applied once in step_end) must give exactly the mean of the
 * per-target gradients: step(B = 2) == (step(Y0) + step(Y1)) / 2 to round-off, losses too. */
/* Moves the decoder's parameters and every bias away from the initial point (its last layer is
 * zero there, which would make most gradients vanish), by up to +-0.1, from seed. */
static void perturb_from_init(pn_model *M, uint64_t seed) {
    pn_rng r;
    pn_rng_init(&r, seed);
    for (int i = 0; i < M->P.n; i++) {
        const pn_param_tensor *T = &M->P.t[i];
        if (!strncmp(T->name, "decoder.", 8) || strstr(T->name, "bias"))
            for (long k = 0; k < T->numel; k++)
                M->P.data[T->offset + k] += (pn_real)(0.2 * (pn_rng_uniform(&r) - 0.5));
    }
}

static void batched_step_check(pn_test_ctx *t, const pn_model_config *cfg) {
    pn_model M;
    pn_model_config c = *cfg;
    CHECK_OK(t, pn_model_init(&M, &c, 5));
    perturb_from_init(&M, 17);
    fixture fx;
    CHECK_OK(t, fixture_init(&fx, &M, 1, 6));
    pn_model_ws ws = {0};
    const long n = M.P.total;
    pn_real *g1 = pn_calloc((size_t)n, sizeof *g1);
    pn_model_losses L1 = {0}, L2;
    for (int b = 0; b < 2; b++) {
        const pn_model_mesh *one[1] = {&fx.mY[b]};
        pn_model_losses l;
        pn_params_zero_grad(&M.P);
        CHECK_OK(t, pn_model_step(&M, &ws, &fx.mX, one, 1, NULL, &l));
        for (long k = 0; k < n; k++) g1[k] += M.P.grad[k] / 2;
        L1.total += l.total / 2;
        L1.rec += l.rec / 2;
    }
    const pn_model_mesh *both[2] = {&fx.mY[0], &fx.mY[1]};
    pn_params_zero_grad(&M.P);
    CHECK_OK(t, pn_model_step(&M, &ws, &fx.mX, both, 2, NULL, &L2));
    double gmax = 0, emax = 0;
    for (long k = 0; k < n; k++) {
        gmax = fmax(gmax, fabs((double)g1[k]));
        emax = fmax(emax, fabs((double)g1[k] - M.P.grad[k]));
    }
    const double tol = PN_REAL_IS_DOUBLE ? 1e-12 : 1e-5;
    pn_test_note_error(t, "gradient (rel. to max)", emax / gmax);
    CHECK(t, gmax > 0, "zero gradient: the check is vacuous");
    CHECK(t, emax <= tol * gmax, "batched gradient differs from the mean of single steps by %.3e "
          "(max |g| %.3e)", emax, gmax);
    CHECK(t, fabs(L1.total - L2.total) <= 1e-12 * fabs(L1.total) + 1e-300 &&
             fabs(L1.rec - L2.rec) <= 1e-12 * fabs(L1.rec) + 1e-300,
          "losses: batched %.17g / %.17g, mean of singles %.17g / %.17g", L2.total, L2.rec,
          L1.total, L1.rec);
    pn_free(g1);
    pn_model_ws_free(&ws);
    fixture_free(&fx);
    pn_model_free(&M);
}

PN_TEST(model, batched_step_equals_mean_of_single_steps) {
    pn_model_config c = tiny_config();
    c.normal_loss = 0.05;
    batched_step_check(t, &c);
}
/* The DiffusionNet decoder sums df over the targets itself (no P0): the same identity. */
PN_TEST(model, batched_step_equals_mean_diffusionnet_decoder) {
    pn_model_config c = tiny_config();
    c.normal_loss = 0.05;
    c.decoder = PN_DECODER_DIFFUSIONNET;
    batched_step_check(t, &c);
}

/* F(X) and Enc_D(X) side by side on two threads (the small-mesh default) give the step one after
 * the other gives: losses and every gradient, training with dropout (the two networks' mask
 * streams are keyed in a fixed order), and the side-by-side workspace owns a second scratch. */
PN_TEST(model, source_networks_side_by_side_equal_one_after_the_other) {
    pn_model M;
    pn_model_config c = tiny_config();
    c.dropout = 0.3;
    CHECK_OK(t, pn_model_init(&M, &c, 5));
    perturb_from_init(&M, 19);
    fixture fx;
    CHECK_OK(t, fixture_init(&fx, &M, 1, 6));
#ifdef _OPENMP
    const int threads = omp_get_max_threads();
    omp_set_num_threads(2);
#endif
    const long n = M.P.total;
    pn_real *g[2];
    pn_model_losses L[2];
    const pn_model_mesh *both[2] = {&fx.mY[0], &fx.mY[1]};
    for (int k = 0; k < 2; k++) {   /* 0: side by side, 1: one after the other */
        pn_model_ws ws = {0};
        ws.tune.no_pair = k;
        pn_rng d;
        pn_rng_init(&d, 23);
        pn_params_zero_grad(&M.P);
        CHECK_OK(t, pn_model_step(&M, &ws, &fx.mX, both, 2, &d, &L[k]));
        CHECK(t, (ws.wsDX.scratch_from == NULL) == !k && (ws.wsDX.scratch != NULL) == !k,
              "no_pair %d: Enc_D(X) %s a scratch of its own", k, ws.wsDX.scratch ? "has" : "lacks");
        g[k] = pn_malloc_array((size_t)n, sizeof *g[k]);
        memcpy(g[k], M.P.grad, (size_t)n * sizeof *g[k]);
        pn_model_ws_free(&ws);
    }
#ifdef _OPENMP
    omp_set_num_threads(threads);
#endif
    double gmax = 0, emax = 0;
    for (long k = 0; k < n; k++) {
        gmax = fmax(gmax, fabs((double)g[1][k]));
        emax = fmax(emax, fabs((double)g[0][k] - g[1][k]));
    }
    const double tol = PN_REAL_IS_DOUBLE ? 1e-12 : 1e-5;
    pn_test_note_error(t, "gradient (rel. to max)", emax / gmax);
    CHECK(t, gmax > 0, "zero gradient: the check is vacuous");
    CHECK(t, emax <= tol * gmax, "side by side differs from one after the other by %.3e (max %.3e)",
          emax, gmax);
    CHECK(t, fabs(L[0].total - L[1].total) <= 1e-6 * fabs(L[1].total),
          "losses: side by side %.17g, one after the other %.17g", L[0].total, L[1].total);
    pn_free(g[0]);
    pn_free(g[1]);
    fixture_free(&fx);
    pn_model_free(&M);
}

#include "model/metrics.h"

PN_TEST(model, hausdorff_chamfer_analytic) {
    /* A: unit grid points; B: A shifted by d along x (d < half the spacing) plus one outlier */
    double A[3 * 27], B[3 * 28];
    int n = 0;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            for (int k = 0; k < 3; k++, n++) {
                A[3 * n] = i; A[3 * n + 1] = j; A[3 * n + 2] = k;
                B[3 * n] = i + 0.1; B[3 * n + 1] = j; B[3 * n + 2] = k;
            }
    double hd = pn_hausdorff_distance(A, 27, B, 27), cd = pn_chamfer_distance(A, 27, B, 27);
    double want_hd = 0.1, want_cd = 2 * 0.01;
    check_close(t, "HD of a shift", &hd, &want_hd, 1, 1e-12, 0);
    check_close(t, "CD of a shift", &cd, &want_cd, 1, 1e-12, 0);
    B[3 * 27] = 2; B[3 * 27 + 1] = 2; B[3 * 27 + 2] = 5;   /* 3 above the corner (2, 2, 2) */
    hd = pn_hausdorff_distance(A, 27, B, 28);
    cd = pn_chamfer_distance(A, 27, B, 28);
    want_hd = 3;
    want_cd = 0.01 + (27 * 0.01 + 9.0) / 28;
    check_close(t, "HD with an outlier", &hd, &want_hd, 1, 1e-12, 0);
    check_close(t, "CD with an outlier", &cd, &want_cd, 1, 1e-12, 0);
    double hd0 = pn_hausdorff_distance(A, 27, A, 27);
    CHECK(t, hd0 == 0 && pn_chamfer_distance(A, 27, A, 27) == 0, "distance to itself is 0");
}

/* pn_model_eval reuses the source's encodings across calls: the same losses as a fresh
 * workspace, for either target in any order, and a parameter change is seen. */
PN_TEST(model, eval_source_cache_matches_fresh) {
    pn_model M;
    pn_model_config c = tiny_config();
    CHECK_OK(t, pn_model_init(&M, &c, 8));
    for (int i = 0; i < M.P.n; i++)
        if (!strncmp(M.P.t[i].name, "decoder.", 8))
            for (long k = 0; k < M.P.t[i].numel; k++)
                M.P.data[M.P.t[i].offset + k] += (pn_real)(0.01 * ((k * 7) % 5 - 2));
    fixture fx;
    CHECK_OK(t, fixture_init(&fx, &M, 1, 6));
    pn_model_ws ws = {0};
    pn_model_losses a[2], b;
    for (int k = 0; k < 2; k++) CHECK_OK(t, pn_model_eval(&M, &ws, &fx.mX, &fx.mY[k], &a[k]));
    for (int k = 1; k >= 0; k--) {   /* cached, other order */
        CHECK_OK(t, pn_model_eval(&M, &ws, &fx.mX, &fx.mY[k], &b));
        CHECK(t, b.total == a[k].total && b.mse_vertex == a[k].mse_vertex,
              "target %d: cached eval %.17g, first %.17g", k, b.total, a[k].total);
    }
    pn_model_ws fresh = {0};
    CHECK_OK(t, pn_model_eval(&M, &fresh, &fx.mX, &fx.mY[1], &b));
    CHECK(t, b.total == a[1].total, "fresh workspace %.17g, cached %.17g", b.total, a[1].total);
    /* a parameter of the source encoder changes: the cache must not be used */
    M.P.data[M.enc.first_b] += 0.5f;
    pn_model_losses c1, c2;
    CHECK_OK(t, pn_model_eval(&M, &ws, &fx.mX, &fx.mY[1], &c1));
    CHECK_OK(t, pn_model_eval(&M, &fresh, &fx.mX, &fx.mY[1], &c2));   /* fresh reference */
    pn_model_ws ws3 = {0};
    pn_model_losses c3;
    CHECK_OK(t, pn_model_eval(&M, &ws3, &fx.mX, &fx.mY[1], &c3));
    CHECK(t, c1.total == c3.total && c2.total == c3.total,
          "after a parameter change: cached ws %.17g, reused ws %.17g, new ws %.17g", c1.total,
          c2.total, c3.total);
    CHECK(t, c3.total != a[1].total, "the parameter change did not change the loss (vacuous)");
    pn_model_ws_free(&ws3);
    pn_model_ws_free(&fresh);
    pn_model_ws_free(&ws);
    fixture_free(&fx);
    pn_model_free(&M);
}

/* Randomises the decoder (its last layer is zero at initialisation) so that D(f, 0) != 0. */
static void randomise_decoder(pn_model *M, uint64_t seed) {
    pn_rng r;
    pn_rng_init(&r, seed);
    for (int i = 0; i < M->P.n; i++) {
        const pn_param_tensor *T = &M->P.t[i];
        if (strncmp(T->name, "decoder.", 8)) continue;
        for (long k = 0; k < T->numel; k++)
            M->P.data[T->offset + k] += 0.3 * (pn_rng_uniform(&r) - 0.5);
    }
}

/* The exact zero code: with a decoder whose D(f, 0) is far from 0, the code of X itself is 0
 * and decodes to X (bitwise up to the Poisson solve's round-off), a zero field and a partial
 * field keep J = I on every face without code, and on coded faces J is the learned model's
 * J(Z) - J(0) + I with the same parameters. */
PN_TEST(model, zero_exact_zero_code_returns_source) {
    pn_model_config c = tiny_config();
    pn_model Ml, Me;
    CHECK_OK(t, pn_model_init(&Ml, &c, 5));
    c.zero_exact = 1;
    CHECK_OK(t, pn_model_init(&Me, &c, 5));
    randomise_decoder(&Ml, 17);
    randomise_decoder(&Me, 17);
    fixture fx;
    CHECK_OK(t, fixture_init(&fx, &Me, 2, 8));
    pn_model_ws wl = {0}, we = {0};
    pn_model_source sl, se;
    CHECK_OK(t, pn_model_encode_source(&Ml, &wl, &fx.mX, &sl));
    CHECK_OK(t, pn_model_encode_source(&Me, &we, &fx.mX, &se));
    const int nf = fx.X.nf, nv = fx.X.nv;
    pn_real z[4];
    CHECK_OK(t, pn_model_encode_code(&Me, &we, &se, &fx.mX, z));
    CHECK(t, z[0] == 0 && z[1] == 0 && z[2] == 0 && z[3] == 0, "the code of X is 0");
    pn_real *Z = pn_calloc((size_t)nf * 4, sizeof *Z);
    double *V = pn_malloc_array((size_t)nv * 3, sizeof *V);
    double *Jl = pn_malloc_array((size_t)nf * 9, sizeof *Jl), *Je = pn_malloc_array((size_t)nf * 9, sizeof *Je);
    CHECK_OK(t, pn_model_decode(&Ml, &wl, &fx.mX, &sl, Z, NULL, V, NULL));
    double scale = 0, err = 0;
    for (long k = 0; k < 3L * nv; k++) {
        err = fmax(err, fabs(V[k] - fx.X.V[k]));
        scale = fmax(scale, fabs(fx.X.V[k]));
    }
    CHECK(t, err > 1e-3 * scale, "the learned zero code does not return X (%.3e)", err / scale);
    CHECK_OK(t, pn_model_decode(&Me, &we, &fx.mX, &se, Z, NULL, V, NULL));
    err = 0;
    for (long k = 0; k < 3L * nv; k++) err = fmax(err, fabs(V[k] - fx.X.V[k]));
    pn_test_note_error(t, "exact zero code: max |decode - X| / max |X|", err / scale);
    CHECK(t, err <= 1e-12 * scale, "the exact zero code differs from X by %.3e", err / scale);
    /* a code on the first half of the faces only */
    CHECK_OK(t, pn_model_encode_code(&Me, &we, &se, &fx.mY[1], z));
    for (int f = 0; f < nf / 2; f++) memcpy(Z + 4 * f, z, sizeof z);
    CHECK_OK(t, pn_model_field_jacobians(&Ml, &wl, &fx.mX, &sl, Z, Jl));
    CHECK_OK(t, pn_model_field_jacobians(&Me, &we, &fx.mX, &se, Z, Je));
    double eI = 0, eD = 0;
    for (int f = 0; f < nf; f++)
        for (int k = 0; k < 9; k++) {
            const double I = k % 4 == 0 ? 1.0 : 0.0;
            if (f >= nf / 2) eI = fmax(eI, fabs(Je[9L * f + k] - I));
            else eD = fmax(eD, fabs(Je[9L * f + k] - (Jl[9L * f + k] - sl.J0[9L * f + k] + I)));
        }
    CHECK(t, eI == 0, "faces without code: J = I exactly (max deviation %g)", eI);
    CHECK(t, eD <= 1e-12, "coded faces: J(Z) - J(0) + I (max deviation %g)", eD);
    /* training-side forward: a step on Y = X has zero loss although D(f, 0) != 0 */
    const pn_model_mesh *tg[1] = {&fx.mX};
    pn_model_losses L;
    pn_params_zero_grad(&Me.P);
    CHECK_OK(t, pn_model_step(&Me, &we, &fx.mX, tg, 1, NULL, &L));
    CHECK(t, L.rec < 1e-24, "Y = X: reconstruction loss %.3e", L.rec);
    pn_free(Z); pn_free(V); pn_free(Jl); pn_free(Je);
    pn_model_source_free(&sl);
    pn_model_source_free(&se);
    pn_model_ws_free(&wl);
    pn_model_ws_free(&we);
    fixture_free(&fx);
    pn_model_free(&Ml);
    pn_model_free(&Me);
}

/* The checkpoint key config.zero_exact: absent for the paper's model (its bytes unchanged),
 * "1" and read back for the exact zero code; refused with another decoder. */
PN_TEST(model, zero_exact_config_round_trip) {   /* and the code gain's key */
    pn_model_config c = tiny_config(), back;
    pn_ckpt_meta m;
    memset(&m, 0, sizeof m);
    CHECK_OK(t, pn_model_config_to_meta(&c, &m));
    CHECK(t, pn_ckpt_meta_get(&m, "config.zero_exact") == NULL &&
             pn_ckpt_meta_get(&m, "config.code_scale") == NULL, "no keys for the paper's model");
    pn_ckpt_meta_free(&m);
    memset(&m, 0, sizeof m);
    c.zero_exact = 1;
    c.code_scale = 30;
    CHECK_OK(t, pn_model_config_to_meta(&c, &m));
    const char *v = pn_ckpt_meta_get(&m, "config.zero_exact");
    CHECK(t, v && !strcmp(v, "1"), "config.zero_exact = %s", v ? v : "(none)");
    CHECK_OK(t, pn_model_config_from_meta(&back, &m, "x.safetensors"));
    CHECK(t, back.zero_exact == 1 && back.code_scale == 30, "read back (code_scale %g)",
          back.code_scale);
    pn_ckpt_meta_free(&m);
    c.code_scale = 0;
    CHECK_FAILS(t, pn_model_config_check(&c), PN_ERR_INVALID, "code_scale 0");
    c.code_scale = 1;
    c.decoder = PN_DECODER_DIFFUSIONNET;
    CHECK_FAILS(t, pn_model_config_check(&c), PN_ERR_INVALID, "Jacobian decoder");
}

/* Sets every learned diffusion time of M (all networks) to v; returns how many there are and,
 * in *n_dec, how many of them are the DiffusionNet decoder's. */
static long set_diffusion_times(pn_model *M, pn_real v, long *n_dec) {
    long n = 0;
    *n_dec = 0;
    for (int i = 0; i < M->P.n; i++) {
        const pn_param_tensor *T = &M->P.t[i];
        if (!strstr(T->name, "diffusion_time")) continue;
        for (long k = 0; k < T->numel; k++) M->P.data[T->offset + k] = v;
        n += T->numel;
        if (!strncmp(T->name, "decoder.", 8)) *n_dec += T->numel;
    }
    return n;
}

/* Times below 1e-8 in M: every diffusion_time value v < (pn_real)1e-8. */
static long times_below_bound(const pn_model *M) {
    long n = 0;
    for (int i = 0; i < M->P.n; i++) {
        const pn_param_tensor *T = &M->P.t[i];
        if (strstr(T->name, "diffusion_time"))
            for (long k = 0; k < T->numel; k++) n += M->P.data[T->offset + k] < (pn_real)1e-8;
    }
    return n;
}

/* The diffusion-time bound t >= 1e-8 is the model's (pn_model_clamp_diffusion_times): applied
 * on init and on load to every network, the DiffusionNet decoder's included; coding and
 * decoding read the parameters without writing them, and use a time below the bound as 1e-8. */
PN_TEST(model, diffusion_times_bound_kept_by_the_model) {
    pn_model_config c = tiny_config();
    c.decoder = PN_DECODER_DIFFUSIONNET;
    pn_model M, L;
    CHECK_OK(t, pn_model_init(&M, &c, 7));   /* initialised at 0 (the reference), projected */
    CHECK(t, times_below_bound(&M) == 0, "init: %ld times below 1e-8", times_below_bound(&M));
    randomise_decoder(&M, 3);
    long n_dec, n = set_diffusion_times(&M, -0.25, &n_dec);
    CHECK(t, n > 0 && n_dec > 0, "%ld times, %ld of them the decoder's", n, n_dec);
    pn_model_clamp_diffusion_times(&M);
    CHECK(t, times_below_bound(&M) == 0, "clamp: %ld times below 1e-8", times_below_bound(&M));
    /* a file with times below the bound loads projected */
    set_diffusion_times(&M, -0.25, &n_dec);
    pn_ckpt_meta meta;
    memset(&meta, 0, sizeof meta);
    CHECK_OK(t, pn_model_config_to_meta(&c, &meta));
    const char *path = pn_test_tmp_path(t, "times.safetensors");
    CHECK_OK(t, pn_model_save(&M, path, &meta));
    pn_ckpt_meta_free(&meta);
    CHECK_OK(t, pn_model_load(&L, path, NULL));
    CHECK(t, times_below_bound(&L) == 0, "load: %ld times below 1e-8", times_below_bound(&L));
    /* decoding M (times -0.25, not projected) writes nothing and equals decoding L (1e-8) */
    fixture fx;
    CHECK_OK(t, fixture_init(&fx, &M, 2, 8));
    const size_t bytes = (size_t)M.P.total * sizeof *M.P.data;
    pn_real *before = pn_malloc(bytes);
    memcpy(before, M.P.data, bytes);
    pn_model_ws wm = {0}, wl = {0};
    pn_model_source sm, sl;
    const int nf = fx.X.nf, nv = fx.X.nv, r = c.latent;
    pn_real *zm = pn_malloc_array((size_t)r, sizeof *zm);
    pn_real *zl = pn_malloc_array((size_t)r, sizeof *zl);
    pn_real *Z = pn_calloc((size_t)nf * r, sizeof *Z);
    double *Vm = pn_malloc_array((size_t)nv * 3, sizeof *Vm);
    double *Vl = pn_malloc_array((size_t)nv * 3, sizeof *Vl);
    CHECK_OK(t, pn_model_encode_source(&M, &wm, &fx.mX, &sm));
    CHECK_OK(t, pn_model_encode_code(&M, &wm, &sm, &fx.mY[1], zm));
    for (int f = 0; f < nf; f++) memcpy(Z + (long)f * r, zm, (size_t)r * sizeof *zm);
    CHECK_OK(t, pn_model_decode(&M, &wm, &fx.mX, &sm, Z, NULL, Vm, NULL));
    CHECK(t, !memcmp(before, M.P.data, bytes), "coding and decoding wrote the parameters");
    CHECK_OK(t, pn_model_encode_source(&L, &wl, &fx.mX, &sl));
    CHECK_OK(t, pn_model_encode_code(&L, &wl, &sl, &fx.mY[1], zl));
    CHECK(t, !memcmp(zm, zl, (size_t)r * sizeof *zm), "the codes differ");
    CHECK_OK(t, pn_model_decode(&L, &wl, &fx.mX, &sl, Z, NULL, Vl, NULL));
    CHECK(t, !memcmp(Vm, Vl, (size_t)nv * 3 * sizeof *Vm), "the decodes differ");
    double moved = 0;
    for (long k = 0; k < 3L * nv; k++) moved = fmax(moved, fabs(Vm[k] - fx.X.V[k]));
    CHECK(t, moved > 1e-6, "the decode moved the source (max %g): the decoder is in play", moved);
    pn_free(before); pn_free(zm); pn_free(zl); pn_free(Z); pn_free(Vm); pn_free(Vl);
    pn_model_source_free(&sm);
    pn_model_source_free(&sl);
    pn_model_ws_free(&wm);
    pn_model_ws_free(&wl);
    fixture_free(&fx);
    pn_model_free(&L);
    pn_model_free(&M);
}
