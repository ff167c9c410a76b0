/* src/edit/locality.c — locality report of a partial deformation, and edge-graph distances.
 *
 * Dijkstra with a binary heap over the undirected edge graph (edge length = Euclidean length);
 * the report itself is described in locality.h.  Shapes: nv, nf of X; V nv x 3.
 */
#include "edit/locality.h"
#include "core/vec3.h"
#include "edit/mask.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Vertex adjacency in CSR form (each undirected edge twice). */
static pn_status adjacency(const pn_mesh *X, long **ptr_out, int **adj_out) {
    const int nv = X->nv, nf = X->nf;
    long *ptr = pn_calloc((size_t)nv + 1, sizeof *ptr);
    int *adj = pn_malloc_array((size_t)nf * 6 + 1, sizeof *adj);
    long *fill = pn_calloc((size_t)nv + 1, sizeof *fill);
    if (!ptr || !adj || !fill) {
        pn_free(ptr); pn_free(adj); pn_free(fill);
        return PN_ERR_NOMEM;
    }
    for (int t = 0; t < nf; t++)
        for (int c = 0; c < 3; c++) ptr[X->F[3 * t + c] + 1] += 2;
    for (int v = 0; v < nv; v++) ptr[v + 1] += ptr[v];
    for (int t = 0; t < nf; t++)
        for (int c = 0; c < 3; c++) {
            int a = X->F[3 * t + c], b = X->F[3 * t + (c + 1) % 3], d = X->F[3 * t + (c + 2) % 3];
            adj[ptr[a] + fill[a]++] = b;
            adj[ptr[a] + fill[a]++] = d;
        }
    pn_free(fill);
    *ptr_out = ptr;
    *adj_out = adj;
    return PN_OK;
}

typedef struct { double d; int v; } heap_item;

static void heap_push(heap_item *h, long *n, heap_item x) {
    long i = (*n)++;
    while (i > 0) {
        long p = (i - 1) / 2;
        if (h[p].d <= x.d) break;
        h[i] = h[p];
        i = p;
    }
    h[i] = x;
}

static heap_item heap_pop(heap_item *h, long *n) {
    heap_item top = h[0], x = h[--(*n)];
    long i = 0;
    for (;;) {
        long c = 2 * i + 1;
        if (c >= *n) break;
        if (c + 1 < *n && h[c + 1].d < h[c].d) c++;
        if (h[c].d >= x.d) break;
        h[i] = h[c];
        i = c;
    }
    if (*n > 0) h[i] = x;
    return top;
}

pn_status pn_edit_edge_distances(const pn_mesh *X, const uint8_t *src, double *d) {
    long *ptr;
    int *adj;
    pn_status s = adjacency(X, &ptr, &adj);
    if (s != PN_OK) return s;
    long cap = ptr[X->nv] + X->nv + 1, n = 0;
    heap_item *h = pn_malloc_array((size_t)cap, sizeof *h);
    if (!h) { pn_free(ptr); pn_free(adj); return PN_ERR_NOMEM; }
    for (int v = 0; v < X->nv; v++) {
        d[v] = src[v] ? 0 : INFINITY;
        if (src[v]) heap_push(h, &n, (heap_item){0, v});
    }
    while (n > 0) {
        heap_item it = heap_pop(h, &n);
        if (it.d > d[it.v]) continue;
        const double *p = X->V + 3 * it.v;
        for (long k = ptr[it.v]; k < ptr[it.v + 1]; k++) {
            int u = adj[k];
            const double *q = X->V + 3 * u;
            double e = sqrt((p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) +
                            (p[2] - q[2]) * (p[2] - q[2]));
            if (it.d + e < d[u]) {
                d[u] = it.d + e;
                PN_ASSERT(n < cap);
                heap_push(h, &n, (heap_item){d[u], u});
            }
        }
    }
    pn_free(h);
    pn_free(ptr);
    pn_free(adj);
    return PN_OK;
}

double pn_edit_mean_edge_length(const pn_mesh *X) {
    double sum = 0;
    for (int t = 0; t < X->nf; t++)
        for (int c = 0; c < 3; c++) {
            const double *p = X->V + 3 * X->F[3 * t + c], *q = X->V + 3 * X->F[3 * t + (c + 1) % 3];
            sum += sqrt((p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) +
                        (p[2] - q[2]) * (p[2] - q[2]));
        }
    return X->nf ? sum / (3.0 * X->nf) : 0;
}

