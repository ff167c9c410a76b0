/* tests/test_mesh_io.c — PLY/OBJ reading (every supported variant), writing, round trips, errors. */
#include "test_util.h"
#include "core/fileio.h"
#include "mesh/mesh.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* The reference shape of these tests: a unit square split into a quad (0 1 2 3) and a triangle
 * (1 4 2) -> 3 triangles after fan triangulation: (0 1 2) (0 2 3) (1 4 2). */
static const double sq_V[15] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0, 2, 0.5, 0};
static const int32_t sq_F[9] = {0, 1, 2, 0, 2, 3, 1, 4, 2};

static void check_square(pn_test_ctx *t, const pn_mesh *m, const char *what) {
    if (!CHECK(t, m->nv == 5 && m->nf == 3, "%s: %d vertices, %d faces", what, m->nv, m->nf))
        return;
    double got[15];
    for (int i = 0; i < 15; i++) got[i] = m->V[i];
    check_close(t, what, got, sq_V, 15, 0, 0);
    CHECK(t, !memcmp(m->F, sq_F, sizeof sq_F), "%s: faces", what);
    CHECK(t, m->n_polygons == 1, "%s: %d polygons split", what, m->n_polygons);
}

static pn_status parse_str(pn_mesh *m, const char *name, const char *text) {
    return pn_mesh_parse(m, name, (const unsigned char *)text, strlen(text));
}

PN_TEST(mesh, ply_ascii_any_order_colours_skipped_elements) {
    const char *ply =
        "ply\r\nformat ascii 1.0\r\ncomment test\r\nobj_info x\r\n"
        "element vertex 5\r\nproperty float nx\r\nproperty double z\r\nproperty uchar red\r\n"
        "property float x\r\nproperty uchar green\r\nproperty float y\r\nproperty uchar blue\r\n"
        "property list uchar int extra\r\n"
        "element edge 1\r\nproperty int vertex1\r\nproperty int vertex2\r\n"
        "element face 2\r\nproperty uchar flags\r\nproperty list ushort uint vertex_index\r\n"
        "property float quality\r\n"
        "end_header\r\n"
        "9 0 10 0 20 0 30 0\r\n9 0 11 1 21 0 31 2 7 7\r\n9 0 12 1 22 1 32 1 5\r\n"
        "9 0 13 0 23 1 33 0\r\n9 0 14 2 24 0.5 34 0\r\n"
        "0 1\r\n"
        "1 4 0 1 2 3 0.5\r\n2 3 1 4 2 1.5\r\n";
    pn_mesh m;
    CHECK_OK(t, parse_str(&m, "a.ply", ply));
    check_square(t, &m, "ascii ply");
    CHECK(t, m.vcolor && m.vcolor[0] == 10 && m.vcolor[1] == 20 && m.vcolor[2] == 30 &&
                 m.vcolor[14] == 34, "vertex colours read");
    pn_mesh_free(&m);
}

/* Builds a binary PLY of the square with double x/y/z in the order z x y, float colours, a
 * uchar-count/int-index face list; big or little endian. */
static size_t make_binary_ply(unsigned char *buf, int big) {
    size_t n = (size_t)sprintf((char *)buf,
                               "ply\nformat %s 1.0\nelement vertex 5\nproperty double z\n"
                               "property double x\nproperty float red\nproperty float green\n"
                               "property float blue\nproperty double y\nelement face 2\n"
                               "property list uchar int vertex_indices\nend_header\n",
                               big ? "binary_big_endian" : "binary_little_endian");
    unsigned char *p = buf + n;
#define PUT(ptr, sz)                                                                          \
    do {                                                                                      \
        unsigned char tmp_[8];                                                                \
        memcpy(tmp_, (ptr), (sz));                                                            \
        for (int k_ = 0; k_ < (sz); k_++) *p++ = big ? tmp_[(sz) - 1 - k_] : tmp_[k_];        \
    } while (0)
    for (int i = 0; i < 5; i++) {
        PUT(&sq_V[3 * i + 2], 8);
        PUT(&sq_V[3 * i], 8);
        float c[3] = {i / 4.0f, 0.5f, 1.0f};
        for (int k = 0; k < 3; k++) PUT(&c[k], 4);
        PUT(&sq_V[3 * i + 1], 8);
    }
    int32_t quad[4] = {0, 1, 2, 3}, tri[3] = {1, 4, 2};
    *p++ = 4;
    for (int k = 0; k < 4; k++) PUT(&quad[k], 4);
    *p++ = 3;
    for (int k = 0; k < 3; k++) PUT(&tri[k], 4);
#undef PUT
    return (size_t)(p - buf);
}

