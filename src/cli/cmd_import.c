/* src/cli/cmd_import.c — `pandas import coma|dfaust|flat SRC --out DIR`: convert a published
 * layout to the reference layout (binary PLY) + dataset.json.  A non-empty --out is refused
 * unless --force, which then removes the previous import's stale meshes. */
#include "cli/cli.h"
#include "core/fileio.h"
#include "data/import.h"

#include <dirent.h>
#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

static const char description[] =
    "Writes a published layout as the reference layout, every target checked against its\n"
    "subject's template while writing (the first that is not registered, other vertex count or\n"
    "faces, stops the import with its file named).  The loaders can also read SRC in place:\n"
    "pandas info dataset SRC --layout coma|dfaust|flat.\n"
    "\n"
    "coma    SRC/<subject>/<expression>/<frame>.ply (COMA as distributed).  '_' and '.' inside\n"
    "        subject, expression and frame names become '-' (the subject key is the text before\n"
    "        the first '_'); a frame is named <subject>_<expression>-<frame number>.\n"
    "dfaust  SRC = registrations_m.hdf5 / registrations_f.hdf5 or their folder: datasets\n"
    "        <subject>_<sequence> (vertices x 3 x frames) + faces.  Frames are named\n"
    "        <subject>_<sequence>-fNNNN.\n"
    "flat    TEMPLATES = folder of <subject>_<name>.ply, TARGETS = flat folder of\n"
    "        <subject>_<pose>.ply (MANO-style); names are kept.  --align procrustes turns and\n"
    "        moves every target rigidly onto its template (rotation + translation, no scale: the\n"
    "        least-squares fit over the vertices, never a reflection), as the paper aligns MANO.\n";

static const char outputs[] =
    "  DIR/templates/<subject>_<name>.ply   one neutral mesh per subject (binary PLY)\n"
    "  DIR/poses/<subject>_<pose>.ply       the targets\n"
    "  DIR/dataset.json                     subjects, splits, sequences (docs/formats.md)\n"
    "  An existing non-empty DIR is refused unless --force; then the files of the new import\n"
    "  replace their namesakes, and the meshes of templates/ and poses/ that the new import does\n"
    "  not write (stale poses of the previous import) are removed and listed.  Other files are\n"
    "  never touched.\n";

typedef struct import_args {
    const char *out, *val, *test, *name, *units, *neutral;
    int force, align;
    cli_list pos;   /* LAYOUT SRC [TARGETS] */
    pn_import_coma_options co;
    pn_import_dfaust_options dO;
} import_args;

