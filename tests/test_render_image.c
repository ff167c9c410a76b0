/* tests/test_render_image.c — images, PNG files, the bitmap font, colour maps, scalar ranges,
 * layouts (panel geometry, captions, colour bar) and transparent backgrounds.
 * Shape legend: w x h pixels, RGBA w*h*4.
 */
#include "test_util.h"
#include "render/render.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static const uint8_t *px(const pn_image *im, int i, int j) { return im->rgba + 4 * ((size_t)j * im->w + i); }

PN_TEST(render, png_roundtrip) {
    pn_image a, b;
    CHECK_OK(t, pn_image_init(&a, 37, 23, NULL));
    unsigned seed = 7;
    for (int p = 0; p < 37 * 23 * 4; p++) { seed = seed * 1664525u + 1013904223u; a.rgba[p] = (uint8_t)(seed >> 24); }
    const char *path = pn_test_tmp_path(t, "rgba.png");
    CHECK_OK(t, pn_image_write_png(&a, path));
    CHECK_OK(t, pn_image_read_png(&b, path));
    CHECK(t, b.w == 37 && b.h == 23 && b.rgba && !memcmp(a.rgba, b.rgba, 37 * 23 * 4),
          "RGBA pixels differ after a PNG round trip");
    pn_image_free(&b);
    /* opaque: stored as RGB (IHDR colour type 2 at byte 25), same pixels back */
    for (int p = 0; p < 37 * 23; p++) a.rgba[4 * p + 3] = 255;
    CHECK_OK(t, pn_image_write_png(&a, path));
    FILE *f = fopen(path, "rb");
    unsigned char head[32] = {0};
    CHECK(t, f && fread(head, 1, 32, f) == 32, "read PNG header");
    if (f) fclose(f);
    CHECK(t, !memcmp(head + 1, "PNG", 3) && head[24] == 8 && head[25] == 2,
          "opaque image: bit depth %d colour type %d (want 8, 2)", head[24], head[25]);
    CHECK_OK(t, pn_image_read_png(&b, path));
    CHECK(t, b.rgba && !memcmp(a.rgba, b.rgba, 37 * 23 * 4), "RGB pixels differ after a round trip");
    pn_image_free(&b);
    /* failures */
    CHECK_FAILS(t, pn_image_read_png(&b, pn_test_tmp_path(t, "missing.png")), PN_ERR_IO, "missing.png");
    const char *junk = pn_test_tmp_path(t, "junk.png");
    pn_test_write_file(t, junk, "not a png at all", 16);
    CHECK_FAILS(t, pn_image_read_png(&b, junk), PN_ERR_FORMAT, "junk.png");
    CHECK_FAILS(t, pn_image_write_png(&a, pn_test_tmp_path(t, "no/such/dir/x.png")), PN_ERR_IO, "x.png");
    CHECK_FAILS(t, pn_image_init(&b, 0, 5, NULL), PN_ERR_INVALID, "0 x 5");
    pn_image_free(&a);
}

PN_TEST(render, blit_over) {
    pn_image d, s;
    CHECK_OK(t, pn_image_init(&d, 4, 1, (uint8_t[4]){0, 0, 255, 255}));
    CHECK_OK(t, pn_image_init(&s, 3, 1, NULL));
    memcpy(s.rgba, (uint8_t[12]){255, 0, 0, 255, 255, 0, 0, 0, 255, 0, 0, 128}, 12);
    pn_image_blit(&d, &s, 1, 0);
    CHECK(t, !memcmp(px(&d, 0, 0), (uint8_t[4]){0, 0, 255, 255}, 4), "untouched pixel");
    CHECK(t, !memcmp(px(&d, 1, 0), (uint8_t[4]){255, 0, 0, 255}, 4), "opaque source copies");
    CHECK(t, !memcmp(px(&d, 2, 0), (uint8_t[4]){0, 0, 255, 255}, 4), "transparent source keeps dst");
    const uint8_t *h = px(&d, 3, 0);   /* 128/255 red over blue: (128, 0, 127) */
    CHECK(t, h[0] == 128 && h[1] == 0 && h[2] == 127 && h[3] == 255, "half over: (%d %d %d %d)",
          h[0], h[1], h[2], h[3]);
    pn_image_free(&d);
    pn_image_free(&s);
}

