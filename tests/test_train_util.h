/* tests/test_train_util.h — helpers of the training tests (tests/test_train*.c). */
#ifndef PN_TEST_TRAIN_UTIL_H
#define PN_TEST_TRAIN_UTIL_H

#include "test_util.h"
#include "train/train.h"

/* Writes a small registered set into dir: templates/s1_rest.ply, s2_rest.ply (ellipsoids) and
 * six bent poses of each under poses/; false when a mesh cannot be made (writes are checked). */
bool write_set(pn_test_ctx *t, const char *dir);
/* cache, a, b (1700 bytes each) = a cache folder and two model paths in the test's folder. */
void cache_and_model_paths(pn_test_ctx *t, char cache[1700], char a[1700], char b[1700]);
/* *o = the paper's options with a small model on dir (train s1, s2; no validation). */
void small_options(pn_train_options *o, const char *dir, const char *out, const char *cache);

#endif