/* Parses for the layout argv[1] (coma, dfaust or flat); 1 to go on, else 0 (*rc). */
static int parse_args(import_args *a, const char *layout, int argc, char **argv, int *rc) {
    const int all = !*layout;   /* no layout yet (help): every layout's options */
    const int coma = all || !strcmp(layout, "coma"), dfaust = all || !strcmp(layout, "dfaust");
    const int flat = all || !strcmp(layout, "flat");
    double frac = 0;
    cli_option o[24];
    int n = 0;
    o[n++] = (cli_option){"LAYOUT SRC", CLI_LIST, &a->pos, NULL,
        "coma SRC, dfaust SRC, or flat TEMPLATES TARGETS", .flags = CLI_REQ};
    o[n++] = (cli_option){"--out", CLI_STR, &a->out, "DIR", "output folder (created)", .flags = CLI_REQ};
    o[n++] = (cli_option){"--force", CLI_FLAG, &a->force, NULL,
        "import into a non-empty DIR, removing the stale meshes of the previous\nimport (see Outputs)", .set = 1};
    o[n++] = (cli_option){"--val", CLI_STR, &a->val, "IDS", "comma-separated subject ids of the val split",
        .def = "the subject before the last"};
    o[n++] = (cli_option){"--test", CLI_STR, &a->test, "IDS", "comma-separated subject ids of the test split\n"
        "(the rest: train)", .def = "the last subject"};
    o[n++] = (cli_option){"--name", CLI_STR, &a->name, "NAME", "dataset name recorded in dataset.json", .flags = 0};
    o[n++] = (cli_option){"--units", CLI_STR, &a->units, "U", "units recorded in dataset.json", .flags = 0};
    if (coma) {
        if (all) o[n++] = (cli_option)CLI_HEADING("coma:");
        o[n++] = (cli_option){"--neutral", CLI_STR, &a->neutral, "EXPR[/FRAME]",
            "neutral mesh of every subject: EXPR's first frame, or the frame\nfile stem FRAME",
            .def = "first frame of the first expression"};
        o[n++] = (cli_option){"--every", CLI_INT, &a->co.every, "K", "keep every K-th frame of each expression",
            .lo = 1, .hi = 1000000};
        o[n++] = (cli_option){"--max-frames", CLI_INT, &a->co.max_frames, "M",
            "then at most M per expression, evenly spaced (0 = all)", .lo = 0, .hi = 1000000000};
        o[n++] = (cli_option){"--drop-components", CLI_DBL, &frac, "F",
            "remove connected components with fewer vertices than F x the\nlargest (the paper removed the "
            "eyeballs: 0.05); the same re-indexing\nis applied to every mesh", .lo = 0, .hi = 1};
    }
    if (dfaust) {
        if (all) o[n++] = (cli_option)CLI_HEADING("dfaust:");
        o[n++] = (cli_option){"--neutral", CLI_STR, &a->neutral, "SEQ[:FRAME]",
            "neutral mesh: frame FRAME (default 0) of sequence SEQ (as in the\nfile, e.g. chicken_wings)",
            .def = "frame 0 of the first sequence"};
        o[n++] = (cli_option){"--first", CLI_INT, &a->dO.first, "N",
            "consider the first N frames of each sequence (0 = all)", .lo = 0, .hi = 1000000000};
        o[n++] = (cli_option){"--frames", CLI_INT, &a->dO.frames, "M",
            "keep M of them evenly spaced, frame k*N/M (0 = all)", .lo = 0, .hi = 1000000000};
    }
    if (flat) {
        if (all) o[n++] = (cli_option)CLI_HEADING("flat:");
        o[n++] = (cli_option){"--align", CLI_ENUM, &a->align, NULL,
            "none: the targets as they are; procrustes: each target turned and\n"
            "moved rigidly onto its subject's template (rotation + translation,\n"
            "no scale; least squares over the vertices, a proper rotation: a\n"
            "mirrored target is not mirrored back); templates as they are",
            .choices = "none|procrustes"};
    }
    o[n++] = (cli_option){0};
    const cli_command c = {"import",
        "import coma   SRC --out DIR [--neutral EXPR[/FRAME]] [--every K] [--max-frames M]\n"
        "                            [--drop-components F]\n"
        "       pandas import dfaust SRC --out DIR [--first N] [--frames M] [--neutral SEQ[:FRAME]]\n"
        "       pandas import flat   TEMPLATES TARGETS --out DIR [--align none|procrustes]\n"
        "   (all three also take [--val IDS] [--test IDS] [--name NAME] [--units U] [--force];\n"
        "    `pandas import LAYOUT --help` lists the options of that layout)",
        description, o, NULL, outputs,
        "  pandas import coma ~/COMA_data --out coma --drop-components 0.05 --max-frames 14\n"
        "  pandas import dfaust ~/dfaust --out dfaust --test 50002,50004 --units m\n"
        "  pandas import flat mano/templates mano/poses --out mano --align procrustes\n"};
    if (!cli_parse(&c, argc, argv, rc)) return 0;
    a->co.min_component_fraction = frac;
    a->co.neutral = a->dO.neutral = a->neutral;
    *rc = 2;
    const char *given = a->pos.v[0].val;
    if (strcmp(given, "coma") && strcmp(given, "dfaust") && strcmp(given, "flat"))
        return cli_usage_error("import", "unknown layout '%s' (coma, dfaust or flat)", given), 0;
    if (strcmp(given, layout))
        return cli_usage_error("import", "give the layout first: pandas import %s ...", given), 0;
    const int want = strcmp(layout, "flat") ? 2 : 3;
    if (a->pos.n != want)
        return cli_usage_error("import", want == 3 ? "import flat needs TEMPLATES and TARGETS folders"
                                                   : "import %s needs one SRC", layout), 0;
    *rc = 0;
    return 1;
}

/* Entries of folder path (0 when it does not exist); -1 when it cannot be read. */
static int count_entries(const char *path) {
    DIR *d = opendir(path);
    if (!d) return errno == ENOENT ? 0 : -1;
    int n = 0;
    for (struct dirent *e; (e = readdir(d));) n += strcmp(e->d_name, ".") && strcmp(e->d_name, "..");
    closedir(d);
    return n;
}

