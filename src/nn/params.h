/* src/nn/params.h — all network parameters in one flat buffer, with named tensor views.
 *
 * A pn_params is a table of tensors (name, shape, offset) carved from one pn_real buffer `data`;
 * the gradient buffer `grad` mirrors it element for element (and the optimiser moments mirror it
 * again, see nn/adam.h), so zero-grad is a memset, an optimiser step is one loop and a checkpoint
 * is a header plus the tensors.  Layers keep offsets, not pointers: a view is P->data + offset
 * (and its gradient P->grad + offset).
 *
 * Life cycle: pn_params_add (layout, any number of times) -> pn_params_alloc (buffers, zeroed)
 * -> pn_params_init_values (PyTorch default initialisation) -> use -> pn_params_free.
 * Names mirror the reference's PyTorch module names (e.g.
 * "encoder.block_0.diffusion.diffusion_time"). Shapes follow PyTorch: nn.Linear weight is out x in,
 * bias out.
 */
#ifndef PN_NN_PARAMS_H
#define PN_NN_PARAMS_H

#include "core/pn.h"

#define PN_PARAM_MAX_DIM 4

typedef enum pn_param_init {
    PN_PARAM_INIT_UNIFORM = 0, /* U(-1/sqrt(fan_in), 1/sqrt(fan_in)): nn.Linear weight and bias */
    PN_PARAM_INIT_ZEROS = 1,   /* diffusion times, GroupNorm beta, zero-initialised heads */
    PN_PARAM_INIT_ONES = 2,    /* GroupNorm gamma */
} pn_param_init;

typedef struct pn_param_tensor {
    char *name; /* owned */
    int ndim;
    int shape[PN_PARAM_MAX_DIM];
    long offset; /* into data / grad */
    long numel;
    pn_param_init init;
    int fan_in; /* for PN_PARAM_INIT_UNIFORM */
} pn_param_tensor;

typedef struct pn_params {
    int n, cap;
    pn_param_tensor *t; /* n tensors in registration order (the checkpoint order) */
    long total;         /* sum of numel */
    pn_real *data;      /* total (NULL before pn_params_alloc) */
    pn_real *grad;      /* total */
} pn_params;

/* Appends a tensor to the layout; *offset receives its offset.  Only before pn_params_alloc
 * (asserted).  Fails with PN_ERR_INVALID on a duplicate name or a bad shape, PN_ERR_NOMEM. */
pn_status pn_params_add(pn_params *P, const char *name, int ndim, const int *shape,
                        pn_param_init init, int fan_in, long *offset);
/* Allocates data and grad (total elements each, zeroed). */
pn_status pn_params_alloc(pn_params *P);
/* Fills data by each tensor's rule; uniform draws come from one pn_rng seeded with seed, tensor
 * after tensor in registration order (so the values depend only on the layout and the seed). */
void pn_params_init_values(pn_params *P, uint64_t seed);
/* The tensor called name, or NULL. */
const pn_param_tensor *pn_params_find(const pn_params *P, const char *name);
/* grad = 0. */
void pn_params_zero_grad(pn_params *P);
/* grad *= s (e.g. 1/n to average a gradient accumulated over n samples). */
void pn_params_scale_grad(pn_params *P, double s);
/* Euclidean norm of the whole gradient (accumulated in double). */
double pn_params_grad_norm(const pn_params *P);
/* torch.nn.utils.clip_grad_norm_: if norm > max_norm, grad *= max_norm / (norm + 1e-6).
 * Returns the norm before clipping. */
double pn_params_clip_grad_norm(pn_params *P, double max_norm);
void pn_params_free(pn_params *P);

#endif
