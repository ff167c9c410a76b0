/* src/render/raster.c — cameras and the z-buffer rasteriser (supersampled, flat/smooth/unlit,
 * wireframe, per-vertex/per-face colours and scalar fields).
 *
 * A triangle with screen vertices p0 p1 p2 covers sample q when its barycentrics
 * b_i = E_i(q) / E(p0, p1, p2) are all >= 0, with E(a, b, q) = (b - a) x (q - a) the edge
 * function.  Depth is compared on a key linear in screen space (1/depth in perspective, -depth in
 * orthographic; larger = nearer); attributes use perspective-correct weights b_i/z_i / sum b_j/z_j.
 * The distance from q to the edge opposite p_i is |E_i(q)| / |edge_i|, which draws wireframes.
 * Shape legend: nv, nf of each item's mesh; W = w*s, H = h*s samples; bands of `rows` pixel rows
 * (16, halved while a band would exceed 2^21 samples: it depends on w and s only).
 */
#include "render/render.h"
#include "core/vec3.h"

#include <float.h>
#include <math.h>
#include <omp.h>
#include <string.h>

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif

#define BAND 16                 /* pixel rows per band (the unit of parallel, deterministic work) */
#define BAND_MAX_SAMPLES (1 << 21)   /* bounds the per-thread buffers (about 37 bytes a sample) */

/* World axes (right r, up u, front f) for the options' up axis; see render.h. */
static void world_axes(const pn_render_opts *o, double r[3], double u[3], double f[3]) {
    memset(r, 0, 3 * sizeof *r); memset(u, 0, 3 * sizeof *u); memset(f, 0, 3 * sizeof *f);
    int ax = o->up_axis;
    PN_ASSERT(ax >= 0 && ax <= 2);
    if (ax == 1)      { r[0] = 1; u[1] = 1; f[2] = 1; }
    else if (ax == 2) { r[0] = 1; u[2] = 1; f[1] = -1; }
    else              { r[1] = 1; u[0] = 1; f[2] = -1; }
    if (o->up_negative) for (int k = 0; k < 3; k++) { u[k] = -u[k]; f[k] = -f[k]; }
}

void pn_render_camera_fit(pn_render_camera *cam, const pn_render_item *items, int n,
                          const pn_render_opts *o, int w, int h) {
    PN_ASSERT(n >= 1 && w >= 1 && h >= 1);
    memset(cam, 0, sizeof *cam);
    double r[3], u[3], f[3];
    world_axes(o, r, u, f);
    double az = o->azimuth_deg * M_PI / 180, el = o->elevation_deg * M_PI / 180;
    for (int k = 0; k < 3; k++) {
        cam->back[k] = cos(el) * (sin(az) * r[k] + cos(az) * f[k]) + sin(el) * u[k];
        cam->right[k] = cos(az) * r[k] - sin(az) * f[k];
    }
    pn_vec3_normalize(cam->back);
    pn_vec3_normalize(cam->right);
    pn_vec3_cross(cam->back, cam->right, cam->up);
    cam->fov_deg = o->fov_deg;
    cam->w = w;
    cam->h = h;

    double lo[3] = {DBL_MAX, DBL_MAX, DBL_MAX}, hi[3] = {-DBL_MAX, -DBL_MAX, -DBL_MAX};
    for (int it = 0; it < n; it++) {
        const pn_mesh *m = items[it].mesh;
        PN_ASSERT(m && m->nv >= 1);
        for (int i = 0; i < m->nv; i++) {
            const double *p = m->V + 3 * i;
            double c[3] = {pn_vec3_dot(p, cam->right), pn_vec3_dot(p, cam->up), pn_vec3_dot(p, cam->back)};
            for (int k = 0; k < 3; k++) { if (c[k] < lo[k]) lo[k] = c[k]; if (c[k] > hi[k]) hi[k] = c[k]; }
        }
    }
    double mid[3], center[3];
    for (int k = 0; k < 3; k++) mid[k] = 0.5 * (lo[k] + hi[k]);
    for (int k = 0; k < 3; k++)
        center[k] = mid[0] * cam->right[k] + mid[1] * cam->up[k] + mid[2] * cam->back[k];
    double half_x = 0.5 * (hi[0] - lo[0]), half_y = 0.5 * (hi[1] - lo[1]);
    double half_z = 0.5 * (hi[2] - lo[2]);
    double extent = fmax(fmax(half_x, half_y), half_z);
    if (!(extent > 0)) extent = 1;   /* a single point: any scale */
    double shrink = 1 - 2 * fmin(fmax(o->margin, 0), 0.45);
    double aspect = (double)w / h;

    if (o->fov_deg <= 0) {             /* orthographic: fit the extent across the view */
        cam->half_h = fmax(half_y, half_x / aspect) / shrink;
        if (!(cam->half_h > 0)) cam->half_h = extent;
        for (int k = 0; k < 3; k++) cam->eye[k] = center[k] + (half_z + extent) * cam->back[k];
        return;
    }
    double ty = tan(0.5 * o->fov_deg * M_PI / 180) * shrink, tx = ty * aspect;
    double D = o->distance;
    if (!(D > 0)) {                    /* smallest D with |x|/(D - z) <= tx, |y|/(D - z) <= ty */
        D = half_z + 1e-3 * extent;
        for (int it = 0; it < n; it++) {
            const pn_mesh *m = items[it].mesh;
            for (int i = 0; i < m->nv; i++) {
                const double *p = m->V + 3 * i;
                double xc = pn_vec3_dot(p, cam->right) - mid[0], yc = pn_vec3_dot(p, cam->up) - mid[1];
                double zc = pn_vec3_dot(p, cam->back) - mid[2];
                double need = zc + fmax(fabs(xc) / tx, fabs(yc) / ty);
                if (need > D) D = need;
            }
        }
    }
    for (int k = 0; k < 3; k++) cam->eye[k] = center[k] + D * cam->back[k];
}

