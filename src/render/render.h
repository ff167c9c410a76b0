/* src/render/render.h — software rendering of meshes to images: PNG figures, strips, GIFs.
 *
 * A z-buffer rasteriser on the CPU, no GPU and no window.  A camera looks at the meshes from an
 * azimuth/elevation around an up axis; each pixel takes s x s samples (supersampling); a sample
 * covered by a triangle gets its colour c (flat, per-vertex, per-face, or a scalar field through
 * a colour map) shaded as  c * (ambient + diffuse * max(0, n.l)) + 255 * specular * max(0, n.h)^p
 * (Blinn-Phong, two-sided: back faces use the flipped normal; l, h in camera space), and the
 * pixel is the box-filtered mean of its samples.  Layouts put panels in a grid with captions
 * (drawn with an embedded 5x7 bitmap font) and a colour bar; sequences become animated GIFs.
 *
 * Shape legend: nv vertices, nf triangles of a pn_mesh; w x h pixels; RGBA images are w*h*4
 * bytes, row-major, top row first, straight (not premultiplied) alpha; s = supersampling factor.
 *
 * Determinism: the same inputs and options give the same bytes.  Triangles are rasterised in a
 * fixed order (item order, then face order; the first one wins on equal depth) into horizontal
 * bands of rows that are independent of each other (OpenMP may process bands in parallel; each
 * band's pixels depend only on the band).  PNG files carry no time or text chunks (libpng's
 * simplified writer adds only an sRGB chunk); GIF palettes are built by a deterministic median cut.
 *
 * Camera convention.  With up axis u (default +y) and the matching "right" r and "front" f axes
 * (u=y: r=x, f=z;  u=z: r=x, f=-y;  u=x: r=y, f=-z; a negative up flips u and f), the eye
 * direction is  d = cos(el) (sin(az) r + cos(az) f) + sin(el) u:  azimuth 0, elevation 0 looks
 * along -f (for y up: from +z towards -z, x to the right); positive azimuth turns the camera
 * counter-clockwise seen from above; positive elevation looks down from above.  Screen right is
 * cos(az) r - sin(az) f, screen up is right x (-d).  Camera space: x right, y up, z towards the
 * viewer; the light direction is given there (default from the upper left, in front).
 */
#ifndef PN_RENDER_RENDER_H
#define PN_RENDER_RENDER_H

#include "mesh/mesh.h"

/* ---- images ---------------------------------------------------------------------------------- */

typedef struct pn_image {
    int      w, h;
    uint8_t *rgba;   /* w*h*4 bytes, row-major, top row first, straight alpha */
} pn_image;

/* Allocates a w x h image filled with colour rgba[4] (NULL: transparent black).  w, h in
 * [1, 32768].  On failure *im is zeroed.  Free with pn_image_free. */
pn_status pn_image_init(pn_image *im, int w, int h, const uint8_t rgba[4]);
/* Releases the pixels; accepts NULL and zeroed images; zeroes *im. */
void pn_image_free(pn_image *im);

/* Fills the rectangle [x, x+w) x [y, y+h) (clipped) with rgba, replacing pixels. */
void pn_image_fill_rect(pn_image *im, int x, int y, int w, int h, const uint8_t rgba[4]);
/* Composites src over dst with its top-left corner at (x, y) (clipped), "over" operator on
 * straight alpha (exact copy where src is opaque). */
void pn_image_blit(pn_image *dst, const pn_image *src, int x, int y);

/* Writes 8-bit RGBA PNG (RGB when every pixel is opaque) through a temporary file and a rename
 * (src/core/fileio.h).  No time or text chunks (an sRGB chunk only): the bytes depend on the
 * pixels only.
 * Fails with PN_ERR_IO naming the path. */
pn_status pn_image_write_png(const pn_image *im, const char *path);
/* Reads any PNG as 8-bit RGBA into a new image (*im zeroed on failure; PN_ERR_IO / _FORMAT). */
pn_status pn_image_read_png(pn_image *im, const char *path);

/* ---- text (embedded 5x7 bitmap font, printable ASCII; others draw as '?') ---------------- */

