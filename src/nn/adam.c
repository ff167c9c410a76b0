/* src/nn/adam.c — Adam / AdamW step (see adam.h for the update).
 *
 * Shape legend: n parameters.  Scalars of the update are computed in double, as PyTorch computes
 * bias corrections in Python floats; the per-element arithmetic follows torch's single-tensor
 * implementation (torch/optim/adam.py, _single_tensor_adam) operation by operation.
 */
#include "nn/adam.h"

#include <math.h>
#include <string.h>

#if PN_REAL_IS_DOUBLE
#define REAL_SQRT(x) sqrt(x)
#else
#define REAL_SQRT(x) sqrtf(x)
#endif

pn_status pn_adam_init(pn_adam *a, long n, double lr, double beta1, double beta2, double eps,
                       double weight_decay, int decoupled) {
    memset(a, 0, sizeof *a);
    if (!(lr >= 0) || !(eps >= 0) || !(weight_decay >= 0) || !(beta1 >= 0 && beta1 < 1) ||
        !(beta2 >= 0 && beta2 < 1))
        return PN_FAIL(PN_ERR_INVALID,
                       "adam: invalid hyper-parameters lr %g betas (%g, %g) eps %g weight_decay %g",
                       lr, beta1, beta2, eps, weight_decay);
    a->m = pn_calloc((size_t)n + 1, sizeof *a->m);
    a->v = pn_calloc((size_t)n + 1, sizeof *a->v);
    if (!a->m || !a->v) {
        pn_adam_free(a);
        return PN_ERR_NOMEM;
    }
    a->lr = lr;
    a->beta1 = beta1;
    a->beta2 = beta2;
    a->eps = eps;
    a->weight_decay = weight_decay;
    a->decoupled = decoupled;
    a->n = n;
    return PN_OK;
}

void pn_adam_step(pn_adam *a, pn_real *x, const pn_real *g) {
    a->t++;
    const double bc1 = 1 - pow(a->beta1, (double)a->t);
    const double bc2 = 1 - pow(a->beta2, (double)a->t);
    const pn_real step_size = (pn_real)(a->lr / bc1);
    const pn_real bc2_sqrt = (pn_real)sqrt(bc2);
    const pn_real b1 = (pn_real)a->beta1, b2 = (pn_real)a->beta2;
    const pn_real omb1 = (pn_real)(1 - a->beta1), omb2 = (pn_real)(1 - a->beta2);
    const pn_real wd = (pn_real)a->weight_decay, eps = (pn_real)a->eps;
    const pn_real decay = (pn_real)(1 - a->lr * a->weight_decay);
    const long n = a->n;
    const int decoupled = a->decoupled;
    pn_real *restrict xp = x, *restrict m = a->m, *restrict v = a->v;
    const pn_real *restrict gp = g;
    /* elementwise, so every thread count gives the same bytes; on the OpenMP threads because it
     * runs outside the parallel step (a serial 1M-parameter pass was ~10 % of a 2-thread step);
     * the state in local restrict pointers so that the loop vectorises (through `a` the compiler
     * reloaded them every element) */
#pragma omp parallel for simd schedule(static) if (n > 65536)
    for (long i = 0; i < n; i++) {
        pn_real gi = gp[i], xi = xp[i];
        if (decoupled)
            xi *= decay; /* AdamW: x *= 1 - lr wd */
        else
            gi = wd != 0 ? gi + wd * xi : gi;          /* Adam: g += wd x */
        const pn_real mi = m[i] * b1 + omb1 * gi;      /* m = b1 m + (1 - b1) g */
        const pn_real vi = v[i] * b2 + omb2 * gi * gi; /* v = b2 v + (1 - b2) g^2 */
        m[i] = mi;
        v[i] = vi;
        const pn_real denom = REAL_SQRT(vi) / bc2_sqrt + eps;
        xp[i] = xi - step_size * (mi / denom); /* x -= lr/bc1 * m / denom */
    }
}

void pn_adam_free(pn_adam *a) {
    if (!a) return;
    pn_free(a->m);
    pn_free(a->v);
    memset(a, 0, sizeof *a);
}
