/* tests/test_train_targets.c — the recipe's target replacements: identity pairs (--identity)
 * and in-betweens toward the template (--blend-rest). */
#include "test_train_util.h"

#include <math.h>
#include <stdio.h>

/* Identity pairs (--identity): with probability 1 every target is its template, so the
 * untrained model (J = I) has zero reconstruction loss and zero gradient; in-betweens
 * (--blend-rest): with probability 1 every target is (1-t) Y + t X, whose identity error is
 * (1-t)^2 that of Y (centring is linear), so the loss of the untrained model falls strictly
 * between 0 and the plain target's, and another step draws another t. */
PN_TEST(train, identity_pairs_and_rest_blends) {
    const char *dir = pn_test_tmp_path(t, "set");
    char cache[1700], out[1700];
    snprintf(cache, sizeof cache, "%s", pn_test_tmp_path(t, "cache"));
    snprintf(out, sizeof out, "%s", pn_test_tmp_path(t, "g.safetensors"));
    if (!write_set(t, dir)) return;
    pn_train_options o;
    small_options(&o, dir, out, cache);
    long np = 0;
    pn_model_losses lp, li, lb, lb2;
    CHECK_OK(t, pn_train_pairs_gradient(&o, NULL, 0, 0, NULL, &np, &lp));
    if (!CHECK(t, np > 100, "parameters %ld", np)) return;
    pn_real *g = pn_malloc_array((size_t)np, sizeof *g);
    const int one[1] = {3};
    CHECK_OK(t, pn_train_pairs_gradient(&o, one, 1, 5, g, NULL, &lp));
    CHECK(t, lp.mse_vertex > 0, "a posed target has an error (%g)", lp.mse_vertex);
    o.identity_prob = 1;
    CHECK_OK(t, pn_train_pairs_gradient(&o, one, 1, 5, g, NULL, &li));
    double gm = 0;
    for (long k = 0; k < np; k++) gm = fmax(gm, fabs((double)g[k]));
    CHECK(t, li.mse_vertex < 1e-20 * lp.mse_vertex && gm < 1e-6,
          "identity pair: loss %g (plain %g), max |gradient| %g", li.mse_vertex, lp.mse_vertex, gm);
    o.identity_prob = 0;
    o.blend_rest_prob = 1;
    CHECK_OK(t, pn_train_pairs_gradient(&o, one, 1, 5, g, NULL, &lb));
    CHECK_OK(t, pn_train_pairs_gradient(&o, one, 1, 6, g, NULL, &lb2));
    CHECK(t, lb.mse_vertex > 0 && lb.mse_vertex < lp.mse_vertex,
          "in-between: loss %g, plain %g", lb.mse_vertex, lp.mse_vertex);
    CHECK(t, lb2.mse_vertex != lb.mse_vertex, "steps 5 and 6 draw other t (%g, %g)",
          lb.mse_vertex, lb2.mse_vertex);
    o.blend_rest_prob = 2;
    CHECK_FAILS(t, pn_train_pairs_gradient(&o, one, 1, 5, g, NULL, &lb), PN_ERR_INVALID,
                "rest-blend probability");
    pn_free(g);
}
