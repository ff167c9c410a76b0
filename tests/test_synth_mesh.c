/* tests/test_synth_mesh.c — synthetic surfaces: skeleton tables, primitive distances (analytic),
 * marching tetrahedra and remeshing of a sphere (volume, radius, quality), and the hand / body
 * templates (manifold, oriented outward, genus 0, boundary, angle and area bounds, vertex count).
 */
#include "test_util.h"
#include "mesh/mesh.h"
#include "synth/field.h"
#include "synth/synth.h"

#include <math.h>
#include <string.h>

PN_TEST(synth, skeleton_tables) {
    for (int k = 0; k < 2; k++) {
        const pn_synth_skeleton *s = pn_synth_skeleton_get((pn_synth_kind)k);
        CHECK(t, s->nbones <= PN_SYNTH_MAX_BONES && s->nparts <= PN_SYNTH_MAX_PARTS, "%s sizes",
              s->name);
        int np = 0, part_used[PN_SYNTH_MAX_PARTS] = {0};
        for (int b = 0; b < s->nbones; b++) {
            const pn_synth_bone_def *d = &s->bones[b];
            CHECK(t, d->parent < b && (b == 0) == (d->parent < 0), "%s: bone %s parent %d", s->name,
                  d->name, d->parent);
            CHECK(t, d->part >= 0 && d->part < s->nparts, "%s: bone %s part", s->name, d->name);
            part_used[d->part] = 1;
            CHECK(t, d->nprim >= 1 && d->nprim <= 6, "%s: bone %s has %d primitives", s->name,
                  d->name, d->nprim);
            np += d->nprim;
            const double *rg[3] = {d->flex, d->abd, d->twist};
            for (int a = 0; a < 3; a++)
                CHECK(t, rg[a][0] <= 0 && 0 <= rg[a][1],
                      "%s: bone %s range %d [%g, %g] excludes rest", s->name, d->name, a, rg[a][0],
                      rg[a][1]);
            CHECK(t, pn_synth_bone_index(s, d->name) == b, "%s: bone name %s not unique", s->name,
                  d->name);
        }
        CHECK(t, np <= PN_SYNTH_MAX_PRIMS, "%s: %d primitives", s->name, np);
        for (int p = 0; p < s->nparts; p++)
            CHECK(t, part_used[p], "%s: part %s has no bone", s->name, s->parts[p]);
        for (int i = 0; i < s->n_named; i++) {
            CHECK(t, !strchr(s->named[i].name, '_'), "named pose '%s' contains '_'",
                  s->named[i].name);
            for (int j = 0; j < s->named[i].nset; j++) {
                int b = s->named[i].set[j].bone;
                const pn_synth_bone_def *d = &s->bones[b];
                const pn_synth_angle_set *a = &s->named[i].set[j];
                CHECK(t,
                      a->flex >= d->flex[0] && a->flex <= d->flex[1] && a->abd >= d->abd[0] &&
                          a->abd <= d->abd[1] && a->twist >= d->twist[0] && a->twist <= d->twist[1],
                      "named pose %s: bone %s outside its ranges", s->named[i].name, d->name);
            }
        }
    }
}

PN_TEST(synth, identity_seeded) {
    const pn_synth_skeleton *s = pn_synth_skeleton_get(PN_SYNTH_HAND);
    pn_synth_identity a, b, c, m;
    pn_synth_identity_make(&a, s, 7, 2);
    pn_synth_identity_make(&b, s, 7, 2);
    pn_synth_identity_make(&c, s, 8, 2);
    pn_synth_identity_make(&m, s, 0, -1);
    CHECK(t, !memcmp(a.prim, b.prim, sizeof a.prim) && !memcmp(a.head, b.head, sizeof a.head),
          "same seed and index give the same identity");
    CHECK(t, memcmp(a.prim, c.prim, sizeof a.prim) != 0, "another seed gives another identity");
    CHECK(t, m.scale == 1 && m.width_f == 1 && m.len_f[0] == 1 && m.rad_f[2] == 1, "mean identity");
    /* proportions stay in the documented ranges */
    CHECK(t, a.scale >= s->scale_range[0] && a.scale <= s->scale_range[1], "scale %g", a.scale);
    /* the mean identity's bone lengths are the table's */
    CHECK(t, fabs(m.length[4] - s->bones[4].length) < 1e-15, "length %g", m.length[4]);
    double d[3] = {m.tail[4][0] - m.head[4][0], m.tail[4][1] - m.head[4][1],
                   m.tail[4][2] - m.head[4][2]};
    CHECK(t, fabs(sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) - s->bones[4].length) < 1e-15,
          "head-tail distance is the length");
}

