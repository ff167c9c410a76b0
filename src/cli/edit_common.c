/* src/cli/edit_common.c — what the editing commands (interp, partial, deform, transfer, mix,
 * stats, mask) share: the mask options (--soft, --rule, --vertex-mask) and `--render FILE`, a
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

bool cli_mask_opt(int argc, char **argv, int *i, pn_mask_rule *rule, int *vertex, double *soft,
                  int *bad) {
    const char *cmd = argv[0], *v;
    if (!strcmp(argv[*i], "--vertex-mask")) { *vertex = 1; return true; }
    if (cli_opt(argc, argv, i, "--soft", &v, bad)) {
        if (!*bad && !cli_parse_double(cmd, "--soft", v, 0, 1e30, soft)) *bad = 1;
        return true;
    }
    if (cli_opt(argc, argv, i, "--rule", &v, bad)) {
        int r = *bad ? 0 : pn_mask_rule_parse(v);
        if (!*bad && r < 0) {
            cli_usage_error(cmd, "--rule: '%s' is not any, all or majority", v);
            *bad = 1;
        } else if (!*bad) *rule = (pn_mask_rule)r;
        return true;
    }
    return false;
}
