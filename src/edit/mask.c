/* src/edit/mask.c — face masks: reading, geometric selections, set operations, soft masks.
 *
 * Conventions and the soft-mask diffusion (M + tau L) u = M m0, tau = h^2 / 8, are in mask.h.
 * Shape legend: nv, nf of the mesh; vertex arrays nv, face arrays nf.
 */
#include "edit/mask.h"
#include "core/fileio.h"
#include "core/npy.h"
#include "geom/cotan.h"
#include "linalg/chol.h"

#include <ctype.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define PN_TRY_OK(e) do { pn_status s_ = (e); if (s_ != PN_OK) return s_; } while (0)

int pn_mask_rule_parse(const char *name) {
    if (!strcmp(name, "any")) return PN_MASK_ANY;
    if (!strcmp(name, "all")) return PN_MASK_ALL;
    if (!strcmp(name, "majority")) return PN_MASK_MAJORITY;
    return -1;
}

pn_status pn_mask_check(const double *m, int nf, const char *name, int allow_empty) {
    int n = 0;
    for (int t = 0; t < nf; t++) {
        if (!isfinite(m[t]) || m[t] < 0 || m[t] > 1)
            return PN_FAIL(PN_ERR_INVALID, "%s: face %d has weight %g, outside [0, 1]", name, t,
                           m[t]);
        n += m[t] > 0;
    }
    if (!n && !allow_empty)
        return PN_FAIL(PN_ERR_INVALID, "%s selects no face of the %d", name, nf);
    return PN_OK;
}

int pn_mask_count(const double *m, int nf) {
    int n = 0;
    for (int t = 0; t < nf; t++) n += m[t] >= 0.5;
    return n;
}

int pn_mask_is_binary(const double *m, int nf) {
    for (int t = 0; t < nf; t++)
        if (m[t] != 0 && m[t] != 1) return 0;
    return 1;
}

void pn_mask_from_vertices(const pn_mesh *X, const double *vm, pn_mask_rule rule, double *m) {
    for (int t = 0; t < X->nf; t++) {
        int k = 0;
        for (int c = 0; c < 3; c++) k += vm[X->F[3 * t + c]] >= 0.5;
        m[t] = rule == PN_MASK_ANY ? k >= 1 : rule == PN_MASK_ALL ? k == 3 : k >= 2;
    }
}

/* What the values of a mask file are: bool array, integer array, float array, or a text list. */
typedef enum { VALS_BOOL, VALS_INT, VALS_FLOAT, VALS_TEXT } vals_kind;

/* The hint appended when a file's length matches the other element count ("; it has one entry
 * per vertex (802): pass --vertex-mask"), or "". */
static const char *length_hint(long n, int vertex, int nv, int nf, char *buf, size_t size) {
    buf[0] = 0;
    if (!vertex && n == nv && nv != nf)
        snprintf(buf, size, "; it has one entry per vertex (%d): pass " PN_PARAM("vertex_mask") " to read it as "
                 "a vertex mask", nv);
    else if (vertex && n == nf && nv != nf)
        snprintf(buf, size, "; it has one entry per face (%d): drop " PN_PARAM("vertex_mask"), nf);
    return buf;
}

/* An index list a (n) -> 0/1 weights w (len): integral, in [0, len), no duplicates. */
static pn_status indices_to_weights(const char *path, const double *a, long n, int len,
                                    const char *what, const char *hint, double *w) {
    for (int i = 0; i < len; i++) w[i] = 0;
    for (long i = 0; i < n; i++) {
        if (a[i] != floor(a[i]))
            return PN_FAIL(PN_ERR_INVALID, "%s: element %ld is %g: not a %s index (%ld entries "
                           "are neither %d per-%s weights nor %s indices)%s", path, i, a[i], what,
                           n, len, what, what, hint);
        if (a[i] < 0 || a[i] >= len)
            return PN_FAIL(PN_ERR_INVALID, "%s: element %ld: %s index %.0f out of range [0, %d)%s",
                           path, i, what, a[i], len, hint);
        if (w[(long)a[i]] != 0)
            return PN_FAIL(PN_ERR_INVALID, "%s: element %ld: %s index %.0f listed twice (an index "
                           "list names each %s once)%s", path, i, what, a[i], what, hint);
        w[(long)a[i]] = 1;
    }
    return PN_OK;
}

