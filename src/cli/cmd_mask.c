/* src/cli/cmd_mask.c — `pandas mask`: build a face mask for a mesh from files, geometric
 * selections or dataset parts, combine masks, soften them, and write .npy (edit/mask.h).
 */
#include "cli/cli.h"
#include "core/fileio.h"
#include "data/dataset.h"
#include "edit/mask.h"
#include "edit/session.h"

#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static int is_dir(const char *path) {
    struct stat st;
    return stat(path, &st) == 0 && S_ISDIR(st.st_mode);
}

typedef struct mask_args {
    const char *mesh, *out, *preview, *data, *subject, *color;
    int tol, flags, json, invert;
    double grow;
    cli_mask_opts mo;
    cli_list sel;   /* selections and the operators between them, in command-line order */
} mask_args;

static const char description[] =
    "Builds a face mask for the mesh X and writes it as .npy: a binary mask as an int64 list of\n"
    "face indices (the reference code's convention; --flags: uint8 0/1 per face), a soft mask as\n"
    "float64 weights per face.  Selections combine left to right: the first sets the mask; each\n"
    "later one is united with it, or subtracted / intersected when --minus / --intersect comes\n"
    "before it.  Vertex selections become faces by --rule (default majority: at least 2 of the\n"
    "3 vertices).  Mask files are read as every editing command reads --mask (docs/formats.md,\n"
    "\"Face masks\").\n";

static const char outputs[] =
    "  --out FILE          FILE.npy (int64 face indices, uint8 flags with --flags, float64\n"
    "                      weights when soft), or FILE.txt (face indices, one per line); written\n"
    "                      atomically; a folder is an error\n"
    "  --preview FILE      X coloured by the mask (orange = 1), PLY or OBJ\n"
    "  stdout              \"FILE: N of NF faces (binary|soft, weight sum S)\", or JSON (--json)\n";

