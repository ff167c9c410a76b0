/* src/render/colormap.c — colour maps for scalar fields, the qualitative palette, mask and label
 * colours, per-vertex distance fields, and the default rendering options.
 *
 * A colour map is a table of 11 stops at t = 0, 0.1, ..., 1 (the published stop colours of
 * matplotlib's viridis and magma, which are perceptually uniform), linearly interpolated in RGB.
 * Shape legend: nv vertices, nf faces; colours are RGB triples of uint8.
 */
#include "render/render.h"

#include <math.h>
#include <string.h>

static const uint8_t viridis[11][3] = {
    {0x44, 0x01, 0x54}, {0x48, 0x24, 0x75}, {0x41, 0x44, 0x87}, {0x35, 0x5f, 0x8d},
    {0x2a, 0x78, 0x8e}, {0x21, 0x91, 0x8c}, {0x22, 0xa8, 0x84}, {0x44, 0xbf, 0x70},
    {0x7a, 0xd1, 0x51}, {0xbd, 0xdf, 0x26}, {0xfd, 0xe7, 0x25},
};
static const uint8_t magma[11][3] = {
    {0x00, 0x00, 0x04}, {0x14, 0x0e, 0x36}, {0x3b, 0x0f, 0x70}, {0x64, 0x1a, 0x80},
    {0x8c, 0x29, 0x81}, {0xb7, 0x37, 0x79}, {0xde, 0x49, 0x68}, {0xf7, 0x70, 0x5c},
    {0xfe, 0x9f, 0x6d}, {0xfe, 0xcf, 0x92}, {0xfc, 0xfd, 0xbf},
};

/* Okabe-Ito (colour-blind safe, without black) then further distinct hues. */
static const uint8_t palette[12][3] = {
    {230, 159, 0},   {86, 180, 233},  {0, 158, 115},   {240, 228, 66},
    {0, 114, 178},   {213, 94, 0},    {204, 121, 167}, {140, 86, 75},
    {188, 189, 34},  {23, 190, 207},  {148, 103, 189}, {127, 127, 127},
};

void pn_colormap_rgb(pn_render_colormap cm, double t, uint8_t rgb[3]) {
    if (isnan(t)) { rgb[0] = rgb[1] = rgb[2] = 128; return; }
    t = t < 0 ? 0 : t > 1 ? 1 : t;
    if (cm == PN_RENDER_GRAY) {
        rgb[0] = rgb[1] = rgb[2] = (uint8_t)lround(255.0 * t);
        return;
    }
    const uint8_t (*tab)[3] = cm == PN_RENDER_MAGMA ? magma : viridis;
    double x = t * 10.0;
    int i = (int)x;
    if (i > 9) i = 9;
    double u = x - i;
    for (int k = 0; k < 3; k++)
        rgb[k] = (uint8_t)lround(tab[i][k] + u * ((double)tab[i + 1][k] - tab[i][k]));
}

void pn_palette_rgb(int k, uint8_t rgb[3]) {
    k %= 12;
    if (k < 0) k += 12;
    memcpy(rgb, palette[k], 3);
}

void pn_render_mask_colors(uint8_t *fcolor, const uint8_t *mask, int nf, const uint8_t on_rgb[3],
                           const uint8_t off_rgb[3]) {
    for (int f = 0; f < nf; f++) memcpy(fcolor + 3 * f, mask[f] ? on_rgb : off_rgb, 3);
}

void pn_render_label_colors(uint8_t *fcolor, const int32_t *labels, int nf,
                            const uint8_t off_rgb[3]) {
    for (int f = 0; f < nf; f++) {
        if (labels[f] < 0) memcpy(fcolor + 3 * f, off_rgb, 3);
        else pn_palette_rgb(labels[f], fcolor + 3 * f);
    }
}

void pn_render_vertex_distance(double *d, const pn_mesh *a, const pn_mesh *b) {
    PN_ASSERT(a->nv == b->nv);
    for (int i = 0; i < a->nv; i++) {
        double dx = a->V[3 * i] - b->V[3 * i], dy = a->V[3 * i + 1] - b->V[3 * i + 1];
        double dz = a->V[3 * i + 2] - b->V[3 * i + 2];
        d[i] = sqrt(dx * dx + dy * dy + dz * dz);
    }
}

void pn_render_opts_default(pn_render_opts *o) {
    memset(o, 0, sizeof *o);
    o->width = o->height = 480;
    o->supersample = 3;
    o->azimuth_deg = 0;
    o->elevation_deg = 10;
    o->up_axis = 1;
    o->fov_deg = 20;
    o->margin = 0.04;
    o->shading = PN_RENDER_SMOOTH;
    o->wire_width = 1.0;
    o->wire_rgb[0] = o->wire_rgb[1] = o->wire_rgb[2] = 60;
    memcpy(o->background, (uint8_t[4]){255, 255, 255, 255}, 4);
    memcpy(o->base_rgb, (uint8_t[3]){205, 200, 190}, 3);
    memcpy(o->text_rgb, (uint8_t[3]){30, 30, 30}, 3);
    o->ambient = 0.30;
    o->diffuse = 0.70;
    o->specular = 0.12;
    o->shininess = 40;
    o->light_dir[0] = -0.35;
    o->light_dir[1] = 0.45;
    o->light_dir[2] = 1.0;
    o->colormap = PN_RENDER_VIRIDIS;
    o->colorbar = 1;
    o->text_scale = 2;
}
