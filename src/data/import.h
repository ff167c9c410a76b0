/* src/data/import.h — importers for the published layouts (COMA, DFAUST, flat/MANO-style), and
 * the writer of the reference layout + manifest.
 *
 * Every importer has two uses: `*_open` builds a pn_dataset whose items point into the source in
 * place (files under SRC, or frames of the HDF5 registrations), which pn_dataset_item_read and
 * the loader read directly; pn_dataset_export then writes any dataset as the reference layout
 * (DIR/templates/<item name>.ply, DIR/poses/<item name>.ply, binary PLY) + DIR/dataset.json.
 * Generated names keep the subject-key rule: "<subject>_<rest>" where neither part of the source
 * names may bring a '_' into <rest>'s subject part ('_' inside COMA/DFAUST names become '-').
 *
 * Shape legend: nv, nf per mesh; HDF5 registrations nv x 3 x frames (float), faces nf x 3 (int).
 */
#ifndef PN_DATA_IMPORT_H
#define PN_DATA_IMPORT_H

#include "data/dataset.h"

/* ---- shared by the importers ------------------------------------------------------------ */

/* Starts a ground-truth sequence named "<subject id>-<part>" (part: already free of '_') of nk
 * frames for subject si of d: grows d->sequences by one and the subject's targets array by room
 * for nk more items (not counted: the importer fills and counts them), and returns the new
 * sequence in *q (frames allocated, n_frames 0).  Errors: PN_ERR_NOMEM (d stays consistent). */
pn_status pn_dataset_sequence_begin(pn_dataset *d, int si, const char *part, int nk,
                                    pn_dataset_sequence **q);
/* Appends frame j = q->n_frames of nk: file (copied), t = j / (nk - 1) (0 when nk = 1), target
 * index `target` of the subject.  Errors: PN_ERR_NOMEM. */
pn_status pn_dataset_sequence_add_frame(pn_dataset_sequence *q, int nk, const char *file,
                                        int target);

/* ---- COMA: SRC/<subject>/<expression>/<frame>.ply --------------------------------------- */

typedef struct pn_import_coma_options {
    /* Neutral mesh of every subject: "EXPRESSION" (its first frame) or "EXPRESSION/FRAME" (the
     * frame file's stem); NULL = the first frame of the subject's first expression (sorted). */
    const char *neutral;
    int    every;         /* keep every k-th frame of each expression (0 or 1 = every frame) */
    int    max_frames;    /* then at most this many per expression, evenly spaced (0 = no cap) */
    /* Drop connected components with fewer vertices than this fraction of the largest (0 = keep
     * everything; the paper removed COMA's eyeballs, 0.05 does that).  The re-indexing is
     * computed on the first subject's neutral mesh and applied to every mesh. */
    double min_component_fraction;
} pn_import_coma_options;

/* Builds *d from a COMA-layout folder.  Subject ids and expression names have '_' replaced by
 * '-'; item names are "<subject>_<expression>-<frame stem>"; one sequence per (subject,
 * expression) with t = k / (n - 1) over the kept frames (time, not amount of deformation).
 * Errors name the folder or file (no subjects, an expression without frames, a neutral that does
 * not exist).  On failure *d is zeroed. */
pn_status pn_import_coma_open(pn_dataset *d, const char *src, const pn_import_coma_options *o);

/* ---- DFAUST: registrations_m.hdf5 / registrations_f.hdf5 -------------------------------- */

typedef struct pn_import_dfaust_options {
    int first;            /* consider frames [0, first) of each sequence (0 = all); paper: 100 */
    int frames;           /* keep this many of those, frame k * n / frames (0 = all); paper: 20 */
    /* Neutral of every subject: "SEQUENCE" (its frame 0) or "SEQUENCE:FRAME" (sequence names as
     * in the file, e.g. "chicken_wings:10"); NULL = frame 0 of the subject's first sequence. */
    const char *neutral;
} pn_import_dfaust_options;

/* Defaults of the paper: first 100, 20 frames, neutral NULL. */
void pn_import_dfaust_options_default(pn_import_dfaust_options *o);

