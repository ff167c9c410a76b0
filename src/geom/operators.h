/* src/geom/operators.h — the per-mesh operator bundle and its on-disk cache.
 *
 * Everything the model needs from one mesh, built once (docs/design.md §2, §5; docs/design.md D1, D4, D8),
 * all in double precision:
 *   face areas, face normals, vertex normals, tangent frames        (geom/frames.h)
 *   cotan Laplacian L (PSD weak form) and lumped mass               (geom/cotan.h)
 *   K smallest eigenpairs of L phi = lambda M phi                   (linalg/eigs.h)
 *   tangent gradients gradX, gradY                                  (geom/tangent_grad.h)
 *   face gradient G, local bases, Poisson factor, solve + adjoint  (geom/face_grad.h, poisson.h)
 * Shape legend: nv vertices, nf faces, K eigenpairs.  Row-major everywhere:
 *   evecs nv x K (row i = vertex i), frames nv x 9 (rows bX, bY, n), normals nv x 3 / nf x 3,
 *   basis nf x 9 (rows b1, b2, b3 of the face's local basis).
 *
 * Cache.  pn_operators_load_or_build looks for <dir>/<key>.pnops, where the 64-bit key hashes
 * the vertex bytes (nv x 3 doubles), the face bytes (nf x 3 int32), every option below and the
 * format version.  A file is trusted only when its magic, version, key, sizes, options and
 * payload checksum all match (docs/formats.md); otherwise — missing, truncated, corrupt,
 * stale — the bundle is rebuilt and the file rewritten atomically (temporary name + rename, so
 * concurrent processes filling one cache are safe: the last complete file wins).  The file holds
 * mass, L, eigenpairs, gradX/gradY, normals and frames (the expensive or reference-defined
 * parts); face areas, G, bases and the Poisson factor are recomputed on load (milliseconds).
 * Default folder: $PANDAS_CACHE, else $XDG_CACHE_HOME/pandas/ops, else $HOME/.cache/pandas/ops.
 */
#ifndef PN_GEOM_OPERATORS_H
#define PN_GEOM_OPERATORS_H

#include "mesh/mesh.h"
#include "geom/poisson.h"
#include "linalg/eigs.h"
#include "linalg/sparse.h"

#define PN_OPERATORS_CACHE_VERSION 1u

typedef struct pn_operators_opts {
    int K;                     /* eigenpairs; default 64 (reference k_eig) */
    double mass_eps;           /* mass += mass_eps * mean(mass); default 1e-8 (DiffusionNet) */
    double grad_reg;           /* tangent-gradient regularisation (absolute); default 1e-5 */
    double sigma_rel;          /* eigen shift, see eigs.h; default 1e-8 */
    pn_eigs_method eig_method; /* default PN_EIGS_AUTO */
    int poisson;               /* build G and the Poisson factor; default 1 */
} pn_operators_opts;

void pn_operators_opts_default(pn_operators_opts *o);

/* Wall-clock seconds per stage (of the build, or of the load for cached parts) and diagnostics. */
typedef struct pn_operators_info {
    double t_frames, t_laplacian, t_eig_factor, t_eigensolve, t_gradients, t_poisson, t_cache,
        t_total;
    int from_cache;   /* 1 when eigenpairs etc. came from a cache file */
    int eig_method;   /* pn_eigs_method used (when built) */
    int eig_attempts; /* ARPACK/factorisation attempts (1 = first try) */
    double eig_sigma;
    int eig_n_op;            /* ARPACK operator applications */
    long eig_factor_nnz;     /* fill of the CHOLMOD factor of L - sigma M */
    long poisson_factor_nnz; /* fill of the Poisson factor */
    double max_residual;     /* eigenpair residual, see eigs.h (re-verified on load) */
    double max_orth_error;   /* max |Phi^T M Phi - I| (re-verified on load) */
    int n_degenerate_faces, n_isolated_vertices, n_components;
} pn_operators_info;

typedef struct pn_operators {
    int nv, nf, K;
    pn_operators_opts opts;
    uint64_t key;          /* cache key (mesh bytes + options + version) */
    uint64_t mesh_hash;    /* hash of the vertex and face bytes alone */
    double *face_area;     /* nf: A_f (0 for degenerate faces) */
    double *face_normal;   /* nf x 3: c_f / (|c_f| + 1e-6) */
    double *vertex_normal; /* nv x 3: unit */
    double *frames;        /* nv x 9: rows bX, bY, n */
    double *mass;          /* nv: lumped barycentric + eps * mean */
    pn_csr L;              /* nv x nv, PSD cotan Laplacian */
    double *evals;         /* K ascending, >= 0 */
    double *evecs;         /* nv x K row-major, M-orthonormal, sign convention of eigs.h */
    pn_csr gradX, gradY;   /* nv x nv */
    double *face_basis;    /* nf x 9: local basis rows b1, b2, b3 (for restriction / normals) */
    pn_poisson poisson;    /* G (3nf x nv), 2A_f, components, factor (when opts.poisson) */
    pn_operators_info info;
} pn_operators;

/* Builds the bundle of mesh m (borrowed during the call; not kept).  opts NULL = defaults.
 * Degenerate faces, isolated vertices and several components are handled as the headers of the
 * stages document (never NaN).  Errors: PN_ERR_INVALID (K >= nv..., zero total area),
 * PN_ERR_NUMERIC (eigensolver / factorisation), PN_ERR_NOMEM.  On failure *op is zeroed.
 * Free with pn_operators_free. */
pn_status pn_operators_init(pn_operators *op, const pn_mesh *m, const pn_operators_opts *opts);
void pn_operators_free(pn_operators *op);

/* Bytes held by the bundle: its arrays, CSR matrices and the Poisson factor (factor nnz x 12). */
size_t pn_operators_bytes(const pn_operators *op);

/* Cache key of (m, opts) — what names the cache file. */
uint64_t pn_operators_key(const pn_mesh *m, const pn_operators_opts *opts);

/* Like pn_operators_init, through the cache folder `dir` (created if missing; NULL = no cache).
 * *status_out (may be NULL) receives 1 when loaded from the cache, 0 when built (and then
 * written; a cache file that cannot be written is reported as an error).  A cache file that is
 * invalid for any reason is ignored and replaced, never trusted. */
pn_status pn_operators_load_or_build(pn_operators *op, const pn_mesh *m,
                                     const pn_operators_opts *opts, const char *dir,
                                     int *loaded_out);

/* Write / read one bundle file (path chosen by the caller).  Load checks everything listed in the
 * file comment against (m, opts) and fails with PN_ERR_FORMAT ("...: checksum mismatch",
 * "truncated", "stale: built with K = 32") without touching *op beyond zeroing it. */
pn_status pn_operators_save(const pn_operators *op, const char *path);
pn_status pn_operators_load(pn_operators *op, const pn_mesh *m, const pn_operators_opts *opts,
                            const char *path);
/* pn_operators_load on a file image held in memory (data, size bytes; path names it in
 * messages).  data is only read during the call. */
pn_status pn_operators_parse(pn_operators *op, const pn_mesh *m, const pn_operators_opts *opts,
                             const char *path, const unsigned char *data, size_t size);

/* Default cache folder (see above) into buf (size n).  Fails (PN_ERR_INVALID) when neither
 * PANDAS_CACHE, XDG_CACHE_HOME nor HOME is set, or the path does not fit. */
pn_status pn_operators_cache_dir_default(char *buf, size_t n);
/* "<dir>/<16 hex digits of key>.pnops" into buf (size n). */
pn_status pn_operators_cache_path(char *buf, size_t n, const char *dir, uint64_t key);

#endif