static int parse_args(mask_args *a, int argc, char **argv, int *rc) {
    const cli_option o[] = {
        {"--mesh", CLI_STR, &a->mesh, "FILE", "the mesh X the mask is for (PLY/OBJ)", .flags = CLI_REQ},
        {"--out", CLI_STR, &a->out, "FILE", "the mask file to write: .npy or .txt", .flags = CLI_REQ},
        CLI_HEADING("Selections (in order; at least one):"),
        {"--from", CLI_LIST, &a->sel, "FILE", "a mask file: .npy (face indices, 0/1 or weights per face),\n"
         "text indices, or a copy of X painted in vertex colours (PLY/OBJ,\n"
         "MeshLab / Blender vertex paint): the vertices of colour --color\n"
         "(within --tol) or, without --color, all not of the most frequent colour", .flags = 0},
        {"--sphere", CLI_LIST, &a->sel, "X,Y,Z,R", "vertices within distance R of the point", .flags = 0},
        {"--sphere-at", CLI_LIST, &a->sel, "V,R", "vertices within distance R of vertex V", .flags = 0},
        {"--disc", CLI_LIST, &a->sel, "V,R", "geodesic disc: vertices within edge-path distance R of vertex V",
         .flags = 0},
        {"--part", CLI_LIST, &a->sel, "NAME", "faces of a part of the dataset's label file (--data)", .flags = 0},
        {"--named", CLI_LIST, &a->sel, "NAME", "a named mask of the dataset manifest (--data)", .flags = 0},
        {"--all", CLI_LIST, &a->sel, NULL, "every face", .flags = CLI_NOVAL},
        {"--union", CLI_LIST, &a->sel, NULL, "unite the next selection (the default)", .flags = CLI_NOVAL},
        {"--minus", CLI_LIST, &a->sel, NULL, "subtract the next selection", .flags = CLI_NOVAL},
        {"--intersect", CLI_LIST, &a->sel, NULL, "intersect with the next selection", .flags = CLI_NOVAL},
        CLI_HEADING("Selection options:"),
        {"--data", CLI_STR, &a->data, "DIR", "dataset folder for --part / --named", .flags = 0},
        {"--dataset", CLI_STR, &a->data, "DIR", "old spelling of --data", .flags = CLI_HIDDEN},
        {"--subject", CLI_STR, &a->subject, "ID", "subject of --part / --named", .def = "the first subject"},
        {"--color", CLI_STR, &a->color, "COLOR", "painted colour of --from PLY/OBJ: #RRGGBB, RRGGBB, R,G,B\n"
         "(0..255) or r,g,b (fractions in [0, 1])", .def = "not the most frequent colour"},
        {"--tol", CLI_INT, &a->tol, "T", "colour tolerance (max channel difference, 0..255)", .lo = 0, .hi = 255},
        CLI_MASK_OPTIONS(&a->mo),
        CLI_HEADING("Output options:"),
        {"--invert", CLI_FLAG, &a->invert, NULL, "complement (1 - m)", .set = 1},
        {"--grow", CLI_DBL, &a->grow, "D", "add the faces within edge distance D of the mask (before\n"
         "--soft)", .lo = 0, .hi = 1e30},
        {"--flags", CLI_FLAG, &a->flags, NULL, "write a binary mask as uint8 0/1 per face instead of indices",
         .set = 1},
        {"--preview", CLI_STR, &a->preview, "FILE", "also write X coloured by the mask", .flags = 0},
        {"--json", CLI_FLAG, &a->json, NULL, "print a JSON summary instead of the text line", .set = 1},
        {0}};
    const cli_command c = {"mask",
        "mask --mesh X.ply --out MASK.npy SELECTION [[--union|--minus|--intersect]\n"
        "                   SELECTION]... [--invert] [--grow D] [--soft W] [--flags] [--json]",
        description, o, NULL, outputs,
        "  pandas mask --mesh templates/s01_rest.ply --data . --part index --minus \\\n"
        "      --sphere-at 120,0.01 --soft 0.02 --out index_soft.npy\n"};
    if (!cli_parse(&c, argc, argv, rc)) return 0;
    *rc = 2;
    size_t ol = strlen(a->out);
    if (is_dir(a->out) || (ol && a->out[ol - 1] == '/'))
        return cli_usage_error("mask", "--out %s is a folder: name the mask file to write (.npy "
                               "or .txt)", a->out), 0;
    cli_input in = {"--mesh", a->mesh};
    if ((*rc = cli_out_not_input("mask", a->out, &in, 1)) != 0) return 0;
    *rc = 2;
    for (int i = 0; i < a->sel.n; i++) {   /* --from FILE and the other file selections */
        in = (cli_input){a->sel.v[i].opt, a->sel.v[i].val};
        if (in.path && (*rc = cli_out_not_input("mask", a->out, &in, 1)) != 0) return 0;
    }
    *rc = 2;
    uint8_t rgb[3];
    if (a->color && !cli_color_parse(a->color, rgb))
        return cli_usage_error("mask", "--color: '%s' is not a colour (#RRGGBB, RRGGBB, R,G,B "
                               "in 0..255 or r,g,b in [0, 1])", a->color), 0;
    int n_sel = 0;
    for (int i = 0; i < a->sel.n; i++) n_sel += a->sel.v[i].val || !strcmp(a->sel.v[i].opt, "--all");
    if (!n_sel)
        return cli_usage_error("mask", "no selection (--from, --sphere, --disc, --part, ...)"), 0;
    *rc = 0;
    return 1;
}

typedef enum { OP_UNION, OP_MINUS, OP_INTERSECT } combine_op;

static int parse_reals(const char *cmd, const char *opt, const char *s, double *out, int n) {
    char *e;
    for (int i = 0; i < n; i++) {
        out[i] = strtod(s, &e);
        if (e == s || (i + 1 < n && *e != ',') || (i + 1 == n && *e)) {
            cli_usage_error(cmd, "%s: '%s' is not %d comma-separated numbers", opt, s, n);
            return 0;
        }
        s = e + 1;
    }
    return 1;
}

/* Faces of part `name` or named mask `name` of the dataset's subject (NULL = the first), for
 * mesh X (pn_mask_from_dataset); the dataset's own errors name the folder. */
