/* src/edit/frame.c — the parent frame of a masked edit: mask parts, their bands, band rotations
 * (edit/frame.h). */
#include "edit/frame.h"

#include "linalg/rot3.h"

#include <math.h>
#include <string.h>

void pn_frame_parts_free(pn_frame_parts *p) {
    if (!p) return;
    pn_free(p->part);
    pn_free(p->band_at);
    pn_free(p->band);
    memset(p, 0, sizeof *p);
}

static int root_of(int *up, int v) {
    while (up[v] != v) {
        up[v] = up[up[v]];
        v = up[v];
    }
    return v;
}

/* p->part and p->n: faces with m_t > PN_FRAME_MASK_MIN, joined when they share a vertex (union-find on vertices),
 * parts numbered in the order of their first face.  lab: nv scratch. */
static void label_parts(const pn_mesh *X, const double *m, pn_frame_parts *p, int *up, int *lab) {
    for (int v = 0; v < X->nv; v++) up[v] = v, lab[v] = -1;
    for (int t = 0; t < X->nf; t++) {
        if (!(m[t] > PN_FRAME_MASK_MIN)) continue;
        const int32_t *f = X->F + 3L * t;
        int r0 = root_of(up, f[0]);
        for (int c = 1; c < 3; c++) {
            int rc = root_of(up, f[c]);
            if (rc != r0) up[rc] = r0;
        }
    }
    p->n = 0;
    for (int t = 0; t < X->nf; t++) {
        p->part[t] = -1;
        if (!(m[t] > PN_FRAME_MASK_MIN)) continue;
        int r = root_of(up, X->F[3L * t]);
        if (lab[r] < 0) lab[r] = p->n++;
        p->part[t] = lab[r];
    }
}

/* ring (nf, written): for part c, k in 1..PN_FRAME_BAND_FAR on the free faces at ring k around
 * it, 0 elsewhere.  near: nv scratch (1 = vertex reached). */
static void rings_of_part(const pn_mesh *X, const pn_frame_parts *p, int c, const double *taken,
                          const double *m, int *ring, unsigned char *near) {
    memset(near, 0, (size_t)X->nv);
    for (int t = 0; t < X->nf; t++) {
        ring[t] = 0;
        if (p->part[t] != c) continue;
        for (int k = 0; k < 3; k++) near[X->F[3L * t + k]] = 1;
    }
    for (int k = 1; k <= PN_FRAME_BAND_FAR; k++) {
        int added = 0;
        for (int t = 0; t < X->nf; t++) {
            const double tk = taken ? taken[t] : m[t];
            if (ring[t] || tk > PN_FRAME_MASK_MIN) continue;
            const int32_t *f = X->F + 3L * t;
            if (near[f[0]] || near[f[1]] || near[f[2]]) ring[t] = k, added++;
        }
        if (!added) break;
        for (int t = 0; t < X->nf; t++)
            if (ring[t] == k)
                for (int q = 0; q < 3; q++) near[X->F[3L * t + q]] = 1;
    }
}

pn_status pn_frame_parts_build(const pn_mesh *X, const double *m, const double *taken,
                               pn_frame_parts *p) {
    memset(p, 0, sizeof *p);
    p->nf = X->nf;
    pn_status s = PN_ERR_NOMEM;
    int *up = pn_malloc_array((size_t)X->nv, sizeof *up);
    int *lab = pn_malloc_array((size_t)X->nv, sizeof *lab);
    int *ring = pn_malloc_array((size_t)X->nf, sizeof *ring);
    unsigned char *near = pn_malloc_array((size_t)X->nv, 1);
    p->part = pn_malloc_array((size_t)X->nf, sizeof *p->part);
    if (!up || !lab || !ring || !near || !p->part) goto done;
    label_parts(X, m, p, up, lab);
    p->band_at = pn_calloc((size_t)p->n + 1, sizeof *p->band_at);
    if (!p->band_at) goto done;
    long cap = 0, used = 0;
    for (int c = 0; c < p->n; c++) {
        rings_of_part(X, p, c, taken, m, ring, near);
        for (int t = 0; t < X->nf; t++) {
            if (ring[t] < PN_FRAME_BAND_NEAR) continue;
            if (used == cap) {
                long nc = cap ? 2 * cap : 1024;
                int *nb = pn_realloc(p->band, (size_t)nc * sizeof *nb);
                if (!nb) goto done;
                p->band = nb;
                cap = nc;
            }
            p->band[used++] = t;
        }
        p->band_at[c + 1] = (int)used;
    }
    s = PN_OK;
done:
    pn_free(up);
    pn_free(lab);
    pn_free(ring);
    pn_free(near);
    if (s != PN_OK) pn_frame_parts_free(p);
    return s;
}

/* R = polar(sum over the faces band[idx[q]], q < n, of area_t J_t) (idx NULL = band[0..n)). */
static pn_status weighted_rotation(const double *J, const double *area, const int *band,
                                   const int *idx, int n, double R[9]) {
    double A[9] = {0};
    for (int q = 0; q < n; q++) {
        int t = band[idx ? idx[q] : q];
        for (int k = 0; k < 9; k++) A[k] += area[t] * J[9L * t + k];
    }
    return pn_rot3_polar(A, R);
}

