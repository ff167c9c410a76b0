/* src/synth/remesh.c — isotropic remeshing of an implicit surface (see remesh.h).
 *
 * Working mesh: V (cap_v×3), F (cap_f×3, F[3f] < 0 marks a dead face), a vertex→face list (CSR)
 * rebuilt before every pass, degree and boundary flags from it.  An operation reads only the
 * neighbourhoods of unlocked vertices (which the CSR still describes exactly) and locks every
 * vertex whose neighbourhood it changes; new vertices and faces are appended and locked.
 * Shape legend: nv vertices, nf face slots; vf_start nv+1, vf 3·nf.
 */
#include "synth/remesh.h"
#include "core/vec3.h"
#include "synth/field.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct dm {
    const pn_synth_identity *id;
    double L;
    double *V;
    int nv;
    long cap_v;
    int32_t *F;
    int nf;
    long cap_f;
    int *vf_start, *vf, *deg, *lock, cap_csr;
    long cap_lock;
    unsigned char *bnd;
    int stamp;
} dm;

static double dist2(const double *a, const double *b) {
    double x = a[0] - b[0], y = a[1] - b[1], z = a[2] - b[2];
    return x * x + y * y + z * z;
}

/* Angle at a of triangle (a, b, c), radians. */
static double angle_at(const double *a, const double *b, const double *c) {
    double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]},
           w[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    double n[3];
    pn_vec3_tri_cross(a, b, c, n);
    return atan2(sqrt(pn_vec3_dot(n, n)), pn_vec3_dot(u, w));
}

static int locked(const dm *d, int v) { return d->lock[v] == d->stamp; }
static void lock_v(dm *d, int v) { d->lock[v] = d->stamp; }

/* Vertex→face lists, degrees and boundary flags of the live faces. */
static pn_status rebuild(dm *d) {
    if (d->nv + 1 > d->cap_csr) {
        int nc = d->cap_csr ? d->cap_csr : 1024;
        while (nc < d->nv + 1) nc *= 2;
        int *a = pn_realloc(d->vf_start, (size_t)nc * sizeof(int));
        if (!a) return PN_ERR_NOMEM;
        d->vf_start = a;
        int *b = pn_realloc(d->deg, (size_t)nc * sizeof(int));
        if (!b) return PN_ERR_NOMEM;
        d->deg = b;
        unsigned char *c = pn_realloc(d->bnd, (size_t)nc);
        if (!c) return PN_ERR_NOMEM;
        d->bnd = c;
        d->cap_csr = nc;
    }
    int *vf = pn_realloc(d->vf, (size_t)(3 * d->nf + 1) * sizeof(int));
    if (!vf) return PN_ERR_NOMEM;
    d->vf = vf;
    memset(d->vf_start, 0, (size_t)(d->nv + 1) * sizeof(int));
    for (int f = 0; f < d->nf; f++)
        if (d->F[3 * f] >= 0)
            for (int k = 0; k < 3; k++) d->vf_start[d->F[3 * f + k] + 1]++;
    for (int v = 0; v < d->nv; v++) d->vf_start[v + 1] += d->vf_start[v];
    int *fill = d->deg; /* reuse as a cursor, then overwrite with degrees */
    for (int v = 0; v < d->nv; v++) fill[v] = d->vf_start[v];
    for (int f = 0; f < d->nf; f++)
        if (d->F[3 * f] >= 0)
            for (int k = 0; k < 3; k++) d->vf[fill[d->F[3 * f + k]]++] = f;
    for (int v = 0; v < d->nv; v++) {
        /* neighbours w with the number of faces holding edge (v, w): 1 = boundary edge */
        int nb[64], cnt[64], n = 0, over = 0;
        for (int i = d->vf_start[v]; i < d->vf_start[v + 1]; i++) {
            const int32_t *t = &d->F[3 * d->vf[i]];
            for (int k = 0; k < 3; k++) {
                int w = t[k];
                if (w == v) continue;
                int j = 0;
                while (j < n && nb[j] != w) j++;
                if (j == n) {
                    if (n == 64) {
                        over = 1;
                        continue;
                    }
                    nb[n] = w;
                    cnt[n++] = 0;
                }
                cnt[j]++;
            }
        }
        d->deg[v] = over ? 64 : n;
        d->bnd[v] = 0;
        for (int j = 0; j < n; j++)
            if (cnt[j] == 1) d->bnd[v] = 1;
    }
    return PN_OK;
}

