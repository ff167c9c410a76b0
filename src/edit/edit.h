/* src/edit/edit.h — localized control: feature-field algebra and the editing operations
 * (deform, interpolate, partial, mix, transfer, statistics) on a cached source (docs/design.md §7).
 *
 * For a source X with cached encodings f = F(X), zX = Enc_D(X) (pn_model_source), a target Y has
 * the code z = Enc_D(Y) - zX (r numbers).  A feature field is a per-face code Z (nf x r), decoded
 * by the model's per-face MLP and Poisson solve, D(f, Z).  The operations build Z:
 *   deform           Z_t = z
 *   interp / partial Z_t = zA + alpha m_t (zB - zA)     (zA = 0: from X; m = 1: unmasked)
 *   mix              Z_t = sum_j m^j_t z^j              (overlaps add up)
 *   transfer         z of identity B (its own source), decoded on identity A
 *   stats            mean / PCA of codes, decoded as z-bar + c sigma_k u_k (optionally masked)
 * Decoding modes:
 *   PN_EDIT_PLAIN     y^ = D(f, Z)                       (the paper's reconstruction)
 *   PN_EDIT_RESIDUAL  y^ = X + D(f, Z) - D(f, 0)         (a zero field returns X exactly)
 * then a translation anchor (docs/design.md D4) per connected component: t minimises
 * sum_v w_v |y^_v + t - X_v|^2 with w_v = 1 - (largest mask value of v's faces) (the unmasked
 * region stays in place), or the centroid of X when w is NULL or sums to 0 on a component.
 * D(f, 0) is decoded once at pn_edit_init and reused, so a decode costs one decoder pass + one
 * Poisson solve (what a slider or a repainted mask costs).
 *
 * Shape legend: nv, nf of the source X; r = model latent; m (mask) nf doubles in [0, 1];
 * Z nf x r pn_real row-major; V nv x 3 double row-major; codes r pn_real.
 * Ownership: pn_edit borrows the model, X and X's operators (they must outlive it) and owns its
 * encodings and buffers.  pn_edit_free accepts a zeroed struct and is idempotent.  A pn_edit is
 * not thread-safe (it owns one model workspace).
 */
#ifndef PN_EDIT_EDIT_H
#define PN_EDIT_EDIT_H

#include "edit/frame.h"
#include "model/model.h"

typedef enum pn_edit_mode { PN_EDIT_RESIDUAL = 0, PN_EDIT_PLAIN = 1 } pn_edit_mode;

/* The field of an edit: what one decode reads.  The per-face field Z, the anchor weights that keep
 * the unedited region in place, and the masked parts (each region's mask and code, and for a mix
 * the faces the masks take) that the parent frame turns (edit/frame.h).  The builders
 * pn_edit_field_deform / _partial / _mix are where these rules live: pn_edit_deform, _partial
 * and _mix (the commands, the server) and the API's pandas_field build with them, and
 * pn_edit_field_decode decodes.  Ownership: the field owns its arrays (pn_edit_field_free,
 * idempotent, accepts a zeroed struct); the builders copy the masks and codes they are given. */
typedef struct pn_edit_field {
    int      nv, nf, r;
    pn_real *Z;              /* nf x r */
    double  *w;              /* nv anchor weights, used when anchored */
    int      anchored;       /* 0: the centroid anchor (w unused) */
    int      n_parts;        /* regions of the last masked builder (0: none) */
    int      cap_parts;
    double  *part_mask;      /* cap_parts x nf: each region's mask (unused rows: unmasked) */
    pn_real *part_code;      /* cap_parts x r: each region's code */
    int     *part_has_mask;  /* cap_parts: 0 = the region is the whole mesh */
    double  *taken;          /* nf: the sum of a mix's masks (used when is_mix) */
    int      is_mix;
} pn_edit_field;

