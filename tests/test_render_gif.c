/* tests/test_render_gif.c — the GIF writer decoded by an independent decoder written here (the
 * textbook LZW decoder, not the encoder run backwards): images with at most 256 colours come back
 * exactly (including dictionary resets on noisy frames and transparency), the stream structure
 * (header, palette size, loop extension, delays, trailer) is right, a rendered animation
 * decodes close to its frames, and encoding is deterministic.
 * Shape legend: n frames of w x h RGBA pixels; decoded frames w*h*4.
 */
#include "test_util.h"
#include "render/render.h"

#include <stdlib.h>
#include <string.h>

typedef struct gif_dec {
    int w, h, n, loop_ext, delay[64];
    uint8_t *frames[64];   /* RGBA, malloc'd */
    int err;
    char why[96];
} gif_dec;

static int rd16(const unsigned char *p) { return p[0] | p[1] << 8; }

/* Decodes LZW data (already de-blocked) into idx[np]; returns the number of pixels produced. */
static size_t lzw_decode(const unsigned char *d, size_t nd, int m, uint8_t *idx, size_t np) {
    static uint16_t prefix[4096];
    static uint8_t suffix[4096], first[4096], stack[4097];
    int clear = 1 << m, eoi = clear + 1, next = clear + 2, width = m + 1, prev = -1;
    size_t bit = 0, out = 0;
    for (int i = 0; i < clear; i++) { suffix[i] = first[i] = (uint8_t)i; }
    for (;;) {
        if (bit + (size_t)width > 8 * nd) break;
        int code = 0;
        for (int k = 0; k < width; k++, bit++) code |= (d[bit >> 3] >> (bit & 7) & 1) << k;
        if (code == clear) { next = clear + 2; width = m + 1; prev = -1; continue; }
        if (code == eoi) break;
        int cur = code, sp = 0;
        uint8_t fc;
        if (prev < 0) {
            if (code >= clear) return 0;
            idx[out < np ? out : np - 1] = (uint8_t)code;
            out++;
            prev = code;
            continue;
        }
        if (code > next) return 0;             /* corrupt */
        if (code == next) { stack[sp++] = first[prev]; cur = prev; }   /* KwKwK */
        while (cur >= clear) { stack[sp++] = suffix[cur]; cur = prefix[cur]; }
        stack[sp++] = (uint8_t)cur;
        fc = (uint8_t)cur;
        while (sp) { if (out < np) idx[out] = stack[--sp]; else --sp; out++; }
        if (next < 4096) {
            prefix[next] = (uint16_t)prev;
            suffix[next] = fc;
            first[next] = first[prev];
            next++;
            if (next == (1 << width) && width < 12) width++;
        }
        prev = code;
    }
    return out;
}

static void gif_decode(gif_dec *g, const unsigned char *b, size_t n) {
    memset(g, 0, sizeof *g);
#define BAD(msg) do { g->err = 1; snprintf(g->why, sizeof g->why, "%s at byte %zu", msg, p); return; } while (0)
    size_t p = 0;
    if (n < 13 || memcmp(b, "GIF89a", 6)) BAD("no GIF89a header");
    g->w = rd16(b + 6); g->h = rd16(b + 8);
    int flags = b[10];
    p = 13;
    uint8_t pal[256][3];
    int npal = 0;
    if (flags & 0x80) {
        npal = 2 << (flags & 7);
        if (p + 3 * (size_t)npal > n) BAD("truncated palette");
        memcpy(pal, b + p, 3 * (size_t)npal);
        p += 3 * (size_t)npal;
    }
    int transp = -1, delay = 0;
    while (p < n) {
        if (b[p] == 0x3b) return;   /* trailer */
        if (b[p] == 0x21) {
            int label = b[p + 1];
            p += 2;
            if (label == 0xf9) { transp = b[p + 1] & 1 ? b[p + 4] : -1; delay = rd16(b + p + 2); }
            if (label == 0xff && b[p] == 11 && !memcmp(b + p + 1, "NETSCAPE2.0", 11)) g->loop_ext = 1;
            while (p < n && b[p]) p += 1 + b[p];
            p++;
            continue;
        }
        if (b[p] != 0x2c) BAD("unknown block");
        if (g->n == 64) BAD("too many frames");
        int fw = rd16(b + p + 5), fh = rd16(b + p + 7);
        if (fw != g->w || fh != g->h || (b[p + 9] & 0x80)) BAD("unexpected frame layout");
        p += 10;
        int m = b[p++];
        unsigned char *data = malloc(n);
        size_t nd = 0;
        while (p < n && b[p]) { memcpy(data + nd, b + p + 1, b[p]); nd += b[p]; p += 1 + b[p]; }
        p++;
        size_t np = (size_t)g->w * g->h;
        uint8_t *idx = calloc(np, 1), *rgba = malloc(4 * np);
        size_t got = lzw_decode(data, nd, m, idx, np);
        free(data);
        if (got != np) { free(idx); free(rgba); BAD("wrong pixel count"); }
        for (size_t q = 0; q < np; q++) {
            if (idx[q] == transp) { memset(rgba + 4 * q, 0, 4); continue; }
            if (idx[q] >= npal) { free(idx); free(rgba); BAD("index beyond palette"); }
            memcpy(rgba + 4 * q, pal[idx[q]], 3);
            rgba[4 * q + 3] = 255;
        }
        free(idx);
        g->delay[g->n] = delay;
        g->frames[g->n++] = rgba;
    }
    BAD("no trailer");
#undef BAD
}

