/* src/core/npy.c — NumPy .npy reader (checked dtype conversion, Fortran -> C order) and writer.
 *
 * Element i of the file (in file order) is loaded as a tagged value (signed, unsigned or float),
 * then stored as the requested dtype with range/integrality checks; Fortran-order arrays are then
 * permuted to C order: C index (i0..i_{d-1}) comes from file offset sum_k i_k * prod_{j<k} n_j.
 */
#include "core/npy.h"
#include "core/fileio.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

size_t pn_npy_dtype_size(pn_npy_dtype t) {
    switch (t) {
    case PN_NPY_BOOL: case PN_NPY_INT8: case PN_NPY_UINT8: return 1;
    case PN_NPY_INT16: case PN_NPY_UINT16: return 2;
    case PN_NPY_INT32: case PN_NPY_UINT32: case PN_NPY_FLOAT32: return 4;
    case PN_NPY_INT64: case PN_NPY_UINT64: case PN_NPY_FLOAT64: return 8;
    default: return 0;
    }
}

const char *pn_npy_dtype_name(pn_npy_dtype t) {
    static const char *names[] = {"as-stored", "bool", "int8", "uint8", "int16", "uint16", "int32",
                                  "uint32", "int64", "uint64", "float32", "float64"};
    return (unsigned)t < sizeof names / sizeof names[0] ? names[t] : "?";
}

static const char *descr_of(pn_npy_dtype t) {
    switch (t) {
    case PN_NPY_BOOL: return "|b1";    case PN_NPY_INT8: return "|i1";
    case PN_NPY_UINT8: return "|u1";   case PN_NPY_INT16: return "<i2";
    case PN_NPY_UINT16: return "<u2";  case PN_NPY_INT32: return "<i4";
    case PN_NPY_UINT32: return "<u4";  case PN_NPY_INT64: return "<i8";
    case PN_NPY_UINT64: return "<u8";  case PN_NPY_FLOAT32: return "<f4";
    case PN_NPY_FLOAT64: return "<f8"; default: return NULL;
    }
}

static int host_is_little(void) {
    const uint16_t one = 1;
    return *(const unsigned char *)&one == 1;
}

void pn_npy_free(pn_npy *a) {
    if (!a) return;
    pn_free(a->data);
    memset(a, 0, sizeof *a);
}

/* ---- header ----------------------------------------------------------------------------- */

/* Finds the value after key ('key' or "key") and ':' in the dict text; NULL if absent. */
static const char *dict_value(const char *h, const char *key) {
    size_t k = strlen(key);
    for (const char *p = h; (p = strstr(p, key)) != NULL; p += k) {
        if (p == h || (p[-1] != '\'' && p[-1] != '"') || (p[k] != '\'' && p[k] != '"')) continue;
        const char *q = p + k + 1;
        while (*q == ' ') q++;
        if (*q != ':') continue;
        q++;
        while (*q == ' ') q++;
        return q;
    }
    return NULL;
}

static pn_status parse_descr(const char *name, const char *v, pn_npy_dtype *t, int *swap) {
    if (*v == '[') return PN_FAIL(PN_ERR_FORMAT, "%s: structured dtypes are not supported", name);
    if (*v != '\'' && *v != '"') return PN_FAIL(PN_ERR_FORMAT, "%s: header: bad 'descr'", name);
    char d[16] = {0};
    int n = 0;
    for (const char *p = v + 1; *p && *p != *v && n < 15; p++) d[n++] = *p;
    if (n < 3) return PN_FAIL(PN_ERR_FORMAT, "%s: header: bad 'descr' '%s'", name, d);
    char order = d[0], kind = d[1];
    int size = atoi(d + 2);
    if (order != '<' && order != '>' && order != '|' && order != '=')
        return PN_FAIL(PN_ERR_FORMAT, "%s: header: unknown byte order in dtype '%s'", name, d);
    *swap = (order == '>' && host_is_little()) || (order == '<' && !host_is_little());
    pn_npy_dtype r = PN_NPY_AS_STORED;
    if (kind == 'b' && size == 1) r = PN_NPY_BOOL;
    else if (kind == 'i') r = size == 1 ? PN_NPY_INT8 : size == 2 ? PN_NPY_INT16 : size == 4 ? PN_NPY_INT32
                            : size == 8 ? PN_NPY_INT64 : PN_NPY_AS_STORED;
    else if (kind == 'u') r = size == 1 ? PN_NPY_UINT8 : size == 2 ? PN_NPY_UINT16 : size == 4 ? PN_NPY_UINT32
                            : size == 8 ? PN_NPY_UINT64 : PN_NPY_AS_STORED;
    else if (kind == 'f') r = size == 4 ? PN_NPY_FLOAT32 : size == 8 ? PN_NPY_FLOAT64 : PN_NPY_AS_STORED;
    if (r == PN_NPY_AS_STORED)
        return PN_FAIL(PN_ERR_FORMAT, "%s: dtype '%s' is not supported (bool, int8..64, uint8..64, "
                       "float32, float64)", name, d);
    *t = r;
    return PN_OK;
}

