/* src/render/image.c — RGBA images: allocation, rectangles, compositing, PNG files (libpng).
 *
 * Compositing is the "over" operator on straight alpha:  a = as + ad (1 - as),
 * c = (cs as + cd ad (1 - as)) / a, in 8-bit integers with rounding (exact where as = 255).
 * Shape legend: w x h pixels, rgba w*h*4 bytes, row-major, top row first.
 */
#include "render/render.h"
#include "core/fileio.h"

#include <errno.h>
#include <png.h>
#include <stdio.h>
#include <string.h>

pn_status pn_image_init(pn_image *im, int w, int h, const uint8_t rgba[4]) {
    memset(im, 0, sizeof *im);
    if (w < 1 || h < 1 || w > 32768 || h > 32768)
        return PN_FAIL(PN_ERR_INVALID, "image size %d x %d is outside [1, 32768]", w, h);
    im->rgba = pn_malloc_array((size_t)w * (size_t)h, 4);
    if (!im->rgba) return PN_ERR_NOMEM;
    im->w = w;
    im->h = h;
    static const uint8_t clear[4] = {0, 0, 0, 0};
    pn_image_fill_rect(im, 0, 0, w, h, rgba ? rgba : clear);
    return PN_OK;
}

void pn_image_free(pn_image *im) {
    if (!im) return;
    pn_free(im->rgba);
    memset(im, 0, sizeof *im);
}

void pn_image_fill_rect(pn_image *im, int x, int y, int w, int h, const uint8_t rgba[4]) {
    int x0 = x < 0 ? 0 : x, y0 = y < 0 ? 0 : y;
    int x1 = x + w > im->w ? im->w : x + w, y1 = y + h > im->h ? im->h : y + h;
    for (int j = y0; j < y1; j++)
        for (int i = x0; i < x1; i++) memcpy(im->rgba + 4 * ((size_t)j * im->w + i), rgba, 4);
}

/* d = s over d (straight alpha, 8-bit, rounded). */
static void over(uint8_t *d, const uint8_t *s) {
    unsigned as = s[3], ad = d[3];
    if (as == 255 || ad == 0) { memcpy(d, s, 4); return; }
    if (as == 0) return;
    unsigned adw = ad * (255 - as);                  /* ad (1 - as), scaled by 255^2 */
    unsigned a = as * 255 + adw;                     /* result alpha, scaled by 255^2 */
    for (int k = 0; k < 3; k++)
        d[k] = (uint8_t)((s[k] * as * 255u + d[k] * adw + a / 2) / a);
    d[3] = (uint8_t)((a + 127) / 255);
}

void pn_image_blit(pn_image *dst, const pn_image *src, int x, int y) {
    for (int j = 0; j < src->h; j++) {
        int dj = y + j;
        if (dj < 0 || dj >= dst->h) continue;
        for (int i = 0; i < src->w; i++) {
            int di = x + i;
            if (di < 0 || di >= dst->w) continue;
            over(dst->rgba + 4 * ((size_t)dj * dst->w + di), src->rgba + 4 * ((size_t)j * src->w + i));
        }
    }
}

pn_status pn_image_write_png(const pn_image *im, const char *path) {
    PN_ASSERT(im && im->rgba && im->w > 0 && im->h > 0);
    size_t np = (size_t)im->w * im->h;
    int opaque = 1;
    for (size_t p = 0; p < np && opaque; p++) opaque = im->rgba[4 * p + 3] == 255;
    uint8_t *rgb = NULL;
    const uint8_t *buf = im->rgba;
    if (opaque) {   /* a smaller file and the same pixels */
        rgb = pn_malloc_array(np, 3);
        if (!rgb) return PN_ERR_NOMEM;
        for (size_t p = 0; p < np; p++) memcpy(rgb + 3 * p, im->rgba + 4 * p, 3);
        buf = rgb;
    }
    pn_atomic_file a;
    pn_status s = pn_atomic_open(&a, path);
    if (s != PN_OK) { pn_free(rgb); return s; }
    png_image pi;
    memset(&pi, 0, sizeof pi);
    pi.version = PNG_IMAGE_VERSION;
    pi.width = (png_uint_32)im->w;
    pi.height = (png_uint_32)im->h;
    pi.format = opaque ? PNG_FORMAT_RGB : PNG_FORMAT_RGBA;
    int ok = png_image_write_to_stdio(&pi, a.f, 0, buf, 0, NULL);
    pn_free(rgb);
    if (!ok) {
        s = PN_FAIL(PN_ERR_IO, "%s: PNG write failed: %s", path, pi.message);
        png_image_free(&pi);
        pn_atomic_abort(&a);
        return s;
    }
    return pn_atomic_commit(&a);
}

pn_status pn_image_read_png(pn_image *im, const char *path) {
    memset(im, 0, sizeof *im);
    png_image pi;
    memset(&pi, 0, sizeof pi);
    pi.version = PNG_IMAGE_VERSION;
    FILE *f = fopen(path, "rb");
    if (!f) return PN_FAIL(PN_ERR_IO, "%s: cannot open: %s", path, strerror(errno));
    pn_status s;
    if (!png_image_begin_read_from_stdio(&pi, f)) {
        s = PN_FAIL(PN_ERR_FORMAT, "%s: not a readable PNG: %s", path, pi.message);
        goto done;
    }
    pi.format = PNG_FORMAT_RGBA;
    if ((s = pn_image_init(im, (int)pi.width, (int)pi.height, NULL)) != PN_OK) goto done;
    if (!png_image_finish_read(&pi, NULL, im->rgba, 0, NULL)) {
        s = PN_FAIL(PN_ERR_FORMAT, "%s: not a readable PNG: %s", path, pi.message);
        pn_image_free(im);
    }
done:
    png_image_free(&pi);
    fclose(f);
    return s;
}
