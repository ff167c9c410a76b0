/* src/geom/tangent_grad.c — 1-ring least-squares tangent gradients gradX, gradY (spec §2.6).
 *
 * Row i: c = (E^T E + reg I_2)^{-1} E^T with E (d x 2) the neighbours' offsets in the frame
 * (bX_i, bY_i); gradX[i, j_k] = c[0][k], gradY[i, j_k] = c[1][k], diagonal = -(row sum).
 * Shape legend: nv vertices; frames nv x 9; d = neighbours of a vertex.
 */
#include "geom/tangent_grad.h"

#include <string.h>

pn_status pn_tangent_grad(pn_csr *gradX, pn_csr *gradY, const pn_mesh *m, const pn_csr *pattern,
                          const double *frames, double reg) {
    PN_ASSERT(pattern->rows == m->nv && pattern->cols == m->nv);
    memset(gradX, 0, sizeof *gradX);
    memset(gradY, 0, sizeof *gradY);
    const long cap = pattern->nnz + m->nv;
    int *ri = pn_malloc_array((size_t)cap, sizeof *ri),
        *ci = pn_malloc_array((size_t)cap, sizeof *ci);
    double *vx = pn_malloc_array((size_t)cap, sizeof *vx),
           *vy = pn_malloc_array((size_t)cap, sizeof *vy);
    pn_status s = PN_ERR_NOMEM;
    if (!ri || !ci || !vx || !vy) goto done;
    long t = 0;
    for (int i = 0; i < m->nv; i++) {
        const double *xi = m->V + 3 * (size_t)i, *bx = frames + 9 * (size_t)i, *by = bx + 3;
        /* E^T E (symmetric 2x2) */
        double a = reg, b = 0, d = reg;
        for (long k = pattern->rowptr[i]; k < pattern->rowptr[i + 1]; k++) {
            int j = pattern->col[k];
            if (j == i) continue;
            const double *xj = m->V + 3 * (size_t)j;
            double e[3] = {xj[0] - xi[0], xj[1] - xi[1], xj[2] - xi[2]};
            double u = e[0] * bx[0] + e[1] * bx[1] + e[2] * bx[2];
            double w = e[0] * by[0] + e[1] * by[1] + e[2] * by[2];
            a += u * u;
            b += u * w;
            d += w * w;
        }
        double det = a * d - b * b;
        long diag = t++;
        ri[diag] = ci[diag] = i;
        vx[diag] = vy[diag] = 0;
        if (!(det > 0)) continue; /* no neighbours (or rank-deficient with reg = 0): zero row */
        double ia = d / det, ib = -b / det, id = a / det; /* (E^T E + reg I)^{-1} */
        for (long k = pattern->rowptr[i]; k < pattern->rowptr[i + 1]; k++) {
            int j = pattern->col[k];
            if (j == i) continue;
            const double *xj = m->V + 3 * (size_t)j;
            double e[3] = {xj[0] - xi[0], xj[1] - xi[1], xj[2] - xi[2]};
            double u = e[0] * bx[0] + e[1] * bx[1] + e[2] * bx[2];
            double w = e[0] * by[0] + e[1] * by[1] + e[2] * by[2];
            double cx = ia * u + ib * w, cy = ib * u + id * w;
            ri[t] = i;
            ci[t] = j;
            vx[t] = cx;
            vy[t] = cy;
            t++;
            vx[diag] -= cx;
            vy[diag] -= cy;
        }
    }
    if ((s = pn_csr_from_triplets(gradX, m->nv, m->nv, t, ri, ci, vx)) != PN_OK) goto done;
    if ((s = pn_csr_from_triplets(gradY, m->nv, m->nv, t, ri, ci, vy)) != PN_OK) pn_csr_free(gradX);
done:
    pn_free(ri);
    pn_free(ci);
    pn_free(vx);
    pn_free(vy);
    return s;
}