static pn_status parse_shape(const char *name, const char *v, int *ndim, int64_t *shape) {
    if (*v != '(') return PN_FAIL(PN_ERR_FORMAT, "%s: header: 'shape' is not a tuple", name);
    const char *p = v + 1;
    *ndim = 0;
    for (;;) {
        while (*p == ' ' || *p == ',') p++;
        if (*p == ')') break;
        char *end;
        long long x = strtoll(p, &end, 10);
        if (end == p || x < 0)
            return PN_FAIL(PN_ERR_FORMAT, "%s: header: bad dimension in 'shape'", name);
        if (*ndim == PN_NPY_MAX_DIMS)
            return PN_FAIL(PN_ERR_FORMAT, "%s: more than %d dimensions", name, PN_NPY_MAX_DIMS);
        shape[(*ndim)++] = x;
        p = end;
        while (*p == ' ' || *p == 'L') p++;
        if (*p != ',' && *p != ')')
            return PN_FAIL(PN_ERR_FORMAT, "%s: header: bad 'shape'", name);
    }
    return PN_OK;
}

/* ---- element conversion ----------------------------------------------------------------- */

typedef struct { int kind; int64_t i; uint64_t u; double d; } value;   /* kind 0 int, 1 uint, 2 float */

static uint64_t load_bits(const unsigned char *p, size_t sz, int swap) {
    unsigned char b[8];
    for (size_t k = 0; k < sz; k++) b[k] = swap ? p[sz - 1 - k] : p[k];
    uint64_t r = 0;
    switch (sz) {
    case 1: r = b[0]; break;
    case 2: { uint16_t x; memcpy(&x, b, 2); r = x; } break;
    case 4: { uint32_t x; memcpy(&x, b, 4); r = x; } break;
    default: memcpy(&r, b, 8);
    }
    return r;
}

static value load(const unsigned char *p, pn_npy_dtype t, int swap) {
    uint64_t b = load_bits(p, pn_npy_dtype_size(t), swap);
    value v = {0, 0, 0, 0};
    switch (t) {
    case PN_NPY_INT8:  v.i = (int8_t)b; break;
    case PN_NPY_INT16: v.i = (int16_t)b; break;
    case PN_NPY_INT32: v.i = (int32_t)b; break;
    case PN_NPY_INT64: v.i = (int64_t)b; break;
    case PN_NPY_BOOL: case PN_NPY_UINT8: case PN_NPY_UINT16: case PN_NPY_UINT32: case PN_NPY_UINT64:
        v.kind = 1; v.u = b; break;
    case PN_NPY_FLOAT32: { uint32_t x = (uint32_t)b; float f; memcpy(&f, &x, 4); v.kind = 2; v.d = f; } break;
    default: { double d; memcpy(&d, &b, 8); v.kind = 2; v.d = d; } break;
    }
    return v;
}

static int is_float(pn_npy_dtype t) { return t == PN_NPY_FLOAT32 || t == PN_NPY_FLOAT64; }