PN_TEST(synth, primitive_distances) {
    /* A one-bone skeleton holding a round cone and an ellipsoid, distances known in closed form. */
    static const pn_synth_skeleton sk = {.name = "test", .nbones = 1, .blend = 0.01};
    pn_synth_identity id;
    memset(&id, 0, sizeof id);
    id.skel = &sk;
    id.nb = 1;
    id.np = 2;
    id.scale = 1;
    pn_synth_prim *c = &id.prim[0], *e = &id.prim[1];
    c->kind = PN_SYNTH_PRIM_CONE;
    c->a[0] = 0;
    c->b[0] = 2;
    c->r0 = 0.5;
    c->r1 = 0.5; /* capsule along x, length 2 */
    c->c[0] = 1;
    c->rad = 1.5;
    e->kind = PN_SYNTH_PRIM_ELLIPSOID;
    e->a[1] = 10;
    e->ax[0] = 1;
    e->ax[1] = 2;
    e->ax[2] = 3;
    e->R[0] = e->R[4] = e->R[8] = 1;
    e->c[1] = 10;
    e->rad = 3;
    double got[6], want[6];
    double p0[3] = {1, 2, 0}, p1[3] = {3, 0, 0}, p2[3] = {-1, 0, 0}, p3[3] = {1, 0.25, 0};
    double p4[3] = {0, 10, 5}, p5[3] = {2.5, 10, 0};
    got[0] = pn_synth_prim_distance(&id, 0, p0);
    want[0] = 1.5; /* beside the cylinder */
    got[1] = pn_synth_prim_distance(&id, 0, p1);
    want[1] = 0.5; /* past the end cap */
    got[2] = pn_synth_prim_distance(&id, 0, p2);
    want[2] = 0.5;
    got[3] = pn_synth_prim_distance(&id, 0, p3);
    want[3] = -0.25; /* inside */
    got[4] = pn_synth_prim_distance(&id, 1, p4);
    want[4] = 2; /* on the z axis: 5 - 3 */
    got[5] = pn_synth_prim_distance(&id, 1, p5);
    want[5] = 1.5; /* on the x axis: 2.5 - 1 */
    check_close(t, "distances", got, want, 6, 0, 1e-12);
    /* far from the other primitive the smooth union equals the nearest distance; between two
     * equidistant ones it lies k ln 2 below it */
    double f = pn_synth_field(&id, p0), w = 1.5;
    check_close(t, "field far from the ellipsoid", &f, &w, 1, 0, 1e-12);
    double pm[3] = {1, 0, 0}, dm = pn_synth_prim_distance(&id, 0, pm);
    e->a[1] = 0;
    e->a[0] = 1;
    e->c[0] = 1;
    e->c[1] = 0; /* move the ellipsoid onto the capsule */
    e->ax[0] = e->ax[1] = e->ax[2] = 0.5;
    double f2 = pn_synth_field(&id, pm), w2 = dm - 0.01 * log(2.0);
    check_close(t, "field of two equal distances", &f2, &w2, 1, 0, 1e-12);
    /* a tapered cone: on the axis beyond the thin end, distance = |p - b| - r1 */
    c->r0 = 0.6;
    c->r1 = 0.2;
    double p6[3] = {2.7, 0, 0}, g6 = pn_synth_prim_distance(&id, 0, p6), w6 = 0.5;
    check_close(t, "cone end", &g6, &w6, 1, 0, 1e-12);
}