PN_TEST(mesh, ply_binary_both_endians) {
    unsigned char buf[2048];
    for (int big = 0; big < 2; big++) {
        size_t n = make_binary_ply(buf, big);
        pn_mesh m;
        CHECK_OK(t, pn_mesh_parse(&m, "b.ply", buf, n));
        check_square(t, &m, big ? "big endian" : "little endian");
        CHECK(t, m.vcolor && m.vcolor[3 * 2] == 128 && m.vcolor[3 * 4] == 255 &&
                     m.vcolor[1] == 128, "float colours scaled to 0..255");
        pn_mesh_free(&m);
    }
}

PN_TEST(mesh, obj_corner_forms_negative_indices_polygons) {
    const char *obj =
        "# comment\nmtllib a.mtl\no thing\ng group\n"
        "v 0 0 0\nv 1 0 0 1.0\nv 1 1 0\nv 0 1 0\n"
        "vt 0 0\nvn 0 0 1\nusemtl m\ns off\n"
        "f 1/1/1 2/1/1 3//1 4/1\n"
        "v 2 0.5 0\n"
        "f -4 -1 -3\n"
        "l 1 2\n";
    pn_mesh m;
    CHECK_OK(t, parse_str(&m, "a.obj", obj));
    check_square(t, &m, "obj");
    CHECK(t, m.vcolor == NULL, "no colours");
    pn_mesh_free(&m);
    const char *colored = "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nf 1 2 3\n";
    CHECK_OK(t, parse_str(&m, "c.obj", colored));
    CHECK(t, m.vcolor && m.vcolor[0] == 255 && m.vcolor[4] == 255 && m.vcolor[8] == 255 &&
                 m.vcolor[1] == 0, "obj vertex colours");
    pn_mesh_free(&m);
}

/* The OBJ reader holds the invariants the PLY reader holds (pn_mesh_validate): a coordinate
 * beyond +-PN_MESH_MAX_COORD is refused, naming the vertex (found by fuzz/fuzz_obj.c; its input
 * is kept in fuzz/corpus/obj/regress-far-coordinate.obj). */
PN_TEST(mesh, obj_far_coordinate_refused) {
    pn_mesh m;
    CHECK_FAILS(t, parse_str(&m, "far.obj", "v 888888888888888888888880 0 0\nv 1 0 0\nv 0 1 0\n"
                                             "f 1 2 3\n"), PN_ERR_FORMAT, "far.obj: vertex 0");
}

PN_TEST(mesh, roundtrip_binary_ply_and_obj_exact) {
    pn_mesh m, r;
    CHECK_OK(t, pn_mesh_alloc(&m, 5, 3, 1));
    memcpy(m.F, sq_F, sizeof sq_F);
    for (int pass = 0; pass < 2; pass++) {
        /* pass 0: float-representable coordinates; pass 1: full double precision */
        for (int i = 0; i < 15; i++) m.V[i] = pass ? sq_V[i] + 1.0 / 3.0 + 1e-12 * i : sq_V[i] * 0.1f;
        for (int i = 0; i < 15; i++) m.vcolor[i] = (uint8_t)(17 * i);
        uint8_t fc[9] = {1, 2, 3, 4, 5, 6, 7, 8, 9};
        const char *ply = pn_test_tmp_path(t, "r.ply"), *obj = pn_test_tmp_path(t, "r.obj");
        CHECK_OK(t, pn_mesh_write(&m, ply, NULL, fc));
        CHECK_OK(t, pn_mesh_read(&r, ply));
        CHECK(t, r.nv == 5 && r.nf == 3 && !memcmp(r.V, m.V, sizeof(double) * 15) &&
                     !memcmp(r.F, m.F, sizeof sq_F) && r.vcolor &&
                     !memcmp(r.vcolor, m.vcolor, 15), "binary PLY round trip exact (pass %d)", pass);
        /* writing what we read gives the same bytes */
        const char *ply2 = pn_test_tmp_path(t, "r2.ply");
        CHECK_OK(t, pn_mesh_write(&r, ply2, NULL, fc));
        unsigned char *a, *b;
        size_t na, nb;
        CHECK_OK(t, pn_read_file(ply, 1 << 20, &a, &na));
        CHECK_OK(t, pn_read_file(ply2, 1 << 20, &b, &nb));
        CHECK(t, na == nb && !memcmp(a, b, na), "re-written PLY is byte-identical");
        pn_free(a);
        pn_free(b);
        pn_mesh_free(&r);
        CHECK_OK(t, pn_mesh_write(&m, obj, NULL, NULL));
        CHECK_OK(t, pn_mesh_read(&r, obj));
        CHECK(t, r.nv == 5 && !memcmp(r.V, m.V, sizeof(double) * 15) &&
                     !memcmp(r.F, m.F, sizeof sq_F) && r.vcolor && !memcmp(r.vcolor, m.vcolor, 15),
              "OBJ round trip exact (pass %d)", pass);
        pn_mesh_free(&r);
    }
    CHECK_FAILS(t, pn_mesh_write(&m, pn_test_tmp_path(t, "x.stl"), NULL, NULL), PN_ERR_INVALID,
                "*.ply or *.obj");
    CHECK_FAILS(t, pn_mesh_write(&m, pn_test_tmp_path(t, "nodir/x.ply"), NULL, NULL), PN_ERR_IO,
                "nodir/x.ply");
    pn_mesh_free(&m);
}