/* Values a (n) of kind k -> per-element weights w (len = nf, or nv with vertex = 1), by the rules
 * of mask.h / docs/formats.md "Face masks". */
static pn_status values_to_weights(const char *path, const double *a, long n, vals_kind k,
                                   int vertex, int nv, int nf, double *w) {
    const int len = vertex ? nv : nf;
    const char *what = vertex ? "vertex" : "face";
    char hint[160];
    length_hint(n, vertex, nv, nf, hint, sizeof hint);
    if (k == VALS_TEXT) return indices_to_weights(path, a, n, len, what, hint, w);
    int zero_one = 1, unit = 1, integral = 1;
    long bad = -1;
    for (long i = 0; i < n; i++) {
        zero_one &= a[i] == 0 || a[i] == 1;
        integral &= a[i] == floor(a[i]);
        if (!(a[i] >= 0 && a[i] <= 1) && bad < 0) bad = i;
    }
    unit = bad < 0;
    if (n == len && (zero_one || k == VALS_FLOAT)) {   /* per-element flags or weights */
        if (!unit)
            return PN_FAIL(PN_ERR_INVALID, "%s: %s %ld has weight %g, outside [0, 1]", path, what,
                           bad, a[bad]);
        memcpy(w, a, (size_t)len * sizeof *w);
        return PN_OK;
    }
    if (k == VALS_BOOL || (zero_one && n > 0))
        return PN_FAIL(PN_ERR_INVALID, "%s: a %s mask of %ld entries, but the mesh has %d %ss "
                       "(a flag mask has one 0/1 entry per %s: made for another mesh?)%s", path,
                       k == VALS_BOOL ? "bool" : "0/1", n, len, what, what, hint);
    if (k == VALS_FLOAT && !integral)
        return PN_FAIL(PN_ERR_INVALID, "%s: %ld weights, but the mesh has %d %ss (a soft mask has "
                       "one weight per %s)%s", path, n, len, what, what, hint);
    return indices_to_weights(path, a, n, len, what, hint, w);
}

/* Whitespace- or comma-separated integers with '#' comments, from buf (size). */
static pn_status parse_text_indices(const char *path, const unsigned char *buf, size_t size,
                                    double **out, long *n) {
    long cap = 64, k = 0;
    double *a = pn_malloc_array((size_t)cap, sizeof *a);
    const char *p = (const char *)buf, *end = (const char *)buf + size;
    int line = 1;
    while (a && p < end) {
        if (*p == '#') { while (p < end && *p != '\n') p++; continue; }
        if (*p == '\n') line++;
        if (isspace((unsigned char)*p) || *p == ',') { p++; continue; }
        char tmp[32];
        int j = 0;
        while (p < end && j < 31 && !isspace((unsigned char)*p) && *p != ',' && *p != '#')
            tmp[j++] = *p++;
        tmp[j] = 0;
        char *e;
        long v = strtol(tmp, &e, 10);
        if (*e || e == tmp) {
            pn_free(a);
            return PN_FAIL(PN_ERR_FORMAT, "%s: line %d: '%s' is not an index", path, line, tmp);
        }
        if (k == cap) {
            double *na = pn_realloc(a, (size_t)(cap *= 2) * sizeof *a);
            if (!na) { pn_free(a); a = NULL; break; }
            a = na;
        }
        a[k++] = (double)v;
    }
    if (!a) return PN_ERR_NOMEM;
    *out = a;
    *n = k;
    return PN_OK;
}

