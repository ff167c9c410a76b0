/* src/geom/poisson.c — Poisson system A U = G^T M_F vec(J), A = G^T M_F G: build, solve, adjoint.
 *
 * b[v][i] = sum_{f ni v} 2A_f (J_f g_v^f)_i; one pinned vertex per component; U centred per
 * component.  Adjoint: w = A_r^{-1} P^T C dU, dJ_f[i][j] += 2A_f sum_v w[v][i] g_v[j].
 * Shape legend: nv, nf; B batch; nfree = nv - ncomp reduced unknowns; X nfree x 3B column-major.
 */
#include "geom/poisson.h"

#include "geom/face_grad.h"

#include <math.h>
#include <string.h>

void pn_poisson_free(pn_poisson *P) {
    if (!P) return;
    pn_csr_free(&P->G);
    pn_free(P->dblarea);
    pn_free(P->gphi);
    pn_free(P->F);
    pn_free(P->comp);
    pn_free(P->comp_size);
    pn_free(P->free_index);
    pn_chol_free(&P->chol);
    memset(P, 0, sizeof *P);
}

static int uf_find(int *parent, int x) {
    while (parent[x] != x) {
        parent[x] = parent[parent[x]];
        x = parent[x];
    }
    return x;
}

/* Components over the non-degenerate faces; ids numbered in order of their lowest vertex. */
static pn_status components(pn_poisson *P, const pn_mesh *m) {
    int *parent = pn_malloc_array((size_t)m->nv, sizeof *parent);
    if (!parent) return PN_ERR_NOMEM;
    for (int v = 0; v < m->nv; v++) parent[v] = v;
    for (int f = 0; f < m->nf; f++) {
        if (!(P->dblarea[f] > 0)) continue;
        const int32_t *F = m->F + 3 * (size_t)f;
        for (int k = 1; k < 3; k++) {
            int a = uf_find(parent, F[0]), b = uf_find(parent, F[k]);
            if (a != b) parent[a > b ? a : b] = a < b ? a : b;
        }
    }
    int *root_id = pn_malloc_array((size_t)m->nv, sizeof *root_id);
    P->comp = pn_malloc_array((size_t)m->nv, sizeof *P->comp);
    P->free_index = pn_malloc_array((size_t)m->nv, sizeof *P->free_index);
    if (!root_id || !P->comp || !P->free_index) {
        pn_free(parent);
        pn_free(root_id);
        return PN_ERR_NOMEM;
    }
    for (int v = 0; v < m->nv; v++) root_id[v] = -1;
    int nc = 0, nfree = 0;
    for (int v = 0; v < m->nv; v++) {
        int r = uf_find(parent, v);
        if (root_id[r] < 0) {
            root_id[r] = nc++;
            P->free_index[v] = -1;
        } /* lowest: pinned */
        else
            P->free_index[v] = nfree++;
        P->comp[v] = root_id[r];
    }
    pn_free(parent);
    pn_free(root_id);
    P->ncomp = nc;
    P->nfree = nfree;
    P->comp_size = pn_calloc((size_t)nc, sizeof *P->comp_size);
    if (!P->comp_size) return PN_ERR_NOMEM;
    for (int v = 0; v < m->nv; v++) P->comp_size[P->comp[v]]++;
    return PN_OK;
}

