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
/* Builds *M from path's metadata and loads its tensors.  meta_out (may be NULL) receives the whole
 * metadata (free with pn_ckpt_meta_free).  Errors name the file and the key or tensor. */
pn_status pn_model_load(pn_model *M, const char *path, pn_ckpt_meta *meta_out);
/* Writes M's tensors and meta (which should include the config keys) atomically. */
pn_status pn_model_save(const pn_model *M, const char *path, const pn_ckpt_meta *meta);

#endif
