/* src/nn/params.c — flat parameter buffer, named tensor table, PyTorch default init.
 *
 * Shape legend: total = number of scalars over all tensors; each tensor is a contiguous
 * row-major slice [offset, offset + numel) of data (and of grad).
 */
#include "nn/params.h"
#include "core/rng.h"

#include <math.h>
#include <string.h>

pn_status pn_params_add(pn_params *P, const char *name, int ndim, const int *shape,
                        pn_param_init init, int fan_in, long *offset) {
    PN_ASSERT(P && name && !P->data);
    if (ndim < 1 || ndim > PN_PARAM_MAX_DIM)
        return PN_FAIL(PN_ERR_INVALID, "parameter %s: %d dimensions (1..%d allowed)", name, ndim,
                       PN_PARAM_MAX_DIM);
    if (pn_params_find(P, name))
        return PN_FAIL(PN_ERR_INVALID, "parameter %s registered twice", name);
    long numel = 1;
    for (int d = 0; d < ndim; d++) {
        if (shape[d] <= 0)
            return PN_FAIL(PN_ERR_INVALID, "parameter %s: dimension %d is %d", name, d, shape[d]);
        numel *= shape[d];
    }
    if (init == PN_PARAM_INIT_UNIFORM && fan_in <= 0)
        return PN_FAIL(PN_ERR_INVALID, "parameter %s: uniform init needs fan_in > 0", name);
    if (P->n == P->cap) {
        int cap = P->cap ? 2 * P->cap : 32;
        pn_param_tensor *t = pn_realloc(P->t, (size_t)cap * sizeof *t);
        if (!t) return PN_ERR_NOMEM;
        P->t = t;
        P->cap = cap;
    }
    pn_param_tensor *t = &P->t[P->n];
    memset(t, 0, sizeof *t);
    if (!(t->name = pn_strdup(name))) return PN_ERR_NOMEM;
    t->ndim = ndim;
    memcpy(t->shape, shape, (size_t)ndim * sizeof *shape);
    t->offset = P->total;
    t->numel = numel;
    t->init = init;
    t->fan_in = fan_in;
    P->n++;
    P->total += numel;
    if (offset) *offset = t->offset;
    return PN_OK;
}

pn_status pn_params_alloc(pn_params *P) {
    PN_ASSERT(!P->data);
    P->data = pn_calloc((size_t)P->total + 1, sizeof *P->data);
    P->grad = pn_calloc((size_t)P->total + 1, sizeof *P->grad);
    if (!P->data || !P->grad) {
        pn_free(P->data);
        pn_free(P->grad);
        P->data = P->grad = NULL;
        return PN_ERR_NOMEM;
    }
    return PN_OK;
}

void pn_params_init_values(pn_params *P, uint64_t seed) {
    PN_ASSERT(P->data);
    pn_rng rng;
    pn_rng_init(&rng, seed);
    for (int i = 0; i < P->n; i++) {
        const pn_param_tensor *t = &P->t[i];
        pn_real *x = P->data + t->offset;
        double bound = t->fan_in > 0 ? 1.0 / sqrt((double)t->fan_in) : 0;
        for (long k = 0; k < t->numel; k++) {
            switch (t->init) {
            case PN_PARAM_INIT_UNIFORM:
                x[k] = (pn_real)pn_rng_range(&rng, -bound, bound);
                break;
            case PN_PARAM_INIT_ZEROS:
                x[k] = 0;
                break;
            case PN_PARAM_INIT_ONES:
                x[k] = 1;
                break;
            }
        }
    }
}

const pn_param_tensor *pn_params_find(const pn_params *P, const char *name) {
    for (int i = 0; i < P->n; i++)
        if (strcmp(P->t[i].name, name) == 0) return &P->t[i];
    return NULL;
}

void pn_params_zero_grad(pn_params *P) {
    if (P->grad) memset(P->grad, 0, (size_t)P->total * sizeof *P->grad);
}

void pn_params_scale_grad(pn_params *P, double s) {
    for (long i = 0; i < P->total; i++) P->grad[i] = (pn_real)(P->grad[i] * s);
}

double pn_params_grad_norm(const pn_params *P) {
    double acc = 0;
    for (long i = 0; i < P->total; i++) acc += (double)P->grad[i] * P->grad[i];
    return sqrt(acc);
}

double pn_params_clip_grad_norm(pn_params *P, double max_norm) {
    double norm = pn_params_grad_norm(P);
    double coef = max_norm / (norm + 1e-6);
    if (coef < 1) pn_params_scale_grad(P, coef);
    return norm;
}

void pn_params_free(pn_params *P) {
    if (!P) return;
    for (int i = 0; i < P->n; i++) pn_free(P->t[i].name);
    pn_free(P->t);
    pn_free(P->data);
    pn_free(P->grad);
    memset(P, 0, sizeof *P);
}