void pn_render_camera_ortho(pn_render_camera *cam, const double center[3],
                            const double back_dir[3], const double up_hint[3], double half_h,
                            int w, int h) {
    PN_ASSERT(half_h > 0 && w >= 1 && h >= 1);
    memset(cam, 0, sizeof *cam);
    memcpy(cam->back, back_dir, sizeof cam->back);
    pn_vec3_normalize(cam->back);
    pn_vec3_cross(up_hint, cam->back, cam->right);
    pn_vec3_normalize(cam->right);
    pn_vec3_cross(cam->back, cam->right, cam->up);
    memcpy(cam->eye, center, sizeof cam->eye);
    cam->fov_deg = 0;
    cam->half_h = half_h;
    cam->w = w;
    cam->h = h;
}

int pn_render_camera_project(const pn_render_camera *cam, const double p[3], double *x,
                             double *y, double *depth) {
    double q[3] = {p[0] - cam->eye[0], p[1] - cam->eye[1], p[2] - cam->eye[2]};
    double xc = pn_vec3_dot(q, cam->right), yc = pn_vec3_dot(q, cam->up), zd = -pn_vec3_dot(q, cam->back);
    double aspect = (double)cam->w / cam->h, xn, yn;
    *depth = zd;
    if (cam->fov_deg > 0) {
        if (!(zd > 0)) { *x = *y = 0; return 0; }
        double ty = tan(0.5 * cam->fov_deg * M_PI / 180);
        xn = xc / (zd * ty * aspect);
        yn = yc / (zd * ty);
    } else {
        xn = xc / (cam->half_h * aspect);
        yn = yc / cam->half_h;
    }
    *x = 0.5 * (xn + 1) * cam->w;
    *y = 0.5 * (1 - yn) * cam->h;
    return 1;
}

int pn_render_scalar_range(const pn_render_item *items, int n, const pn_render_opts *o,
                           double *lo, double *hi) {
    double a = DBL_MAX, b = -DBL_MAX;
    int any = 0;
    for (int it = 0; it < n; it++) {
        const double *v = items[it].fscalar ? items[it].fscalar : items[it].vscalar;
        if (!v) continue;
        any = 1;
        int cnt = items[it].fscalar ? items[it].mesh->nf : items[it].mesh->nv;
        for (int i = 0; i < cnt; i++)
            if (isfinite(v[i])) { if (v[i] < a) a = v[i]; if (v[i] > b) b = v[i]; }
    }
    if (o->range_min < o->range_max) { *lo = o->range_min; *hi = o->range_max; return any; }
    if (!any || a > b) { *lo = 0; *hi = 1; return any; }
    if (a == b) {
        double d = fmax(1e-12 * fabs(a), 1e-12);
        a -= d;
        b += d;
    }
    *lo = a;
    *hi = b;
    return any;
}

/* ---- the rasteriser ------------------------------------------------------------------------- */