/* A one-sphere identity of radius r. */
static void sphere_identity(pn_synth_identity *id, const pn_synth_skeleton *sk, double r) {
    memset(id, 0, sizeof *id);
    id->skel = sk;
    id->nb = 1;
    id->np = 1;
    id->scale = 1;
    pn_synth_prim *e = &id->prim[0];
    e->kind = PN_SYNTH_PRIM_ELLIPSOID;
    e->ax[0] = e->ax[1] = e->ax[2] = r;
    e->R[0] = e->R[4] = e->R[8] = 1;
    e->rad = r;
}

static double signed_volume(const pn_mesh *m, const double *o) {
    double v = 0;
    for (int f = 0; f < m->nf; f++) {
        const double *a = &m->V[3 * m->F[3 * f]], *b = &m->V[3 * m->F[3 * f + 1]],
                     *c = &m->V[3 * m->F[3 * f + 2]];
        double u[3] = {a[0] - o[0], a[1] - o[1], a[2] - o[2]},
               w[3] = {b[0] - o[0], b[1] - o[1], b[2] - o[2]},
               x[3] = {c[0] - o[0], c[1] - o[1], c[2] - o[2]};
        v += (u[0] * (w[1] * x[2] - w[2] * x[1]) - u[1] * (w[0] * x[2] - w[2] * x[0]) +
              u[2] * (w[0] * x[1] - w[1] * x[0])) /
             6;
    }
    return v;
}

PN_TEST(synth, sphere_polygonise_remesh) {
    static const pn_synth_skeleton sk = {.name = "sphere", .nbones = 1, .blend = 0.01};
    pn_synth_identity id;
    sphere_identity(&id, &sk, 1.0);
    pn_mesh m;
    double shift[3] = {0.3, 0.1, 0.7}, h = 0.1;
    CHECK_OK(t, pn_synth_polygonise(&m, &id, h, shift));
    pn_mesh_topology tp;
    CHECK_OK(t, pn_mesh_topology_compute(&tp, &m));
    CHECK(t, tp.manifold && tp.oriented && tp.closed && tp.genus == 0 && tp.n_components == 1,
          "marching tetrahedra: manifold %d oriented %d closed %d genus %d components %d",
          tp.manifold, tp.oriented, tp.closed, tp.genus, tp.n_components);
    double o[3] = {0, 0, 0}, vol = signed_volume(&m, o), want = 4.0 / 3.0 * M_PI;
    CHECK(t, vol > 0, "outward orientation: signed volume %g", vol);
    check_close(t, "MT volume", &vol, &want, 1, 0.03, 0);
    double L = 0.15;
    CHECK_OK(t, pn_synth_remesh(&m, &id, L, 8, 25));
    CHECK_OK(t, pn_mesh_topology_compute(&tp, &m));
    CHECK(t,
          tp.manifold && tp.oriented && tp.closed && tp.genus == 0 && tp.n_components == 1 &&
              tp.n_degenerate == 0,
          "remeshed: manifold %d oriented %d closed %d genus %d", tp.manifold, tp.oriented,
          tp.closed, tp.genus);
    double worst = 0;
    for (int v = 0; v < m.nv; v++) {
        const double *p = &m.V[3 * v];
        worst = fmax(worst, fabs(sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]) - 1));
    }
    CHECK(t, worst < 1e-6, "vertices on the sphere: worst |r - 1| = %g", worst);
    pn_synth_quality q;
    pn_synth_quality_of(&q, &m, L);
    CHECK(t, q.min_angle_deg >= 20 && q.min_area_rel >= 0.2, "min angle %g, min area %g",
          q.min_angle_deg, q.min_area_rel);
    CHECK(t, fabs(q.mean_edge / L - 1) < 0.15, "mean edge %g for target %g", q.mean_edge, L);
    /* equilateral count for the sphere's area: 2 A / (√3 L²) vertices */
    double nv_want = 2 * 4 * M_PI / (sqrt(3.0) * L * L);
    CHECK(t, fabs(m.nv / nv_want - 1) < 0.15, "%d vertices, about %g expected", m.nv, nv_want);
    vol = signed_volume(&m, o);
    check_close(t, "remeshed volume", &vol, &want, 1, 0.03, 0);
    pn_mesh_free(&m);
}

