/* src/synth/skin.h — skinning weights, part labels and linear-blend skinning of an identity.
 *
 * Weights: with d_b(v) the distance of rest vertex v to bone b's primitives and d* = min_b d_b,
 * w_b = φ((d_b - d*) / δ) / Σ_c φ((d_c - d*) / δ), φ(x) = (1 - x²)² on [0, 1), 0 beyond, δ = the
 * skeleton's skin_delta scaled by the identity.  Compactly supported and continuous: a bone moves
 * only vertices within δ of being its nearest, so a single-finger pose leaves every vertex
 * farther than δ from that finger exactly in place.  Posing: v' = Σ_b w_b (A_b v + t_b) (LBS).
 * Labels: each vertex and each face centroid gets a bone class — the nearest bone, or where a bone
 * on another branch of the skeleton is within δ of the nearest distance, the lowest common
 * ancestor of those bones (palm between the fingers, pelvis between the legs).  A face takes the
 * part of its centroid's class when its three vertices' classes lie in the same part, else the
 * part of the common ancestor of the four classes.  Consequences (tested): faces of two sibling
 * parts (two fingers, two legs) never share a vertex, and a vertex moved by a bone of part P
 * touches a face of P or of P's parent part.
 * Shape legend: nv vertices, nf faces, nb bones; W nv×nb row-major.
 */
#ifndef PN_SYNTH_SKIN_H
#define PN_SYNTH_SKIN_H

#include "synth/skeleton.h"

typedef struct pn_synth_skin {
    int nv, nf, nb;
    double *W;      /* nv × nb weights, rows sum to 1 */
    int32_t *bone;  /* nf dominant bone per face */
    int32_t *label; /* nf part label per face (index into skel->parts) */
} pn_synth_skin;

/* Computes weights and labels for the rest mesh `rest` of identity id.  Fills a zeroed *s (free
 * with pn_synth_skin_free); PN_ERR_NOMEM on allocation failure (then *s is zeroed). */
pn_status pn_synth_skin_init(pn_synth_skin *s, const pn_mesh *rest, const pn_synth_identity *id);
void pn_synth_skin_free(pn_synth_skin *s);

/* Vout (nv×3, caller-allocated, may not alias rest->V) = the rest mesh posed by p. */
void pn_synth_skin_apply(double *Vout, const pn_synth_skin *s, const pn_mesh *rest,
                         const pn_synth_identity *id, const pn_synth_pose *p);

#endif
