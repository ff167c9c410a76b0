/* src/cli/cmd_render.c — `pandas render MESH... --out FILE.png|.gif`: figures of meshes (grid or
 * strip with captions, masks, part labels, heat maps with a colour bar) and animations.
 * Everything is drawn by src/render/ (software rasteriser); this file parses options and reads
 * the meshes, masks (.npy) and fields. */
#include "cli/cli.h"
#include "core/npy.h"
#include "mesh/mesh.h"
#include "render/render.h"

#include <stdlib.h>
#include <string.h>
#include <strings.h>

static void usage(FILE *f) {
    fprintf(f,
"usage: pandas render MESH... --out FILE.png|FILE.gif [options]\n"
"\n"
"Draws the meshes (PLY/OBJ) side by side, all from the same camera and at the same scale, with\n"
"captions; .png writes one figure (a strip, or a grid with --cols), .gif an animation with one\n"
"frame per mesh (e.g. an interpolation sequence).  Software rendering: no GPU, no display.\n"
"\n"
"Layout:\n"
"  --out FILE          output file, .png or .gif (required)\n"
"  --cols N            panels per row (default: all meshes in one row)\n"
"  --size WxH          size of one panel in pixels (default 480x480)\n"
"  --captions A,B,...  one caption per mesh (default: the file names without folder and\n"
"                      extension); --no-captions for none\n"
"  --delay CS          GIF: hundredths of a second per frame (default 10)\n"
"Camera (one camera frames all meshes together):\n"
"  --azimuth DEG       turn around the up axis (default 0: look along -z for y up)\n"
"  --elevation DEG     look down from above (default 10)\n"
"  --up AXIS           x, y, z, -x, -y or -z (default y)\n"
"  --fov DEG           vertical field of view (default 20); 0 = orthographic\n"
"  --distance D        eye distance from the centre in mesh units (default: fit the meshes)\n"
"Look:\n"
"  --flat | --unlit    flat shading / no lighting (default: smooth shading)\n"
"  --wireframe         draw the triangle edges\n"
"  --ssaa N            N x N samples per pixel, 1..8 (default 3)\n"
"  --background RRGGBB background colour (default ffffff); --transparent for none\n"
"  --color RRGGBB      mesh colour (default cdc8be)\n"
"Colours (a face colouring and a field may be combined; a field wins where both apply):\n"
"  --mask FILE.npy     face mask (0/1 per face, or face indices): masked faces in --mask-color\n"
"  --mask-color RRGGBB (default d55e00)\n"
"  --labels FILE.npy   one integer label per face: a qualitative palette (parts)\n"
"  --scalar FILE.npy   one value per vertex (or per face): a heat map with a colour bar\n"
"  --error-to MESH     heat map of the per-vertex distance to MESH (same vertex count): the\n"
"                      error of a prediction, or a displacement norm\n"
"  --range LO:HI       colour-map range (default: min:max over the coloured panels)\n"
"  --colormap NAME     viridis (default), magma or gray\n"
"  --colorbar-label T  title of the colour bar (default: \"distance\" with --error-to)\n"
"  --no-colorbar       no colour bar\n"
"  --mask-panels LIST  1-based panels that take --mask/--labels (default all), e.g. 3 or 2,3\n"
"  --field-panels LIST panels that take --scalar/--error-to (default all)\n"
"\n"
"Output: FILE only (written under a temporary name, then renamed); the same inputs give the\n"
"same bytes.\n"
"\n"
"Examples:\n"
"  pandas render rest.ply fist.ply --out hands.png\n"
"  pandas render src.ply tgt.ply pred.ply pred.ply --error-to tgt.ply --field-panels 4 \\\n"
"      --captions source,target,prediction,error --out grid.png\n"
"  pandas render rest.ply --mask index.npy --up x --azimuth 90 --out mask.png\n"
"  pandas render frame_*.ply --out interp.gif --delay 8\n");
}