static void check_surface(pn_test_ctx *t, pn_synth_kind kind, int index, int variant, int target) {
    const pn_synth_skeleton *s = pn_synth_skeleton_get(kind);
    pn_synth_identity id;
    pn_synth_identity_make(&id, s, 1, index);
    pn_mesh m;
    double L = 0;
    CHECK_OK(t, pn_synth_surface(&m, &id, target, variant, &L));
    if (!m.nv) return;
    pn_mesh_topology tp;
    CHECK_OK(t, pn_mesh_topology_compute(&tp, &m));
    CHECK(t,
          tp.manifold && tp.oriented && tp.n_components == 1 && tp.genus == 0 &&
              tp.n_degenerate == 0 && tp.n_duplicate_faces == 0 && tp.n_unreferenced == 0,
          "%s %d/%d: manifold %d oriented %d components %d genus %d degenerate %d", s->name, index,
          variant, tp.manifold, tp.oriented, tp.n_components, tp.genus, tp.n_degenerate);
    CHECK(t, tp.n_boundary_loops == (s->open ? 1 : 0), "%s: %d boundary loops", s->name,
          tp.n_boundary_loops);
    /* outward: signed volume from a point on the cut plane (the cap through it adds nothing) */
    double o[3] = {0, s->open ? id.cut_y : 0, 0};
    double vol = signed_volume(&m, o);
    CHECK(t, vol > 0, "%s: signed volume %g (inward orientation?)", s->name, vol);
    if (s->open) { /* the boundary lies on the cut plane */
        int *cnt = pn_calloc((size_t)m.nv, sizeof(int));
        double worst = 0;
        for (int f = 0; f < m.nf; f++)
            for (int k = 0; k < 3; k++)
                if (m.V[3 * m.F[3 * f + k] + 1] < id.cut_y + 1e-9) cnt[m.F[3 * f + k]]++;
        int on_plane = 0;
        for (int v = 0; v < m.nv; v++)
            if (cnt[v]) {
                on_plane++;
                worst = fmax(worst, fabs(m.V[3 * v + 1] - id.cut_y));
            }
        CHECK(t, on_plane >= 8 && worst < 1e-6, "%d vertices on the cut plane, worst offset %g",
              on_plane, worst);
        pn_free(cnt);
    }
    pn_synth_quality q;
    pn_synth_quality_of(&q, &m, L);
    CHECK(t, q.min_angle_deg >= PN_SYNTH_MIN_ANGLE_DEG && q.min_area_rel >= PN_SYNTH_MIN_AREA_REL,
          "%s: smallest angle %.2f deg, smallest area %.3f", s->name, q.min_angle_deg,
          q.min_area_rel);
    int want = variant ? (int)lround(1.3 * target) : target;
    CHECK(t, fabs((double)m.nv / want - 1) < 0.12, "%s: %d vertices for a target of %d", s->name,
          m.nv, want);
    pn_mesh_free(&m);
}

PN_TEST(synth, hand_surfaces) {
    for (int i = 0; i < 3; i++) check_surface(t, PN_SYNTH_HAND, i, 0, 1000);
    check_surface(t, PN_SYNTH_HAND, 0, 1, 1000);
    check_surface(t, PN_SYNTH_HAND, 5, 0, 600);
}

PN_TEST(synth, body_surfaces) {
    for (int i = 0; i < 2; i++) check_surface(t, PN_SYNTH_BODY, i, 0, 2000);
    check_surface(t, PN_SYNTH_BODY, 3, 1, 1200);
}
