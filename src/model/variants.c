/* src/model/variants.c — the ablation variants of the model (see variants.h; derivations in
 * docs/math.md "Model variants"). */
#include "model/variants.h"

#include <math.h>
#include <string.h>

const char *pn_features_name(pn_features_kind k) {
    return k == PN_FEATURES_GEOMETRY ? "geometry" : "learned";
}

const char *pn_encoder_name(pn_encoder_kind k) {
    return k == PN_ENCODER_MLP ? "mlp" : "diffusionnet";
}

const char *pn_decoder_name(pn_decoder_kind k) {
    return k == PN_DECODER_DISPLACEMENTS ? "displacements"
         : k == PN_DECODER_DIFFUSIONNET  ? "diffusionnet"
                                         : "jacobians";
}

void pn_variant_geometry_features(const pn_model_mesh *src, pn_real *f, int l) {
    const pn_mesh *X = src->mesh;
    const pn_operators *op = src->op;
    const int nf = X->nf;
    double c[3] = {0, 0, 0}, atot = 0, r2 = 0;
    for (int t = 0; t < nf; t++) {
        const int32_t *F = X->F + 3 * t;
        for (int k = 0; k < 3; k++)
            c[k] += op->face_area[t] *
                    (X->V[3 * F[0] + k] + X->V[3 * F[1] + k] + X->V[3 * F[2] + k]) / 3;
        atot += op->face_area[t];
    }
    if (atot <= 0) atot = 1;
    for (int k = 0; k < 3; k++) c[k] /= atot;
    for (int v = 0; v < X->nv; v++)
        for (int k = 0; k < 3; k++) r2 += (X->V[3 * v + k] - c[k]) * (X->V[3 * v + k] - c[k]);
    double rms = X->nv > 0 ? sqrt(r2 / X->nv) : 1;
    if (!(rms > 0)) rms = 1;
    const double amean = atot / (nf > 0 ? nf : 1);
    memset(f, 0, (size_t)nf * l * sizeof *f);
    for (int t = 0; t < nf; t++) {
        const int32_t *F = X->F + 3 * t;
        pn_real *ft = f + (long)t * l;
        for (int k = 0; k < 3; k++) {
            double p = (X->V[3 * F[0] + k] + X->V[3 * F[1] + k] + X->V[3 * F[2] + k]) / 3;
            ft[k] = (pn_real)((p - c[k]) / rms);
            ft[3 + k] = (pn_real)op->face_normal[3 * t + k];
        }
        ft[6] = (pn_real)(op->face_area[t] / amean);
    }
}

/* w (nv) = sum of the areas of each vertex's faces (1 for a vertex without area). */
static void vertex_area_sums(const pn_mesh *X, const double *area, double *w) {
    memset(w, 0, (size_t)X->nv * sizeof *w);
    for (int t = 0; t < X->nf; t++)
        for (int k = 0; k < 3; k++) w[X->F[3 * t + k]] += area[t];
    for (int v = 0; v < X->nv; v++)
        if (!(w[v] > 0)) w[v] = 1;
}

/* Subtracts from every vertex of U (nv x 3) the mean of its connected component. */
static pn_status centre(const pn_poisson *P, double *U, int nv) {
    double *acc = pn_calloc((size_t)P->ncomp * 3, sizeof *acc);
    if (!acc) return PN_ERR_NOMEM;
    for (int v = 0; v < nv; v++)
        for (int k = 0; k < 3; k++) acc[3 * P->comp[v] + k] += U[3 * v + k];
    for (int v = 0; v < nv; v++)
        for (int k = 0; k < 3; k++)
            U[3 * v + k] -= acc[3 * P->comp[v] + k] / P->comp_size[P->comp[v]];
    pn_free(acc);
    return PN_OK;
}

