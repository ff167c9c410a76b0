/* src/cli/cmd_synth.c — `pandas synth hand|body --out DIR ...`: write a synthetic dataset. */
#include "cli/cli.h"
#include "synth/synth.h"

#include <stdlib.h>
#include <string.h>

static void usage(FILE *f) {
    pn_synth_config h, b;
    pn_synth_config_default(&h, PN_SYNTH_HAND);
    pn_synth_config_default(&b, PN_SYNTH_BODY);
    fprintf(
        f,
        "usage: pandas synth hand|body --out DIR [options]\n"
        "\n"
        "Generates a registered dataset of an articulated hand (palm, thumb and four fingers of\n"
        "three segments; open at the wrist) or body (torso, neck and head, three-segment arms and\n"
        "legs; closed), with ground truth: per-face part labels, named single-part poses, motion\n"
        "sequences with intermediate frames, and remeshed variants.  Each identity has its own\n"
        "proportions (drawn from the seed) and its own triangulation; every pose of an identity\n"
        "shares its connectivity.  The same options give byte-identical files.\n"
        "\n"
        "options:\n"
        "  --out DIR          output folder (created; files of the same names are replaced)\n"
        "  --identities N     subjects (default %d); split by subject: last = test, the one\n"
        "                     before = val, the rest train (1: train; 2: train + test)\n"
        "  --poses N          random poses per subject (default %d), in addition to the named\n"
        "                     poses (hand: thumb-flex index-flex middle-flex ring-flex pinky-flex\n"
        "                     index-spread; body: larm-raise rarm-raise lelbow-bend relbow-bend\n"
        "                     lknee-lift rknee-lift head-turn)\n"
        "  --sequences N      motion sequences in total (default %d), placed on subjects from the\n"
        "                     last (test) one down; each goes from random pose p(2k) to p(2k+1)\n"
        "  --frames N         frames per sequence, >= 2 (default %d); frame f has t = f/(N-1) and\n"
        "                     joint angles (1-t) a + t b, so the first and last frames are the\n"
        "                     endpoint poses exactly\n"
        "  --vertices N       target vertices per template (default %d hand, %d body; about "
        "±10%%)\n"
        "  --partials N       random poses per subject also written restricted to one part\n"
        "                     (s_pNNN-<part>only: only that part's joints rotated, the others at\n"
        "                     rest; the ground truth of a partial deformation) (default %d)\n"
        "  --remeshed N       poses per subject also written on a second triangulation (1.3x the\n"
        "                     vertices, another grid), in remeshed/ (default %d; 0 = none)\n"
        "  --seed S           random seed, 0 <= S < 2^53 (default %lu)\n"
        "  --quiet            no progress output\n"
        "\n"
        "output (s = subject id s01, s02, ...):\n"
        "  templates/s_rest.ply       rest mesh (binary PLY, float32, metres)\n"
        "  poses/s_<pose>.ply         named poses, random poses s_p000..., sequence frames\n"
        "                             s_seqK-fNN, part-restricted poses s_pNNN-<part>only (all\n"
        "                             registered to the template)\n"
        "  labels/s_parts.npy         int32 part label per face: index into the manifest's parts\n"
        "                             (hand: palm thumb index middle ring pinky;\n"
        "                              body: torso head larm rarm lleg rleg)\n"
        "  masks/s_<part>.npy         int32 face-index list of each part\n"
        "  remeshed/s_rest.ply, s_<pose>.ply, s_parts.npy   the remeshed variant\n"
        "  dataset.json               manifest (docs/formats.md, Datasets); \"generator\" records\n"
        "                             the parameters, sequence endpoints and remeshed variants\n"
        "\n"
        "Meshes: one manifold component, outward-oriented, genus 0; no angle below %g degrees.\n"
        "\n"
        "examples:\n"
        "  pandas synth hand --out data/hand\n"
        "  pandas synth body --out data/body --identities 3 --poses 10 --vertices 3000\n",
        h.identities, h.poses, h.sequences, h.frames, h.vertices, b.vertices, h.partials, h.remeshed,
        (unsigned long)h.seed, PN_SYNTH_MIN_ANGLE_DEG);
}

int pn_cmd_synth(int argc, char **argv) {
    const char *cmd = argv[0];
    if (argc < 2) {
        usage(stderr);
        return 2;
    }
    for (int i = 1; i < argc; i++)
        if (cli_is_help(argv[i])) {
            usage(stdout);
            return 0;
        }
    pn_synth_config c;
    if (!strcmp(argv[1], "hand"))
        pn_synth_config_default(&c, PN_SYNTH_HAND);
    else if (!strcmp(argv[1], "body"))
        pn_synth_config_default(&c, PN_SYNTH_BODY);
    else
        return cli_usage_error(cmd, "unknown shape '%s' (hand or body)", argv[1]);
    c.progress = 1;
    const char *out = NULL, *val;
    int bad = 0;
    long v;
    for (int i = 2; i < argc && !bad; i++) {
        if (cli_opt(argc, argv, &i, "--out", &val, &bad)) {
            out = val;
            continue;
        }
        if (!strcmp(argv[i], "--quiet")) {
            c.progress = 0;
            continue;
        }
        struct {
            const char *opt;
            int *dst;
            long lo, hi;
        } ints[] = {
            {"--identities", &c.identities, 1, 999},   {"--poses", &c.poses, 0, 100000},
            {"--sequences", &c.sequences, 0, 100000},  {"--frames", &c.frames, 2, 10000},
            {"--vertices", &c.vertices, 100, 1000000}, {"--remeshed", &c.remeshed, 0, 100000},
            {"--partials", &c.partials, 0, 100000},
        };
        int matched = 0;
        for (size_t k = 0; k < sizeof ints / sizeof ints[0] && !matched && !bad; k++)
            if (cli_opt(argc, argv, &i, ints[k].opt, &val, &bad)) {
                matched = 1;
                if (bad) break;
                if (!cli_parse_int(cmd, ints[k].opt, val, ints[k].lo, ints[k].hi, &v)) return 2;
                *ints[k].dst = (int)v;
            }
        if (matched || bad) continue;
        if (cli_opt(argc, argv, &i, "--seed", &val, &bad)) {
            if (bad) break;
            if (!cli_parse_int(cmd, "--seed", val, 0, (1L << 53) - 1, &v)) return 2;
            c.seed = (uint64_t)v;
            continue;
        }
        return cli_usage_error(cmd, "unknown option '%s'", argv[i]);
    }
    if (bad) return 2;
    if (!out) return cli_usage_error(cmd, "--out DIR is required");
    if (pn_synth_generate(&c, out) != PN_OK) return cli_fail();
    return 0;
}