PN_TEST(render, font_glyphs) {
    int total = 0;
    for (int c = 32; c < 127; c++) {   /* every glyph exists; only space is empty */
        uint8_t rows[7];
        int shift, ink = 0;
        pn_font_glyph(c, rows, &shift);
        for (int r = 0; r < 7; r++) ink += __builtin_popcount(rows[r]);
        CHECK(t, (ink == 0) == (c == ' '), "glyph '%c' has %d ink pixels", c, ink);
        CHECK(t, shift == 0 || shift == 2, "glyph '%c' shift %d", c, shift);
        total += ink;
    }
    uint8_t rows[7], q[7];
    int shift, qs;
    pn_font_glyph('T', rows, &shift);
    CHECK(t, rows[0] == 0x1f && rows[1] == 0x04 && rows[6] == 0x04, "'T' rows %02x %02x", rows[0], rows[1]);
    pn_font_glyph(200, rows, &shift);
    pn_font_glyph('?', q, &qs);
    CHECK(t, !memcmp(rows, q, 7), "non-ASCII draws as '?'");
    CHECK(t, pn_text_width("abc", 2) == 34 && pn_text_width("", 3) == 0 && pn_text_height(2) == 20,
          "text metrics %d %d", pn_text_width("abc", 2), pn_text_height(2));
    /* "T" at scale 2: 5 + 6 = 11 ink pixels -> 44 image pixels, within the glyph box */
    pn_image im;
    CHECK_OK(t, pn_image_init(&im, 20, 24, (uint8_t[4]){255, 255, 255, 255}));
    pn_image_draw_text(&im, 1, 1, "T", 2, (uint8_t[3]){0, 0, 0});
    int black = 0, outside = 0;
    for (int j = 0; j < 24; j++)
        for (int i = 0; i < 20; i++)
            if (px(&im, i, j)[0] == 0) { black++; outside += i < 1 || i >= 11 || j < 1 || j >= 15; }
    CHECK(t, black == 44 && outside == 0, "'T' drew %d pixels (want 44), %d outside its box", black, outside);
    pn_image_draw_text(&im, -5, 20, "clipped", 3, (uint8_t[3]){0, 0, 0});   /* must not crash */
    pn_image_free(&im);
    CHECK(t, total > 1000, "font has %d ink pixels", total);
}

PN_TEST(render, colormaps) {
    uint8_t c[3];
    pn_colormap_rgb(PN_RENDER_VIRIDIS, 0, c);
    CHECK(t, c[0] == 0x44 && c[1] == 0x01 && c[2] == 0x54, "viridis(0) = %02x%02x%02x", c[0], c[1], c[2]);
    pn_colormap_rgb(PN_RENDER_VIRIDIS, 1, c);
    CHECK(t, c[0] == 0xfd && c[1] == 0xe7 && c[2] == 0x25, "viridis(1) = %02x%02x%02x", c[0], c[1], c[2]);
    pn_colormap_rgb(PN_RENDER_VIRIDIS, 7, c);
    CHECK(t, c[0] == 0xfd, "values above 1 clamp");
    pn_colormap_rgb(PN_RENDER_GRAY, 0.5, c);
    CHECK(t, c[0] == 128 && c[1] == 128 && c[2] == 128, "gray(0.5)");
    for (int cm = 0; cm < 3; cm++) {   /* luminance rises monotonically: maps read in grayscale */
        double prev = -1;
        int bad = 0;
        for (int k = 0; k <= 100; k++) {
            pn_colormap_rgb((pn_render_colormap)cm, k / 100.0, c);
            double y = 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
            bad += y < prev - 0.5;
            prev = y;
        }
        CHECK(t, bad == 0, "colour map %d: luminance decreases %d times", cm, bad);
    }
    uint8_t a[3], b[3];
    pn_palette_rgb(0, a);
    pn_palette_rgb(12, b);
    CHECK(t, !memcmp(a, b, 3), "palette cycles every 12");
    int distinct = 1;
    for (int i = 0; i < 12; i++)
        for (int j = 0; j < i; j++) { pn_palette_rgb(i, a); pn_palette_rgb(j, b); distinct &= memcmp(a, b, 3) != 0; }
    CHECK(t, distinct, "palette colours are distinct");
    int32_t lab[3] = {-1, 0, 13};
    uint8_t fc[9], off[3] = {1, 2, 3};
    pn_render_label_colors(fc, lab, 3, off);
    pn_palette_rgb(1, b);
    CHECK(t, !memcmp(fc, off, 3) && !memcmp(fc + 6, b, 3), "label colours");
}

