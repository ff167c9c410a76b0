/* include/pandas.h — libpandas, the public C API of PaNDaS in C.  This header is the manual.
 *
 * PaNDaS learns non-rigid deformations of triangle meshes (hands, bodies, faces) and gives
 * localized control over them: a trained model turns a neutral "source" mesh X and a pose Y into
 * a per-face feature field, and decoding a field gives a mesh with X's connectivity.  Editing is
 * building fields: a full deformation, an interpolation, a partial (masked) deformation, a mix of
 * poses part by part, a pose transferred from another identity, or the mean and principal modes
 * of a collection of poses.
 *
 * A session, in C (error checks left out; see examples/ for complete programs):
 *
 *     pandas_model *M;  pandas_mesh *X, *Y;  pandas_source *S;  pandas_field *F;
 *     pandas_model_open("hand.safetensors", &M);
 *     pandas_mesh_read("templates/s01_rest.ply", &X);
 *     pandas_mesh_read("poses/s01_fist.ply", &Y);
 *     pandas_source_new(M, X, &S);                  // operators (cached on disk) + encoding, once
 *     float *z = malloc(sizeof(float) * pandas_model_latent(M));
 *     pandas_code(S, Y, z);                         // z = Enc_D(Y) - Enc_D(X), Y any connectivity
 *     pandas_field_new(S, &F);
 *     pandas_field_partial(F, NULL, z, 0.5, mask);  // half way, only on the masked faces
 *     double *V = malloc(sizeof(double) * 3 * pandas_mesh_nv(X));
 *     pandas_decode(S, F, PANDAS_RESIDUAL, V);      // milliseconds: run it in a slider loop
 *     pandas_source_write(S, V, mask, "out.ply");
 *     pandas_field_free(F); pandas_source_free(S); pandas_mesh_free(Y); pandas_mesh_free(X);
 *     pandas_model_free(M); free(z); free(V);
 *
 * Build: `cc prog.c $(pkg-config --cflags --libs pandas)` (shared library, after `make install`);
 * statically: `cc prog.c $(pkg-config --cflags pandas) PREFIX/lib/libpandas.a
 * $(pkg-config --static --libs pandas)`.  docs/api.md is the overview; python/pandasmesh wraps
 * the same functions for numpy.
 *
 * Conventions (every function below unless its comment says otherwise):
 *   - Failure.  Every fallible function returns a pandas_status (PANDAS_OK = 0, errors < 0).  On
 *     failure pandas_last_error() holds one line naming the file, the element and what is wrong,
 *     e.g. "mesh.ply: face 12: vertex index 907 out of range [0, 800)"; output handles are set to
 *     NULL and output arrays may have been partly written.  No function prints, exits or aborts on
 *     bad data; a NULL where a handle is required is PANDAS_ERR_INVALID.
 *   - Types.  Network data (codes, fields) are float; geometry (vertices, masks, weights) double;
 *     faces and indices int32_t.  All arrays are row-major and contiguous.
 *   - Shapes.  nv = vertices, nf = triangles of the mesh named; r = pandas_model_latent(model).
 *     V is nv x 3 double; F is nf x 3 int32_t (0-based, counter-clockwise = outward); a code z is
 *     r floats; a field is nf x r floats; a face mask is nf doubles in [0, 1] (1 = edited).
 *   - Ownership.  Handles are created by a *_new / *_open / *_read function and released by the
 *     matching *_free, which accepts NULL.  Array arguments are borrowed for the duration of the
 *     call and never freed by the library; output arrays are allocated by the caller with the
 *     documented shape.  Pointers returned by accessors stay valid while their handle lives.
 *     A source borrows its model (free sources first); a field borrows its source.
 *   - Threads.  A handle may be used by one thread at a time.  Different sources may be used from
 *     different threads at once, even on one shared model (after pandas_model_open, coding and
 *     decoding only read the model).  The OpenMP and OpenBLAS thread counts are the caller's:
 *     the library sets them only through pandas_set_threads, with one scoped exception: while it
 *     computes a mesh's eigenpairs with ARPACK (a source or an operator bundle on a mesh of
 *     more than 400 vertices that is not in the cache), OpenBLAS runs one thread and gets its
 *     previous count back after (ARPACK's many small products ran up to 10x slower threaded).
 *     The count is process-wide: BLAS calls of other threads meanwhile run with one thread too
 *     (slower, still correct).
 */