/* Unique neighbours of an unlocked vertex; returns their number (at most max). */
static int ring(const dm *d, int v, int *out, int max) {
    int n = 0;
    for (int i = d->vf_start[v]; i < d->vf_start[v + 1]; i++) {
        const int32_t *t = &d->F[3 * d->vf[i]];
        for (int k = 0; k < 3; k++) {
            int w = t[k], j = 0;
            if (w == v) continue;
            while (j < n && out[j] != w) j++;
            if (j == n && n < max) out[n++] = w;
        }
    }
    return n;
}

/* Faces holding edge (a, b) and their third vertices; returns the count (at most 3 stored). */
static int edge_faces(const dm *d, int a, int b, int *fs, int *opp) {
    int n = 0;
    for (int i = d->vf_start[a]; i < d->vf_start[a + 1]; i++) {
        const int32_t *t = &d->F[3 * d->vf[i]];
        if (t[0] != b && t[1] != b && t[2] != b) continue;
        if (n < 3) {
            fs[n] = d->vf[i];
            opp[n] = t[0] != a && t[0] != b ? t[0] : t[1] != a && t[1] != b ? t[1] : t[2];
        }
        n++;
    }
    return n;
}

static pn_status add_vertex(dm *d, const double *p) {
    pn_status s = pn_reserve((void **)&d->V, &d->cap_v, d->nv + 1, 3 * sizeof(double));
    if (s) return s;
    if ((s = pn_reserve((void **)&d->lock, &d->cap_lock, d->nv + 1, sizeof(int)))) return s;
    memcpy(&d->V[3 * d->nv], p, 3 * sizeof(double));
    d->lock[d->nv] = d->stamp;
    d->nv++;
    return PN_OK;
}

static pn_status add_face(dm *d, int a, int b, int c) {
    pn_status s = pn_reserve((void **)&d->F, &d->cap_f, d->nf + 1, 3 * sizeof(int32_t));
    if (s) return s;
    d->F[3 * d->nf] = a;
    d->F[3 * d->nf + 1] = b;
    d->F[3 * d->nf + 2] = c;
    d->nf++;
    return PN_OK;
}

static void replace_vertex(int32_t *t, int from, int to) {
    for (int k = 0; k < 3; k++)
        if (t[k] == from) t[k] = to;
}

static void project(const dm *d, double *p, int on_boundary) {
    if (on_boundary && d->id->skel->open) p[1] = d->id->cut_y;
    pn_synth_field_project(d->id, p, on_boundary && d->id->skel->open, 3);
}

/* ---- split ----------------------------------------------------------------------------------- */

static pn_status split_pass(dm *d, double hi, int *count) {
    pn_status s;
    int nf0 = d->nf;
    *count = 0;
    for (int f = 0; f < nf0; f++) {
        for (int i = 0; i < 3 && d->F[3 * f] >= 0; i++) {
            int a = d->F[3 * f + i], b = d->F[3 * f + (i + 1) % 3], c = d->F[3 * f + (i + 2) % 3];
            if (locked(d, a) || locked(d, b)) continue;
            if (dist2(&d->V[3 * a], &d->V[3 * b]) <= hi * hi) continue;
            int fs[3], opp[3], k = edge_faces(d, a, b, fs, opp);
            if (k > 2) continue;
            double p[3];
            for (int c3 = 0; c3 < 3; c3++) p[c3] = 0.5 * (d->V[3 * a + c3] + d->V[3 * b + c3]);
            project(d, p, k == 1);
            if ((s = add_vertex(d, p))) return s;
            int m = d->nv - 1;
            replace_vertex(&d->F[3 * f], b, m);       /* (a, m, c) */
            if ((s = add_face(d, m, b, c))) return s; /* (m, b, c) */
            lock_v(d, a);
            lock_v(d, b);
            lock_v(d, c);
            if (k == 2) {
                int g = fs[0] == f ? fs[1] : fs[0], dd = fs[0] == f ? opp[1] : opp[0];
                replace_vertex(&d->F[3 * g], a, m);        /* (b, a, d) -> (b, m, d) */
                if ((s = add_face(d, m, a, dd))) return s; /* (m, a, d) */
                lock_v(d, dd);
            }
            ++*count;
        }
    }
    return PN_OK;
}

