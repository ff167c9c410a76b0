/* src/api/api.h — the structs behind the opaque handles of include/pandas.h, shared by the files
 * of src/api (the top library layer: it includes model/, edit/, render/ and train/; nothing in
 * the library includes it).
 *
 * The API is the product build's: network data are float, so pn_real must be float here (the
 * double gradient-check build leaves src/api out, see the Makefile).
 */
#ifndef PN_API_API_H
#define PN_API_API_H

#include <pandas.h>

#include "edit/edit.h"

_Static_assert(sizeof(pn_real) == sizeof(float), "src/api needs the float network build");
_Static_assert((int)PANDAS_OK == (int)PN_OK && (int)PANDAS_ERR_NOMEM == (int)PN_ERR_NOMEM &&
               (int)PANDAS_ERR_IO == (int)PN_ERR_IO && (int)PANDAS_ERR_FORMAT == (int)PN_ERR_FORMAT &&
               (int)PANDAS_ERR_INVALID == (int)PN_ERR_INVALID &&
               (int)PANDAS_ERR_NUMERIC == (int)PN_ERR_NUMERIC,
               "pandas_status and pn_status must agree");

#define API_CACHE_MAX 1024

struct pandas_mesh {
    pn_mesh m;
};

struct pandas_model {
    pn_model M;
    int      cache_mode;             /* 0 default folder, 1 cache[] (a folder), 2 no cache */
    char     cache[API_CACHE_MAX];
};

struct pandas_source {
    pandas_model *model;             /* borrowed */
    pn_mesh       X;                 /* owned copy */
    pn_operators  op;
    pn_edit       e;                 /* borrows model->M, X, op */
    pandas_mesh   view;              /* shallow view of X returned by pandas_source_mesh */
};

struct pandas_field {
    const pandas_source *S;          /* borrowed */
    pn_edit_field f;                 /* the field and its masked-part rules (edit/edit.h) */
    int     frame;                   /* pandas_frame */
};

struct pandas_stats {
    pn_edit_stats st;
};

/* A pn_status as the public type. */
static inline pandas_status api_status(pn_status s) { return (pandas_status)s; }

/* Records "fn: what is NULL" (PANDAS_ERR_INVALID) and returns it. */
pandas_status api_null(const char *fn, const char *what);
#define API_NEED(p, fn) do { if (!(p)) return api_null((fn), #p); } while (0)

/* The model's cache folder for the operator functions: a path, or NULL for no cache. */
pn_status api_cache_dir(const pandas_model *M, char *buf, size_t n, const char **dir);

/* Operators of m for model M (K = k_eig, Poisson factor when poisson), through M's cache. */
pn_status api_operators(const pandas_model *M, const pn_mesh *m, int poisson, pn_operators *op);

#endif
