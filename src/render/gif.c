/* src/render/gif.c — animated GIF89a writer: median-cut palette and an LZW encoder of our own.
 *
 * Palette: a histogram of the opaque pixels of all frames on 5 bits per channel (32768 bins, with
 * the exact colour sums), cut recursively (median cut) into at most 256 boxes (255 when some
 * pixel is transparent): the box with the largest count x channel range is split along its widest
 * channel at the pixel-count median.  A box's colour is the mean of its pixels; a pixel takes the
 * index of its bin's box.  LZW (GIF flavour): codes of m+1..12 bits, LSB first, clear code 2^m,
 * end code 2^m + 1; the code width grows when the entry just added is 2^width, and a clear code
 * resets the table when it is full (4096 codes).
 * Shape legend: n frames of w x h RGBA pixels; idx w*h palette indices; bins 2^15.
 */
#include "render/render.h"
#include "core/fileio.h"

#include <stdlib.h>
#include <string.h>

#define NBIN 32768

typedef struct bytes { unsigned char *p; size_t n, cap; int bad; } bytes;

static void put(bytes *b, const void *src, size_t n) {
    if (b->bad) return;
    if (b->n + n > b->cap) {
        size_t cap = b->cap ? b->cap : 4096;
        while (cap < b->n + n) cap *= 2;
        unsigned char *q = pn_realloc(b->p, cap);
        if (!q) { b->bad = 1; return; }
        b->p = q;
        b->cap = cap;
    }
    memcpy(b->p + b->n, src, n);
    b->n += n;
}
static void put1(bytes *b, unsigned v) { unsigned char c = (unsigned char)v; put(b, &c, 1); }
static void put2(bytes *b, unsigned v) { put1(b, v & 0xff); put1(b, v >> 8 & 0xff); }

/* ---- palette (median cut) --------------------------------------------------------------------- */

static int bin_of(const uint8_t *c) { return (c[0] >> 3) << 10 | (c[1] >> 3) << 5 | c[2] >> 3; }
static int chan(int bin, int k) { return bin >> (10 - 5 * k) & 31; }

typedef struct box { int start, end; uint64_t count; int range, axis; } box;

static int cmp_u32(const void *a, const void *b) {
    uint32_t x = *(const uint32_t *)a, y = *(const uint32_t *)b;
    return (x > y) - (x < y);
}

static void box_measure(box *bx, const int *bins, const uint64_t *cnt) {
    int lo[3] = {31, 31, 31}, hi[3] = {0, 0, 0};
    bx->count = 0;
    for (int i = bx->start; i < bx->end; i++) {
        bx->count += cnt[bins[i]];
        for (int k = 0; k < 3; k++) {
            int v = chan(bins[i], k);
            if (v < lo[k]) lo[k] = v;
            if (v > hi[k]) hi[k] = v;
        }
    }
    bx->axis = 0;
    bx->range = hi[0] - lo[0];
    for (int k = 1; k < 3; k++)
        if (hi[k] - lo[k] > bx->range) { bx->range = hi[k] - lo[k]; bx->axis = k; }
}