/* Range of integer dtypes as [lo, hi] (uint64 hi saturates at INT64_MAX for the int path). */
static void int_range(pn_npy_dtype t, int64_t *lo, uint64_t *hi) {
    switch (t) {
    case PN_NPY_BOOL:   *lo = 0; *hi = 1; break;
    case PN_NPY_INT8:   *lo = INT8_MIN; *hi = INT8_MAX; break;
    case PN_NPY_UINT8:  *lo = 0; *hi = UINT8_MAX; break;
    case PN_NPY_INT16:  *lo = INT16_MIN; *hi = INT16_MAX; break;
    case PN_NPY_UINT16: *lo = 0; *hi = UINT16_MAX; break;
    case PN_NPY_INT32:  *lo = INT32_MIN; *hi = INT32_MAX; break;
    case PN_NPY_UINT32: *lo = 0; *hi = UINT32_MAX; break;
    case PN_NPY_INT64:  *lo = INT64_MIN; *hi = INT64_MAX; break;
    default:            *lo = 0; *hi = UINT64_MAX; break;
    }
}

static void store_bits(void *dst, int64_t k, pn_npy_dtype t, uint64_t b) {
    unsigned char *p = (unsigned char *)dst + (size_t)k * pn_npy_dtype_size(t);
    switch (pn_npy_dtype_size(t)) {
    case 1: *p = (unsigned char)b; break;
    case 2: { uint16_t x = (uint16_t)b; memcpy(p, &x, 2); } break;
    case 4: { uint32_t x = (uint32_t)b; memcpy(p, &x, 4); } break;
    default: memcpy(p, &b, 8);
    }
}

/* Stores v as element k of dst (dtype t); on a value that does not fit, fails naming it. */
static pn_status store(void *dst, int64_t k, pn_npy_dtype t, value v, const char *name) {
    if (is_float(t)) {
        double d = v.kind == 0 ? (double)v.i : v.kind == 1 ? (double)v.u : v.d;
        if (t == PN_NPY_FLOAT32) {
            float f = (float)d;
            memcpy((unsigned char *)dst + 4 * k, &f, 4);
        } else {
            memcpy((unsigned char *)dst + 8 * k, &d, 8);
        }
        return PN_OK;
    }
    int64_t lo;
    uint64_t hi;
    int_range(t, &lo, &hi);
    if (v.kind == 2) {
        if (!isfinite(v.d) || v.d != floor(v.d))
            return PN_FAIL(PN_ERR_FORMAT, "%s: element %lld is %g, not %s", name, (long long)k, v.d,
                           t == PN_NPY_BOOL ? "0 or 1" : "an integer");
        if (v.d < -9.2e18 || v.d > 1.8e19 || v.d < (double)lo || v.d > (double)hi)
            goto range_d;
        if (v.d < 0) { v.kind = 0; v.i = (int64_t)v.d; }
        else { v.kind = 1; v.u = (uint64_t)v.d; }
    }
    if (v.kind == 0 && v.i >= 0) { v.kind = 1; v.u = (uint64_t)v.i; }
    if (v.kind == 0) {
        if (v.i < lo)
            return PN_FAIL(PN_ERR_FORMAT, "%s: element %lld is %lld, out of the range of %s", name,
                           (long long)k, (long long)v.i, pn_npy_dtype_name(t));
        store_bits(dst, k, t, (uint64_t)v.i);
        return PN_OK;
    }
    if (v.u > hi)
        return PN_FAIL(PN_ERR_FORMAT, "%s: element %lld is %llu, out of the range of %s", name,
                       (long long)k, (unsigned long long)v.u, pn_npy_dtype_name(t));
    store_bits(dst, k, t, v.u);
    return PN_OK;
range_d:
    return PN_FAIL(PN_ERR_FORMAT, "%s: element %lld is %g, out of the range of %s", name,
                   (long long)k, v.d, pn_npy_dtype_name(t));
}

/* ---- reading ---------------------------------------------------------------------------- */

