/* src/synth/field.c — smooth union of primitive distances, projection, marching tetrahedra.
 *
 * Round cone distance: Quilez's exact formula for the convex hull of two spheres (a, r0), (b, r1).
 * Ellipsoid distance: the first-order bound k0 (k0 - 1) / k1 with k0 = |q / ax|, k1 = |q / ax²|
 * (exact on the surface, |∇| ≈ 1 near it).  See field.h for the polygoniser.
 * Shape legend: grid nx×ny×nz nodes, node index i + nx (j + ny k); 7 edge directions per node.
 */
#include "synth/field.h"
#include "core/vec3.h"

#include <math.h>
#include <string.h>

static double round_cone(const double *p, const double *a, const double *b, double r1, double r2) {
    double ba[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
    double pa[3] = {p[0] - a[0], p[1] - a[1], p[2] - a[2]};
    double l2 = pn_vec3_dot(ba, ba), rr = r1 - r2, a2 = l2 - rr * rr, il2 = 1.0 / l2;
    double y = pn_vec3_dot(pa, ba), z = y - l2;
    double w[3] = {pa[0] * l2 - ba[0] * y, pa[1] * l2 - ba[1] * y, pa[2] * l2 - ba[2] * y};
    double x2 = pn_vec3_dot(w, w), y2 = y * y * l2, z2 = z * z * l2;
    double k = (rr > 0 ? 1 : rr < 0 ? -1 : 0) * rr * rr * x2;
    if ((z > 0 ? 1 : z < 0 ? -1 : 0) * a2 * z2 > k) return sqrt(x2 + z2) * il2 - r2;
    if ((y > 0 ? 1 : y < 0 ? -1 : 0) * a2 * y2 < k) return sqrt(x2 + y2) * il2 - r1;
    return (sqrt(x2 * a2 * il2) + y * rr) * il2 - r1;
}

double pn_synth_prim_distance(const pn_synth_identity *id, int i, const double *p) {
    const pn_synth_prim *q = &id->prim[i];
    if (q->kind == PN_SYNTH_PRIM_CONE) return round_cone(p, q->a, q->b, q->r0, q->r1);
    double d[3] = {p[0] - q->a[0], p[1] - q->a[1], p[2] - q->a[2]}, u[3];
    for (int r = 0; r < 3; r++) u[r] = pn_vec3_dot(q->R + 3 * r, d); /* u = R (p - c) */
    double s0 = 0, s1 = 0;
    for (int r = 0; r < 3; r++) {
        double e = u[r] / q->ax[r];
        s0 += e * e;
        s1 += (e / q->ax[r]) * (e / q->ax[r]);
    }
    double k0 = sqrt(s0), k1 = sqrt(s1);
    if (k1 < 1e-300) return -fmin(q->ax[0], fmin(q->ax[1], q->ax[2]));
    return k0 * (k0 - 1) / k1;
}

double pn_synth_field(const pn_synth_identity *id, const double *p) {
    /* Exact terms only for primitives whose bounding-sphere bound |p - c| - rad can come within
     * 40k of the nearest one (the others weigh less than e^-40 in the sum). */
    double lb[PN_SYNTH_MAX_PRIMS], d[PN_SYNTH_MAX_PRIMS], k = id->skel->blend;
    int first = 0;
    for (int i = 0; i < id->np; i++) {
        const pn_synth_prim *q = &id->prim[i];
        double x = p[0] - q->c[0], y = p[1] - q->c[1], z = p[2] - q->c[2];
        lb[i] = sqrt(x * x + y * y + z * z) - q->rad;
        if (lb[i] < lb[first]) first = i;
    }
    double dmin = pn_synth_prim_distance(id, first, p);
    for (int i = 0; i < id->np; i++) {
        if (i == first) {
            d[i] = dmin;
            continue;
        }
        if (lb[i] > dmin + 40 * k) {
            d[i] = HUGE_VAL;
            continue;
        }
        d[i] = pn_synth_prim_distance(id, i, p);
        if (d[i] < dmin) dmin = d[i];
    }
    double s = 0;
    for (int i = 0; i < id->np; i++) {
        double e = (d[i] - dmin) / k;
        if (e < 40) s += exp(-e);
    }
    return dmin - k * log(s);
}

int pn_synth_bone_distances(const pn_synth_identity *id, const double *p, double *db) {
    for (int b = 0; b < id->nb; b++) db[b] = HUGE_VAL;
    for (int i = 0; i < id->np; i++) {
        double d = pn_synth_prim_distance(id, i, p);
        int b = id->prim[i].bone;
        if (d < db[b]) db[b] = d;
    }
    int best = 0;
    for (int b = 1; b < id->nb; b++)
        if (db[b] < db[best]) best = b;
    return best;
}

void pn_synth_field_project(const pn_synth_identity *id, double *p, int in_plane, int iters) {
    double eps = 1e-6 * id->scale, tol = 1e-7 * id->scale;
    for (int it = 0; it < iters; it++) {
        double f = pn_synth_field(id, p), g[3];
        if (fabs(f) < tol) return;
        for (int c = 0; c < 3; c++) { /* forward differences: O(eps) is plenty */
            if (in_plane && c == 1) {
                g[c] = 0;
                continue;
            }
            double q[3] = {p[0], p[1], p[2]};
            q[c] += eps;
            g[c] = (pn_synth_field(id, q) - f) / eps;
        }
        double g2 = pn_vec3_dot(g, g);
        if (g2 < 1e-12) return;
        double step = f / g2;
        for (int c = 0; c < 3; c++) p[c] -= step * g[c];
    }
}

/* ---- marching tetrahedra --------------------------------------------------------------------- */

/* Edge direction index of a corner-bit difference (bit 0 = x, bit 1 = y, bit 2 = z). */
static const int dir_of_bits[8] = {-1, 0, 1, 3, 2, 4, 5, 6};

typedef struct mt {
    int nx, ny, nz;
    double o[3], h;
    const float *f; /* node values (float suffices for signs and interpolation) */
    int *eidx;      /* nnodes × 7 vertex ids, -1 = none */
    double *V;
    int nv;
    long cap_v;
    int32_t *F;
    int nf;
    long cap_f;
} mt;

static void node_pos(const mt *g, long n, double *p) {
    long i = n % g->nx, j = (n / g->nx) % g->ny, k = n / ((long)g->nx * g->ny);
    p[0] = g->o[0] + g->h * (double)i;
    p[1] = g->o[1] + g->h * (double)j;
    p[2] = g->o[2] + g->h * (double)k;
}

/* Vertex on the tet edge between cube corners ca, cb of the cube at node base. */
static pn_status edge_vertex(mt *g, long base, int ca, int cb, int *out) {
    if ((ca & cb) != ca) {
        int t = ca;
        ca = cb;
        cb = t;
    } /* ca ⊂ cb (Kuhn chains) */
    long stride[3] = {1, g->nx, (long)g->nx * g->ny};
    long na = base, nb;
    for (int c = 0; c < 3; c++)
        if (ca >> c & 1) na += stride[c];
    nb = na;
    int d = cb & ~ca;
    for (int c = 0; c < 3; c++)
        if (d >> c & 1) nb += stride[c];
    int *slot = &g->eidx[na * 7 + dir_of_bits[d]];
    if (*slot < 0) {
        pn_status s = pn_reserve((void **)&g->V, &g->cap_v, g->nv + 1, 3 * sizeof(double));
        if (s) return s;
        double pa[3], pb[3], fa = g->f[na], fb = g->f[nb], t = fa / (fa - fb);
        node_pos(g, na, pa);
        node_pos(g, nb, pb);
        for (int c = 0; c < 3; c++) g->V[g->nv * 3 + c] = pa[c] + t * (pb[c] - pa[c]);
        *slot = g->nv++;
    }
    *out = *slot;
    return PN_OK;
}

static pn_status emit(mt *g, int a, int b, int c) {
    pn_status s = pn_reserve((void **)&g->F, &g->cap_f, g->nf + 1, 3 * sizeof(int32_t));
    if (s) return s;
    g->F[g->nf * 3] = a;
    g->F[g->nf * 3 + 1] = b;
    g->F[g->nf * 3 + 2] = c;
    g->nf++;
    return PN_OK;
}

static void corner_xyz(int c, double *p) {
    p[0] = c & 1;
    p[1] = c >> 1 & 1;
    p[2] = c >> 2 & 1;
}

/* Orientation test on the midpoints of the crossing edges: +1 if the triangle (ea0, ea1),
 * (eb0, eb1), (ec0, ec1) has its normal pointing along D. Exact in doubles (small integers). */
static int mid_orient(const int *e, const double *D) {
    double m[3][3];
    for (int v = 0; v < 3; v++) {
        double p[3], q[3];
        corner_xyz(e[2 * v], p);
        corner_xyz(e[2 * v + 1], q);
        for (int c = 0; c < 3; c++) m[v][c] = p[c] + q[c];
    }
    double n[3];
    pn_vec3_tri_cross(m[0], m[1], m[2], n);
    double s = pn_vec3_dot(n, D);
    PN_ASSERT(s != 0);
    return s > 0 ? 1 : -1;
}

static pn_status tet(mt *g, long base, const int *cn) {
    float fv[4];
    long stride[3] = {1, g->nx, (long)g->nx * g->ny};
    int in[4], out[4], ni = 0, no = 0;
    for (int v = 0; v < 4; v++) {
        long n = base;
        for (int c = 0; c < 3; c++)
            if (cn[v] >> c & 1) n += stride[c];
        fv[v] = g->f[n];
        if (fv[v] < 0)
            in[ni++] = cn[v];
        else
            out[no++] = cn[v];
    }
    if (ni == 0 || no == 0) return PN_OK;
    double D[3] = {0, 0, 0}, p[3]; /* from the inside corners towards the outside ones */
    for (int v = 0; v < no; v++) {
        corner_xyz(out[v], p);
        for (int c = 0; c < 3; c++) D[c] += p[c] / no;
    }
    for (int v = 0; v < ni; v++) {
        corner_xyz(in[v], p);
        for (int c = 0; c < 3; c++) D[c] -= p[c] / ni;
    }
    pn_status s;
    if (ni == 1 || no == 1) {
        int apex = ni == 1 ? in[0] : out[0];
        const int *rest = ni == 1 ? out : in;
        int e[6] = {apex, rest[0], apex, rest[1], apex, rest[2]}, v[3];
        for (int k = 0; k < 3; k++)
            if ((s = edge_vertex(g, base, e[2 * k], e[2 * k + 1], &v[k]))) return s;
        return mid_orient(e, D) > 0 ? emit(g, v[0], v[1], v[2]) : emit(g, v[0], v[2], v[1]);
    }
    /* two in (a, b), two out (c, d): quad ac, ad, bd, bc */
    int a = in[0], b = in[1], c = out[0], d = out[1];
    int e[8] = {a, c, a, d, b, d, b, c}, q[4];
    for (int k = 0; k < 4; k++)
        if ((s = edge_vertex(g, base, e[2 * k], e[2 * k + 1], &q[k]))) return s;
    int sgn = mid_orient(e, D); /* orientation of (ac, ad, bd), hence of the quad's cycle */
    if (sgn < 0) {
        int t = q[1];
        q[1] = q[3];
        q[3] = t;
    }
    double *V = g->V, l02 = 0, l13 = 0;
    for (int k = 0; k < 3; k++) {
        double x = V[q[0] * 3 + k] - V[q[2] * 3 + k], y = V[q[1] * 3 + k] - V[q[3] * 3 + k];
        l02 += x * x;
        l13 += y * y;
    }
    if (l02 <= l13) {
        if ((s = emit(g, q[0], q[1], q[2]))) return s;
        return emit(g, q[0], q[2], q[3]);
    }
    if ((s = emit(g, q[1], q[2], q[3]))) return s;
    return emit(g, q[1], q[3], q[0]);
}

pn_status pn_synth_polygonise(pn_mesh *m, const pn_synth_identity *id, double h,
                              const double *shift) {
    memset(m, 0, sizeof *m);
    double lo[3] = {HUGE_VAL, HUGE_VAL, HUGE_VAL}, hi[3] = {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
    for (int i = 0; i < id->np; i++) {
        const pn_synth_prim *q = &id->prim[i];
        double r = q->kind == PN_SYNTH_PRIM_CONE ? fmax(q->r0, q->r1)
                                                 : fmax(q->ax[0], fmax(q->ax[1], q->ax[2]));
        for (int c = 0; c < 3; c++) {
            double u = q->a[c], v = q->kind == PN_SYNTH_PRIM_CONE ? q->b[c] : q->a[c];
            lo[c] = fmin(lo[c], fmin(u, v) - r);
            hi[c] = fmax(hi[c], fmax(u, v) + r);
        }
    }
    mt g;
    memset(&g, 0, sizeof g);
    g.h = h;
    long nn = 1;
    int dims[3];
    for (int c = 0; c < 3; c++) {
        g.o[c] = lo[c] - 2 * h - shift[c] * h;
        if (c == 1 && id->skel->open) g.o[c] = id->cut_y;
        double n = ceil((hi[c] + 2 * h - g.o[c]) / h) + 1;
        if (n > (1 << 12)) return PN_FAIL(PN_ERR_INVALID, "synth: grid spacing %g too small", h);
        dims[c] = (int)n;
        nn *= dims[c];
    }
    if (nn > (1L << 26))
        return PN_FAIL(PN_ERR_INVALID, "synth: grid of %ld nodes (spacing %g) is too large", nn, h);
    g.nx = dims[0];
    g.ny = dims[1];
    g.nz = dims[2];
    pn_status s = PN_OK;
    float *f = pn_malloc_array((size_t)nn, sizeof(float));
    g.eidx = pn_malloc_array((size_t)nn * 7, sizeof(int));
    if (!f || !g.eidx) {
        s = PN_ERR_NOMEM;
        goto fail;
    }
    for (long n = 0; n < nn; n++) {
        double p[3];
        node_pos(&g, n, p);
        float v = (float)pn_synth_field(id, p);
        if (v == 0) v = 1e-20f; /* no node exactly on the surface */
        f[n] = v;
    }
    g.f = f;
    memset(g.eidx, 0xff, (size_t)nn * 7 * sizeof(int));
    /* Kuhn tetrahedra: corners 0, e_i, e_i + e_j, 7 for each permutation (i, j, k). */
    static const int perm[6][2] = {{0, 1}, {0, 2}, {1, 0}, {1, 2}, {2, 0}, {2, 1}};
    for (int k = 0; k + 1 < g.nz; k++)
        for (int j = 0; j + 1 < g.ny; j++)
            for (int i = 0; i + 1 < g.nx; i++) {
                long base = i + (long)g.nx * (j + (long)g.ny * k);
                for (int t = 0; t < 6; t++) {
                    int c1 = 1 << perm[t][0], cn[4] = {0, c1, c1 | 1 << perm[t][1], 7};
                    if ((s = tet(&g, base, cn))) goto fail;
                }
            }
    if (g.nf == 0) {
        s = PN_FAIL(PN_ERR_INVALID, "synth: empty surface (grid spacing %g)", h);
        goto fail;
    }
    m->nv = g.nv;
    m->nf = g.nf;
    m->V = g.V;
    m->F = g.F;
    pn_free(f);
    pn_free(g.eidx);
    return PN_OK;
fail:
    pn_free(f);
    pn_free(g.eidx);
    pn_free(g.V);
    pn_free(g.F);
    return s == PN_ERR_NOMEM ? PN_FAIL(s, "synth: out of memory polygonising") : s;
}
