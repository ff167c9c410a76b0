/* src/nn/nnops.c — operator conversion to pn_real and sparse x dense products.
 *
 * Shape legend: nv vertices, nf faces, K eigenpairs, C channels (see nnops.h).
 */
#include "nn/nnops.h"
#include "core/simd.h"

#include <math.h>
#include <string.h>

static void sparse_free(pn_nn_sparse *A) {
    pn_free(A->rowptr);
    pn_free(A->col);
    pn_free(A->val);
    memset(A, 0, sizeof *A);
}

static pn_status sparse_from_csr(pn_nn_sparse *A, const pn_csr *S, const char *what) {
    memset(A, 0, sizeof *A);
    A->rows = S->rows;
    A->cols = S->cols;
    A->nnz = S->nnz;
    A->rowptr = pn_malloc_array((size_t)S->rows + 1, sizeof *A->rowptr);
    A->col = pn_malloc_array((size_t)S->nnz + 1, sizeof *A->col);
    A->val = pn_malloc_array((size_t)S->nnz + 1, sizeof *A->val);
    if (!A->rowptr || !A->col || !A->val) {
        sparse_free(A);
        return PN_ERR_NOMEM;
    }
    memcpy(A->rowptr, S->rowptr, ((size_t)S->rows + 1) * sizeof *A->rowptr);
    memcpy(A->col, S->col, (size_t)S->nnz * sizeof *A->col);
    for (long k = 0; k < S->nnz; k++) {
        if (!isfinite(S->val[k])) {
            sparse_free(A);
            return PN_FAIL(PN_ERR_INVALID, "%s: entry %ld is not finite", what, k);
        }
        A->val[k] = (pn_real)S->val[k];
    }
    return PN_OK;
}

/* T = S^T converted like sparse_from_csr (the transpose itself: pn_csr_transpose). */
static pn_status sparse_from_csr_transposed(pn_nn_sparse *T, const pn_csr *S, const char *what) {
    pn_csr St;
    pn_status s = pn_csr_transpose(&St, S);
    if (s != PN_OK) { memset(T, 0, sizeof *T); return s; }
    s = sparse_from_csr(T, &St, what);
    pn_csr_free(&St);
    return s;
}

static void sparse2_free(pn_nn_sparse2 *A) {
    pn_free(A->rowptr);
    pn_free(A->col);
    pn_free(A->vx);
    pn_free(A->vy);
    memset(A, 0, sizeof *A);
}

/* Adds row i of S into row i of P (entries from P->rowptr[i] to *n so far; slot: column ->
 * entry of the row, or -1) as its x (which 0) or y (which 1) values. */
static void sparse2_add_row(pn_nn_sparse2 *P, long *slot, long *n, const pn_nn_sparse *S, int i,
                            int which) {
    for (long k = S->rowptr[i]; k < S->rowptr[i + 1]; k++) {
        const int j = S->col[k];
        if (slot[j] < 0) {
            slot[j] = *n;
            P->col[*n] = j;
            P->vx[*n] = P->vy[*n] = 0;
            ++*n;
        }
        (which ? P->vy : P->vx)[slot[j]] += S->val[k];
    }
}

/* P = (X, Y) on the union of their patterns (X, Y: same shape, already converted).  Within a row
 * the entries keep X's order, then Y's entries that X lacks. */
static pn_status sparse2_from_pair(pn_nn_sparse2 *P, const pn_nn_sparse *X, const pn_nn_sparse *Y) {
    memset(P, 0, sizeof *P);
    PN_ASSERT(X->rows == Y->rows && X->cols == Y->cols);
    const long cap = X->nnz + Y->nnz;
    P->rows = X->rows;
    P->cols = X->cols;
    P->rowptr = pn_malloc_array((size_t)X->rows + 1, sizeof *P->rowptr);
    P->col = pn_malloc_array((size_t)cap + 1, sizeof *P->col);
    P->vx = pn_malloc_array((size_t)cap + 1, sizeof *P->vx);
    P->vy = pn_malloc_array((size_t)cap + 1, sizeof *P->vy);
    long *slot = pn_malloc_array((size_t)X->cols + 1, sizeof *slot); /* col -> entry, or -1 */
    if (!P->rowptr || !P->col || !P->vx || !P->vy || !slot) {
        pn_free(slot);
        sparse2_free(P);
        return PN_ERR_NOMEM;
    }
    for (int j = 0; j < X->cols; j++) slot[j] = -1;
    long n = 0;
    for (int i = 0; i < X->rows; i++) {
        P->rowptr[i] = n;
        sparse2_add_row(P, slot, &n, X, i, 0);
        sparse2_add_row(P, slot, &n, Y, i, 1);
        for (long k = P->rowptr[i]; k < n; k++) slot[P->col[k]] = -1;
    }
    P->rowptr[X->rows] = n;
    P->nnz = n;
    pn_free(slot);
    return PN_OK;
}

