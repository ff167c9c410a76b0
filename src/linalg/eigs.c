/* src/linalg/eigs.c — K smallest eigenpairs of L phi = lambda M phi (ARPACK shift-invert, or
 * dense).
 *
 * S = M^{-1/2} L M^{-1/2}; psi eigenvectors of S (orthonormal), phi = M^{-1/2} psi (M-orthonormal).
 * ARPACK runs mode 1 on OP = (S - sigma I)^{-1} = M^{1/2} (L - sigma M)^{-1} M^{1/2}; its Ritz
 * values nu give lambda = sigma + 1/nu.  Shape legend: n unknowns, K pairs, ncv Lanczos vectors.
 */
#include "linalg/eigs.h"

#include "core/rng.h"
#include "linalg/chol.h"

#include <arpack/arpack.h>
#include <cblas.h>
#include <lapacke.h>
#include <math.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

/* ARPACK keeps Fortran SAVE state between reverse-communication calls: it is not reentrant, so
 * every ARPACK run in the process holds this lock. */
static pthread_mutex_t arpack_lock = PTHREAD_MUTEX_INITIALIZER;

#define RESIDUAL_MAX 1e-6

void pn_eigs_opts_default(pn_eigs_opts *o) {
    o->K = 64;
    o->sigma_rel = 1e-8;
    o->method = PN_EIGS_AUTO;
    o->max_restarts = 0;
}

void pn_eigs_free(pn_eigs *E) {
    if (!E) return;
    pn_free(E->evals);
    pn_free(E->evecs);
    memset(E, 0, sizeof *E);
}

/* ---- post-processing shared by both methods ------------------------------------------------ */

typedef struct {
    double lam;
    int k;
} pair;
static int by_lambda(const void *a, const void *b) {
    const pair *x = a, *y = b;
    if (x->lam != y->lam) return x->lam < y->lam ? -1 : 1;
    return (x->k > y->k) - (x->k < y->k);
}

/* lam: K values, Z: n x K column-major phi (already M-orthonormal).  Sorts ascending, clips at 0,
 * fixes signs, writes E->evals and E->evecs (row-major). */
static pn_status finish_pairs(pn_eigs *E, const double *lam, const double *Z, const double *mass) {
    const int n = E->n, K = E->K;
    pair *p = pn_malloc_array((size_t)K, sizeof *p);
    if (!p) return PN_ERR_NOMEM;
    for (int k = 0; k < K; k++) p[k] = (pair){lam[k], k};
    qsort(p, (size_t)K, sizeof *p, by_lambda);
    for (int r = 0; r < K; r++) {
        const double *z = Z + (size_t)p[r].k * n;
        double sgn = 1;
        if (r == 0) {
            double s = 0;
            for (int i = 0; i < n; i++) s += mass[i] * z[i];
            sgn = s < 0 ? -1 : 1;
        } else {
            int imax = 0;
            for (int i = 1; i < n; i++)
                if (fabs(z[i]) > fabs(z[imax])) imax = i; /* strict: lowest index wins ties */
            sgn = z[imax] < 0 ? -1 : 1;
        }
        E->evals[r] = p[r].lam > 0 ? p[r].lam : 0.0;
        for (int i = 0; i < n; i++) E->evecs[(size_t)i * K + r] = sgn * z[i];
    }
    pn_free(p);
    return PN_OK;
}

/* Residual and M-orthonormality diagnostics of E (row-major evecs). */
static pn_status check_pairs(pn_eigs *E, const pn_csr *L, const double *mass) {
    return pn_eigs_verify(L, mass, E->evals, E->evecs, E->n, E->K, &E->max_residual,
                          &E->max_orth_error);
}

