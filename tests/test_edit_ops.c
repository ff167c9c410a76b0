/* tests/test_edit_ops.c — identities of the editing operations (edit/edit.h) on a model with a
 * random, non-trivial decoder (so that none of them holds by accident of an identity model):
 * alpha = 0 gives X (residual) or D(f, 0) (plain); alpha = 1 equals deform; an all-ones mask equals
 * no mask, an all-zeros one gives X; complementary masks mix to the pose; transfer onto the same
 * identity equals deform; the mean of one pose is it; PCA recovers known modes; clear errors. */
#include "test_util.h"
#include "geom/primitives.h"
#include "edit/edit.h"
#include "edit/mask.h"

#include <math.h>
#include <string.h>

typedef struct fixture {
    pn_model M;
    pn_mesh X, Y;
    pn_operators oX, oY;
    pn_edit e;
    pn_real z[16];
} fixture;

static bool setup(pn_test_ctx *t, fixture *fx) {
    memset(fx, 0, sizeof *fx);
    pn_model_config c = pn_model_config_default();
    c.width = 8; c.n_block = 1; c.k_eig = 10; c.latent = 8; c.dec_width = 16; c.dec_layers = 2;
    c.dropout = 0;
    CHECK_OK(t, pn_model_init(&fx->M, &c, 3));
    /* a non-trivial last decoder layer (zero at init would make D(f, Z) = X for every Z) */
    pn_rng rng;
    pn_rng_init(&rng, 7);
    int last = fx->M.n_lin - 1;
    long nw = 9L * fx->M.dims[last];
    for (long i = 0; i < nw; i++)
        fx->M.P.data[fx->M.dec_w[last] + i] = (pn_real)(0.05 * pn_rng_normal(&rng));
    for (int i = 0; i < 9; i++) fx->M.P.data[fx->M.dec_b[last] + i] = (pn_real)(0.02 * i);
    CHECK_OK(t, pn_uv_ellipsoid(&fx->X, 12, 8, 0.6, 1.0, 0.4, 0.3));
    CHECK_OK(t, pn_mesh_copy(&fx->Y, &fx->X));
    for (int v = 0; v < fx->Y.nv; v++) {   /* bend the upper part */
        double *p = fx->Y.V + 3 * v, a = 0.6 * (p[1] > 0 ? p[1] : 0), x = p[0], y = p[1];
        p[0] = cos(a) * x - sin(a) * y;
        p[1] = sin(a) * x + cos(a) * y;
    }
    pn_operators_opts oo;
    pn_operators_opts_default(&oo);
    oo.K = c.k_eig;
    CHECK_OK(t, pn_operators_init(&fx->oX, &fx->X, &oo));
    CHECK_OK(t, pn_operators_init(&fx->oY, &fx->Y, &oo));
    CHECK_OK(t, pn_edit_init(&fx->e, &fx->M, &fx->X, &fx->oX));
    CHECK_OK(t, pn_edit_code(&fx->e, &fx->Y, &fx->oY, fx->z));
    return t->failures == 0;
}

static void teardown(fixture *fx) {
    pn_edit_free(&fx->e);
    pn_operators_free(&fx->oX);
    pn_operators_free(&fx->oY);
    pn_mesh_free(&fx->X);
    pn_mesh_free(&fx->Y);
    pn_model_free(&fx->M);
}

static double max_diff(const double *a, const double *b, long n) {
    double d = 0;
    for (long i = 0; i < n; i++) d = fmax(d, fabs(a[i] - b[i]));
    return d;
}

