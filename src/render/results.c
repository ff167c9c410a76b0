/* src/render/results.c — the figure of an edit: the source and the meshes an edit produced on its
 * connectivity, with the face mask in colour, as a strip (PNG) or an animation (.gif). */
#include "render/render.h"

#include <string.h>

void pn_render_results_opts(pn_render_opts *o) {
    pn_render_opts_default(o);
    o->width = 260;
    o->height = 300;
}

/* Per-face colours of the mask (>= 0.5 in orange) into fc (nf x 3). */
static pn_status mask_face_colors(const double *mask, int nf, uint8_t *fc) {
    static const uint8_t orange[3] = {230, 120, 30}, grey[3] = {205, 200, 190};
    uint8_t *on = pn_malloc_array((size_t)nf, 1);
    if (!on) return PN_ERR_NOMEM;
    for (int f = 0; f < nf; f++) on[f] = mask[f] >= 0.5;
    pn_render_mask_colors(fc, on, nf, orange, grey);
    pn_free(on);
    return PN_OK;
}

static pn_status draw(const char *path, const pn_render_item *items, int n,
                      const pn_render_opts *o) {
    size_t len = strlen(path);
    return len > 4 && !strcmp(path + len - 4, ".gif") ? pn_render_gif(path, items, n, o, 25)
                                                       : pn_render_strip(path, items, n, o);
}

pn_status pn_render_results(const char *path, const pn_mesh *X, const double *const *V, int n,
                            const char *const *captions, const double *mask,
                            const pn_render_opts *opts) {
    const int np = n + 1;
    pn_render_opts o;
    if (opts) o = *opts;
    else pn_render_results_opts(&o);
    pn_mesh *meshes = pn_calloc((size_t)np, sizeof *meshes);
    pn_render_item *items = pn_calloc((size_t)np, sizeof *items);
    uint8_t *fc = mask ? pn_malloc_array((size_t)X->nf * 3, 1) : NULL;
    pn_status s = !meshes || !items || (mask && !fc) ? PN_ERR_NOMEM : PN_OK;
    if (s == PN_OK && mask) s = mask_face_colors(mask, X->nf, fc);
    for (int i = 0; s == PN_OK && i < np; i++) {
        meshes[i] = *X;   /* shallow: X's faces, the result's positions, no vertex colours */
        if (i > 0) meshes[i].V = (double *)V[i - 1];
        meshes[i].vcolor = NULL;
        items[i].mesh = &meshes[i];
        items[i].fcolor = i > 0 ? fc : NULL;
        items[i].caption = i == 0 ? "source" : captions ? captions[i - 1] : NULL;
    }
    if (s == PN_OK) s = draw(path, items, np, &o);
    pn_free(meshes);
    pn_free(items);
    pn_free(fc);
    return s;
}
