/* src/model/metrics.h — evaluation metrics of the paper (docs/design.md §8) on vertex sets.
 *
 * A: na x 3, B: nb x 3 (row-major double).  Euclidean distances; brute force O(na nb), which is
 * milliseconds at the sizes of the data sets (800–7000 vertices), parallel over points (OpenMP).
 *   Hausdorff  HD(A, B) = max( max_a min_b |a - b|, max_b min_a |a - b| )      (not squared)
 *   Chamfer    CD(A, B) = (1/|A|) sum_a min_b |a - b|^2 + (1/|B|) sum_b min_a |a - b|^2
 *              (squared, symmetric, the sum of the two means: the most common convention)
 */
#ifndef PN_MODEL_METRICS_H
#define PN_MODEL_METRICS_H

#include <stdint.h>

double pn_hausdorff_distance(const double *A, int na, const double *B, int nb);
double pn_chamfer_distance(const double *A, int na, const double *B, int nb);

/* Per-vertex squared error (1/n) sum_v |A_v - B_v|^2 over n vertices (squared mesh units).  With
 * centre = 1 both sets are first centred (their own mean subtracted: full deformations, whose
 * translation is arbitrary); 0 compares positions as they are (anchored partial edits). */
double pn_mse_vertex(const double *A, const double *B, int n, int centre);

/* The same split by a vertex selection: *in over the vertices with sel[v] != 0, *out over the
 * others (NaN when a side is empty).  Not centred. */
void pn_mse_vertex_split(const double *A, const double *B, int n, const uint8_t *sel, double *in,
                         double *out);

/* Distortion of a deformed mesh A against a reference B on the same connectivity F (nf x 3):
 *   edge    mean over the edges of the faces (each face edge once per face) of |l_A / l_B - 1|
 *   area    mean over faces of |area_A / area_B - 1|
 *   normal  mean over faces of the angle between the unit normals of A and B, in degrees
 * Dimensionless (ratios) and degrees; 0 for A = B.  Edges and faces with zero length or area in B
 * are skipped.  sel (nf, may be NULL) restricts the means to the faces with sel[t] != 0. */
typedef struct pn_distortion { double edge, area, normal_deg; } pn_distortion;
pn_distortion pn_mesh_distortion(const double *A, const double *B, const int32_t *F, int nf,
                                 const uint8_t *sel);

#endif