/* Builds pal (ncol x 3) and lut (bin -> index) from the histogram. */
static pn_status median_cut(const uint64_t *cnt, const uint64_t (*sum)[3], int maxcol,
                            uint8_t pal[256][3], int *ncol, uint8_t *lut) {
    int nb = 0;
    for (int b = 0; b < NBIN; b++) nb += cnt[b] > 0;
    int *bins = pn_malloc_array((size_t)(nb ? nb : 1), sizeof *bins);
    uint32_t *keys = pn_malloc_array((size_t)(nb ? nb : 1), sizeof *keys);
    box *boxes = pn_malloc_array(256, sizeof *boxes);
    if (!bins || !keys || !boxes) { pn_free(bins); pn_free(keys); pn_free(boxes); return PN_ERR_NOMEM; }
    nb = 0;
    for (int b = 0; b < NBIN; b++) if (cnt[b]) bins[nb++] = b;
    int nbox = 0;
    if (nb) {
        boxes[0] = (box){0, nb, 0, 0, 0};
        box_measure(&boxes[0], bins, cnt);
        nbox = 1;
    }
    while (nbox < maxcol) {
        int best = -1;
        double pri = -1;
        for (int i = 0; i < nbox; i++) {
            if (boxes[i].end - boxes[i].start < 2) continue;
            double p = (double)boxes[i].count * (boxes[i].range + 1);
            if (p > pri) { pri = p; best = i; }
        }
        if (best < 0) break;
        box *bx = &boxes[best];
        for (int i = bx->start; i < bx->end; i++)
            keys[i] = (uint32_t)chan(bins[i], bx->axis) << 15 | (uint32_t)bins[i];
        qsort(keys + bx->start, (size_t)(bx->end - bx->start), sizeof *keys, cmp_u32);
        for (int i = bx->start; i < bx->end; i++) bins[i] = (int)(keys[i] & 0x7fff);
        uint64_t acc = 0;
        int k = bx->start;
        while (k < bx->end - 1) {
            acc += cnt[bins[k]];
            k++;
            if (2 * acc >= bx->count) break;
        }
        box right = {k, bx->end, 0, 0, 0};
        bx->end = k;
        box_measure(bx, bins, cnt);
        box_measure(&right, bins, cnt);
        boxes[nbox++] = right;
    }
    for (int i = 0; i < nbox; i++) {
        uint64_t s[3] = {0, 0, 0}, c = 0;
        for (int j = boxes[i].start; j < boxes[i].end; j++) {
            for (int k = 0; k < 3; k++) s[k] += sum[bins[j]][k];
            c += cnt[bins[j]];
            lut[bins[j]] = (uint8_t)i;
        }
        for (int k = 0; k < 3; k++) pal[i][k] = (uint8_t)((s[k] + c / 2) / c);
    }
    *ncol = nbox;
    pn_free(bins);
    pn_free(keys);
    pn_free(boxes);
    return PN_OK;
}

/* ---- LZW ------------------------------------------------------------------------------------------ */

#define HSIZE 8192

typedef struct lzw {
    bytes *out;
    unsigned char block[255];
    int nblock;
    uint32_t acc;
    int nacc;
    int32_t hkey[HSIZE];
    uint16_t hcode[HSIZE];
} lzw;

static void emit_byte(lzw *z, unsigned v) {
    z->block[z->nblock++] = (unsigned char)v;
    if (z->nblock == 255) { put1(z->out, 255); put(z->out, z->block, 255); z->nblock = 0; }
}
static void emit_code(lzw *z, unsigned code, int width) {
    z->acc |= (uint32_t)code << z->nacc;
    z->nacc += width;
    while (z->nacc >= 8) { emit_byte(z, z->acc & 0xff); z->acc >>= 8; z->nacc -= 8; }
}
static unsigned hslot(int32_t key) { return ((uint32_t)key * 2654435761u) >> (32 - 13); }

/* Compresses idx[0..np) (values < 2^m) as GIF image data sub-blocks (after the min-code byte). */
static void lzw_encode(lzw *z, const uint8_t *idx, size_t np, int m) {
    unsigned clear = 1u << m, eoi = clear + 1, next = clear + 2;
    int width = m + 1;
    z->nblock = 0;
    z->acc = 0;
    z->nacc = 0;
    memset(z->hkey, 0xff, sizeof z->hkey);
    emit_code(z, clear, width);
    unsigned cur = idx[0];
    for (size_t i = 1; i < np; i++) {
        unsigned c = idx[i];
        int32_t key = (int32_t)(cur << 8 | c);
        unsigned h = hslot(key);
        while (z->hkey[h] != -1 && z->hkey[h] != key) h = (h + 1) & (HSIZE - 1);
        if (z->hkey[h] == key) { cur = z->hcode[h]; continue; }
        emit_code(z, cur, width);
        if (next < 4096) {
            z->hkey[h] = key;
            z->hcode[h] = (uint16_t)next;
            if (next == (1u << width) && width < 12) width++;
            next++;
        } else {
            emit_code(z, clear, width);
            memset(z->hkey, 0xff, sizeof z->hkey);
            next = clear + 2;
            width = m + 1;
        }
        cur = c;
    }
    emit_code(z, cur, width);
    emit_code(z, eoi, width);
    if (z->nacc > 0) emit_byte(z, z->acc & 0xff);
    if (z->nblock) { put1(z->out, (unsigned)z->nblock); put(z->out, z->block, (size_t)z->nblock); }
    put1(z->out, 0);
}

/* ---- file ------------------------------------------------------------------------------------------ */