typedef struct prep {           /* one item, projected and ready to draw */
    double  *X, *Y, *key, *invz;   /* nv: sample-space position, depth key, 1/depth (1: ortho) */
    uint8_t *ok;                   /* nv: in front of the eye */
    double  *vn, *fn;              /* nv x 3, nf x 3 unit normals in camera space */
    uint8_t *fcol;                 /* nf x 3 face colours, or NULL */
    const uint8_t *vcol;           /* nv x 3 vertex colours (borrowed), or NULL */
    double  *vt;                   /* nv normalised scalar (NaN allowed), or NULL */
} prep;

static void prep_free(prep *p) {
    pn_free(p->X); pn_free(p->Y); pn_free(p->key); pn_free(p->invz); pn_free(p->ok);
    pn_free(p->vn); pn_free(p->fn); pn_free(p->fcol); pn_free(p->vt);
    memset(p, 0, sizeof *p);
}

static pn_status prep_init(prep *p, const pn_render_item *item, const pn_render_camera *cam,
                           const pn_render_opts *o, int s, double lo, double hi) {
    const pn_mesh *m = item->mesh;
    int nv = m->nv, nf = m->nf;
    memset(p, 0, sizeof *p);
    p->X = pn_malloc_array((size_t)nv, sizeof *p->X);
    p->Y = pn_malloc_array((size_t)nv, sizeof *p->Y);
    p->key = pn_malloc_array((size_t)nv, sizeof *p->key);
    p->invz = pn_malloc_array((size_t)nv, sizeof *p->invz);
    p->ok = pn_malloc_array((size_t)nv, 1);
    p->vn = pn_calloc((size_t)nv * 3, sizeof *p->vn);
    p->fn = pn_malloc_array((size_t)nf * 3, sizeof *p->fn);
    if (!p->X || !p->Y || !p->key || !p->invz || !p->ok || !p->vn || !p->fn) goto nomem;
    int persp = cam->fov_deg > 0;
    for (int i = 0; i < nv; i++) {
        double x, y, d;
        p->ok[i] = (uint8_t)pn_render_camera_project(cam, m->V + 3 * i, &x, &y, &d);
        p->X[i] = x * s;
        p->Y[i] = y * s;
        p->invz[i] = persp ? (d > 0 ? 1 / d : 0) : 1;
        p->key[i] = persp ? p->invz[i] : -d;
    }
    for (int f = 0; f < nf; f++) {   /* area-weighted vertex normals: sum of unnormalised ones */
        const int32_t *t = m->F + 3 * f;
        const double *a = m->V + 3 * t[0], *b = m->V + 3 * t[1], *c = m->V + 3 * t[2];
        double e1[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
        double e2[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]}, nw[3];
        pn_vec3_cross(e1, e2, nw);
        for (int k = 0; k < 3; k++)
            for (int j = 0; j < 3; j++) p->vn[3 * t[k] + j] += nw[j];
        double nc[3] = {pn_vec3_dot(nw, cam->right), pn_vec3_dot(nw, cam->up), pn_vec3_dot(nw, cam->back)};
        pn_vec3_normalize(nc);
        memcpy(p->fn + 3 * f, nc, sizeof nc);
    }
    for (int i = 0; i < nv; i++) {
        double *v = p->vn + 3 * i;
        double nc[3] = {pn_vec3_dot(v, cam->right), pn_vec3_dot(v, cam->up), pn_vec3_dot(v, cam->back)};
        pn_vec3_normalize(nc);
        memcpy(v, nc, sizeof nc);
    }
    double span = hi - lo;
    if (item->fscalar || (!item->vscalar && item->fcolor)) {
        p->fcol = pn_malloc_array((size_t)nf, 3);
        if (!p->fcol) goto nomem;
        for (int f = 0; f < nf; f++) {
            uint8_t *c = p->fcol + 3 * f;
            if (!item->fscalar) memcpy(c, item->fcolor + 3 * f, 3);
            else if (isfinite(item->fscalar[f]))
                pn_colormap_rgb(o->colormap, (item->fscalar[f] - lo) / span, c);
            else memcpy(c, o->base_rgb, 3);
        }
    } else if (item->vscalar) {
        p->vt = pn_malloc_array((size_t)nv, sizeof *p->vt);
        if (!p->vt) goto nomem;
        for (int i = 0; i < nv; i++)
            p->vt[i] = isfinite(item->vscalar[i]) ? (item->vscalar[i] - lo) / span : NAN;
    } else {
        p->vcol = item->vcolor ? item->vcolor : m->vcolor;
    }
    return PN_OK;
nomem:
    prep_free(p);
    return PN_ERR_NOMEM;
}

