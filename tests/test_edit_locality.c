/* tests/test_edit_locality.c — a tiny model trained on a synthetic "finger" (the top of an
 * elongated ellipsoid bending about a pivot, the rest rigid): the partial deformation restricted
 * to the finger reproduces the pose there, while the displacement outside the mask is a measured
 * small fraction of the inside one; residual decoding is at least as local as plain decoding; a
 * soft mask lowers the normal-angle change at the border. */
#include "test_util.h"
#include "geom/primitives.h"
#include "core/fileio.h"
#include "edit/edit.h"
#include "edit/locality.h"
#include "edit/mask.h"
#include "model/model_io.h"
#include "train/train.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define PIVOT 0.8

/* The finger (y > PIVOT) rotates about z through the pivot by angle th, blended over 0.15. */
static void bend(const pn_mesh *X, pn_mesh *Y, double th) {
    for (int v = 0; v < X->nv; v++) {
        const double *p = X->V + 3 * v;
        double s = (p[1] - PIVOT) / 0.15, w = s <= 0 ? 0 : s >= 1 ? 1 : s * s * (3 - 2 * s);
        double a = th * w, y = p[1] - PIVOT;
        Y->V[3 * v] = cos(a) * p[0] - sin(a) * y;
        Y->V[3 * v + 1] = PIVOT + sin(a) * p[0] + cos(a) * y;
        Y->V[3 * v + 2] = p[2];
    }
}

/* Mean |A_v - B_v| over vertices with sel(v) (y > PIVOT + 0.15 or y < PIVOT - 0.05). */
static double mean_dist(const double *A, const double *B, const pn_mesh *X, int finger) {
    double s = 0;
    int n = 0;
    for (int v = 0; v < X->nv; v++) {
        double y = X->V[3 * v + 1];
        if (finger ? y <= PIVOT + 0.15 : y >= PIVOT - 0.05) continue;
        const double *a = A + 3 * v, *b = B + 3 * v;
        s += sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                  (a[2] - b[2]) * (a[2] - b[2]));
        n++;
    }
    return n ? s / n : NAN;
}

