/* src/render/layout.c — figures: grids and strips of panels with captions and a colour bar, and
 * animated GIF sequences; all panels of a figure share one camera and one colour range, so sizes
 * and colours compare across panels.
 *
 * Geometry (s = opts text_scale): a panel is width x height pixels, plus a caption band of
 * 10s + 4s pixels below it when any item has a caption; the colour-bar column on the right
 * (6s + 8s + 5s + widest label + 6s wide, or the title width + 12s) holds a bar 8s wide and 70 %
 * of a panel high, vertically centred on the first row, ticks and max/mid/min labels ("%.3g")
 * beside it and the colour-bar label above.  Shape legend: n items, cols columns,
 * rows = ceil(n / cols).
 */
#include "render/render.h"

#include <stdio.h>
#include <string.h>

typedef struct geom {
    int pw, ph, cap_h, cols, rows, cb_x, cb_w, W, H;
    int has_scalar;
    double lo, hi;
    char lab[3][32];   /* max, mid, min */
} geom;

static int any_caption(const pn_render_item *items, int n) {
    for (int i = 0; i < n; i++)
        if (items[i].caption && items[i].caption[0]) return 1;
    return 0;
}

static void geom_init(geom *g, int n, int cols,
                      const pn_render_opts *o, int has_caption, int has_scalar, double lo,
                      double hi) {
    int sc = o->text_scale > 0 ? o->text_scale : 1;
    memset(g, 0, sizeof *g);
    g->pw = o->width;
    g->ph = o->height;
    g->cols = cols <= 0 || cols > n ? n : cols;
    g->rows = (n + g->cols - 1) / g->cols;
    g->cap_h = has_caption ? pn_text_height(sc) + 4 * sc : 0;
    g->has_scalar = has_scalar && o->colorbar;
    g->lo = lo;
    g->hi = hi;
    g->cb_x = g->cols * g->pw;
    if (g->has_scalar) {
        snprintf(g->lab[0], sizeof g->lab[0], "%.3g", hi);
        snprintf(g->lab[1], sizeof g->lab[1], "%.3g", 0.5 * (lo + hi));
        snprintf(g->lab[2], sizeof g->lab[2], "%.3g", lo);
        int lw = 0;
        for (int k = 0; k < 3; k++) {
            int w = pn_text_width(g->lab[k], sc);
            if (w > lw) lw = w;
        }
        g->cb_w = 6 * sc + 8 * sc + 5 * sc + lw + 6 * sc;
        if (o->colorbar_label) {
            int tw = pn_text_width(o->colorbar_label, sc) + 12 * sc;
            if (tw > g->cb_w) g->cb_w = tw;
        }
    }
    g->W = g->cols * g->pw + g->cb_w;
    g->H = g->rows * (g->ph + g->cap_h);
}

static void draw_colorbar(pn_image *im, const geom *g, const pn_render_opts *o) {
    int sc = o->text_scale > 0 ? o->text_scale : 1;
    int th = pn_text_height(sc);
    int bar_h = (int)(0.7 * g->ph), bar_w = 8 * sc;
    int x0 = g->cb_x + 6 * sc, y0 = (g->ph - bar_h) / 2;
    if (o->colorbar_label) {
        int tw = pn_text_width(o->colorbar_label, sc);
        int tx = g->cb_x + (g->cb_w - tw) / 2, ty = y0 - th - 2 * sc;
        if (ty < 0) ty = 0;
        pn_image_draw_text(im, tx, ty, o->colorbar_label, sc, o->text_rgb);
    }
    uint8_t frame[4] = {o->text_rgb[0], o->text_rgb[1], o->text_rgb[2], 255};
    pn_image_fill_rect(im, x0 - 1, y0 - 1, bar_w + 2, bar_h + 2, frame);
    for (int j = 0; j < bar_h; j++) {
        uint8_t c[4] = {0, 0, 0, 255};
        pn_colormap_rgb(o->colormap, bar_h > 1 ? 1.0 - (double)j / (bar_h - 1) : 0.5, c);
        pn_image_fill_rect(im, x0, y0 + j, bar_w, 1, c);
    }
    int lx = x0 + bar_w + 5 * sc;
    int ly[3] = {y0, y0 + bar_h / 2, y0 + bar_h};
    for (int k = 0; k < 3; k++) {
        pn_image_fill_rect(im, x0 + bar_w, ly[k], 2 * sc, 1, frame);   /* tick */
        int ty = ly[k] - (7 * sc) / 2;
        pn_image_draw_text(im, lx, ty, g->lab[k], sc, o->text_rgb);
    }
}

/* The figure of items[0..n) with a given camera and range. */
static pn_status layout_image(pn_image *im, const pn_render_item *items, int n, int cols,
                              const pn_render_opts *o, const pn_render_camera *cam,
                              int has_caption, int has_scalar, double lo, double hi) {
    geom g;
    geom_init(&g, n, cols, o, has_caption, has_scalar, lo, hi);
    pn_status s = pn_image_init(im, g.W, g.H, o->background);
    if (s != PN_OK) return s;
    int sc = o->text_scale > 0 ? o->text_scale : 1;
    for (int i = 0; i < n; i++) {
        int cx = (i % g.cols) * g.pw, cy = (i / g.cols) * (g.ph + g.cap_h);
        pn_image panel;
        if ((s = pn_render_scene(&panel, &items[i], 1, cam, o, lo, hi, NULL, NULL)) != PN_OK) {
            pn_image_free(im);
            return s;
        }
        pn_image_blit(im, &panel, cx, cy);
        pn_image_free(&panel);
        const char *cap = items[i].caption;
        if (has_caption && cap && cap[0]) {
            int tw = pn_text_width(cap, sc);
            pn_image_draw_text(im, cx + (g.pw - tw) / 2, cy + g.ph + sc, cap, sc, o->text_rgb);
        }
    }
    if (g.has_scalar) draw_colorbar(im, &g, o);
    return PN_OK;
}

