/* tests/test_mesh_topology.c — topology counts on analytic meshes: tet, torus, disc, defects. */
#include "test_util.h"
#include "mesh/mesh.h"

#include <math.h>
#include <string.h>

static pn_status mesh_from(pn_mesh *m, const double *V, int nv, const int32_t *F, int nf) {
    pn_status s = pn_mesh_alloc(m, nv, nf, 0);
    if (s != PN_OK) return s;
    memcpy(m->V, V, (size_t)nv * 3 * sizeof *V);
    memcpy(m->F, F, (size_t)nf * 3 * sizeof *F);
    return PN_OK;
}

static const double tet_V[12] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
static const int32_t tet_F[12] = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};

PN_TEST(mesh, topology_tetrahedron) {
    pn_mesh m;
    pn_mesh_topology tp;
    CHECK_OK(t, mesh_from(&m, tet_V, 4, tet_F, 4));
    CHECK_OK(t, pn_mesh_topology_compute(&tp, &m));
    CHECK(t, tp.ne == 6 && tp.euler == 2 && tp.closed && tp.oriented && tp.genus == 0 &&
                 tp.n_components == 1 && tp.n_boundary_loops == 0,
          "tet: E %d chi %d closed %d oriented %d genus %d", tp.ne, tp.euler, tp.closed,
          tp.oriented, tp.genus);
    double area = 1.5 + sqrt(3.0) / 2, want_edge = (3 + 3 * sqrt(2.0)) / 6;
    check_close(t, "tet area", &tp.area, &area, 1, 1e-14, 0);
    check_close(t, "tet mean edge", &tp.mean_edge, &want_edge, 1, 1e-14, 0);
    double lo[3] = {0, 0, 0}, hi[3] = {1, 1, 1};
    check_close(t, "bbox min", tp.bbox_min, lo, 3, 0, 0);
    check_close(t, "bbox max", tp.bbox_max, hi, 3, 0, 0);
    /* flip one face: three inconsistent edges, no longer oriented, genus undefined */
    int32_t f = m.F[0];
    m.F[0] = m.F[1];
    m.F[1] = f;
    CHECK_OK(t, pn_mesh_topology_compute(&tp, &m));
    CHECK(t, tp.n_inconsistent_edges == 3 && !tp.oriented && tp.genus == -1,
          "flipped: %d inconsistent, oriented %d", tp.n_inconsistent_edges, tp.oriented);
    pn_mesh_free(&m);
}

PN_TEST(mesh, topology_torus_genus_one) {
    /* n x k grid on a torus: V = nk, E = 3nk, F = 2nk, chi = 0, genus 1 */
    enum { N = 8, K = 5 };
    double V[N * K * 3];
    int32_t F[2 * N * K * 3];
    for (int i = 0; i < N; i++)
        for (int j = 0; j < K; j++) {
            double u = 2 * M_PI * i / N, v = 2 * M_PI * j / K;
            double *p = V + 3 * (i * K + j);
            p[0] = (2 + cos(v)) * cos(u);
            p[1] = (2 + cos(v)) * sin(u);
            p[2] = sin(v);
            int a = i * K + j, b = ((i + 1) % N) * K + j, c = ((i + 1) % N) * K + (j + 1) % K,
                d = i * K + (j + 1) % K;
            int32_t *q = F + 6 * (i * K + j);
            q[0] = a; q[1] = b; q[2] = c; q[3] = a; q[4] = c; q[5] = d;
        }
    pn_mesh m;
    pn_mesh_topology tp;
    CHECK_OK(t, mesh_from(&m, V, N * K, F, 2 * N * K));
    CHECK_OK(t, pn_mesh_topology_compute(&tp, &m));
    CHECK(t, tp.ne == 3 * N * K && tp.euler == 0 && tp.closed && tp.oriented && tp.genus == 1,
          "torus: E %d chi %d closed %d genus %d", tp.ne, tp.euler, tp.closed, tp.genus);
    pn_mesh_free(&m);
}