pn_status pn_npy_parse(pn_npy *a, const char *name, const unsigned char *bytes, size_t size,
                       pn_npy_dtype want) {
    pn_status s = PN_OK;
    char *hdr = NULL;
    void *tmp = NULL;
    memset(a, 0, sizeof *a);
    if (size < 10 || memcmp(bytes, "\x93NUMPY", 6) != 0)
        return PN_FAIL(PN_ERR_FORMAT, "%s: not an .npy file (no \\x93NUMPY magic)", name);
    int major = bytes[6];
    size_t hlen, off;
    if (major == 1) { hlen = (size_t)bytes[8] | (size_t)bytes[9] << 8; off = 10; }
    else if (major == 2 || major == 3) {
        if (size < 12) return PN_FAIL(PN_ERR_FORMAT, "%s: truncated header", name);
        hlen = pn_le32(bytes + 8); off = 12;
    } else {
        return PN_FAIL(PN_ERR_FORMAT, "%s: .npy format version %d.%d is not supported", name,
                       major, bytes[7]);
    }
    if (hlen > size - off) return PN_FAIL(PN_ERR_FORMAT, "%s: truncated header", name);
    if (!(hdr = pn_malloc(hlen + 1))) return PN_ERR_NOMEM;
    memcpy(hdr, bytes + off, hlen);
    hdr[hlen] = 0;
    off += hlen;

    pn_npy_dtype stored = PN_NPY_AS_STORED;
    int swap = 0, fortran = 0;
    const char *v;
    if (!(v = dict_value(hdr, "descr"))) { s = PN_FAIL(PN_ERR_FORMAT, "%s: header lacks 'descr'", name); goto fail; }
    PN_TRY(parse_descr(name, v, &stored, &swap));
    if (!(v = dict_value(hdr, "fortran_order"))) {
        s = PN_FAIL(PN_ERR_FORMAT, "%s: header lacks 'fortran_order'", name);
        goto fail;
    }
    fortran = !strncmp(v, "True", 4);
    if (!(v = dict_value(hdr, "shape"))) { s = PN_FAIL(PN_ERR_FORMAT, "%s: header lacks 'shape'", name); goto fail; }
    PN_TRY(parse_shape(name, v, &a->ndim, a->shape));

    int64_t n = 1;
    for (int k = 0; k < a->ndim; k++) {
        if (a->shape[k] != 0 && n > INT64_MAX / 16 / a->shape[k]) {
            s = PN_FAIL(PN_ERR_FORMAT, "%s: shape too large", name);
            goto fail;
        }
        n *= a->shape[k];
    }
    size_t esz = pn_npy_dtype_size(stored);
    if ((uint64_t)n > (size - off) / esz) {
        s = PN_FAIL(PN_ERR_FORMAT, "%s: truncated data: shape needs %lld elements of %zu bytes, "
                    "the file holds %zu bytes after the header", name, (long long)n, esz, size - off);
        goto fail;
    }
    a->n = n;
    a->dtype = want == PN_NPY_AS_STORED ? stored : want;
    size_t osz = pn_npy_dtype_size(a->dtype);
    if (!(tmp = pn_malloc_array((size_t)n, osz))) { s = PN_ERR_NOMEM; goto fail; }
    const unsigned char *src = bytes + off;
    if (a->dtype == stored) {
        for (int64_t i = 0; i < n; i++) store_bits(tmp, i, stored, load_bits(src + i * esz, esz, swap));
        if (stored == PN_NPY_BOOL)
            for (int64_t i = 0; i < n; i++)
                if (((unsigned char *)tmp)[i] > 1) {
                    s = PN_FAIL(PN_ERR_FORMAT, "%s: element %lld of a bool array is %u", name,
                                (long long)i, ((unsigned char *)tmp)[i]);
                    goto fail;
                }
    } else {
        for (int64_t i = 0; i < n; i++) PN_TRY(store(tmp, i, a->dtype, load(src + i * esz, stored, swap), name));
    }
    if (fortran && a->ndim > 1 && n > 0) {
        /* file offset of C-order element: sum_k idx_k * fstride_k, fstride_0 = 1 */
        if (!(a->data = pn_malloc_array((size_t)n, osz))) { s = PN_ERR_NOMEM; goto fail; }
        int64_t idx[PN_NPY_MAX_DIMS] = {0}, fstride[PN_NPY_MAX_DIMS];
        fstride[0] = 1;
        for (int k = 1; k < a->ndim; k++) fstride[k] = fstride[k - 1] * a->shape[k - 1];
        for (int64_t c = 0; c < n; c++) {
            int64_t f = 0;
            for (int k = 0; k < a->ndim; k++) f += idx[k] * fstride[k];
            memcpy((unsigned char *)a->data + c * osz, (unsigned char *)tmp + f * osz, osz);
            for (int k = a->ndim - 1; k >= 0; k--) {   /* odometer over C order */
                if (++idx[k] < a->shape[k]) break;
                idx[k] = 0;
            }
        }
        pn_free(tmp);
    } else {
        a->data = tmp;
    }
    pn_free(hdr);
    return PN_OK;
fail:
    pn_free(hdr);
    pn_free(tmp);
    memset(a, 0, sizeof *a);
    return s;
}

