/* src/cli/info_mesh.c — `pandas info mesh FILE... [--json]`: counts, topology and warnings. */
#include "cli/cli.h"
#include "mesh/mesh.h"

#include <math.h>
#include <string.h>

static const char description[] =
    "Reads each mesh (PLY ascii/binary, OBJ) and prints: vertices, faces, edges, bounding box,\n"
    "total area, mean edge length, boundary edges and loops, connected components, Euler\n"
    "characteristic, whether it is a closed / oriented manifold, its genus (oriented manifolds,\n"
    "summed over components; a disc has genus 0 and one boundary loop), polygons that were\n"
    "fan-triangulated, vertex colours, and warnings: zero-area faces, duplicate faces,\n"
    "unreferenced vertices, non-manifold edges/vertices, inconsistent orientation, vertices\n"
    "beyond 1e6 median edges from the others (absurd coordinates), several components.\n"
    "Coordinates beyond +-1e9 are refused when the file is read.\n";

static const char notes[] =
    "Exit status: 0 when every file was read, 1 when one could not be (the error names the file,\n"
    "the element or line, and what is wrong), 2 for bad usage.\n";

typedef struct { const char *key; int count; const char *text; } warning;

static int warnings_of(const pn_mesh_topology *t, warning *w) {
    int n = 0;
    if (t->n_degenerate) w[n++] = (warning){"zero_area_faces", t->n_degenerate, "zero-area faces"};
    if (t->n_duplicate_faces)
        w[n++] = (warning){"duplicate_faces", t->n_duplicate_faces, "duplicate faces"};
    if (t->n_unreferenced)
        w[n++] = (warning){"unreferenced_vertices", t->n_unreferenced, "unreferenced vertices"};
    if (t->n_nonmanifold_edges)
        w[n++] = (warning){"nonmanifold_edges", t->n_nonmanifold_edges,
                           "non-manifold edges (3+ faces)"};
    if (t->n_nonmanifold_vertices)
        w[n++] = (warning){"nonmanifold_vertices", t->n_nonmanifold_vertices,
                           "non-manifold vertices (several fans)"};
    if (t->n_inconsistent_edges)
        w[n++] = (warning){"inconsistent_orientation", t->n_inconsistent_edges,
                           "edges with inconsistent face orientation"};
    if (t->n_far_vertices)
        w[n++] = (warning){"far_vertices", t->n_far_vertices,
                           "vertices beyond 1e6 median edges from the rest (absurd coordinates)"};
    if (t->n_components > 1)
        w[n++] = (warning){"several_components", t->n_components, "connected components"};
    return n;
}

static void print_text(const char *path, const pn_mesh *m, const pn_mesh_topology *t) {
    const double *a = t->bbox_min, *b = t->bbox_max;
    printf("%s\n", path);
    printf("  vertices         %d\n  faces            %d", m->nv, m->nf);
    if (m->n_polygons) printf("  (%d polygons fan-triangulated)", m->n_polygons);
    printf("\n  edges            %d\n", t->ne);
    printf("  bounding box     [%.6g %.6g %.6g] .. [%.6g %.6g %.6g]  size %.6g x %.6g x %.6g\n",
           a[0], a[1], a[2], b[0], b[1], b[2], b[0] - a[0], b[1] - a[1], b[2] - a[2]);
    printf("  area             %.6g\n  mean edge        %.6g\n", t->area, t->mean_edge);
    printf("  boundary         %d loop%s (%d edges)\n", t->n_boundary_loops,
           t->n_boundary_loops == 1 ? "" : "s", t->n_boundary_edges);
    printf("  components       %d\n  euler            %d\n", t->n_components, t->euler);
    printf("  manifold         %s\n  oriented         %s\n  closed           %s\n",
           t->manifold ? "yes" : "no", t->oriented ? "yes" : "no", t->closed ? "yes" : "no");
    if (t->genus >= 0) printf("  genus            %d\n", t->genus);
    else printf("  genus            undefined (not an oriented manifold)\n");
    printf("  vertex colours   %s\n", m->vcolor ? "yes" : "no");
    warning w[10];
    int nw = warnings_of(t, w);
    if (!nw) printf("  warnings         none\n");
    for (int i = 0; i < nw; i++) printf("  warning          %d %s\n", w[i].count, w[i].text);
}

static void print_json(const char *path, const pn_mesh *m, const pn_mesh_topology *t) {
    printf("{\"file\": ");
    cli_json_string(stdout, path);
    printf(", \"vertices\": %d, \"faces\": %d, \"polygons_triangulated\": %d, \"edges\": %d,\n",
           m->nv, m->nf, m->n_polygons, t->ne);
    printf("  \"bbox_min\": [%.9g, %.9g, %.9g], \"bbox_max\": [%.9g, %.9g, %.9g],\n",
           t->bbox_min[0], t->bbox_min[1], t->bbox_min[2], t->bbox_max[0], t->bbox_max[1],
           t->bbox_max[2]);
    printf("  \"area\": %.9g, \"mean_edge\": %.9g, \"boundary_edges\": %d, \"boundary_loops\": %d,"
           "\n  \"components\": %d, \"euler\": %d, \"manifold\": %s, \"oriented\": %s, "
           "\"closed\": %s, \"genus\": ",
           t->area, t->mean_edge, t->n_boundary_edges, t->n_boundary_loops, t->n_components,
           t->euler, t->manifold ? "true" : "false", t->oriented ? "true" : "false",
           t->closed ? "true" : "false");
    if (t->genus >= 0) printf("%d", t->genus);
    else printf("null");
    printf(", \"vertex_colors\": %s,\n  \"warnings\": {", m->vcolor ? "true" : "false");
    warning w[10];
    int nw = warnings_of(t, w);
    for (int i = 0; i < nw; i++) printf("%s\"%s\": %d", i ? ", " : "", w[i].key, w[i].count);
    printf("}}");
}

int pn_info_mesh(int argc, char **argv) {
    int json = 0;
    cli_list files = {0};
    const cli_option opts[] = {
        {"FILE...", CLI_LIST, &files, NULL, "the meshes", .flags = CLI_REQ},
        {"--json", CLI_FLAG, &json, NULL, "print a JSON array with one object per file instead of text", .set = 1},
        {0}};
    const cli_command c = {"info mesh", "info mesh FILE... [--json]", description, opts, notes, NULL,
                           "  pandas info mesh ../shared/data/mh_hand/templates/h01_rest.ply\n"};
    int prc;
    if (!cli_parse(&c, argc, argv, &prc)) { cli_list_free(&files); return prc; }
    int rc = 0, first = 1;
    if (json) printf("[");
    for (int k = 0; k < files.n; k++) {
        const char *path = files.v[k].val;
        pn_mesh m;
        pn_mesh_topology t;
        if (pn_mesh_read(&m, path) != PN_OK) { rc = cli_fail(); continue; }
        if (pn_mesh_topology_compute(&t, &m) != PN_OK) {
            rc = cli_fail();
            pn_mesh_free(&m);
            continue;
        }
        if (json) {
            printf("%s\n", first ? "" : ",");
            print_json(path, &m, &t);
        } else {
            if (!first) putchar('\n');
            print_text(path, &m, &t);
        }
        first = 0;
        pn_mesh_free(&m);
    }
    if (json) printf("\n]\n");
    cli_list_free(&files);
    return rc;
}
