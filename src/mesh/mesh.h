/* src/mesh/mesh.h — triangle meshes: allocation, readers/writers, validation, topology, sets.
 *
 * Shape legend: nv vertices, nf triangles; V nv x 3 double row-major; F nf x 3 int32.
 *
 * Readers (src/mesh/ply.c, src/mesh/obj.c) validate everything they read: every failure names
 * the file, the element (line for text, element index for binary) and what is wrong, and leaves
 * the output mesh zeroed.  Memory use is bounded by a small multiple of the file size: a header
 * that announces more elements than the file can hold is refused before anything is allocated.
 */
#ifndef PN_MESH_MESH_H
#define PN_MESH_MESH_H

#include "core/pn.h"

typedef struct pn_mesh {
    int      nv;          /* number of vertices */
    int      nf;          /* number of triangles */
    double  *V;           /* nv x 3 positions */
    int32_t *F;           /* nf x 3 vertex indices (0-based, counter-clockwise = outward) */
    uint8_t *vcolor;      /* nv x 3 RGB per vertex, or NULL when the file had none */
    int      n_polygons;  /* faces of the file with more than 3 corners (fan-triangulated) */
} pn_mesh;

/* Ownership: pn_mesh_read/alloc/copy fill a caller-owned struct; pn_mesh_free releases what they
 * allocated, accepts NULL and zeroed structs, and zeroes the struct (idempotent). */

/* Reads a PLY (ASCII, binary little/big endian) or OBJ file, chosen by content (PLY magic) and
 * then by extension.  Polygons are fan-triangulated.  On failure *m is left zeroed.  Frees with
 * pn_mesh_free. */
pn_status pn_mesh_read(pn_mesh *m, const char *path);

/* Writes binary little-endian PLY (path ending in .ply) or OBJ (.obj).  vcolor (nv x 3) and
 * fcolor (nf x 3, PLY only) are optional RGB colours; pass NULL to use m->vcolor / no face colour.
 * OBJ keeps vertex colours as `v x y z r g b` (fractions in [0, 1]), which pn_mesh_read reads.
 * The file is written under a temporary name and renamed, so a failure never leaves a half file. */
pn_status pn_mesh_write(const pn_mesh *m, const char *path, const uint8_t *vcolor,
                        const uint8_t *fcolor);

/* Allocates V (nv x 3, zeroed) and F (nf x 3, zeroed) in a zeroed *m. */
pn_status pn_mesh_alloc(pn_mesh *m, int nv, int nf, int with_color);

/* Deep copy: dst is overwritten (not freed first). */
pn_status pn_mesh_copy(pn_mesh *dst, const pn_mesh *src);

void pn_mesh_free(pn_mesh *m);

/* Largest mesh file the readers accept (bytes). */
#define PN_MESH_MAX_FILE_BYTES ((size_t)4 << 30)

/* Parse from memory; `name` is used in messages.  data[size] must be readable and 0 (as
 * pn_read_file guarantees) so text parsers can stop at the end. */
pn_status pn_ply_parse(pn_mesh *m, const char *name, const unsigned char *data, size_t size);
pn_status pn_obj_parse(pn_mesh *m, const char *name, const unsigned char *data, size_t size);
/* Chooses PLY when the data starts with "ply\n"/"ply\r\n", OBJ when the name ends in .obj (any
 * case), otherwise fails with "unknown mesh format". */
pn_status pn_mesh_parse(pn_mesh *m, const char *name, const unsigned char *data, size_t size);

pn_status pn_ply_write(const pn_mesh *m, const char *path, const uint8_t *vcolor,
                       const uint8_t *fcolor);
pn_status pn_obj_write(const pn_mesh *m, const char *path);

/* Checks the invariants every consumer relies on: nv >= 1, nf >= 1, finite coordinates within
 * +-PN_MESH_MAX_COORD, face indices in [0, nv).  Names the first offending vertex/face.  `name` prefixes the message. */
pn_status pn_mesh_validate(const pn_mesh *m, const char *name);

/* ---- topology and diagnostics ------------------------------------------------------------- */

