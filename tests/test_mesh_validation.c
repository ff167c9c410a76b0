/* tests/test_mesh_validation.c — mesh validation says what it sees: a mesh with one duplicate
 * face, one non-manifold edge (three faces), one isolated vertex, one zero-area face and three
 * vertices at an absurd distance is counted exactly by pn_mesh_topology_compute and reported by
 * `pandas info mesh --json`; a coordinate of 1e30 is refused on reading, naming the vertex; a
 * FIFO given to `pandas info mesh` is an error, not a hang.
 */
#include "test_util.h"

#include "mesh/mesh.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

/* A grid of 4 x 4 vertices (9 quads, 18 faces), spacing 0.1, plus: face (0, 5, 16) on the
 * interior diagonal (0, 5) (three faces on that edge), an isolated vertex 17, the zero-area
 * face (2, 3, 18) with 18 on the line through 2 and 3, the triangle (19, 23, 24) at x = far,
 * and a separate triangle (20, 21, 22) given twice (one duplicate face). */
static void write_bad_mesh(const char *path, double far) {
    FILE *f = fopen(path, "w");
    if (!f) return;
    fprintf(f, "ply\nformat ascii 1.0\nelement vertex 25\nproperty double x\nproperty double y\n"
               "property double z\nelement face 23\nproperty list uchar int vertex_indices\n"
               "end_header\n");
    for (int j = 0; j < 4; j++)
        for (int i = 0; i < 4; i++) fprintf(f, "%g %g 0\n", 0.1 * i, 0.1 * j);
    fprintf(f, "0.05 -0.1 0.1\n");   /* 16 */
    fprintf(f, "0.5 0.5 0.5\n");     /* 17: isolated */
    fprintf(f, "0.4 0 0\n");         /* 18: on the line through 2 = (0.2, 0) and 3 = (0.3, 0) */
    fprintf(f, "%g 0.2 0\n", far);   /* 19 */
    fprintf(f, "1 1 1\n1.1 1 1\n1 1.1 1\n");   /* 20, 21, 22 */
    fprintf(f, "%.17g 0.2 0\n%.17g 0.3 0\n", far + 0.1, far);   /* 23, 24: beside 19 */
    for (int j = 0; j < 3; j++)
        for (int i = 0; i < 3; i++) {
            int a = 4 * j + i;
            fprintf(f, "3 %d %d %d\n3 %d %d %d\n", a, a + 1, a + 5, a, a + 5, a + 4);
        }
    fprintf(f, "3 0 5 16\n3 2 3 18\n3 19 23 24\n3 20 21 22\n3 20 21 22\n");
    fclose(f);
}

PN_TEST(mesh, validation_reports_what_it_sees) {
    char path[1200];
    snprintf(path, sizeof path, "%s", pn_test_tmp_path(t, "bad.ply"));
    write_bad_mesh(path, 1e7);
    pn_mesh m;
    CHECK_OK(t, pn_mesh_read(&m, path));
    pn_mesh_topology tp;
    CHECK_OK(t, pn_mesh_topology_compute(&tp, &m));
    CHECK(t, tp.n_duplicate_faces == 1, "duplicate faces %d, expected 1", tp.n_duplicate_faces);
    CHECK(t, tp.n_nonmanifold_edges == 1, "non-manifold edges %d, expected 1", tp.n_nonmanifold_edges);
    CHECK(t, tp.n_unreferenced == 1, "isolated vertices %d, expected 1", tp.n_unreferenced);
    CHECK(t, tp.n_degenerate == 1, "zero-area faces %d, expected 1", tp.n_degenerate);
    CHECK(t, tp.n_far_vertices == 3, "far vertices %d, expected 3", tp.n_far_vertices);
    CHECK(t, fabs(tp.median_edge - 0.1) < 1e-6, "median edge %g, expected 0.1", tp.median_edge);
    pn_mesh_free(&m);
    write_bad_mesh(path, 1e4);   /* 1e5 median edges: not absurd */
    CHECK_OK(t, pn_mesh_read(&m, path));
    CHECK_OK(t, pn_mesh_topology_compute(&tp, &m));
    CHECK(t, tp.n_far_vertices == 0, "a vertex 1e5 median edges away counted as absurd");
    pn_mesh_free(&m);
    write_bad_mesh(path, 1e30);   /* the arithmetic breaks: refused, naming the vertex */
    pn_status st = pn_mesh_read(&m, path);
    CHECK(t, st == PN_ERR_FORMAT && strstr(pn_last_error(), "vertex 19: coordinate x is 1e+30"),
          "a coordinate of 1e30: %s", st == PN_OK ? "accepted" : pn_last_error());
    if (st == PN_OK) pn_mesh_free(&m);
}

PN_TEST(mesh, info_mesh_reports_warnings) {
    if (!getenv("PN_PANDAS")) {
        pn_test_skip(t, "PN_PANDAS not set (make test sets it)");
        return;
    }
    char path[1200], fifo[1200], cmd[4000], out[16384];
    snprintf(path, sizeof path, "%s", pn_test_tmp_path(t, "bad.ply"));
    snprintf(fifo, sizeof fifo, "%s", pn_test_tmp_path(t, "fifo.ply"));
    write_bad_mesh(path, 1e7);
    snprintf(cmd, sizeof cmd, "%s info mesh --json %s", getenv("PN_PANDAS"), path);
    int rc = pn_test_run(t, cmd, out, sizeof out);
    CHECK(t, rc == 0, "info mesh: exit %d: %s", rc, out);
    static const char *keys[] = {"\"duplicate_faces\": 1", "\"nonmanifold_edges\": 1",
                                 "\"unreferenced_vertices\": 1", "\"zero_area_faces\": 1",
                                 "\"far_vertices\": 3"};
    for (int i = 0; i < 5; i++) CHECK(t, strstr(out, keys[i]) != NULL, "info mesh lacks %s: %s", keys[i], out);
    CHECK(t, mkfifo(fifo, 0600) == 0, "mkfifo: %s", strerror(errno));
    snprintf(cmd, sizeof cmd, "timeout 20 %s info mesh %s", getenv("PN_PANDAS"), fifo);
    rc = pn_test_run(t, cmd, out, sizeof out);
    CHECK(t, rc == 1 && strstr(out, "not a regular file (a FIFO)"), "info mesh on a FIFO: exit %d: %s",
          rc, out);
}