pn_status pn_eigs_verify(const pn_csr *L, const double *mass, const double *evals,
                         const double *evecs, int n, int K, double *max_residual,
                         double *max_orth_error) {
    PN_ASSERT(L->rows == n && L->cols == n);
    for (int k = 1; k < K; k++)
        if (!(evals[k] >= evals[k - 1]))
            return PN_FAIL(PN_ERR_NUMERIC, "eigenvalues not ascending at %d: %g after %g", k,
                           evals[k], evals[k - 1]);
    double Lnorm = 0; /* ||L||_1 = max column sum = max row sum (symmetric) */
    for (int i = 0; i < n; i++) {
        double s = 0;
        for (long k = L->rowptr[i]; k < L->rowptr[i + 1]; k++) s += fabs(L->val[k]);
        if (s > Lnorm) Lnorm = s;
    }
    if (Lnorm == 0) Lnorm = 1;
    double *phi = pn_malloc_array((size_t)n, sizeof *phi),
           *Lphi = pn_malloc_array((size_t)n, sizeof *Lphi);
    double *Mphi = pn_malloc_array((size_t)n * K, sizeof *Mphi),
           *Gram = pn_malloc_array((size_t)K * K, sizeof *Gram);
    if (!phi || !Lphi || !Mphi || !Gram) {
        pn_free(phi);
        pn_free(Lphi);
        pn_free(Mphi);
        pn_free(Gram);
        return PN_ERR_NOMEM;
    }
    double worst = 0;
    int worst_k = 0;
    for (int k = 0; k < K; k++) {
        double nphi = 0;
        for (int i = 0; i < n; i++) {
            phi[i] = evecs[(size_t)i * K + k];
            nphi += phi[i] * phi[i];
        }
        pn_csr_matvec(L, phi, Lphi);
        double r = 0;
        for (int i = 0; i < n; i++) {
            double d = Lphi[i] - evals[k] * mass[i] * phi[i];
            r += d * d;
        }
        r = sqrt(r) / (Lnorm * sqrt(nphi));
        if (!(r <= worst)) {
            worst = r;
            worst_k = k;
        } /* NaN propagates */
    }
    for (size_t q = 0; q < (size_t)n * K; q++) Mphi[q] = mass[q / (size_t)K] * evecs[q];
    /* Gram = Phi^T M Phi (K x K) */
    cblas_dgemm(CblasRowMajor, CblasTrans, CblasNoTrans, K, K, n, 1.0, evecs, K, Mphi, K, 0.0, Gram,
                K);
    double orth = 0;
    for (int a = 0; a < K; a++)
        for (int b = 0; b < K; b++) {
            double d = fabs(Gram[a * K + b] - (a == b));
            if (!(d <= orth)) orth = d;
        }
    pn_free(phi);
    pn_free(Lphi);
    pn_free(Mphi);
    pn_free(Gram);
    if (max_residual) *max_residual = worst;
    if (max_orth_error) *max_orth_error = orth;
    if (!(worst <= RESIDUAL_MAX))
        return PN_FAIL(PN_ERR_NUMERIC, "eigenpair %d of %d: residual %.3g exceeds %.0e", worst_k, K,
                       worst, RESIDUAL_MAX);
    if (!(orth <= 1e-6))
        return PN_FAIL(PN_ERR_NUMERIC,
                       "eigenvectors not M-orthonormal: max |Phi^T M Phi - I| = %.3g", orth);
    return PN_OK;
}

/* ---- dense path ---------------------------------------------------------------------------- */

