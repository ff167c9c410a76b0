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
    return pn_render_results(path, X, V, n, captions, mask, NULL) == PN_OK ? 0 : cli_fail();
}
