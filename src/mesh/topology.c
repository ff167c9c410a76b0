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
#include <stdio.h>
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

/* Scratch of pn_mesh_topology_compute (each array named for what it holds). */
typedef struct {
    long     nh;      /* half-edges: 3 nf */
    halfedge *he;     /* nh, sorted by edge key after scan_edges */
    int      *vp;     /* nv: union-find of vertices over edges (components) */
    int      *bp;     /* nv: union-find over boundary edges (boundary loops) */
    int      *cp;     /* nh: union-find of corners (fans around a vertex) */
    char     *used;   /* nv: referenced by a face */
    char     *onb;    /* nv: on a boundary edge */
    tri      *tris;   /* nf: sorted vertex triples (duplicate faces) */
    spoke    *sp;     /* 2 nh: the two edges of every corner */
} topo_ws;

static void topo_ws_free(topo_ws *w) {
    pn_free(w->he); pn_free(w->vp); pn_free(w->bp); pn_free(w->cp); pn_free(w->used);
    pn_free(w->onb); pn_free(w->tris); pn_free(w->sp);
}

static pn_status topo_ws_init(topo_ws *w, int nv, int nf) {
    memset(w, 0, sizeof *w);
    w->nh = 3L * nf;
    w->he = pn_malloc_array((size_t)w->nh, sizeof *w->he);
    w->vp = pn_malloc_array((size_t)nv, sizeof *w->vp);
    w->bp = pn_malloc_array((size_t)nv, sizeof *w->bp);
    w->cp = pn_malloc_array((size_t)w->nh, sizeof *w->cp);
    w->used = pn_calloc((size_t)nv, 1);
    w->onb = pn_calloc((size_t)nv, 1);
    w->tris = pn_malloc_array((size_t)nf, sizeof *w->tris);
    w->sp = pn_malloc_array((size_t)(2 * w->nh), sizeof *w->sp);
    if (!w->he || !w->vp || !w->bp || !w->cp || !w->used || !w->onb || !w->tris || !w->sp) {
        topo_ws_free(w);
        return PN_ERR_NOMEM;
    }
    for (int i = 0; i < nv; i++) w->vp[i] = w->bp[i] = i;
    return PN_OK;
}

/* Bounding box, area, degenerate / duplicate faces, unreferenced vertices; fills the half-edges,
 * spokes and corner sets and joins the vertices of every edge. */
static void scan_faces(pn_mesh_topology *t, const pn_mesh *m, topo_ws *w) {
    const int nv = m->nv, nf = m->nf;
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
            w->used[a] = 1;
            uf_union(w->vp, a, b);
            int32_t lo = a < b ? a : b, hi = a < b ? b : a;
            w->he[3 * f + k] = (halfedge){(uint64_t)(uint32_t)lo << 32 | (uint32_t)hi, f,
                                          a < b ? 1 : -1};
            double d = dist(m->V + 3 * a, m->V + 3 * b);
            if (d > emax) emax = d;
            /* spokes of corner (f, k) at vertex F[k]: the edges to its two neighbours */
            w->sp[6 * f + 2 * k] = (spoke){F[k], F[(k + 1) % 3], 3 * f + k};
            w->sp[6 * f + 2 * k + 1] = (spoke){F[k], F[(k + 2) % 3], 3 * f + k};
            w->cp[3 * f + k] = 3 * f + k;
        }
        double area = pn_face_area_of(m, f);
        t->area += area;
        if (F[0] == F[1] || F[1] == F[2] || F[0] == F[2] || 2 * area <= 1e-12 * emax * emax)
            t->n_degenerate++;
        w->tris[f] = (tri){{F[0], F[1], F[2]}};
        qsort(w->tris[f].v, 3, sizeof(int32_t), cmp_i32);
    }
    for (int i = 0; i < nv; i++) t->n_unreferenced += !w->used[i];
    qsort(w->tris, (size_t)nf, sizeof *w->tris, cmp_tri);
    for (int f = 1; f < nf; f++) t->n_duplicate_faces += !cmp_tri(&w->tris[f - 1], &w->tris[f]);
}