static pn_status check_items(const pn_render_item *items, int n) {
    if (n < 1) return PN_FAIL(PN_ERR_INVALID, "nothing to render (no meshes)");
    for (int i = 0; i < n; i++)
        if (!items[i].mesh || items[i].mesh->nv < 1 || items[i].mesh->nf < 1)
            return PN_FAIL(PN_ERR_INVALID, "item %d: mesh is missing or has no faces", i);
    return PN_OK;
}

pn_status pn_render_grid_image(pn_image *im, const pn_render_item *items, int n, int cols,
                               const pn_render_opts *o) {
    memset(im, 0, sizeof *im);
    pn_status s = check_items(items, n);
    if (s != PN_OK) return s;
    pn_render_camera cam;
    pn_render_camera_fit(&cam, items, n, o, o->width, o->height);
    double lo, hi;
    int has_scalar = pn_render_scalar_range(items, n, o, &lo, &hi);
    return layout_image(im, items, n, cols, o, &cam, any_caption(items, n), has_scalar, lo, hi);
}

pn_status pn_render_grid(const char *path, const pn_render_item *items, int n, int cols,
                         const pn_render_opts *o) {
    pn_image im;
    pn_status s = pn_render_grid_image(&im, items, n, cols, o);
    if (s != PN_OK) return s;
    s = pn_image_write_png(&im, path);
    pn_image_free(&im);
    return s;
}

pn_status pn_render_strip(const char *path, const pn_render_item *items, int n,
                          const pn_render_opts *o) {
    return pn_render_grid(path, items, n, n, o);
}

pn_status pn_render_gif(const char *path, const pn_render_item *items, int n,
                        const pn_render_opts *o, int delay_cs) {
    pn_status s = check_items(items, n);
    if (s != PN_OK) return s;
    pn_render_camera cam;
    pn_render_camera_fit(&cam, items, n, o, o->width, o->height);
    double lo, hi;
    int has_scalar = pn_render_scalar_range(items, n, o, &lo, &hi);
    int has_caption = any_caption(items, n);
    pn_image *frames = pn_calloc((size_t)n, sizeof *frames);
    if (!frames) return PN_ERR_NOMEM;
    for (int i = 0; i < n; i++)
        PN_TRY(layout_image(&frames[i], &items[i], 1, 1, o, &cam, has_caption, has_scalar, lo, hi));
    s = pn_gif_write(path, frames, n, delay_cs);
fail:
    for (int i = 0; i < n; i++) pn_image_free(&frames[i]);
    pn_free(frames);
    return s;
}

pn_status pn_render_compare(const char *path, const pn_mesh *source, const pn_mesh *target,
                            const pn_mesh *pred, const pn_render_opts *o) {
    if (pred->nv != target->nv)
        return PN_FAIL(PN_ERR_INVALID, "%s: prediction has %d vertices, target %d", path, pred->nv,
                       target->nv);
    double *err = pn_malloc_array((size_t)pred->nv, sizeof *err);
    if (!err) return PN_ERR_NOMEM;
    pn_render_vertex_distance(err, pred, target);
    pn_render_opts oo = *o;
    if (!oo.colorbar_label) oo.colorbar_label = "error";
    pn_render_item it[4] = {{.mesh = source, .caption = "source"},
                            {.mesh = target, .caption = "target"},
                            {.mesh = pred, .caption = "prediction"},
                            {.mesh = pred, .vscalar = err, .caption = "error"}};
    pn_status s = pn_render_grid(path, it, 4, 4, &oo);
    pn_free(err);
    return s;
}

pn_status pn_render_masked_strip(const char *path, const pn_mesh *const *meshes,
                                 const char *const *captions, int n, const uint8_t *mask,
                                 const uint8_t mask_rgb[3], const pn_render_opts *o) {
    if (n < 1) return PN_FAIL(PN_ERR_INVALID, "%s: nothing to render (no meshes)", path);
    int nf = meshes[0]->nf;
    for (int i = 1; i < n; i++)
        if (meshes[i]->nf != nf)
            return PN_FAIL(PN_ERR_INVALID, "%s: mesh %d has %d faces, mesh 0 has %d (one mask for "
                           "all)", path, i, meshes[i]->nf, nf);
    uint8_t *fcol = pn_malloc_array((size_t)nf, 3);
    pn_render_item *it = pn_calloc((size_t)n, sizeof *it);
    pn_status s = PN_ERR_NOMEM;
    if (fcol && it) {
        pn_render_mask_colors(fcol, mask, nf, mask_rgb, o->base_rgb);
        for (int i = 0; i < n; i++)
            it[i] = (pn_render_item){.mesh = meshes[i], .fcolor = fcol,
                                     .caption = captions ? captions[i] : NULL};
        s = pn_render_strip(path, it, n, o);
    }
    pn_free(fcol);
    pn_free(it);
    return s;
}