pn_status pn_poisson_init(pn_poisson *P, const pn_mesh *m) {
    pn_status s;
    memset(P, 0, sizeof *P);
    P->nv = m->nv;
    P->nf = m->nf;
    int *ri = NULL, *ci = NULL;
    double *val = NULL;
    P->dblarea = pn_malloc_array((size_t)m->nf, sizeof *P->dblarea);
    P->gphi = pn_malloc_array((size_t)m->nf * 9, sizeof *P->gphi);
    P->F = pn_malloc_array((size_t)m->nf * 3, sizeof *P->F);
    if (!P->dblarea || !P->gphi || !P->F) {
        s = PN_ERR_NOMEM;
        goto fail;
    }
    memcpy(P->F, m->F, (size_t)m->nf * 3 * sizeof *P->F);
    PN_TRY(pn_face_grad(&P->G, P->dblarea, m));
    for (int f = 0; f < m->nf; f++) /* gphi[f][k][d] = G[d*nf + f][F[f][k]] */
        for (int d = 0; d < 3; d++) {
            const int r = d * m->nf + f;
            for (int k = 0; k < 3; k++) P->gphi[9 * (size_t)f + 3 * k + d] = 0;
            for (long q = P->G.rowptr[r]; q < P->G.rowptr[r + 1]; q++)
                for (int k = 0; k < 3; k++)
                    if (m->F[3 * (size_t)f + k] == P->G.col[q]) {
                        P->gphi[9 * (size_t)f + 3 * k + d] = P->G.val[q];
                        break; /* a repeated corner only occurs on degenerate faces (zero rows) */
                    }
        }
    PN_TRY(components(P, m));
    if (P->nfree == 0) return PN_OK;

    /* A_r = reduced G^T M_F G: per face 2A_f g_a . g_b between free corners */
    const long cap = 9 * (long)m->nf + P->nfree;
    ri = pn_malloc_array((size_t)cap, sizeof *ri);
    ci = pn_malloc_array((size_t)cap, sizeof *ci);
    val = pn_malloc_array((size_t)cap, sizeof *val);
    if (!ri || !ci || !val) {
        s = PN_ERR_NOMEM;
        goto fail;
    }
    long t = 0;
    for (int v = 0; v < m->nv; v++)
        if (P->free_index[v] >= 0) {
            ri[t] = ci[t] = P->free_index[v];
            val[t++] = 0;
        }
    for (int f = 0; f < m->nf; f++) {
        const double w = P->dblarea[f];
        if (!(w > 0)) continue;
        const double *g = P->gphi + 9 * (size_t)f;
        for (int a = 0; a < 3; a++) {
            const int ia = P->free_index[m->F[3 * (size_t)f + a]];
            if (ia < 0) continue;
            for (int b = 0; b < 3; b++) {
                const int ib = P->free_index[m->F[3 * (size_t)f + b]];
                if (ib < 0) continue;
                ri[t] = ia;
                ci[t] = ib;
                val[t++] = w * (g[3 * a] * g[3 * b] + g[3 * a + 1] * g[3 * b + 1] +
                                g[3 * a + 2] * g[3 * b + 2]);
            }
        }
    }
    pn_csr A;
    PN_TRY(pn_csr_from_triplets(&A, P->nfree, P->nfree, t, ri, ci, val));
    s = pn_chol_factor(&P->chol, &A);
    pn_csr_free(&A);
    if (s != PN_OK) {
        pn_error_prefix("poisson system (%d free vertices): ", P->nfree);
        goto fail;
    }
    pn_free(ri);
    pn_free(ci);
    pn_free(val);
    return PN_OK;
fail:
    pn_free(ri);
    pn_free(ci);
    pn_free(val);
    pn_poisson_free(P);
    return s;
}

void pn_poisson_rhs(const pn_poisson *P, const double *J, double *b) {
    memset(b, 0, (size_t)P->nv * 3 * sizeof *b);
    for (int f = 0; f < P->nf; f++) {
        const double w = P->dblarea[f];
        if (!(w > 0)) continue;
        const double *Jf = J + 9 * (size_t)f, *g = P->gphi + 9 * (size_t)f;
        for (int k = 0; k < 3; k++) {
            double *bv = b + 3 * (size_t)P->F[3 * (size_t)f + k];
            const double *gk = g + 3 * k;
            for (int i = 0; i < 3; i++) /* b_v += 2A_f J_f g_v */
                bv[i] += w * (Jf[3 * i] * gk[0] + Jf[3 * i + 1] * gk[1] + Jf[3 * i + 2] * gk[2]);
        }
    }
}

/* U <- U - mean over each component (U: nv x 3).  tmp: 3 ncomp. */
static void centre(const pn_poisson *P, double *U, double *tmp) {
    memset(tmp, 0, 3 * (size_t)P->ncomp * sizeof *tmp);
    for (int v = 0; v < P->nv; v++)
        for (int i = 0; i < 3; i++) tmp[3 * P->comp[v] + i] += U[3 * (size_t)v + i];
    for (int c = 0; c < P->ncomp; c++)
        for (int i = 0; i < 3; i++) tmp[3 * c + i] /= P->comp_size[c];
    for (int v = 0; v < P->nv; v++)
        for (int i = 0; i < 3; i++) U[3 * (size_t)v + i] -= tmp[3 * P->comp[v] + i];
}

/* Solves the reduced system for B fields given in `in` (B x nv x 3, rows of pinned vertices
 * ignored); writes B x nv x 3 into out with 0 at pinned vertices.  in and out may alias. */
static pn_status reduced_solve(const pn_poisson *P, const double *in, double *out, int B,
                               const char *what) {
    const size_t nfr = (size_t)P->nfree, nv = (size_t)P->nv;
    double *X = pn_malloc_array(nfr * 3 * (size_t)B + 1, sizeof *X);
    if (!X) return PN_ERR_NOMEM;
    for (int b = 0; b < B; b++)
        for (size_t v = 0; v < nv; v++) {
            const int r = P->free_index[v];
            if (r < 0) continue;
            for (int i = 0; i < 3; i++) {
                const double x = in[(b * nv + v) * 3 + i];
                if (!isfinite(x)) {
                    pn_free(X);
                    return PN_FAIL(PN_ERR_NUMERIC,
                                   "poisson %s: non-finite input at field %d vertex %d", what, b,
                                   (int)v);
                }
                X[(size_t)(3 * b + i) * nfr + (size_t)r] = x; /* column 3b + i */
            }
        }
    pn_status s = P->nfree ? pn_chol_solve(&P->chol, X, 3 * B) : PN_OK;
    if (s != PN_OK) {
        pn_error_prefix("poisson %s: ", what);
        pn_free(X);
        return s;
    }
    for (int b = 0; b < B; b++)
        for (size_t v = 0; v < nv; v++) {
            const int r = P->free_index[v];
            for (int i = 0; i < 3; i++)
                out[(b * nv + v) * 3 + i] = r < 0 ? 0.0 : X[(size_t)(3 * b + i) * nfr + (size_t)r];
        }
    pn_free(X);
    return PN_OK;
}

