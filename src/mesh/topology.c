/* src/mesh/topology.c — counts and diagnostics of a triangle mesh: edges, boundary loops,
 * components, manifoldness, orientation, Euler characteristic and genus, bbox, area.
 *
 * Half-edges (a -> b, one per face corner) are sorted by their undirected key (min, max): an
 * undirected edge with one half-edge is a boundary edge, with three or more a non-manifold edge,
 * with two in the same direction an orientation flip.  Components and boundary loops come from
 * union-find over vertices; a vertex is non-manifold when its incident faces split into more than
 * one fan (union-find over its corners through the edges they share).
 * Genus of a component c (oriented manifold): g_c = (2 - chi_c - b_c) / 2 with
 * chi_c = V_c - E_c + F_c and b_c its boundary loops.
 */
#include "mesh/mesh.h"
#include "core/vec3.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct { uint64_t key; int face; int dir; } halfedge;   /* dir: +1 if a < b along face */

static int cmp_he(const void *x, const void *y) {
    const halfedge *a = x, *b = y;
    if (a->key != b->key) return a->key < b->key ? -1 : 1;
    return (a->face > b->face) - (a->face < b->face);
}

static int uf_find(int *p, int x) {
    while (p[x] != x) { p[x] = p[p[x]]; x = p[x]; }
    return x;
}
static void uf_union(int *p, int a, int b) {
    a = uf_find(p, a);
    b = uf_find(p, b);
    if (a != b) p[a < b ? b : a] = a < b ? a : b;
}

typedef struct { int32_t v[3]; } tri;
static int cmp_tri(const void *x, const void *y) { return memcmp(x, y, sizeof(tri)); }
static int cmp_i32(const void *x, const void *y) {
    int32_t a = *(const int32_t *)x, b = *(const int32_t *)y;
    return (a > b) - (a < b);
}

/* corner adjacency entry: vertex v sees the edge (v, other) in corner c */
typedef struct { int32_t v, other; int corner; } spoke;
static int cmp_spoke(const void *x, const void *y) {
    const spoke *a = x, *b = y;
    if (a->v != b->v) return (a->v > b->v) - (a->v < b->v);
    if (a->other != b->other) return (a->other > b->other) - (a->other < b->other);
    return (a->corner > b->corner) - (a->corner < b->corner);
}

void pn_face_cross(const pn_mesh *m, int f, double c[3], double *emax2) {
    const double *a = m->V + 3 * (size_t)m->F[3 * f], *b = m->V + 3 * (size_t)m->F[3 * f + 1],
                 *d = m->V + 3 * (size_t)m->F[3 * f + 2];
    pn_vec3_tri_cross(a, b, d, c);
    if (emax2) {
        double e1[3], e2[3], e3[3];
        pn_vec3_sub(b, a, e1);
        pn_vec3_sub(d, a, e2);
        pn_vec3_sub(d, b, e3);
        *emax2 = fmax(pn_vec3_dot(e1, e1), fmax(pn_vec3_dot(e2, e2), pn_vec3_dot(e3, e3)));
    }
}

double pn_face_area_of(const pn_mesh *m, int f) {
    double c[3];
    pn_face_cross(m, f, c, NULL);
    return 0.5 * pn_vec3_norm(c);
}

static double dist(const double *a, const double *b) {
    double x = a[0] - b[0], y = a[1] - b[1], z = a[2] - b[2];
    return sqrt(x * x + y * y + z * z);
}