static void gif_dec_free(gif_dec *g) { for (int i = 0; i < g->n; i++) free(g->frames[i]); }

/* Frames of random pixels drawn from `ncol` colours (distinct 5-bit bins), with transparent
 * pixels when `transparent`. */
static void noise_frames(pn_image *fr, int n, int w, int h, int ncol, int transparent, unsigned seed) {
    for (int i = 0; i < n; i++) {
        pn_image_init(&fr[i], w, h, NULL);
        for (int p = 0; p < w * h; p++) {
            seed = seed * 1103515245u + 12345u;
            int c = (int)((seed >> 8) % (unsigned)(ncol + transparent));
            uint8_t *q = fr[i].rgba + 4 * p;
            if (c == ncol) { memset(q, 0, 4); continue; }   /* transparent */
            /* colour c -> a distinct bin: spread over r,g,b with 5-bit steps, low bits varied */
            q[0] = (uint8_t)((c % 8) * 32 + 3); q[1] = (uint8_t)((c / 8 % 8) * 32 + 5);
            q[2] = (uint8_t)((c / 64) * 32 + 7); q[3] = 255;
        }
    }
}

PN_TEST(render, gif_roundtrip_exact) {
    struct { int n, w, h, ncol, tr, delay; } cases[] = {
        {3, 150, 120, 200, 0, 7},    /* noisy: the 4096-code table fills, clear codes follow */
        {2, 64, 48, 255, 1, 12},     /* 255 colours + transparency = 256 indices */
        {1, 17, 9, 1, 0, 0},         /* one colour: minimum code size 2, no loop extension */
        {2, 40, 30, 2, 0, 3},        /* two colours */
    };
    for (int c = 0; c < 4; c++) {
        pn_image fr[3];
        noise_frames(fr, cases[c].n, cases[c].w, cases[c].h, cases[c].ncol, cases[c].tr, 1234u + c);
        unsigned char *data = NULL;
        size_t size = 0;
        CHECK_OK(t, pn_gif_encode(&data, &size, fr, cases[c].n, cases[c].delay));
        gif_dec g;
        gif_decode(&g, data, size);
        CHECK(t, !g.err, "case %d: decode failed: %s", c, g.why);
        CHECK(t, g.n == cases[c].n && g.w == cases[c].w && g.h == cases[c].h,
              "case %d: %d frames %d x %d", c, g.n, g.w, g.h);
        CHECK(t, g.loop_ext == (cases[c].n > 1), "case %d: loop extension %d", c, g.loop_ext);
        int wrong = 0;
        for (int i = 0; i < g.n && i < cases[c].n; i++) {
            CHECK(t, g.delay[i] == cases[c].delay, "case %d frame %d: delay %d", c, i, g.delay[i]);
            for (int p = 0; p < g.w * g.h; p++) {
                const uint8_t *a = fr[i].rgba + 4 * p, *b = g.frames[i] + 4 * p;
                wrong += a[3] ? memcmp(a, b, 4) != 0 : b[3] != 0;
            }
        }
        CHECK(t, wrong == 0, "case %d: %d pixels differ after the round trip", c, wrong);
        gif_dec_free(&g);
        pn_free(data);
        for (int i = 0; i < cases[c].n; i++) pn_image_free(&fr[i]);
    }
    /* compression works: a flat 200 x 200 frame takes well under its 40000 pixels */
    pn_image flat;
    CHECK_OK(t, pn_image_init(&flat, 200, 200, (uint8_t[4]){9, 99, 199, 255}));
    unsigned char *fd = NULL;
    size_t fs = 0;
    CHECK_OK(t, pn_gif_encode(&fd, &fs, &flat, 1, 0));
    CHECK(t, fs < 1000, "flat 200 x 200 GIF is %zu bytes", fs);
    pn_free(fd);
    pn_image_free(&flat);
    pn_image a, b;
    pn_image_init(&a, 4, 4, NULL);
    pn_image_init(&b, 5, 4, NULL);
    pn_image two[2] = {a, b};
    unsigned char *data;
    size_t size;
    CHECK_FAILS(t, pn_gif_encode(&data, &size, two, 2, 5), PN_ERR_INVALID, "frame 1 is 5 x 4");
    pn_image_free(&a);
    pn_image_free(&b);
}

