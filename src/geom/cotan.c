/* src/geom/cotan.c — PSD cotangent Laplacian and lumped barycentric mass (docs/design.md §2.4 b).
 *
 * Corner k opposite edge (i, j): w = 1/2 cot(theta_k) = 1/2 (e_ki . e_kj)/|e_ki x e_kj|;
 * L_ii += w, L_jj += w, L_ij -= w, L_ji -= w.  m_i = (1/3) sum_{f ni i} A_f + eps mean.
 * Shape legend: nv vertices, nf faces; triplets 12 per face + nv diagonal placeholders.
 */
#include "geom/cotan.h"
#include "core/vec3.h"

#include "geom/frames.h"

#include <math.h>
#include <string.h>

pn_status pn_cotan_laplacian(pn_csr *L, const pn_mesh *m) {
    memset(L, 0, sizeof *L);
    const long cap = 12 * (long)m->nf + m->nv;
    int *ri = pn_malloc_array((size_t)cap, sizeof *ri),
        *ci = pn_malloc_array((size_t)cap, sizeof *ci);
    double *val = pn_malloc_array((size_t)cap, sizeof *val);
    pn_status s = PN_ERR_NOMEM;
    if (!ri || !ci || !val) goto done;
    long t = 0;
    for (int v = 0; v < m->nv; v++) {
        ri[t] = ci[t] = v;
        val[t++] = 0.0;
    } /* stored diagonal */
    for (int f = 0; f < m->nf; f++) {
        const int32_t *F = m->F + 3 * (size_t)f;
        const int deg = pn_face_is_degenerate(m, f);
        for (int k = 0; k < 3; k++) {
            const int vk = F[k], vi = F[(k + 1) % 3], vj = F[(k + 2) % 3];
            double w = 0; /* degenerate faces keep the edge in the pattern with weight 0 */
            if (!deg) {
                const double *xk = m->V + 3 * (size_t)vk, *xi = m->V + 3 * (size_t)vi,
                             *xj = m->V + 3 * (size_t)vj;
                double a[3], b[3], c[3];
                pn_vec3_sub(xi, xk, a);
                pn_vec3_sub(xj, xk, b);
                pn_vec3_cross(a, b, c);
                w = 0.5 * pn_vec3_dot(a, b) / pn_vec3_norm(c);
            }
            ri[t] = vi;
            ci[t] = vi;
            val[t++] = w;
            ri[t] = vj;
            ci[t] = vj;
            val[t++] = w;
            ri[t] = vi;
            ci[t] = vj;
            val[t++] = -w;
            ri[t] = vj;
            ci[t] = vi;
            val[t++] = -w;
        }
    }
    s = pn_csr_from_triplets(L, m->nv, m->nv, t, ri, ci, val);
done:
    pn_free(ri);
    pn_free(ci);
    pn_free(val);
    return s;
}

pn_status pn_lumped_mass(const pn_mesh *m, double eps, double *mass) {
    memset(mass, 0, (size_t)m->nv * sizeof *mass);
    double *area = pn_malloc_array((size_t)m->nf, sizeof *area);
    if (!area) return PN_ERR_NOMEM;
    pn_face_areas(m, area);
    double total = 0;
    for (int f = 0; f < m->nf; f++) {
        for (int k = 0; k < 3; k++) mass[m->F[3 * (size_t)f + k]] += area[f] / 3.0;
        total += area[f];
    }
    pn_free(area);
    if (!(total > 0))
        return PN_FAIL(PN_ERR_INVALID, "mesh has zero total area (%d faces, all degenerate)",
                       m->nf);
    const double add = eps * total / m->nv; /* eps * mean(mass) */
    for (int v = 0; v < m->nv; v++) mass[v] += add;
    return PN_OK;
}