static void face_normal(const double *V, const int32_t *f, double n[3]) {
    pn_vec3_tri_cross(V + 3 * f[0], V + 3 * f[1], V + 3 * f[2], n);
    pn_vec3_normalize(n);
}

static double angle_deg(const double *a, const double *b) {
    double c = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    c = c > 1 ? 1 : c < -1 ? -1 : c;
    return acos(c) * (180.0 / M_PI);
}

typedef struct { long key; int face; } half_edge;

static int cmp_half(const void *a, const void *b) {
    const half_edge *x = a, *y = b;
    if (x->key != y->key) return x->key < y->key ? -1 : 1;
    return x->face - y->face;
}

/* The normal-angle part of the report: per manifold edge, the change of the dihedral angle of
 * V against X (and the error against Yref), summed on the border, inside and outside the region.
 * Scratch: nX, nV (nf x 3), nY (nf x 3 when Yref), he (3 nf). */
static void normal_angle_changes(const pn_mesh *X, const double *V, const double *Yref,
                                 const double *region, double *nX, double *nV, double *nY,
                                 half_edge *he, pn_edit_locality *out) {
    const int nv = X->nv, nf = X->nf;
    for (int t = 0; t < nf; t++) {
        face_normal(X->V, X->F + 3 * t, nX + 3 * t);
        face_normal(V, X->F + 3 * t, nV + 3 * t);
        if (Yref) face_normal(Yref, X->F + 3 * t, nY + 3 * t);
        for (int c = 0; c < 3; c++) {
            long a = X->F[3 * t + c], b = X->F[3 * t + (c + 1) % 3];
            he[3 * t + c].key = a < b ? a * nv + b : b * nv + a;
            he[3 * t + c].face = t;
        }
    }
    qsort(he, (size_t)nf * 3, sizeof *he, cmp_half);
    double sj_b = 0, sj_i = 0, sj_o = 0, sa_b = 0, sa_i = 0, sa_o = 0, sy_b = 0;
    long n_i = 0, n_o = 0;
    for (long k = 0; k + 1 < 3L * nf; k++) {
        if (he[k].key != he[k + 1].key) continue;
        int t1 = he[k].face, t2 = he[k + 1].face;
        double aV = angle_deg(nV + 3 * t1, nV + 3 * t2), aX = angle_deg(nX + 3 * t1, nX + 3 * t2);
        double j = fabs(aV - aX), aY = Yref ? angle_deg(nY + 3 * t1, nY + 3 * t2) : 0;
        double ae = fabs(aV - aY);
        int i1 = region[t1] >= 0.5, i2 = region[t2] >= 0.5;
        if (i1 != i2) {
            sj_b += j;
            sa_b += ae;
            sy_b += fabs(aY - aX);
            out->n_border_edges++;
            if (j > out->jump_border_max_deg) out->jump_border_max_deg = j;
            if (ae > out->angle_err_border_max_deg) out->angle_err_border_max_deg = ae;
        } else if (i1) { sj_i += j; sa_i += ae; n_i++; }
        else { sj_o += j; sa_o += ae; n_o++; }
        k++;   /* a manifold edge has two half-edges; skip the partner */
    }
    out->jump_border_deg = out->n_border_edges ? sj_b / out->n_border_edges : NAN;
    out->jump_inside_deg = n_i ? sj_i / (double)n_i : NAN;
    out->jump_outside_deg = n_o ? sj_o / (double)n_o : NAN;
    if (Yref) {
        out->ref_jump_border_deg = out->n_border_edges ? sy_b / out->n_border_edges : NAN;
        out->angle_err_border_deg = out->n_border_edges ? sa_b / out->n_border_edges : NAN;
        out->angle_err_inside_deg = n_i ? sa_i / (double)n_i : NAN;
        out->angle_err_outside_deg = n_o ? sa_o / (double)n_o : NAN;
    } else {
        out->angle_err_border_max_deg = 0;
    }
}

