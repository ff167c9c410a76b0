/* src/cli/cmd_mask.c — `pandas mask`: build a face mask for a mesh from files, geometric
 * selections or dataset parts, combine masks, soften them, and write .npy (edit/mask.h).
 */
#include "cli/cli.h"
#include "data/dataset.h"
#include "core/npy.h"
#include "edit/mask.h"
#include "edit/session.h"

#include <stdlib.h>
#include <string.h>

static const char help[] =
    "usage: pandas mask --mesh X.ply --out MASK.npy SELECTION [[--union|--minus|--intersect]\n"
    "                   SELECTION]... [--invert] [--soft W] [--flags] [--preview P.ply] [--json]\n"
    "\n"
    "Builds a face mask for the mesh X and writes it as .npy: a binary mask as an int64 list of\n"
    "face indices (the reference code's convention; --flags: uint8 0/1 per face), a soft mask as\n"
    "float64 weights per face.  Selections combine left to right (the first sets the mask; each\n"
    "later one is united with it unless preceded by --minus or --intersect).\n"
    "\n"
    "Selections:\n"
    "  --from FILE         a mask file: .npy (face indices, 0/1 or weights per face), .txt (face\n"
    "                      indices, whitespace/comma separated, # comments), or a copy of X painted\n"
    "                      in vertex colours (.ply/.obj, e.g. MeshLab / Blender vertex paint): the\n"
    "                      vertices whose colour is --color RRGGBB (within --tol, default 16), or,\n"
    "                      without --color, all vertices not of the most frequent colour\n"
    "  --sphere X,Y,Z,R    vertices within distance R of the point\n"
    "  --sphere-at V,R     vertices within distance R of vertex V\n"
    "  --disc V,R          geodesic disc: vertices within edge-path distance R of vertex V\n"
    "  --part NAME         faces of a part of a dataset's label file (--dataset DIR, --subject ID;\n"
    "                      default: the first subject)\n"
    "  --named NAME        a named mask of the dataset manifest (same --dataset, --subject)\n"
    "  --all               every face\n"
    "Vertex selections become faces by --rule any|all|majority (default majority: at least 2 of\n"
    "the 3 vertices); --vertex-mask reads --from files as vertex indices / per-vertex values.\n"
    "\n"
    "Output:\n"
    "  --out FILE          .npy (or .txt: face indices, one per line)\n"
    "  --invert            complement (1 - m)\n"
    "  --grow D            add the faces within edge distance D of the mask (before --soft)\n"
    "  --soft W            soften across the border over width W (mesh units): heat diffusion\n"
    "                      (M + W^2/8 L) u = M m0, face = mean of its vertices; written as weights\n"
    "  --flags             write a binary mask as 0/1 per face instead of indices\n"
    "  --preview FILE.ply  X coloured by the mask (orange = 1)\n"
    "  --json              print a JSON summary instead of the text line\n"
    "\n"
    "Example: pandas mask --mesh templates/s01_rest.ply --dataset . --part index --minus \\\n"
    "         --sphere-at 120,0.01 --soft 0.02 --out index_soft.npy\n";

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

static int parse_rgb(const char *cmd, const char *s, uint8_t rgb[3]) {
    char *e;
    unsigned long x = strtoul(s, &e, 16);
    if (strlen(s) != 6 || *e) return cli_usage_error(cmd, "--color: '%s' is not RRGGBB", s), 0;
    rgb[0] = (uint8_t)(x >> 16); rgb[1] = (uint8_t)(x >> 8); rgb[2] = (uint8_t)x;
    return 1;
}

/* Faces of part `name` or named mask `name` of the dataset, for mesh X. */
static pn_status dataset_mask(const char *dir, const char *subject, const char *name, int part,
                              const pn_mesh *X, double *m) {
    pn_dataset d;
    pn_status s = pn_dataset_open(&d, dir, NULL);
    if (s != PN_OK) return s;
    int si = -1;
    for (int i = 0; i < d.n_subjects && si < 0; i++)
        if (!subject || !strcmp(d.subjects[i].id, subject)) si = i;
    char path[4096];
    if (si < 0) {
        s = PN_FAIL(PN_ERR_INVALID, "%s: no subject '%s'", dir, subject ? subject : "(any)");
    } else if (part) {
        int value = -1;
        for (int i = 0; i < d.n_parts; i++)
            if (!strcmp(d.parts[i], name)) value = i;
        if (value < 0) s = PN_FAIL(PN_ERR_INVALID, "%s: no part named '%s'", dir, name);
        else if (!d.subjects[si].labels)
            s = PN_FAIL(PN_ERR_INVALID, "%s: subject %s has no part labels", dir, d.subjects[si].id);
        else {
            snprintf(path, sizeof path, "%s%s%s", d.root, d.root[0] ? "/" : "", d.subjects[si].labels);
            pn_npy a;
            if ((s = pn_npy_read_int32(&a, path)) == PN_OK) {
                if (a.n != X->nf)
                    s = PN_FAIL(PN_ERR_INVALID, "%s: %lld labels, the mesh has %d faces", path,
                                (long long)a.n, X->nf);
                else pn_mask_from_labels(a.data, X->nf, value, m);
                pn_npy_free(&a);
            }
        }
    } else {
        int mi = -1;
        for (int i = 0; i < d.n_masks && mi < 0; i++)
            if (!strcmp(d.masks[i].name, name) && !strcmp(d.masks[i].subject_id, d.subjects[si].id))
                mi = i;
        if (mi < 0) s = PN_FAIL(PN_ERR_INVALID, "%s: no mask '%s' for subject %s", dir, name,
                                d.subjects[si].id);
        else {
            snprintf(path, sizeof path, "%s%s%s", d.root, d.root[0] ? "/" : "", d.masks[mi].file);
            s = pn_mask_read(path, X, 0, PN_MASK_MAJORITY, NULL, 0, m);
        }
    }
    pn_dataset_free(&d);
    return s;
}