pn_status pn_mesh_topology_compute(pn_mesh_topology *t, const pn_mesh *m) {
    memset(t, 0, sizeof *t);
    int nv = m->nv, nf = m->nf;
    long nh = 3L * nf;
    t->nv = nv;
    t->nf = nf;
    halfedge *he = pn_malloc_array((size_t)nh, sizeof *he);
    int *vp = pn_malloc_array((size_t)nv, sizeof *vp);      /* components */
    int *bp = pn_malloc_array((size_t)nv, sizeof *bp);      /* boundary loops */
    char *used = pn_calloc((size_t)nv, 1);
    tri *tris = pn_malloc_array((size_t)nf, sizeof *tris);
    spoke *sp = pn_malloc_array((size_t)(2 * nh), sizeof *sp);
    int *cp = pn_malloc_array((size_t)nh, sizeof *cp);      /* corner fans */
    int *comp_v = NULL;
    pn_status s = PN_OK;
    if (!he || !vp || !bp || !used || !tris || !sp || !cp) { s = PN_ERR_NOMEM; goto done; }

    for (int i = 0; i < nv; i++) vp[i] = bp[i] = i;
    for (int k = 0; k < 3; k++) { t->bbox_min[k] = INFINITY; t->bbox_max[k] = -INFINITY; }
    for (int i = 0; i < nv; i++)
        for (int k = 0; k < 3; k++) {
            double x = m->V[3 * i + k];
            if (x < t->bbox_min[k]) t->bbox_min[k] = x;
            if (x > t->bbox_max[k]) t->bbox_max[k] = x;
        }

    for (int f = 0; f < nf; f++) {
        const int32_t *F = m->F + 3 * f;
        double emax = 0;
        for (int k = 0; k < 3; k++) {
            int32_t a = F[k], b = F[(k + 1) % 3];
            used[a] = 1;
            uf_union(vp, a, b);
            int32_t lo = a < b ? a : b, hi = a < b ? b : a;
            he[3 * f + k] = (halfedge){(uint64_t)(uint32_t)lo << 32 | (uint32_t)hi, f,
                                       a < b ? 1 : -1};
            double d = dist(m->V + 3 * a, m->V + 3 * b);
            if (d > emax) emax = d;
            /* spokes of corner (f, k) at vertex F[k]: the edges to its two neighbours */
            sp[6 * f + 2 * k] = (spoke){F[k], F[(k + 1) % 3], 3 * f + k};
            sp[6 * f + 2 * k + 1] = (spoke){F[k], F[(k + 2) % 3], 3 * f + k};
            cp[3 * f + k] = 3 * f + k;
        }
        double area = pn_face_area_of(m, f);
        t->area += area;
        if (F[0] == F[1] || F[1] == F[2] || F[0] == F[2] || 2 * area <= 1e-12 * emax * emax)
            t->n_degenerate++;
        tris[f] = (tri){{F[0], F[1], F[2]}};
        qsort(tris[f].v, 3, sizeof(int32_t), cmp_i32);
    }
    for (int i = 0; i < nv; i++) t->n_unreferenced += !used[i];

    qsort(tris, (size_t)nf, sizeof *tris, cmp_tri);
    for (int f = 1; f < nf; f++) t->n_duplicate_faces += !cmp_tri(&tris[f - 1], &tris[f]);

    qsort(he, (size_t)nh, sizeof *he, cmp_he);
    double elen = 0;
    for (long i = 0; i < nh;) {
        long j = i;
        while (j < nh && he[j].key == he[i].key) j++;
        long c = j - i;
        int32_t a = (int32_t)(he[i].key >> 32), b = (int32_t)(he[i].key & 0xffffffffu);
        t->ne++;
        elen += dist(m->V + 3 * a, m->V + 3 * b);
        if (c == 1) {
            t->n_boundary_edges++;
            uf_union(bp, a, b);
        } else if (c >= 3) {
            t->n_nonmanifold_edges++;
        } else if (he[i].dir == he[i + 1].dir && a != b) {
            t->n_inconsistent_edges++;
        }
        i = j;
    }
    t->mean_edge = t->ne ? elen / t->ne : 0;

    /* boundary loops = components of the boundary-edge graph */
    char *onb = (char *)tris;   /* reuse: nv bytes fit in nf * 12 bytes only if nf*12 >= nv */
    char *onb_own = NULL;
    if ((size_t)nf * sizeof(tri) < (size_t)nv) {
        onb_own = pn_calloc((size_t)nv, 1);
        if (!onb_own) { s = PN_ERR_NOMEM; goto done; }
        onb = onb_own;
    } else memset(onb, 0, (size_t)nv);
    for (long i = 0; i < nh;) {
        long j = i;
        while (j < nh && he[j].key == he[i].key) j++;
        if (j - i == 1) {
            onb[he[i].key >> 32] = 1;
            onb[he[i].key & 0xffffffffu] = 1;
        }
        i = j;
    }
    for (int v = 0; v < nv; v++) t->n_boundary_loops += onb[v] && uf_find(bp, v) == v;

    /* fans: corners at the same vertex sharing an edge (same other endpoint) are joined */
    qsort(sp, (size_t)(2 * nh), sizeof *sp, cmp_spoke);
    for (long i = 1; i < 2 * nh; i++)
        if (sp[i].v == sp[i - 1].v && sp[i].other == sp[i - 1].other)
            uf_union(cp, sp[i].corner, sp[i - 1].corner);
    {
        int *fans = pn_calloc((size_t)nv, sizeof *fans);
        if (!fans) { pn_free(onb_own); s = PN_ERR_NOMEM; goto done; }
        for (long c = 0; c < nh; c++)
            if (uf_find(cp, (int)c) == c && ++fans[m->F[c]] == 2) t->n_nonmanifold_vertices++;
        pn_free(fans);
    }

    int nref = nv - t->n_unreferenced;
    t->euler = nref - t->ne + nf;
    for (int v = 0; v < nv; v++) t->n_components += used[v] && uf_find(vp, v) == v;
    t->manifold = t->n_nonmanifold_edges == 0 && t->n_nonmanifold_vertices == 0;
    t->oriented = t->manifold && t->n_inconsistent_edges == 0;
    t->closed = t->manifold && t->n_boundary_edges == 0;
    t->genus = -1;
    if (t->oriented) {
        /* per-component chi and boundary loops, indexed by component root */
        comp_v = pn_calloc((size_t)nv * 2, sizeof *comp_v);   /* [2v] = chi, [2v+1] = loops */
        if (!comp_v) { s = PN_ERR_NOMEM; goto done; }
        for (int v = 0; v < nv; v++) {
            if (!used[v]) continue;
            int r = uf_find(vp, v);
            comp_v[2 * r] += 1;
            if (onb[v] && uf_find(bp, v) == v) comp_v[2 * r + 1] += 1;
        }
        for (int f = 0; f < nf; f++) comp_v[2 * uf_find(vp, m->F[3 * f])] += 1;
        for (long i = 0; i < nh;) {
            long j = i;
            while (j < nh && he[j].key == he[i].key) j++;
            comp_v[2 * uf_find(vp, (int)(he[i].key >> 32))] -= 1;
            i = j;
        }
        int g = 0, ok = 1;
        for (int v = 0; v < nv; v++) {
            if (!used[v] || uf_find(vp, v) != v) continue;
            int x = 2 - comp_v[2 * v] - comp_v[2 * v + 1];
            if (x < 0 || x % 2) ok = 0;
            g += x / 2;
        }
        t->genus = ok ? g : -1;
    }
    pn_free(onb_own);
done:
    pn_free(he); pn_free(vp); pn_free(bp); pn_free(used); pn_free(tris); pn_free(sp);
    pn_free(cp); pn_free(comp_v);
    if (s != PN_OK) memset(t, 0, sizeof *t);
    return s;
}