/* Per-sample buffers of one band (deferred shading: the depth pass keeps the nearest face and its
 * screen barycentrics, the shading pass colours each covered sample once). */
typedef struct band_buf {
    double  *key, *b0, *b1;   /* depth key; barycentrics of vertices 0 and 1 */
    uint8_t *rgb, *hit;
    int32_t *face, *item;
} band_buf;

static uint8_t clamp8(double v) { return (uint8_t)(v <= 0 ? 0 : v >= 255 ? 255 : (int)(v + 0.5)); }
static double max0(double v) { return v > 0 ? v : 0; }

/* Colour of one covered sample of face f of item p (weights pc: perspective-correct). */
static void shade(uint8_t out[3], const prep *p, const pn_mesh *m, int f, const double pc[3],
                  int front, const pn_render_opts *o, const double l[3], const double hv[3],
                  double nh_cut) {
    const int32_t *t = m->F + 3 * f;
    double c[3];
    if (p->fcol) {
        for (int k = 0; k < 3; k++) c[k] = p->fcol[3 * f + k];
    } else if (p->vt) {
        double v = pc[0] * p->vt[t[0]] + pc[1] * p->vt[t[1]] + pc[2] * p->vt[t[2]];
        uint8_t q[3];
        if (isnan(v)) memcpy(q, o->base_rgb, 3);
        else pn_colormap_rgb(o->colormap, v, q);
        for (int k = 0; k < 3; k++) c[k] = q[k];
    } else if (p->vcol) {
        for (int k = 0; k < 3; k++)
            c[k] = pc[0] * p->vcol[3 * t[0] + k] + pc[1] * p->vcol[3 * t[1] + k] +
                   pc[2] * p->vcol[3 * t[2] + k];
    } else {
        for (int k = 0; k < 3; k++) c[k] = o->base_rgb[k];
    }
    if (o->shading == PN_RENDER_UNLIT) {
        for (int k = 0; k < 3; k++) out[k] = clamp8(c[k]);
        return;
    }
    double n[3];
    if (o->shading == PN_RENDER_FLAT) {
        memcpy(n, p->fn + 3 * f, sizeof n);
    } else {
        for (int k = 0; k < 3; k++)
            n[k] = pc[0] * p->vn[3 * t[0] + k] + pc[1] * p->vn[3 * t[1] + k] +
                   pc[2] * p->vn[3 * t[2] + k];
        if (pn_vec3_dot(n, n) < 1e-24) memcpy(n, p->fn + 3 * f, sizeof n);
        pn_vec3_normalize(n);
    }
    if (!front) for (int k = 0; k < 3; k++) n[k] = -n[k];
    double I = o->ambient + o->diffuse * max0(pn_vec3_dot(n, l));
    double nh = pn_vec3_dot(n, hv);
    /* below nh_cut the highlight adds less than half a count: skip pow (most samples) */
    double sp = o->specular > 0 && nh > nh_cut ? 255 * o->specular * pow(nh, o->shininess) : 0;
    for (int k = 0; k < 3; k++) out[k] = clamp8(c[k] * I + sp);
}