PN_TEST(render, scalar_range) {
    pn_mesh m;
    CHECK_OK(t, pn_mesh_alloc(&m, 3, 1, 0));
    m.F[1] = 1; m.F[2] = 2;
    double v1[3] = {2, NAN, -1}, v2[3] = {5, 4, 3};
    pn_render_item it[3] = {{.mesh = &m}, {.mesh = &m, .vscalar = v1}, {.mesh = &m, .vscalar = v2}};
    pn_render_opts o;
    pn_render_opts_default(&o);
    double lo, hi;
    CHECK(t, pn_render_scalar_range(it, 1, &o, &lo, &hi) == 0 && lo == 0 && hi == 1, "no scalar");
    CHECK(t, pn_render_scalar_range(it, 3, &o, &lo, &hi) == 1 && lo == -1 && hi == 5,
          "auto range [%g, %g], want [-1, 5] (NaN ignored)", lo, hi);
    o.range_min = 0; o.range_max = 0.5;
    CHECK(t, pn_render_scalar_range(it, 3, &o, &lo, &hi) == 1 && lo == 0 && hi == 0.5, "explicit range");
    o.range_min = o.range_max = 0;
    double v3[3] = {7, 7, 7};
    it[2].vscalar = v3;
    pn_render_scalar_range(it + 2, 1, &o, &lo, &hi);
    CHECK(t, lo < 7 && hi > 7 && hi - lo < 1e-9, "constant field widened to [%.17g, %.17g]", lo, hi);
    double d[3];
    pn_mesh b;
    CHECK_OK(t, pn_mesh_copy(&b, &m));
    b.V[0] = 3; b.V[4] = 4;   /* vertex 0 moved by (3, 0, 0), vertex 1 by (0, 4, 0) */
    pn_render_vertex_distance(d, &b, &m);
    CHECK(t, d[0] == 3 && d[1] == 4 && d[2] == 0, "distances %g %g %g", d[0], d[1], d[2]);
    pn_mesh_free(&b);
    pn_mesh_free(&m);
}

/* A 3-panel grid in 2 columns with captions and a scalar: size = 2 panels + colour bar column by
 * 2 rows of (panel + caption band); the bar's top/bottom rows are the colour map's ends; the
 * empty fourth cell is background; captions put ink under the panels. */
PN_TEST(render, grid_layout) {
    pn_mesh m;
    CHECK_OK(t, pn_mesh_alloc(&m, 4, 2, 0));
    const double V[12] = {-1, -1, 0, 1, -1, 0, 1, 1, 0, -1, 1, 0};
    const int32_t F[6] = {0, 1, 2, 0, 2, 3};
    memcpy(m.V, V, sizeof V);
    memcpy(m.F, F, sizeof F);
    double s[4] = {0, 1, 2, 3};
    pn_render_item it[3] = {{.mesh = &m, .caption = "one"}, {.mesh = &m, .caption = "two"},
                            {.mesh = &m, .vscalar = s, .caption = "three"}};
    pn_render_opts o;
    pn_render_opts_default(&o);
    o.width = 80; o.height = 60; o.text_scale = 1;
    o.elevation_deg = 0;
    o.colorbar_label = "err";
    pn_image im;
    CHECK_OK(t, pn_render_grid_image(&im, it, 3, 2, &o));
    int cap_h = 10 + 4;
    CHECK(t, im.h == 2 * (60 + cap_h), "height %d, want %d", im.h, 2 * (60 + cap_h));
    int cb_w = im.w - 160;
    CHECK(t, cb_w > 20 && cb_w < 80, "colour bar column is %d px wide", cb_w);
    /* bar: x0 = 160 + 6, y0 = (60 - 42) / 2 = 9, height 42, width 8 */
    uint8_t top[3], bot[3];
    pn_colormap_rgb(PN_RENDER_VIRIDIS, 1, top);
    pn_colormap_rgb(PN_RENDER_VIRIDIS, 0, bot);
    CHECK(t, !memcmp(px(&im, 166 + 4, 9), top, 3) && !memcmp(px(&im, 166 + 4, 9 + 41), bot, 3),
          "colour bar ends: top (%d %d %d)", px(&im, 170, 9)[0], px(&im, 170, 9)[1], px(&im, 170, 9)[2]);
    int bg_cell = 1, ink = 0;
    for (int j = 60 + cap_h; j < im.h; j++)
        for (int i = 80; i < 160; i++) bg_cell &= !memcmp(px(&im, i, j), o.background, 4);
    CHECK(t, bg_cell, "the empty cell is background");
    for (int j = 60; j < 60 + cap_h; j++)
        for (int i = 0; i < 80; i++) ink += !memcmp(px(&im, i, j), o.text_rgb, 3);
    CHECK(t, ink > 10, "caption 'one' drew %d pixels", ink);
    pn_image_free(&im);
    CHECK_FAILS(t, pn_render_grid_image(&im, it, 0, 1, &o), PN_ERR_INVALID, "nothing to render");
    pn_mesh_free(&m);
}

