/* src/model/frame.c — a model's training frame (units, up axis, topology, data set) in the
 * checkpoint metadata, and the check of input meshes against it (frame.h). */
#include "model/frame.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

uint64_t pn_mesh_face_hash(const pn_mesh *m) {
    uint64_t h = 1469598103934665603ull;
    for (long i = 0; i < 3L * m->nf; i++) {
        uint32_t v = (uint32_t)m->F[i];
        for (int b = 0; b < 4; b++) {
            h ^= (v >> (8 * b)) & 0xff;
            h *= 1099511628211ull;
        }
    }
    return h;
}

/* Bounding-box extents (3) and their norm, the diagonal. */
static double extents_of(const pn_mesh *m, double e[3]) {
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (int v = 0; v < m->nv; v++)
        for (int c = 0; c < 3; c++) {
            lo[c] = fmin(lo[c], m->V[3 * v + c]);
            hi[c] = fmax(hi[c], m->V[3 * v + c]);
        }
    for (int c = 0; c < 3; c++) e[c] = m->nv ? hi[c] - lo[c] : 0;
    return sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
}

static int cmp_double(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Median of x[0..n) (sorts x). */
static double median(double *x, int n) {
    if (n <= 0) return 0;
    qsort(x, (size_t)n, sizeof *x, cmp_double);
    return n % 2 ? x[n / 2] : 0.5 * (x[n / 2 - 1] + x[n / 2]);
}

/* Median edge length of m (each face's three edges; shared edges counted twice: the median is
 * the same to within the tie). */
static pn_status median_edge(const pn_mesh *m, double *out) {
    double *l = pn_malloc_array((size_t)m->nf * 3 + 1, sizeof *l);
    if (!l) return PN_FAIL(PN_ERR_NOMEM, "out of memory");
    for (int f = 0; f < m->nf; f++)
        for (int k = 0; k < 3; k++) {
            const double *a = m->V + 3 * m->F[3 * f + k], *b = m->V + 3 * m->F[3 * f + (k + 1) % 3];
            l[3 * f + k] = sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                                (a[2] - b[2]) * (a[2] - b[2]));
        }
    *out = median(l, 3 * m->nf);
    pn_free(l);
    return PN_OK;
}

pn_status pn_model_frame_of_meshes(const pn_mesh *const *T, int n, const char *data,
                                   pn_model_frame *f) {
    memset(f, 0, sizeof *f);
    if (n <= 0) return PN_FAIL(PN_ERR_INVALID, "frame of no template");
    double *w = pn_malloc_array((size_t)n * 5, sizeof *w);
    if (!w) return PN_FAIL(PN_ERR_NOMEM, "out of memory");
    pn_status s = PN_OK;
    for (int i = 0; i < n && s == PN_OK; i++) {
        double e[3], d = extents_of(T[i], e);
        w[i] = d;
        for (int c = 0; c < 3; c++) w[(c + 2) * n + i] = d > 0 ? e[c] / d : 0;
        s = median_edge(T[i], &w[n + i]);
    }
    if (s == PN_OK) {
        f->known = 1;
        f->diagonal = median(w, n);
        f->edge = median(w + n, n);
        for (int c = 0; c < 3; c++) f->extent[c] = median(w + (c + 2) * n, n);
        snprintf(f->units, sizeof f->units, "m");
        f->up = 'y';
        f->nv = T[0]->nv;
        f->nf = T[0]->nf;
        f->face_hash = pn_mesh_face_hash(T[0]);
        for (int i = 1; i < n; i++)
            if (T[i]->nv != f->nv || T[i]->nf != f->nf || pn_mesh_face_hash(T[i]) != f->face_hash) {
                f->nv = f->nf = 0;
                f->face_hash = 0;
                break;
            }
        snprintf(f->data, sizeof f->data, "%s", data ? data : "");
    }
    pn_free(w);
    return s;
}

pn_status pn_model_frame_to_meta(const pn_model_frame *f, pn_ckpt_meta *meta) {
    char buf[128];
    pn_status s = pn_ckpt_meta_set(meta, "frame.units", f->units);
    snprintf(buf, sizeof buf, "%c", f->up);
    if (s == PN_OK) s = pn_ckpt_meta_set(meta, "frame.up", buf);
    if (s == PN_OK) s = pn_ckpt_meta_set_double(meta, "frame.diagonal", f->diagonal);
    if (s == PN_OK) s = pn_ckpt_meta_set_double(meta, "frame.edge", f->edge);
    snprintf(buf, sizeof buf, "%.6f,%.6f,%.6f", f->extent[0], f->extent[1], f->extent[2]);
    if (s == PN_OK) s = pn_ckpt_meta_set(meta, "frame.extent", buf);
    if (s == PN_OK) s = pn_ckpt_meta_set_int(meta, "frame.vertices", f->nv);
    if (s == PN_OK) s = pn_ckpt_meta_set_int(meta, "frame.faces", f->nf);
    snprintf(buf, sizeof buf, "%016llx", (unsigned long long)f->face_hash);
    if (s == PN_OK) s = pn_ckpt_meta_set(meta, "frame.face_hash", buf);
    if (s == PN_OK && f->data[0]) s = pn_ckpt_meta_set(meta, "data.name", f->data);
    return s;
}

