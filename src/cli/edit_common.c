/* src/cli/edit_common.c — what the editing commands (interp, partial, deform, transfer, mix,
 * stats, mask) share: `--render FILE`, a
 * strip of the source and the meshes a command wrote with the mask in colour and one camera for
 * all panels (src/render/render.h), or an animation when FILE ends in .gif. */
#include "cli/cli.h"
#include "edit/mask.h"
#include "render/render.h"

#include <string.h>

int cli_render_results(const char *path, const pn_mesh *X, const double *const *V, int n,
                       const char *const *captions, const double *mask) {
    const int nf = X->nf, np = n + 1;
    pn_mesh *meshes = pn_calloc((size_t)np, sizeof *meshes);
    pn_render_item *items = pn_calloc((size_t)np, sizeof *items);
    uint8_t *fc = mask ? pn_malloc_array((size_t)nf * 3, 1) : NULL, *on = NULL;
    int rc = 0;
    if (!meshes || !items || (mask && !fc)) { rc = cli_fail(); goto done; }
    if (mask) {
        on = pn_malloc_array((size_t)nf, 1);
        if (!on) { rc = cli_fail(); goto done; }
        for (int f = 0; f < nf; f++) on[f] = mask[f] >= 0.5;
        static const uint8_t orange[3] = {230, 120, 30}, grey[3] = {205, 200, 190};
        pn_render_mask_colors(fc, on, nf, orange, grey);
    }
    for (int i = 0; i < np; i++) {
        if (pn_mesh_copy(&meshes[i], X) != PN_OK) { rc = cli_fail(); goto done; }
        if (i > 0) memcpy(meshes[i].V, V[i - 1], sizeof(double) * 3 * (size_t)X->nv);
        pn_free(meshes[i].vcolor);   /* the mask is drawn per face */
        meshes[i].vcolor = NULL;
        items[i].mesh = &meshes[i];
        items[i].fcolor = i > 0 ? fc : NULL;
        items[i].caption = i == 0 ? "source" : captions ? captions[i - 1] : NULL;
    }
    pn_render_opts o;
    pn_render_opts_default(&o);
    o.width = 260;
    o.height = 300;
    size_t len = strlen(path);
    pn_status s = len > 4 && !strcmp(path + len - 4, ".gif")
                      ? pn_render_gif(path, items, np, &o, 25)
                      : pn_render_strip(path, items, np, &o);
    if (s != PN_OK) rc = cli_fail();
done:
    for (int i = 0; meshes && i < np; i++) pn_mesh_free(&meshes[i]);
    pn_free(meshes);
    pn_free(items);
    pn_free(fc);
    pn_free(on);
    return rc;
}
