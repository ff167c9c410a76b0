/* src/synth/field.h — the implicit surface of an identity and its polygonisation.
 *
 * Field: f(p) = -k ln Σ_i exp(-d_i(p)/k), a smooth union (soft minimum, width k = skel->blend) of
 * the signed distances d_i of the identity's primitives (round cones, ellipsoids), evaluated as
 * d_min - k ln Σ exp(-(d_i - d_min)/k).  f < 0 inside, f > 0 outside, |∇f| ≈ 1 near the surface.
 * Polygonisation: marching tetrahedra on a regular grid (each cube split into the 6 Kuhn
 * tetrahedra around its main diagonal, so neighbouring cubes agree on face diagonals), giving a
 * manifold, consistently outward-oriented triangulation of the piecewise-linear zero set.  For
 * open skeletons the grid starts exactly on the cut plane y = cut_y, so the surface ends there in
 * boundary loops lying in that plane.
 * Shape legend: np primitives, nb bones; V nv×3, F nf×3.
 */
#ifndef PN_SYNTH_FIELD_H
#define PN_SYNTH_FIELD_H

#include "synth/skeleton.h"

/* Signed distance to primitive i of id (metres; negative inside). */
double pn_synth_prim_distance(const pn_synth_identity *id, int i, const double *p);

/* The smooth-union field at p. */
double pn_synth_field(const pn_synth_identity *id, const double *p);

/* Per-bone distance: db[b] = min over b's primitives of their signed distance (nb entries);
 * returns the index of the nearest bone (the lowest index on ties). */
int pn_synth_bone_distances(const pn_synth_identity *id, const double *p, double *db);

/* Moves p onto f = 0 by up to `iters` Newton steps along the (central-difference) gradient.
 * in_plane: keep p[1] fixed (boundary vertices of an open surface stay on the cut plane). */
void pn_synth_field_project(const pn_synth_identity *id, double *p, int in_plane, int iters);

/* Marching tetrahedra of the field on a grid of spacing h (metres), origin shifted by
 * shift[0..2]·h (fractions in [0, 1); shift[1] is ignored for open skeletons, whose grid starts on
 * the cut plane).  Fills a zeroed *m (free with pn_mesh_free).  Fails with PN_ERR_INVALID when
 * the grid would exceed 2^26 nodes (h too small for the shape), PN_ERR_NOMEM otherwise. */
pn_status pn_synth_polygonise(pn_mesh *m, const pn_synth_identity *id, double h,
                              const double *shift);

#endif
