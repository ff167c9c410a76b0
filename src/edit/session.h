/* src/edit/session.h — files to an editing context: a model file, a source mesh file, its
 * operators through the on-disk cache, target codes from mesh files, masks from files, and
 * writing results as binary PLY (or OBJ, by the name) with the mask as vertex colours.  What the editing commands
 * (`pandas deform|interp|partial|mix|transfer|stats`) and embedding programs share.
 *
 * Shape legend: nv, nf of the source; r = model latent; masks nf doubles in [0, 1].
 * Ownership: the session owns its model, mesh, operators and pn_edit (free with
 * pn_edit_session_free, idempotent on a zeroed struct).  Operators are built with K = the model's
 * k_eig and cached in cache_dir (NULL = pn_operators_cache_dir_default, "" = no cache).
 */
#ifndef PN_EDIT_SESSION_H
#define PN_EDIT_SESSION_H

#include "edit/edit.h"
#include "edit/mask.h"
#include "model/frame.h"

typedef struct pn_edit_session {
    pn_model     M;
    pn_mesh      X;
    pn_operators op;
    pn_edit      e;
    char         cache[1024];   /* "" = no cache */
    pn_model_frame frame;       /* the model's training frame (frame.known = 0: none recorded) */
    pn_frame_opts  fo;          /* the inputs' frame (--units, --up, --force): X and targets are
                                 * converted into the model's on reading, results back on writing */
    int          open;
} pn_edit_session;

/* Loads the model and the source mesh, builds (or loads) its operators and encodes it.  Errors
 * name the file: an unreadable model or mesh, a mesh the model cannot use. */
pn_status pn_edit_session_open(pn_edit_session *s, const char *model_path, const char *source_path,
                               const char *cache_dir);
/* The same with the inputs' frame fo (NULL = the model's units and axes, checked): the source is
 * converted (pn_frame_to_model) and checked against the model's frame (model/frame.h: "looks to
 * be in mm", "looks Z up", "another kind of shape"), as is every target pn_edit_session_code
 * reads; pn_edit_session_write converts the result back. */
pn_status pn_edit_session_open_in(pn_edit_session *s, const char *model_path,
                                  const char *source_path, const char *cache_dir,
                                  const pn_frame_opts *fo);
void pn_edit_session_free(pn_edit_session *s);

/* Operators of mesh m for model M (K = M's k_eig; with the Poisson system when poisson) through
 * the cache folder cache_dir (NULL = none): what a source (poisson = 1) and a target (0) need,
 * the one rule of the sessions below and of the API's sources and codes.  Free with
 * pn_operators_free. */
pn_status pn_edit_operators(const pn_model *M, const pn_mesh *m, int poisson,
                            const char *cache_dir, pn_operators *op);
/* pn_edit_operators with this session's model and cache.  Reads s only (thread-safe). */
pn_status pn_edit_session_operators(const pn_edit_session *s, const pn_mesh *m, int poisson,
                                    pn_operators *op);

/* z (r, written) = code of the target mesh file (any connectivity) relative to this source. */
pn_status pn_edit_session_code(pn_edit_session *s, const char *target_path, pn_real *z);

/* Reads a mask file for the source (pn_mask_read with vertex/rule), checks it (range, not empty:
 * "MASK selects no face of the 1574") and, when soft_width > 0, softens it (pn_mask_soften).
 * m: nf, caller-allocated. */
pn_status pn_edit_session_mask(const pn_edit_session *s, const char *path, int vertex,
                               pn_mask_rule rule, double soft_width, double *m);

/* The two functions above without a session, for a source mesh X (what src/api calls):
 * pn_edit_mask_load reads, checks and softens a mask file exactly as pn_edit_session_mask;
 * pn_edit_write_result writes V exactly as pn_edit_session_write. */
pn_status pn_edit_mask_load(const pn_mesh *X, const char *path, int vertex, pn_mask_rule rule,
                            double soft_width, double *m);
pn_status pn_edit_write_result(const pn_mesh *X, const double *V, const double *m,
                               const char *path);

/* Vertex colours (nv x 3) showing a face mask: base grey blended towards orange by the largest
 * mask value of each vertex's faces (m NULL = all grey). */
void pn_edit_mask_colors(const pn_mesh *X, const double *m, uint8_t *rgb);

/* Writes V (nv x 3) on the source connectivity at path (binary PLY, or OBJ with `v x y z r g b`
 * when path ends in .obj), coloured by mask m when m is not NULL. */
pn_status pn_edit_session_write(const pn_edit_session *s, const double *V, const double *m,
                                const char *path);

#endif