typedef struct pn_mesh_topology {
    int    nv, nf, ne;               /* ne: distinct undirected edges */
    int    n_unreferenced;           /* vertices used by no face */
    int    n_degenerate;             /* repeated index, or area <= 1e-12 x (longest edge)^2 */
    int    n_duplicate_faces;        /* faces with the same vertex set as an earlier face */
    int    n_boundary_edges;         /* edges with one incident face */
    int    n_boundary_loops;         /* closed chains of boundary edges */
    int    n_nonmanifold_edges;      /* edges with three or more incident faces */
    int    n_nonmanifold_vertices;   /* vertices whose faces form more than one fan */
    int    n_inconsistent_edges;     /* interior edges traversed in the same direction twice */
    int    n_components;             /* connected components (faces joined through shared vertices) */
    int    euler;                    /* V - E + F over referenced vertices */
    int    manifold;                 /* no non-manifold edge or vertex */
    int    oriented;                 /* manifold and consistently oriented */
    int    closed;                   /* manifold without boundary */
    int    genus;                    /* for an oriented manifold: sum over components of
                                        (2 - chi_c - b_c) / 2; -1 when not defined */
    double bbox_min[3], bbox_max[3];
    double area;                     /* total surface area */
    double mean_edge;                /* mean undirected edge length */
    double median_edge;              /* median length of the faces' edges */
    int    n_far_vertices;           /* vertices farther than PN_MESH_FAR_FACTOR x median_edge
                                        from the per-axis median vertex, in some coordinate */
} pn_mesh_topology;

#define PN_MESH_FAR_FACTOR 1e6
/* pn_mesh_validate refuses coordinates beyond this magnitude (the geometry's products of squared
 * lengths overflow single precision past it). */
#define PN_MESH_MAX_COORD 1e9

/* Computes every field above.  Degenerate faces count as faces for the topology.  Never fails on a
 * validated mesh except for memory. */
pn_status pn_mesh_topology_compute(pn_mesh_topology *t, const pn_mesh *m);

/* One line naming what a consumer should know of m (buf, n bytes): "2 duplicate faces, 3
 * non-manifold edges, 1 isolated vertex, 5 zero-area faces, 1 vertex far out" (only the
 * non-zero counts of pn_mesh_topology_compute's n_duplicate_faces, n_nonmanifold_edges,
 * n_unreferenced, n_degenerate, n_far_vertices).  Returns how many kinds were found (0: buf
 * is ""), or -1 when the topology could not be computed (memory). */
int pn_mesh_warning_text(const pn_mesh *m, char *buf, size_t n);

/* Area of face f (half the norm of the cross product of two edges). */
double pn_face_area_of(const pn_mesh *m, int f);
/* c = (V[b] - V[a]) x (V[c] - V[a]) for face f = (a, b, c): its normal times twice its area; and,
 * when emax2 is not NULL, the squared length of its longest edge.  The one face-cross routine
 * behind face areas, normals and degeneracy tests (geom/frames.h). */
void pn_face_cross(const pn_mesh *m, int f, double c[3], double *emax2);

/* ---- registered sets ---------------------------------------------------------------------- */

/* Checks that b has a's connectivity (same nv, nf and identical F).  On mismatch fails with
 * PN_ERR_INVALID naming name_b and how it differs ("800 vertices, expected 778", "face 12 is
 * (3 7 9), expected (3 7 8)"). */
pn_status pn_mesh_same_connectivity(const pn_mesh *a, const pn_mesh *b, const char *name_b);
/* 1 when b is registered to a: the same vertex count and the identical face list (docs/formats.md
 * "Registered"); a mesh with a's counts but another face list (a shuffled vertex order) is not. */
int pn_mesh_registered(const pn_mesh *a, const pn_mesh *b);

typedef struct pn_mesh_set {
    int      n;
    pn_mesh *meshes;   /* n meshes; every mesh has meshes[0]'s connectivity */
    char   **paths;    /* n paths (owned copies) */
} pn_mesh_set;

/* Reads n meshes that must share connectivity; fails naming the first file that cannot be read
 * or that differs from paths[0], and how.  On failure *set is zeroed. */
pn_status pn_mesh_set_read(pn_mesh_set *set, const char *const *paths, int n);
void pn_mesh_set_free(pn_mesh_set *set);

#endif