static pn_status eigs_dense(pn_eigs *E, const pn_csr *L, const double *mass) {
    const int n = E->n, K = E->K;
    pn_status s = PN_ERR_NOMEM;
    double *S = pn_calloc((size_t)n * n, sizeof *S), *w = pn_malloc_array((size_t)n, sizeof *w);
    double *Z = pn_malloc_array((size_t)n * K, sizeof *Z);
    int *isuppz = pn_malloc_array(2 * (size_t)K, sizeof *isuppz);
    if (!S || !w || !Z || !isuppz) goto done;
    double t0 = pn_now();
    for (int i = 0; i < n; i++) /* S = M^{-1/2} L M^{-1/2}, column-major (symmetric anyway) */
        for (long k = L->rowptr[i]; k < L->rowptr[i + 1]; k++)
            S[(size_t)L->col[k] * n + i] = L->val[k] / sqrt(mass[i] * mass[L->col[k]]);
    lapack_int found = 0;
    lapack_int info = LAPACKE_dsyevr(LAPACK_COL_MAJOR, 'V', 'I', 'U', n, S, n, 0.0, 0.0, 1, K, 0.0,
                                     &found, w, Z, n, isuppz);
    if (info != 0 || found != K) {
        s = PN_FAIL(PN_ERR_NUMERIC,
                    "LAPACK dsyevr failed (info %d, %d of %d eigenpairs) for n = %d", (int)info,
                    (int)found, K, n);
        goto done;
    }
    for (int k = 0; k < K; k++)
        for (int i = 0; i < n; i++) Z[(size_t)k * n + i] /= sqrt(mass[i]); /* phi = M^{-1/2} psi */
    if ((s = finish_pairs(E, w, Z, mass)) != PN_OK) goto done;
    E->t_solve = pn_now() - t0;
    E->method = PN_EIGS_DENSE;
    E->attempts = 1;
    s = PN_OK;
done:
    pn_free(S);
    pn_free(w);
    pn_free(Z);
    pn_free(isuppz);
    return s;
}

/* ---- ARPACK path --------------------------------------------------------------------------- */

static const char *arpack_info_text(int info) {
    switch (info) {
    case 1:
        return "maximum number of iterations reached";
    case 3:
        return "no shifts could be applied (increase ncv)";
    case -8:
        return "error in the LAPACK tridiagonal eigenvalue routine";
    case -9:
        return "starting vector is zero";
    case -9999:
        return "could not build an Arnoldi factorization";
    default:
        return "see the ARPACK dsaupd/dseupd documentation";
    }
}

/* One attempt at shift sigma.  On failure returns a status with the message set (no cleanup of
 * E needed: the caller retries or fails). */
