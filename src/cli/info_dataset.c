/* src/cli/info_dataset.c — `pandas info dataset DIR [--json]`: print a dataset's manifest (read or
 * generated) and check it file by file. */
#include "cli/cli.h"
#include "data/import.h"

#include <stdlib.h>
#include <string.h>

static const char help[] =
    "usage: pandas info dataset DIR [options]\n"
    "\n"
    "Opens a dataset and prints what it holds: subjects (template, target count, vertex and\n"
    "face counts), splits (subjects and targets per split), sequences (ground-truth\n"
    "intermediate frames), part names and masks.  Then it reads every file and checks it: every\n"
    "template and target present and a valid mesh, every target registered to its template\n"
    "(same vertex count and identical faces), labels / masks (.npy) with one entry per template\n"
    "face, sequence frames that exist.  Problems are listed per file.\n"
    "\n"
    "DIR is the reference layout: DIR/templates/<subject>_<name>.ply and\n"
    "DIR/poses/<subject>_<pose>.ply (or expressions/ or targets/), described by DIR/dataset.json\n"
    "when present (otherwise the manifest is generated: splits by subject, the last subject\n"
    "test, the one before val; sequences from <base>-tNNN frames).  Subject key = file name up\n"
    "to its first '_', matched exactly.\n"
    "\n"
    "  --json              JSON on stdout instead of text\n"
    "  --no-check          print the manifest only (do not read the meshes)\n"
    "  --targets NAME      targets folder of the reference layout (default: from dataset.json,\n"
    "                      else poses/, expressions/ or targets/)\n"
    "  --templates NAME    templates folder (default templates/)\n"
    "  --ignore-manifest   scan the folders even when DIR/dataset.json exists\n"
    "  --write-manifest    write what was read or generated to DIR/dataset.json, to edit\n"
    "                      (splits, sequences, masks); reference and coma layouts only\n"
    "  --layout L          reference (default), flat, coma or dfaust: read another layout in\n"
    "                      place (flat: DIR is the templates folder, --targets the targets\n"
    "                      folder; coma: DIR/<subject>/<expression>/<frame>.ply, first frame of\n"
    "                      the first expression as neutral; dfaust: DIR is a registrations_*.hdf5\n"
    "                      file or their folder, 20 of the first 100 frames of each motion)\n"
    "\n"
    "Exit status: 0 when everything checks, 1 when a file has a problem or the dataset cannot be\n"
    "opened, 2 for bad usage.\n"
    "Examples: pandas info dataset ../shared/data/mh_hand\n"
    "          pandas info dataset ../shared/data/ict_face --json --no-check\n";

static void print_text(const pn_dataset *d, const char *dir, const pn_dataset_report *r) {
    int ns[4], nt[4];
    pn_dataset_counts(d, ns, nt);
    printf("%s  (%s)\n", dir, d->from_manifest ? "manifest dataset.json" : "no manifest: generated");
    if (d->name || d->units)
        printf("  name       %s   units %s\n", d->name ? d->name : "-", d->units ? d->units : "-");
    if (d->targets_dir) printf("  folders    %s/ + %s/\n", d->templates_dir ? d->templates_dir : "templates", d->targets_dir);
    printf("  subjects   %d\n", d->n_subjects);
    for (int i = 0; i < d->n_subjects; i++) {
        const pn_dataset_subject *s = &d->subjects[i];
        printf("    %-10s %-5s %4d targets   template %s", s->id, pn_split_name(s->split),
               s->n_targets, s->tmpl.path);
        if (s->tmpl.h5_dataset) printf(" [%s frame %d]", s->tmpl.h5_dataset, s->tmpl.h5_frame);
        if (r && r->subject_nv[i]) printf("  (%d v, %d f)", r->subject_nv[i], r->subject_nf[i]);
        printf("\n");
    }
    printf("  splits     train %d subjects / %d targets, val %d / %d, test %d / %d", ns[0], nt[0],
           ns[1], nt[1], ns[2], nt[2]);
    if (ns[3]) printf(", in no split %d / %d", ns[3], nt[3]);
    printf("\n  sequences  %d\n", d->n_sequences);
    for (int i = 0; i < d->n_sequences; i++) {
        const pn_dataset_sequence *q = &d->sequences[i];
        printf("    %-24s %3d frames, t %g .. %g\n", q->name, q->n_frames,
               q->n_frames ? q->frames[0].t : 0.0, q->n_frames ? q->frames[q->n_frames - 1].t : 0.0);
    }
    if (d->n_parts) {
        printf("  parts      ");
        for (int i = 0; i < d->n_parts; i++) printf("%d=%s ", i, d->parts[i]);
        printf("\n");
    }
    for (int i = 0; i < d->n_masks; i++)
        printf("  mask       %-12s %-10s %s\n", d->masks[i].name, d->masks[i].subject_id, d->masks[i].file);
    if (!r) return;
    printf("  check      %d files, %d ok, %d with problems\n", r->n_checked, r->n_ok, r->n_problems);
    for (int i = 0; i < r->n_problems; i++)
        printf("    PROBLEM  %s: %s\n", r->problems[i].file, r->problems[i].message);
}

static void jstr(const char *key, const char *v, int comma) {
    printf("\"%s\": ", key);
    if (v) cli_json_string(stdout, v);
    else printf("null");
    if (comma) printf(", ");
}

