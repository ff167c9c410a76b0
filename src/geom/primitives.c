/* src/geom/primitives.c — icosphere, grid patch, tetrahedron, midpoint subdivision.
 *
 * Subdivision keys each undirected edge (min, max) in an open-addressing hash table and creates
 * its midpoint once.  Shape legend: nv, nf, ne (edges).
 */
#include "geom/primitives.h"

#include <math.h>
#include <string.h>

typedef struct {
    int a, b, mid;
} edge_slot;

static int edge_mid(edge_slot *tab, size_t mask, int a, int b, int *next_v, pn_mesh *out,
                    const double *V, int project, double radius) {
    if (a > b) {
        int t = a;
        a = b;
        b = t;
    }
    size_t h = ((size_t)a * 2654435761u ^ (size_t)b * 40503u) & mask;
    while (tab[h].a >= 0) {
        if (tab[h].a == a && tab[h].b == b) return tab[h].mid;
        h = (h + 1) & mask;
    }
    int v = (*next_v)++;
    tab[h] = (edge_slot){a, b, v};
    double *p = out->V + 3 * (size_t)v;
    for (int d = 0; d < 3; d++) p[d] = 0.5 * (V[3 * (size_t)a + d] + V[3 * (size_t)b + d]);
    if (project) {
        double l = sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
        for (int d = 0; d < 3; d++) p[d] *= radius / l;
    }
    return v;
}

static pn_status subdivide(pn_mesh *out, const pn_mesh *in, int project, double radius) {
    memset(out, 0, sizeof *out);
    /* ne <= 3 nf; the exact count comes out of the table */
    size_t cap = 1;
    while (cap < 6 * (size_t)in->nf + 16) cap *= 2;
    edge_slot *tab = pn_malloc_array(cap, sizeof *tab);
    if (!tab) return PN_ERR_NOMEM;
    for (size_t i = 0; i < cap; i++) tab[i].a = -1;
    pn_mesh tmp;
    pn_status s = pn_mesh_alloc(&tmp, in->nv + 3 * in->nf, 4 * in->nf, 0);
    if (s != PN_OK) {
        pn_free(tab);
        return s;
    }
    memcpy(tmp.V, in->V, (size_t)in->nv * 3 * sizeof *tmp.V);
    int next_v = in->nv;
    for (int f = 0; f < in->nf; f++) {
        const int32_t *F = in->F + 3 * (size_t)f;
        int m01 = edge_mid(tab, cap - 1, F[0], F[1], &next_v, &tmp, in->V, project, radius);
        int m12 = edge_mid(tab, cap - 1, F[1], F[2], &next_v, &tmp, in->V, project, radius);
        int m20 = edge_mid(tab, cap - 1, F[2], F[0], &next_v, &tmp, in->V, project, radius);
        int32_t *o = tmp.F + 12 * (size_t)f;
        const int32_t q[12] = {F[0], m01, m20, m01, F[1], m12, m20, m12, F[2], m01, m12, m20};
        memcpy(o, q, sizeof q);
    }
    pn_free(tab);
    /* shrink to the vertices actually created */
    s = pn_mesh_alloc(out, next_v, tmp.nf, 0);
    if (s == PN_OK) {
        memcpy(out->V, tmp.V, (size_t)next_v * 3 * sizeof *out->V);
        memcpy(out->F, tmp.F, (size_t)tmp.nf * 3 * sizeof *out->F);
    }
    pn_mesh_free(&tmp);
    return s;
}

pn_status pn_subdivide_midpoint(pn_mesh *out, const pn_mesh *in) {
    return subdivide(out, in, 0, 0);
}

