/* src/geom/arap.c — as-rigid-as-possible deformation (see arap.h). */
#include "geom/arap.h"
#include "linalg/rot3.h"
#include "geom/cotan.h"
#include "linalg/chol.h"

#include <math.h>
#include <string.h>

void pn_arap_opts_default(pn_arap_opts *o) {
    o->max_iter = 50;
    o->tol = 1e-6;
}

typedef struct {
    int      nv;
    long    *rp;    /* nv + 1: neighbours of i are nb[rp[i] .. rp[i+1]) */
    int     *nb;
    double  *w;     /* weights, same layout */
} graph;

static void graph_free(graph *g) {
    pn_free(g->rp); pn_free(g->nb); pn_free(g->w);
    memset(g, 0, sizeof *g);
}

/* Neighbour lists with clamped cotangent weights from L (off-diagonal -L_ij). */
static pn_status graph_from_laplacian(graph *g, const pn_csr *L) {
    memset(g, 0, sizeof *g);
    g->nv = L->rows;
    g->rp = pn_calloc((size_t)L->rows + 1, sizeof *g->rp);
    g->nb = pn_malloc_array((size_t)L->nnz + 1, sizeof *g->nb);
    g->w = pn_malloc_array((size_t)L->nnz + 1, sizeof *g->w);
    if (!g->rp || !g->nb || !g->w) { graph_free(g); return PN_ERR_NOMEM; }
    double sum = 0;
    long npos = 0;
    for (int i = 0; i < L->rows; i++)
        for (long k = L->rowptr[i]; k < L->rowptr[i + 1]; k++)
            if (L->col[k] != i && -L->val[k] > 0) { sum += -L->val[k]; npos++; }
    double floor_w = npos ? 1e-4 * sum / npos : 1e-4;
    long n = 0;
    for (int i = 0; i < L->rows; i++) {
        for (long k = L->rowptr[i]; k < L->rowptr[i + 1]; k++) {
            if (L->col[k] == i) continue;
            g->nb[n] = L->col[k];
            g->w[n] = -L->val[k] > floor_w ? -L->val[k] : floor_w;
            n++;
        }
        g->rp[i + 1] = n;
    }
    return PN_OK;
}

/* R (9, row-major) = the rotation closest to S^T: S = U s W^T, R = W U^T (linalg/rot3.h). */
static pn_status best_rotation(const double S[9], double R[9]) {
    const double St[9] = {S[0], S[3], S[6], S[1], S[4], S[7], S[2], S[5], S[8]};
    return pn_rot3_polar(St, R);
}

static double energy(const graph *g, const double *X, const double *V, const double *R) {
    double E = 0;
    for (int i = 0; i < g->nv; i++)
        for (long k = g->rp[i]; k < g->rp[i + 1]; k++) {
            int j = g->nb[k];
            double e[3], d;
            for (int a = 0; a < 3; a++) e[a] = X[3 * i + a] - X[3 * j + a];
            for (int a = 0; a < 3; a++) {
                d = V[3 * i + a] - V[3 * j + a] -
                    (R[9L * i + 3 * a] * e[0] + R[9L * i + 3 * a + 1] * e[1] + R[9L * i + 3 * a + 2] * e[2]);
                E += g->w[k] * d * d;
            }
        }
    return E;
}

/* global: L_ff V_f = sum_j w_ij/2 (R_i + R_j)(X_i - X_j) + sum_{j constrained} w_ij V_j. */
static pn_status global_step(const graph *g, const double *X, const int *fi, int nfree,
                             const double *R, const pn_chol *ch, double *B, double *V) {
    for (int i = 0; i < g->nv; i++) {
        if (fi[i] < 0) continue;
        double b[3] = {0, 0, 0};
        for (long k = g->rp[i]; k < g->rp[i + 1]; k++) {
            int j = g->nb[k];
            double e[3];
            for (int a = 0; a < 3; a++) e[a] = X[3 * i + a] - X[3 * j + a];
            for (int a = 0; a < 3; a++) {
                double r = 0;
                for (int c = 0; c < 3; c++) r += (R[9L * i + 3 * a + c] + R[9L * j + 3 * a + c]) * e[c];
                b[a] += 0.5 * g->w[k] * r;
                if (fi[j] < 0) b[a] += g->w[k] * V[3 * j + a];
            }
        }
        for (int a = 0; a < 3; a++) B[(long)a * nfree + fi[i]] = b[a];
    }
    pn_status s = pn_chol_solve(ch, B, 3);
    if (s != PN_OK) return s;
    for (int i = 0; i < g->nv; i++)
        if (fi[i] >= 0)
            for (int a = 0; a < 3; a++) V[3 * i + a] = B[(long)a * nfree + fi[i]];
    return PN_OK;
}