pn_status pn_npy_read(pn_npy *a, const char *path, pn_npy_dtype want) {
    unsigned char *data;
    size_t size;
    memset(a, 0, sizeof *a);
    pn_status s = pn_read_file(path, PN_NPY_MAX_FILE_BYTES, &data, &size);
    if (s != PN_OK) return s;
    s = pn_npy_parse(a, path, data, size, want);
    pn_free(data);
    return s;
}

pn_status pn_npy_read_int32(pn_npy *a, const char *path) { return pn_npy_read(a, path, PN_NPY_INT32); }
pn_status pn_npy_read_double(pn_npy *a, const char *path) { return pn_npy_read(a, path, PN_NPY_FLOAT64); }
pn_status pn_npy_read_float(pn_npy *a, const char *path) { return pn_npy_read(a, path, PN_NPY_FLOAT32); }
pn_status pn_npy_read_uint8(pn_npy *a, const char *path) { return pn_npy_read(a, path, PN_NPY_UINT8); }

/* ---- writing ---------------------------------------------------------------------------- */

pn_status pn_npy_write(const char *path, pn_npy_dtype dtype, const void *data, int ndim,
                       const int64_t *shape) {
    PN_ASSERT(descr_of(dtype) != NULL && ndim >= 0 && ndim <= PN_NPY_MAX_DIMS);
    char dict[512];
    int len = snprintf(dict, sizeof dict, "{'descr': '%s', 'fortran_order': False, 'shape': (",
                       descr_of(dtype));
    int64_t n = 1;
    for (int k = 0; k < ndim; k++) {   /* "()", "(n,)" or "(a, b, c)" as numpy writes them */
        PN_ASSERT(shape[k] >= 0);
        len += snprintf(dict + len, sizeof dict - (size_t)len, "%s%lld", k ? ", " : "",
                        (long long)shape[k]);
        n *= shape[k];
    }
    len += snprintf(dict + len, sizeof dict - (size_t)len, ndim == 1 ? ",)" : ")");
    len += snprintf(dict + len, sizeof dict - (size_t)len, ", }");
    /* numpy (>= 1.24) reserves room for the first axis to grow to 21 digits; we do the same, so
     * our headers are byte-identical to np.save's */
    if (ndim > 0) {
        int digits = snprintf(NULL, 0, "%lld", (long long)shape[0]);
        len += snprintf(dict + len, sizeof dict - (size_t)len, "%*s", 21 - digits, "");
    }
    /* total header (magic 6 + version 2 + length 2 + dict + padding + '\n') is a multiple of 64 */
    int major = 1, pre = 10;
    int total = (pre + len + 1 + 63) / 64 * 64;
    if (total - pre > 65535) { major = 2; pre = 12; total = (pre + len + 1 + 63) / 64 * 64; }
    unsigned char head[640];
    PN_ASSERT(total <= (int)sizeof head);
    memcpy(head, "\x93NUMPY", 6);
    head[6] = (unsigned char)major;
    head[7] = 0;
    int hlen = total - pre;
    if (major == 1) { head[8] = (unsigned char)(hlen & 255); head[9] = (unsigned char)(hlen >> 8); }
    else pn_put_le32(head + 8, (uint32_t)hlen);
    memcpy(head + pre, dict, (size_t)len);
    memset(head + pre + len, ' ', (size_t)(total - pre - len - 1));
    head[total - 1] = '\n';

    pn_atomic_file af;
    pn_status s = pn_atomic_open(&af, path);
    if (s != PN_OK) return s;
    fwrite(head, 1, (size_t)total, af.f);
    size_t esz = pn_npy_dtype_size(dtype);
    if (host_is_little() || esz == 1) {
        fwrite(data, esz, (size_t)n, af.f);
    } else {
        for (int64_t i = 0; i < n; i++) {
            unsigned char b[8];
            const unsigned char *p = (const unsigned char *)data + i * esz;
            for (size_t k = 0; k < esz; k++) b[k] = p[esz - 1 - k];
            fwrite(b, 1, esz, af.f);
        }
    }
    return pn_atomic_commit(&af);
}