#ifndef PANDAS_H
#define PANDAS_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The version: the one place it is written (the library's PN_VERSION_STRING, the Makefile's
 * soname and pandas.pc, and the Python package read it here); keep the four in agreement
 * (tests/test_api.c checks them). */
#define PANDAS_VERSION_MAJOR 0
#define PANDAS_VERSION_MINOR 1
#define PANDAS_VERSION_PATCH 0
#define PANDAS_VERSION_STRING "0.1.0"

/* The version of the library actually linked ("0.1.0"). */
const char *pandas_version(void);
/* How the linked library was built, one line: "pandas 0.1.0 (revision R); build: cc -O2;
 * vectorised loops: avx512f" -- its compile flags as the Makefile recorded them (no -march: the
 * portable baseline build; -march=native: `make native`) and the variant its multi-versioned
 * loops run on this CPU ("avx512f", "avx2", "baseline"; "native" / "single": one version).
 * Static; never NULL. */
const char *pandas_build_info(void);

/* One row of pandas_abi_layout: a member of a public struct, or (member NULL) the struct's
 * size. */
typedef struct pandas_abi_row {
    const char *type;     /* "pandas_train_options"; NULL ends the table */
    const char *member;   /* "lr"; NULL on the row that gives the struct's size */
    size_t      offset;   /* offsetof(type, member); sizeof(type) on the size row */
    size_t      size;     /* sizeof the member; 0 on the size row */
} pandas_abi_row;

/* The layout of every struct of this header (pandas_render_options, pandas_train_options,
 * pandas_train_result, pandas_eval_result) as the linked library was compiled: for each, its
 * members in declaration order, then its size; a static table ended by a row with type NULL.
 * A binding that mirrors these structs (python/pandasmesh, with ctypes) compares its own
 * offsets and sizes with it when it loads the library, so that a library and a binding of
 * different versions fail at import instead of corrupting memory.  Never NULL. */
const pandas_abi_row *pandas_abi_layout(void);

/* ==== status and errors ====================================================================== */

typedef enum pandas_status {
    PANDAS_OK          =  0,
    PANDAS_ERR_NOMEM   = -1,  /* allocation failed */
    PANDAS_ERR_IO      = -2,  /* a file could not be opened, read, written or renamed */
    PANDAS_ERR_FORMAT  = -3,  /* a file's contents are malformed */
    PANDAS_ERR_INVALID = -4,  /* an argument or data inconsistent (mismatched meshes, bad option) */
    PANDAS_ERR_NUMERIC = -5,  /* not positive definite, non-finite values, no convergence */
} pandas_status;

/* Short constant name of a status ("format error", ...).  Never NULL. */
const char *pandas_status_string(pandas_status s);
/* The message of the latest failure on the calling thread ("" if none).  Valid until the next
 * failure on that thread; copy it to keep it. */
const char *pandas_last_error(void);

/* Sets the OpenMP and OpenBLAS thread counts of the whole process to n (n <= 0: unchanged).
 * Call it once, before the work, from one thread.  The library never calls it by itself (see
 * "Threads" above for its one scoped change during an eigensolve). */
void pandas_set_threads(int n);

/* ==== meshes ================================================================================= */

typedef struct pandas_mesh pandas_mesh;

/* Reads a PLY (ASCII or binary) or OBJ file; polygons are fan-triangulated.  Every malformed
 * file is refused with a message naming the file and the element. */
pandas_status pandas_mesh_read(const char *path, pandas_mesh **out);
/* A new mesh holding copies of V (nv x 3) and F (nf x 3).  Fails (PANDAS_ERR_INVALID) for
 * nv < 1, nf < 1, a non-finite coordinate or an index outside [0, nv), naming the element. */
