/* src/api/api_render.c — figures (include/pandas.h) over render/render.h. */
#include "api/api.h"
#include "render/render.h"

void pandas_render_options_default(pandas_render_options *o) {
    if (!o) return;
    pn_render_opts r;
    pn_render_results_opts(&r);
    o->width = r.width;
    o->height = r.height;
    o->azimuth_deg = r.azimuth_deg;
    o->elevation_deg = r.elevation_deg;
    o->up_axis = r.up_axis;
}

/* The internal options of public ones (NULL = defaults); fails for out-of-range values. */
static pn_status render_opts(const pandas_render_options *o, pn_render_opts *r) {
    pn_render_results_opts(r);
    if (!o) return PN_OK;
    if (o->width < 16 || o->width > 8192 || o->height < 16 || o->height > 8192)
        return PN_FAIL(PN_ERR_INVALID, "pandas_render: panel of %d x %d pixels (16..8192 each)",
                       o->width, o->height);
    if (o->up_axis < 0 || o->up_axis > 2)
        return PN_FAIL(PN_ERR_INVALID, "pandas_render: up axis %d (0 x, 1 y, 2 z)", o->up_axis);
    r->width = o->width;
    r->height = o->height;
    r->azimuth_deg = o->azimuth_deg;
    r->elevation_deg = o->elevation_deg;
    r->up_axis = o->up_axis;
    return PN_OK;
}

pandas_status pandas_render_results(const char *path, const pandas_source *S, int n,
                                    const double *V, const char *const *captions,
                                    const double *mask, const pandas_render_options *o) {
    API_NEED(path, "pandas_render_results");
    API_NEED(S, "pandas_render_results");
    if (n > 0) API_NEED(V, "pandas_render_results");
    if (n < 0) return api_status(PN_FAIL(PN_ERR_INVALID, "pandas_render_results: n = %d", n));
    pn_render_opts r;
    pn_status s = render_opts(o, &r);
    if (s != PN_OK) return api_status(s);
    const double **Vs = pn_malloc_array((size_t)n + 1, sizeof *Vs);
    if (!Vs) return PANDAS_ERR_NOMEM;
    for (int i = 0; i < n; i++) Vs[i] = V + 3L * S->X.nv * i;
    s = pn_render_results(path, &S->X, Vs, n, captions, mask, &r);
    pn_free(Vs);
    return api_status(s);
}

pandas_status pandas_render_meshes(const char *path, int n, const pandas_mesh *const *meshes,
                                   const char *const *captions, const pandas_render_options *o) {
    API_NEED(path, "pandas_render_meshes");
    API_NEED(meshes, "pandas_render_meshes");
    if (n < 1) return api_status(PN_FAIL(PN_ERR_INVALID, "pandas_render_meshes: n = %d", n));
    for (int i = 0; i < n; i++)
        if (!meshes[i])
            return api_status(PN_FAIL(PN_ERR_INVALID, "pandas_render_meshes: mesh %d is NULL", i));
    pn_render_opts r;
    pn_status s = render_opts(o, &r);
    if (s != PN_OK) return api_status(s);
    pn_render_item *items = pn_calloc((size_t)n, sizeof *items);
    if (!items) return PANDAS_ERR_NOMEM;
    for (int i = 0; i < n; i++) {
        items[i].mesh = &meshes[i]->m;
        items[i].caption = captions ? captions[i] : NULL;
    }
    s = pn_render_strip(path, items, n, &r);
    pn_free(items);
    return api_status(s);
}