pn_status pn_arap_deform(const pn_mesh *X, const uint8_t *constrained, const double *target,
                         const pn_arap_opts *opt, double *V, pn_arap_info *info) {
    pn_arap_opts def;
    if (!opt) { pn_arap_opts_default(&def); opt = &def; }
    const int nv = X->nv;
    pn_status s;
    pn_csr L = {0}, A = {0};
    graph g = {0};
    pn_chol ch = {0};
    int *fi = NULL, *ri = NULL, *ci = NULL, *stack = NULL;
    double *vals = NULL, *R = NULL, *B = NULL;
    uint8_t *seen = NULL;
    int it = 0;
    if (info) memset(info, 0, sizeof *info);
    PN_TRY(pn_cotan_laplacian(&L, X));
    PN_TRY(graph_from_laplacian(&g, &L));
    /* every component must hold a constrained vertex */
    seen = pn_calloc((size_t)nv + 1, 1);
    stack = pn_malloc_array((size_t)nv + 1, sizeof *stack);
    fi = pn_malloc_array((size_t)nv + 1, sizeof *fi);
    R = pn_malloc_array((size_t)nv * 9 + 1, sizeof *R);
    if (!seen || !stack || !fi || !R) { s = PN_ERR_NOMEM; goto fail; }
    for (int v0 = 0; v0 < nv; v0++) {
        if (seen[v0]) continue;
        int top = 0, has = 0;
        stack[top++] = v0;
        seen[v0] = 1;
        while (top) {
            int i = stack[--top];
            has |= constrained[i] != 0;
            for (long k = g.rp[i]; k < g.rp[i + 1]; k++)
                if (!seen[g.nb[k]]) { seen[g.nb[k]] = 1; stack[top++] = g.nb[k]; }
        }
        if (!has) {
            s = PN_FAIL(PN_ERR_INVALID, "arap: the connected component of vertex %d has no "
                        "constrained vertex", v0);
            goto fail;
        }
    }
    int nfree = 0;
    for (int v = 0; v < nv; v++) fi[v] = constrained[v] ? -1 : nfree++;
    for (int v = 0; v < nv; v++)
        if (constrained[v])
            for (int a = 0; a < 3; a++) V[3 * v + a] = target[3 * v + a];
    for (int v = 0; v < nv; v++)
        for (int a = 0; a < 9; a++) R[9L * v + a] = a % 4 == 0 ? 1.0 : 0.0;
    if (nfree == 0) goto done;
    {
        long nt = 0, cap = g.rp[nv] + nv;
        ri = pn_malloc_array((size_t)cap, sizeof *ri);
        ci = pn_malloc_array((size_t)cap, sizeof *ci);
        vals = pn_malloc_array((size_t)cap, sizeof *vals);
        B = pn_malloc_array((size_t)nfree * 3, sizeof *B);
        if (!ri || !ci || !vals || !B) { s = PN_ERR_NOMEM; goto fail; }
        for (int i = 0; i < nv; i++) {
            if (fi[i] < 0) continue;
            double d = 0;
            for (long k = g.rp[i]; k < g.rp[i + 1]; k++) {
                d += g.w[k];
                int j = g.nb[k];
                if (fi[j] >= 0) { ri[nt] = fi[i]; ci[nt] = fi[j]; vals[nt] = -g.w[k]; nt++; }
            }
            ri[nt] = fi[i]; ci[nt] = fi[i]; vals[nt] = d; nt++;
        }
        PN_TRY(pn_csr_from_triplets(&A, nfree, nfree, nt, ri, ci, vals));
        PN_TRY(pn_chol_factor(&ch, &A));
    }
    double Eprev = INFINITY;
    PN_TRY(global_step(&g, X->V, fi, nfree, R, &ch, B, V));        /* start: every R_i = I */
    while (it < opt->max_iter) {
        for (int i = 0; i < nv; i++) {                             /* local: best rotations */
            double S[9] = {0};
            for (long k = g.rp[i]; k < g.rp[i + 1]; k++) {
                int j = g.nb[k];
                for (int a = 0; a < 3; a++)
                    for (int c = 0; c < 3; c++)
                        S[3 * a + c] += g.w[k] * (X->V[3 * i + a] - X->V[3 * j + a]) *
                                        (V[3 * i + c] - V[3 * j + c]);
            }
            PN_TRY(best_rotation(S, R + 9L * i));
        }
        PN_TRY(global_step(&g, X->V, fi, nfree, R, &ch, B, V));
        it++;
        double E = energy(&g, X->V, V, R);
        if (isfinite(Eprev) && Eprev - E <= opt->tol * Eprev) {
            if (info) info->converged = 1;
            break;
        }
        Eprev = E;
    }
done:
    if (info) {
        info->iterations = it;
        info->energy = energy(&g, X->V, V, R);
    }
    s = PN_OK;
fail:
    pn_csr_free(&L); pn_csr_free(&A); graph_free(&g); pn_chol_free(&ch);
    pn_free(fi); pn_free(ri); pn_free(ci); pn_free(vals); pn_free(R); pn_free(B);
    pn_free(seen); pn_free(stack);
    return s;
}
