/* src/model/metrics.h — evaluation metrics of the paper (reference-spec §8) on vertex sets.
 *
 * A: na x 3, B: nb x 3 (row-major double).  Euclidean distances; brute force O(na nb), which is
 * milliseconds at the sizes of the data sets (800–7000 vertices), parallel over points (OpenMP).
 *   Hausdorff  HD(A, B) = max( max_a min_b |a - b|, max_b min_a |a - b| )      (not squared)
 *   Chamfer    CD(A, B) = (1/|A|) sum_a min_b |a - b|^2 + (1/|B|) sum_b min_a |a - b|^2
 *              (squared, symmetric, the sum of the two means: the most common convention)
 */
#ifndef PN_MODEL_METRICS_H
#define PN_MODEL_METRICS_H

double pn_hausdorff_distance(const double *A, int na, const double *B, int nb);
double pn_chamfer_distance(const double *A, int na, const double *B, int nb);

#endif
