/* src/synth/synth.h — synthetic articulated mesh datasets (`pandas synth`): the embedded data.
 *
 * A hand (palm, thumb and four fingers of three segments) or a body (torso, neck and head, two
 * three-segment arms and legs) is a skeleton written as data (skeleton.h).  Each identity draws
 * its proportions from the seed, gets its own surface — the smooth union of its primitives,
 * polygonised by marching tetrahedra and remeshed isotropically to about `vertices` vertices
 * (field.h, remesh.h) — and is posed by linear-blend skinning with compact distance weights
 * (skin.h).  The output is the project's dataset layout (docs/formats.md "Datasets"):
 *
 *   DIR/templates/<s>_rest.ply           rest mesh of subject s (binary PLY, float32)
 *   DIR/poses/<s>_<named>.ply            named single-part poses (index-flex, larm-raise, ...)
 *   DIR/poses/<s>_pNNN.ply               random poses
 *   DIR/poses/<s>_seqK-fNN.ply           frames of motion sequence K of s (t = NN / (frames-1))
 *   DIR/poses/<s>_pNNN-<part>only.ply    random pose NNN restricted to one part (only the joints
 *                                        of that part rotated, every other joint at rest): the
 *                                        ground truth of partial(X -> pNNN, masks/<s>_<part>)
 *   DIR/labels/<s>_parts.npy             int32 per-face part label (the dominant bone's part)
 *   DIR/masks/<s>_<part>.npy             int32 face-index list of each part
 *   DIR/remeshed/<s>_rest.ply, <s>_<pose>.ply, <s>_parts.npy
 *                                        the same identity and poses on another triangulation
 *   DIR/dataset.json                     manifest: subjects, splits by identity, sequences, parts,
 *                                        masks; "generator" holds the parameters, per-identity
 *                                        statistics, sequence endpoints and remeshed variants
 *
 * Every pose of a subject shares its template's connectivity; connectivity differs between
 * subjects.  Output bytes are a function of the configuration alone (no time, no pid, fixed
 * order; identities may be built in parallel, each from its own random stream).
 */
#ifndef PN_SYNTH_SYNTH_H
#define PN_SYNTH_SYNTH_H

#include "synth/remesh.h"
#include "synth/skeleton.h"
#include "synth/skin.h"

/* Quality the generator guarantees for every mesh it writes (it retries with a finer grid, then
 * fails): smallest angle, and smallest area relative to an equilateral triangle of side L. */
#define PN_SYNTH_MIN_ANGLE_DEG 20.0
#define PN_SYNTH_MIN_AREA_REL  0.2

typedef struct pn_synth_config {
    pn_synth_kind kind;
    int identities; /* subjects (>= 1) */
    int poses;      /* random poses per subject (named poses come in addition) */
    int sequences;  /* motion sequences in total, on subjects from the last one down */
    int frames;     /* frames per sequence (>= 2) */
    int vertices;   /* target vertex count of a template (about; ±10 %) */
    int partials;   /* random poses per subject also written restricted to one part (pose k <
                       min(partials, poses) on part k mod (parts other than the root's)) */
    int remeshed;   /* poses per subject also written on the remeshed variant (0: none;
                       the remeshed rest mesh is written whenever remeshed > 0) */
    uint64_t seed;  /* < 2^53 (it is recorded as a JSON number) */
    int progress;   /* 1: progress on stderr (core/progress.h) */
} pn_synth_config;

/* Defaults: 6 identities, 40 poses, 4 sequences of 10 frames, the skeleton's vertex count (1000
 * hand, 2000 body), 5 part-restricted poses, 3 remeshed poses, seed 1, no progress. */
void pn_synth_config_default(pn_synth_config *c, pn_synth_kind kind);

/* Surface of identity id: about target_nv vertices; variant 0 is the template triangulation,
 * variant 1 the remeshed one (another grid offset, 1.3× the vertices).  Checks the polygonised
 * surface (one component, genus 0, the expected boundary) and the result (also manifold,
 * oriented, no degenerate face, none below PN_SYNTH_MIN_ANGLE_DEG / PN_SYNTH_MIN_AREA_REL);
 * retries on a 0.8× finer grid up to 3 times, then fails with PN_ERR_NUMERIC saying what is
 * wrong.  Coordinates are rounded to float32 (the
 * precision written).  *L_out (may be NULL) gets the target edge length.  Fills a zeroed *m. */
pn_status pn_synth_surface(pn_mesh *m, const pn_synth_identity *id, int target_nv, int variant,
                           double *L_out);

/* Writes the dataset into out_dir (created with parents; existing files of the same names are
 * replaced atomically, others left alone).  Fails with PN_ERR_INVALID for a bad configuration,
 * PN_ERR_IO naming the file that could not be written, PN_ERR_NUMERIC from pn_synth_surface. */
pn_status pn_synth_generate(const pn_synth_config *c, const char *out_dir);

#endif