PN_TEST(edit, interp_endpoints) {
    fixture fx;
    if (!setup(t, &fx)) { teardown(&fx); return; }
    long n = 3L * fx.X.nv;
    double *V = pn_malloc_array((size_t)n, sizeof *V), *W = pn_malloc_array((size_t)n, sizeof *W);
    double *R = pn_malloc_array((size_t)n, sizeof *R);
    pn_real zero[16] = {0};
    double zn = 0;
    for (int k = 0; k < fx.e.r; k++) zn += fabs((double)fx.z[k]);
    CHECK(t, zn > 1e-3, "the pose has a non-zero code (|z|_1 = %g)", zn);
    /* residual: alpha = 0 is X bit for bit */
    CHECK_OK(t, pn_edit_partial(&fx.e, NULL, fx.z, 0.0, NULL, PN_EDIT_RESIDUAL, V));
    CHECK(t, max_diff(V, fx.X.V, n) == 0, "residual alpha=0 differs from X by %g",
          max_diff(V, fx.X.V, n));
    /* plain: alpha = 0 is the model's reconstruction of X, which is not X for this decoder */
    CHECK_OK(t, pn_edit_partial(&fx.e, NULL, fx.z, 0.0, NULL, PN_EDIT_PLAIN, V));
    CHECK_OK(t, pn_edit_deform(&fx.e, zero, PN_EDIT_PLAIN, R));
    CHECK(t, max_diff(V, R, n) == 0, "plain alpha=0 differs from D(f,0) by %g", max_diff(V, R, n));
    CHECK(t, max_diff(R, fx.X.V, n) > 1e-4, "D(f,0) should differ from X (%g)",
          max_diff(R, fx.X.V, n));
    /* alpha = 1 equals deform, both modes */
    for (int mode = 0; mode < 2; mode++) {
        CHECK_OK(t, pn_edit_partial(&fx.e, NULL, fx.z, 1.0, NULL, (pn_edit_mode)mode, V));
        CHECK_OK(t, pn_edit_deform(&fx.e, fx.z, (pn_edit_mode)mode, W));
        CHECK(t, max_diff(V, W, n) == 0, "mode %d: alpha=1 differs from deform by %g", mode,
              max_diff(V, W, n));
        CHECK(t, max_diff(W, fx.X.V, n) > 1e-3, "mode %d: deform moved nothing", mode);
    }
    /* pose to pose: alpha = 0 is the first pose, alpha = 1 the second (both modes) */
    pn_real zA[16];
    for (int k = 0; k < fx.e.r; k++) zA[k] = (pn_real)(0.5 * (double)fx.z[k] - 0.01 * k);
    for (int mode = 0; mode < 2; mode++) {
        CHECK_OK(t, pn_edit_partial(&fx.e, zA, fx.z, 0.0, NULL, (pn_edit_mode)mode, V));
        CHECK_OK(t, pn_edit_deform(&fx.e, zA, (pn_edit_mode)mode, W));
        CHECK(t, max_diff(V, W, n) == 0, "mode %d: Y1->Y2 at alpha=0 differs from Y1 by %g", mode,
              max_diff(V, W, n));
        CHECK_OK(t, pn_edit_partial(&fx.e, zA, fx.z, 1.0, NULL, (pn_edit_mode)mode, V));
        CHECK_OK(t, pn_edit_deform(&fx.e, fx.z, (pn_edit_mode)mode, W));
        CHECK(t, max_diff(V, W, n) == 0, "mode %d: Y1->Y2 at alpha=1 differs from Y2 by %g", mode,
              max_diff(V, W, n));
    }
    /* residual deform = X + plain(z) - plain(0), up to the anchor translation (centroid kept) */
    CHECK_OK(t, pn_edit_deform(&fx.e, fx.z, PN_EDIT_PLAIN, W));
    for (long i = 0; i < n; i++) W[i] = fx.X.V[i] + W[i] - R[i];
    CHECK_OK(t, pn_edit_deform(&fx.e, fx.z, PN_EDIT_RESIDUAL, V));
    check_close(t, "residual = X + D(z) - D(0)", V, W, n, 0, 1e-9);
    /* interpolation is linear in the field: alpha = 0.5 lies between (not checked equal: the
     * decoder is non-linear) and is finite */
    CHECK_OK(t, pn_edit_partial(&fx.e, NULL, fx.z, 0.5, NULL, PN_EDIT_RESIDUAL, V));
    for (long i = 0; i < n; i++) CHECK(t, isfinite(V[i]), "non-finite at %ld", i);
    pn_free(V); pn_free(W); pn_free(R);
    teardown(&fx);
}

