/* src/edit/transplant.h — a partial edit without a model, for a pose of the same mesh
 * (docs/edit.md "Transplant"; not in the paper).
 *
 * When the user has a registered pose Y of the source X itself (same vertex count and faces),
 * its Jacobians are known exactly: J^Y_t = sum_{v in t} Y_v (grad phi_v)^T on X's faces (the
 * tangent part; geom/face_grad.h).  The transplant builds the field
 *   J_t = J^X_t + alpha m_t (J^Y_t - J^X_t)     (J^X: X's own, the identity on its tangent plane)
 * turns each masked part into its parent frame (edit/frame.h, with J_full = J^X + alpha (J^Y -
 * J^X), the full deformation), solves the Poisson system and anchors the unmasked region where
 * it was (edit.h).  So the mask moves as it moves in Y, relative to its surroundings, and
 * everything else stays: m = 0 gives X and m = 1 everywhere gives Y (at X's centroid), both to
 * round-off, and a Y that differs from X only on the masked faces' vertices comes back exactly.
 *
 * Shapes: X, Y nv x 3 vertices, nf faces (Y's faces must be X's); m nf doubles in [0, 1] (NULL =
 * everywhere); V nv x 3 written.  Borrows everything; allocates scratch per call.
 */
#ifndef PN_EDIT_TRANSPLANT_H
#define PN_EDIT_TRANSPLANT_H

#include "edit/frame.h"
#include "geom/operators.h"

/* V = the transplant of Y's motion inside mask m onto X at alpha, in frame (PN_EDIT_FRAME_PARENT
 * or _WORLD), as the header says.  op: X's operators, with their Poisson system.  Errors:
 * PN_ERR_INVALID when Y is not registered to X ("the target has 812 vertices, the source 800"; "face
 * 17 of the target is (3 9 4), of the source (3 4 9)") or op has no Poisson system,
 * PN_ERR_NUMERIC (non-finite vertices), PN_ERR_NOMEM; V is unchanged then. */
pn_status pn_edit_transplant(const pn_mesh *X, const pn_operators *op, const pn_mesh *Y,
                             const double *m, double alpha, pn_edit_frame frame, double *V);

#endif