/* Width and height in pixels of `text` drawn at integer scale (each font pixel becomes
 * scale x scale): 6*scale per character (5 + 1 spacing) minus the trailing space; 10*scale
 * high (7 rows, 2 descender rows, 1 spacing).  One line: '\n' is not interpreted. */
int pn_text_width(const char *text, int scale);
int pn_text_height(int scale);
/* Draws text with its top-left corner at (x, y), opaque colour rgb, clipped to the image. */
void pn_image_draw_text(pn_image *im, int x, int y, const char *text, int scale,
                        const uint8_t rgb[3]);
/* The 7 rows of glyph c (bit 4 = leftmost column) and its vertical shift (2 for the descenders
 * g j p q y and the comma, else 0).  Characters outside 32..126 give '?'. */
void pn_font_glyph(int c, uint8_t rows[7], int *shift);

/* ---- colours ---------------------------------------------------------------------------------- */

typedef enum pn_render_colormap {
    PN_RENDER_VIRIDIS = 0,   /* perceptually uniform, dark blue -> yellow (scalar fields) */
    PN_RENDER_MAGMA   = 1,   /* perceptually uniform, black -> pale yellow */
    PN_RENDER_GRAY    = 2,   /* black -> white */
} pn_render_colormap;

/* Colour of t in [0, 1] (clamped; NaN gives mid grey) in colour map cm, rgb[3]. */
void pn_colormap_rgb(pn_render_colormap cm, double t, uint8_t rgb[3]);
/* Qualitative palette (Okabe-Ito then Tableau-like, 12 colours, cycling) for part labels. */
void pn_palette_rgb(int k, uint8_t rgb[3]);

/* Per-face colours of a 0/1 face mask: fcolor (nf x 3) gets on_rgb where mask[f] != 0, off_rgb
 * elsewhere.  Caller allocates fcolor. */
void pn_render_mask_colors(uint8_t *fcolor, const uint8_t *mask, int nf, const uint8_t on_rgb[3],
                           const uint8_t off_rgb[3]);
/* Per-face colours of integer labels (label k -> pn_palette_rgb(k); negative -> off_rgb). */
void pn_render_label_colors(uint8_t *fcolor, const int32_t *labels, int nf,
                            const uint8_t off_rgb[3]);
/* d[i] = |a.V[i] - b.V[i]| (Euclidean, per vertex): the error or displacement field between two
 * meshes with the same vertex count (asserted).  d: nv, caller-allocated. */
void pn_render_vertex_distance(double *d, const pn_mesh *a, const pn_mesh *b);

/* ---- what to draw ------------------------------------------------------------------------------ */

typedef enum pn_render_shading {
    PN_RENDER_SMOOTH = 0,    /* interpolated vertex normals (area-weighted) */
    PN_RENDER_FLAT   = 1,    /* one normal per face */
    PN_RENDER_UNLIT  = 2,    /* the colour itself, no lighting (exact mask colours) */
} pn_render_shading;

/* One mesh of a scene or one panel of a layout.  Colour precedence: fscalar, vscalar (through
 * the colour map and range of the options), fcolor, vcolor, mesh->vcolor, opts base colour.
 * Every pointer is borrowed for the call; NULL means "not given". */
typedef struct pn_render_item {
    const pn_mesh *mesh;      /* required */
    const double  *fscalar;   /* nf values (NaN: drawn in the base colour) */
    const double  *vscalar;   /* nv values, interpolated across faces before the colour map */
    const uint8_t *fcolor;    /* nf x 3 RGB */
    const uint8_t *vcolor;    /* nv x 3 RGB, interpolated */
    const char    *caption;   /* layouts: text under the panel */
} pn_render_item;