PN_TEST(edit, mask_ones_zeros_and_mix) {
    fixture fx;
    if (!setup(t, &fx)) { teardown(&fx); return; }
    long n = 3L * fx.X.nv;
    int nf = fx.X.nf;
    double *V = pn_malloc_array((size_t)n, sizeof *V), *W = pn_malloc_array((size_t)n, sizeof *W);
    double *ones = pn_malloc_array((size_t)nf, sizeof *ones), *zeros = pn_calloc((size_t)nf, 8);
    double *half = pn_malloc_array((size_t)nf, sizeof *half), *rest = pn_malloc_array((size_t)nf, 8);
    for (int f = 0; f < nf; f++) {
        ones[f] = 1;
        const int32_t *q = fx.X.F + 3 * f;
        half[f] = fx.X.V[3 * q[0] + 1] + fx.X.V[3 * q[1] + 1] + fx.X.V[3 * q[2] + 1] > 0;
    }
    pn_mask_complement(half, nf, rest);
    for (int mode = 0; mode < 2; mode++) {
        CHECK_OK(t, pn_edit_partial(&fx.e, NULL, fx.z, 0.6, ones, (pn_edit_mode)mode, V));
        CHECK_OK(t, pn_edit_partial(&fx.e, NULL, fx.z, 0.6, NULL, (pn_edit_mode)mode, W));
        CHECK(t, max_diff(V, W, n) == 0, "mode %d: all-ones mask differs from no mask by %g",
              mode, max_diff(V, W, n));
        const pn_real *codes[2] = {fx.z, fx.z};
        const double *masks[2] = {half, rest};
        CHECK_OK(t, pn_edit_mix(&fx.e, 2, codes, masks, (pn_edit_mode)mode, V));
        CHECK_OK(t, pn_edit_deform(&fx.e, fx.z, (pn_edit_mode)mode, W));
        CHECK(t, max_diff(V, W, n) == 0, "mode %d: complementary mix differs from the pose by %g",
              mode, max_diff(V, W, n));
    }
    CHECK_OK(t, pn_edit_partial(&fx.e, NULL, fx.z, 0.6, zeros, PN_EDIT_RESIDUAL, V));
    CHECK(t, max_diff(V, fx.X.V, n) == 0, "all-zeros mask moved X by %g", max_diff(V, fx.X.V, n));
    /* a half mask keeps the unmasked half closer to X than the full deformation does */
    CHECK_OK(t, pn_edit_partial(&fx.e, NULL, fx.z, 1.0, half, PN_EDIT_RESIDUAL, V));
    CHECK_OK(t, pn_edit_deform(&fx.e, fx.z, PN_EDIT_RESIDUAL, W));
    double out_p = 0, out_f = 0;
    for (int v = 0; v < fx.X.nv; v++)
        if (fx.X.V[3 * v + 1] < -0.3)
            for (int k = 0; k < 3; k++) {
                out_p += fabs(V[3 * v + k] - fx.X.V[3 * v + k]);
                out_f += fabs(W[3 * v + k] - fx.X.V[3 * v + k]);
            }
    CHECK(t, out_p < out_f, "outside the mask: partial moved %g, full %g", out_p, out_f);
    pn_free(V); pn_free(W); pn_free(ones); pn_free(zeros); pn_free(half); pn_free(rest);
    teardown(&fx);
}

PN_TEST(edit, transfer_same_identity_and_codes) {
    fixture fx;
    if (!setup(t, &fx)) { teardown(&fx); return; }
    long n = 3L * fx.X.nv;
    double *V = pn_malloc_array((size_t)n, sizeof *V), *W = pn_malloc_array((size_t)n, sizeof *W);
    /* identity B = a second context on the same mesh: its code, decoded on A, is deform */
    pn_edit eB;
    pn_real zB[16], zX[16];
    CHECK_OK(t, pn_edit_init(&eB, &fx.M, &fx.X, &fx.oX));
    CHECK_OK(t, pn_edit_code(&eB, &fx.Y, &fx.oY, zB));
    CHECK_OK(t, pn_edit_partial(&fx.e, NULL, zB, 1.0, NULL, PN_EDIT_RESIDUAL, V));
    CHECK_OK(t, pn_edit_deform(&fx.e, fx.z, PN_EDIT_RESIDUAL, W));
    CHECK(t, max_diff(V, W, n) == 0, "transfer onto the same identity differs by %g",
          max_diff(V, W, n));
    /* the code of the source itself is zero */
    CHECK_OK(t, pn_edit_code(&fx.e, &fx.X, &fx.oX, zX));
    for (int k = 0; k < fx.e.r; k++)
        CHECK(t, fabs((double)zX[k]) < 1e-6, "code of X [%d] = %g", k, (double)zX[k]);
    pn_edit_free(&eB);
    pn_free(V); pn_free(W);
    teardown(&fx);
}