static int parse_rgb(const char *cmd, const char *opt, const char *s, uint8_t rgb[3]) {
    if (s[0] == '#') s++;
    char *end;
    unsigned long v = strtoul(s, &end, 16);
    if (strlen(s) != 6 || *end) return cli_usage_error(cmd, "%s: '%s' is not a colour RRGGBB", opt, s), 0;
    rgb[0] = (uint8_t)(v >> 16); rgb[1] = (uint8_t)(v >> 8); rgb[2] = (uint8_t)v;
    return 1;
}

static const char *base_name(const char *path, char *buf, size_t n) {
    const char *b = strrchr(path, '/');
    b = b ? b + 1 : path;
    snprintf(buf, n, "%s", b);
    char *dot = strrchr(buf, '.');
    if (dot && dot != buf) *dot = 0;
    return buf;
}

static int ends_with(const char *s, const char *suf) {
    size_t a = strlen(s), b = strlen(suf);
    return a >= b && !strcasecmp(s + a - b, suf);
}

/* sel[k] = 1 for each 1-based panel number in the comma list (all panels when list is NULL). */
static int parse_panels(const char *cmd, const char *opt, const char *list, int np, uint8_t *sel) {
    if (!list) { memset(sel, 1, (size_t)np); return 1; }
    for (const char *p = list; *p;) {
        char *end;
        long k = strtol(p, &end, 10);
        if (end == p || k < 1 || k > np || (*end && *end != ',')) {
            cli_usage_error(cmd, "%s: '%s' is not a list of panel numbers in [1, %d]", opt, list, np);
            return 0;
        }
        sel[k - 1] = 1;
        p = *end ? end + 1 : end;
    }
    return 1;
}

typedef struct job {                 /* everything allocated, freed by job_free */
    int n;
    pn_mesh *meshes;
    pn_render_item *items;
    char **captions;
    uint8_t *mask, *fcol;
    int32_t *labels;
    double *scalar, **dist;
    uint8_t *msel, *fsel;            /* np: panels taking the face colouring / the field */
    pn_mesh ref;
    char *capbuf;
} job;

static void job_free(job *j) {
    for (int i = 0; i < j->n; i++) {
        pn_mesh_free(&j->meshes[i]);
        if (j->dist) pn_free(j->dist[i]);
    }
    pn_free(j->meshes); pn_free(j->items); pn_free(j->captions); pn_free(j->mask);
    pn_free(j->fcol); pn_free(j->labels); pn_free(j->scalar); pn_free(j->dist);
    pn_free(j->capbuf);
    pn_free(j->msel);
    pn_free(j->fsel);
    pn_mesh_free(&j->ref);
    memset(j, 0, sizeof *j);
}