/* ---- collapse -------------------------------------------------------------------------------- */

typedef struct cand {
    double len;
    int a, b;
} cand;

static int cand_cmp(const void *x, const void *y) {
    const cand *p = x, *q = y;
    if (p->len != q->len) return p->len < q->len ? -1 : 1;
    if (p->a != q->a) return p->a < q->a ? -1 : 1;
    return (p->b > q->b) - (p->b < q->b);
}

/* Collapses u into v at x when the link condition, degrees, edge lengths and normals allow. */
static int try_collapse(dm *d, int a, int b, double max_len) {
    int fs[3], opp[3], k = edge_faces(d, a, b, fs, opp);
    if (k < 1 || k > 2) return 0;
    int be = k == 1, u = a, v = b;
    if (d->bnd[a] && d->bnd[b] && !be) return 0;
    if (d->bnd[u] && !d->bnd[v]) {
        u = b;
        v = a;
    }
    for (int j = 0; j < k; j++) {
        if (locked(d, opp[j])) return 0;
        if (d->deg[opp[j]] <= 3) return 0;
    }
    int ru[64], rv[64], nu = ring(d, u, ru, 64), nvv = ring(d, v, rv, 64);
    if (nu >= 64 || nvv >= 64) return 0;
    int common = 0;
    for (int i = 0; i < nu; i++)
        for (int j = 0; j < nvv; j++)
            if (ru[i] == rv[j]) common++;
    if (common != k) return 0;
    double x[3];
    const double *pu = &d->V[3 * u], *pv = &d->V[3 * v];
    if (d->bnd[v] && !be)
        memcpy(x, pv, sizeof x);
    else
        for (int c = 0; c < 3; c++) x[c] = 0.5 * (pu[c] + pv[c]); /* projected by relax */
    if (max_len > 0) {
        for (int i = 0; i < nu; i++)
            if (dist2(x, &d->V[3 * ru[i]]) > max_len * max_len) return 0;
        for (int j = 0; j < nvv; j++)
            if (dist2(x, &d->V[3 * rv[j]]) > max_len * max_len) return 0;
    }
    int ends[2] = {u, v};
    for (int e = 0; e < 2; e++) {
        int w = ends[e];
        for (int i = d->vf_start[w]; i < d->vf_start[w + 1]; i++) {
            const int32_t *t = &d->F[3 * d->vf[i]];
            int hu = t[0] == u || t[1] == u || t[2] == u, hv = t[0] == v || t[1] == v || t[2] == v;
            if (hu && hv) continue;
            const double *P[3];
            for (int c = 0; c < 3; c++) P[c] = (t[c] == u || t[c] == v) ? x : &d->V[3 * t[c]];
            double n0[3], n1[3];
            pn_vec3_tri_cross(&d->V[3 * t[0]], &d->V[3 * t[1]], &d->V[3 * t[2]], n0);
            pn_vec3_tri_cross(P[0], P[1], P[2], n1);
            double l0 = sqrt(pn_vec3_dot(n0, n0)), l1 = sqrt(pn_vec3_dot(n1, n1));
            if (l1 < 1e-6 * d->L * d->L) return 0;
            if (l0 > 1e-9 * d->L * d->L && pn_vec3_dot(n0, n1) < 0.5 * l0 * l1) return 0;
        }
    }
    /* apply: faces of u holding v die, the others take v */
    for (int i = d->vf_start[u]; i < d->vf_start[u + 1]; i++) {
        int32_t *t = &d->F[3 * d->vf[i]];
        if (t[0] == v || t[1] == v || t[2] == v)
            t[0] = -1;
        else
            replace_vertex(t, u, v);
    }
    memcpy(&d->V[3 * v], x, sizeof x);
    lock_v(d, u);
    lock_v(d, v);
    for (int i = 0; i < nu; i++) lock_v(d, ru[i]);
    for (int j = 0; j < nvv; j++) lock_v(d, rv[j]);
    return 1;
}