static pn_status dataset_mask(const char *dir, const char *subject, const char *name, int part,
                              const pn_mesh *X, double *m) {
    pn_dataset d;
    pn_status s = pn_dataset_open(&d, dir, NULL);
    if (s != PN_OK) return s;
    int si = -1, file_error = 0;
    for (int i = 0; i < d.n_subjects && si < 0; i++)
        if (!subject || !strcmp(d.subjects[i].id, subject)) si = i;
    if (si < 0) {
        s = PN_FAIL(PN_ERR_INVALID, "%s: no subject '%s'", dir, subject ? subject : "(any)");
    } else if ((s = pn_mask_from_dataset(&d, si, name, part, X, m, &file_error)) != PN_OK &&
               !file_error) {
        pn_error_prefix("%s: ", dir);
    }
    pn_dataset_free(&d);
    return s;
}

/* One selection item into sel (nf); 0, 2 after a usage error, or 1 after the error is recorded
 * (the caller prints it). */
static int select_one(const mask_args *a, const cli_item *it, const pn_mesh *X, double *sel) {
    const char *o = it->opt, *v = it->val;
    const pn_mask_rule rule = (pn_mask_rule)a->mo.rule;
    double p[4];
    pn_status st = PN_OK;
    if (!strcmp(o, "--from")) {
        uint8_t rgb[3];
        int has_rgb = a->color && cli_color_parse(a->color, rgb);
        st = pn_mask_read(v, X, a->mo.vertex, rule, has_rgb ? rgb : NULL, a->tol, sel);
        if (st == PN_OK) st = pn_mask_check(sel, X->nf, v, 1);
    } else if (!strcmp(o, "--sphere")) {
        if (!parse_reals("mask", o, v, p, 4)) return 2;
        st = pn_mask_sphere(X, p, p[3], rule, sel);
    } else if (!strcmp(o, "--sphere-at") || !strcmp(o, "--disc")) {
        if (!parse_reals("mask", o, v, p, 2)) return 2;
        int vi = (int)p[0];
        if (p[0] != vi || vi < 0 || vi >= X->nv)
            return cli_usage_error("mask", "%s: vertex %g is not in [0, %d)", o, p[0], X->nv);
        if (!strcmp(o, "--disc")) st = pn_mask_geodesic_disc(X, vi, p[1], rule, sel);
        else st = pn_mask_sphere(X, X->V + 3 * vi, p[1], rule, sel);
    } else if (!strcmp(o, "--part") || !strcmp(o, "--named")) {
        if (!a->data) return cli_usage_error("mask", "%s needs --data DIR", o);
        st = dataset_mask(a->data, a->subject, v, !strcmp(o, "--part"), X, sel);
    } else {   /* --all */
        for (int t = 0; t < X->nf; t++) sel[t] = 1;
    }
    return st == PN_OK ? 0 : 1;
}

/* Applies the selections in order into m (nf); also writes their description ("--sphere-at
 * 0,0.5 --minus --part index") into desc.  0, 1 (error recorded) or 2 (usage, printed). */
static int apply_selections(const mask_args *a, const pn_mesh *X, double *m, double *sel,
                            char *desc, size_t nd) {
    combine_op op = OP_UNION;
    int have = 0;
    desc[0] = 0;
    for (int i = 0; i < a->sel.n; i++) {
        const cli_item *it = &a->sel.v[i];
        size_t l = strlen(desc);
        snprintf(desc + l, nd - l, "%s%s%s%s", l ? " " : "", it->opt, it->val ? " " : "",
                 it->val ? it->val : "");
        if (!strcmp(it->opt, "--union")) { op = OP_UNION; continue; }
        if (!strcmp(it->opt, "--minus")) { op = OP_MINUS; continue; }
        if (!strcmp(it->opt, "--intersect")) { op = OP_INTERSECT; continue; }
        int rc = select_one(a, it, X, sel);
        if (rc) return rc;
        if (!have) memcpy(m, sel, (size_t)X->nf * sizeof *m);
        else if (op == OP_UNION) pn_mask_union(m, sel, X->nf, m);
        else if (op == OP_MINUS) pn_mask_difference(m, sel, X->nf, m);
        else pn_mask_intersection(m, sel, X->nf, m);
        have = 1;
        op = OP_UNION;
    }
    return 0;
}

