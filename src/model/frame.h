/* src/model/frame.h — the frame a model was trained in, recorded in its checkpoint, and the
 * check of an input mesh against it (issue 27: a hand in millimetres, a Z-up hand or a body on
 * the hand model are refused with the reason instead of decoded into nonsense).
 *
 * Metadata keys (docs/formats.md "Model frame"), written by `pandas train` from the training
 * templates: frame.units ("m"), frame.up ("y"), frame.diagonal (median bounding-box diagonal,
 * model units), frame.edge (median over templates of the median edge length), frame.extent
 * ("ex,ey,ez": median per-axis bounding-box extents over the diagonal), frame.vertices,
 * frame.faces, frame.face_hash (16 hex digits, FNV-1a of the face list; vertices/faces/hash 0
 * when the templates differ in topology) and data.name.  A checkpoint without frame.diagonal
 * (older ones) has known = 0: no check is made.
 */
#ifndef PN_MODEL_FRAME_H
#define PN_MODEL_FRAME_H

#include "core/pn.h"
#include "mesh/mesh.h"
#include "nn/checkpoint.h"

#include <stdint.h>

typedef struct pn_model_frame {
    int      known;       /* 0: no frame recorded (older checkpoint): checks are skipped */
    double   diagonal;    /* median bounding-box diagonal of the training templates */
    double   edge;        /* median of their median edge lengths */
    double   extent[3];   /* median per-axis extents / diagonal */
    char     units[8];    /* "m" */
    char     up;          /* 'y' */
    int      nv, nf;      /* the templates' topology (0 when they differ) */
    uint64_t face_hash;
    char     data[128];   /* the data set's name */
} pn_model_frame;

/* How an input given on the command line relates to the model's frame: scale multiplies its
 * coordinates into the model's units (--units mm on a metre model: 0.001), up_z: it is Z up
 * (converted to the model's Y up: (x, y, z) -> (x, z, -y)); force: report nothing. */
typedef struct pn_frame_opts { double scale; int up_z, force; } pn_frame_opts;
#define PN_FRAME_OPTS_DEFAULT {1.0, 0, 0}

/* FNV-1a 64 of the face list (3 nf int32 little-endian values). */
uint64_t pn_mesh_face_hash(const pn_mesh *m);

/* The frame of n template meshes (medians; topology when all share it), data set name data
 * (may be NULL), units "m" and up 'y' (the data sets' convention). */
pn_status pn_model_frame_of_meshes(const pn_mesh *const *T, int n, const char *data,
                                   pn_model_frame *f);
pn_status pn_model_frame_to_meta(const pn_model_frame *f, pn_ckpt_meta *meta);
/* Reads the frame.* keys; known = 0 when absent.  Malformed values fail naming the key. */
pn_status pn_model_frame_from_meta(const pn_ckpt_meta *meta, const char *path, pn_model_frame *f);

/* Converts m's vertices in place from the input's frame into the model's (o; NULL = none),
 * and V (nv x 3) back from the model's frame into the input's. */
void pn_frame_to_model(pn_mesh *m, const pn_frame_opts *o);
void pn_frame_to_input(double *V, int nv, const pn_frame_opts *o);

/* Checks mesh m (already converted) read from path against f: a bounding-box diagonal more
 * than 3x off the model's (PN_ERR_INVALID: "... looks to be in mm; give units mm", or
 * "another kind of shape" when no unit explains it), and, when source, per-axis proportions
 * that match the model's with Y and Z swapped ("looks Z up; give up z").  The parameters are
 * PN_PARAM-marked (the command line prints --units, --up, --force).  PN_OK when f is unknown or
 * o->force. */
pn_status pn_model_frame_check(const pn_model_frame *f, const pn_mesh *m, const char *path,
                               const pn_frame_opts *o, int source);

#endif
