/* src/geom/operators_impl.h — private to src/geom/operators*.c: the stages shared by build and
 * load. Shape legend as operators.h. */
#ifndef PN_GEOM_OPERATORS_IMPL_H
#define PN_GEOM_OPERATORS_IMPL_H

#include "geom/operators.h"

/* Fills the parts never stored in the cache — face areas, face normals, face bases, Poisson (G,
 * factor) and the degenerate/isolated/component counts — in an op whose opts, nv, nf are set.
 * On failure op is left partly filled (the caller frees it). */
pn_status pn_operators_build_uncached_(pn_operators *op, const pn_mesh *m);

#endif