pn_diffnet_config pn_variant_decoder_diffnet_config(const pn_model_config *c) {
    pn_diffnet_config d = pn_diffnet_config_default(2 * c->latent, 9);
    d.C_width = c->dec_width;
    d.n_block = c->dec_layers;
    d.dropout_p = 0;
    d.outputs_at = PN_OUTPUTS_AT_FACES;
    return d;
}

void pn_vertex_area_sums(const pn_mesh *X, const double *area, double *w) {
    vertex_area_sums(X, area, w);
}

void pn_variant_decoder_input(const pn_model_mesh *src, const double *w, const pn_real *f, int l,
                              const pn_real *Z, int z_per_face, int r, pn_real *x) {
    const pn_mesh *X = src->mesh;
    const double *area = src->op->face_area;
    const int c = l + r;
    memset(x, 0, (size_t)X->nv * c * sizeof *x);
    for (int t = 0; t < X->nf; t++) {
        const pn_real *ft = f + (long)t * l;
        const pn_real *zt = !Z ? NULL : z_per_face ? Z + (long)t * r : Z;
        for (int k = 0; k < 3; k++) {
            const int v = X->F[3 * t + k];
            const double a = area[t] / w[v];
            pn_real *xv = x + (long)v * c;
            for (int j = 0; j < l; j++) xv[j] += (pn_real)(a * ft[j]);
            if (zt)
                for (int j = 0; j < r; j++) xv[l + j] += (pn_real)(a * zt[j]);
        }
    }
}

void pn_variant_decoder_input_adjoint(const pn_model_mesh *src, const double *w, const pn_real *dx,
                                      int l, int r, pn_real *df, pn_real *dz) {
    const pn_mesh *X = src->mesh;
    const double *area = src->op->face_area;
    const int c = l + r;
    for (int t = 0; t < X->nf; t++) {                    /* df_t += sum_k (A_t / W_v) dx_v[:l] */
        pn_real *dft = df + (long)t * l;
        for (int k = 0; k < 3; k++) {
            const int v = X->F[3 * t + k];
            const double a = area[t] / w[v];
            const pn_real *dxv = dx + (long)v * c;
            for (int j = 0; j < l; j++) dft[j] += (pn_real)(a * dxv[j]);
        }
    }
    for (int j = 0; j < r; j++) {                   /* dz += sum_t sum_k (A_t / W_v) dx_v[l:] */
        double acc = 0;
        for (int t = 0; t < X->nf; t++)
            for (int k = 0; k < 3; k++) {
                const int v = X->F[3 * t + k];
                acc += area[t] / w[v] * dx[(long)v * c + l + j];
            }
        dz[j] += (pn_real)acc;
    }
}

pn_status pn_variant_solve(const pn_model *M, const pn_model_mesh *src, const double *J,
                           double *U) {
    const pn_poisson *P = &src->op->poisson;
    if (M->cfg.decoder != PN_DECODER_DISPLACEMENTS) return pn_poisson_solve(P, J, U, 1);
    const pn_mesh *X = src->mesh;
    const double *area = src->op->face_area;
    double *w = pn_malloc_array((size_t)X->nv, sizeof *w);
    if (!w) return PN_ERR_NOMEM;
    vertex_area_sums(X, area, w);
    memset(U, 0, 3 * (size_t)X->nv * sizeof *U);
    for (int t = 0; t < X->nf; t++)                      /* sum_t A_t D_t[k] at corner k's vertex */
        for (int k = 0; k < 3; k++) {
            int v = X->F[3 * t + k];
            for (int i = 0; i < 3; i++)
                U[3 * v + i] += area[t] * (J[9L * t + 3 * k + i] - (k == i ? 1.0 : 0.0));
        }
    for (int v = 0; v < X->nv; v++)
        for (int i = 0; i < 3; i++) {
            U[3 * v + i] = X->V[3 * v + i] + U[3 * v + i] / w[v];
            if (!isfinite(U[3 * v + i])) {
                pn_free(w);
                return PN_FAIL(PN_ERR_NUMERIC, "displacement decoder: non-finite vertex %d", v);
            }
        }
    pn_free(w);
    return centre(P, U, X->nv);
}