/* The k-th largest of v[0..n) (1 <= k <= n; v is reordered): Hoare's selection. */
static double kth_largest(double *v, int n, int k) {
    int lo = 0, hi = n - 1, want = k - 1;
    while (lo < hi) {
        double pivot = v[lo + (hi - lo) / 2];
        int i = lo, j = hi;
        while (i <= j) {
            while (v[i] > pivot) i++;
            while (v[j] < pivot) j--;
            if (i <= j) {
                double x = v[i];
                v[i] = v[j];
                v[j] = x;
                i++;
                j--;
            }
        }
        if (want <= j) hi = j;
        else if (want >= i) lo = i;
        else break;
    }
    return v[want];
}

/* idx (written, k entries, ascending) = the k band faces of highest score; ties at the threshold
 * go to the lower index.  tmp: n doubles of scratch. */
static void top_k(const double *score, int n, int k, double *tmp, int *idx) {
    memcpy(tmp, score, (size_t)n * sizeof *tmp);
    const double thr = kth_largest(tmp, n, k);
    int above = 0, m = 0;
    for (int q = 0; q < n; q++) above += score[q] > thr;
    int ties = k - above;
    for (int q = 0; q < n; q++)
        if (score[q] > thr || (score[q] == thr && ties-- > 0)) idx[m++] = q;
}

pn_status pn_frame_band_rotation(const double *J, const double *area, const int *band, int n,
                                 double R[9]) {
    static const double eye[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    memcpy(R, eye, sizeof eye);
    if (n <= 0) return PN_OK;
    pn_status s;
    double *P = pn_malloc_array((size_t)n * 11, sizeof *P);   /* n x 9 rotations, scores, scratch */
    int *idx = pn_malloc_array((size_t)n, sizeof *idx);
    if (!P || !idx) { s = PN_ERR_NOMEM; goto done; }
    double *score = P + 9L * n, *tmp = score + n;
    for (int q = 0; q < n; q++)
        if ((s = pn_rot3_polar(J + 9L * band[q], P + 9L * q)) != PN_OK) goto done;
    if ((s = weighted_rotation(J, area, band, NULL, n, R)) != PN_OK) goto done;
    int keep = (int)(PN_FRAME_BAND_KEEP * n);
    if (keep < 1) keep = 1;
    for (int it = 0; it < PN_FRAME_BAND_ITERS; it++) {
        for (int q = 0; q < n; q++) {
            double c = 0;
            for (int k = 0; k < 9; k++) c += R[k] * P[9L * q + k];   /* tr(R^T P_q) */
            score[q] = c;
        }
        top_k(score, n, keep, tmp, idx);
        if ((s = weighted_rotation(J, area, band, idx, keep, R)) != PN_OK) goto done;
    }
done:
    pn_free(P);
    pn_free(idx);
    return s;
}

pn_status pn_frame_apply_parent(const pn_frame_parts *p, const double *m, const double *J_full,
                                const double *area, double *J) {
    pn_status s;
    double *Q = pn_malloc_array((size_t)(p->n > 0 ? p->n : 1) * 9, sizeof *Q);
    unsigned char *skip = pn_malloc_array((size_t)(p->n > 0 ? p->n : 1), 1);
    if (!Q || !skip) {
        pn_free(Q);
        pn_free(skip);
        return PN_ERR_NOMEM;
    }
    for (int c = 0; c < p->n; c++) {   /* every rotation first: J is unchanged on failure */
        const int *band = p->band ? p->band + p->band_at[c] : NULL;   /* NULL: no band at all */
        const int nb = p->band_at[c + 1] - p->band_at[c];
        double RA[9], RF[9];
        if ((s = pn_frame_band_rotation(J, area, band, nb, RA)) != PN_OK ||
            (s = pn_frame_band_rotation(J_full, area, band, nb, RF)) != PN_OK) {
            pn_free(Q);
            pn_free(skip);
            return s;
        }
        skip[c] = memcmp(RA, RF, sizeof RA) == 0;   /* the same band pose: exactly nothing */
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) {
                double v = 0;
                for (int k = 0; k < 3; k++) v += RA[3 * i + k] * RF[3 * j + k];   /* RA RF^T */
                Q[9L * c + 3 * i + j] = v;
            }
    }
    for (int t = 0; t < p->nf; t++) {
        const int c = p->part[t];
        if (c < 0 || skip[c]) continue;
        double Qs[9], Jt[9];
        const double *Qc = Q + 9L * c;
        if (m[t] != 1) {
            pn_rot3_power(Qc, m[t], Qs);
            Qc = Qs;
        }
        memcpy(Jt, J + 9L * t, sizeof Jt);
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) {
                double v = 0;
                for (int k = 0; k < 3; k++) v += Qc[3 * i + k] * Jt[3 * k + j];
                J[9L * t + 3 * i + j] = v;
            }
    }
    pn_free(Q);
    pn_free(skip);
    return PN_OK;
}
