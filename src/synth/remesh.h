/* src/synth/remesh.h — cleaning a polygonised implicit surface: isotropic remeshing onto f = 0.
 *
 * Botsch–Kobbelt isotropic remeshing towards a target edge length L: split edges longer than
 * 4/3 L, collapse edges shorter than 4/5 L (link condition, no normal flips, no new edge longer
 * than 4/3 L), flip edges towards valence 6 (4 on the boundary), tangential relaxation, and
 * projection of every vertex back onto the implicit surface by Newton steps (boundary vertices of
 * an open surface slide along the boundary and stay on the cut plane).  A final quality phase
 * flips non-Delaunay edges and removes triangles with an angle below `min_angle_deg` (collapse
 * their shortest edge, or flip their longest one).  Operations run in passes over independent
 * sets (an operation locks the vertices whose neighbourhoods it changes), in face order, so the
 * result is a deterministic function of the input.  Orientation is preserved; only the largest
 * connected component is kept.
 * Shape legend: V nv×3, F nf×3.
 */
#ifndef PN_SYNTH_REMESH_H
#define PN_SYNTH_REMESH_H

#include "synth/skeleton.h"

typedef struct pn_synth_quality {
    double min_angle_deg; /* smallest triangle angle */
    double min_area_rel;  /* smallest triangle area / (√3/4 L²) */
    double mean_edge;     /* metres */
} pn_synth_quality;

/* Remeshes *m in place (its V and F are replaced; m must come from pn_synth_polygonise of id or
 * be another manifold oriented triangulation of id's surface).  L: target edge length (metres);
 * iters: remeshing iterations (8 is plenty).  Fails with PN_ERR_NOMEM (m is then freed). */
pn_status pn_synth_remesh(pn_mesh *m, const pn_synth_identity *id, double L, int iters,
                          double min_angle_deg);

/* Angle and area statistics of m relative to the edge length L. */
void pn_synth_quality_of(pn_synth_quality *q, const pn_mesh *m, double L);

#endif