static void raster_band(const band_buf *bb, int y0, int y1, const prep *pr,
                        const pn_render_item *items, int n, const pn_render_camera *cam,
                        const pn_render_opts *o, int s, const double l[3], const double hv[3],
                        double nh_cut) {
    int W = cam->w * s, Ys0 = y0 * s, Ys1 = y1 * s;
    size_t ns = (size_t)W * (Ys1 - Ys0);
    for (size_t q = 0; q < ns; q++) { bb->key[q] = -DBL_MAX; bb->hit[q] = 0; bb->face[q] = -1; bb->item[q] = -1; }
    /* depth pass: the nearest face per sample (first in item/face order on ties) */
    for (int it = 0; it < n; it++) {
        const prep *p = &pr[it];
        const pn_mesh *m = items[it].mesh;
        for (int f = 0; f < m->nf; f++) {
            const int32_t *t = m->F + 3 * f;
            if (!p->ok[t[0]] || !p->ok[t[1]] || !p->ok[t[2]]) continue;
            double x0 = p->X[t[0]], y0v = p->Y[t[0]], x1 = p->X[t[1]], y1v = p->Y[t[1]];
            double x2 = p->X[t[2]], y2v = p->Y[t[2]];
            double area = (x1 - x0) * (y2v - y0v) - (x2 - x0) * (y1v - y0v);
            if (!(fabs(area) > 1e-12)) continue;
            double minx = fmin(x0, fmin(x1, x2)), maxx = fmax(x0, fmax(x1, x2));
            double miny = fmin(y0v, fmin(y1v, y2v)), maxy = fmax(y0v, fmax(y1v, y2v));
            int i0 = (int)ceil(minx - 0.5), i1 = (int)floor(maxx - 0.5);
            int j0 = (int)ceil(miny - 0.5), j1 = (int)floor(maxy - 0.5);
            if (i0 < 0) i0 = 0;
            if (i1 > W - 1) i1 = W - 1;
            if (j0 < Ys0) j0 = Ys0;
            if (j1 > Ys1 - 1) j1 = Ys1 - 1;
            if (i0 > i1 || j0 > j1) continue;
            double k0 = p->key[t[0]], k1 = p->key[t[1]], k2 = p->key[t[2]];
            for (int j = j0; j <= j1; j++) {
                double qy = j + 0.5;
                for (int i = i0; i <= i1; i++) {
                    double qx = i + 0.5;
                    double e0 = (x2 - x1) * (qy - y1v) - (y2v - y1v) * (qx - x1);
                    double e1 = (x0 - x2) * (qy - y2v) - (y0v - y2v) * (qx - x2);
                    double e2 = (x1 - x0) * (qy - y0v) - (y1v - y0v) * (qx - x0);
                    double b0 = e0 / area, b1 = e1 / area, b2 = e2 / area;
                    if (b0 < 0 || b1 < 0 || b2 < 0) continue;
                    double key = b0 * k0 + b1 * k1 + b2 * k2;
                    size_t q = (size_t)(j - Ys0) * W + i;
                    if (!(key > bb->key[q])) continue;
                    bb->key[q] = key;
                    bb->b0[q] = b0;
                    bb->b1[q] = b1;
                    bb->hit[q] = 1;
                    bb->face[q] = f;
                    bb->item[q] = it;
                }
            }
        }
    }
    /* shading pass: each covered sample once */
    double half_wire = 0.5 * o->wire_width * s;
    for (size_t q = 0; q < ns; q++) {
        if (!bb->hit[q]) continue;
        int it = bb->item[q], f = bb->face[q];
        const prep *p = &pr[it];
        const pn_mesh *m = items[it].mesh;
        const int32_t *t = m->F + 3 * f;
        double x0 = p->X[t[0]], y0v = p->Y[t[0]], x1 = p->X[t[1]], y1v = p->Y[t[1]];
        double x2 = p->X[t[2]], y2v = p->Y[t[2]];
        double area = (x1 - x0) * (y2v - y0v) - (x2 - x0) * (y1v - y0v);
        double b[3] = {bb->b0[q], bb->b1[q], 1 - bb->b0[q] - bb->b1[q]};
        uint8_t *out = bb->rgb + 3 * q;
        if (o->wireframe) {   /* distance to the edge opposite vertex k: b_k |area| / |edge_k| */
            double d0 = b[0] * fabs(area) / hypot(x2 - x1, y2v - y1v);
            double d1 = b[1] * fabs(area) / hypot(x0 - x2, y0v - y2v);
            double d2 = b[2] * fabs(area) / hypot(x1 - x0, y1v - y0v);
            if (fmin(d0, fmin(d1, d2)) < half_wire) { memcpy(out, o->wire_rgb, 3); continue; }
        }
        double w0 = b[0] * p->invz[t[0]], w1 = b[1] * p->invz[t[1]], w2 = b[2] * p->invz[t[2]];
        double ws = w0 + w1 + w2;
        double pc[3] = {w0 / ws, w1 / ws, w2 / ws};
        /* counter-clockwise for the viewer = clockwise with y down: area < 0 is a front face */
        shade(out, p, m, f, pc, area < 0, o, l, hv, nh_cut);
    }
}

