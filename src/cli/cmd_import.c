/* src/cli/cmd_import.c — `pandas import coma|dfaust|flat SRC --out DIR`: convert a published
 * layout to the reference layout (binary PLY) + dataset.json. */
#include "cli/cli.h"
#include "data/import.h"

#include <stdlib.h>
#include <string.h>

static const char help[] =
    "usage: pandas import coma   SRC --out DIR [--neutral EXPR[/FRAME]] [--every K]\n"
    "                            [--max-frames M] [--drop-components FRACTION]\n"
    "       pandas import dfaust SRC --out DIR [--first N] [--frames M] [--neutral SEQ[:FRAME]]\n"
    "       pandas import flat   TEMPLATES TARGETS --out DIR\n"
    "   (all three also take [--val IDS] [--test IDS] [--name NAME] [--units UNITS])\n"
    "\n"
    "Writes DIR/templates/<subject>_<name>.ply (one neutral mesh per subject),\n"
    "DIR/poses/<subject>_<pose>.ply (the targets, binary PLY) and DIR/dataset.json (subjects,\n"
    "splits, sequences; format in docs/formats.md).  Every target is checked against its\n"
    "subject's template while writing; the first that is not registered (other vertex count or\n"
    "faces) stops the import with its file named.  The loaders can also read SRC in place:\n"
    "pandas info dataset SRC --layout coma|dfaust|flat.\n"
    "\n"
    "coma    SRC/<subject>/<expression>/<frame>.ply (COMA as distributed).  '_' and '.' inside\n"
    "        subject, expression and frame names become '-' (the subject key is the text before\n"
    "        the first '_'); a frame is named <subject>_<expression>-<frame number>.\n"
    "  --neutral EXPR[/FRAME]   neutral mesh of every subject: EXPR's first frame, or the frame\n"
    "                           file stem FRAME (default: first frame of the first expression)\n"
    "  --every K                keep every K-th frame of each expression (default 1)\n"
    "  --max-frames M           then at most M per expression, evenly spaced (default: all)\n"
    "  --drop-components F      remove connected components with fewer vertices than F x the\n"
    "                           largest (the paper removed the eyeballs: 0.05); the same vertex\n"
    "                           re-indexing is applied to every mesh (default 0: keep all)\n"
    "dfaust  SRC = registrations_m.hdf5 / registrations_f.hdf5 or their folder: datasets\n"
    "        <subject>_<sequence> (vertices x 3 x frames) + faces.  Frames are named\n"
    "        <subject>_<sequence>-fNNNN.\n"
    "  --first N                consider the first N frames of each sequence (default 100; 0 all)\n"
    "  --frames M               keep M of them evenly spaced, frame k*N/M (default 20; 0 all)\n"
    "  --neutral SEQ[:FRAME]    neutral mesh: frame FRAME (default 0) of sequence SEQ (as in the\n"
    "                           file, e.g. chicken_wings); default frame 0 of the first sequence\n"
    "flat    TEMPLATES = folder of <subject>_<name>.ply, TARGETS = flat folder of\n"
    "        <subject>_<pose>.ply (MANO-style); names are kept.\n"
    "common\n"
    "  --out DIR                output folder (created; existing files are replaced)\n"
    "  --val IDS, --test IDS    comma-separated subject ids of those splits (the rest: train);\n"
    "                           default: the last subject test, the one before val\n"
    "  --name NAME, --units U   recorded in dataset.json\n"
    "\n"
    "Examples: pandas import coma ~/COMA_data --out coma --drop-components 0.05 --max-frames 14\n"
    "          pandas import dfaust ~/dfaust --out dfaust --test 50002,50004 --units m\n";