int pn_cmd_mask(int argc, char **argv) {
    const char *cmd = argv[0], *v, *mesh = NULL, *out = NULL, *preview = NULL;
    const char *dataset = NULL, *subject = NULL;
    int bad = 0, vertex = 0, flags = 0, json = 0, invert = 0, tol = 16, have = 0, rc = 0;
    double soft = 0, grow = 0;
    uint8_t rgb[3];
    const uint8_t *color = NULL;
    pn_mask_rule rule = PN_MASK_MAJORITY;
    /* first pass: options that the selections depend on */
    for (int i = 1; i < argc; i++) {
        if (cli_is_help(argv[i])) { fputs(help, stdout); return 0; }
        if (cli_opt(argc, argv, &i, "--mesh", &v, &bad)) { if (bad) return 2; mesh = v; continue; }
        if (cli_opt(argc, argv, &i, "--out", &v, &bad)) { if (bad) return 2; out = v; continue; }
        if (cli_opt(argc, argv, &i, "--preview", &v, &bad)) { if (bad) return 2; preview = v; continue; }
        if (cli_opt(argc, argv, &i, "--dataset", &v, &bad)) { if (bad) return 2; dataset = v; continue; }
        if (cli_opt(argc, argv, &i, "--subject", &v, &bad)) { if (bad) return 2; subject = v; continue; }
        if (cli_opt(argc, argv, &i, "--color", &v, &bad)) {
            if (bad || !parse_rgb(cmd, v, rgb)) return 2;
            color = rgb;
            continue;
        }
        if (cli_opt(argc, argv, &i, "--tol", &v, &bad)) {
            long x;
            if (bad || !cli_parse_int(cmd, "--tol", v, 0, 255, &x)) return 2;
            tol = (int)x;
            continue;
        }
        if (cli_mask_opt(argc, argv, &i, &rule, &vertex, &soft, &bad)) {
            if (bad) return 2;
            continue;
        }
        if (cli_opt(argc, argv, &i, "--grow", &v, &bad)) {
            if (bad || !cli_parse_double(cmd, "--grow", v, 0, 1e30, &grow)) return 2;
            continue;
        }
        if (!strcmp(argv[i], "--flags")) { flags = 1; continue; }
        if (!strcmp(argv[i], "--json")) { json = 1; continue; }
        if (!strcmp(argv[i], "--invert")) { invert = 1; continue; }
    }
    if (!mesh || !out) return cli_usage_error(cmd, "--mesh and --out are required");
    pn_mesh X;
    if (pn_mesh_read(&X, mesh) != PN_OK) return cli_fail();
    const int nf = X.nf;
    double *m = pn_calloc((size_t)nf, sizeof *m), *sel = pn_calloc((size_t)nf, sizeof *sel);
    if (!m || !sel) { rc = cli_fail(); goto done; }
    combine_op op = OP_UNION;
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        pn_status st = PN_OK;
        int is_sel = 1;
        double p[4];
        if (!strcmp(a, "--union")) { op = OP_UNION; continue; }
        if (!strcmp(a, "--minus")) { op = OP_MINUS; continue; }
        if (!strcmp(a, "--intersect")) { op = OP_INTERSECT; continue; }
        if (cli_opt(argc, argv, &i, "--from", &v, &bad)) {
            st = pn_mask_read(v, &X, vertex, rule, color, tol, sel);
            if (st == PN_OK) st = pn_mask_check(sel, nf, v, 1);
        } else if (cli_opt(argc, argv, &i, "--sphere", &v, &bad)) {
            if (!parse_reals(cmd, "--sphere", v, p, 4)) { rc = 2; goto done; }
            st = pn_mask_sphere(&X, p, p[3], rule, sel);
        } else if (cli_opt(argc, argv, &i, "--sphere-at", &v, &bad) ||
                   cli_opt(argc, argv, &i, "--disc", &v, &bad)) {
            int disc = !strcmp(argv[i - 1], "--disc");
            if (!parse_reals(cmd, argv[i - 1], v, p, 2)) { rc = 2; goto done; }
            int vi = (int)p[0];
            if (p[0] != vi || vi < 0 || vi >= X.nv) {
                rc = cli_usage_error(cmd, "%s: vertex %g is not in [0, %d)", argv[i - 1], p[0], X.nv);
                goto done;
            }
            if (disc) st = pn_mask_geodesic_disc(&X, vi, p[1], rule, sel);
            else st = pn_mask_sphere(&X, X.V + 3 * vi, p[1], rule, sel);
        } else if (cli_opt(argc, argv, &i, "--part", &v, &bad) ||
                   cli_opt(argc, argv, &i, "--named", &v, &bad)) {
            if (!dataset) { rc = cli_usage_error(cmd, "%s needs --dataset DIR", argv[i - 1]); goto done; }
            st = dataset_mask(dataset, subject, v, !strcmp(argv[i - 1], "--part"), &X, sel);
        } else if (!strcmp(a, "--all")) {
            for (int t = 0; t < nf; t++) sel[t] = 1;
        } else {
            is_sel = 0;
            /* options of the first pass (with their values) and unknown ones */
            static const char *const with_value[] = {"--mesh", "--out", "--preview", "--dataset",
                "--subject", "--color", "--tol", "--rule", "--soft", "--grow"};
            int known = 0;
            for (size_t k = 0; k < sizeof with_value / sizeof *with_value; k++)
                if (!strcmp(a, with_value[k])) { known = 1; i++; break; }
            if (!known && strcmp(a, "--vertex-mask") && strcmp(a, "--flags") &&
                strcmp(a, "--json") && strcmp(a, "--invert")) {
                rc = cli_usage_error(cmd, "unknown option '%s'", a);
                goto done;
            }
        }
        if (bad) { rc = 2; goto done; }
        if (st != PN_OK) { rc = cli_fail(); goto done; }
        if (!is_sel) continue;
        if (!have) memcpy(m, sel, (size_t)nf * sizeof *m);
        else if (op == OP_UNION) pn_mask_union(m, sel, nf, m);
        else if (op == OP_MINUS) pn_mask_difference(m, sel, nf, m);
        else pn_mask_intersection(m, sel, nf, m);
        have = 1;
        op = OP_UNION;
    }
    if (!have) { rc = cli_usage_error(cmd, "no selection (--from, --sphere, --disc, --part, ...)"); goto done; }
    if (invert) pn_mask_complement(m, nf, m);
    if (grow > 0 && pn_mask_grow(&X, m, grow, m) != PN_OK) { rc = cli_fail(); goto done; }
    if (pn_mask_check(m, nf, out, 0) != PN_OK) { rc = cli_fail(); goto done; }
    if (soft > 0 && pn_mask_soften(&X, m, soft, m) != PN_OK) { rc = cli_fail(); goto done; }
    size_t ol = strlen(out);
    if (ol > 4 && !strcmp(out + ol - 4, ".txt")) {
        if (!pn_mask_is_binary(m, nf)) { rc = cli_usage_error(cmd, "a soft mask cannot be a .txt index list"); goto done; }
        FILE *f = fopen(out, "w");
        if (!f) { PN_FAIL(PN_ERR_IO, "%s: cannot write", out); rc = cli_fail(); goto done; }
        for (int t = 0; t < nf; t++)
            if (m[t] != 0) fprintf(f, "%d\n", t);
        if (fclose(f) != 0) { PN_FAIL(PN_ERR_IO, "%s: write failed", out); rc = cli_fail(); goto done; }
    } else if (pn_mask_write(out, m, nf, flags) != PN_OK) {
        rc = cli_fail();
        goto done;
    }
    if (preview) {
        uint8_t *col = pn_malloc_array((size_t)X.nv * 3, 1);
        if (!col) { rc = cli_fail(); goto done; }
        pn_edit_mask_colors(&X, m, col);
        pn_status st = pn_mesh_write(&X, preview, col, NULL);
        pn_free(col);
        if (st != PN_OK) { rc = cli_fail(); goto done; }
    }
    double sum = 0;
    for (int t = 0; t < nf; t++) sum += m[t];
    int bin = pn_mask_is_binary(m, nf);
    if (json) {
        printf("{\"mask\": ");
        cli_json_string(stdout, out);
        printf(", \"mesh\": ");
        cli_json_string(stdout, mesh);
        printf(", \"faces\": %d, \"selected\": %d, \"weight_sum\": %.9g, \"binary\": %s, "
               "\"soft_width\": %g}\n", nf, pn_mask_count(m, nf), sum, bin ? "true" : "false", soft);
    } else {
        printf("%s: %d of %d faces (%s, weight sum %.6g)%s%s\n", out, pn_mask_count(m, nf), nf,
               bin ? "binary" : "soft", sum, preview ? "; preview " : "", preview ? preview : "");
    }
done:
    pn_free(m);
    pn_free(sel);
    pn_mesh_free(&X);
    return rc;
}