static void print_json(const pn_dataset *d, const char *dir, const pn_dataset_report *r) {
    int ns[4], nt[4];
    pn_dataset_counts(d, ns, nt);
    printf("{");
    jstr("dir", dir, 1);
    jstr("source", d->from_manifest ? "manifest" : "generated", 1);
    jstr("name", d->name, 1);
    jstr("units", d->units, 1);
    jstr("templates_dir", d->templates_dir, 1);
    jstr("targets_dir", d->targets_dir, 1);
    printf("\"subjects\": [");
    for (int i = 0; i < d->n_subjects; i++) {
        const pn_dataset_subject *s = &d->subjects[i];
        printf("%s{", i ? ", " : "");
        jstr("id", s->id, 1);
        jstr("split", pn_split_name(s->split), 1);
        jstr("template", s->tmpl.path, 1);
        printf("\"targets\": %d", s->n_targets);
        if (r) printf(", \"nv\": %d, \"nf\": %d", r->subject_nv[i], r->subject_nf[i]);
        printf("}");
    }
    printf("], \"splits\": {");
    for (int k = 0; k < 4; k++)
        printf("%s\"%s\": {\"subjects\": %d, \"targets\": %d}", k ? ", " : "",
               k == 3 ? "none" : pn_split_name((pn_split)k), ns[k], nt[k]);
    printf("}, \"sequences\": [");
    for (int i = 0; i < d->n_sequences; i++) {
        printf("%s{", i ? ", " : "");
        jstr("name", d->sequences[i].name, 1);
        jstr("subject", d->sequences[i].subject_id, 1);
        printf("\"frames\": %d}", d->sequences[i].n_frames);
    }
    printf("], \"parts\": [");
    for (int i = 0; i < d->n_parts; i++) {
        if (i) printf(", ");
        cli_json_string(stdout, d->parts[i]);
    }
    printf("], \"masks\": [");
    for (int i = 0; i < d->n_masks; i++) {
        printf("%s{", i ? ", " : "");
        jstr("name", d->masks[i].name, 1);
        jstr("subject", d->masks[i].subject_id, 1);
        jstr("file", d->masks[i].file, 0);
        printf("}");
    }
    printf("]");
    if (r) {
        printf(", \"check\": {\"checked\": %d, \"ok\": %d, \"problems\": [", r->n_checked, r->n_ok);
        for (int i = 0; i < r->n_problems; i++) {
            printf("%s{", i ? ", " : "");
            jstr("file", r->problems[i].file, 1);
            jstr("message", r->problems[i].message, 0);
            printf("}");
        }
        printf("]}");
    }
    printf("}\n");
}

int pn_info_dataset(int argc, char **argv) {
    const char *cmd = argv[0], *dir = NULL, *layout = "reference", *v;
    pn_dataset_options o = {0};
    int json = 0, check = 1, bad = 0, write = 0;
    for (int i = 1; i < argc; i++) {
        if (cli_is_help(argv[i])) { fputs(help, stdout); return 0; }
        if (!strcmp(argv[i], "--json")) json = 1;
        else if (!strcmp(argv[i], "--no-check")) check = 0;
        else if (!strcmp(argv[i], "--ignore-manifest")) o.ignore_manifest = 1;
        else if (!strcmp(argv[i], "--write-manifest")) write = 1;
        else if (cli_opt(argc, argv, &i, "--targets", &v, &bad)) { if (bad) return 2; o.targets_dir = v; }
        else if (cli_opt(argc, argv, &i, "--templates", &v, &bad)) { if (bad) return 2; o.templates_dir = v; }
        else if (cli_opt(argc, argv, &i, "--layout", &v, &bad)) { if (bad) return 2; layout = v; }
        else if (argv[i][0] == '-') return cli_usage_error(cmd, "unknown option %s", argv[i]);
        else if (dir) return cli_usage_error(cmd, "one DIR only (got %s and %s)", dir, argv[i]);
        else dir = argv[i];
    }
    if (!dir) return cli_usage_error(cmd, "which dataset? (pandas info dataset DIR)");
    pn_dataset d;
    pn_status s;
    if (!strcmp(layout, "reference")) s = pn_dataset_open(&d, dir, &o);
    else if (!strcmp(layout, "coma")) s = pn_import_coma_open(&d, dir, NULL);
    else if (!strcmp(layout, "dfaust")) s = pn_import_dfaust_open(&d, dir, NULL);
    else if (!strcmp(layout, "flat")) {
        if (!o.targets_dir) return cli_usage_error(cmd, "--layout flat needs --targets FOLDER");
        s = pn_dataset_scan_flat(&d, dir, o.targets_dir);
    } else {
        return cli_usage_error(cmd, "--layout: '%s' is not reference, flat, coma or dfaust", layout);
    }
    if (s != PN_OK) return cli_fail();
    if (write) {
        char mpath[4096];
        snprintf(mpath, sizeof mpath, "%s/dataset.json", dir);
        if (strcmp(layout, "reference") && strcmp(layout, "coma")) {
            pn_dataset_free(&d);
            return cli_usage_error(cmd, "--write-manifest: only for the reference and coma layouts "
                                   "(use pandas import %s)", layout);
        }
        if ((s = pn_manifest_write(&d, mpath)) != PN_OK) { pn_dataset_free(&d); return cli_fail(); }
        fprintf(stderr, "wrote %s\n", mpath);
    }
    pn_dataset_report r;
    int rc = 0;
    if (check) {
        if (pn_dataset_check(&d, &r, json ? NULL : "checking") != PN_OK) {
            pn_dataset_free(&d);
            return cli_fail();
        }
        rc = r.n_problems ? 1 : 0;
    }
    if (json) print_json(&d, dir, check ? &r : NULL);
    else print_text(&d, dir, check ? &r : NULL);
    if (check) pn_dataset_report_free(&r);
    pn_dataset_free(&d);
    return rc;
}