int pn_cmd_import(int argc, char **argv) {
    const char *cmd = "import", *v, *out = NULL, *pos[2] = {NULL, NULL};
    const char *val = NULL, *test = NULL, *name = NULL, *units = NULL;
    int npos = 0, bad = 0;
    long l;
    double x;
    pn_import_coma_options co = {0};
    pn_import_dfaust_options dO;
    pn_import_dfaust_options_default(&dO);
    if (argc < 2) { fputs(help, stderr); return 2; }
    if (cli_is_help(argv[1])) { fputs(help, stdout); return 0; }
    const char *layout = argv[1];
    int coma = !strcmp(layout, "coma"), dfaust = !strcmp(layout, "dfaust"), flat = !strcmp(layout, "flat");
    if (!coma && !dfaust && !flat)
        return cli_usage_error(cmd, "unknown layout '%s' (coma, dfaust or flat)", layout);
    for (int i = 2; i < argc; i++) {
        if (cli_is_help(argv[i])) { fputs(help, stdout); return 0; }
        if (cli_opt(argc, argv, &i, "--out", &v, &bad)) out = v;
        else if (cli_opt(argc, argv, &i, "--val", &v, &bad)) val = v;
        else if (cli_opt(argc, argv, &i, "--test", &v, &bad)) test = v;
        else if (cli_opt(argc, argv, &i, "--name", &v, &bad)) name = v;
        else if (cli_opt(argc, argv, &i, "--units", &v, &bad)) units = v;
        else if (cli_opt(argc, argv, &i, "--neutral", &v, &bad)) { co.neutral = v; dO.neutral = v; }
        else if (coma && cli_opt(argc, argv, &i, "--every", &v, &bad)) {
            if (!bad && !cli_parse_int(cmd, "--every", v, 1, 1000000, &l)) return 2;
            co.every = (int)l;
        } else if (coma && cli_opt(argc, argv, &i, "--max-frames", &v, &bad)) {
            if (!bad && !cli_parse_int(cmd, "--max-frames", v, 0, 1000000000, &l)) return 2;
            co.max_frames = (int)l;
        } else if (coma && cli_opt(argc, argv, &i, "--drop-components", &v, &bad)) {
            if (!bad && !cli_parse_double(cmd, "--drop-components", v, 0, 1, &x)) return 2;
            co.min_component_fraction = x;
        } else if (dfaust && cli_opt(argc, argv, &i, "--first", &v, &bad)) {
            if (!bad && !cli_parse_int(cmd, "--first", v, 0, 1000000000, &l)) return 2;
            dO.first = (int)l;
        } else if (dfaust && cli_opt(argc, argv, &i, "--frames", &v, &bad)) {
            if (!bad && !cli_parse_int(cmd, "--frames", v, 0, 1000000000, &l)) return 2;
            dO.frames = (int)l;
        } else if (argv[i][0] == '-' && argv[i][1]) {
            return cli_usage_error(cmd, "unknown option %s for import %s", argv[i], layout);
        } else if (npos < 2) {
            pos[npos++] = argv[i];
        } else {
            return cli_usage_error(cmd, "too many arguments (%s)", argv[i]);
        }
        if (bad) return 2;
    }
    if (npos != (flat ? 2 : 1))
        return cli_usage_error(cmd, flat ? "import flat needs TEMPLATES and TARGETS folders"
                                         : "import %s needs one SRC", layout);
    if (!out) return cli_usage_error(cmd, "--out DIR is required");
    if (flat && co.neutral) return cli_usage_error(cmd, "--neutral does not apply to import flat");
    pn_dataset d;
    pn_status s = coma ? pn_import_coma_open(&d, pos[0], &co)
                : dfaust ? pn_import_dfaust_open(&d, pos[0], &dO)
                : pn_dataset_scan_flat(&d, pos[0], pos[1]);
    if (s != PN_OK) return cli_fail();
    const char *lists[3] = {NULL, val, test};
    int rc = pn_dataset_override_splits(&d, lists, PN_SPLIT_TRAIN) != PN_OK ? cli_fail() : 0;
    if (!rc && name) { pn_free(d.name); d.name = pn_strdup(name); }
    if (!rc && units) { pn_free(d.units); d.units = pn_strdup(units); }
    if (!rc && (s = pn_dataset_export(&d, out, "importing")) != PN_OK) rc = cli_fail();
    if (!rc) {
        int ns[4], nt[4];
        pn_dataset_counts(&d, ns, nt);
        printf("%s: %d subjects, %d targets (train %d/%d, val %d/%d, test %d/%d subjects/targets), "
               "%d sequences -> %s/dataset.json\n", pos[0], d.n_subjects, nt[0] + nt[1] + nt[2] + nt[3],
               ns[0], nt[0], ns[1], nt[1], ns[2], nt[2], d.n_sequences, out);
    }
    pn_dataset_free(&d);
    return rc;
}