typedef struct pn_edit {
    pn_model           *M;     /* borrowed */
    const pn_mesh      *X;     /* borrowed source mesh */
    const pn_operators *op;    /* borrowed, X's operators (K >= model k_eig recommended) */
    pn_model_mesh       mm;
    pn_model_ws         ws;
    pn_model_source     src;   /* f, zX */
    double             *V0;    /* nv x 3: D(f, 0), centroid-anchored */
    pn_edit_field       field; /* what pn_edit_deform / _partial / _mix build and decode */
    double             *D;     /* nv x 3 scratch */
    double             *acc;   /* 8 x components scratch (anchor sums) */
    pn_edit_frame       frame; /* masked parts: PN_EDIT_FRAME_PARENT (default, set by init) or
                                * _WORLD (the paper's); see edit/frame.h */
    double             *area;  /* nf face areas of X */
    double             *J;     /* nf x 9 scratch: the field's Jacobians */
    double             *Jfull; /* nf x 9 scratch: a part's full-deformation Jacobians */
    pn_real            *Zb;    /* nf x r scratch: a part's code on its band */
    int                 nv, nf, r;
    double              t_encode, t_decode;  /* seconds of the last source encoding / decode */
} pn_edit;

/* Prepares X for editing: checks that the model fits it (operators belong to X, enough
 * eigenpairs), encodes f and zX and decodes D(f, 0).  Errors: PN_ERR_INVALID ("source has 800
 * vertices, its operators 778"; "operators have 16 eigenpairs, the model needs 32"), NOMEM. */
pn_status pn_edit_init(pn_edit *e, pn_model *M, const pn_mesh *X, const pn_operators *op);
void pn_edit_free(pn_edit *e);

/* z (r, written) = Enc_D(Y) - zX for a target Y of any connectivity with its operators opY.
 * When Y has X's vertex count its eigenvector signs are aligned to X's first (registered target).
 * Errors: PN_ERR_INVALID when opY does not belong to Y or has too few eigenpairs. */
pn_status pn_edit_code(pn_edit *e, const pn_mesh *Y, const pn_operators *opY, pn_real *z);
/* The same with the caller's model M (the same parameters as e->M, e.g. another pn_model_load of
 * the file) and workspace ws (zeroed before first use, freed by the caller): reads e only, so it
 * can run in another thread beside decodes on e (what `pandas serve` does while a pose encodes). */
pn_status pn_edit_code_with(const pn_edit *e, pn_model *M, pn_model_ws *ws, const pn_mesh *Y,
                            const pn_operators *opY, pn_real *z);

/* Decodes the field Z (nf x r) in mode with anchor weights w (nv, or NULL = centroid of X) into
 * V (nv x 3).  Z = 0 in residual mode gives X exactly. */
pn_status pn_edit_decode(pn_edit *e, const pn_real *Z, const double *w, pn_edit_mode mode,
                         double *V);

/* Decodes Z like pn_edit_decode, with each masked part of the n regions (mask masks[j], nf, NULL
 * = everywhere, which has no parts; code codes[j], r: what a full deformation by that region
 * would use) turned into its parent frame (edit/frame.h) when frame is PN_EDIT_FRAME_PARENT;
 * bands avoid the faces where taken (nf, NULL = masks[j]) is non-zero.  With frame WORLD, or no
 * masked part, this is pn_edit_decode exactly.  (What pn_edit_field_decode calls.) */
pn_status pn_edit_decode_parts(pn_edit *e, pn_edit_frame frame, const pn_real *Z, int n,
                               const double *const *masks, const pn_real *const *codes,
                               const double *taken, const double *w, pn_edit_mode mode,
                               double *V);

/* ---- the field of an edit (edit/field.c) --------------------------------------------------- */

/* A zero field (decodes to X in residual mode) for a source of nv vertices, nf faces and codes
 * of r, with the centroid anchor and no parts.  PN_ERR_NOMEM. */
pn_status pn_edit_field_init(pn_edit_field *f, int nv, int nf, int r);
void pn_edit_field_free(pn_edit_field *f);
/* The caller's anchor weights w (nv, copied; NULL = the centroid anchor). */
void pn_edit_field_set_anchor(pn_edit_field *f, const double *w);
/* Full deformation: Z_t = z, the centroid anchor, no parts. */
void pn_edit_field_deform(pn_edit_field *f, const pn_real *z);
/* Interpolation zA -> zB at alpha restricted by the face mask m of X (NULL = the whole mesh: no
 * parts, the centroid anchor): Z_t = zA + alpha m_t (zB - zA), anchored on the unmasked region,
 * one part (m, code zA + alpha (zB - zA)).  zA NULL = 0.  PN_ERR_NOMEM leaves the field without
 * parts (it decodes in the world frame). */