/* Writes m to path: a .txt index list (binary masks only) or .npy. */
static pn_status write_mask(const char *path, const double *m, int nf, int flags) {
    size_t ol = strlen(path);
    if (ol <= 4 || strcmp(path + ol - 4, ".txt")) return pn_mask_write(path, m, nf, flags);
    if (!pn_mask_is_binary(m, nf))
        return PN_FAIL(PN_ERR_INVALID, "%s: a soft mask cannot be a .txt index list (write .npy)",
                       path);
    pn_atomic_file f;
    pn_status s = pn_atomic_open(&f, path);
    if (s != PN_OK) return s;
    for (int t = 0; t < nf; t++)
        if (m[t] != 0) fprintf(f.f, "%d\n", t);
    return pn_atomic_commit(&f);
}

static void print_summary(const mask_args *a, const double *m, int nf) {
    double sum = 0;
    for (int t = 0; t < nf; t++) sum += m[t];
    int bin = pn_mask_is_binary(m, nf);
    if (a->json) {
        printf("{\"mask\": ");
        cli_json_string(stdout, a->out);
        printf(", \"mesh\": ");
        cli_json_string(stdout, a->mesh);
        printf(", \"faces\": %d, \"selected\": %d, \"weight_sum\": %.9g, \"binary\": %s, "
               "\"soft_width\": %g}\n", nf, pn_mask_count(m, nf), sum, bin ? "true" : "false",
               a->mo.soft);
    } else {
        printf("%s: %d of %d faces (%s, weight sum %.6g)%s%s\n", a->out, pn_mask_count(m, nf), nf,
               bin ? "binary" : "soft", sum, a->preview ? "; preview " : "",
               a->preview ? a->preview : "");
    }
}

int pn_cmd_mask(int argc, char **argv) {
    mask_args A = {0};
    A.tol = 16;
    A.mo = (cli_mask_opts)CLI_MASK_OPTS_DEFAULT;
    int rc;
    if (!parse_args(&A, argc, argv, &rc)) { cli_list_free(&A.sel); return rc; }
    pn_mesh X;
    if (pn_mesh_read(&X, A.mesh) != PN_OK) { cli_list_free(&A.sel); return cli_fail(); }
    const int nf = X.nf;
    double *m = pn_calloc((size_t)nf, sizeof *m), *sel = pn_calloc((size_t)nf, sizeof *sel);
    char desc[2048], name[2600];
    rc = !m || !sel ? cli_fail() : apply_selections(&A, &X, m, sel, desc, sizeof desc);
    if (rc == 1) rc = cli_fail();
    if (rc) goto done;
    if (A.invert) pn_mask_complement(m, nf, m);
    snprintf(name, sizeof name, "%s: the selection (%s%s)", A.mesh, desc, A.invert ? " --invert" : "");
    if ((A.grow > 0 && pn_mask_grow(&X, m, A.grow, m) != PN_OK) ||
        pn_mask_check(m, nf, name, 0) != PN_OK ||
        (A.mo.soft > 0 && pn_mask_soften(&X, m, A.mo.soft, m) != PN_OK) ||
        write_mask(A.out, m, nf, A.flags) != PN_OK) {
        rc = cli_fail();
        goto done;
    }
    if (A.preview) {
        uint8_t *col = pn_malloc_array((size_t)X.nv * 3, 1);
        pn_status st = PN_ERR_NOMEM;
        if (col) {
            pn_edit_mask_colors(&X, m, col);
            st = pn_mesh_write(&X, A.preview, col, NULL);
        }
        pn_free(col);
        if (st != PN_OK) { rc = cli_fail(); goto done; }
    }
    print_summary(&A, m, nf);
done:
    pn_free(m);
    pn_free(sel);
    pn_mesh_free(&X);
    cli_list_free(&A.sel);
    return rc;
}