pn_status pn_model_frame_from_meta(const pn_ckpt_meta *meta, const char *path, pn_model_frame *f) {
    memset(f, 0, sizeof *f);
    const char *d = pn_ckpt_meta_get(meta, "frame.diagonal");
    if (!d) return PN_OK;
    const char *keys[6] = {"frame.diagonal", "frame.edge", "frame.extent", "frame.vertices",
                           "frame.faces", "frame.face_hash"};
    const char *v[6];
    for (int i = 0; i < 6; i++)
        if (!(v[i] = pn_ckpt_meta_get(meta, keys[i])))
            return PN_FAIL(PN_ERR_FORMAT, "%s: metadata has frame.diagonal but lacks '%s'", path,
                           keys[i]);
    char *end;
    errno = 0;
    f->diagonal = strtod(v[0], &end);
    if (errno || *end || !(f->diagonal > 0) || !isfinite(f->diagonal)) goto bad0;
    f->edge = strtod(v[1], &end);
    if (errno || *end || !(f->edge >= 0)) return PN_FAIL(PN_ERR_FORMAT, "%s: metadata 'frame.edge' has the bad value '%s'", path, v[1]);
    if (sscanf(v[2], "%lf,%lf,%lf", &f->extent[0], &f->extent[1], &f->extent[2]) != 3)
        return PN_FAIL(PN_ERR_FORMAT, "%s: metadata 'frame.extent' has the bad value '%s'", path, v[2]);
    f->nv = atoi(v[3]);
    f->nf = atoi(v[4]);
    f->face_hash = strtoull(v[5], NULL, 16);
    const char *u = pn_ckpt_meta_get(meta, "frame.units"), *up = pn_ckpt_meta_get(meta, "frame.up");
    const char *dn = pn_ckpt_meta_get(meta, "data.name");
    snprintf(f->units, sizeof f->units, "%s", u ? u : "m");
    f->up = up && (up[0] == 'y' || up[0] == 'z') ? up[0] : 'y';
    snprintf(f->data, sizeof f->data, "%s", dn ? dn : "");
    f->known = 1;
    return PN_OK;
bad0:
    return PN_FAIL(PN_ERR_FORMAT, "%s: metadata 'frame.diagonal' has the bad value '%s'", path, v[0]);
}

void pn_frame_to_model(pn_mesh *m, const pn_frame_opts *o) {
    if (!o) return;
    for (int v = 0; v < m->nv; v++) {
        double *p = m->V + 3 * v;
        if (o->up_z) { double y = p[1]; p[1] = p[2]; p[2] = -y; }
        for (int c = 0; c < 3; c++) p[c] *= o->scale;
    }
}

void pn_frame_to_input(double *V, int nv, const pn_frame_opts *o) {
    if (!o) return;
    for (int v = 0; v < nv; v++) {
        double *p = V + 3 * v;
        for (int c = 0; c < 3; c++) p[c] /= o->scale;
        if (o->up_z) { double z = p[2]; p[2] = p[1]; p[1] = -z; }
    }
}

pn_status pn_model_frame_check(const pn_model_frame *f, const pn_mesh *m, const char *path,
                               const pn_frame_opts *o, int source) {
    if (!f->known || (o && o->force) || m->nv == 0) return PN_OK;
    double e[3], d = extents_of(m, e), r = d / f->diagonal;
    const char *u = f->units;
    char what[200];
    snprintf(what, sizeof what, "the model's training templates%s%s: %.4g %s, %d vertices",
             f->data[0] ? " (" : "", f->data[0] ? f->data : "", f->diagonal, u, f->nv);
    if (f->data[0]) snprintf(what + strlen(what), sizeof what - strlen(what), ")");
    if (r > 3 || r < 1.0 / 3) {
        const char *unit = r >= 30 && r < 300 ? "cm" : r >= 300 && r < 3000 ? "mm" : NULL;
        int same_topology = f->nv && m->nv == f->nv && m->nf == f->nf;
        if (unit && !strcmp(u, "m"))
            return PN_FAIL(PN_ERR_INVALID, "%s: bounding-box diagonal %.4g, %.0fx that of %s: it "
                           "looks to be in %s; give " PN_PARAM("units") " %s to convert (or "
                           PN_PARAM("force") ")", path, d,
                           r, what, unit, unit);
        if (same_topology)
            return PN_FAIL(PN_ERR_INVALID, "%s: bounding-box diagonal %.4g, %.3gx that of %s: "
                           "another scale (" PN_PARAM("units") " mm|cm|m converts; "
                           PN_PARAM("force") " uses it as is)",
                           path, d, r, what);
        return PN_FAIL(PN_ERR_INVALID, "%s: bounding-box diagonal %.4g (%d vertices), %.3gx that "
                       "of %s: another kind of shape than the model was trained on ("
                       PN_PARAM("force") " uses it anyway)", path, d, m->nv, r, what);
    }
    if (!source || d <= 0) return PN_OK;
    double d0 = 0, dz = 0;
    const int swap[3] = {0, 2, 1};
    for (int c = 0; c < 3; c++) {
        double x = e[c] / d;
        d0 += (x - f->extent[c]) * (x - f->extent[c]);
        dz += (x - f->extent[swap[c]]) * (x - f->extent[swap[c]]);
    }
    d0 = sqrt(d0);
    dz = sqrt(dz);
    if (d0 > 0.15 && dz < 0.5 * d0)
        return PN_FAIL(PN_ERR_INVALID, "%s: extents x/y/z %.2f/%.2f/%.2f of its diagonal, those "
                       "of %s are %.2f/%.2f/%.2f with %c up: it looks %c up; give " PN_PARAM("up")
                       " %c to convert (or " PN_PARAM("force") ")", path, e[0] / d, e[1] / d,
                       e[2] / d, what,
                       f->extent[0], f->extent[1], f->extent[2], f->up, f->up == 'y' ? 'Z' : 'Y',
                       f->up == 'y' ? 'z' : 'y');
    return PN_OK;
}
