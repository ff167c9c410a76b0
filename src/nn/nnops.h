/* src/nn/nnops.h — the per-mesh operators a DiffusionNet consumes, converted to pn_real.
 *
 * The geometry module computes operators in double (src/geom); the network runs in pn_real, so
 * pn_nn_ops_init copies them once per mesh into the network's precision, and precomputes what
 * the layers reuse: the mass-weighted eigenvectors diag(m) Phi and the transposes of gradX/gradY
 * (so that gradX^T du is a parallel row loop).  Eigenvector signs are taken as given: the
 * spectral aggregation (diffnet.h) relies on the sign convention of the operator bundle.
 *
 * Shape legend: nv vertices, nf faces, K eigenpairs, C channels.
 *   evals K, evecs nv x K (row-major, M-orthonormal: Phi^T diag(m) Phi = I), mass nv,
 *   gradX / gradY nv x nv sparse (tangent-gradient components), F nf x 3, farea nf.
 */
#ifndef PN_NN_NNOPS_H
#define PN_NN_NNOPS_H

#include "core/pn.h"
#include "linalg/sparse.h"

/* CSR matrix in pn_real (same layout as pn_csr). */
typedef struct pn_nn_sparse {
    int rows, cols;
    long nnz;
    long *rowptr; /* rows + 1 */
    int *col;     /* nnz */
    pn_real *val; /* nnz */
} pn_nn_sparse;

/* Two CSR matrices on one (union) pattern: A_x and A_y with an explicit zero where only the other
 * has an entry, so that one pass over X gives both products (gradX, gradY share their pattern
 * on a mesh: the same 1-ring). */
typedef struct pn_nn_sparse2 {
    int rows, cols;
    long nnz;
    long *rowptr;     /* rows + 1 */
    int *col;         /* nnz */
    pn_real *vx, *vy; /* nnz each */
} pn_nn_sparse2;

typedef struct pn_nn_ops {
    int nv, nf, K;
    pn_real *evals;                /* K */
    pn_real *evecs;                /* nv x K */
    pn_real *evecs_m;              /* nv x K: row v of evecs times mass[v] */
    pn_real *mass;                 /* nv */
    double mass_sum;               /* sum_v mass[v] */
    pn_nn_sparse gx, gy, gxT, gyT; /* nv x nv: gradX, gradY and their transposes */
    pn_nn_sparse2 gxy, gxyT;       /* (gradX, gradY) and (gradX^T, gradY^T) on one pattern */
    int32_t *F;                    /* nf x 3 (NULL when nf == 0) */
    long *vf_ptr;                  /* nv + 1: vertex v's faces are vf_face[vf_ptr[v] .. vf_ptr[v+1]) */
    int32_t *vf_face;              /* 3 nf: the faces around each vertex, in increasing order */
    pn_real *farea;                /* nf face areas, or NULL when not given */
    double area_sum;               /* sum_f farea[f] (0 when farea is NULL) */
} pn_nn_ops;

/* Copies and converts the operators into *o (overwritten; free with pn_nn_ops_free).
 *   evals K (K <= nv), evecs nv x K, mass nv (all > 0): required.
 *   gradX, gradY: nv x nv, required (both).
 *   F (nf x 3, indices in [0, nv)) and farea (nf, >= 0): optional (nf = 0, NULL); faces are needed
 *   for outputs at faces, farea additionally for the spectral aggregation.
 * Fails with PN_ERR_INVALID naming the operator and the numbers (wrong size, non-positive mass,
 * face index out of range, non-finite value), or PN_ERR_NOMEM; *o is left zeroed then. */
pn_status pn_nn_ops_init(pn_nn_ops *o, int nv, int K, const double *evals, const double *evecs,
                         const double *mass, const pn_csr *gradX, const pn_csr *gradY, int nf,
                         const int32_t *F, const double *farea);
void pn_nn_ops_free(pn_nn_ops *o);

/* Sign alignment for registered meshes (docs/design.md §4.3): flips every eigenvector k of o
 * (evecs and evecs_m) whose mass-weighted inner product with the same eigenvector of ref,
 * sum_v m_ref[v] Phi_o[v,k] Phi_ref[v,k], is negative, so that the spectral aggregation of a
 * pose Y and of its source X use consistently signed e^k.  Requires o->nv == ref->nv (same
 * vertex order) and o->K <= ref->K (asserted).  Returns the number of flipped vectors. */
int pn_nn_ops_align_signs(pn_nn_ops *o, const pn_nn_ops *ref);

/* Y = A X (accumulate = 0) or Y += A X (accumulate = 1).  X: A.cols x C, Y: A.rows x C.
 * Rows run on OpenMP threads above 64 Ki outputs (see docs/nn.md "Threading"). */
void pn_nn_spmm(const pn_nn_sparse *A, const pn_real *X, pn_real *Y, int C, int accumulate);
/* Rows [r0, r1) of U = A_x X and V = A_y X (overwritten), on the calling thread (the DiffusionNet
 * block calls it on its row tiles).  X: A.cols x C; U, V: A.rows x C (rows outside [r0, r1) are
 * not touched). */
void pn_nn_spmm2_rows(const pn_nn_sparse2 *A, const pn_real *X, pn_real *U, pn_real *V, int C,
                      int r0, int r1);
/* Y += A_x DU + A_y DV (Y: A.rows x C; DU, DV: A.cols x C); rows on OpenMP threads above 64 Ki
 * outputs.  With A = gxyT: Y += gradX^T DU + gradY^T DV. */
void pn_nn_spmm2_acc(const pn_nn_sparse2 *A, const pn_real *DU, const pn_real *DV, pn_real *Y,
                     int C);
/* Y += A^T X by scattering over the rows of A (serial): the naive twin of
 * pn_nn_spmm(A^T, X, Y, C, 1) with the precomputed transpose.  X: A.rows x C, Y: A.cols x C. */
void pn_nn_spmm_t_naive(const pn_nn_sparse *A, const pn_real *X, pn_real *Y, int C);

#endif
