/* src/edit/mask.h — face masks of every kind: files (.npy index lists, 0/1 or float per face,
 * per-vertex arrays, text index lists, PLY vertex colours), geometric selections (sphere,
 * geodesic disc), dataset parts and named masks (named_masks.c), set operations, and soft masks
 * smoothed across the border by heat diffusion.
 *
 * A mask is nf doubles in [0, 1] (1 = edited).  Binary masks hold 0 and 1 only.
 * Vertex -> face rule (PN_MASK_ANY / ALL / MAJORITY): a face is selected when any / all / at least
 * two of its three vertices are (vertex values >= 0.5 count as selected).
 * Soft mask of width h: the vertex indicator m0_v (area fraction of v's faces in the mask) is
 * diffused by one implicit heat step (M + tau L) u = M m0 with tau = h^2 / 8 (so that the
 * transition from ~0.85 to ~0.15 spans about h across the border, L = cotan Laplacian, M =
 * lumped mass), and a face takes the mean of its three vertex values, clamped to [0, 1].
 * Geodesic distances are shortest paths along mesh edges (Dijkstra; exact on the edge graph,
 * an overestimate of the surface geodesic by a few percent on regular meshes).
 * Shape legend: nv, nf of the mesh; vertex arrays nv; face arrays nf.
 */
#ifndef PN_EDIT_MASK_H
#define PN_EDIT_MASK_H

#include "mesh/mesh.h"

typedef enum pn_mask_rule { PN_MASK_ANY = 0, PN_MASK_ALL = 1, PN_MASK_MAJORITY = 2 } pn_mask_rule;

/* "any", "all", "majority" -> rule; -1 when unknown. */
int pn_mask_rule_parse(const char *name);

/* Checks a mask for a mesh: finite, in [0, 1] ("mask.npy: face 12 has weight 1.5, outside [0,
 * 1]"), and not empty unless allow_empty ("mask.npy selects no face of the 1574").  name is
 * used in messages.  PN_ERR_INVALID. */
pn_status pn_mask_check(const double *m, int nf, const char *name, int allow_empty);
/* Number of faces with m >= 0.5, and 1 when every value is 0 or 1. */
int pn_mask_count(const double *m, int nf);
int pn_mask_is_binary(const double *m, int nf);

/* Reads a mask file for mesh X into m (nf, caller allocates): the one mask reader of every
 * command (docs/formats.md, "Face masks", states these rules exactly).  The type comes from the
 * content: .npy magic, PLY magic, an OBJ (first token a letter), else a text index list.
 *   .npy  shape (n), (n, 1) or (1, n); with L = nf (nv when vertex = 1):
 *         n = L, all values 0/1 (any dtype): flags;  n = L, float: weights in [0, 1];
 *         n != L and bool or all 0/1: a wrong-size flag mask (error naming file, n and L);
 *         n != L, float with a non-integral value: error;  otherwise an index list: integral,
 *         in [0, L), no index twice.  Per-vertex results become faces by rule.
 *   text  whitespace- or comma-separated indices, '#' comments: an index list (same checks).
 *   PLY / OBJ  a copy of X painted in vertex colours: vertices whose colour lies within tol
 *         (max channel difference) of rgb (or, when rgb is NULL, differs from the most frequent
 *         colour by more than tol) are selected, converted by rule.  Must have X's vertex count.
 * When n equals the other count (nv for a face mask, nf with vertex = 1) errors add the hint
 * "pass --vertex-mask" / "drop --vertex-mask".  Errors (PN_ERR_INVALID / PN_ERR_FORMAT /
 * PN_ERR_IO) name the file and the element.  Does not check emptiness (pn_mask_check). */
pn_status pn_mask_read(const char *path, const pn_mesh *X, int vertex, pn_mask_rule rule,
                       const uint8_t *rgb, int tol, double *m);

/* Writes m as .npy: binary masks as an int64 list of face indices (the reference code's
 * convention) unless flags = 1 (uint8 0/1 per face); non-binary masks as float64 per face. */
pn_status pn_mask_write(const char *path, const double *m, int nf, int flags);

/* vertex values vm (nv) -> face mask by rule. */
void pn_mask_from_vertices(const pn_mesh *X, const double *vm, pn_mask_rule rule, double *m);
/* Selected vertices: |V_v - c| <= radius, then rule.  Fails only for memory. */
pn_status pn_mask_sphere(const pn_mesh *X, const double c[3], double radius, pn_mask_rule rule,
                    double *m);
/* Selected vertices: edge-graph distance from vertex v0 <= radius, then rule.  Fails when v0 is
 * out of range. */
pn_status pn_mask_geodesic_disc(const pn_mesh *X, int v0, double radius, pn_mask_rule rule,
                                double *m);
/* Faces whose label equals value (labels nf). */
void pn_mask_from_labels(const int32_t *labels, int nf, int value, double *m);

struct pn_dataset;
/* A mask the dataset d names for its subject (index into d->subjects), for mesh X (that subject's
 * template, or a mesh of its connectivity) into m (nf, caller-allocated): part = 1, the faces of
 * part `name` (d->parts) in the subject's label file; part = 0, the named mask `name` of that
 * subject (the manifest's, or masks/ scanned), read by pn_mask_read with the majority rule.  The
 * one lookup of `pandas mask --part/--named` and of the editor's fills (src/serve).  Errors:
 * PN_ERR_INVALID "no part named 'x'", "subject s01 has no part labels", "no mask 'x' for subject
 * s01" (the dataset has no such mask: *file_error = 0), or the failure of reading the file it
 * names (*file_error = 1, the message names the file).  file_error may be NULL. */
pn_status pn_mask_from_dataset(const struct pn_dataset *d, int subject, const char *name, int part,
                               const pn_mesh *X, double *m, int *file_error);

/* Set operations, elementwise: union = max(a, b); difference = min(a, 1 - b);
 * intersection = min(a, b); complement = 1 - a.  out may alias a or b. */
void pn_mask_union(const double *a, const double *b, int nf, double *out);
void pn_mask_difference(const double *a, const double *b, int nf, double *out);
void pn_mask_intersection(const double *a, const double *b, int nf, double *out);
void pn_mask_complement(const double *a, int nf, double *out);

/* Grows a mask by edge-graph distance d > 0: the faces whose three vertices all lie within d of
 * a vertex of a selected face (m >= 0.5) are added (out = 1 there, m elsewhere; may alias m). */
pn_status pn_mask_grow(const pn_mesh *X, const double *m, double d, double *out);

/* Soft mask of width h (> 0, mesh units) from m (see above) into out (may alias m). */
pn_status pn_mask_soften(const pn_mesh *X, const double *m, double h, double *out);

/* Multi-source Dijkstra on the edge graph: d (nv) = distance to the nearest vertex with
 * src[v] != 0 (INFINITY when unreachable or no source). */
pn_status pn_edit_edge_distances(const pn_mesh *X, const uint8_t *src, double *d);

/* Mean edge length of X (0 when it has no faces). */
double pn_edit_mean_edge_length(const pn_mesh *X);

#endif
