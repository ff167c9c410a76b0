/* src/nn/adam.h — Adam and AdamW with PyTorch's exact semantics (torch.optim.Adam / AdamW).
 *
 * At step t (1-based), for every parameter x with gradient g:
 *   Adam  (weight_decay = wd):  g <- g + wd x                      (L2, coupled)
 *   AdamW (weight_decay = wd):  x <- x (1 - lr wd)                 (decoupled, before the update)
 *   m <- b1 m + (1 - b1) g;   v <- b2 v + (1 - b2) g^2
 *   x <- x - (lr / (1 - b1^t)) * m / (sqrt(v) / sqrt(1 - b2^t) + eps)
 * eps is added after the square root of the bias-corrected v (PyTorch's placement).  The moments
 * m and v mirror the flat parameter buffer (nn/params.h) element for element.
 * Shape legend: n = number of parameters (P->total).
 */
#ifndef PN_NN_ADAM_H
#define PN_NN_ADAM_H

#include "core/pn.h"

typedef struct pn_adam {
    double lr, beta1, beta2, eps, weight_decay;
    int decoupled; /* 1: AdamW, 0: Adam */
    long t;        /* steps taken */
    long n;
    pn_real *m, *v; /* n each (zeroed by init) */
} pn_adam;

/* Allocates zeroed moments for n parameters.  PyTorch defaults: lr 1e-3, betas (0.9, 0.999),
 * eps 1e-8, weight_decay 0 (Adam) / 1e-2 (AdamW).  Fails with PN_ERR_INVALID for lr < 0, betas
 * outside [0, 1), eps < 0, weight_decay < 0 (as torch.optim does), or PN_ERR_NOMEM. */
pn_status pn_adam_init(pn_adam *a, long n, double lr, double beta1, double beta2, double eps,
                       double weight_decay, int decoupled);
/* One step over the n parameters x with gradients g (not modified). */
void pn_adam_step(pn_adam *a, pn_real *x, const pn_real *g);
void pn_adam_free(pn_adam *a);

#endif