/* Builds *d from SRC, an HDF5 file or a folder holding registrations_m.hdf5 and/or
 * registrations_f.hdf5: every dataset "<subject>_<sequence>" of shape nv x 3 x frames (any float
 * type) is a sequence of subject <subject>; the dataset "faces" (nf x 3 integers) gives the
 * connectivity.  Items are read in place (h5_dataset/h5_frame) and named
 * "<subject>_<sequence>-f<frame, 4 digits>"; one manifest sequence per HDF5 dataset with
 * t = k / (n - 1).  Errors name the file and dataset: a dataset of the wrong shape ("...: shape
 * 6890 x 4 x 120, expected vertices x 3 x frames"), vertex counts that disagree with the faces,
 * no "faces", a neutral that does not exist.  On failure *d is zeroed. */
pn_status pn_import_dfaust_open(pn_dataset *d, const char *src, const pn_import_dfaust_options *o);

/* Reads frame `frame` of HDF5 dataset `dataset` (nv x 3 x frames) and the file's "faces" into
 * *m (zeroed on failure). */
pn_status pn_dfaust_frame_read(pn_mesh *m, const char *h5path, const char *dataset, int frame);

/* ---- export ------------------------------------------------------------------------------- */

/* Writes d as the reference layout under out (created): every template to
 * out/templates/<name>.ply, every target to out/poses/<name>.ply (binary PLY, the remap
 * applied), labels/masks .npy copied beside them under the same relative paths, sequences
 * re-pointed to the new files, and out/dataset.json.  Every target is checked against its
 * template while writing (fails naming the file when not registered).  progress: optional label
 * of a progress bar (NULL = none).  Fails naming the file; files already written stay. */
pn_status pn_dataset_export(const pn_dataset *d, const char *out, const char *progress);

/* pn_dataset_export with options: align = PN_EXPORT_ALIGN_PROCRUSTES turns and moves every target
 * rigidly onto its template before it is written (rotation + translation, no scale, the least
 * squares fit over the vertices with a proper rotation: linalg/procrustes.h; the paper's MANO
 * alignment); templates, labels and masks are written as they are.  On return (PN_OK or not)
 * n_aligned, max_angle_deg and max_shift give the targets aligned, the largest rotation angle
 * (degrees) and the largest translation (mesh units) applied.  o NULL = defaults. */
typedef enum pn_export_align { PN_EXPORT_ALIGN_NONE = 0, PN_EXPORT_ALIGN_PROCRUSTES = 1 } pn_export_align;
typedef struct pn_export_options {
    const char     *progress;      /* label of a progress bar (NULL = none) */
    pn_export_align align;
    int             n_aligned;     /* out */
    double          max_angle_deg, max_shift;   /* out */
} pn_export_options;
pn_status pn_dataset_export_with(const pn_dataset *d, const char *out, pn_export_options *o);

/* ---- helpers shared by the data module ---------------------------------------------------- */

/* buf = a "/" b (b alone when a is NULL/"" or b is absolute); PN_ERR_INVALID when too long. */
pn_status pn_path_join(char *buf, size_t n, const char *a, const char *b);
int pn_is_dir(const char *path);
/* Sorted entries of dir: sub-folders (want_dirs) or mesh files (*.ply / *.obj); names starting
 * with '.' skipped.  Free with pn_name_list_free. */
pn_status pn_list_dir(const char *dir, int want_dirs, char ***names, int *n);
void pn_name_list_free(char **names, int n);
/* out = in with vertex i moved to remap[i] (dropped when -1) and faces touching a dropped vertex
 * dropped.  remap has in->nv entries; kept targets are 0..k-1.  out allocated (pn_mesh_free). */
pn_status pn_mesh_remap_apply(pn_mesh *out, const pn_mesh *in, const int *remap);
/* remap (nv entries, caller-allocated) that keeps the vertices of the components with at least
 * fraction x (vertex count of the largest component) vertices, in their original order;
 * vertices used by no face are dropped.  *n_kept, *n_dropped_components receive counts. */
pn_status pn_mesh_component_remap(const pn_mesh *m, double fraction, int *remap, int *n_kept,
                                  int *n_dropped_components);

#endif
