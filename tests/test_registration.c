/* tests/test_registration.c — "registered" means the identical face list, not the vertex count
 * (docs/formats.md): a target with the template's vertex count but a shuffled vertex order (its
 * faces renumbered) is not registered, so the eigenvector signs are not aligned to the source
 * through unrelated vertices; a registered copy still is.
 */
#include "test_util.h"

#include "geom/operators.h"
#include "geom/primitives.h"
#include "mesh/mesh.h"
#include "model/model.h"

#include <string.h>

/* Y = X with vertex v moved to slot (v * 37 + 11) mod nv (a bijection for nv = 162) and every
 * face renumbered accordingly: the same surface, another face list. */
static pn_status shuffled(pn_mesh *Y, const pn_mesh *X) {
    pn_status s = pn_mesh_copy(Y, X);
    if (s != PN_OK) return s;
    for (int v = 0; v < X->nv; v++) {
        int p = (int)(((long)v * 37 + 11) % X->nv);
        memcpy(Y->V + 3 * p, X->V + 3 * v, 3 * sizeof *Y->V);
    }
    for (int i = 0; i < 3 * X->nf; i++) Y->F[i] = (int32_t)(((long)X->F[i] * 37 + 11) % X->nv);
    return PN_OK;
}

PN_TEST(mesh, registered_means_identical_faces) {
    pn_mesh X, C, S;
    CHECK_OK(t, pn_icosphere(&X, 2, 1.0));
    for (int v = 0; v < X.nv; v++) X.V[3 * v + 2] *= 0.6;   /* no symmetric eigenspaces */
    CHECK_OK(t, pn_mesh_copy(&C, &X));
    for (int v = 0; v < C.nv; v++) C.V[3 * v + 1] *= 1.2;   /* a registered pose */
    CHECK_OK(t, shuffled(&S, &C));
    CHECK(t, S.nv == X.nv && S.nf == X.nf, "the shuffled mesh keeps the counts");
    CHECK(t, pn_mesh_registered(&X, &C) == 1, "a registered copy is not registered");
    CHECK(t, pn_mesh_registered(&X, &S) == 0, "a shuffled vertex order counts as registered");

    pn_model_config c = pn_model_config_default();
    c.width = 4; c.n_block = 1; c.k_eig = 8; c.latent = 4; c.spectral_s = 2;
    c.dec_width = 8; c.dec_layers = 2; c.dec_groups = 2; c.dropout = 0;
    pn_model M;
    CHECK_OK(t, pn_model_init(&M, &c, 3));
    pn_operators_opts o;
    pn_operators_opts_default(&o);
    o.K = 8;
    pn_operators oX, oC, oS;
    CHECK_OK(t, pn_operators_init(&oX, &X, &o));
    CHECK_OK(t, pn_operators_init(&oC, &C, &o));
    CHECK_OK(t, pn_operators_init(&oS, &S, &o));
    pn_model_mesh mX, mC, mS;
    CHECK_OK(t, pn_model_mesh_init(&mX, &M, &X, &oX));
    CHECK_OK(t, pn_model_mesh_init(&mC, &M, &C, &oC));
    CHECK_OK(t, pn_model_mesh_init(&mS, &M, &S, &oS));
    /* aligned once, then every vector of the registered copy negated: alignment flips each back */
    pn_model_mesh_align_signs(&mC, &mX);
    for (long i = 0; i < (long)C.nv * mC.nn.K; i++) {
        mC.nn.evecs[i] = -mC.nn.evecs[i];
        mC.nn.evecs_m[i] = -mC.nn.evecs_m[i];
    }
    int flipped = pn_model_mesh_align_signs(&mC, &mX);
    CHECK(t, flipped == mC.nn.K, "registered: %d of %d vectors flipped back", flipped, mC.nn.K);
    /* every vector of the shuffled mesh negated too: an alignment through the vertex numbers
     * would flip some; the unregistered mesh must be left as it is */
    for (long i = 0; i < (long)S.nv * mS.nn.K; i++) {
        mS.nn.evecs[i] = -mS.nn.evecs[i];
        mS.nn.evecs_m[i] = -mS.nn.evecs_m[i];
    }
    size_t bytes = (size_t)S.nv * (size_t)mS.nn.K * sizeof *mS.nn.evecs;
    pn_real *before = pn_malloc(bytes);
    if (before) memcpy(before, mS.nn.evecs, bytes);
    int fs = pn_model_mesh_align_signs(&mS, &mX);
    CHECK(t, fs == 0 && before && !memcmp(before, mS.nn.evecs, bytes),
          "shuffled order: %d vectors flipped through unrelated vertices", fs);
    pn_free(before);
    pn_model_mesh_free(&mX);
    pn_model_mesh_free(&mC);
    pn_model_mesh_free(&mS);
    pn_operators_free(&oX);
    pn_operators_free(&oC);
    pn_operators_free(&oS);
    pn_model_free(&M);
    pn_mesh_free(&X);
    pn_mesh_free(&C);
    pn_mesh_free(&S);
}