pandas_status pandas_mesh_new(int nv, int nf, const double *V, const int32_t *F,
                              pandas_mesh **out);
void pandas_mesh_free(pandas_mesh *m);

int pandas_mesh_nv(const pandas_mesh *m);
int pandas_mesh_nf(const pandas_mesh *m);
/* The mesh's own arrays (nv x 3 and nf x 3), read-only, valid while m lives. */
const double *pandas_mesh_vertices(const pandas_mesh *m);
const int32_t *pandas_mesh_faces(const pandas_mesh *m);
/* Replaces the vertices of m by a copy of V (nv x 3), e.g. to write a result on this
 * connectivity with pandas_mesh_write.  Fails (PANDAS_ERR_INVALID) for a non-finite value. */
pandas_status pandas_mesh_set_vertices(pandas_mesh *m, const double *V);

/* Writes m as binary PLY (path ending in .ply) or OBJ (.obj), atomically (a failure never leaves
 * a half file).  vcolor (nv x 3 RGB) may be NULL (the colours read with the mesh, if any); OBJ
 * keeps them as `v x y z r g b` (fractions in [0, 1]), which pandas_mesh_read reads back. */
pandas_status pandas_mesh_write(const pandas_mesh *m, const char *path, const uint8_t *vcolor);

/* Builds the operator bundle of m with k_eig eigenpairs (Laplacian, eigenpairs, gradients,
 * Poisson factor; seconds for large meshes) and stores it in the operator cache cache_dir (NULL
 * = the default folder $PANDAS_CACHE, else ~/.cache/pandas/ops; "" is refused here), so that
 * pandas_source_new loads it in milliseconds (`pandas prepare` for one mesh).  Targets need no
 * Poisson factor: pandas_code caches their smaller bundle itself the first time.
 * *loaded (may be NULL) is 1 when the bundle was already cached.  Errors: PANDAS_ERR_INVALID
 * (k_eig >= nv, zero area), PANDAS_ERR_NUMERIC (eigensolver), PANDAS_ERR_IO (cache folder). */
pandas_status pandas_mesh_prepare(const pandas_mesh *m, int k_eig, const char *cache_dir,
                                  int *loaded);

/* ==== models ================================================================================= */

typedef struct pandas_model pandas_model;

/* Opens a trained model: a .safetensors path written by `pandas train` / pandas_train (the
 * configuration is read from the file).  Errors name the file and the key or tensor at fault.
 * The model's operator cache is the default folder; see pandas_model_set_cache. */
pandas_status pandas_model_open(const char *path_or_name, pandas_model **out);
void pandas_model_free(pandas_model *M);

/* r, the size of a code (the model's latent width). */
int pandas_model_latent(const pandas_model *M);
/* Eigenpairs the model's operators use (the k_eig to pass to pandas_mesh_prepare). */
int pandas_model_k_eig(const pandas_model *M);
/* Operator cache used by sources and codes made with M: a folder (created when missing), NULL =
 * the default folder, "" = no cache (operators are rebuilt every time).  The string is copied.
 * Fails (PANDAS_ERR_INVALID) for a path longer than 1023 bytes. */
pandas_status pandas_model_set_cache(pandas_model *M, const char *cache_dir);

/* ==== sources: a mesh encoded once ============================================================ */

typedef struct pandas_source pandas_source;

/* Prepares X for editing with M: copies X (the caller may free it), loads or builds its operators
 * through M's cache, encodes the per-face features f = F(X) and Enc_D(X), and decodes the zero
 * field once.  The source borrows M (M must outlive it).  Errors: a mesh the model cannot use
 * (too few vertices for k_eig eigenpairs, zero area), PANDAS_ERR_NOMEM. */
pandas_status pandas_source_new(pandas_model *M, const pandas_mesh *X, pandas_source **out);
void pandas_source_free(pandas_source *S);
/* The source mesh X (owned by S): its nv, nf and faces give the shapes of results and masks. */
const pandas_mesh *pandas_source_mesh(const pandas_source *S);