pn_status pn_edit_locality_compute(const pn_mesh *X, const double *V, const double *Yref,
                                   const double *region,
                                   double bin_width, int n_side, pn_edit_locality *out) {
    PN_ASSERT(n_side >= 1 && n_side <= PN_LOCALITY_MAX_SIDE);
    const int nv = X->nv, nf = X->nf;
    memset(out, 0, sizeof *out);
    uint8_t *cnt_in = pn_calloc((size_t)nv, 1), *cnt_out = pn_calloc((size_t)nv, 1);
    uint8_t *border = pn_calloc((size_t)nv, 1);
    double *dist = pn_malloc_array((size_t)nv, sizeof *dist);
    double *nX = pn_malloc_array((size_t)nf * 3, sizeof *nX);
    double *nV = pn_malloc_array((size_t)nf * 3, sizeof *nV);
    double *nY = Yref ? pn_malloc_array((size_t)nf * 3, sizeof *nY) : NULL;
    half_edge *he = pn_malloc_array((size_t)nf * 3, sizeof *he);
    pn_status s = PN_OK;
    if (!cnt_in || !cnt_out || !border || !dist || !nX || !nV || !he || (Yref && !nY)) {
        s = PN_ERR_NOMEM;
        goto done;
    }
    int n_region = 0;
    for (int t = 0; t < nf; t++) {
        int in = region[t] >= 0.5;
        n_region += in;
        for (int c = 0; c < 3; c++) {
            int v = X->F[3 * t + c];
            if (in) cnt_in[v] = 1;
            else cnt_out[v] = 1;
        }
    }
    if (n_region == 0 || n_region == nf) {
        s = PN_FAIL(PN_ERR_INVALID, "locality: the region covers %s of the %d faces, so it has "
                    "no border", n_region ? "all" : "none", nf);
        goto done;
    }
    for (int v = 0; v < nv; v++) border[v] = cnt_in[v] && cnt_out[v];
    if ((s = pn_edit_edge_distances(X, border, dist)) != PN_OK) goto done;
    double h = bin_width > 0 ? bin_width : 2 * pn_edit_mean_edge_length(X);
    out->bin_width = h;
    out->n_side = n_side;
    double sum_in = 0, sum_out = 0, sum_b = 0, e_in = 0, e_out = 0, e_b = 0;
    for (int v = 0; v < nv; v++) {
        if (!cnt_in[v] && !cnt_out[v]) continue;   /* isolated vertex */
        const double *p = V + 3 * v, *q = X->V + 3 * v;
        double d = sqrt((p[0] - q[0]) * (p[0] - q[0]) + (p[1] - q[1]) * (p[1] - q[1]) +
                        (p[2] - q[2]) * (p[2] - q[2]));
        double sd = border[v] ? 0 : cnt_in[v] ? -dist[v] : dist[v];
        double err = 0;
        if (Yref) {
            const double *y = Yref + 3 * v;
            err = sqrt((p[0] - y[0]) * (p[0] - y[0]) + (p[1] - y[1]) * (p[1] - y[1]) +
                       (p[2] - y[2]) * (p[2] - y[2]));
        }
        if (border[v]) { sum_b += d; e_b += err; out->n_border++; }
        else if (cnt_in[v]) { sum_in += d; e_in += err; out->n_in++; }
        else {
            sum_out += d;
            e_out += err;
            out->n_out++;
            if (d > out->max_out) out->max_out = d;
        }
        if (!isfinite(sd)) continue;   /* another component without a border */
        long b = (long)floor(sd / h);
        if (b < -n_side) b = -n_side;
        if (b > n_side - 1) b = n_side - 1;
        out->bin_mean[b + n_side] += d;
        out->bin_count[b + n_side]++;
    }
    for (int i = 0; i < 2 * n_side; i++)
        if (out->bin_count[i]) out->bin_mean[i] /= out->bin_count[i];
        else out->bin_mean[i] = NAN;
    out->mean_in = out->n_in ? sum_in / out->n_in : NAN;
    out->mean_out = out->n_out ? sum_out / out->n_out : NAN;
    out->mean_border = out->n_border ? sum_b / out->n_border : NAN;
    out->ratio_out_in = out->mean_in > 0 ? out->mean_out / out->mean_in : NAN;
    if (Yref) {
        out->has_ref = 1;
        out->err_in = out->n_in ? e_in / out->n_in : NAN;
        out->err_out = out->n_out ? e_out / out->n_out : NAN;
        out->err_border = out->n_border ? e_b / out->n_border : NAN;
    }

    normal_angle_changes(X, V, Yref, region, nX, nV, nY, he, out);
done:
    pn_free(cnt_in);
    pn_free(cnt_out);
    pn_free(border);
    pn_free(dist);
    pn_free(nX);
    pn_free(nV);
    pn_free(nY);
    pn_free(he);
    return s;
}