static pn_status collapse_pass(dm *d, double lo, double max_len, int *count) {
    *count = 0;
    int nc = 0;
    cand *cs = pn_malloc_array((size_t)3 * d->nf + 1, sizeof *cs);
    if (!cs) return PN_ERR_NOMEM;
    for (int f = 0; f < d->nf; f++) {
        if (d->F[3 * f] < 0) continue;
        for (int i = 0; i < 3; i++) {
            int a = d->F[3 * f + i], b = d->F[3 * f + (i + 1) % 3];
            double l2 = dist2(&d->V[3 * a], &d->V[3 * b]);
            if (l2 >= lo * lo) continue;
            if (a > b) { /* keep each interior edge once (from its a < b half); boundary always */
                int fs[3], opp[3];
                if (edge_faces(d, a, b, fs, opp) != 1) continue;
            }
            cs[nc++] = (cand){sqrt(l2), a, b};
        }
    }
    qsort(cs, (size_t)nc, sizeof *cs, cand_cmp);
    for (int i = 0; i < nc; i++) {
        if (locked(d, cs[i].a) || locked(d, cs[i].b)) continue;
        *count += try_collapse(d, cs[i].a, cs[i].b, max_len);
    }
    pn_free(cs);
    return PN_OK;
}

/* ---- flips ----------------------------------------------------------------------------------- */

static int target_deg(const dm *d, int v) { return d->bnd[v] ? 4 : 6; }

/* mode 0: valence, mode 1: Delaunay (sum of opposite angles > π). */
static void flip_pass(dm *d, int mode, int *count) {
    *count = 0;
    for (int f = 0; f < d->nf; f++) {
        for (int i = 0; i < 3 && d->F[3 * f] >= 0; i++) {
            int a = d->F[3 * f + i], b = d->F[3 * f + (i + 1) % 3], c = d->F[3 * f + (i + 2) % 3];
            if (a > b || locked(d, a) || locked(d, b) || locked(d, c)) continue;
            int fs[3], opp[3];
            if (edge_faces(d, a, b, fs, opp) != 2) continue;
            int g = fs[0] == f ? fs[1] : fs[0], e = fs[0] == f ? opp[1] : opp[0];
            if (locked(d, e) || e == c) continue;
            if (d->deg[a] <= 3 || d->deg[b] <= 3) continue;
            int rc[64], nrc = ring(d, c, rc, 64), dup = 0;
            for (int j = 0; j < nrc; j++)
                if (rc[j] == e) dup = 1;
            if (dup) continue;
            const double *A = &d->V[3 * a], *B = &d->V[3 * b], *C = &d->V[3 * c], *E = &d->V[3 * e];
            if (mode == 0) {
                int ta = target_deg(d, a), tb = target_deg(d, b), tc = target_deg(d, c),
                    te = target_deg(d, e);
                int before = abs(d->deg[a] - ta) + abs(d->deg[b] - tb) + abs(d->deg[c] - tc) +
                             abs(d->deg[e] - te);
                int after = abs(d->deg[a] - 1 - ta) + abs(d->deg[b] - 1 - tb) +
                            abs(d->deg[c] + 1 - tc) + abs(d->deg[e] + 1 - te);
                if (after >= before) continue;
            } else {
                if (angle_at(C, A, B) + angle_at(E, B, A) <= 3.14159265358979323846 + 1e-9)
                    continue;
            }
            /* new faces (a, e, c) and (e, b, c); both must agree with the old surface */
            double nf_[3], ng[3], n1[3], n2[3], avg[3];
            pn_vec3_tri_cross(A, B, C, nf_);
            pn_vec3_tri_cross(B, A, E, ng);
            pn_vec3_tri_cross(A, E, C, n1);
            pn_vec3_tri_cross(E, B, C, n2);
            double lf = sqrt(pn_vec3_dot(nf_, nf_)), lg = sqrt(pn_vec3_dot(ng, ng));
            double l1 = sqrt(pn_vec3_dot(n1, n1)), l2 = sqrt(pn_vec3_dot(n2, n2));
            if (l1 < 1e-6 * d->L * d->L || l2 < 1e-6 * d->L * d->L) continue;
            for (int k = 0; k < 3; k++)
                avg[k] = (lf > 0 ? nf_[k] / lf : 0) + (lg > 0 ? ng[k] / lg : 0);
            if (pn_vec3_dot(n1, avg) <= 0 || pn_vec3_dot(n2, avg) <= 0) continue;
            double cos_new = pn_vec3_dot(n1, n2) / (l1 * l2);
            double cos_old = lf > 0 && lg > 0 ? pn_vec3_dot(nf_, ng) / (lf * lg) : -1;
            if (cos_new < 0.7 && cos_new < cos_old) continue;
            int32_t *tf = &d->F[3 * f], *tg = &d->F[3 * g];
            tf[0] = a;
            tf[1] = e;
            tf[2] = c;
            tg[0] = e;
            tg[1] = b;
            tg[2] = c;
            lock_v(d, a);
            lock_v(d, b);
            lock_v(d, c);
            lock_v(d, e);
            ++*count;
        }
    }
}