static pn_status solve_impl(const pn_poisson *P, const double *J, double *U, int B, int centred) {
    PN_ASSERT(P && J && U && B >= 0);
    const size_t nv = (size_t)P->nv;
    double *tmp = pn_malloc_array(3 * (size_t)P->ncomp + 1, sizeof *tmp);
    if (!tmp) return PN_ERR_NOMEM;
    for (int b = 0; b < B; b++) /* U holds the right-hand sides first */
        pn_poisson_rhs(P, J + (size_t)b * P->nf * 9, U + (size_t)b * nv * 3);
    pn_status s = reduced_solve(P, U, U, B, "solve"); /* U = P A_r^{-1} R J */
    if (s == PN_OK && centred)
        for (int b = 0; b < B; b++) centre(P, U + (size_t)b * nv * 3, tmp); /* U = C U */
    pn_free(tmp);
    return s;
}

static pn_status adjoint_impl(const pn_poisson *P, const double *dU, double *dJ, int B,
                              int centred) {
    PN_ASSERT(P && dU && dJ && B >= 0);
    const size_t nv = (size_t)P->nv;
    double *W = pn_malloc_array(nv * 3 * (size_t)B + 1, sizeof *W);
    double *tmp = pn_malloc_array(3 * (size_t)P->ncomp + 1, sizeof *tmp);
    if (!W || !tmp) {
        pn_free(W);
        pn_free(tmp);
        return PN_ERR_NOMEM;
    }
    memcpy(W, dU, nv * 3 * (size_t)B * sizeof *W);
    if (centred)
        for (int b = 0; b < B; b++) centre(P, W + (size_t)b * nv * 3, tmp); /* C dU */
    pn_status s = reduced_solve(P, W, W, B, "adjoint"); /* w = P A_r^{-1} P^T C dU */
    if (s == PN_OK)
        for (int b = 0; b < B; b++) {
            const double *w = W + (size_t)b * nv * 3;
            double *dj = dJ + (size_t)b * P->nf * 9;
            for (int f = 0; f < P->nf; f++) {
                const double a = P->dblarea[f];
                if (!(a > 0)) continue;
                const double *g = P->gphi + 9 * (size_t)f;
                double *D = dj + 9 * (size_t)f;
                for (int k = 0; k < 3; k++) {
                    const double *wv = w + 3 * (size_t)P->F[3 * (size_t)f + k], *gk = g + 3 * k;
                    for (int i = 0; i < 3; i++) /* dJ_f += 2A_f w_v g_v^T */
                        for (int j = 0; j < 3; j++) D[3 * i + j] += a * wv[i] * gk[j];
                }
            }
        }
    pn_free(W);
    pn_free(tmp);
    return s;
}

pn_status pn_poisson_solve(const pn_poisson *P, const double *J, double *U, int B) {
    return solve_impl(P, J, U, B, 1);
}
pn_status pn_poisson_solve_adjoint(const pn_poisson *P, const double *dU, double *dJ, int B) {
    return adjoint_impl(P, dU, dJ, B, 1);
}
pn_status pn_poisson_solve_pinned(const pn_poisson *P, const double *J, double *U, int B) {
    return solve_impl(P, J, U, B, 0);
}
pn_status pn_poisson_solve_pinned_adjoint(const pn_poisson *P, const double *dU, double *dJ,
                                          int B) {
    return adjoint_impl(P, dU, dJ, B, 0);
}

void pn_poisson_anchor(const pn_poisson *P, const double *X, const double *w, double *V,
                       double *acc) {
    const int nc = P->ncomp, nv = P->nv;
    double *accu = acc + 3L * nc, *wsum = acc + 6L * nc, *wuni = acc + 7L * nc;
    memset(acc, 0, 8 * (size_t)nc * sizeof *acc);
    for (int v = 0; v < nv; v++) {
        int c = P->comp[v];
        double wv = w ? w[v] : 1.0;
        for (int k = 0; k < 3; k++) {
            double d = X[3 * v + k] - V[3 * v + k];
            acc[3 * c + k] += wv * d;
            accu[3 * c + k] += d;
        }
        wsum[c] += wv;
        wuni[c] += 1;
    }
    for (int v = 0; v < nv; v++) {
        int c = P->comp[v];
        for (int k = 0; k < 3; k++)
            V[3 * v + k] += wsum[c] > 0 ? acc[3 * c + k] / wsum[c] : accu[3 * c + k] / wuni[c];
    }
}
