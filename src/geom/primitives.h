/* src/geom/primitives.h — small analytic meshes and midpoint subdivision (tests, benchmarks,
 * demos).
 *
 * Icosphere: the icosahedron, subdivided `level` times at edge midpoints pushed to the sphere:
 * nv = 10 * 4^level + 2, nf = 20 * 4^level, outward (counter-clockwise) faces.  Grid patch: an
 * nx x ny lattice on [0, sx] x [0, sy] in the plane z = 0, each cell split along alternating
 * diagonals, normals +z.  Midpoint subdivision: every triangle split in four at its edge midpoints
 * (positions not smoothed): nv' = nv + ne, nf' = 4 nf; vertex order = old vertices first, then one
 * new vertex per edge in order of first appearance.  Shape legend: nv, nf; V nv x 3; F nf x 3.
 * All outputs are allocated here (free with pn_mesh_free); failures leave them zeroed.
 */
#ifndef PN_GEOM_PRIMITIVES_H
#define PN_GEOM_PRIMITIVES_H

#include "mesh/mesh.h"

pn_status pn_icosphere(pn_mesh *m, int level, double radius);              /* 0 <= level <= 7 */
pn_status pn_grid_patch(pn_mesh *m, int nx, int ny, double sx, double sy); /* nx, ny >= 2 */
pn_status pn_tetrahedron(pn_mesh *m); /* regular, edge sqrt(8), centred at the origin */
pn_status pn_subdivide_midpoint(pn_mesh *out, const pn_mesh *in);
/* Latitude/longitude ellipsoid with semi-axes a (x), b (y, the pole axis), c (z): two poles and
 * nlat - 1 rings of nu vertices, ring j turned by twist * j radians (so the triangles are not all
 * aligned): nv = nu (nlat - 1) + 2, nf = 2 nu (nlat - 1), outward faces.  nu >= 3, nlat >= 2. */
pn_status pn_uv_ellipsoid(pn_mesh *m, int nu, int nlat, double a, double b, double c, double twist);

#endif
