/* src/geom/frames.h — face areas, face normals, vertex normals, per-vertex tangent frames.
 *
 * Reference-spec §2.2–2.3 (DiffusionNet): with c_f = (x1 - x0) x (x2 - x0),
 *   face area      A_f = |c_f| / 2;
 *   face normal    n_f = c_f / (|c_f| + 1e-6)            (the reference's 1e-6, not a unit vector
 *                                                          for tiny faces);
 *   vertex normal  n_v = s_v / max(|s_v|, 1e-10), s_v = sum over incident faces of c_f/|c_f|
 *                  (unweighted sum of unit face normals; faces with c_f = 0 contribute nothing);
 *   frame          a = (1,0,0) if |n.(1,0,0)| < 0.9 else (0,1,0); bX = a - (a.n) n,
 *                  bX /= (|bX| + 1e-6); bY = n x bX; frame_v = [bX; bY; n] (rows).
 * Departure (documented): a vertex whose normal sum vanishes (isolated vertex, or a fan whose
 * normals cancel exactly) gets n_v = (0, 0, 1) instead of the reference's random unit vector, so
 * results stay deterministic.  No NaN can come out of a validated (finite) mesh.
 * Shape legend: nv, nf counts; V nv x 3, F nf x 3; outputs caller-allocated.
 */
#ifndef PN_GEOM_FRAMES_H
#define PN_GEOM_FRAMES_H

#include "mesh/mesh.h"

/* area: nf (caller-allocated).  Zero for degenerate faces. */
void pn_face_areas(const pn_mesh *m, double *area);
/* N: nf x 3 (caller-allocated), n_f = c_f / (|c_f| + 1e-6). */
void pn_face_normals(const pn_mesh *m, double *N);
/* N: nv x 3 (caller-allocated), unit length (see the fallback above). */
void pn_vertex_normals(const pn_mesh *m, double *N);
/* frames: nv x 9 (caller-allocated): row-major 3x3 per vertex, rows bX, bY, n.  normals: nv x 3
 * unit vectors. */
void pn_vertex_frames(const double *normals, int nv, double *frames);

/* True when face f is treated as degenerate everywhere in src/geom: |c_f| <= 1e-12 * (longest
 * edge)^2 (zero area, or a sliver whose angles are below ~1e-12 rad).  Degenerate faces get zero
 * weight in L, M, G and the Poisson system. */
int pn_face_is_degenerate(const pn_mesh *m, int f);

#endif