/* z (r floats, written) = Enc_D(Y) - Enc_D(X): the code of pose Y relative to the source.  Y may
 * have any connectivity (its operators come through the model's cache); when it has X's vertex
 * count it is treated as registered to X (eigenvector signs aligned to X's).  Errors: Y too small
 * for the model's eigenpairs, PANDAS_ERR_NOMEM. */
pandas_status pandas_code(pandas_source *S, const pandas_mesh *Y, float *z);

/* ==== feature fields ========================================================================= */

typedef struct pandas_field pandas_field;

/* A field on S (nf x r floats, all zero: decodes to X in residual mode) with the centroid anchor.
 * The field borrows S.  Every pandas_field_* builder below overwrites the whole field and sets
 * the anchor that keeps the unedited region in place (w_v = 1 - the largest mask value of v's
 * faces, or the centroid of X when nothing is masked).  The masked builders (partial, mix,
 * transfer) also record their masks and codes for the frame of pandas_field_set_frame. */
pandas_status pandas_field_new(const pandas_source *S, pandas_field **out);
void pandas_field_free(pandas_field *F);

/* Full deformation: Z_t = z on every face (z: r). */
void pandas_field_deform(pandas_field *F, const float *z);
/* Interpolation / partial deformation: Z_t = zA + alpha m_t (zB - zA).  zA NULL = 0 (from X);
 * mask m (nf) NULL = the whole mesh (a plain interpolation). */
void pandas_field_partial(pandas_field *F, const float *zA, const float *zB, double alpha,
                          const double *mask);
/* Mix: Z_t = sum_j masks[j]_t codes[j] (n codes of r floats; a NULL mask = every face; overlaps
 * add up), anchored on the region no mask covers. */
void pandas_field_mix(pandas_field *F, int n, const float *const *codes,
                      const double *const *masks);
/* Motion transfer: the code of pose Y of another identity (its source B, made with the same
 * model) applied to F's source, alpha m_t z_B.  Errors: as pandas_code; F is unchanged then. */
pandas_status pandas_field_transfer(pandas_field *F, pandas_source *B, const pandas_mesh *Y,
                                    double alpha, const double *mask);
/* How pandas_decode treats the masked parts of the last masked builder (docs/model.md "The parent
 * frame").  PARENT (default): each connected part of a mask is turned with its surroundings, so
 * that a part posed from a full pose does not inherit the rotation of the body above it (a raised
 * arm stays on its shoulder); WORLD: the paper's, every face keeps the Jacobian its code decodes
 * to.  pandas_field_deform and an unmasked partial record no parts (both frames decode the same). */
typedef enum pandas_frame { PANDAS_FRAME_PARENT = 0, PANDAS_FRAME_WORLD = 1 } pandas_frame;
void pandas_field_set_frame(pandas_field *F, pandas_frame frame);
/* The field's codes (nf x r floats, row-major), to read or to build any field by hand.  A field
 * edited by hand keeps the masks and codes of its last builder for the parent frame: set
 * PANDAS_FRAME_WORLD (or rebuild with pandas_field_deform) when they no longer describe it. */
float *pandas_field_data(pandas_field *F);
/* Anchor weights w (nv doubles >= 0, copied; NULL = the centroid of X): the decoded mesh is
 * translated (per connected component) to minimise sum_v w_v |V_v - X_v|^2. */
void pandas_field_set_anchor(pandas_field *F, const double *w);

/* ==== decoding =============================================================================== */

typedef enum pandas_decode_mode {
    PANDAS_RESIDUAL = 0,  /* X + D(f, Z) - D(f, 0): a zero field gives X exactly (editing) */
    PANDAS_PLAIN    = 1,  /* D(f, Z): the paper's reconstruction */
} pandas_decode_mode;

/* V (nv x 3 doubles, written) = the decoded field F on its source S, anchored.  One decoder pass
 * on the faces whose code is non-zero and one Poisson solve: milliseconds.  Errors:
 * PANDAS_ERR_INVALID when F belongs to another source; PANDAS_ERR_NUMERIC for non-finite codes. */
pandas_status pandas_decode(pandas_source *S, const pandas_field *F, pandas_decode_mode mode,
                            double *V);