PN_TEST(mesh, topology_disc_components_and_defects) {
    /* a fan disc around vertex 0 with 6 triangles: one boundary loop of 6 edges, chi 1, genus 0 */
    double V[3 * 8];
    int32_t F[3 * 6];
    V[0] = V[1] = V[2] = 0;
    for (int i = 0; i < 6; i++) {
        V[3 + 3 * i] = cos(i * M_PI / 3);
        V[4 + 3 * i] = sin(i * M_PI / 3);
        V[5 + 3 * i] = 0;
        F[3 * i] = 0; F[3 * i + 1] = 1 + i; F[3 * i + 2] = 1 + (i + 1) % 6;
    }
    V[21] = 5; V[22] = 5; V[23] = 5;   /* vertex 7: unreferenced */
    pn_mesh m;
    pn_mesh_topology tp;
    CHECK_OK(t, mesh_from(&m, V, 8, F, 6));
    CHECK_OK(t, pn_mesh_topology_compute(&tp, &m));
    CHECK(t, tp.n_boundary_loops == 1 && tp.n_boundary_edges == 6 && tp.euler == 1 &&
                 tp.genus == 0 && !tp.closed && tp.oriented && tp.n_unreferenced == 1,
          "disc: loops %d edges %d chi %d genus %d unref %d", tp.n_boundary_loops,
          tp.n_boundary_edges, tp.euler, tp.genus, tp.n_unreferenced);
    double area = 6 * sqrt(3.0) / 4;
    check_close(t, "hexagon area", &tp.area, &area, 1, 1e-14, 0);
    pn_mesh_free(&m);

    /* two tetrahedra: 2 components, genus 0 + 0 */
    double V2[24];
    int32_t F2[24];
    memcpy(V2, tet_V, sizeof tet_V);
    for (int i = 0; i < 12; i++) V2[12 + i] = tet_V[i] + 3;
    memcpy(F2, tet_F, sizeof tet_F);
    for (int i = 0; i < 12; i++) F2[12 + i] = tet_F[i] + 4;
    CHECK_OK(t, mesh_from(&m, V2, 8, F2, 8));
    CHECK_OK(t, pn_mesh_topology_compute(&tp, &m));
    CHECK(t, tp.n_components == 2 && tp.euler == 4 && tp.genus == 0 && tp.closed,
          "two tets: %d components chi %d genus %d", tp.n_components, tp.euler, tp.genus);
    pn_mesh_free(&m);

    /* three triangles on one edge (0,1): a non-manifold edge */
    double V3[15] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, -1, 0, 0, 0, 1};
    int32_t F3[9] = {0, 1, 2, 1, 0, 3, 0, 1, 4};
    CHECK_OK(t, mesh_from(&m, V3, 5, F3, 3));
    CHECK_OK(t, pn_mesh_topology_compute(&tp, &m));
    CHECK(t, tp.n_nonmanifold_edges == 1 && !tp.manifold && tp.genus == -1,
          "fin: %d non-manifold edges", tp.n_nonmanifold_edges);
    pn_mesh_free(&m);

    /* bowtie: two triangles sharing only vertex 0 -> non-manifold vertex, one component */
    double V4[15] = {0, 0, 0, 1, 0, 0, 1, 1, 0, -1, 0, 0, -1, -1, 0};
    int32_t F4[6] = {0, 1, 2, 0, 3, 4};
    CHECK_OK(t, mesh_from(&m, V4, 5, F4, 2));
    CHECK_OK(t, pn_mesh_topology_compute(&tp, &m));
    CHECK(t, tp.n_nonmanifold_vertices == 1 && tp.n_components == 1 && !tp.manifold,
          "bowtie: %d non-manifold vertices, %d components", tp.n_nonmanifold_vertices,
          tp.n_components);
    pn_mesh_free(&m);

    /* a duplicate face (other winding) and a zero-area face */
    double V5[15] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 2, 0, 0, 3, 0, 0};
    int32_t F5[9] = {0, 1, 2, 2, 1, 0, 1, 3, 4};
    CHECK_OK(t, mesh_from(&m, V5, 5, F5, 3));
    CHECK_OK(t, pn_mesh_topology_compute(&tp, &m));
    CHECK(t, tp.n_duplicate_faces == 1 && tp.n_degenerate == 1, "duplicates %d, degenerate %d",
          tp.n_duplicate_faces, tp.n_degenerate);
    pn_mesh_free(&m);
}

#include "geom/primitives.h"

PN_TEST(mesh, uv_ellipsoid_closed_sphere) {
    pn_mesh m;
    pn_mesh_topology tp;
    CHECK_OK(t, pn_uv_ellipsoid(&m, 12, 8, 0.5, 1.0, 0.4, 0.3));
    CHECK_OK(t, pn_mesh_topology_compute(&tp, &m));
    CHECK(t, m.nv == 12 * 7 + 2 && m.nf == 2 * 12 * 7, "counts %d v %d f", m.nv, m.nf);
    CHECK(t, tp.closed && tp.oriented && tp.genus == 0 && tp.n_degenerate == 0 &&
                 tp.n_components == 1, "closed %d oriented %d genus %d", tp.closed, tp.oriented,
          tp.genus);
    /* outward: the signed volume sum_f x_a . (x_b x x_c) / 6 is positive and close to 4/3 pi abc */
    double vol = 0;
    for (int f = 0; f < m.nf; f++) {
        const double *a = m.V + 3 * m.F[3 * f], *b = m.V + 3 * m.F[3 * f + 1], *c = m.V + 3 * m.F[3 * f + 2];
        vol += (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) +
                a[2] * (b[0] * c[1] - b[1] * c[0])) / 6;
    }
    double want = 4.0 / 3.0 * M_PI * 0.5 * 1.0 * 0.4;
    CHECK(t, vol > 0.85 * want && vol < want, "volume %.4f of %.4f (inscribed polytope)", vol, want);
    pn_mesh_free(&m);
}

/* The one-line warning the editing commands print: nothing for a clean icosphere; a duplicated
 * face is named with the non-manifold edges it makes; an appended unused vertex is isolated. */
PN_TEST(mesh, warning_text_names_what_it_sees) {
    pn_mesh m, d;
    char buf[320];
    CHECK_OK(t, pn_icosphere(&m, 1, 1.0));
    CHECK(t, pn_mesh_warning_text(&m, buf, sizeof buf) == 0 && buf[0] == 0, "clean: '%s'", buf);
    CHECK_OK(t, pn_mesh_alloc(&d, m.nv + 1, m.nf + 1, 0));
    memcpy(d.V, m.V, 3 * sizeof *d.V * (size_t)m.nv);
    d.V[3 * m.nv] = 5; d.V[3 * m.nv + 1] = 0; d.V[3 * m.nv + 2] = 0;
    memcpy(d.F, m.F, 3 * sizeof *d.F * (size_t)m.nf);
    memcpy(d.F + 3 * m.nf, m.F, 3 * sizeof *d.F);
    int k = pn_mesh_warning_text(&d, buf, sizeof buf);
    CHECK(t, k == 3 && strstr(buf, "1 duplicate face") && strstr(buf, "3 non-manifold edges") &&
          strstr(buf, "1 isolated vertex"), "%d kinds: '%s'", k, buf);
    char small[12];
    CHECK(t, pn_mesh_warning_text(&d, small, sizeof small) == 3 && strlen(small) < sizeof small,
          "a short buffer is cut, not overrun: '%s'", small);
    pn_mesh_free(&d);
    pn_mesh_free(&m);
}
