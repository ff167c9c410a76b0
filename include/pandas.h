/* include/pandas.h — the public API of libpandas (PaNDaS in C).
 *
 * PaNDaS learns non-rigid deformations of triangle meshes and gives localized control over them
 * (deform, interpolate, partial/masked deformation, mixing, transfer, statistics).  This header is
 * the whole contract for users of the library; it grows as modules land.
 *
 * Conventions (apply to every function below unless its comment says otherwise):
 *   - Every fallible function returns a pn_status.  On failure the thread-local message returned by
 *     pn_last_error() names the file, the element and what is wrong, e.g.
 *     "mesh.ply: face 12: vertex index 907 out of range [0, 800)".
 *   - Shapes: nv = number of vertices, nf = number of faces.  V is nv x 3 row-major double,
 *     F is nf x 3 row-major int32 (0-based, counter-clockwise = outward).
 *   - Ownership: pn_x_init/pn_x_read fill a caller-owned struct; pn_x_free releases what they
 *     allocated, accepts NULL and zeroed structs, and zeroes the struct (idempotent).
 *   - Arguments are borrowed for the duration of the call; no function frees its arguments.
 */
#ifndef PANDAS_H
#define PANDAS_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define PN_VERSION_STRING "0.1.0"

/* ---- status and errors ------------------------------------------------------------------- */

typedef enum pn_status {
    PN_OK          =  0,
    PN_ERR_NOMEM   = -1,  /* allocation failed (or was injected to fail in tests) */
    PN_ERR_IO      = -2,  /* file could not be opened, read, written or renamed */
    PN_ERR_FORMAT  = -3,  /* file contents malformed */
    PN_ERR_INVALID = -4,  /* argument or data inconsistent (mismatched meshes, bad option) */
    PN_ERR_NUMERIC = -5,  /* not positive definite, non-finite values, no convergence */
} pn_status;

/* Short constant name of a status ("format error", ...).  Never NULL. */
const char *pn_status_str(pn_status s);

/* The message of the latest failure on this thread ("" if none).  Valid until the next failure on
 * the same thread.  pn_last_error_where() gives the source location "src/mesh/ply.c:123" that
 * recorded it (useful in bug reports). */
const char *pn_last_error(void);
const char *pn_last_error_where(void);

/* ---- meshes --------------------------------------------------------------------------------- */

typedef struct pn_mesh {
    int      nv;          /* number of vertices */
    int      nf;          /* number of triangles */
    double  *V;           /* nv x 3 positions */
    int32_t *F;           /* nf x 3 vertex indices */
    uint8_t *vcolor;      /* nv x 3 RGB per vertex, or NULL when the file had none */
    int      n_polygons;  /* faces of the file with more than 3 corners (fan-triangulated) */
} pn_mesh;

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

#ifdef __cplusplus
}
#endif
#endif /* PANDAS_H */