pn_status pn_variant_solve_adjoint(const pn_model *M, const pn_model_mesh *src, const double *dU,
                                   double *dJ) {
    const pn_poisson *P = &src->op->poisson;
    if (M->cfg.decoder != PN_DECODER_DISPLACEMENTS) return pn_poisson_solve_adjoint(P, dU, dJ, 1);
    const pn_mesh *X = src->mesh;
    const double *area = src->op->face_area;
    double *w = pn_malloc_array((size_t)X->nv * 4, sizeof *w), *dd = w + X->nv;
    if (!w) return PN_ERR_NOMEM;
    vertex_area_sums(X, area, w);
    memcpy(dd, dU, 3 * (size_t)X->nv * sizeof *dd);
    pn_status s = centre(P, dd, X->nv);            /* the centring is a symmetric projection */
    if (s != PN_OK) { pn_free(w); return s; }
    for (int t = 0; t < X->nf; t++)
        for (int k = 0; k < 3; k++) {
            int v = X->F[3 * t + k];
            for (int i = 0; i < 3; i++) dJ[9L * t + 3 * k + i] += area[t] / w[v] * dd[3 * v + i];
        }
    pn_free(w);
    return PN_OK;
}

double pn_variant_arap_term(const pn_operators *op, const double *J, double *dJ, double weight,
                            int nf) {
    double sum = 0;
    for (int t = 0; t < nf; t++) {
        const double *Jt = J + 9L * t, *b1 = op->face_basis + 9L * t, *b2 = b1 + 3;
        double A[3][2];
        for (int i = 0; i < 3; i++) {
            A[i][0] = Jt[3 * i] * b1[0] + Jt[3 * i + 1] * b1[1] + Jt[3 * i + 2] * b1[2];
            A[i][1] = Jt[3 * i] * b2[0] + Jt[3 * i + 1] * b2[1] + Jt[3 * i + 2] * b2[2];
        }
        /* S = A^T A (2x2 SPD); sqrt(S) = (S + sqrt(det S) I) / sqrt(tr S + 2 sqrt(det S)) */
        double s00 = 0, s01 = 0, s11 = 0;
        for (int i = 0; i < 3; i++) {
            s00 += A[i][0] * A[i][0];
            s01 += A[i][0] * A[i][1];
            s11 += A[i][1] * A[i][1];
        }
        double det = s00 * s11 - s01 * s01, rd = sqrt(det > 0 ? det : 0), tr = s00 + s11;
        double q = sqrt(tr + 2 * rd);
        sum += tr - 2 * q + 2;                       /* sum_i (sigma_i - 1)^2 */
        if (!dJ || !(q > 1e-12) || !(rd > 1e-12 * (tr > 0 ? tr : 1))) continue;
        /* S^{-1/2} = (sqrt S)^{-1}: the 2x2 inverse of r = (S + rd I) / q, det r = rd / 1 */
        double r00 = (s00 + rd) / q, r01 = s01 / q, r11 = (s11 + rd) / q;
        double rdet = r00 * r11 - r01 * r01;
        double i00 = r11 / rdet, i01 = -r01 / rdet, i11 = r00 / rdet;
        double c = 2 * weight / nf;
        for (int i = 0; i < 3; i++) {
            double q0 = A[i][0] * i00 + A[i][1] * i01, q1 = A[i][0] * i01 + A[i][1] * i11;
            double g0 = c * (A[i][0] - q0), g1 = c * (A[i][1] - q1);   /* d/dA = 2 (A - Q) */
            for (int j = 0; j < 3; j++) dJ[9L * t + 3 * i + j] += g0 * b1[j] + g1 * b2[j];
        }
    }
    return sum / nf;
}