/* True when the new import writes sub/<name>: a template (sub "templates") or target name. */
static int written(const pn_dataset *d, const char *sub, const char *file) {
    const int tmpl = !strcmp(sub, "templates");
    for (int i = 0; i < d->n_subjects; i++) {
        const pn_dataset_subject *s = &d->subjects[i];
        for (int k = tmpl ? -1 : 0; k < (tmpl ? 0 : s->n_targets); k++) {
            const char *name = k < 0 ? s->tmpl.name : s->targets[k].name;
            size_t n = strlen(name);
            if (!strncmp(file, name, n) && !strcmp(file + n, ".ply")) return 1;
        }
    }
    return 0;
}

/* --force after the import: removes the meshes of out/templates and out/poses the new import
 * did not write, and lists them.  Returns 0, or 1 after printing the error. */
static int remove_stale(const pn_dataset *d, const char *out) {
    static const char *const subs[2] = {"templates", "poses"};
    int removed = 0;
    for (int k = 0; k < 2; k++) {
        char dir[4096], path[8192];
        snprintf(dir, sizeof dir, "%s/%s", out, subs[k]);
        DIR *dh = opendir(dir);
        if (!dh) continue;
        for (struct dirent *e; (e = readdir(dh));) {
            if (e->d_name[0] == '.' || !cli_is_mesh_name(e->d_name) || written(d, subs[k], e->d_name))
                continue;
            snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
            if (unlink(path) != 0) {
                PN_FAIL(PN_ERR_IO, "%s: cannot remove the stale file: %s", path, strerror(errno));
                closedir(dh);
                return cli_fail();
            }
            printf("removed stale %s/%s\n", subs[k], e->d_name);
            removed++;
        }
        closedir(dh);
    }
    if (removed) printf("--force: removed %d stale mesh%s of the previous import\n", removed,
                        removed == 1 ? "" : "es");
    return 0;
}

int pn_cmd_import(int argc, char **argv) {
    import_args A = {0};
    A.co.every = 1;
    pn_import_dfaust_options_default(&A.dO);
    const char *layout = argc > 1 && argv[1][0] != '-' ? argv[1] : "";
    int rc;
    if (!parse_args(&A, layout, argc, argv, &rc)) { cli_list_free(&A.pos); return rc; }
    const int coma = !strcmp(layout, "coma"), dfaust = !strcmp(layout, "dfaust");
    const char *src = A.pos.v[1].val, *targets = A.pos.n > 2 ? A.pos.v[2].val : NULL;
    int entries = count_entries(A.out);
    if (entries != 0 && !A.force) {
        rc = entries < 0 ? (PN_FAIL(PN_ERR_IO, "%s: cannot read the folder: %s", A.out,
                                    strerror(errno)), cli_fail())
           : cli_usage_error("import", "--out %s is not empty (%d entries): a re-import would "
                             "leave stale poses; add --force to replace the previous import", A.out,
                             entries);
        cli_list_free(&A.pos);
        return rc;
    }
    pn_dataset d;
    pn_status s = coma ? pn_import_coma_open(&d, src, &A.co)
                : dfaust ? pn_import_dfaust_open(&d, src, &A.dO)
                : pn_dataset_scan_flat(&d, src, targets);
    if (s != PN_OK) { cli_list_free(&A.pos); return cli_fail(); }
    const char *lists[3] = {NULL, A.val, A.test};
    rc = pn_dataset_override_splits(&d, lists, PN_SPLIT_TRAIN) != PN_OK ? cli_fail() : 0;
    if (!rc && A.name) { pn_free(d.name); d.name = pn_strdup(A.name); }
    if (!rc && A.units) { pn_free(d.units); d.units = pn_strdup(A.units); }
    pn_export_options eo = {.progress = "importing", .align = (pn_export_align)A.align};
    if (!rc && (s = pn_dataset_export_with(&d, A.out, &eo)) != PN_OK) rc = cli_fail();
    if (!rc && entries > 0) rc = remove_stale(&d, A.out);
    if (!rc) {
        int ns[4], nt[4];
        pn_dataset_counts(&d, ns, nt);
        printf("%s: %d subjects, %d targets (train %d/%d, val %d/%d, test %d/%d subjects/targets), "
               "%d sequences -> %s/dataset.json\n", src, d.n_subjects, nt[0] + nt[1] + nt[2] + nt[3],
               ns[0], nt[0], ns[1], nt[1], ns[2], nt[2], d.n_sequences, A.out);
        if (A.align == PN_EXPORT_ALIGN_PROCRUSTES)
            printf("--align procrustes: %d targets aligned to their templates (largest rotation "
                   "%.3g deg, largest translation %.4g)\n", eo.n_aligned, eo.max_angle_deg,
                   eo.max_shift);
    }
    pn_dataset_free(&d);
    cli_list_free(&A.pos);
    return rc;
}