/* A copy of X painted in vertex colours, from the file's bytes (obj: an OBJ, else a PLY). */
static pn_status read_painted(const char *path, const unsigned char *buf, size_t size, int obj,
                              const pn_mesh *X, pn_mask_rule rule, const uint8_t *rgb, int tol,
                              double *m) {
    pn_mesh P;
    pn_status s = obj ? pn_obj_parse(&P, path, buf, size) : pn_ply_parse(&P, path, buf, size);
    if (s != PN_OK) return s;
    if (P.nv != X->nv) {
        s = PN_FAIL(PN_ERR_INVALID, "%s: painted mesh has %d vertices, the source %d", path, P.nv,
                    X->nv);
        goto done;
    }
    if (!P.vcolor) {
        s = PN_FAIL(PN_ERR_INVALID, "%s: no vertex colours to read a painted mask from", path);
        goto done;
    }
    uint8_t base[3] = {0, 0, 0};
    if (!rgb) {   /* the most frequent colour (first in vertex order among ties) */
        int best = 0;
        for (int v = 0, bc = 0; v < P.nv; v += 1 + P.nv / 512) {
            int c = 0;
            for (int u = 0; u < P.nv; u++)
                c += !memcmp(P.vcolor + 3 * u, P.vcolor + 3 * v, 3);
            if (c > bc) { bc = c; best = v; }
        }
        memcpy(base, P.vcolor + 3 * best, 3);
    }
    double *vm = pn_malloc_array((size_t)P.nv, sizeof *vm);
    if (!vm) { s = PN_ERR_NOMEM; goto done; }
    for (int v = 0; v < P.nv; v++) {
        int d = 0;
        for (int c = 0; c < 3; c++) {
            int x = abs((int)P.vcolor[3 * v + c] - (int)(rgb ? rgb[c] : base[c]));
            if (x > d) d = x;
        }
        vm[v] = rgb ? d <= tol : d > tol;
    }
    pn_mask_from_vertices(X, vm, rule, m);
    pn_free(vm);
done:
    pn_mesh_free(&P);
    return s;
}

/* The kind of mask file in bytes (by content, not by name): .npy magic, PLY magic, an OBJ (a
 * text whose first token starts with a letter), else a text index list. */
typedef enum { FILE_NPY, FILE_PLY, FILE_OBJ, FILE_TEXT } file_kind;

static file_kind sniff(const unsigned char *b, size_t n) {
    if (n >= 6 && !memcmp(b, "\x93NUMPY", 6)) return FILE_NPY;
    if (n >= 4 && !memcmp(b, "ply", 3) && (b[3] == '\n' || b[3] == '\r')) return FILE_PLY;
    for (size_t i = 0; i < n; i++) {   /* first token outside comments */
        if (b[i] == '#') { while (i < n && b[i] != '\n') i++; continue; }
        if (isspace(b[i])) continue;
        return isalpha(b[i]) ? FILE_OBJ : FILE_TEXT;
    }
    return FILE_TEXT;
}

/* The values of an .npy mask as doubles (n), its kind; shapes (n), (n, 1), (1, n). */
static pn_status read_npy_values(const char *path, const unsigned char *buf, size_t size,
                                 pn_npy *arr, vals_kind *k) {
    PN_TRY_OK(pn_npy_parse(arr, path, buf, size, PN_NPY_AS_STORED));
    pn_npy_dtype t = arr->dtype;
    int axes = 0;
    for (int d = 0; d < arr->ndim; d++) axes += arr->shape[d] != 1;
    char shape[128] = "";
    for (int d = 0; d < arr->ndim; d++)
        snprintf(shape + strlen(shape), sizeof shape - strlen(shape), "%s%lld", d ? ", " : "",
                 (long long)arr->shape[d]);
    pn_npy_free(arr);
    if (axes > 1 || arr->ndim > 2)
        return PN_FAIL(PN_ERR_INVALID, "%s: a mask is a 1-D array (n), (n, 1) or (1, n); this one "
                       "has shape (%s)", path, shape);
    *k = t == PN_NPY_BOOL ? VALS_BOOL : t == PN_NPY_FLOAT32 || t == PN_NPY_FLOAT64 ? VALS_FLOAT
       : VALS_INT;
    return pn_npy_parse(arr, path, buf, size, PN_NPY_FLOAT64);
}