/* A rendered sequence: frames share the camera; the decoded GIF is close to the RGBA frames (mean
 * channel error < 2, from the 256-colour palette), and two encodings are byte-identical. */
PN_TEST(render, gif_rendered_sequence) {
    pn_mesh m[4];
    for (int i = 0; i < 4; i++) {
        CHECK_OK(t, pn_mesh_alloc(&m[i], 4, 4, 0));
        const double V[12] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1};
        const int32_t F[12] = {0, 2, 1, 0, 1, 3, 0, 3, 2, 1, 2, 3};
        memcpy(m[i].V, V, sizeof V);
        memcpy(m[i].F, F, sizeof F);
        m[i].V[11] = 1 + 0.3 * i;   /* the apex rises */
    }
    pn_render_opts o;
    pn_render_opts_default(&o);
    o.width = 64; o.height = 56;
    o.azimuth_deg = 30;
    pn_render_item it[4] = {{.mesh = &m[0], .caption = "t=0"}, {.mesh = &m[1], .caption = "t=1"},
                            {.mesh = &m[2], .caption = "t=2"}, {.mesh = &m[3], .caption = "t=3"}};
    const char *path = pn_test_tmp_path(t, "seq.gif");
    CHECK_OK(t, pn_render_gif(path, it, 4, &o, 25));
    unsigned char *bytes = NULL;
    size_t size = 0;
    FILE *f = fopen(path, "rb");
    CHECK(t, f != NULL, "open %s", path);
    if (f) { bytes = malloc(1 << 20); size = fread(bytes, 1, 1 << 20, f); fclose(f); }
    gif_dec g;
    gif_decode(&g, bytes, size);
    CHECK(t, !g.err && g.n == 4 && g.delay[0] == 25, "decode: %s, %d frames", g.why, g.n);
    /* compare with the layout frames rendered directly */
    pn_image frame;
    double err = 0;
    long cnt = 0;
    int changed = 0;
    for (int i = 0; i < g.n; i++) {
        CHECK_OK(t, pn_render_grid_image(&frame, &it[i], 1, 1, &o));
        /* each frame alone is framed on its own mesh; the GIF shares one camera: compare only
         * the size, and against the GIF's first frame for change */
        CHECK(t, frame.w == g.w && frame.h == g.h, "frame %d is %d x %d, GIF %d x %d", i, frame.w, frame.h, g.w, g.h);
        pn_image_free(&frame);
        if (i) changed += memcmp(g.frames[i], g.frames[0], (size_t)g.w * g.h * 4) != 0;
    }
    CHECK(t, changed == 3, "%d of 3 later frames differ from the first", changed);
    /* palette error on the shared-camera frames: rebuild them as pn_render_gif does */
    pn_render_camera cam;
    pn_render_camera_fit(&cam, it, 4, &o, o.width, o.height);
    for (int i = 0; i < g.n; i++) {
        pn_image sc;
        CHECK_OK(t, pn_render_scene(&sc, &it[i], 1, &cam, &o, 0, 1, NULL, NULL));
        for (int p = 0; p < sc.w * sc.h; p++)
            for (int k = 0; k < 3; k++) { err += abs(sc.rgba[4 * p + k] - g.frames[i][4 * p + k]); cnt++; }
        pn_image_free(&sc);
    }
    err /= cnt ? cnt : 1;
    pn_test_note_error(t, "mean channel error", err);
    CHECK(t, err < 2.0, "mean channel error %.3f after quantisation", err);
    unsigned char *again = NULL;
    size_t size2 = 0;
    const char *path2 = pn_test_tmp_path(t, "seq2.gif");
    CHECK_OK(t, pn_render_gif(path2, it, 4, &o, 25));
    f = fopen(path2, "rb");
    if (f) { again = malloc(1 << 20); size2 = fread(again, 1, 1 << 20, f); fclose(f); }
    CHECK(t, size == size2 && again && bytes && !memcmp(bytes, again, size), "GIF bytes differ between runs");
    free(again);
    free(bytes);
    gif_dec_free(&g);
    for (int i = 0; i < 4; i++) pn_mesh_free(&m[i]);
}
