/* src/geom/poisson.h — the Poisson system (G^T M_F G) U = G^T M_F vec(J): vertices from per-face
 * Jacobians, with its adjoint for the backward pass (docs/design.md §5.3–5.6, §5.8, D4).
 *
 * Math.  M_F = diag(2A_f) repeated for the three coordinate blocks; A = G^T M_F G (= 2 x the cotan
 * Laplacian).  For a batch of Jacobian fields J (per face 3x3, rows = output coordinates) the
 * right-hand side is b[v][i] = sum_{f ni v} 2A_f (J_f grad phi_v^f)_i (only J_f P_f matters, so J
 * need not be restricted first).  A is singular (one translation per connected component), so:
 *   NULL SPACE (D4): one vertex per connected component — its lowest index — is pinned (its row
 *   and column removed; vertex 0 for a connected mesh, as in the reference), the reduced SPD
 *   system is factorised once with CHOLMOD, and the solution is then CENTRED per component:
 *   U <- U - mean over the component's vertices (unweighted, as NJF).  The output is therefore
 *   translation-free; the model adds the anchor (centroid of X, or a fit of the unmasked region).
 *   Isolated vertices (no non-degenerate face) are components of one vertex: their output is 0.
 * Forward, as a linear map:  U = C P A_r^{-1} R J   (R = rows of G^T M_F for free vertices,
 *   P = scatter into nv rows with zeros at pinned vertices, C = per-component centring).
 * Adjoint (C symmetric):     dJ += R^T A_r^{-1} P^T C dU, i.e. w = solve(centre(dU)) with 0 at
 *   pinned vertices, then dJ_f[i][j] += 2A_f sum_{v in f} w[v][i] (grad phi_v)_j — one more solve
 *   with the same factor plus one G product (§5.6).  Exact adjoint of the forward map.
 * Batched: B Jacobian fields are solved as 3B right-hand-side columns in one CHOLMOD call.
 * Shape legend: nv, nf; B batch; J B x nf x 9 (J[b][f][3i + j]); U B x nv x 3.
 */
#ifndef PN_GEOM_POISSON_H
#define PN_GEOM_POISSON_H

#include "mesh/mesh.h"
#include "linalg/chol.h"
#include "linalg/sparse.h"

typedef struct pn_poisson {
    int nv, nf;
    pn_csr G;        /* 3nf x nv, blocked layout (face_grad.h) */
    double *dblarea; /* nf: 2A_f, 0 for degenerate faces */
    double *gphi;    /* nf x 9: grad phi of the face's corners 0, 1, 2 (rows; = entries of G) */
    int32_t *F;      /* nf x 3: copy of the faces */
    int ncomp;       /* connected components (isolated vertices count as components) */
    int *comp;       /* nv: component id in [0, ncomp), numbered by lowest vertex */
    int *comp_size;  /* ncomp */
    int *free_index; /* nv: row in the reduced system, or -1 for a pinned vertex */
    int nfree;       /* nv - ncomp */
    pn_chol chol;    /* factor of the reduced A (nfree x nfree); chol.n = 0 if nfree = 0 */
} pn_poisson;

/* Builds G, the areas, the components and the factor for mesh m (borrowed only during the call).
 * Errors: PN_ERR_NUMERIC if the reduced matrix is not positive definite (message names the
 * column), PN_ERR_NOMEM.  On failure *P is zeroed.  Free with pn_poisson_free. */
pn_status pn_poisson_init(pn_poisson *P, const pn_mesh *m);
void pn_poisson_free(pn_poisson *P);

/* U (B x nv x 3, overwritten) = centred solution for the B Jacobian fields J (B x nf x 9).
 * Allocates a (nfree x 3B) workspace per call.  Thread-safe (solves are serialised).
 * Errors: PN_ERR_NOMEM, PN_ERR_NUMERIC (non-finite J or solution: "poisson: non-finite ..."). */
pn_status pn_poisson_solve(const pn_poisson *P, const double *J, double *U, int B);

/* dJ (B x nf x 9) += adjoint of pn_poisson_solve applied to dU (B x nv x 3).  Same errors. */
pn_status pn_poisson_solve_adjoint(const pn_poisson *P, const double *dU, double *dJ, int B);

/* Code-parity variants (docs/design.md §5.7, D3 "code-parity" mode): the same solve
 * without the centring — U is 0 at each component's pinned vertex (vertex 0 for a connected
 * mesh: the reference's Phi_0 = 0) — and its exact adjoint (dJ += R^T A_r^{-1} P^T dU). */
pn_status pn_poisson_solve_pinned(const pn_poisson *P, const double *J, double *U, int B);
pn_status pn_poisson_solve_pinned_adjoint(const pn_poisson *P, const double *dU, double *dJ, int B);

/* The translation anchor (docs/design.md D4): V (nv x 3) += t_c on each connected component c, with
 * t_c = sum_v w_v (X_v - V_v) / sum_v w_v over the component's vertices, so that the weighted
 * mean displacement from X is zero; a component whose weights sum to 0 (w NULL: all weights 1)
 * takes the uniform weights (its centroid matches X's).  X: nv x 3; w: nv or NULL;
 * acc: caller's scratch of 8 ncomp doubles.  The one implementation behind decoding (model) and
 * residual editing (edit). */
void pn_poisson_anchor(const pn_poisson *P, const double *X, const double *w, double *V,
                       double *acc);

/* The right-hand side alone: b (nv x 3, overwritten) = G^T M_F vec(J) for one field J (nf x 9).
 * Exposed for tests and diagnostics. */
void pn_poisson_rhs(const pn_poisson *P, const double *J, double *b);

#endif