pn_status pn_mask_read(const char *path, const pn_mesh *X, int vertex, pn_mask_rule rule,
                       const uint8_t *rgb, int tol, double *m) {
    unsigned char *buf = NULL;
    size_t size = 0;
    PN_TRY_OK(pn_read_file(path, PN_NPY_MAX_FILE_BYTES, &buf, &size));
    file_kind fk = sniff(buf, size);
    if (fk == FILE_PLY || fk == FILE_OBJ) {
        pn_status s = read_painted(path, buf, size, fk == FILE_OBJ, X, rule, rgb, tol, m);
        pn_free(buf);
        return s;
    }
    double *a = NULL;
    long n = 0;
    pn_npy arr = {0};
    vals_kind k = VALS_TEXT;
    pn_status s = fk == FILE_NPY ? read_npy_values(path, buf, size, &arr, &k)
                                 : parse_text_indices(path, buf, size, &a, &n);
    pn_free(buf);
    if (s != PN_OK) return s;
    if (fk == FILE_NPY) { a = arr.data; n = (long)arr.n; }
    if (vertex) {
        double *vm = pn_malloc_array((size_t)X->nv, sizeof *vm);
        s = vm ? values_to_weights(path, a, n, k, 1, X->nv, X->nf, vm) : PN_ERR_NOMEM;
        if (s == PN_OK) pn_mask_from_vertices(X, vm, rule, m);
        pn_free(vm);
    } else {
        s = values_to_weights(path, a, n, k, 0, X->nv, X->nf, m);
    }
    if (fk == FILE_NPY) pn_npy_free(&arr);
    else pn_free(a);
    return s;
}

pn_status pn_mask_write(const char *path, const double *m, int nf, int flags) {
    if (!pn_mask_is_binary(m, nf)) {
        int64_t shape[1] = {nf};
        return pn_npy_write(path, PN_NPY_FLOAT64, m, 1, shape);
    }
    if (flags) {
        uint8_t *b = pn_malloc_array((size_t)nf + 1, 1);
        if (!b) return PN_ERR_NOMEM;
        for (int t = 0; t < nf; t++) b[t] = m[t] != 0;
        int64_t shape[1] = {nf};
        pn_status s = pn_npy_write(path, PN_NPY_UINT8, b, 1, shape);
        pn_free(b);
        return s;
    }
    int64_t *idx = pn_malloc_array((size_t)nf + 1, sizeof *idx);
    if (!idx) return PN_ERR_NOMEM;
    int64_t k = 0;
    for (int t = 0; t < nf; t++)
        if (m[t] != 0) idx[k++] = t;
    int64_t shape[1] = {k};
    pn_status s = pn_npy_write(path, PN_NPY_INT64, idx, 1, shape);
    pn_free(idx);
    return s;
}

pn_status pn_mask_sphere(const pn_mesh *X, const double c[3], double radius, pn_mask_rule rule,
                         double *m) {
    double *vm = pn_malloc_array((size_t)X->nv, sizeof *vm);
    if (!vm) return PN_ERR_NOMEM;
    for (int v = 0; v < X->nv; v++) {
        double d2 = 0;
        for (int k = 0; k < 3; k++) d2 += (X->V[3 * v + k] - c[k]) * (X->V[3 * v + k] - c[k]);
        vm[v] = d2 <= radius * radius;
    }
    pn_mask_from_vertices(X, vm, rule, m);
    pn_free(vm);
    return PN_OK;
}

pn_status pn_mask_geodesic_disc(const pn_mesh *X, int v0, double radius, pn_mask_rule rule,
                                double *m) {
    if (v0 < 0 || v0 >= X->nv)
        return PN_FAIL(PN_ERR_INVALID, "vertex %d out of range [0, %d)", v0, X->nv);
    uint8_t *src = pn_calloc((size_t)X->nv, 1);
    double *d = pn_malloc_array((size_t)X->nv, sizeof *d);
    pn_status s = PN_ERR_NOMEM;
    if (src && d) {
        src[v0] = 1;
        if ((s = pn_edit_edge_distances(X, src, d)) == PN_OK) {
            for (int v = 0; v < X->nv; v++) d[v] = d[v] <= radius;
            pn_mask_from_vertices(X, d, rule, m);
        }
    }
    pn_free(src);
    pn_free(d);
    return s;
}

void pn_mask_from_labels(const int32_t *labels, int nf, int value, double *m) {
    for (int t = 0; t < nf; t++) m[t] = labels[t] == value;
}

