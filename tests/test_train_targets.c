/* tests/test_train_targets.c — recipe options that change what a step sees: identity pairs
 * (--identity), in-betweens toward the template (--blend-rest), the loss scale (--loss-scale). */
#include "test_train_util.h"
#include "core/fileio.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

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
                "blend_rest (a probability) 2 must be in [0, 1]");
    pn_free(g);
}

/* 1 when the n bytes at p contain the k bytes of w. */
static int has_bytes(const unsigned char *p, size_t n, const char *w, size_t k) {
    for (size_t i = 0; i + k <= n; i++)
        if (!memcmp(p + i, w, k)) return 1;
    return 0;
}

/* The first step's grad_norm (a JSONL log's line "step": 1), or -1. */
static double first_grad_norm(const char *model, double *loss) {
    char path[1800], line[1024];
    snprintf(path, sizeof path, "%s.log.jsonl", model);
    FILE *f = fopen(path, "r");
    double g = -1;
    while (f && fgets(line, sizeof line, f)) {
        const char *p = strstr(line, "\"grad_norm\": "), *l = strstr(line, "\"loss\": ");
        if (!strncmp(line, "{\"step\": 1,", 11) && p && l) {
            g = strtod(p + 13, NULL);
            *loss = strtod(l + 8, NULL);
        }
    }
    if (f) fclose(f);
    return g;
}

/* --loss-scale S: the optimiser sees S x the gradient (S = 2^10 scales floats exactly), the
 * logged loss stays the unscaled one, the checkpoint records S, and a scale <= 0 is refused. */
PN_TEST(train, loss_scale_scales_the_gradient_only) {
    const char *dir = pn_test_tmp_path(t, "set");
    char cache[1700], a[1700], b[1700];
    cache_and_model_paths(t, cache, a, b);
    if (!write_set(t, dir)) return;
    pn_train_options o;
    pn_train_result r;
    small_options(&o, dir, a, cache);
    o.steps = 2;
    o.clip = 0;
    CHECK_OK(t, pn_train(&o, &r));
    o.out = b;
    o.loss_scale = 1024;
    CHECK_OK(t, pn_train(&o, &r));
    double la = 0, lb = 0, ga = first_grad_norm(a, &la), gb = first_grad_norm(b, &lb);
    CHECK(t, ga > 0 && fabs(gb / ga - 1024) <= 1e-5 * 1024,   /* logged with %.6g */
          "grad_norm of step 1: %.17g unscaled, %.17g scaled (ratio %.17g)", ga, gb, gb / ga);
    CHECK(t, la > 0 && la == lb, "logged loss of step 1: %.17g and %.17g", la, lb);
    unsigned char *hdr = NULL;
    size_t n = 0;
    CHECK_OK(t, pn_read_file(b, 1 << 20, &hdr, &n));
    CHECK(t, hdr && has_bytes(hdr, n, "\"train.loss_scale\"", 18),
          "the checkpoint records train.loss_scale");
    pn_free(hdr);
    CHECK_OK(t, pn_read_file(a, 1 << 20, &hdr, &n));
    CHECK(t, hdr && !has_bytes(hdr, n, "\"train.loss_scale\"", 18),
          "a scale of 1 is not recorded (earlier checkpoints' bytes stand)");
    pn_free(hdr);
    o.loss_scale = 0;
    CHECK_FAILS(t, pn_train(&o, &r), PN_ERR_INVALID, "loss_scale 0 must be positive");
}