/* ---- relaxation ------------------------------------------------------------------------------ */

static pn_status relax_pass(dm *d, double lambda) {
    double *P = pn_malloc_array((size_t)d->nv * 3 + 1, sizeof(double));
    if (!P) return PN_ERR_NOMEM;
    for (int v = 0; v < d->nv; v++) {
        double *p = &P[3 * v];
        memcpy(p, &d->V[3 * v], 3 * sizeof(double));
        if (d->vf_start[v] == d->vf_start[v + 1]) continue;
        int r[64], n = ring(d, v, r, 64);
        double q[3] = {0, 0, 0}, nrm[3] = {0, 0, 0};
        int m = 0;
        for (int j = 0; j < n; j++) {
            if (d->bnd[v]) { /* boundary: only the two boundary neighbours */
                int fs[3], opp[3];
                if (edge_faces(d, v, r[j], fs, opp) != 1) continue;
            }
            for (int c = 0; c < 3; c++) q[c] += d->V[3 * r[j] + c];
            m++;
        }
        if (m == 0) continue;
        for (int c = 0; c < 3; c++) q[c] = q[c] / m - p[c];
        if (!d->bnd[v]) {
            for (int i = d->vf_start[v]; i < d->vf_start[v + 1]; i++) {
                const int32_t *t = &d->F[3 * d->vf[i]];
                double nn[3];
                pn_vec3_tri_cross(&d->V[3 * t[0]], &d->V[3 * t[1]], &d->V[3 * t[2]], nn);
                for (int c = 0; c < 3; c++) nrm[c] += nn[c];
            }
            double l = sqrt(pn_vec3_dot(nrm, nrm));
            if (l > 0) {
                double qn = pn_vec3_dot(q, nrm) / (l * l);
                for (int c = 0; c < 3; c++) q[c] -= qn * nrm[c];
            }
        }
        for (int c = 0; c < 3; c++) p[c] += lambda * q[c];
        project(d, p, d->bnd[v]);
    }
    memcpy(d->V, P, (size_t)d->nv * 3 * sizeof(double));
    pn_free(P);
    return PN_OK;
}

/* ---- compaction ------------------------------------------------------------------------------ */

/* Drops dead faces and unreferenced vertices; keep_largest: only the largest edge-connected
 * component (by faces; the first such on ties). */
