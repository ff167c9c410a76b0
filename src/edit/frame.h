/* src/edit/frame.h — the parent frame of a masked edit (docs/model.md "Partial edits: the parent
 * frame"; not in the paper).
 *
 * The decoder's Jacobians are world-frame: in a full pose, an arm's faces carry the arm's own
 * rotation composed with the rotation of everything above it in the body (spine, clavicle).  A
 * partial edit that gives only the arm the pose's code keeps that inherited rotation while the
 * torso stays at rest, so the Poisson solve receives an arm rotated against its own shoulder and
 * folds it.  The parent frame removes the inherited part: for each connected part c of a mask,
 *   R_F,c = the rotation of c's surroundings (its "band") in a full deformation by the part's code,
 *   R_A,c = the rotation of the same band in the field being decoded (where it is not masked),
 *   J_t  <- (R_A,c R_F,c^T)^(m_t) J_t   for every face t of c
 * (the power scales the rotation angle, for soft masks).  The unmasked faces are not touched, so
 * what stays outside the mask is unchanged.  When R_A,c and R_F,c come out identical (the same band
 * Jacobians, e.g. alpha = 0), part c is left exactly as it is.
 *
 * Band of a part: the faces with mask value <= PN_FRAME_MASK_MIN at face rings
 * PN_FRAME_BAND_NEAR..PN_FRAME_BAND_FAR around the part (ring 1 = unmasked faces sharing a vertex with the part; ring k those sharing a
 * vertex with ring k-1).  Ring 1 is skipped because skinning blends it with the part itself.
 * Band rotation: the rotation of the polar decomposition of sum_t area_t J_t over the band, then
 * PN_FRAME_BAND_ITERS times again over the fraction PN_FRAME_BAND_KEEP of band faces whose own
 * rotation is closest to it (a neighbouring part inside the band, e.g. the next finger, is left
 * out).  A part without band faces (a mask covering a whole component) keeps the world frame.
 *
 * Shapes: nv, nf of the source X; J nf x 9 doubles row-major (rows = output coordinates, as
 * model.h); m nf doubles in [0, 1].  Ownership: pn_frame_parts owns its arrays (pn_frame_parts_free,
 * idempotent, accepts a zeroed struct).
 */
#ifndef PN_EDIT_FRAME_H
#define PN_EDIT_FRAME_H

#include "mesh/mesh.h"

#define PN_FRAME_BAND_NEAR  2
#define PN_FRAME_BAND_FAR   8
#define PN_FRAME_BAND_KEEP  0.3
#define PN_FRAME_BAND_ITERS 4
#define PN_FRAME_MASK_MIN   0.01   /* mask values up to this are "unmasked" here: a soft mask's
                                    * heat-diffused tail (> 0 on the whole mesh) leaves a band */

typedef enum pn_edit_frame {
    PN_EDIT_FRAME_PARENT = 0,   /* default: masked parts follow their surroundings */
    PN_EDIT_FRAME_WORLD  = 1    /* the paper's: each face keeps the Jacobian its code decodes to */
} pn_edit_frame;

/* The connected parts of a mask and the band of each. */
typedef struct pn_frame_parts {
    int  n;          /* parts */
    int  nf;         /* faces of the mesh */
    int *part;       /* nf: the part of face t, -1 where m_t <= PN_FRAME_MASK_MIN */
    int *band_at;    /* n + 1: part c's band is band[band_at[c] .. band_at[c + 1]) */
    int *band;       /* face indices, ascending within a part */
} pn_frame_parts;

/* The parts of mask m on X (faces with m_t > PN_FRAME_MASK_MIN, connected through shared
 * vertices) and their bands, which use only faces with taken_t <= PN_FRAME_MASK_MIN (taken NULL =
 * m; a mix passes the sum of its masks, so that a band never lies in another mask).  Errors:
 * PN_ERR_NOMEM. */
pn_status pn_frame_parts_build(const pn_mesh *X, const double *m, const double *taken,
                               pn_frame_parts *p);
void pn_frame_parts_free(pn_frame_parts *p);

/* R (3x3 row-major, written) = the band rotation of the faces band[0..n) of J with face areas
 * `area` (nf), as the header says; the identity when n == 0.  Errors: as pn_frame_apply_parent. */
pn_status pn_frame_band_rotation(const double *J, const double *area, const int *band, int n,
                                 double R[9]);

/* J_t <- Q_c^(m_t) J_t on every face of part c, Q_c = R_A,c R_F,c^T, with R_A,c the band
 * rotation of J itself and R_F,c that of J_full (the Jacobians of a full deformation by the part's
 * code; only its band faces are read).  area: nf face areas of X.  Errors: PN_ERR_NUMERIC (a
 * non-finite Jacobian in a band), PN_ERR_NOMEM; J is unchanged then. */
pn_status pn_frame_apply_parent(const pn_frame_parts *p, const double *m, const double *J_full,
                                const double *area, double *J);

#endif