PN_TEST(edit, stats_mean_and_pca) {
    /* mean of one code is it; with two orthogonal known modes PCA recovers them */
    pn_edit_stats st;
    pn_real one[4] = {0.5f, -1.25f, 2.0f, 0.0f};
    CHECK_OK(t, pn_edit_stats_compute(&st, one, 1, 4));
    CHECK(t, st.k == 0, "one code has %d modes", st.k);
    pn_real z[4];
    pn_edit_stats_sample(&st, -1, 0, z);
    for (int i = 0; i < 4; i++) CHECK(t, z[i] == one[i], "mean[%d] = %g", i, (double)z[i]);
    pn_edit_stats_free(&st);
    const double u1[4] = {0.6, 0.8, 0, 0}, u2[4] = {0, 0, 0.8, -0.6}, mu[4] = {1, 2, 3, 4};
    const double a[6] = {3, -3, 1, -1, 2, -2}, b[6] = {0.5, 0.5, -0.5, -0.5, 0, 0};
    pn_real codes[24];
    for (int j = 0; j < 6; j++)
        for (int i = 0; i < 4; i++) codes[4 * j + i] = (pn_real)(mu[i] + a[j] * u1[i] + b[j] * u2[i]);
    CHECK_OK(t, pn_edit_stats_compute(&st, codes, 6, 4));
    CHECK(t, st.k == 4, "k = %d", st.k);
    double s1 = sqrt((9 + 9 + 1 + 1 + 4 + 4) / 5.0), s2 = sqrt(4 * 0.25 / 5.0);
    check_close(t, "sigma_1", &st.sigma[0], &s1, 1, 1e-5, 0);
    check_close(t, "sigma_2", &st.sigma[1], &s2, 1, 1e-4, 0);
    CHECK(t, st.sigma[2] < 1e-5, "sigma_3 = %g", st.sigma[2]);
    check_close(t, "mean", st.mean, mu, 4, 1e-6, 1e-6);
    const double *w2 = u2;   /* sign rule: its largest-magnitude entry (0.8) is positive */
    check_close(t, "mode 1", st.modes, u1, 4, 0, 1e-5);
    check_close(t, "mode 2", st.modes + 4, w2, 4, 0, 1e-4);
    pn_edit_stats_sample(&st, 0, 2.0, z);
    for (int i = 0; i < 4; i++)
        CHECK(t, fabs(z[i] - (mu[i] + 2 * s1 * u1[i])) < 1e-4, "sample[%d] = %g", i, (double)z[i]);
    pn_edit_stats_free(&st);
    pn_edit_stats_free(&st);   /* idempotent */
}

PN_TEST(edit, errors_name_the_problem) {
    fixture fx;
    if (!setup(t, &fx)) { teardown(&fx); return; }
    pn_operators small;
    pn_operators_opts oo;
    pn_operators_opts_default(&oo);
    oo.K = 6;
    CHECK_OK(t, pn_operators_init(&small, &fx.X, &oo));
    pn_edit e2;
    CHECK_FAILS(t, pn_edit_init(&e2, &fx.M, &fx.X, &small), PN_ERR_INVALID, "k_eig = 10");
    pn_mesh other;
    CHECK_OK(t, pn_uv_ellipsoid(&other, 10, 6, 1, 1, 1, 0.3));
    CHECK_FAILS(t, pn_edit_init(&e2, &fx.M, &other, &fx.oX), PN_ERR_INVALID, "its operators");
    pn_real z[16];
    CHECK_FAILS(t, pn_edit_code(&fx.e, &other, &fx.oY, z), PN_ERR_INVALID, "target has");
    pn_edit_free(&e2);
    pn_mesh_free(&other);
    pn_operators_free(&small);
    teardown(&fx);
}