typedef struct pn_render_opts {
    int    width, height;        /* panel size in pixels (480 x 480) */
    int    supersample;          /* s: s x s samples per pixel, box filter; 1..8 (3) */
    double azimuth_deg;          /* (0) */
    double elevation_deg;        /* (10) */
    int    up_axis;              /* 0 x, 1 y, 2 z (1) */
    int    up_negative;          /* 1: the up axis is -axis (0) */
    double fov_deg;              /* vertical field of view; 0 = orthographic (20) */
    double distance;             /* perspective: eye to framed centre, mesh units; 0 = fit (0) */
    double margin;               /* fraction of the panel kept free on each side when fitting
                                    (0.04) */
    pn_render_shading shading;   /* (PN_RENDER_SMOOTH) */
    int    wireframe;            /* draw triangle edges (0) */
    double wire_width;           /* edge line width in pixels (1.0) */
    uint8_t wire_rgb[3];         /* (60, 60, 60) */
    uint8_t background[4];       /* RGBA (255, 255, 255, 255); alpha 0 = transparent */
    uint8_t base_rgb[3];         /* colour where none is given: light clay (205, 200, 190) */
    uint8_t text_rgb[3];         /* captions and colour-bar labels (30, 30, 30) */
    double ambient, diffuse;     /* (0.30, 0.70) */
    double specular, shininess;  /* (0.12, 40) */
    double light_dir[3];         /* camera space, need not be unit (-0.35, 0.45, 1.0) */
    pn_render_colormap colormap; /* (PN_RENDER_VIRIDIS) */
    double range_min, range_max; /* colour-map range; equal (0, 0) = min/max over all items */
    int    colorbar;             /* layouts: draw a colour bar when an item has a scalar (1) */
    const char *colorbar_label;  /* title of the colour bar, e.g. "error (m)" (NULL: none) */
    int    text_scale;           /* font scale of captions and labels (2: 10 x 20 px cells) */
} pn_render_opts;

/* Fills *o with the defaults given in parentheses above. */
void pn_render_opts_default(pn_render_opts *o);

/* ---- camera ------------------------------------------------------------------------------------ */

typedef struct pn_render_camera {
    double eye[3];               /* world position (perspective) or a point on the view axis */
    double right[3], up[3], back[3];  /* orthonormal camera basis; back = towards the viewer */
    double fov_deg;              /* 0: orthographic */
    double half_h;               /* orthographic: half the visible height (world units) */
    int    w, h;                 /* image size the camera was set up for */
} pn_render_camera;

/* Camera for opts' azimuth/elevation/up/fov looking at the meshes of items[0..n) together, for a
 * w x h image: the framed centre is the middle of the meshes' extent across the view, and the
 * distance (perspective, unless opts->distance > 0) or the visible height (orthographic) is the
 * smallest that keeps every vertex inside the image less the margin.  Layouts call this once for
 * all panels so they share one scale.  Asserts n >= 1 and meshes with nv >= 1. */
void pn_render_camera_fit(pn_render_camera *cam, const pn_render_item *items, int n,
                          const pn_render_opts *o, int w, int h);
/* Orthographic camera looking along -back_dir (unit not needed) at `center`, showing half_h
 * world units above and below the centre, `up_hint` giving screen up (made orthogonal). */
void pn_render_camera_ortho(pn_render_camera *cam, const double center[3],
                            const double back_dir[3], const double up_hint[3], double half_h,
                            int w, int h);
/* Projects world point p to pixel coordinates (x right, y down; pixel (i, j) covers
 * [i, i+1) x [j, j+1)) and view depth (distance along -back; perspective) or -z (orthographic).
 * Returns 0 when p is behind a perspective eye. */
int pn_render_camera_project(const pn_render_camera *cam, const double p[3], double *x,
                             double *y, double *depth);

/* ---- rendering ---------------------------------------------------------------------------------- */

/* Renders the items into one scene (one z-buffer) of cam->w x cam->h pixels into *im (allocated
 * here; free with pn_image_free).  Scalar items use opts' colour map over [lo, hi] (see
 * pn_render_scalar_range).  Optional outputs, cam->w*cam->h each, caller-allocated: face_id[p] =
 * the face seen at pixel p's central sample (sample (s/2, s/2)), -1 for background; item_id[p]
 * the item it belongs to (-1).  Triangles with a vertex behind a perspective eye are skipped.
 * Fails only for memory (*im zeroed). */
pn_status pn_render_scene(pn_image *im, const pn_render_item *items, int n,
                          const pn_render_camera *cam, const pn_render_opts *o, double lo,
                          double hi, int32_t *face_id, int32_t *item_id);

/* The colour-map range for items: opts' range when range_min < range_max, otherwise the finite
 * min/max of every item's scalar values (a zero-width range is widened by 1e-12 relative on each
 * side).  Returns 0 when no item has a scalar (then *lo = 0, *hi = 1). */