typedef struct { const char *name, *text, *needle; } bad_case;

PN_TEST(mesh, malformed_inputs_named_errors) {
    static const bad_case cases[] = {
        {"a.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                  "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                  "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 3\n", "face 0): vertex index 3 out of range"},
        {"a.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                  "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                  "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n", "vertex index -1 out of range"},
        {"a.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                  "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                  "end_header\n0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n", "line 11 (vertex 1): coordinate y is NaN"},
        {"a.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                  "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                  "end_header\n0 0 0\n1 0 0\n0 1 0\n", "truncated"},
        {"a.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                  "property float z\nend_header\n0 0 0\n1 0 0\n0 1 0\n", "no faces"},
        {"a.ply", "ply\nformat ascii 1.0\nelement vertex 3000000000\nproperty float x\n"
                  "end_header\n", "over the limit"},
        {"a.ply", "ply\nformat ascii 1.0\nelement vertex 1000000\nproperty float x\n"
                  "property float y\nproperty float z\nelement face 1\n"
                  "property list uchar int vertex_indices\nend_header\n0 0 0\n", "cannot fit"},
        {"a.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty flaot x\n", "header line 4"},
        {"a.ply", "ply\nformat binary_middle_endian 1.0\nend_header\n", "unknown PLY format"},
        {"a.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n", "end_header"},
        {"a.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                  "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                  "end_header\n0 0 0\n1 0 0\n0 1 0\n2 0 1\n", "2 corner(s)"},
        {"a.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                  "element face 1\nproperty list uchar int vertex_indices\n"
                  "end_header\n0 0\n1 0\n0 1\n3 0 1 2\n", "lacks an x, y or z"},
        {"a.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                  "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                  "end_header\n0 0 0\n1 0 zero\n0 1 0\n3 0 1 2\n", "not a valid number"},
        {"a.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", "line 4: vertex index 4 out of range"},
        {"a.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n", "line 4: vertex index 0"},
        {"a.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n", "line 4: vertex index -4"},
        {"a.obj", "v 0 0 0\nv 1 inf 0\nv 0 1 0\nf 1 2 3\n", "line 2: vertex 1: coordinate y is infinite"},
        {"a.obj", "v 0 0\nf 1 1 1\n", "line 1: a 'v' line needs x y z"},
        {"a.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n", "no faces"},
        {"a.obj", "f 1 2 3\n", "no vertices"},
        {"a.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", "line 4: face has 2 corner(s)"},
        {"a.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x3\n", "line 4: bad face corner 'x3'"},
        {"a.stl", "solid x\n", "unknown mesh format"},
        {"a.ply", "PLY? no\n", "not a PLY file"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        pn_mesh m;
        pn_status s = parse_str(&m, cases[i].name, cases[i].text);
        CHECK(t, s != PN_OK, "case %zu (%s) should fail", i, cases[i].needle);
        CHECK(t, s == PN_OK || strstr(pn_last_error(), cases[i].needle) != NULL,
              "case %zu: message \"%s\" lacks \"%s\"", i, pn_last_error(), cases[i].needle);
        CHECK(t, s == PN_OK || !strncmp(pn_last_error(), cases[i].name, strlen(cases[i].name)),
              "case %zu: message names the file: %s", i, pn_last_error());
        CHECK(t, m.V == NULL && m.F == NULL && m.nv == 0, "case %zu: output left zeroed", i);
        if (s == PN_OK) pn_mesh_free(&m);
    }
    pn_mesh m;
    CHECK_FAILS(t, pn_mesh_read(&m, pn_test_tmp_path(t, "missing.ply")), PN_ERR_IO, "missing.ply");
    CHECK_FAILS(t, pn_mesh_read(&m, pn_test_tmpdir(t)), PN_ERR_IO, "not a regular file");
}

PN_TEST(mesh, allocation_failure_at_every_point) {
    unsigned char buf[2048];
    size_t n = make_binary_ply(buf, 0);
    const char *obj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0.5 0\nf 1 2 3 4\nf 2 5 3\n";
    for (int fmt = 0; fmt < 2; fmt++) {
        int failures = 0;
        for (long k = 1; k < 200; k++) {
            pn_mesh m;
            pn_alloc_fail_after(k);
            pn_status s = fmt ? parse_str(&m, "x.obj", obj) : pn_mesh_parse(&m, "x.ply", buf, n);
            pn_alloc_fail_after(0);
            if (s == PN_OK) { check_square(t, &m, "after the last allocation"); pn_mesh_free(&m); break; }
            failures++;
            CHECK(t, s == PN_ERR_NOMEM, "allocation %ld: status %s", k, pn_status_str(s));
        }
        CHECK(t, failures >= 2, "%s reader allocates (and was failed %d times)",
              fmt ? "obj" : "ply", failures);
    }
}

PN_TEST(mesh, shared_data_counts_and_sets) {
    const char *p = pn_test_shared_data(t, "mh_body/templates/b01_rest.ply");
    if (!p) return;
    pn_mesh m;
    pn_mesh_topology top;
    CHECK_OK(t, pn_mesh_read(&m, p));
    CHECK_OK(t, pn_mesh_topology_compute(&top, &m));
    CHECK(t, m.nv == 2000 && m.nf == 3996, "body: %d v %d f", m.nv, m.nf);
    CHECK(t, top.n_components == 1 && top.closed && top.oriented && top.genus == 0,
          "body: %d components closed %d genus %d", top.n_components, top.closed, top.genus);
    pn_mesh_free(&m);
    CHECK_OK(t, pn_mesh_read(&m, pn_test_shared_data(t, "mh_hand/templates/h01_rest.ply")));
    CHECK_OK(t, pn_mesh_topology_compute(&top, &m));
    CHECK(t, m.nv == 800 && top.n_boundary_loops == 1 && top.genus == 0 && top.euler == 1,
          "hand: %d v, %d loops, genus %d, euler %d", m.nv, top.n_boundary_loops, top.genus,
          top.euler);
    pn_mesh_free(&m);
    CHECK_OK(t, pn_mesh_read(&m, pn_test_shared_data(t, "ict_face/templates/f01_neutral.ply")));
    CHECK_OK(t, pn_mesh_topology_compute(&top, &m));
    CHECK(t, m.nv == 2800 && top.n_boundary_loops == 4, "face: %d v, %d loops", m.nv,
          top.n_boundary_loops);
    pn_mesh_free(&m);

    char a[4][1024];
    const char *names[] = {"mh_hand/templates/h01_rest.ply", "mh_hand/poses/h01_fist.ply",
                           "mh_hand/poses/h01_index-flex.ply", "mh_body/templates/b01_rest.ply"};
    for (int i = 0; i < 4; i++) snprintf(a[i], sizeof a[i], "%s", pn_test_shared_data(t, names[i]));
    const char *paths[4] = {a[0], a[1], a[2], a[3]};
    pn_mesh_set set;
    CHECK_OK(t, pn_mesh_set_read(&set, paths, 3));
    CHECK(t, set.n == 3 && set.meshes[2].nv == 800, "hand set of 3");
    pn_mesh_set_free(&set);
    CHECK_FAILS(t, pn_mesh_set_read(&set, paths, 4), PN_ERR_INVALID, "2000 vertices, expected 800");
    CHECK(t, strstr(pn_last_error(), "b01_rest.ply") != NULL, "names the differing file: %s",
          pn_last_error());
    CHECK(t, set.meshes == NULL, "set zeroed on failure");
}

PN_TEST(mesh, same_connectivity_reports_first_difference) {
    pn_mesh a, b;
    CHECK_OK(t, pn_mesh_alloc(&a, 5, 3, 0));
    memcpy(a.F, sq_F, sizeof sq_F);
    CHECK_OK(t, pn_mesh_copy(&b, &a));
    CHECK_OK(t, pn_mesh_same_connectivity(&a, &b, "b.ply"));
    b.F[5] = 4;
    CHECK_FAILS(t, pn_mesh_same_connectivity(&a, &b, "b.ply"), PN_ERR_INVALID,
                "b.ply: face 1 is (0 2 4), expected (0 2 3)");
    pn_mesh_free(&a);
    pn_mesh_free(&b);
}
