/* tests/test_train_util.c — the small registered set and the small model options the training
 * tests share (test_train_util.h). */
#include "test_train_util.h"
#include "core/fileio.h"
#include "geom/primitives.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

/* Pose k of a subject: bend the upper half around z by an angle, plus a bulge. */
static void pose(const pn_mesh *X, pn_mesh *Y, double bend, double bulge) {
    for (int v = 0; v < X->nv; v++) {
        const double *p = X->V + 3 * v;
        double w = p[1] > 0 ? p[1] : 0, a = bend * w;
        Y->V[3 * v] = cos(a) * p[0] - sin(a) * p[1] + bulge * p[0] * w;
        Y->V[3 * v + 1] = sin(a) * p[0] + cos(a) * p[1];
        Y->V[3 * v + 2] = p[2] * (1 + bulge * w);
    }
}

/* DIR/templates/s1_rest.ply, s2_rest.ply and 6 poses each under DIR/poses. */
bool write_set(pn_test_ctx *t, const char *dir) {
    char path[2048];
    snprintf(path, sizeof path, "%s/templates", dir);
    CHECK_OK(t, pn_mkdir_p(path));
    snprintf(path, sizeof path, "%s/poses", dir);
    CHECK_OK(t, pn_mkdir_p(path));
    for (int s = 1; s <= 2; s++) {
        pn_mesh X, Y;
        if (pn_uv_ellipsoid(&X, 12, 8, 0.5 + 0.1 * s, 1.0, 0.4, 0.3) != PN_OK) return false;
        snprintf(path, sizeof path, "%s/templates/s%d_rest.ply", dir, s);
        CHECK_OK(t, pn_mesh_write(&X, path, NULL, NULL));
        CHECK_OK(t, pn_mesh_copy(&Y, &X));
        for (int k = 0; k < 6; k++) {
            pose(&X, &Y, 0.25 * (k - 2.5), 0.1 * (k % 3));
            snprintf(path, sizeof path, "%s/poses/s%d_p%d.ply", dir, s, k);
            CHECK_OK(t, pn_mesh_write(&Y, path, NULL, NULL));
        }
        pn_mesh_free(&X);
        pn_mesh_free(&Y);
    }
    return true;
}

/* The test's operator cache and two model paths (a.safetensors, b.safetensors) in its folder. */
void cache_and_model_paths(pn_test_ctx *t, char cache[1700], char a[1700], char b[1700]) {
    snprintf(cache, 1700, "%s", pn_test_tmp_path(t, "cache"));
    snprintf(a, 1700, "%s", pn_test_tmp_path(t, "a.safetensors"));
    snprintf(b, 1700, "%s", pn_test_tmp_path(t, "b.safetensors"));
}

void small_options(pn_train_options *o, const char *dir, const char *out, const char *cache) {
    pn_train_options_default(o);
    o->data_dir = dir;
    o->out = out;
    o->cache_dir = cache;
    o->model.width = 12;
    o->model.n_block = 1;
    o->model.k_eig = 12;
    o->model.latent = 8;
    o->model.dec_width = 16;
    o->model.dec_layers = 2;
    o->model.dropout = 0;
    o->lr = 3e-3;
    o->train_subjects = "s1,s2";
    o->val_subjects = NULL;
    o->val_every = 0;
}

