/* src/cli/info_dataset.c — `pandas info dataset DIR [--json]`: print a dataset's manifest (read or
 * generated) and check it file by file. */
#include "cli/cli.h"
#include "data/import.h"

#include <stdlib.h>
#include <string.h>

static const char description[] =
    "Opens a dataset and prints what it holds: subjects (template, target count, vertex and\n"
    "face counts), splits (subjects and targets per split), sequences (ground-truth\n"
    "intermediate frames), part names and masks.  Then it reads every file and checks it: every\n"
    "template and target present and a valid mesh, every target registered to its template\n"
    "(same vertex count and identical faces), labels with one entry per template face, masks\n"
    "read as the editing commands read --mask, sequence frames that exist.  Problems are listed\n"
    "per file.\n"
    "\n"
    "DIR is the reference layout: DIR/templates/<subject>_<name>.ply and\n"
    "DIR/poses/<subject>_<pose>.ply (or expressions/ or targets/), described by DIR/dataset.json\n"
    "when present (otherwise the manifest is generated: the splits of DIR/meta.json's \"split\"\n"
    "when it has one, else by subject, the last subject test, the one before val; sequences\n"
    "from <base>-tNNN frames).  Subject key = file name up\n"
    "to its first '_', matched exactly.\n";

static const char notes[] =
    "Exit status: 0 when everything checks, 1 when a file has a problem or the dataset cannot be\n"
    "opened, 2 for bad usage.\n";

static void print_text(const pn_dataset *d, const char *dir, const pn_dataset_report *r) {
    int ns[4], nt[4];
    pn_dataset_counts(d, ns, nt);
    printf("%s  (%s)\n", dir, d->from_manifest ? "manifest dataset.json"
           : d->splits_from_meta ? "no manifest: generated, splits from meta.json"
                                 : "no manifest: generated");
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

/* A named mask of the manifest, read as every editing command reads --mask (edit/mask.h). */
static pn_status check_mask(const char *path, const pn_mesh *X) {
    double *m = pn_malloc_array((size_t)X->nf + 1, sizeof *m);
    if (!m) return PN_FAIL(PN_ERR_NOMEM, "out of memory");
    pn_status s = pn_mask_read(path, X, 0, PN_MASK_MAJORITY, NULL, 16, m);
    if (s == PN_OK) s = pn_mask_check(m, X->nf, path, 0);
    pn_free(m);
    return s;
}

int pn_info_dataset(int argc, char **argv) {
    const char *cmd = argv[0], *dir = NULL;
    static const char *const layouts[4] = {"reference", "flat", "coma", "dfaust"};
    pn_dataset_options o = {0};
    int json = 0, no_check = 0, write = 0, layout_i = 0;
    const cli_option t[] = {
        {"DIR", CLI_STR, &dir, NULL, "the dataset folder (or file, for --layout dfaust)", .flags = CLI_REQ},
        {"--json", CLI_FLAG, &json, NULL, "JSON on stdout instead of text", .set = 1},
        {"--no-check", CLI_FLAG, &no_check, NULL, "print the manifest only (do not read the meshes)", .set = 1},
        {"--targets", CLI_STR, &o.targets_dir, "NAME", "targets folder of the reference layout",
         .def = "from dataset.json, else poses/, expressions/ or targets/"},
        {"--templates", CLI_STR, &o.templates_dir, "NAME", "templates folder", .def = "templates/"},
        {"--ignore-manifest", CLI_FLAG, &o.ignore_manifest, NULL, "scan the folders even when DIR/dataset.json exists",
         .set = 1},
        {"--write-manifest", CLI_FLAG, &write, NULL, "write what was read or generated to DIR/dataset.json, to\n"
         "edit (splits, sequences, masks); reference and coma layouts only", .set = 1},
        {"--layout", CLI_ENUM, &layout_i, "L", "read another layout in place (flat: DIR is the templates\n"
         "folder, --targets the targets folder; coma: DIR/<subject>/<expression>/\n"
         "<frame>.ply, first frame of the first expression as neutral; dfaust:\n"
         "DIR is a registrations_*.hdf5 file or their folder, 20 of the first\n"
         "100 frames of each motion)", .choices = "reference|flat|coma|dfaust"},
        {0}};
    const cli_command c = {"info dataset", "info dataset DIR [options]", description, t, notes, NULL,
        "  pandas info dataset ../shared/data/mh_hand\n"
        "  pandas info dataset ../shared/data/ict_face --json --no-check\n"};
    int prc;
    if (!cli_parse(&c, argc, argv, &prc)) return prc;
    const char *layout = layouts[layout_i];
    const int check = !no_check;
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
        if (pn_dataset_check_masks(&d, &r, json ? NULL : "checking", check_mask) != PN_OK) {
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