/* Writes V (nv x 3) on S's connectivity as binary PLY, coloured by mask (nf, may be NULL: grey)
 * as the editing commands do (orange where the mask is 1). */
pandas_status pandas_source_write(const pandas_source *S, const double *V, const double *mask,
                                  const char *path);

/* ==== statistics of codes ==================================================================== */

typedef struct pandas_stats pandas_stats;

/* Mean and principal modes (PCA) of n >= 1 codes (n x r floats) of poses of one source's
 * identity; k = min(n - 1, r) modes. */
pandas_status pandas_stats_new(int n, int r, const float *codes, pandas_stats **out);
void pandas_stats_free(pandas_stats *st);
/* Number of modes; the standard deviation of mode k (descending; NaN outside [0, modes)). */
int pandas_stats_modes(const pandas_stats *st);
double pandas_stats_sigma(const pandas_stats *st, int k);
/* z (r, written) = mean + c sigma_k u_k; k < 0 gives the mean.  PANDAS_ERR_INVALID for k >= modes. */
pandas_status pandas_stats_sample(const pandas_stats *st, int k, double c, float *z);

/* ==== masks (nf doubles in [0, 1]) ============================================================ */

typedef enum pandas_mask_rule {
    PANDAS_RULE_ANY = 0,       /* a face is selected when any of its vertices is */
    PANDAS_RULE_ALL = 1,       /* ... all three are */
    PANDAS_RULE_MAJORITY = 2,  /* ... at least two are (the editing commands' default) */
} pandas_mask_rule;

/* Reads a mask file for mesh X with the editing commands' rules (`pandas partial --mask`; exactly
 * as docs/formats.md "Face masks"), the file's type chosen by its content: .npy (per-face 0/1 or
 * weights, or face indices; shapes (n), (n, 1), (1, n)), a text index list, or a copy of X
 * painted in vertex colours (PLY/OBJ); vertex = 1 reads vertex indices or per-vertex values,
 * converted to faces by rule.  A bool or 0/1 array whose length is not the face count, an index
 * listed twice, a per-vertex array without vertex = 1 are errors naming the file and counts.  The mask must select at least one face and lie in [0, 1]; soft > 0 softens it
 * across its border over that width (mesh units, heat diffusion; --soft).  m: nf, written. */
pandas_status pandas_mask_read(const pandas_mesh *X, const char *path, int vertex,
                               pandas_mask_rule rule, double soft, double *m);
/* m (nf) = 1 on the n listed faces, 0 elsewhere.  PANDAS_ERR_INVALID for an index outside
 * [0, nf), naming it. */
pandas_status pandas_mask_from_faces(const pandas_mesh *X, int n, const int32_t *faces, double *m);
/* m (nf) from the n listed vertices by rule.  PANDAS_ERR_INVALID for an index outside [0, nv). */
pandas_status pandas_mask_from_vertices(const pandas_mesh *X, int n, const int32_t *vertices,
                                        pandas_mask_rule rule, double *m);
/* m (nf) from the vertices within radius of center[3] (Euclidean), by rule. */
pandas_status pandas_mask_sphere(const pandas_mesh *X, const double center[3], double radius,
                                 pandas_mask_rule rule, double *m);
/* out (nf; may alias m) = m softened across its border over width > 0 (mesh units). */
pandas_status pandas_mask_soften(const pandas_mesh *X, const double *m, double width, double *out);
/* Number of faces with m >= 0.5. */
int pandas_mask_count(const pandas_mesh *X, const double *m);
/* Writes m as .npy (binary masks as an int64 list of face indices, others as float64 per face),
 * the files `pandas mask` writes and pandas_mask_read reads. */
pandas_status pandas_mask_write(const pandas_mesh *X, const double *m, const char *path);

/* ==== figures ================================================================================ */

typedef struct pandas_render_options {
    int    width, height;    /* pixels per panel (260 x 300) */
    double azimuth_deg;      /* camera around the up axis (0) */
    double elevation_deg;    /* above the horizon (10) */
    int    up_axis;          /* 0 x, 1 y, 2 z (1) */
} pandas_render_options;