pn_status pn_gif_encode(unsigned char **data, size_t *size, const pn_image *frames, int n,
                        int delay_cs) {
    *data = NULL;
    *size = 0;
    if (n < 1) return PN_FAIL(PN_ERR_INVALID, "GIF: no frames");
    int w = frames[0].w, h = frames[0].h;
    if (w > 65535 || h > 65535)
        return PN_FAIL(PN_ERR_INVALID, "GIF: frame size %d x %d over 65535", w, h);
    for (int i = 1; i < n; i++)
        if (frames[i].w != w || frames[i].h != h)
            return PN_FAIL(PN_ERR_INVALID, "GIF: frame %d is %d x %d, frame 0 is %d x %d", i,
                           frames[i].w, frames[i].h, w, h);
    if (delay_cs < 0) delay_cs = 0;
    if (delay_cs > 65535) delay_cs = 65535;
    size_t np = (size_t)w * h;
    uint64_t *cnt = pn_calloc(NBIN, sizeof *cnt);
    uint64_t (*sum)[3] = pn_calloc(NBIN, sizeof *sum);
    uint8_t *lut = pn_calloc(NBIN, 1), *idx = pn_malloc(np);
    lzw *z = pn_malloc(sizeof *z);
    bytes b = {0};
    pn_status s = PN_OK;
    if (!cnt || !sum || !lut || !idx || !z) { s = PN_ERR_NOMEM; goto done; }
    int transparent = 0;
    for (int i = 0; i < n; i++)
        for (size_t p = 0; p < np; p++) {
            const uint8_t *c = frames[i].rgba + 4 * p;
            if (c[3] < 128) { transparent = 1; continue; }
            int k = bin_of(c);
            cnt[k]++;
            for (int j = 0; j < 3; j++) sum[k][j] += c[j];
        }
    uint8_t pal[256][3];
    int ncol;
    if ((s = median_cut(cnt, (const uint64_t (*)[3])sum, 256 - transparent, pal, &ncol, lut)) != PN_OK)
        goto done;
    int tindex = ncol, ntot = ncol + transparent, bits = 1;
    while ((1 << bits) < ntot) bits++;
    int m = bits < 2 ? 2 : bits;

    put(&b, "GIF89a", 6);
    put2(&b, (unsigned)w);
    put2(&b, (unsigned)h);
    put1(&b, 0x80 | 0x70 | (unsigned)(bits - 1));   /* global table, 8-bit resolution, 2^bits */
    put1(&b, 0);
    put1(&b, 0);
    for (int i = 0; i < (1 << bits); i++) {
        uint8_t c[3] = {0, 0, 0};
        if (i < ncol) memcpy(c, pal[i], 3);
        put(&b, c, 3);
    }
    if (n > 1) {
        put(&b, "\x21\xff\x0bNETSCAPE2.0\x03\x01", 16);
        put2(&b, 0);   /* loop forever */
        put1(&b, 0);
    }
    for (int i = 0; i < n; i++) {
        put(&b, "\x21\xf9\x04", 3);
        put1(&b, transparent ? (2u << 2) | 1u : 1u << 2);   /* disposal: restore bg / keep */
        put2(&b, (unsigned)delay_cs);
        put1(&b, transparent ? (unsigned)tindex : 0);
        put1(&b, 0);
        put1(&b, 0x2c);
        put2(&b, 0); put2(&b, 0);
        put2(&b, (unsigned)w); put2(&b, (unsigned)h);
        put1(&b, 0);
        for (size_t p = 0; p < np; p++) {
            const uint8_t *c = frames[i].rgba + 4 * p;
            idx[p] = c[3] < 128 ? (uint8_t)tindex : lut[bin_of(c)];
        }
        put1(&b, (unsigned)m);
        z->out = &b;
        lzw_encode(z, idx, np, m);
    }
    put1(&b, 0x3b);
    if (b.bad) { s = PN_FAIL(PN_ERR_NOMEM, "GIF: out of memory (%zu bytes)", b.cap); goto done; }
    *data = b.p;
    *size = b.n;
    b.p = NULL;
done:
    pn_free(b.p);
    pn_free(cnt);
    pn_free(sum);
    pn_free(lut);
    pn_free(idx);
    pn_free(z);
    return s;
}

pn_status pn_gif_write(const char *path, const pn_image *frames, int n, int delay_cs) {
    unsigned char *data;
    size_t size;
    pn_status s = pn_gif_encode(&data, &size, frames, n, delay_cs);
    if (s != PN_OK) return s;
    pn_atomic_file a;
    if ((s = pn_atomic_open(&a, path)) != PN_OK) { pn_free(data); return s; }
    if (fwrite(data, 1, size, a.f) != size) {
        pn_free(data);
        s = PN_FAIL(PN_ERR_IO, "%s: write failed", path);
        pn_atomic_abort(&a);
        return s;
    }
    pn_free(data);
    return pn_atomic_commit(&a);
}
