/* src/cli/cmd_partial.c — `pandas partial`: a path in the feature field on the source, implemented with
 * `pandas interp` (src/cli/cmd_interp.c), which reads argv[0] to pick its defaults and help. */
#include "cli/cli.h"

int pn_cmd_partial(int argc, char **argv) { return pn_cmd_interp(argc, argv); }