pn_status pn_nn_ops_init(pn_nn_ops *o, int nv, int K, const double *evals, const double *evecs,
                         const double *mass, const pn_csr *gradX, const pn_csr *gradY, int nf,
                         const int32_t *F, const double *farea) {
    pn_status s = PN_OK;
    memset(o, 0, sizeof *o);
    PN_ASSERT(nv > 0 && K >= 0 && nf >= 0 && evals && evecs && mass && gradX && gradY);
    PN_ASSERT(nf == 0 || F);
    if (K > nv) /* the network's scratch holds K x C in one nv x C buffer (diffnet.c) */
        return PN_FAIL(PN_ERR_INVALID, "operators: %d eigenpairs for %d vertices (at most %d)", K,
                       nv, nv);
    if (gradX->rows != nv || gradX->cols != nv || gradY->rows != nv || gradY->cols != nv)
        return PN_FAIL(PN_ERR_INVALID, "operators: gradX is %dx%d and gradY %dx%d, expected %dx%d",
                       gradX->rows, gradX->cols, gradY->rows, gradY->cols, nv, nv);
    o->nv = nv;
    o->nf = nf;
    o->K = K;
    o->evals = pn_malloc_array((size_t)K + 1, sizeof *o->evals);
    o->evecs = pn_malloc_array((size_t)nv * K + 1, sizeof *o->evecs);
    o->evecs_m = pn_malloc_array((size_t)nv * K + 1, sizeof *o->evecs_m);
    o->mass = pn_malloc_array((size_t)nv, sizeof *o->mass);
    if (!o->evals || !o->evecs || !o->evecs_m || !o->mass) {
        s = PN_ERR_NOMEM;
        goto fail;
    }
    for (int k = 0; k < K; k++) {
        if (!isfinite(evals[k])) {
            s = PN_FAIL(PN_ERR_INVALID, "operators: eigenvalue %d is not finite", k);
            goto fail;
        }
        o->evals[k] = (pn_real)evals[k];
    }
    for (int v = 0; v < nv; v++) {
        if (!(mass[v] > 0) || !isfinite(mass[v])) {
            s = PN_FAIL(PN_ERR_INVALID, "operators: mass of vertex %d is %g (must be > 0)", v,
                        mass[v]);
            goto fail;
        }
        o->mass[v] = (pn_real)mass[v];
        o->mass_sum += mass[v];
        for (int k = 0; k < K; k++) {
            double e = evecs[(long)v * K + k];
            if (!isfinite(e)) {
                s = PN_FAIL(PN_ERR_INVALID, "operators: eigenvector %d at vertex %d is not finite",
                            k, v);
                goto fail;
            }
            o->evecs[(long)v * K + k] = (pn_real)e;
            o->evecs_m[(long)v * K + k] = (pn_real)(e * mass[v]);
        }
    }
    PN_TRY(sparse_from_csr(&o->gx, gradX, "operators: gradX"));
    PN_TRY(sparse_from_csr(&o->gy, gradY, "operators: gradY"));
    PN_TRY(sparse_from_csr_transposed(&o->gxT, gradX, "operators: gradX"));
    PN_TRY(sparse_from_csr_transposed(&o->gyT, gradY, "operators: gradY"));
    PN_TRY(sparse2_from_pair(&o->gxy, &o->gx, &o->gy));
    PN_TRY(sparse2_from_pair(&o->gxyT, &o->gxT, &o->gyT));
    if (nf > 0) {
        o->F = pn_malloc_array((size_t)nf * 3, sizeof *o->F);
        if (!o->F) {
            s = PN_ERR_NOMEM;
            goto fail;
        }
        for (long i = 0; i < 3L * nf; i++) {
            if (F[i] < 0 || F[i] >= nv) {
                s = PN_FAIL(PN_ERR_INVALID,
                            "operators: face %ld: vertex index %d out of range [0, %d)", i / 3,
                            (int)F[i], nv);
                goto fail;
            }
            o->F[i] = F[i];
        }
        /* vertex -> faces (counting sort by vertex, faces in increasing order): the backward of
         * a mean over corners gathers per vertex, in the order a scatter over faces would add */
        o->vf_ptr = pn_calloc((size_t)nv + 1, sizeof *o->vf_ptr);
        o->vf_face = pn_malloc_array((size_t)nf * 3, sizeof *o->vf_face);
        if (!o->vf_ptr || !o->vf_face) {
            s = PN_ERR_NOMEM;
            goto fail;
        }
        for (long i = 0; i < 3L * nf; i++) o->vf_ptr[F[i] + 1]++;
        for (int v = 0; v < nv; v++) o->vf_ptr[v + 1] += o->vf_ptr[v];
        for (int f = 0; f < nf; f++)
            for (int j = 0; j < 3; j++) o->vf_face[o->vf_ptr[F[3 * f + j]]++] = f;
        for (int v = nv; v > 0; v--) o->vf_ptr[v] = o->vf_ptr[v - 1]; /* back to the starts */
        o->vf_ptr[0] = 0;
        if (farea) {
            o->farea = pn_malloc_array((size_t)nf, sizeof *o->farea);
            if (!o->farea) {
                s = PN_ERR_NOMEM;
                goto fail;
            }
            for (int f = 0; f < nf; f++) {
                if (!(farea[f] >= 0) || !isfinite(farea[f])) {
                    s = PN_FAIL(PN_ERR_INVALID, "operators: area of face %d is %g", f, farea[f]);
                    goto fail;
                }
                o->farea[f] = (pn_real)farea[f];
                o->area_sum += farea[f];
            }
            if (!(o->area_sum > 0)) {
                s = PN_FAIL(PN_ERR_INVALID, "operators: total face area is %g", o->area_sum);
                goto fail;
            }
        }
    }
    return PN_OK;
fail:
    pn_nn_ops_free(o);
    return s;
}