/* Box filter of the band's samples into image rows [y0, y1). */
static void resolve_band(pn_image *im, const band_buf *bb, int y0, int y1, int s,
                         const pn_render_opts *o, int32_t *face_id, int32_t *item_id) {
    int W = im->w * s;
    unsigned bga = o->background[3], ns = (unsigned)(s * s);
    for (int y = y0; y < y1; y++)
        for (int x = 0; x < im->w; x++) {
            unsigned long sum[3] = {0, 0, 0}, A = 0;
            for (int b = 0; b < s; b++)
                for (int a = 0; a < s; a++) {
                    size_t q = (size_t)((y - y0) * s + b) * W + (size_t)(x * s + a);
                    const uint8_t *c = bb->hit[q] ? bb->rgb + 3 * q : o->background;
                    unsigned al = bb->hit[q] ? 255 : bga;
                    for (int k = 0; k < 3; k++) sum[k] += (unsigned long)c[k] * al;
                    A += al;
                }
            uint8_t *px = im->rgba + 4 * ((size_t)y * im->w + x);
            for (int k = 0; k < 3; k++) px[k] = A ? (uint8_t)((sum[k] + A / 2) / A) : o->background[k];
            px[3] = (uint8_t)((A + ns / 2) / ns);
            size_t qc = (size_t)((y - y0) * s + s / 2) * W + (size_t)(x * s + s / 2);
            if (face_id) face_id[(size_t)y * im->w + x] = bb->face[qc];
            if (item_id) item_id[(size_t)y * im->w + x] = bb->item[qc];
        }
}

pn_status pn_render_scene(pn_image *im, const pn_render_item *items, int n,
                          const pn_render_camera *cam, const pn_render_opts *o, double lo,
                          double hi, int32_t *face_id, int32_t *item_id) {
    PN_ASSERT(n >= 0 && o->supersample >= 1 && o->supersample <= 8);
    pn_status s = pn_image_init(im, cam->w, cam->h, o->background);
    if (s != PN_OK) return s;
    int ss = o->supersample;
    int nt = omp_get_max_threads();
    int rows = BAND;
    while (rows > 1 && (size_t)cam->w * ss * rows * ss > BAND_MAX_SAMPLES) rows /= 2;
    int nband = (cam->h + rows - 1) / rows;
    if (nt > nband) nt = nband;
    prep *pr = pn_calloc((size_t)(n ? n : 1), sizeof *pr);
    band_buf *bb = pn_calloc((size_t)nt, sizeof *bb);
    if (!pr || !bb) { s = PN_ERR_NOMEM; goto fail; }
    if (hi <= lo) hi = lo + 1;
    for (int it = 0; it < n; it++) PN_TRY(prep_init(&pr[it], &items[it], cam, o, ss, lo, hi));
    size_t nsamp = (size_t)cam->w * ss * (size_t)rows * ss;
    for (int k = 0; k < nt; k++) {
        bb[k].key = pn_malloc_array(nsamp, sizeof *bb[k].key);
        bb[k].b0 = pn_malloc_array(nsamp, sizeof *bb[k].b0);
        bb[k].b1 = pn_malloc_array(nsamp, sizeof *bb[k].b1);
        bb[k].rgb = pn_malloc_array(nsamp, 3);
        bb[k].hit = pn_malloc_array(nsamp, 1);
        bb[k].face = pn_malloc_array(nsamp, sizeof *bb[k].face);
        bb[k].item = pn_malloc_array(nsamp, sizeof *bb[k].item);
        if (!bb[k].key || !bb[k].b0 || !bb[k].b1 || !bb[k].rgb || !bb[k].hit || !bb[k].face ||
            !bb[k].item) {
            s = PN_ERR_NOMEM;
            goto fail;
        }
    }
    double l[3] = {o->light_dir[0], o->light_dir[1], o->light_dir[2]};
    pn_vec3_normalize(l);
    double hv[3] = {l[0], l[1], l[2] + 1};
    pn_vec3_normalize(hv);
    /* 255 specular nh^p < 1/2  <=>  nh < (1 / (510 specular))^(1/p) */
    double nh_cut = o->specular > 0 && o->shininess > 0 ? pow(1 / (510 * o->specular), 1 / o->shininess) : 0;
#pragma omp parallel for num_threads(nt) schedule(dynamic, 1)
    for (int band = 0; band < nband; band++) {
        const band_buf *mine = &bb[omp_get_thread_num()];
        int y0 = band * rows, y1 = y0 + rows > cam->h ? cam->h : y0 + rows;
        raster_band(mine, y0, y1, pr, items, n, cam, o, ss, l, hv, nh_cut);
        resolve_band(im, mine, y0, y1, ss, o, face_id, item_id);
    }
    s = PN_OK;
fail:
    for (int it = 0; pr && it < n; it++) prep_free(&pr[it]);
    for (int k = 0; bb && k < nt; k++) {
        pn_free(bb[k].key); pn_free(bb[k].b0); pn_free(bb[k].b1);
        pn_free(bb[k].rgb); pn_free(bb[k].hit);
        pn_free(bb[k].face); pn_free(bb[k].item);
    }
    pn_free(pr);
    pn_free(bb);
    if (s != PN_OK) pn_image_free(im);
    return s;
}
