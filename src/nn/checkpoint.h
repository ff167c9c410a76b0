/* src/nn/checkpoint.h — model checkpoints as safetensors files (readable from Python).
 *
 * Layout (https://github.com/huggingface/safetensors):
 *   bytes 0..7     N, the JSON header length, unsigned 64-bit little-endian
 *   bytes 8..8+N   JSON object (written and parsed with cJSON), padded with spaces so that the
 *                  data starts at a multiple of 8:
 *                    "__metadata__": { string: string }      the model configuration
 *                    "<tensor name>": { "dtype": "F32" | "F64", "shape": [...],
 *                                       "data_offsets": [begin, end] }   (relative to the data)
 *   bytes 8+N..    the tensors' raw little-endian values, row-major, in the params' order.
 * Names are the params' names (nn/params.h), which mirror the reference PyTorch modules.
 * Files are written atomically (temporary + rename).  The float build writes F32, the double
 * build F64; reading accepts either and converts.
 */
#ifndef PN_NN_CHECKPOINT_H
#define PN_NN_CHECKPOINT_H

#include "nn/params.h"

/* A string -> string map (insertion order kept), the "__metadata__" of a file. */
typedef struct pn_ckpt_meta {
    int n, cap;
    char **key, **val; /* n each, owned */
} pn_ckpt_meta;

/* Sets key to val (replacing an existing value).  PN_ERR_NOMEM on allocation failure. */
pn_status pn_ckpt_meta_set(pn_ckpt_meta *m, const char *key, const char *val);
pn_status pn_ckpt_meta_set_int(pn_ckpt_meta *m, const char *key, long val);
/* %.17g, so that the value reads back exactly. */
pn_status pn_ckpt_meta_set_double(pn_ckpt_meta *m, const char *key, double val);
/* The value of key, or NULL. */
const char *pn_ckpt_meta_get(const pn_ckpt_meta *m, const char *key);
void pn_ckpt_meta_free(pn_ckpt_meta *m);

/* Writes every tensor of P (P->data) and meta (may be NULL) to path, atomically.
 * PN_ERR_IO (message names the path) or PN_ERR_NOMEM on failure; no file is left behind. */
pn_status pn_checkpoint_write(const char *path, const pn_params *P, const pn_ckpt_meta *meta);

/* Reads only the "__metadata__" of path into *meta (overwritten; free with pn_ckpt_meta_free),
 * e.g. to build the model before loading its tensors. */
pn_status pn_checkpoint_read_meta(const char *path, pn_ckpt_meta *meta);

/* Loads the tensors of P (laid out and allocated) from path.  Every tensor of P must be present
 * with the same shape, and the file must hold no other tensor; every key of expect (may be NULL)
 * must be in the file's metadata with the same value.  Errors (P->data unspecified afterwards):
 *   PN_ERR_IO      the file cannot be read
 *   PN_ERR_FORMAT  truncated file, malformed header, dtype other than F32/F64, offsets outside
 *                  the data, a tensor missing, unexpected or of another shape (names the tensor)
 *   PN_ERR_INVALID a configuration key that differs or is missing (names the key and values). */
pn_status pn_checkpoint_read(const char *path, pn_params *P, const pn_ckpt_meta *expect);

#endif