static pn_status eigs_arpack_once(pn_eigs *E, const pn_csr *L, const double *mass, double sigma,
                                  int max_restarts) {
    const int n = E->n, K = E->K;
    pn_status s = PN_ERR_NOMEM;
    pn_csr A = {0};
    pn_chol ch = {0};
    const int ncv = n < 2 * K + 1 ? n : (2 * K + 1 > 20 ? 2 * K + 1 : 20);
    const int lworkl = ncv * (ncv + 8);
    double *resid = pn_malloc_array((size_t)n, sizeof *resid);
    double *V = pn_malloc_array((size_t)n * ncv, sizeof *V);
    double *workd = pn_malloc_array(3 * (size_t)n, sizeof *workd);
    double *workl = pn_malloc_array((size_t)lworkl, sizeof *workl);
    double *d = pn_malloc_array((size_t)K, sizeof *d),
           *Z = pn_malloc_array((size_t)n * K, sizeof *Z);
    double *sq = pn_malloc_array((size_t)n, sizeof *sq);
    int *select = pn_calloc((size_t)ncv, sizeof *select);
    if (!resid || !V || !workd || !workl || !d || !Z || !sq || !select) goto done;

    /* A = L - sigma M (sigma < 0: positive definite) */
    double t0 = pn_now();
    if ((s = pn_csr_copy(&A, L)) != PN_OK) goto done;
    for (int i = 0; i < n; i++) {
        sq[i] = sqrt(mass[i]);
        long k = A.rowptr[i];
        while (k < A.rowptr[i + 1] && A.col[k] != i) k++;
        PN_ASSERT(k < A.rowptr[i + 1]); /* the caller checked that the diagonal is stored */
        A.val[k] -= sigma * mass[i];
    }
    if ((s = pn_chol_factor(&ch, &A)) != PN_OK) {
        pn_error_prefix("eigensolver shift %.3g: ", sigma);
        goto done;
    }
    E->factor_nnz = ch.factor_nnz;
    E->t_factor += pn_now() - t0;

    t0 = pn_now();
    pn_rng rng;
    pn_rng_init(&rng, 0x70616e646173ull); /* fixed start vector: deterministic results */
    for (int i = 0; i < n; i++) resid[i] = pn_rng_uniform(&rng) - 0.5;
    int iparam[11] = {0}, ipntr[14] = {0};
    iparam[0] = 1; /* exact shifts */
    iparam[2] = max_restarts > 0 ? max_restarts : 1000;
    iparam[6] = 1;         /* mode 1: OP x = lambda x */
    int ido = 0, info = 1; /* info = 1: use resid as the starting vector */
    int n_op = 0;
    pthread_mutex_lock(&arpack_lock);
    /* ARPACK's reorthogonalisation is many small dgemv calls: one BLAS thread, the previous
     * count restored below (the library's one scoped thread-count change: core/pn.h) */
    const int blas_threads = pn_set_blas_threads(1);
    for (;;) {
        dsaupd_c(&ido, "I", n, "LM", K, PN_EIGS_TOL, resid, ncv, V, n, iparam, ipntr, workd, workl,
                 lworkl, &info);
        if (ido != -1 && ido != 1) break;
        const double *x = workd + ipntr[0] - 1;
        double *y = workd + ipntr[1] - 1;
        for (int i = 0; i < n; i++) y[i] = sq[i] * x[i]; /* y = M^{1/2} x */
        if ((s = pn_chol_solve(&ch, y, 1)) != PN_OK) {   /* y = A^{-1} y */
            pn_set_blas_threads(blas_threads);
            pthread_mutex_unlock(&arpack_lock);
            goto done;
        }
        for (int i = 0; i < n; i++) y[i] *= sq[i]; /* y = M^{1/2} y */
        n_op++;
    }
    if (info < 0 || info == 1 || info == 3) {
        pn_set_blas_threads(blas_threads);
        pthread_mutex_unlock(&arpack_lock);
        s = PN_FAIL(PN_ERR_NUMERIC,
                    "ARPACK dsaupd: info %d (%s) after %d iterations, %d of %d converged", info,
                    arpack_info_text(info), iparam[2], iparam[4], K);
        goto done;
    }
    E->iterations = iparam[2];
    int nconv = iparam[4];
    dseupd_c(1, "A", select, d, Z, n, 0.0, "I", n, "LM", K, PN_EIGS_TOL, resid, ncv, V, n, iparam,
             ipntr, workd, workl, lworkl, &info);
    pn_set_blas_threads(blas_threads);
    pthread_mutex_unlock(&arpack_lock);
    if (info != 0 || nconv < K) {
        s = PN_FAIL(PN_ERR_NUMERIC, "ARPACK dseupd: info %d (%s), %d of %d eigenpairs converged",
                    info, arpack_info_text(info), nconv, K);
        goto done;
    }
    for (int k = 0; k < K; k++) {
        if (!(d[k] > 0) || !isfinite(d[k])) {
            s = PN_FAIL(PN_ERR_NUMERIC, "ARPACK: Ritz value %d is %g (expected > 0 for shift %g)",
                        k, d[k], sigma);
            goto done;
        }
        d[k] = sigma + 1.0 / d[k];                                 /* lambda = sigma + 1/nu */
        for (int i = 0; i < n; i++) Z[(size_t)k * n + i] /= sq[i]; /* phi = M^{-1/2} psi */
    }
    if ((s = finish_pairs(E, d, Z, mass)) != PN_OK) goto done;
    E->n_op += n_op;
    E->sigma = sigma;
    E->method = PN_EIGS_ARPACK;
    E->t_solve += pn_now() - t0;
    s = PN_OK;
done:
    pn_chol_free(&ch);
    pn_csr_free(&A);
    pn_free(resid);
    pn_free(V);
    pn_free(workd);
    pn_free(workl);
    pn_free(d);
    pn_free(Z);
    pn_free(sq);
    pn_free(select);
    return s;
}

