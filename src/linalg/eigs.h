/* src/linalg/eigs.h — the K smallest eigenpairs of the generalised problem L phi = lambda M phi.
 *
 * L: n x n symmetric positive semi-definite (CSR, full storage); M = diag(mass), mass > 0.
 * Solved as the standard problem S psi = lambda psi with S = M^{-1/2} L M^{-1/2}, phi =
 * M^{-1/2} psi, so the phi are M-orthonormal: Phi^T M Phi = I.
 *   - ARPACK (dsaupd/dseupd, mode 1 on the operator (S - sigma I)^{-1} = M^{1/2} (L - sigma M)^{-1}
 *     M^{1/2}: shift-invert Lanczos) with a CHOLMOD factor of L - sigma M, sigma < 0 slightly below
 *     the spectrum, so L - sigma M is positive definite even though L is singular.
 *   - dense LAPACK dsyevr on S for small n (n <= PN_EIGS_DENSE_MAX_N or n < 3K + 1).
 * Shape legend: n vertices, K eigenpairs; evecs n x K row-major (row i = the K values at vertex i).
 *
 * Conventions of the result (both methods):
 *   - evals ascending, clipped at 0 (values in [-tiny, 0) become 0);
 *   - deterministic: ARPACK starts from a fixed seeded residual vector, so the same input gives
 *     bitwise-identical output (same machine, same thread count);
 *   - sign: vector 0 has a positive mass-weighted sum (sum_i m_i phi_0,i > 0; the constant vector
 *     of a connected mesh is positive); every other vector has its entry of largest |value|
 *     positive, ties (equal |value|) broken by the lowest vertex index.
 *
 * Failure policy (docs/design.md §2.5): when the factorisation or ARPACK fails, sigma is moved
 * further below 0 — sigma_k = sigma_0 (1 + 10 + ... + 10^k), the reference's cumulative shifts —
 * for at most PN_EIGS_MAX_ATTEMPTS attempts in all; then PN_ERR_NUMERIC with the last cause
 * (ARPACK info code and its meaning, "not positive definite", non-converged count).  Results with
 * a NaN, or a residual max_k ||L phi_k - lambda_k M phi_k|| / (||L||_1 ||phi_k||) above 1e-6, are
 * refused the same way.  Never returns silently wrong vectors.
 *
 * Threads: ARPACK is not reentrant; concurrent calls are serialised by a process-wide lock.
 * Its reorthogonalisation is many small dgemv calls, which a multi-threaded OpenBLAS on a busy
 * machine ran up to 10x slower (800 vertices, K = 64: 1.2 s instead of 0.1 s), so the ARPACK
 * run sets OpenBLAS to one thread (pn_set_blas_threads, core/pn.h) and restores the previous
 * count after it — a process-wide setting: BLAS calls made by other threads meanwhile run with
 * one thread too (slower, still correct).  include/pandas.h "Threads" documents it.
 */
#ifndef PN_LINALG_EIGS_H
#define PN_LINALG_EIGS_H

#include "core/pn.h"
#include "linalg/sparse.h"

#define PN_EIGS_DENSE_MAX_N  400
#define PN_EIGS_MAX_ATTEMPTS 5
/* ARPACK convergence tolerance (relative residual of the shift-inverted Ritz pairs).  The
 * reference asks for machine precision (tol 1e-20 / 0); 1e-12 needs ~3.5x fewer operator
 * applications for K = 64 and still gives residuals ~1e-12, which the final check verifies. */
#define PN_EIGS_TOL 1e-12

typedef enum pn_eigs_method {
    PN_EIGS_AUTO = 0,   /* dense for small n, ARPACK otherwise */
    PN_EIGS_DENSE = 1,  /* LAPACK dsyevr (O(n^3); any n >= K) */
    PN_EIGS_ARPACK = 2, /* shift-invert Lanczos (needs n > 2K + 1) */
} pn_eigs_method;

typedef struct pn_eigs_opts {
    int K;            /* number of eigenpairs, 1 <= K <= n */
    double sigma_rel; /* sigma_0 = -sigma_rel * mean(diag L) / mean(mass); default 1e-8 */
    pn_eigs_method method;
    int max_restarts; /* ARPACK restart limit (iparam[2]); 0 = default 1000 */
} pn_eigs_opts;

/* K = 64, sigma_rel = 1e-8, PN_EIGS_AUTO, max_restarts 0 (= 1000). */
void pn_eigs_opts_default(pn_eigs_opts *o);

typedef struct pn_eigs {
    int n, K;
    double *evals; /* K, ascending, >= 0 */
    double *evecs; /* n x K row-major, M-orthonormal */
    /* diagnostics */
    pn_eigs_method method;    /* the method used (DENSE or ARPACK) */
    int attempts;             /* 1 = first try succeeded */
    double sigma;             /* shift of the successful attempt (ARPACK) */
    int iterations;           /* ARPACK restart iterations (iparam[2]) */
    int n_op;                 /* operator applications (solves) */
    long factor_nnz;          /* fill of the CHOLMOD factor of L - sigma M */
    double max_residual;      /* max_k ||L phi - lambda M phi||_2 / (||L||_1 ||phi||_2) */
    double max_orth_error;    /* max |Phi^T M Phi - I| */
    double t_factor, t_solve; /* seconds: factorisation (ARPACK path), eigensolve */
} pn_eigs;

/* Computes the K smallest eigenpairs (see the file comment).  L: n x n; mass: n, all > 0 and
 * finite.  *E is overwritten; on failure it is left zeroed.  Free with pn_eigs_free.
 * Errors: PN_ERR_INVALID (K out of range, mass <= 0, ARPACK forced with n too small),
 * PN_ERR_NUMERIC (see above), PN_ERR_NOMEM. */
pn_status pn_eigs_smallest(pn_eigs *E, const pn_csr *L, const double *mass,
                           const pn_eigs_opts *opts);
void pn_eigs_free(pn_eigs *E);

/* Checks given eigenpairs (evals K, evecs n x K row-major) against L and mass: the residual and
 * M-orthonormality measures above (written to *max_residual, *max_orth_error; either may be NULL)
 * and ascending order.  Used to refuse cached eigenpairs that do not fit the operators.  Fails
 * with PN_ERR_NUMERIC naming the pair, or PN_ERR_NOMEM. */
pn_status pn_eigs_verify(const pn_csr *L, const double *mass, const double *evals,
                         const double *evecs, int n, int K, double *max_residual,
                         double *max_orth_error);

#endif
