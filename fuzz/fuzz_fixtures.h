/* fuzz/fuzz_fixtures.h — the fixed objects the harnesses read files for, shared with the corpus
 * generator (fuzz/make_corpus.c) so that the committed seeds match them. */
#ifndef PN_FUZZ_FIXTURES_H
#define PN_FUZZ_FIXTURES_H

#include "geom/operators.h"
#include "geom/primitives.h"
#include "model/model.h"

/* The model of the checkpoint and training-state harnesses: every part present, tiny. */
static inline pn_model_config fuzz_model_config(void) {
    pn_model_config c = pn_model_config_default();
    c.width = 4;
    c.n_block = 1;
    c.k_eig = 4;
    c.latent = 4;
    c.spectral_s = 2;
    c.dec_width = 4;
    c.dec_layers = 1;
    c.dec_groups = 2;
    c.dropout = 0;
    return c;
}
#define FUZZ_SEED 7

/* The mesh of the operator-cache and painted-mask harnesses: an icosahedron (12 vertices, 20
 * faces), operators with K = 4. */
static inline pn_status fuzz_mesh(pn_mesh *m) { return pn_icosphere(m, 0, 1.0); }
static inline void fuzz_ops_opts(pn_operators_opts *o) {
    pn_operators_opts_default(o);
    o->K = 4;
}

#endif