pn_status pn_edit_field_partial(pn_edit_field *f, const pn_mesh *X, const pn_real *zA,
                                const pn_real *zB, double alpha, const double *m);
/* Mix: Z_t = sum_j masks[j]_t codes[j] (a NULL mask = everywhere), anchored on the region no mask
 * covers, one part per region (its mask and code), the faces taken = the sum of the masks (the
 * parts' bands avoid them).  PN_ERR_NOMEM as pn_edit_field_partial. */
pn_status pn_edit_field_mix(pn_edit_field *f, const pn_mesh *X, int n,
                            const pn_real *const *codes, const double *const *masks);
/* Decodes f on e (the same source: nv, nf, r, else PN_ERR_INVALID) in mode, its masked parts in
 * frame (pn_edit_decode_parts), into V (nv x 3). */
pn_status pn_edit_field_decode(pn_edit *e, const pn_edit_field *f, pn_edit_frame frame,
                               pn_edit_mode mode, double *V);

/* ---- feature-field algebra (kernels; shapes as the legend) --------------------------------- */

/* Z_t = zA + alpha m_t (zB - zA) for every face t; zA NULL = 0, m NULL = 1. */
void pn_edit_field_lerp(pn_real *Z, int nf, int r, const pn_real *zA, const pn_real *zB,
                        double alpha, const double *m);
/* Z_t += c m_t z (m NULL = 1). */
void pn_edit_field_add(pn_real *Z, int nf, int r, const pn_real *z, double c, const double *m);
/* Anchor weights of a set of face masks: w_v = 1 - min(1, max over v's faces of sum_j m^j_t),
 * so w = 1 away from every mask, 0 on it.  Returns 1 when some w_v > 0, else 0 (then the anchor
 * is the centroid: pass NULL).  Vertices without faces get w = 1. */
int pn_edit_anchor_weights(const pn_mesh *X, const double *const *masks, int n_masks, double *w);

/* ---- operations (V: nv x 3 written) --------------------------------------------------------- */

/* Each builds e->field with the builder of the same name and decodes it (pn_edit_field_decode)
 * with the masked parts in e->frame. */
/* Full deformation: Z_t = z, centroid anchor. */
pn_status pn_edit_deform(pn_edit *e, const pn_real *z, pn_edit_mode mode, double *V);
/* Interpolation zA -> zB at alpha (zA NULL = from X), restricted by the face mask m (NULL = the
 * whole mesh), anchored on the unmasked region; the masked parts in e->frame (their code:
 * zA + alpha (zB - zA)). */
pn_status pn_edit_partial(pn_edit *e, const pn_real *zA, const pn_real *zB, double alpha,
                          const double *m, pn_edit_mode mode, double *V);
/* Mix: Z_t = sum_j masks[j]_t codes[j] (a NULL mask = everywhere), anchored on the region no mask
 * covers; each mask's parts in e->frame, with bands in the region no mask covers. */
pn_status pn_edit_mix(pn_edit *e, int n, const pn_real *const *codes, const double *const *masks,
                      pn_edit_mode mode, double *V);

/* ---- statistics of codes -------------------------------------------------------------------- */

typedef struct pn_edit_stats {
    int      n, r, k;    /* codes, code size, modes kept (min(n - 1, r), >= 0) */
    double  *mean;       /* r */
    double  *sigma;      /* k: standard deviations s_k / sqrt(n - 1), descending */
    double  *modes;      /* k x r: unit principal directions (rows) */
    double   total_var;  /* sum of sigma_k^2 */
} pn_edit_stats;

/* Mean and PCA (LAPACK dgesvd of the centred n x r matrix) of n codes (n x r, row-major).
 * The sign of each mode is fixed so that its largest-magnitude entry is positive.  n >= 1.
 * Free with pn_edit_stats_free. */
pn_status pn_edit_stats_compute(pn_edit_stats *st, const pn_real *codes, int n, int r);
void pn_edit_stats_free(pn_edit_stats *st);
/* z (r, written) = mean + c sigma_k u_k (k < st->k; k < 0 gives the mean). */
void pn_edit_stats_sample(const pn_edit_stats *st, int k, double c, pn_real *z);

#endif