/* Edges (sorted half-edges grouped by key): count, mean length, boundary / non-manifold /
 * inconsistently oriented edges, boundary vertices and loops. */
static void scan_edges(pn_mesh_topology *t, const pn_mesh *m, topo_ws *w) {
    const long nh = w->nh;
    const halfedge *he = w->he;
    qsort(w->he, (size_t)nh, sizeof *w->he, cmp_he);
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
            uf_union(w->bp, a, b);
            w->onb[a] = w->onb[b] = 1;
        } else if (c >= 3) {
            t->n_nonmanifold_edges++;
        } else if (he[i].dir == he[i + 1].dir && a != b) {
            t->n_inconsistent_edges++;
        }
        i = j;
    }
    t->mean_edge = t->ne ? elen / t->ne : 0;
    /* boundary loops = components of the boundary-edge graph */
    for (int v = 0; v < m->nv; v++) t->n_boundary_loops += w->onb[v] && uf_find(w->bp, v) == v;
}

/* Fans: corners at the same vertex sharing an edge (same other endpoint) are joined; a vertex
 * with two or more fans is non-manifold. */
static pn_status count_nonmanifold_vertices(pn_mesh_topology *t, const pn_mesh *m, topo_ws *w) {
    const long nh = w->nh;
    qsort(w->sp, (size_t)(2 * nh), sizeof *w->sp, cmp_spoke);
    for (long i = 1; i < 2 * nh; i++)
        if (w->sp[i].v == w->sp[i - 1].v && w->sp[i].other == w->sp[i - 1].other)
            uf_union(w->cp, w->sp[i].corner, w->sp[i - 1].corner);
    int *fans = pn_calloc((size_t)m->nv, sizeof *fans);
    if (!fans) return PN_ERR_NOMEM;
    for (long c = 0; c < nh; c++)
        if (uf_find(w->cp, (int)c) == c && ++fans[m->F[c]] == 2) t->n_nonmanifold_vertices++;
    pn_free(fans);
    return PN_OK;
}

/* Genus of an oriented manifold: per component chi = V - E + F and b boundary loops give
 * g = (2 - chi - b) / 2; -1 when some component's value is not a non-negative integer. */
static pn_status compute_genus(pn_mesh_topology *t, const pn_mesh *m, const topo_ws *w) {
    const int nv = m->nv;
    const long nh = w->nh;
    /* per-component chi and boundary loops, indexed by component root */
    int *comp_v = pn_calloc((size_t)nv * 2, sizeof *comp_v);   /* [2v] = chi, [2v+1] = loops */
    if (!comp_v) return PN_ERR_NOMEM;
    for (int v = 0; v < nv; v++) {
        if (!w->used[v]) continue;
        int r = uf_find(w->vp, v);
        comp_v[2 * r] += 1;
        if (w->onb[v] && uf_find(w->bp, v) == v) comp_v[2 * r + 1] += 1;
    }
    for (int f = 0; f < m->nf; f++) comp_v[2 * uf_find(w->vp, m->F[3 * f])] += 1;
    for (long i = 0; i < nh;) {
        long j = i;
        while (j < nh && w->he[j].key == w->he[i].key) j++;
        comp_v[2 * uf_find(w->vp, (int)(w->he[i].key >> 32))] -= 1;
        i = j;
    }
    int g = 0, ok = 1;
    for (int v = 0; v < nv; v++) {
        if (!w->used[v] || uf_find(w->vp, v) != v) continue;
        int x = 2 - comp_v[2 * v] - comp_v[2 * v + 1];
        if (x < 0 || x % 2) ok = 0;
        g += x / 2;
    }
    t->genus = ok ? g : -1;
    pn_free(comp_v);
    return PN_OK;
}