int pn_cmd_render(int argc, char **argv) {
    const char *cmd = argv[0];
    pn_render_opts o;
    pn_render_opts_default(&o);
    const char *out = NULL, *captions = NULL, *mask_path = NULL, *labels_path = NULL;
    const char *scalar_path = NULL, *error_to = NULL, *mask_panels = NULL, *field_panels = NULL;
    long cols = 0, delay = 10;
    int no_captions = 0;
    uint8_t mask_rgb[3] = {0xd5, 0x5e, 0x00};
    const char **paths = calloc((size_t)argc, sizeof *paths);
    int np = 0;
    if (!paths) { fprintf(stderr, "pandas render: out of memory\n"); return 1; }
    for (int i = 1; i < argc; i++) {
        const char *a = argv[i], *v = NULL;
        int bad = 0;
        long lv;
        if (cli_is_help(a)) { usage(stdout); free(paths); return 0; }
#define FAIL_USAGE() do { free(paths); return 2; } while (0)
        if (cli_opt(argc, argv, &i, "--out", &v, &bad)) { if (bad) FAIL_USAGE(); out = v; }
        else if (cli_opt(argc, argv, &i, "--cols", &v, &bad)) {
            if (bad || !cli_parse_int(cmd, a, v, 1, 1000, &cols)) FAIL_USAGE();
        } else if (cli_opt(argc, argv, &i, "--delay", &v, &bad)) {
            if (bad || !cli_parse_int(cmd, a, v, 0, 65535, &delay)) FAIL_USAGE();
        } else if (cli_opt(argc, argv, &i, "--size", &v, &bad)) {
            int w, h;
            char extra;
            if (bad) FAIL_USAGE();
            if (sscanf(v, "%dx%d%c", &w, &h, &extra) != 2 || w < 16 || h < 16 || w > 8192 || h > 8192) {
                cli_usage_error(cmd, "--size: '%s' is not WxH with 16 <= W, H <= 8192", v);
                FAIL_USAGE();
            }
            o.width = w; o.height = h;
        } else if (cli_opt(argc, argv, &i, "--captions", &v, &bad)) { if (bad) FAIL_USAGE(); captions = v; }
        else if (!strcmp(a, "--no-captions")) no_captions = 1;
        else if (cli_opt(argc, argv, &i, "--azimuth", &v, &bad)) {
            if (bad || !cli_parse_double(cmd, a, v, -3600, 3600, &o.azimuth_deg)) FAIL_USAGE();
        } else if (cli_opt(argc, argv, &i, "--elevation", &v, &bad)) {
            if (bad || !cli_parse_double(cmd, a, v, -90, 90, &o.elevation_deg)) FAIL_USAGE();
        } else if (cli_opt(argc, argv, &i, "--fov", &v, &bad)) {
            if (bad || !cli_parse_double(cmd, a, v, 0, 170, &o.fov_deg)) FAIL_USAGE();
        } else if (cli_opt(argc, argv, &i, "--distance", &v, &bad)) {
            if (bad || !cli_parse_double(cmd, a, v, 0, 1e12, &o.distance)) FAIL_USAGE();
        } else if (cli_opt(argc, argv, &i, "--up", &v, &bad)) {
            if (bad) FAIL_USAGE();
            const char *ax = v[0] == '-' || v[0] == '+' ? v + 1 : v;
            if (strlen(ax) != 1 || !strchr("xyz", ax[0])) {
                cli_usage_error(cmd, "--up: '%s' is not one of x y z -x -y -z", v);
                FAIL_USAGE();
            }
            o.up_axis = ax[0] - 'x';
            o.up_negative = v[0] == '-';
        } else if (!strcmp(a, "--flat")) o.shading = PN_RENDER_FLAT;
        else if (!strcmp(a, "--unlit")) o.shading = PN_RENDER_UNLIT;
        else if (!strcmp(a, "--wireframe")) o.wireframe = 1;
        else if (cli_opt(argc, argv, &i, "--ssaa", &v, &bad)) {
            if (bad || !cli_parse_int(cmd, a, v, 1, 8, &lv)) FAIL_USAGE();
            o.supersample = (int)lv;
        } else if (!strcmp(a, "--transparent")) o.background[3] = 0;
        else if (cli_opt(argc, argv, &i, "--background", &v, &bad)) {
            if (bad || !parse_rgb(cmd, a, v, o.background)) FAIL_USAGE();
        } else if (cli_opt(argc, argv, &i, "--color", &v, &bad)) {
            if (bad || !parse_rgb(cmd, a, v, o.base_rgb)) FAIL_USAGE();
        } else if (cli_opt(argc, argv, &i, "--mask", &v, &bad)) { if (bad) FAIL_USAGE(); mask_path = v; }
        else if (cli_opt(argc, argv, &i, "--mask-color", &v, &bad)) {
            if (bad || !parse_rgb(cmd, a, v, mask_rgb)) FAIL_USAGE();
        } else if (cli_opt(argc, argv, &i, "--labels", &v, &bad)) { if (bad) FAIL_USAGE(); labels_path = v; }
        else if (cli_opt(argc, argv, &i, "--scalar", &v, &bad)) { if (bad) FAIL_USAGE(); scalar_path = v; }
        else if (cli_opt(argc, argv, &i, "--error-to", &v, &bad)) { if (bad) FAIL_USAGE(); error_to = v; }
        else if (cli_opt(argc, argv, &i, "--range", &v, &bad)) {
            char extra;
            if (bad) FAIL_USAGE();
            if (sscanf(v, "%lf:%lf%c", &o.range_min, &o.range_max, &extra) != 2 ||
                !(o.range_min < o.range_max)) {
                cli_usage_error(cmd, "--range: '%s' is not LO:HI with LO < HI", v);
                FAIL_USAGE();
            }
        } else if (cli_opt(argc, argv, &i, "--colormap", &v, &bad)) {
            if (bad) FAIL_USAGE();
            if (!strcmp(v, "viridis")) o.colormap = PN_RENDER_VIRIDIS;
            else if (!strcmp(v, "magma")) o.colormap = PN_RENDER_MAGMA;
            else if (!strcmp(v, "gray") || !strcmp(v, "grey")) o.colormap = PN_RENDER_GRAY;
            else { cli_usage_error(cmd, "--colormap: '%s' is not viridis, magma or gray", v); FAIL_USAGE(); }
        } else if (cli_opt(argc, argv, &i, "--colorbar-label", &v, &bad)) {
            if (bad) FAIL_USAGE();
            o.colorbar_label = v;
        } else if (!strcmp(a, "--no-colorbar")) o.colorbar = 0;
        else if (cli_opt(argc, argv, &i, "--mask-panels", &v, &bad)) { if (bad) FAIL_USAGE(); mask_panels = v; }
        else if (cli_opt(argc, argv, &i, "--field-panels", &v, &bad)) { if (bad) FAIL_USAGE(); field_panels = v; }
        else if (a[0] == '-' && a[1]) { cli_usage_error(cmd, "unknown option %s", a); FAIL_USAGE(); }
        else paths[np++] = a;
#undef FAIL_USAGE
    }
    if (!out) { free(paths); return cli_usage_error(cmd, "--out FILE.png or FILE.gif is required"); }
    if (np == 0) { free(paths); return cli_usage_error(cmd, "no mesh given"); }
    int gif = ends_with(out, ".gif");
    if (!gif && !ends_with(out, ".png")) {
        free(paths);
        return cli_usage_error(cmd, "--out: '%s' should end in .png or .gif", out);
    }
    if (mask_path && labels_path) {
        free(paths);
        return cli_usage_error(cmd, "give at most one of --mask and --labels");
    }
    if (scalar_path && error_to) {
        free(paths);
        return cli_usage_error(cmd, "give at most one of --scalar and --error-to");
    }

    job j = {0};
    pn_status s = PN_OK;
    int rc = 1;
    j.meshes = pn_calloc((size_t)np, sizeof *j.meshes);
    j.items = pn_calloc((size_t)np, sizeof *j.items);
    j.captions = pn_calloc((size_t)np, sizeof *j.captions);
    j.dist = pn_calloc((size_t)np, sizeof *j.dist);
    if (!j.meshes || !j.items || !j.captions || !j.dist) goto fail;
    j.n = np;
    for (int i = 0; i < np; i++) {
        PN_TRY(pn_mesh_read(&j.meshes[i], paths[i]));
        j.items[i].mesh = &j.meshes[i];
    }
    /* which panels take the face colouring (msel) and the field (fsel) */
    j.msel = pn_calloc((size_t)np, 1);
    j.fsel = pn_calloc((size_t)np, 1);
    if (!j.msel || !j.fsel) goto fail;
    if (!parse_panels(cmd, "--mask-panels", mask_panels, np, j.msel) ||
        !parse_panels(cmd, "--field-panels", field_panels, np, j.fsel)) {
        rc = 2;
        goto done;
    }
    if (!mask_path && !labels_path) memset(j.msel, 0, (size_t)np);
    if (!scalar_path && !error_to) memset(j.fsel, 0, (size_t)np);
    for (int i = 0; i < np; i++)
        if ((j.msel[i] || j.fsel[i]) &&
            (j.meshes[i].nf != j.meshes[0].nf || j.meshes[i].nv != j.meshes[0].nv)) {
            s = PN_FAIL(PN_ERR_INVALID, "%s: %d vertices / %d faces, but %s has %d / %d; masks, "
                        "labels and fields need one connectivity", paths[i], j.meshes[i].nv,
                        j.meshes[i].nf, paths[0], j.meshes[0].nv, j.meshes[0].nf);
            goto fail;
        }
    int nv = j.meshes[0].nv, nf = j.meshes[0].nf;
    pn_npy a = {0};
    if (mask_path) {
        j.mask = pn_malloc((size_t)nf);
        j.fcol = pn_malloc((size_t)nf * 3);
        if (!j.mask || !j.fcol) goto fail;
        PN_TRY(pn_npy_face_mask_read(mask_path, nf, j.mask, NULL));
        pn_render_mask_colors(j.fcol, j.mask, nf, mask_rgb, o.base_rgb);
    } else if (labels_path) {
        PN_TRY(pn_npy_read_int32(&a, labels_path));
        j.labels = a.data;   /* take ownership */
        if (a.n != nf) {
            s = PN_FAIL(PN_ERR_INVALID, "%s: %lld labels, expected one per face (%d)", labels_path,
                        (long long)a.n, nf);
            goto fail;
        }
        j.fcol = pn_malloc((size_t)nf * 3);
        if (!j.fcol) goto fail;
        pn_render_label_colors(j.fcol, j.labels, nf, o.base_rgb);
    }
    if (scalar_path) {
        PN_TRY(pn_npy_read_double(&a, scalar_path));
        j.scalar = a.data;   /* take ownership */
        if (a.n != nv && a.n != nf) {
            s = PN_FAIL(PN_ERR_INVALID, "%s: %lld values, expected one per vertex (%d) or per "
                        "face (%d)", scalar_path, (long long)a.n, nv, nf);
            goto fail;
        }
        for (int i = 0; i < np; i++) {
            if (!j.fsel[i]) continue;
            if (a.n == nv) j.items[i].vscalar = j.scalar;
            else j.items[i].fscalar = j.scalar;
        }
    } else if (error_to) {
        PN_TRY(pn_mesh_read(&j.ref, error_to));
        if (j.ref.nv != nv) {
            s = PN_FAIL(PN_ERR_INVALID, "%s: %d vertices, but the meshes have %d", error_to,
                        j.ref.nv, nv);
            goto fail;
        }
        if (!o.colorbar_label) o.colorbar_label = "distance";
        for (int i = 0; i < np; i++) {
            if (!j.fsel[i]) continue;
            if (!(j.dist[i] = pn_malloc((size_t)nv * sizeof *j.dist[i]))) goto fail;
            pn_render_vertex_distance(j.dist[i], &j.meshes[i], &j.ref);
            j.items[i].vscalar = j.dist[i];
        }
    }
    if (j.fcol)
        for (int i = 0; i < np; i++) if (j.msel[i]) j.items[i].fcolor = j.fcol;

    /* captions */
    if (!no_captions) {
        if (captions) {
            j.capbuf = pn_strdup(captions);
            if (!j.capbuf) goto fail;
            int k = 0;
            for (char *p = j.capbuf; k < np; k++) {
                j.items[k].caption = p;
                char *c = strchr(p, ',');
                if (!c) { k++; break; }
                *c = 0;
                p = c + 1;
            }
            if (k != np || strchr(j.items[np - 1].caption, ',')) {
                rc = cli_usage_error(cmd, "--captions: %d meshes need %d comma-separated captions", np, np);
                goto done;
            }
        } else {
            for (int i = 0; i < np; i++) {
                char b[256];
                j.captions[i] = pn_strdup(base_name(paths[i], b, sizeof b));
                if (!j.captions[i]) goto fail;
                j.items[i].caption = j.captions[i];
            }
        }
    }
    s = gif ? pn_render_gif(out, j.items, np, &o, (int)delay)
            : pn_render_grid(out, j.items, np, cols > 0 ? (int)cols : np, &o);
    if (s != PN_OK) goto fail;
    if (!getenv("PANDAS_QUIET")) printf("wrote %s (%d %s%s)\n", out, np, gif ? "frame" : "panel", np == 1 ? "" : "s");
    rc = 0;
    goto done;
fail:
    if (s == PN_OK) PN_FAIL(PN_ERR_NOMEM, "out of memory");
    rc = cli_fail();
done:
    for (int i = 0; i < j.n; i++) pn_free(j.captions[i]);
    job_free(&j);
    free(paths);
    return rc;
}