static pn_status compact(dm *d, int keep_largest) {
    pn_status s = PN_OK;
    int nf = 0;
    for (int f = 0; f < d->nf; f++)
        if (d->F[3 * f] >= 0) {
            memmove(&d->F[3 * nf], &d->F[3 * f], 3 * sizeof(int32_t));
            nf++;
        }
    d->nf = nf;
    int *map = pn_malloc_array((size_t)d->nv + 1, sizeof(int));
    int *comp = NULL;
    if (!map) return PN_ERR_NOMEM;
    if (keep_largest) {
        /* union-find over vertices through faces */
        int *par = map;
        for (int v = 0; v < d->nv; v++) par[v] = v;
        for (int f = 0; f < nf; f++)
            for (int k = 1; k < 3; k++) {
                int x = d->F[3 * f], y = d->F[3 * f + k];
                while (par[x] != x) x = par[x] = par[par[x]];
                while (par[y] != y) y = par[y] = par[par[y]];
                if (x != y) {
                    if (x < y)
                        par[y] = x;
                    else
                        par[x] = y;
                }
            }
        comp = pn_calloc((size_t)d->nv + 1, sizeof(int));
        if (!comp) {
            s = PN_ERR_NOMEM;
            goto done;
        }
        int best = -1;
        for (int f = 0; f < nf; f++) {
            int x = d->F[3 * f];
            while (par[x] != x) x = par[x];
            if (++comp[x] > (best < 0 ? 0 : comp[best]) || best < 0) best = x;
        }
        int k = 0;
        for (int f = 0; f < nf; f++) {
            int x = d->F[3 * f];
            while (par[x] != x) x = par[x];
            if (x == best) {
                memmove(&d->F[3 * k], &d->F[3 * f], 3 * sizeof(int32_t));
                k++;
            }
        }
        nf = d->nf = k;
    }
    for (int v = 0; v < d->nv; v++) map[v] = -1;
    int nv = 0;
    for (int f = 0; f < nf; f++)
        for (int k = 0; k < 3; k++) {
            int v = d->F[3 * f + k];
            if (map[v] < 0) map[v] = -2;
        }
    for (int v = 0; v < d->nv; v++)
        if (map[v] == -2) {
            map[v] = nv;
            memmove(&d->V[3 * nv], &d->V[3 * v], 3 * sizeof(double));
            nv++;
        }
    for (int i = 0; i < 3 * nf; i++) d->F[i] = map[d->F[i]];
    d->nv = nv;
done:
    pn_free(map);
    pn_free(comp);
    return s;
}

/* ---- driver ---------------------------------------------------------------------------------- */

static pn_status pass_begin(dm *d) {
    d->stamp++;
    return rebuild(d);
}

