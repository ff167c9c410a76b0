/* src/cli/cmd_render.c — `pandas render MESH... --out FILE.png|.gif`: figures of meshes (grid or
 * strip with captions, masks, part labels, heat maps with a colour bar) and animations.
 * Everything is drawn by src/render/ (software rasteriser); this file parses options and reads
 * the meshes, masks (the editing commands' reader, edit/mask.h) and fields. */
#include "cli/cli.h"
#include "core/npy.h"
#include "edit/mask.h"
#include "mesh/mesh.h"
#include "render/render.h"

#include <stdlib.h>
#include <string.h>
#include <strings.h>

static int ends_with(const char *s, const char *suf);

typedef struct render_args {
    pn_render_opts o;
    const char *out, *captions, *mask, *labels, *scalar, *error_to, *mask_panels, *field_panels;
    const char *size, *range;
    int cols, delay, no_captions, shading, up, colormap, transparent, no_colorbar;
    uint8_t mask_rgb[3];
    cli_list meshes;
    cli_mask_opts mo;
} render_args;

static const char description[] =
    "Draws the meshes (PLY/OBJ) side by side, all from the same camera and at the same scale, with\n"
    "captions; .png writes one figure (a strip, or a grid with --cols), .gif an animation with one\n"
    "frame per mesh (e.g. an interpolation sequence).  Software rendering: no GPU, no display.\n";

static const char outputs[] =
    "  FILE only (written under a temporary name, then renamed); the same inputs give the same\n"
    "  bytes.\n";

static const char examples[] =
    "  pandas render rest.ply fist.ply --out hands.png\n"
    "  pandas render src.ply tgt.ply pred.ply pred.ply --error-to tgt.ply --field-panels 4 \\\n"
    "      --captions source,target,prediction,error --out grid.png\n"
    "  pandas render rest.ply --mask index.npy --up x --azimuth 90 --out mask.png\n"
    "  pandas render frame_*.ply --out interp.gif --delay 8\n";

/* Applies the options that are not plain destinations of the table (size, up axis, shading,
 * range, colormap); 1, or 0 after a usage error. */
static int finish_options(render_args *a) {
    pn_render_opts *o = &a->o;
    if (a->size) {
        int w, h;
        char extra;
        if (sscanf(a->size, "%dx%d%c", &w, &h, &extra) != 2 || w < 16 || h < 16 || w > 8192 || h > 8192)
            return cli_usage_error("render", "--size: '%s' is not WxH with 16 <= W, H <= 8192", a->size), 0;
        o->width = w;
        o->height = h;
    }
    if (a->range) {
        char extra;
        if (sscanf(a->range, "%lf:%lf%c", &o->range_min, &o->range_max, &extra) != 2 ||
            !(o->range_min < o->range_max))
            return cli_usage_error("render", "--range: '%s' is not LO:HI with LO < HI", a->range), 0;
    }
    o->up_axis = a->up % 3;
    o->up_negative = a->up >= 3 && a->up < 6;
    o->shading = (pn_render_shading)a->shading;
    o->colormap = a->colormap == 3 ? PN_RENDER_GRAY : (pn_render_colormap)a->colormap;
    if (a->transparent) o->background[3] = 0;
    if (a->no_colorbar) o->colorbar = 0;
    if (!a->out) return cli_usage_error("render", "--out FILE.png or FILE.gif is required"), 0;
    if (!a->meshes.n) return cli_usage_error("render", "no mesh given"), 0;
    if (!ends_with(a->out, ".gif") && !ends_with(a->out, ".png"))
        return cli_usage_error("render", "--out: '%s' should end in .png or .gif", a->out), 0;
    if (a->mask && a->labels) return cli_usage_error("render", "give at most one of --mask and --labels"), 0;
    if (a->scalar && a->error_to)
        return cli_usage_error("render", "give at most one of --scalar and --error-to"), 0;
    return 1;
}

