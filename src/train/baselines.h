/* src/train/baselines.h — the baselines of the experiments (experiment.h, docs/metrics.md).
 *
 * Shape legend: nv, nf of X; positions nv x 3 row-major double; masks nf doubles in [0, 1].
 */
#ifndef PN_TRAIN_BASELINES_H
#define PN_TRAIN_BASELINES_H

#include "core/pn.h"
#include "geom/arap.h"

/* Linear vertex interpolation V = (1 - t) A + t B (n vertices; V may alias neither). */
void pn_baseline_linear(double *V, const double *A, const double *B, int n, double t);

/* ARAP partial deformation ("localized ARAP"): the vertices of no masked face (m < 0.5) fixed at
 * X; the handle — floor(10 %) (at least 1) of the masked vertices (vertices of faces with
 * m >= 0.5) with the largest edge-path distance (pn_edit_edge_distances) to the mask's border
 * (masked vertices that also belong to an unmasked face), ties by vertex order — constrained to
 * the full pose Y; the other masked vertices free (geom/arap.h, default options).  V: nv x 3
 * written.  n_handle (may be NULL) receives the handle size.  A mask that covers the whole mesh
 * has no border: the distances are then infinite and the first 10 % of the masked vertices form
 * the handle.  Errors: those of pn_arap_deform (a component without fixed vertex), NOMEM. */
pn_status pn_baseline_arap_partial(const pn_mesh *X, const pn_mesh *Y, const double *m, double *V,
                                   int *n_handle, pn_arap_info *info);

#endif