pn_status pn_eigs_smallest(pn_eigs *E, const pn_csr *L, const double *mass,
                           const pn_eigs_opts *opts) {
    pn_eigs_opts o;
    if (opts)
        o = *opts;
    else
        pn_eigs_opts_default(&o);
    memset(E, 0, sizeof *E);
    PN_ASSERT(L && mass && L->rows == L->cols);
    const int n = L->rows, K = o.K;
    if (K < 1 || K > n)
        return PN_FAIL(PN_ERR_INVALID, "eigensolver: K = %d eigenpairs requested for %d unknowns",
                       K, n);
    double mean_diag = 0, mean_mass = 0;
    for (int i = 0; i < n; i++) {
        if (!(mass[i] > 0) || !isfinite(mass[i]))
            return PN_FAIL(PN_ERR_INVALID, "eigensolver: mass[%d] = %g (must be positive)", i,
                           mass[i]);
        double dii = pn_csr_get(L, i, i);
        if (!isfinite(dii))
            return PN_FAIL(PN_ERR_NUMERIC, "eigensolver: L[%d][%d] = %g", i, i, dii);
        mean_diag += dii;
        mean_mass += mass[i];
    }
    for (long k = 0; k < L->nnz; k++)
        if (!isfinite(L->val[k]))
            return PN_FAIL(PN_ERR_NUMERIC, "eigensolver: non-finite entry in L");
    pn_eigs_method method = o.method;
    if (method == PN_EIGS_AUTO)
        method = (n <= PN_EIGS_DENSE_MAX_N || n < 3 * K + 1) ? PN_EIGS_DENSE : PN_EIGS_ARPACK;
    if (method == PN_EIGS_ARPACK && n < 2 * K + 2)
        return PN_FAIL(PN_ERR_INVALID, "eigensolver: ARPACK needs n > 2K + 1 (n = %d, K = %d)", n,
                       K);
    E->n = n;
    E->K = K;
    E->evals = pn_malloc_array((size_t)K, sizeof *E->evals);
    E->evecs = pn_malloc_array((size_t)n * K, sizeof *E->evecs);
    if (!E->evals || !E->evecs) {
        pn_eigs_free(E);
        return PN_ERR_NOMEM;
    }

    pn_status s;
    if (method == PN_EIGS_DENSE) {
        s = eigs_dense(E, L, mass);
        if (s == PN_OK) s = check_pairs(E, L, mass);
    } else {
        for (int i = 0; i < n; i++) { /* the shift needs a stored diagonal (cotan.h stores it) */
            int stored = 0;
            for (long k = L->rowptr[i]; k < L->rowptr[i + 1]; k++) stored |= L->col[k] == i;
            if (!stored) {
                pn_eigs_free(E);
                return PN_FAIL(PN_ERR_INVALID, "eigensolver: diagonal L[%d][%d] not stored", i, i);
            }
        }
        mean_diag /= n;
        mean_mass /= n;
        const double sigma0 = -o.sigma_rel * (mean_diag > 0 ? mean_diag : 1.0) / mean_mass;
        double sigma = sigma0, step = 1, tried = sigma0;
        int attempts = 0;
        s = PN_ERR_NUMERIC;
        for (int a = 0; a < PN_EIGS_MAX_ATTEMPTS; a++) {
            attempts = a + 1;
            tried = sigma;
            s = eigs_arpack_once(E, L, mass, sigma, o.max_restarts);
            if (s == PN_OK) s = check_pairs(E, L, mass);
            if (s == PN_OK || s == PN_ERR_NOMEM) break;
            step *= 10;
            sigma += sigma0 * step; /* cumulative shifts, as the reference (§2.5) */
        }
        E->attempts = attempts;
        if (s != PN_OK && s != PN_ERR_NOMEM)
            pn_error_prefix("eigensolver failed after %d attempts (last shift %.3g): ", attempts,
                            tried);
    }
    if (s != PN_OK) {
        pn_eigs_free(E);
        return s;
    }
    return PN_OK;
}