static int parse_args(render_args *a, int argc, char **argv, int *rc) {
    pn_render_opts *o = &a->o;
    const cli_option t[] = {
        {"MESH...", CLI_LIST, &a->meshes, NULL, "the meshes, one panel (or frame) each", .flags = 0},
        CLI_HEADING("Layout:"),
        {"--out", CLI_STR, &a->out, "FILE", "output file, .png or .gif", .flags = CLI_REQ},
        {"--cols", CLI_INT, &a->cols, "N", "panels per row", .lo = 1, .hi = 1000, .def = "all in one row"},
        {"--size", CLI_STR, &a->size, "WxH", "size of one panel in pixels", .def = "480x480"},
        {"--captions", CLI_STR, &a->captions, "A,B,...", "one caption per mesh", .def = "the file names"},
        {"--no-captions", CLI_FLAG, &a->no_captions, NULL, "no captions", .set = 1},
        {"--delay", CLI_INT, &a->delay, "CS", "GIF: hundredths of a second per frame", .lo = 0, .hi = 65535},
        CLI_HEADING("Camera (one camera frames all meshes together):"),
        {"--azimuth", CLI_DBL, &o->azimuth_deg, "DEG", "turn around the up axis (0: look along -z for y up)",
         .lo = -3600, .hi = 3600},
        {"--elevation", CLI_DBL, &o->elevation_deg, "DEG", "look down from above", .lo = -90, .hi = 90},
        {"--up", CLI_ENUM, &a->up, "AXIS", "x, y, z, -x, -y or -z", .choices = "x|y|z|-x|-y|-z|+x|+y|+z"},
        {"--fov", CLI_DBL, &o->fov_deg, "DEG", "vertical field of view; 0 = orthographic", .lo = 0, .hi = 170},
        {"--distance", CLI_DBL, &o->distance, "D", "eye distance from the centre in mesh units",
         .lo = 0, .hi = 1e12, .def = "fit the meshes"},
        CLI_HEADING("Look:"),
        {"--flat", CLI_FLAG, &a->shading, NULL, "flat shading (default: smooth)", .set = PN_RENDER_FLAT},
        {"--unlit", CLI_FLAG, &a->shading, NULL, "no lighting (exact colours)", .set = PN_RENDER_UNLIT},
        {"--wireframe", CLI_FLAG, &o->wireframe, NULL, "draw the triangle edges", .set = 1},
        {"--ssaa", CLI_INT, &o->supersample, "N", "N x N samples per pixel", .lo = 1, .hi = 8},
        {"--background", CLI_COLOR, o->background, NULL, "background colour", .flags = 0},
        {"--transparent", CLI_FLAG, &a->transparent, NULL, "transparent background", .set = 1},
        {"--color", CLI_COLOR, o->base_rgb, NULL, "mesh colour (#RRGGBB, RRGGBB, R,G,B or r,g,b)", .flags = 0},
        CLI_HEADING("Colours (a face colouring and a field may be combined; a field wins where both apply):"),
        {"--mask", CLI_STR, &a->mask, "FILE", "face mask, read as the editing commands read --mask\n"
         "(indices, 0/1 or weights per face, text list, painted PLY/OBJ);\n"
         "faces with weight >= 0.5 in --mask-color", .flags = 0},
        CLI_MASK_OPTIONS(&a->mo),
        {"--mask-color", CLI_COLOR, a->mask_rgb, NULL, "colour of the masked faces", .flags = 0},
        {"--labels", CLI_STR, &a->labels, "FILE.npy", "one integer label per face: a qualitative palette",
         .flags = 0},
        {"--scalar", CLI_STR, &a->scalar, "FILE.npy", "one value per vertex (or per face): a heat map", .flags = 0},
        {"--error-to", CLI_STR, &a->error_to, "MESH", "heat map of the per-vertex distance to MESH (same\n"
         "vertex count): the error of a prediction, or a displacement norm", .flags = 0},
        {"--range", CLI_STR, &a->range, "LO:HI", "colour-map range", .def = "min:max over the coloured panels"},
        {"--colormap", CLI_ENUM, &a->colormap, "NAME", "viridis, magma or gray", .choices = "viridis|magma|gray|grey"},
        {"--colorbar-label", CLI_STR, &o->colorbar_label, "T", "title of the colour bar",
         .def = "\"distance\" with --error-to"},
        {"--no-colorbar", CLI_FLAG, &a->no_colorbar, NULL, "no colour bar", .set = 1},
        {"--mask-panels", CLI_STR, &a->mask_panels, "LIST", "1-based panels that take --mask/--labels, e.g. 2,3",
         .def = "all"},
        {"--field-panels", CLI_STR, &a->field_panels, "LIST", "panels that take --scalar/--error-to",
         .def = "all"},
        {0}};
    const cli_command c = {"render", "render MESH... --out FILE.png|FILE.gif [options]", description,
                           t, NULL, outputs, examples};
    if (!cli_parse(&c, argc, argv, rc)) return 0;
    if (!finish_options(a)) return (*rc = 2), 0;
    for (int i = 0; i < a->meshes.n; i++) {
        cli_input in = {"MESH", a->meshes.v[i].val};
        if ((*rc = cli_out_not_input("render", a->out, &in, 1)) != 0) return 0;
    }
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

/* Reads the meshes and decides which panels take the face colouring and the field. */
static pn_status load_meshes(job *j, const render_args *a, int *usage) {
    const int np = a->meshes.n;
    pn_status s = PN_OK;
    j->meshes = pn_calloc((size_t)np, sizeof *j->meshes);
    j->items = pn_calloc((size_t)np, sizeof *j->items);
    j->captions = pn_calloc((size_t)np, sizeof *j->captions);
    j->dist = pn_calloc((size_t)np, sizeof *j->dist);
    j->msel = pn_calloc((size_t)np, 1);
    j->fsel = pn_calloc((size_t)np, 1);
    if (!j->meshes || !j->items || !j->captions || !j->dist || !j->msel || !j->fsel)
        return PN_FAIL(PN_ERR_NOMEM, "out of memory");
    j->n = np;
    for (int i = 0; i < np; i++) {
        if ((s = pn_mesh_read(&j->meshes[i], a->meshes.v[i].val)) != PN_OK) return s;
        j->items[i].mesh = &j->meshes[i];
    }
    if (!parse_panels("render", "--mask-panels", a->mask_panels, np, j->msel) ||
        !parse_panels("render", "--field-panels", a->field_panels, np, j->fsel)) {
        *usage = 1;
        return PN_ERR_INVALID;
    }
    if (!a->mask && !a->labels) memset(j->msel, 0, (size_t)np);
    if (!a->scalar && !a->error_to) memset(j->fsel, 0, (size_t)np);
    const pn_mesh *m0 = &j->meshes[0];
    for (int i = 0; i < np; i++)
        if ((j->msel[i] || j->fsel[i]) && (j->meshes[i].nf != m0->nf || j->meshes[i].nv != m0->nv))
            return PN_FAIL(PN_ERR_INVALID, "%s: %d vertices / %d faces, but %s has %d / %d; masks, "
                           "labels and fields need one connectivity", a->meshes.v[i].val,
                           j->meshes[i].nv, j->meshes[i].nf, a->meshes.v[0].val, m0->nv, m0->nf);
    return PN_OK;
}

/* The face colouring (--mask with the editing commands' reader, or --labels). */
static pn_status face_colours(job *j, const render_args *a) {
    const pn_mesh *X = &j->meshes[0];
    const int nf = X->nf;
    pn_status s = PN_OK;
    if (a->mask) {
        double *w = pn_malloc_array((size_t)nf, sizeof *w);
        j->mask = pn_malloc((size_t)nf);
        j->fcol = pn_malloc((size_t)nf * 3);
        if (!w || !j->mask || !j->fcol) s = PN_FAIL(PN_ERR_NOMEM, "out of memory");
        if (s == PN_OK) s = pn_mask_read(a->mask, X, a->mo.vertex, (pn_mask_rule)a->mo.rule, NULL, 16, w);
        if (s == PN_OK) s = pn_mask_check(w, nf, a->mask, 1);
        if (s == PN_OK && a->mo.soft > 0) s = pn_mask_soften(X, w, a->mo.soft, w);
        for (int f = 0; s == PN_OK && f < nf; f++) j->mask[f] = w[f] >= 0.5;
        pn_free(w);
        if (s == PN_OK) pn_render_mask_colors(j->fcol, j->mask, nf, a->mask_rgb, a->o.base_rgb);
    } else if (a->labels) {
        pn_npy arr;
        if ((s = pn_npy_read_int32(&arr, a->labels)) != PN_OK) return s;
        j->labels = arr.data;   /* take ownership */
        if (arr.n != nf)
            return PN_FAIL(PN_ERR_INVALID, "%s: %lld labels, expected one per face (%d)", a->labels,
                           (long long)arr.n, nf);
        if (!(j->fcol = pn_malloc((size_t)nf * 3))) return PN_FAIL(PN_ERR_NOMEM, "out of memory");
        pn_render_label_colors(j->fcol, j->labels, nf, a->o.base_rgb);
    }
    if (s == PN_OK && j->fcol)
        for (int i = 0; i < j->n; i++) if (j->msel[i]) j->items[i].fcolor = j->fcol;
    return s;
}

/* The field (--scalar or --error-to). */
static pn_status field(job *j, render_args *a) {
    const int nv = j->meshes[0].nv, nf = j->meshes[0].nf;
    pn_status s;
    if (a->scalar) {
        pn_npy arr;
        if ((s = pn_npy_read_double(&arr, a->scalar)) != PN_OK) return s;
        j->scalar = arr.data;   /* take ownership */
        if (arr.n != nv && arr.n != nf)
            return PN_FAIL(PN_ERR_INVALID, "%s: %lld values, expected one per vertex (%d) or per "
                           "face (%d)", a->scalar, (long long)arr.n, nv, nf);
        for (int i = 0; i < j->n; i++) {
            if (!j->fsel[i]) continue;
            if (arr.n == nv) j->items[i].vscalar = j->scalar;
            else j->items[i].fscalar = j->scalar;
        }
    } else if (a->error_to) {
        if ((s = pn_mesh_read(&j->ref, a->error_to)) != PN_OK) return s;
        if (j->ref.nv != nv)
            return PN_FAIL(PN_ERR_INVALID, "%s: %d vertices, but the meshes have %d", a->error_to,
                           j->ref.nv, nv);
        if (!a->o.colorbar_label) a->o.colorbar_label = "distance";
        for (int i = 0; i < j->n; i++) {
            if (!j->fsel[i]) continue;
            if (!(j->dist[i] = pn_malloc((size_t)nv * sizeof *j->dist[i])))
                return PN_FAIL(PN_ERR_NOMEM, "out of memory");
            pn_render_vertex_distance(j->dist[i], &j->meshes[i], &j->ref);
            j->items[i].vscalar = j->dist[i];
        }
    }
    return PN_OK;
}

/* Captions: --captions split at commas (one per mesh), else the file names. */
static pn_status set_captions(job *j, const render_args *a, int *usage) {
    const int np = j->n;
    if (a->no_captions) return PN_OK;
    if (!a->captions) {
        for (int i = 0; i < np; i++) {
            char b[256];
            if (!(j->captions[i] = pn_strdup(base_name(a->meshes.v[i].val, b, sizeof b))))
                return PN_FAIL(PN_ERR_NOMEM, "out of memory");
            j->items[i].caption = j->captions[i];
        }
        return PN_OK;
    }
    if (!(j->capbuf = pn_strdup(a->captions))) return PN_FAIL(PN_ERR_NOMEM, "out of memory");
    int k = 0;
    for (char *p = j->capbuf; k < np; k++) {
        j->items[k].caption = p;
        char *c = strchr(p, ',');
        if (!c) { k++; break; }
        *c = 0;
        p = c + 1;
    }
    if (k != np || strchr(j->items[np - 1].caption, ',')) {
        cli_usage_error("render", "--captions: %d meshes need %d comma-separated captions", np, np);
        *usage = 1;
        return PN_ERR_INVALID;
    }
    return PN_OK;
}

int pn_cmd_render(int argc, char **argv) {
    render_args a;
    memset(&a, 0, sizeof a);
    pn_render_opts_default(&a.o);
    a.delay = 10;
    a.up = a.o.up_axis + (a.o.up_negative ? 3 : 0);
    a.colormap = (int)a.o.colormap;
    a.shading = (int)a.o.shading;
    memcpy(a.mask_rgb, (const uint8_t[3]){0xd5, 0x5e, 0x00}, 3);
    a.mo = (cli_mask_opts)CLI_MASK_OPTS_DEFAULT;
    int rc;
    if (!parse_args(&a, argc, argv, &rc)) { cli_list_free(&a.meshes); return rc; }
    job j = {0};
    int usage = 0;
    pn_status s = load_meshes(&j, &a, &usage);
    if (s == PN_OK) s = face_colours(&j, &a);
    if (s == PN_OK) s = field(&j, &a);
    if (s == PN_OK) s = set_captions(&j, &a, &usage);
    const int np = j.n, gif = ends_with(a.out, ".gif");
    if (s == PN_OK)
        s = gif ? pn_render_gif(a.out, j.items, np, &a.o, a.delay)
                : pn_render_grid(a.out, j.items, np, a.cols > 0 ? a.cols : np, &a.o);
    rc = usage ? 2 : s != PN_OK ? cli_fail() : 0;
    if (!rc && !getenv("PANDAS_QUIET"))
        printf("wrote %s (%d %s%s)\n", a.out, np, gif ? "frame" : "panel", np == 1 ? "" : "s");
    for (int i = 0; i < j.n; i++) pn_free(j.captions[i]);
    job_free(&j);
    cli_list_free(&a.meshes);
    return rc;
}
