/* src/cli/cmd_synth.c — `pandas synth hand|body --out DIR ...`: write a synthetic dataset. */
#include "cli/cli.h"
#include "synth/synth.h"

#include <stdlib.h>
#include <string.h>

static const char description[] =
    "Generates a registered dataset of an articulated hand (palm, thumb and four fingers of\n"
    "three segments; open at the wrist) or body (torso, neck and head, three-segment arms and\n"
    "legs; closed), with ground truth: per-face part labels, named single-part poses, motion\n"
    "sequences with intermediate frames, and remeshed variants.  Each identity has its own\n"
    "proportions (drawn from the seed) and its own triangulation; every pose of an identity\n"
    "shares its connectivity.  The same options give byte-identical files.\n";

static const char outputs[] =
    "  (s = subject id s01, s02, ...)\n"
    "  templates/s_rest.ply       rest mesh (binary PLY, float32, metres)\n"
    "  poses/s_<pose>.ply         named poses (hand: thumb-flex index-flex middle-flex ring-flex\n"
    "                             pinky-flex index-spread; body: larm-raise rarm-raise\n"
    "                             lelbow-bend relbow-bend lknee-lift rknee-lift head-turn),\n"
    "                             random poses s_p000..., sequence frames s_seqK-fNN,\n"
    "                             part-restricted poses s_pNNN-<part>only (all registered to\n"
    "                             the template)\n"
    "  labels/s_parts.npy         int32 part label per face: index into the manifest's parts\n"
    "                             (hand: palm thumb index middle ring pinky;\n"
    "                              body: torso head larm rarm lleg rleg)\n"
    "  masks/s_<part>.npy         int32 face-index list of each part\n"
    "  remeshed/s_rest.ply, s_<pose>.ply, s_parts.npy   the remeshed variant\n"
    "  dataset.json               manifest (docs/formats.md, Datasets); \"generator\" records\n"
    "                             the parameters, sequence endpoints and remeshed variants\n"
    "  Meshes: one manifold component, outward-oriented, genus 0; no angle below the minimum\n"
    "  angle of the generator (docs/synth.md).\n";

int pn_cmd_synth(int argc, char **argv) {
    pn_synth_config c, h, b;
    const int body = argc > 1 && !strcmp(argv[1], "body");
    pn_synth_config_default(&c, body ? PN_SYNTH_BODY : PN_SYNTH_HAND);
    pn_synth_config_default(&h, PN_SYNTH_HAND);
    pn_synth_config_default(&b, PN_SYNTH_BODY);
    const char *shape = NULL, *out = NULL;
    int quiet = 0;
    long seed = (long)c.seed;
    char vdef[64];
    snprintf(vdef, sizeof vdef, "%d hand, %d body", h.vertices, b.vertices);
    const cli_option o[] = {
        {"hand|body", CLI_STR, &shape, NULL, "the shape to generate", .flags = CLI_REQ},
        {"--out", CLI_STR, &out, "DIR", "output folder (created; files of the same names are replaced)",
         .flags = CLI_REQ},
        {"--identities", CLI_INT, &c.identities, "N", "subjects; split by subject: last = test, the one\n"
         "before = val, the rest train (1: train; 2: train + test)", .lo = 1, .hi = 999},
        {"--poses", CLI_INT, &c.poses, "N", "random poses per subject, besides the named poses",
         .lo = 0, .hi = 100000},
        {"--sequences", CLI_INT, &c.sequences, "N", "motion sequences in total, placed on subjects from the\n"
         "last (test) one down; each goes from random pose p(2k) to p(2k+1)", .lo = 0, .hi = 100000},
        {"--frames", CLI_INT, &c.frames, "N", "frames per sequence; frame f has t = f/(N-1) and joint\n"
         "angles (1-t) a + t b, so the first and last frames are the endpoint poses", .lo = 2, .hi = 10000},
        {"--vertices", CLI_INT, &c.vertices, "N", "target vertices per template (about ±10%)",
         .lo = 100, .hi = 1000000, .def = vdef},
        {"--partials", CLI_INT, &c.partials, "N", "random poses per subject also written restricted to one\n"
         "part (s_pNNN-<part>only: only that part's joints rotated, the others at rest; the ground\n"
         "truth of a partial deformation)", .lo = 0, .hi = 100000},
        {"--remeshed", CLI_INT, &c.remeshed, "N", "poses per subject also written on a second triangulation\n"
         "(1.3x the vertices, another grid), in remeshed/ (0 = none)", .lo = 0, .hi = 100000},
        {"--seed", CLI_LONG, &seed, "S", "random seed, 0 <= S < 2^53", .lo = 0, .hi = 9007199254740991.0},
        {"--quiet", CLI_FLAG, &quiet, NULL, "no progress output", .set = 1},
        {0}};
    const cli_command cmd = {"synth", "synth hand|body --out DIR [options]", description, o, NULL,
        outputs,
        "  pandas synth hand --out data/hand\n"
        "  pandas synth body --out data/body --identities 3 --poses 10 --vertices 3000\n"};
    int rc;
    if (!cli_parse(&cmd, argc, argv, &rc)) return rc;
    if (strcmp(shape, "hand") && strcmp(shape, "body"))
        return cli_usage_error("synth", "unknown shape '%s' (hand or body)", shape);
    c.seed = (uint64_t)seed;
    c.progress = !quiet;
    if (pn_synth_generate(&c, out) != PN_OK) return cli_fail();
    return 0;
}
