/* src/edit/locality.h — how local a partial deformation is (the paper's "restriction of the
 * deformation field" figure, as numbers) and how sharp it is at the mask border.
 *
 * Region: faces with region_t >= 0.5.  A vertex is inside when all its faces are in the region,
 * outside when none is, on the border otherwise.  Signed distance s_v: shortest edge-path length
 * to the nearest border vertex, negative inside, 0 on the border.  Displacement d_v = |V_v - X_v|.
 * Bins: s in [b h, (b + 1) h) for b = -n_side .. n_side - 1 (the last bins collect everything
 * beyond), h = bin width.
 * Normal-angle jump: for an edge shared by faces t1, t2, the change of their dihedral normal angle,
 * |angle(n^V_t1, n^V_t2) - angle(n^X_t1, n^X_t2)| in degrees; averaged over the border edges (t1 in
 * the region, t2 not) and, for reference, over the other edges inside and outside.
 * With a reference pose Yref (the ground truth of a registered target; may be NULL): the mean
 * error |V_v - Yref_v| inside / outside, and the border-angle error |angle^V - angle^Yref| per
 * border edge — the artefact a mask border adds beyond the articulation the pose really has.
 * Shape legend: nv, nf of X; V nv x 3; region nf.
 */
#ifndef PN_EDIT_LOCALITY_H
#define PN_EDIT_LOCALITY_H

#include "mesh/mesh.h"

#define PN_LOCALITY_MAX_SIDE 32

typedef struct pn_edit_locality {
    int    n_in, n_border, n_out;              /* vertices */
    double mean_in, mean_border, mean_out;     /* mean displacement */
    double max_out;
    double ratio_out_in;                       /* mean_out / mean_in (NaN when mean_in = 0) */
    double bin_width;
    int    n_side;                             /* bins each side of the border */
    double bin_mean[2 * PN_LOCALITY_MAX_SIDE]; /* bin i covers s in [(i - n_side) h, ...) */
    int    bin_count[2 * PN_LOCALITY_MAX_SIDE];
    int    n_border_edges;
    double jump_border_deg, jump_border_max_deg;  /* normal-angle jump on border edges */
    double jump_inside_deg, jump_outside_deg;     /* mean over the non-border edges */
    int    has_ref;                               /* the fields below are set (Yref given) */
    double err_in, err_border, err_out;           /* mean |V - Yref| */
    double ref_jump_border_deg;                   /* the normal-angle jump of Yref itself */
    double angle_err_border_deg, angle_err_border_max_deg, angle_err_inside_deg,
           angle_err_outside_deg;                 /* |angle^V - angle^Yref| */
} pn_edit_locality;

/* Computes the report for V (nv x 3) against X (and Yref, nv x 3, or NULL).  bin_width <= 0: twice the mean edge length; n_side in
 * [1, PN_LOCALITY_MAX_SIDE].  Fails with PN_ERR_INVALID when the region is empty or the whole
 * mesh (no border), PN_ERR_NOMEM. */
pn_status pn_edit_locality_compute(const pn_mesh *X, const double *V, const double *Yref,
                                   const double *region,
                                   double bin_width, int n_side, pn_edit_locality *out);

#endif