void pn_mask_union(const double *a, const double *b, int nf, double *out) {
    for (int t = 0; t < nf; t++) out[t] = a[t] > b[t] ? a[t] : b[t];
}
void pn_mask_difference(const double *a, const double *b, int nf, double *out) {
    for (int t = 0; t < nf; t++) out[t] = a[t] < 1 - b[t] ? a[t] : 1 - b[t];
}
void pn_mask_intersection(const double *a, const double *b, int nf, double *out) {
    for (int t = 0; t < nf; t++) out[t] = a[t] < b[t] ? a[t] : b[t];
}
void pn_mask_complement(const double *a, int nf, double *out) {
    for (int t = 0; t < nf; t++) out[t] = 1 - a[t];
}

pn_status pn_mask_grow(const pn_mesh *X, const double *m, double d, double *out) {
    uint8_t *src = pn_calloc((size_t)X->nv, 1);
    double *dist = pn_malloc_array((size_t)X->nv, sizeof *dist);
    pn_status s = PN_ERR_NOMEM;
    if (src && dist) {
        for (int t = 0; t < X->nf; t++)
            if (m[t] >= 0.5)
                for (int c = 0; c < 3; c++) src[X->F[3 * t + c]] = 1;
        if ((s = pn_edit_edge_distances(X, src, dist)) == PN_OK)
            for (int t = 0; t < X->nf; t++) {
                const int32_t *q = X->F + 3 * t;
                out[t] = dist[q[0]] <= d && dist[q[1]] <= d && dist[q[2]] <= d ? 1 : m[t];
            }
    }
    pn_free(src);
    pn_free(dist);
    return s;
}

pn_status pn_mask_soften(const pn_mesh *X, const double *m, double h, double *out) {
    PN_ASSERT(h > 0);
    const int nv = X->nv, nf = X->nf;
    pn_status s;
    pn_csr L = {0}, A = {0};
    pn_chol ch = {0};
    double *mass = pn_malloc_array((size_t)nv, sizeof *mass);
    double *u = pn_calloc((size_t)nv, sizeof *u), *aw = pn_calloc((size_t)nv, sizeof *aw);
    int *ri = NULL, *ci = NULL;
    double *val = NULL;
    if (!mass || !u || !aw) { s = PN_ERR_NOMEM; goto fail; }
    for (int t = 0; t < nf; t++) {
        double a = pn_face_area_of(X, t);
        for (int c = 0; c < 3; c++) {
            u[X->F[3 * t + c]] += a * m[t];
            aw[X->F[3 * t + c]] += a;
        }
    }
    for (int v = 0; v < nv; v++) u[v] = aw[v] > 0 ? u[v] / aw[v] : 0;
    PN_TRY(pn_cotan_laplacian(&L, X));
    PN_TRY(pn_lumped_mass(X, 1e-8, mass));
    const double tau = h * h / 8;
    long nnz = L.nnz + nv;
    ri = pn_malloc_array((size_t)nnz, sizeof *ri);
    ci = pn_malloc_array((size_t)nnz, sizeof *ci);
    val = pn_malloc_array((size_t)nnz, sizeof *val);
    if (!ri || !ci || !val) { s = PN_ERR_NOMEM; goto fail; }
    long k = 0;
    for (int i = 0; i < nv; i++) {
        for (long p = L.rowptr[i]; p < L.rowptr[i + 1]; p++) {
            ri[k] = i; ci[k] = L.col[p]; val[k++] = tau * L.val[p];
        }
        ri[k] = i; ci[k] = i; val[k++] = mass[i];
    }
    PN_TRY(pn_csr_from_triplets(&A, nv, nv, nnz, ri, ci, val));
    PN_TRY(pn_chol_factor(&ch, &A));
    for (int v = 0; v < nv; v++) u[v] *= mass[v];
    PN_TRY(pn_chol_solve(&ch, u, 1));
    for (int t = 0; t < nf; t++) {
        double x = (u[X->F[3 * t]] + u[X->F[3 * t + 1]] + u[X->F[3 * t + 2]]) / 3;
        out[t] = x < 0 ? 0 : x > 1 ? 1 : x;
    }
    s = PN_OK;
fail:
    if (s != PN_OK) pn_error_prefix("soft mask (width %g): ", h);
    pn_chol_free(&ch);
    pn_csr_free(&A);
    pn_csr_free(&L);
    pn_free(mass);
    pn_free(u);
    pn_free(aw);
    pn_free(ri);
    pn_free(ci);
    pn_free(val);
    return s;
}