PN_TEST(edit_locality, single_finger) {
    const char *dir = pn_test_tmp_path(t, "set");
    char path[2048], model[1800], cache[1800];
    snprintf(model, sizeof model, "%s", pn_test_tmp_path(t, "m.safetensors"));
    snprintf(cache, sizeof cache, "%s", pn_test_tmp_path(t, "cache"));
    snprintf(path, sizeof path, "%s/templates", dir);
    CHECK_OK(t, pn_mkdir_p(path));
    snprintf(path, sizeof path, "%s/poses", dir);
    CHECK_OK(t, pn_mkdir_p(path));
    pn_mesh X, Y;
    CHECK_OK(t, pn_uv_ellipsoid(&X, 12, 16, 0.3, 1.2, 0.25, 0));
    snprintf(path, sizeof path, "%s/templates/s1_rest.ply", dir);
    CHECK_OK(t, pn_mesh_write(&X, path, NULL, NULL));
    CHECK_OK(t, pn_mesh_copy(&Y, &X));
    const double angles[6] = {-0.9, -0.5, -0.2, 0.3, 0.6, 1.0};
    for (int k = 0; k < 6; k++) {
        bend(&X, &Y, angles[k]);
        snprintf(path, sizeof path, "%s/poses/s1_p%d.ply", dir, k);
        CHECK_OK(t, pn_mesh_write(&Y, path, NULL, NULL));
    }
    pn_train_options o;
    pn_train_options_default(&o);
    o.data_dir = dir; o.out = model; o.cache_dir = cache;
    o.model.width = 16; o.model.n_block = 1; o.model.k_eig = 16; o.model.latent = 8;
    o.model.dec_width = 32; o.model.dec_layers = 2; o.model.dropout = 0;
    o.lr = 3e-3; o.train_subjects = "s1"; o.val_every = 0; o.steps = 300;
    pn_train_result r;
    CHECK_OK(t, pn_train(&o, &r));
    pn_model M;
    CHECK_OK(t, pn_model_load(&M, model, NULL));
    pn_operators oX, oY;
    pn_operators_opts oo;
    pn_operators_opts_default(&oo);
    oo.K = M.cfg.k_eig;
    CHECK_OK(t, pn_operators_init(&oX, &X, &oo));
    bend(&X, &Y, 0.6);   /* pose p4 */
    CHECK_OK(t, pn_operators_init(&oY, &Y, &oo));
    pn_edit e;
    CHECK_OK(t, pn_edit_init(&e, &M, &X, &oX));
    pn_real z[8];
    CHECK_OK(t, pn_edit_code(&e, &Y, &oY, z));
    double *mask = pn_malloc_array((size_t)X.nf, 8), *soft = pn_malloc_array((size_t)X.nf, 8);
    for (int f = 0; f < X.nf; f++) {
        double cy = 0;
        for (int c = 0; c < 3; c++) cy += X.V[3 * X.F[3 * f + c] + 1] / 3;
        mask[f] = cy > PIVOT;
    }
    CHECK_OK(t, pn_mask_soften(&X, mask, 0.3, soft));
    double *V = pn_malloc_array((size_t)X.nv * 3, 8);
    double motion = mean_dist(Y.V, X.V, &X, 1);
    pn_edit_locality L[4];
    const char *names[4] = {"residual binary", "plain binary", "residual soft", "plain soft"};
    for (int c = 0; c < 4; c++) {
        pn_edit_mode mode = c % 2 ? PN_EDIT_PLAIN : PN_EDIT_RESIDUAL;
        CHECK_OK(t, pn_edit_partial(&e, NULL, z, 1.0, c < 2 ? mask : soft, mode, V));
        CHECK_OK(t, pn_edit_locality_compute(&X, V, Y.V, mask, 0, 8, &L[c]));
        double err = mean_dist(V, Y.V, &X, 1), out = mean_dist(V, X.V, &X, 0);
        char what[96];
        snprintf(what, sizeof what, "%s: finger error / motion", names[c]);
        pn_test_note_error(t, what, err / motion);
        if (c == 0) {
            /* the finger reproduces the pose: its error is a small part of its motion */
            CHECK(t, err < 0.25 * motion, "%s: finger error %.4g vs motion %.4g", names[c], err,
                  motion);
            /* away from the mask the body barely moves */
            CHECK(t, out < 0.05 * motion, "%s: body moved %.4g vs finger motion %.4g", names[c],
                  out, motion);
            CHECK(t, L[c].ratio_out_in < 0.1, "%s: outside/inside displacement %.4f", names[c],
                  L[c].ratio_out_in);
        }
        fprintf(stderr, "  %-16s finger err/motion %.4f  body %.5f  out/in %.4f  jump border %.3f "
                "deg (true %.3f, error %.3f)\n", names[c], err / motion, out,
                L[c].ratio_out_in, L[c].jump_border_deg, L[c].ref_jump_border_deg,
                L[c].angle_err_border_deg);
    }
    /* the soft mask smooths the border: a smaller normal-angle change across it */
    CHECK(t, L[2].jump_border_deg < L[0].jump_border_deg, "soft border jump %.3f deg, binary "
          "%.3f", L[2].jump_border_deg, L[0].jump_border_deg);
    CHECK(t, L[0].ratio_out_in <= L[1].ratio_out_in * 1.05,
          "residual (%.4f) should be at least as local as plain (%.4f)", L[0].ratio_out_in,
          L[1].ratio_out_in);
    pn_free(V); pn_free(mask); pn_free(soft);
    pn_edit_free(&e);
    pn_operators_free(&oX);
    pn_operators_free(&oY);
    pn_model_free(&M);
    pn_mesh_free(&X);
    pn_mesh_free(&Y);
}