int pn_render_scalar_range(const pn_render_item *items, int n, const pn_render_opts *o,
                           double *lo, double *hi);

/* ---- layouts (what the commands call) ---------------------------------------------------------- */

/* A grid of n panels, `cols` per row (cols <= 0: all in one row), each opts->width x height with
 * its caption (if any item has one) centred below it, one shared camera (pn_render_camera_fit
 * over all items) and one shared colour range, and a colour bar on the right (min, max, mid
 * labels and opts->colorbar_label) when an item has a scalar and opts->colorbar.  *im is
 * allocated here. */
pn_status pn_render_grid_image(pn_image *im, const pn_render_item *items, int n, int cols,
                               const pn_render_opts *o);
/* pn_render_grid_image written to `path` as PNG. */
pn_status pn_render_grid(const char *path, const pn_render_item *items, int n, int cols,
                         const pn_render_opts *o);
/* One row of panels (an interpolation strip): pn_render_grid with cols = n. */
pn_status pn_render_strip(const char *path, const pn_render_item *items, int n,
                          const pn_render_opts *o);
/* The "source | target | prediction | error" figure: four panels with those captions, the last one
 * the prediction coloured by its per-vertex distance to the target (pn_render_vertex_distance),
 * with a colour bar titled opts->colorbar_label or "error".  pred and target must have the same
 * vertex count (PN_ERR_INVALID otherwise).  Written as PNG to path. */
pn_status pn_render_compare(const char *path, const pn_mesh *source, const pn_mesh *target,
                            const pn_mesh *pred, const pn_render_opts *o);
/* A strip of n meshes (captions[n] or NULL) that all show the face mask mask[nf] (0/1) in
 * mask_rgb over the base colour: the picture of a partial interpolation or mix.  Every mesh must
 * have nf faces (PN_ERR_INVALID otherwise).  Written as PNG to path. */
pn_status pn_render_masked_strip(const char *path, const pn_mesh *const *meshes,
                                 const char *const *captions, int n, const uint8_t *mask,
                                 const uint8_t mask_rgb[3], const pn_render_opts *o);
/* Animated GIF, one frame per item (a 1-panel layout each: caption and colour bar as in the
 * grid), shared camera and range, `delay_cs` hundredths of a second per frame, looping forever.
 * Written atomically. */
pn_status pn_render_gif(const char *path, const pn_render_item *items, int n,
                        const pn_render_opts *o, int delay_cs);

/* The figure of an edit (src/render/results.c): the source X and n vertex sets V[i] (nv x 3 each,
 * X's connectivity) with their captions (may be NULL; the source panel is captioned "source"),
 * the face mask (nf values, >= 0.5 drawn in orange; may be NULL) on every result panel, one
 * camera for all panels; a strip (PNG), or an animation when path ends in .gif.  opts NULL =
 * pn_render_results_opts (the defaults with 260 x 300 panels). */
pn_status pn_render_results(const char *path, const pn_mesh *X, const double *const *V, int n,
                            const char *const *captions, const double *mask,
                            const pn_render_opts *opts);
void pn_render_results_opts(pn_render_opts *o);

/* ---- GIF encoding (src/render/gif.c) ------------------------------------------------------------ */

/* Writes frames[0..n) (all the same size) as an animated GIF89a: one global palette of at most
 * 256 colours by median cut over all frames (5 bits per channel histogram; images with at most
 * 256 distinct colours, or 255 plus transparency, are reproduced exactly), pixels with alpha < 128
 * transparent, LZW-compressed (own encoder), `delay_cs` per frame, NETSCAPE2.0 loop forever
 * (loop = 0) when n > 1.  Fails with PN_ERR_INVALID for size mismatch, PN_ERR_IO naming path. */
pn_status pn_gif_write(const char *path, const pn_image *frames, int n, int delay_cs);
/* The same into memory: *data (pn_malloc'd, free with pn_free) of *size bytes. */
pn_status pn_gif_encode(unsigned char **data, size_t *size, const pn_image *frames, int n,
                        int delay_cs);

#endif /* PN_RENDER_RENDER_H */