void pandas_render_options_default(pandas_render_options *o);

/* A strip of the source and n results on its connectivity (V: n x nv x 3 doubles, contiguous)
 * with captions (n strings, or NULL) and the face mask (nf, or NULL) in orange on every result,
 * one camera for all panels: the figure of `pandas partial --render`.  A path ending in .gif
 * writes an animation instead of a PNG.  o NULL = defaults.  Same input, same bytes. */
pandas_status pandas_render_results(const char *path, const pandas_source *S, int n,
                                    const double *V, const char *const *captions,
                                    const double *mask, const pandas_render_options *o);
/* A row of n meshes (any connectivity) with captions (or NULL), one camera, as PNG. */
pandas_status pandas_render_meshes(const char *path, int n, const pandas_mesh *const *meshes,
                                   const char *const *captions, const pandas_render_options *o);

/* ==== training and evaluation ================================================================= */

typedef struct pandas_train_options {
    const char *data_dir;      /* dataset folder (`pandas synth`, `pandas import`); required */
    const char *out;           /* model path, *.safetensors; required.  Also writes OUT.state,
                                  the .best.safetensors model and the .log.jsonl of `pandas train` */
    long   epochs;             /* stop after this many epochs (100, as `pandas train`; 0 = none) */
    long   steps;              /* stop after this many steps (0 = no limit) */
    double lr;                 /* learning rate (1e-4) */
    int    batch;              /* targets per step (1) */
    uint64_t seed;             /* initialisation, order and dropout (0) */
    int    resume;             /* continue from OUT.state (0) */
    int    reference_code;     /* 1: the public code's configuration (xyz input, mean
                                  aggregation, per-coordinate MSE, AdamW) (0: the paper's) */
    int    width;              /* DiffusionNet width (128) */
    int    n_block;            /* DiffusionNet blocks (4) */
    int    k_eig;              /* eigenpairs (64) */
    int    latent;             /* r, the code size (64) */
    int    dec_width;          /* decoder width (128) */
    int    dec_layers;         /* decoder hidden layers (4) */
    const char *cache_dir;     /* operator cache (NULL = default, "" = none) */
} pandas_train_options;

/* Fills *o with the defaults in parentheses (data_dir, out and cache_dir NULL). */
void pandas_train_options_default(pandas_train_options *o);

typedef struct pandas_train_result {
    long   steps, epochs;            /* totals (resumed runs included) */
    double seconds;                  /* wall time of this run */
    double first_loss, last_loss;    /* mean training loss of the first / last epoch run */
    double best_val_mse;             /* lowest validation per-vertex MSE (NaN if none) */
} pandas_train_result;

/* Trains (or resumes) a model as `pandas train --recipe paper` does with these options (the
 * paper's constant learning rate, no clipping; the CLI's default recipe adds warm-up, cosine
 * decay and clipping, docs/model.md "Training recipe"), with progress on stderr unless
 * PANDAS_QUIET=1.  r may be NULL.  Errors name the file, subject or option at fault. */
pandas_status pandas_train(const pandas_train_options *o, pandas_train_result *r);

typedef enum pandas_split {
    PANDAS_SPLIT_TEST = 0, PANDAS_SPLIT_TRAIN = 1, PANDAS_SPLIT_VAL = 2, PANDAS_SPLIT_ALL = 3,
} pandas_split;

typedef struct pandas_eval_result {
    int    n;                        /* targets evaluated (0: the split or pattern chose none) */
    double mse_vertex, mse_coord;    /* means over the targets, centred shapes */
    double identity_mse_vertex, identity_mse_coord;   /* the y^ = X baseline */
    double hausdorff, chamfer;
} pandas_eval_result;

/* Reconstructs every target of the split of data_dir (poses: fnmatch pattern on pose names, NULL
 * = all) from its subject's template, as `pandas eval` does, with M's operator cache. */
pandas_status pandas_evaluate(pandas_model *M, const char *data_dir, pandas_split split,
                              const char *poses, pandas_eval_result *r);

#ifdef __cplusplus
}
#endif
#endif /* PANDAS_H */