pn_status pn_icosphere(pn_mesh *m, int level, double radius) {
    PN_ASSERT(level >= 0 && level <= 7);
    const double t = (1.0 + sqrt(5.0)) / 2.0;
    const double V0[12][3] = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                              {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                              {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
    const int32_t F0[20][3] = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                               {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                               {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                               {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
    pn_mesh cur;
    pn_status s = pn_mesh_alloc(&cur, 12, 20, 0);
    if (s != PN_OK) {
        memset(m, 0, sizeof *m);
        return s;
    }
    const double l0 = sqrt(1 + t * t);
    for (int v = 0; v < 12; v++)
        for (int d = 0; d < 3; d++) cur.V[3 * v + d] = V0[v][d] * radius / l0;
    memcpy(cur.F, F0, sizeof F0);
    for (int k = 0; k < level; k++) {
        pn_mesh next;
        s = subdivide(&next, &cur, 1, radius);
        pn_mesh_free(&cur);
        if (s != PN_OK) {
            memset(m, 0, sizeof *m);
            return s;
        }
        cur = next;
    }
    *m = cur;
    return PN_OK;
}

pn_status pn_grid_patch(pn_mesh *m, int nx, int ny, double sx, double sy) {
    PN_ASSERT(nx >= 2 && ny >= 2);
    pn_status s = pn_mesh_alloc(m, nx * ny, 2 * (nx - 1) * (ny - 1), 0);
    if (s != PN_OK) return s;
    for (int j = 0; j < ny; j++)
        for (int i = 0; i < nx; i++) {
            double *p = m->V + 3 * (size_t)(j * nx + i);
            p[0] = sx * i / (nx - 1);
            p[1] = sy * j / (ny - 1);
            p[2] = 0;
        }
    int f = 0;
    for (int j = 0; j + 1 < ny; j++)
        for (int i = 0; i + 1 < nx; i++) {
            int a = j * nx + i, b = a + 1, c = a + nx, d = c + 1;
            int32_t *F = m->F + 6 * (size_t)f;
            if ((i + j) % 2 == 0) {
                const int32_t q[6] = {a, b, d, a, d, c};
                memcpy(F, q, sizeof q);
            } else {
                const int32_t q[6] = {a, b, c, b, d, c};
                memcpy(F, q, sizeof q);
            }
            f++;
        }
    return PN_OK;
}

pn_status pn_tetrahedron(pn_mesh *m) {
    pn_status s = pn_mesh_alloc(m, 4, 4, 0);
    if (s != PN_OK) return s;
    const double V[4][3] = {{1, 1, 1}, {1, -1, -1}, {-1, 1, -1}, {-1, -1, 1}};
    const int32_t F[4][3] = {{0, 1, 2}, {0, 3, 1}, {0, 2, 3}, {1, 3, 2}};
    memcpy(m->V, V, sizeof V);
    memcpy(m->F, F, sizeof F);
    return PN_OK;
}

pn_status pn_uv_ellipsoid(pn_mesh *m, int nu, int nlat, double a, double b, double c, double twist) {
    PN_ASSERT(nu >= 3 && nlat >= 2);
    const int nv = nu * (nlat - 1) + 2, nf = 2 * nu * (nlat - 1), base = 1 + (nlat - 2) * nu;
    pn_status s = pn_mesh_alloc(m, nv, nf, 0);
    if (s != PN_OK) return s;
    m->V[1] = b;                 /* north pole: vertex 0; south pole: vertex nv - 1 */
    m->V[3 * (nv - 1) + 1] = -b;
    for (int j = 1; j < nlat; j++)
        for (int i = 0; i < nu; i++) {
            double th = M_PI * j / nlat, ph = 2 * M_PI * i / nu + twist * j;
            double *p = m->V + 3 * (1 + (j - 1) * nu + i);
            p[0] = a * sin(th) * cos(ph);
            p[1] = b * cos(th);
            p[2] = c * sin(th) * sin(ph);
        }
    int f = 0;
    for (int i = 0; i < nu; i++) {   /* the two caps */
        int32_t *q = m->F + 3 * f++;
        q[0] = 0; q[1] = 1 + (i + 1) % nu; q[2] = 1 + i;
        q = m->F + 3 * f++;
        q[0] = nv - 1; q[1] = base + i; q[2] = base + (i + 1) % nu;
    }
    for (int j = 1; j + 1 < nlat; j++)   /* the bands between rings */
        for (int i = 0; i < nu; i++) {
            int a0 = 1 + (j - 1) * nu + i, a1 = 1 + (j - 1) * nu + (i + 1) % nu;
            int32_t *q = m->F + 3 * f++;
            q[0] = a0; q[1] = a1; q[2] = a1 + nu;
            q = m->F + 3 * f++;
            q[0] = a0; q[1] = a1 + nu; q[2] = a0 + nu;
        }
    return PN_OK;
}
