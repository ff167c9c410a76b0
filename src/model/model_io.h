/* src/model/model_io.h — a model's configuration as checkpoint metadata, and loading a model.
 *
 * The safetensors "__metadata__" of a PaNDaS checkpoint holds every field of pn_model_config
 * under "config.<field>" (integers and %.17g doubles as strings, enums by name), plus provenance
 * written by the trainer ("pandas.version", "train.*", "data.*").  pn_model_load builds the model
 * from the metadata, then reads the tensors, so a checkpoint is self-describing.
 */
#ifndef PN_MODEL_MODEL_IO_H
#define PN_MODEL_MODEL_IO_H

#include "nn/checkpoint.h"
#include "model/model.h"

/* Adds the config.* keys to meta. */
pn_status pn_model_config_to_meta(const pn_model_config *c, pn_ckpt_meta *meta);
/* Reads the config.* keys (every one required; unknown values fail naming the key). */
pn_status pn_model_config_from_meta(pn_model_config *c, const pn_ckpt_meta *meta,
                                    const char *path);
/* Builds *M from path's metadata and loads its tensors, the diffusion times projected onto
 * t >= 1e-8 (pn_model_clamp_diffusion_times).  meta_out (may be NULL) receives the whole
 * metadata (free with pn_ckpt_meta_free).  Errors name the file and the key or tensor. */
pn_status pn_model_load(pn_model *M, const char *path, pn_ckpt_meta *meta_out);

/* The file of a --model argument, a path or the name of a shipped model (models/README.md):
 * a string that names an existing file, contains '/' or ends in ".safetensors" is a path, used
 * as is; any other string NAME is looked up as NAME.safetensors in, in order, $PANDAS_MODELS, the
 * install share folder (PN_MODELS_DIR, default /usr/local/share/pandas/models) and the source
 * tree's models/ (PN_SOURCE_DIR/models, set by the Makefile), the first that exists.  Writes the
 * path into buf (size n).  Errors: PN_ERR_IO naming every folder searched, PN_ERR_INVALID when
 * the path does not fit.  pn_model_load resolves its path through this function, so every
 * command that takes --model accepts a name. */
pn_status pn_model_resolve(const char *name_or_path, char *buf, size_t n);
/* Writes M's tensors and meta (which should include the config keys) atomically. */
pn_status pn_model_save(const pn_model *M, const char *path, const pn_ckpt_meta *meta);

#endif