pn_status pn_synth_remesh(pn_mesh *m, const pn_synth_identity *id, double L, int iters,
                          double min_angle_deg) {
    dm d;
    memset(&d, 0, sizeof d);
    d.id = id;
    d.L = L;
    d.V = m->V;
    d.nv = d.cap_v = m->nv;
    d.F = m->F;
    d.nf = d.cap_f = m->nf;
    m->V = NULL;
    m->F = NULL;
    pn_status s;
    int n;
    PN_TRY(pn_reserve((void **)&d.lock, &d.cap_lock, d.nv + 1, sizeof(int)));
    memset(d.lock, 0, (size_t)d.cap_lock * sizeof(int));
    double hi = 4.0 / 3.0 * L, lo = 4.0 / 5.0 * L;
    PN_TRY(compact(&d, 1));
    for (int it = 0; it < iters; it++) {
        for (int r = 0; r < 4; r++) {
            PN_TRY(pn_reserve((void **)&d.lock, &d.cap_lock, d.nv + 1, sizeof(int)));
            PN_TRY(pass_begin(&d));
            PN_TRY(split_pass(&d, hi, &n));
            if (!n) break;
        }
        for (int r = 0; r < 6; r++) {
            PN_TRY(pass_begin(&d));
            PN_TRY(collapse_pass(&d, lo, hi, &n));
            if (!n) break;
        }
        PN_TRY(compact(&d, 0));
        for (int r = 0; r < 6; r++) {
            PN_TRY(pass_begin(&d));
            flip_pass(&d, 0, &n);
            if (!n) break;
        }
        for (int r = 0; r < 2; r++) {
            PN_TRY(pass_begin(&d));
            PN_TRY(relax_pass(&d, 0.5));
        }
    }
    /* quality phase */
    double amin = min_angle_deg * 3.14159265358979323846 / 180;
    for (int it = 0; it < 6; it++) {
        for (int r = 0; r < 8; r++) {
            PN_TRY(pass_begin(&d));
            flip_pass(&d, 1, &n);
            if (!n) break;
        }
        PN_TRY(pass_begin(&d));
        int fixed = 0;
        for (int f = 0; f < d.nf; f++) {
            int32_t *t = &d.F[3 * f];
            if (t[0] < 0 || locked(&d, t[0]) || locked(&d, t[1]) || locked(&d, t[2])) continue;
            const double *P[3] = {&d.V[3 * t[0]], &d.V[3 * t[1]], &d.V[3 * t[2]]};
            double ang[3], worst = 10;
            for (int k = 0; k < 3; k++) {
                ang[k] = angle_at(P[k], P[(k + 1) % 3], P[(k + 2) % 3]);
                if (ang[k] < worst) worst = ang[k];
            }
            if (worst >= amin) continue;
            /* shortest edge is opposite the smallest angle */
            int ks = 0;
            for (int k = 1; k < 3; k++)
                if (ang[k] < ang[ks]) ks = k;
            int a = t[(ks + 1) % 3], b = t[(ks + 2) % 3];
            fixed += try_collapse(&d, a, b, 2.0 * L);
        }
        PN_TRY(compact(&d, 0));
        PN_TRY(pass_begin(&d));
        PN_TRY(relax_pass(&d, 0.3));
        if (!fixed && it > 0) break;
    }
    for (int r = 0; r < 8; r++) {
        PN_TRY(pass_begin(&d));
        flip_pass(&d, 1, &n);
        if (!n) break;
    }
    PN_TRY(compact(&d, 1));
    m->nv = d.nv;
    m->nf = d.nf;
    m->V = d.V;
    m->F = d.F;
    pn_free(d.vf_start);
    pn_free(d.vf);
    pn_free(d.deg);
    pn_free(d.lock);
    pn_free(d.bnd);
    return PN_OK;
fail:
    pn_free(d.V);
    pn_free(d.F);
    pn_free(d.vf_start);
    pn_free(d.vf);
    pn_free(d.deg);
    pn_free(d.lock);
    pn_free(d.bnd);
    memset(m, 0, sizeof *m);
    return s == PN_ERR_NOMEM ? PN_FAIL(s, "synth: out of memory remeshing") : s;
}

void pn_synth_quality_of(pn_synth_quality *q, const pn_mesh *m, double L) {
    q->min_angle_deg = 180;
    q->min_area_rel = HUGE_VAL;
    double se = 0;
    for (int f = 0; f < m->nf; f++) {
        const double *P[3];
        for (int k = 0; k < 3; k++) P[k] = &m->V[3 * m->F[3 * f + k]];
        for (int k = 0; k < 3; k++) {
            double a =
                angle_at(P[k], P[(k + 1) % 3], P[(k + 2) % 3]) * 180 / 3.14159265358979323846;
            if (a < q->min_angle_deg) q->min_angle_deg = a;
            se += sqrt(dist2(P[k], P[(k + 1) % 3]));
        }
        double n[3];
        pn_vec3_tri_cross(P[0], P[1], P[2], n);
        double area = 0.5 * sqrt(pn_vec3_dot(n, n)) / (sqrt(3.0) / 4 * L * L);
        if (area < q->min_area_rel) q->min_area_rel = area;
    }
    q->mean_edge = m->nf ? se / (3.0 * m->nf) : 0;
}