/* Transparent background: alpha 0 where nothing projects, 255 inside, partial on anti-aliased
 * edges; the RGBA PNG keeps it. */
PN_TEST(render, transparent_background) {
    pn_mesh m;
    CHECK_OK(t, pn_mesh_alloc(&m, 3, 1, 0));
    const double V[9] = {-1, -1, 0, 1, -1, 0, 0, 1, 0};
    memcpy(m.V, V, sizeof V);
    m.F[1] = 1; m.F[2] = 2;
    pn_render_opts o;
    pn_render_opts_default(&o);
    o.width = o.height = 40;
    o.background[3] = 0;
    o.elevation_deg = 0;
    pn_render_item it = {.mesh = &m};
    pn_image im, back;
    CHECK_OK(t, pn_render_grid_image(&im, &it, 1, 1, &o));
    int n0 = 0, n255 = 0, partial = 0;
    for (int p = 0; p < 40 * 40; p++) {
        int a = im.rgba[4 * p + 3];
        n0 += a == 0; n255 += a == 255; partial += a > 0 && a < 255;
    }
    CHECK(t, px(&im, 0, 0)[3] == 0 && px(&im, 20, 25)[3] == 255 && partial > 10,
          "alpha: %d clear, %d opaque, %d partial", n0, n255, partial);
    const char *path = pn_test_tmp_path(t, "clear.png");
    CHECK_OK(t, pn_image_write_png(&im, path));
    CHECK_OK(t, pn_image_read_png(&back, path));
    CHECK(t, back.rgba && !memcmp(back.rgba, im.rgba, 40 * 40 * 4), "RGBA PNG keeps alpha");
    pn_image_free(&back);
    pn_image_free(&im);
    pn_mesh_free(&m);
}

/* The convenience figures: compare has 4 captioned panels plus a colour-bar column and checks
 * vertex counts; the masked strip shows the mask colour (unlit) in every panel and checks face
 * counts. */
PN_TEST(render, compare_and_masked_strip) {
    pn_mesh a, b;
    CHECK_OK(t, pn_mesh_alloc(&a, 4, 2, 0));
    const double V[12] = {-1, -1, 0, 1, -1, 0, 1, 1, 0, -1, 1, 0};
    const int32_t F[6] = {0, 1, 2, 0, 2, 3};
    memcpy(a.V, V, sizeof V);
    memcpy(a.F, F, sizeof F);
    CHECK_OK(t, pn_mesh_copy(&b, &a));
    b.V[2] = 0.25;   /* one corner off by 0.25 */
    pn_render_opts o;
    pn_render_opts_default(&o);
    o.width = 50; o.height = 40; o.text_scale = 1; o.elevation_deg = 0;
    const char *path = pn_test_tmp_path(t, "cmp.png");
    CHECK_OK(t, pn_render_compare(path, &a, &a, &b, &o));
    pn_image im;
    CHECK_OK(t, pn_image_read_png(&im, path));
    CHECK(t, im.rgba && im.w > 200 && im.h == 40 + 14, "compare figure is %d x %d", im.w, im.h);
    pn_image_free(&im);
    pn_mesh c;
    CHECK_OK(t, pn_mesh_alloc(&c, 3, 1, 0));
    CHECK_FAILS(t, pn_render_compare(path, &a, &a, &c, &o), PN_ERR_INVALID, "prediction has 3 vertices");
    uint8_t mask[2] = {1, 0}, red[3] = {255, 0, 0};
    const pn_mesh *ms[3] = {&a, &b, &a};
    const char *caps[3] = {"t=0", "t=.5", "t=1"};
    o.shading = PN_RENDER_UNLIT;
    o.supersample = 1;
    CHECK_OK(t, pn_render_masked_strip(path, ms, caps, 3, mask, red, &o));
    CHECK_OK(t, pn_image_read_png(&im, path));
    int per[3] = {0, 0, 0};
    for (int j = 0; im.rgba && j < 40; j++)
        for (int i = 0; i < 150; i++) {
            const uint8_t *q = im.rgba + 4 * ((size_t)j * im.w + i);
            per[i / 50] += q[0] == 255 && q[1] == 0 && q[2] == 0;
        }
    CHECK(t, per[0] > 50 && per[1] > 50 && per[2] > 50, "mask pixels per panel %d %d %d", per[0], per[1], per[2]);
    pn_image_free(&im);
    const pn_mesh *bad[2] = {&a, &c};
    CHECK_FAILS(t, pn_render_masked_strip(path, bad, NULL, 2, mask, red, &o), PN_ERR_INVALID, "mesh 1 has 1 faces");
    pn_mesh_free(&a);
    pn_mesh_free(&b);
    pn_mesh_free(&c);
}