static int cmp_double(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* The median of n values (reordered in place). */
static double median_of(double *x, long n) {
    qsort(x, (size_t)n, sizeof *x, cmp_double);
    return n % 2 ? x[n / 2] : 0.5 * (x[n / 2 - 1] + x[n / 2]);
}

/* Median edge length and the vertices farther than PN_MESH_FAR_FACTOR median edges from the
 * per-axis median of the vertices (in any coordinate): a coordinate of 1e30 in a hand. */
static pn_status count_far_vertices(pn_mesh_topology *t, const pn_mesh *m) {
    long n = 3L * m->nf > m->nv ? 3L * m->nf : m->nv;
    double *buf = pn_malloc_array((size_t)n, sizeof *buf), c[3];
    if (!buf) return PN_FAIL(PN_ERR_NOMEM, "mesh topology: out of memory");
    for (long i = 0; i < 3L * m->nf; i++) {
        const int32_t *F = m->F + 3 * (i / 3);
        buf[i] = dist(m->V + 3 * F[i % 3], m->V + 3 * F[(i % 3 + 1) % 3]);
    }
    t->median_edge = median_of(buf, 3L * m->nf);
    for (int k = 0; k < 3; k++) {
        for (int v = 0; v < m->nv; v++) buf[v] = m->V[3 * v + k];
        c[k] = median_of(buf, m->nv);
    }
    pn_free(buf);
    const double lim = PN_MESH_FAR_FACTOR * t->median_edge;
    for (int v = 0; v < m->nv && lim > 0; v++)
        for (int k = 0; k < 3; k++)
            if (fabs(m->V[3 * v + k] - c[k]) > lim) { t->n_far_vertices++; break; }
    return PN_OK;
}

pn_status pn_mesh_topology_compute(pn_mesh_topology *t, const pn_mesh *m) {
    memset(t, 0, sizeof *t);
    t->nv = m->nv;
    t->nf = m->nf;
    topo_ws w;
    pn_status s = topo_ws_init(&w, m->nv, m->nf);
    if (s != PN_OK) return s;
    scan_faces(t, m, &w);
    scan_edges(t, m, &w);
    s = count_nonmanifold_vertices(t, m, &w);
    if (s == PN_OK) s = count_far_vertices(t, m);
    if (s == PN_OK) {
        int nref = m->nv - t->n_unreferenced;
        t->euler = nref - t->ne + m->nf;
        for (int v = 0; v < m->nv; v++) t->n_components += w.used[v] && uf_find(w.vp, v) == v;
        t->manifold = t->n_nonmanifold_edges == 0 && t->n_nonmanifold_vertices == 0;
        t->oriented = t->manifold && t->n_inconsistent_edges == 0;
        t->closed = t->manifold && t->n_boundary_edges == 0;
        t->genus = -1;
        if (t->oriented) s = compute_genus(t, m, &w);
    }
    topo_ws_free(&w);
    if (s != PN_OK) memset(t, 0, sizeof *t);
    return s;
}

int pn_mesh_warning_text(const pn_mesh *m, char *buf, size_t n) {
    pn_mesh_topology t;
    if (n) buf[0] = 0;
    if (pn_mesh_topology_compute(&t, m) != PN_OK) return -1;
    const struct { int count; const char *one, *many; } k[] = {
        {t.n_duplicate_faces, "duplicate face", "duplicate faces"},
        {t.n_nonmanifold_edges, "non-manifold edge", "non-manifold edges"},
        {t.n_unreferenced, "isolated vertex", "isolated vertices"},
        {t.n_degenerate, "zero-area face", "zero-area faces"},
        {t.n_far_vertices, "vertex far out (beyond 1e6 median edges)",
         "vertices far out (beyond 1e6 median edges)"}};
    int kinds = 0;
    size_t used = 0;
    for (size_t i = 0; i < sizeof k / sizeof k[0]; i++) {
        if (!k[i].count) continue;
        int w = snprintf(buf + used, used < n ? n - used : 0, "%s%d %s", kinds ? ", " : "",
                         k[i].count, k[i].count == 1 ? k[i].one : k[i].many);
        if (w > 0) used += (size_t)w;
        if (used >= n) used = n ? n - 1 : 0;
        kinds++;
    }
    return kinds;
}