void pn_nn_ops_free(pn_nn_ops *o) {
    if (!o) return;
    pn_free(o->evals);
    pn_free(o->evecs);
    pn_free(o->evecs_m);
    pn_free(o->mass);
    sparse_free(&o->gx);
    sparse_free(&o->gy);
    sparse_free(&o->gxT);
    sparse_free(&o->gyT);
    sparse2_free(&o->gxy);
    sparse2_free(&o->gxyT);
    pn_free(o->F);
    pn_free(o->vf_ptr);
    pn_free(o->vf_face);
    pn_free(o->farea);
    memset(o, 0, sizeof *o);
}

int pn_nn_ops_align_signs(pn_nn_ops *o, const pn_nn_ops *ref) {
    PN_ASSERT(o->nv == ref->nv && o->K <= ref->K);
    int flipped = 0;
    for (int k = 0; k < o->K; k++) {
        double ip = 0;
        for (int v = 0; v < o->nv; v++)
            ip += (double)ref->mass[v] * o->evecs[(long)v * o->K + k] *
                  ref->evecs[(long)v * ref->K + k];
        if (ip >= 0) continue;
        flipped++;
        for (int v = 0; v < o->nv; v++) {
            o->evecs[(long)v * o->K + k] = -o->evecs[(long)v * o->K + k];
            o->evecs_m[(long)v * o->K + k] = -o->evecs_m[(long)v * o->K + k];
        }
    }
    return flipped;
}

void pn_nn_spmm(const pn_nn_sparse *A, const pn_real *X, pn_real *Y, int C, int accumulate) {
#pragma omp parallel for schedule(static) if ((long)A->rows * C > 65536)
    for (int i = 0; i < A->rows; i++) {
        pn_real *restrict y = Y + (long)i * C;
        if (!accumulate) memset(y, 0, (size_t)C * sizeof *y);
        for (long k = A->rowptr[i]; k < A->rowptr[i + 1]; k++) {
            const pn_real a = A->val[k];
            const pn_real *restrict x = X + (long)A->col[k] * C;
#pragma omp simd
            for (int c = 0; c < C; c++) y[c] += a * x[c];
        }
    }
}

PN_SIMD_CLONES
void pn_nn_spmm2_rows(const pn_nn_sparse2 *A, const pn_real *X, pn_real *U, pn_real *V, int C,
                      int r0, int r1) {
    for (int i = r0; i < r1; i++) {
        pn_real *restrict u = U + (long)i * C, *restrict v = V + (long)i * C;
        const long k0 = A->rowptr[i], k1 = A->rowptr[i + 1];
        if (k0 == k1) {
            memset(u, 0, (size_t)C * sizeof *u);
            memset(v, 0, (size_t)C * sizeof *v);
            continue;
        }
        {
            const pn_real ax = A->vx[k0], ay = A->vy[k0];
            const pn_real *restrict x = X + (long)A->col[k0] * C;
#pragma omp simd
            for (int c = 0; c < C; c++) {
                u[c] = ax * x[c];
                v[c] = ay * x[c];
            }
        }
        for (long k = k0 + 1; k < k1; k++) {
            const pn_real ax = A->vx[k], ay = A->vy[k];
            const pn_real *restrict x = X + (long)A->col[k] * C;
#pragma omp simd
            for (int c = 0; c < C; c++) {
                u[c] += ax * x[c];
                v[c] += ay * x[c];
            }
        }
    }
}

void pn_nn_spmm2_acc(const pn_nn_sparse2 *A, const pn_real *DU, const pn_real *DV, pn_real *Y,
                     int C) {
#pragma omp parallel for schedule(static) if ((long)A->rows * C > 65536)
    for (int i = 0; i < A->rows; i++) {
        pn_real *restrict y = Y + (long)i * C;
        for (long k = A->rowptr[i]; k < A->rowptr[i + 1]; k++) {
            const pn_real ax = A->vx[k], ay = A->vy[k];
            const pn_real *restrict du = DU + (long)A->col[k] * C,
                                    *restrict dv = DV + (long)A->col[k] * C;
#pragma omp simd
            for (int c = 0; c < C; c++) y[c] += ax * du[c] + ay * dv[c];
        }
    }
}

void pn_nn_spmm_t_naive(const pn_nn_sparse *A, const pn_real *X, pn_real *Y, int C) {
    for (int i = 0; i < A->rows; i++)
        for (long k = A->rowptr[i]; k < A->rowptr[i + 1]; k++)
            for (int c = 0; c < C; c++)
                Y[(long)A->col[k] * C + c] += A->val[k] * X[(long)i * C + c];
}
