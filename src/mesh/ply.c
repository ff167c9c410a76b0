/* src/mesh/ply.c — PLY reader (ASCII, binary little/big endian) and binary PLY writer.
 *
 * The reader parses the header into elements and properties, checks that the announced counts can
 * fit in the bytes that follow (so a lying header cannot make us allocate), then reads the vertex
 * element's x/y/z (and red/green/blue when present) and the face element's vertex_indices (or
 * vertex_index) lists, fan-triangulating polygons.  Every other element and property is skipped.
 * Errors name the file and the header line, the body line (ASCII) or the element index (binary).
 */
#include "mesh/mesh.h"
#include "core/fileio.h"

#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef enum { T_NONE, T_I8, T_U8, T_I16, T_U16, T_I32, T_U32, T_F32, T_F64 } ptype;

static const struct { const char *name; ptype t; } type_names[] = {
    {"char", T_I8},   {"int8", T_I8},     {"uchar", T_U8},   {"uint8", T_U8},
    {"short", T_I16}, {"int16", T_I16},   {"ushort", T_U16}, {"uint16", T_U16},
    {"int", T_I32},   {"int32", T_I32},   {"uint", T_U32},   {"uint32", T_U32},
    {"float", T_F32}, {"float32", T_F32}, {"double", T_F64}, {"float64", T_F64},
};
static const int type_size[] = {0, 1, 1, 2, 2, 4, 4, 4, 8};

static ptype parse_type(const char *s) {
    for (size_t i = 0; i < sizeof type_names / sizeof type_names[0]; i++)
        if (!strcmp(s, type_names[i].name)) return type_names[i].t;
    return T_NONE;
}
static int is_integer_type(ptype t) { return t != T_F32 && t != T_F64; }

enum { ROLE_SKIP, ROLE_X, ROLE_Y, ROLE_Z, ROLE_R, ROLE_G, ROLE_B, ROLE_INDICES };

typedef struct {
    char  name[64];
    ptype type;        /* value type */
    ptype count_type;  /* T_NONE for a scalar property */
    int   role;
} prop;

typedef struct {
    char  name[64];
    long long count;
    prop *props;
    int   nprops;
    int   is_vertex, is_face;
} element;

typedef enum { FMT_ASCII, FMT_LE, FMT_BE } plyfmt;

typedef struct {
    const char *name;               /* file name for messages */
    const unsigned char *p, *end;   /* cursor in the body */
    plyfmt fmt;
    long line;                      /* ASCII: current line number (1-based, whole file) */
} reader;

/* ---- header ------------------------------------------------------------------------------ */

static void free_elements(element *el, int n) {
    for (int i = 0; i < n; i++) pn_free(el[i].props);
    pn_free(el);
}

/* Copies the next header line (without \r\n) into buf; returns 0 at the end of data. */
static int next_line(const unsigned char **p, const unsigned char *end, char *buf, size_t n) {
    if (*p >= end) return 0;
    const unsigned char *q = *p;
    while (q < end && *q != '\n') q++;
    size_t len = (size_t)(q - *p);
    if (len && (*p)[len - 1] == '\r') len--;
    if (len >= n) len = n - 1;
    memcpy(buf, *p, len);
    buf[len] = 0;
    *p = q < end ? q + 1 : q;
    return 1;
}

/* The rest of a 'format ascii|binary_little_endian|binary_big_endian 1.0' line (header line ln). */
static pn_status header_format(const char *name, long ln, char **save, plyfmt *fmt) {
    char *f = strtok_r(NULL, " \t", save), *v = strtok_r(NULL, " \t", save);
    if (!f || !v)
        return PN_FAIL(PN_ERR_FORMAT, "%s: header line %ld: incomplete 'format' line", name, ln);
    if (!strcmp(f, "ascii")) *fmt = FMT_ASCII;
    else if (!strcmp(f, "binary_little_endian")) *fmt = FMT_LE;
    else if (!strcmp(f, "binary_big_endian")) *fmt = FMT_BE;
    else
        return PN_FAIL(PN_ERR_FORMAT, "%s: header line %ld: unknown PLY format '%s'", name, ln, f);
    if (strcmp(v, "1.0") != 0)
        return PN_FAIL(PN_ERR_FORMAT, "%s: header line %ld: unsupported PLY version '%s' "
                       "(only 1.0)", name, ln, v);
    return PN_OK;
}

/* The rest of an 'element NAME COUNT' line: the element appended to *el (*nel of them,
 * reallocated; the caller frees them, also on failure). */
static pn_status header_element(const char *name, long ln, char **save, element **el, int *nel) {
    char *en = strtok_r(NULL, " \t", save), *cn = strtok_r(NULL, " \t", save);
    char *cend = NULL;
    long long cnt = cn ? strtoll(cn, &cend, 10) : -1;
    if (!en || !cn || *cend || cnt < 0)
        return PN_FAIL(PN_ERR_FORMAT, "%s: header line %ld: bad element line (expected "
                       "'element NAME COUNT')", name, ln);
    if (cnt > INT_MAX)
        return PN_FAIL(PN_ERR_FORMAT, "%s: header line %ld: element '%s' has %lld entries, "
                       "over the limit of %d", name, ln, en, cnt, INT_MAX);
    element *ne = pn_realloc(*el, (size_t)(*nel + 1) * sizeof *ne);
    if (!ne) return PN_ERR_NOMEM;
    *el = ne;
    element *e = &ne[*nel];
    memset(e, 0, sizeof *e);
    snprintf(e->name, sizeof e->name, "%s", en);
    e->count = cnt;
    e->is_vertex = !strcmp(en, "vertex");
    e->is_face = !strcmp(en, "face");
    (*nel)++;
    return PN_OK;
}

/* The rest of a 'property TYPE NAME' or 'property list COUNT-TYPE VALUE-TYPE NAME' line: the
 * property appended to e with its role (coordinates, colours, face indices). */
static pn_status header_property(const char *name, long ln, char **save, element *e) {
    prop pr;
    memset(&pr, 0, sizeof pr);
    char *t1 = strtok_r(NULL, " \t", save), *pname;
    if (t1 && !strcmp(t1, "list")) {
        char *ct = strtok_r(NULL, " \t", save), *vt = strtok_r(NULL, " \t", save);
        pname = strtok_r(NULL, " \t", save);
        pr.count_type = ct ? parse_type(ct) : T_NONE;
        pr.type = vt ? parse_type(vt) : T_NONE;
        if (!pname || pr.count_type == T_NONE || pr.type == T_NONE ||
            !is_integer_type(pr.count_type))
            return PN_FAIL(PN_ERR_FORMAT, "%s: header line %ld: bad list property (expected "
                           "'property list COUNT-TYPE VALUE-TYPE NAME' with an integer count "
                           "type)", name, ln);
    } else {
        pname = strtok_r(NULL, " \t", save);
        pr.type = t1 ? parse_type(t1) : T_NONE;
        if (!pname || pr.type == T_NONE)
            return PN_FAIL(PN_ERR_FORMAT, "%s: header line %ld: bad property (unknown type "
                           "'%s')", name, ln, t1 ? t1 : "");
    }
    snprintf(pr.name, sizeof pr.name, "%s", pname);
    if (e->is_vertex && pr.count_type == T_NONE) {
        const char *roles[] = {"x", "y", "z", "red", "green", "blue"};
        for (int r = 0; r < 6; r++)
            if (!strcmp(pname, roles[r])) pr.role = ROLE_X + r;
        if (pr.role >= ROLE_R && !(pr.type == T_U8 || pr.type == T_F32 || pr.type == T_F64))
            pr.role = ROLE_SKIP;   /* colours only as uchar or float */
    }
    if (e->is_face && pr.count_type != T_NONE &&
        (!strcmp(pname, "vertex_indices") || !strcmp(pname, "vertex_index"))) {
        if (!is_integer_type(pr.type))
            return PN_FAIL(PN_ERR_FORMAT, "%s: header line %ld: face indices must have an "
                           "integer type", name, ln);
        pr.role = ROLE_INDICES;
    }
    for (int k = 0; k < e->nprops; k++)
        if (pr.role != ROLE_SKIP && e->props[k].role == pr.role)
            return PN_FAIL(PN_ERR_FORMAT, "%s: header line %ld: property '%s' given twice", name,
                           ln, pname);
    prop *np = pn_realloc(e->props, (size_t)(e->nprops + 1) * sizeof *np);
    if (!np) return PN_ERR_NOMEM;
    e->props = np;
    e->props[e->nprops++] = pr;
    return PN_OK;
}

/* The header: *fmt, the elements (*out, *nout of them; free_elements), the body's offset and
 * the header's line count. */
static pn_status parse_header(const char *name, const unsigned char *data, size_t size,
                              plyfmt *fmt, element **out, int *nout, size_t *body, long *lines) {
    const unsigned char *p = data, *end = data + size;
    char line[512];
    element *el = NULL;
    int nel = 0, have_format = 0;
    long ln = 0;
    pn_status s = PN_OK;
    *out = NULL;
    *nout = 0;
    while (1) {
        if (!next_line(&p, end, line, sizeof line)) {
            s = PN_FAIL(PN_ERR_FORMAT, "%s: header not terminated by 'end_header' (truncated "
                        "file?)", name);
            goto fail;
        }
        ln++;
        char *save = NULL, *tok = strtok_r(line, " \t", &save);
        if (ln == 1) {
            if (!tok || strcmp(tok, "ply") != 0) {
                s = PN_FAIL(PN_ERR_FORMAT, "%s: not a PLY file (first line is not 'ply')", name);
                goto fail;
            }
            continue;
        }
        if (!tok || !strcmp(tok, "comment") || !strcmp(tok, "obj_info")) continue;
        if (!strcmp(tok, "end_header")) break;
        if (!strcmp(tok, "format")) {
            PN_TRY(header_format(name, ln, &save, fmt));
            have_format = 1;
        } else if (!strcmp(tok, "element")) {
            PN_TRY(header_element(name, ln, &save, &el, &nel));
        } else if (!strcmp(tok, "property")) {
            if (nel == 0) {
                s = PN_FAIL(PN_ERR_FORMAT, "%s: header line %ld: property before any element",
                            name, ln);
                goto fail;
            }
            PN_TRY(header_property(name, ln, &save, &el[nel - 1]));
        } else {
            s = PN_FAIL(PN_ERR_FORMAT, "%s: header line %ld: unknown keyword '%s'", name, ln, tok);
            goto fail;
        }
    }
    if (!have_format) {
        s = PN_FAIL(PN_ERR_FORMAT, "%s: header has no 'format' line", name);
        goto fail;
    }
    *out = el;
    *nout = nel;
    *body = (size_t)(p - data);
    *lines = ln;
    return PN_OK;
fail:
    free_elements(el, nel);
    return s;
}

/* ---- body values -------------------------------------------------------------------------- */

static const char *where(const reader *r, const element *e, long long i) {
    static _Thread_local char buf[128];
    if (r->fmt == FMT_ASCII) snprintf(buf, sizeof buf, "line %ld (%s %lld)", r->line, e->name, i);
    else snprintf(buf, sizeof buf, "%s %lld", e->name, i);
    return buf;
}

static int is_space(unsigned char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }

/* Reads one value of type t.  Returns 0 on success, -1 at end of data, -2 for a bad token. */
static int read_value(reader *r, ptype t, double *out) {
    if (r->fmt == FMT_ASCII) {
        while (r->p < r->end && is_space(*r->p)) {
            if (*r->p == '\n') r->line++;
            r->p++;
        }
        if (r->p >= r->end) return -1;
        const unsigned char *tok = r->p;
        while (r->p < r->end && !is_space(*r->p) && *r->p) r->p++;
        char buf[64];
        size_t len = (size_t)(r->p - tok);
        if (len >= sizeof buf) return -2;
        memcpy(buf, tok, len);
        buf[len] = 0;
        char *e;
        double v = strtod(buf, &e);
        if (e == buf || *e) return -2;
        if (is_integer_type(t) && (v != floor(v) || !isfinite(v))) return -2;
        *out = v;
        return 0;
    }
    int n = type_size[t];
    if (r->end - r->p < n) return -1;
    unsigned char b[8];
    for (int i = 0; i < n; i++) b[i] = r->fmt == FMT_LE ? r->p[i] : r->p[n - 1 - i];
    r->p += n;
    switch (t) {
    case T_I8:  *out = (int8_t)b[0]; break;
    case T_U8:  *out = b[0]; break;
    case T_I16: *out = (int16_t)(b[0] | b[1] << 8); break;
    case T_U16: *out = (uint16_t)(b[0] | b[1] << 8); break;
    case T_I32: *out = (int32_t)pn_le32(b); break;
    case T_U32: *out = pn_le32(b); break;
    case T_F32: { uint32_t u = pn_le32(b); float f; memcpy(&f, &u, 4); *out = f; break; }
    case T_F64: { uint64_t u = pn_le64(b); double d; memcpy(&d, &u, 8); *out = d; break; }
    default: return -2;
    }
    return 0;
}

static pn_status value_error(const reader *r, const element *e, long long i, const prop *pr,
                             int code) {
    if (code == -1)
        return PN_FAIL(PN_ERR_FORMAT, "%s: truncated: data ends in %s (property '%s'); the header "
                       "announced %lld", r->name, where(r, e, i), pr->name, e->count);
    return PN_FAIL(PN_ERR_FORMAT, "%s: %s: property '%s': not a valid %s value", r->name,
                   where(r, e, i), pr->name, is_integer_type(pr->type) ? "integer" : "number");
}

/* Smallest number of bytes one entry of e can take (to refuse impossible counts early). */
static size_t min_entry_bytes(const element *e, plyfmt fmt) {
    size_t n = 0;
    for (int k = 0; k < e->nprops; k++) {
        if (fmt == FMT_ASCII) n += 2;   /* a digit and a separator */
        else n += (size_t)type_size[e->props[k].count_type != T_NONE ? e->props[k].count_type
                                                                      : e->props[k].type];
    }
    return n ? n : 1;
}

/* ---- reader ------------------------------------------------------------------------------- */

typedef struct { int32_t *F; long n, cap; } tri_buf;

static pn_status tri_push(tri_buf *b, int32_t a, int32_t c, int32_t d, const char *name) {
    if (b->n >= INT_MAX) return PN_FAIL(PN_ERR_FORMAT, "%s: over %d triangles", name, INT_MAX);
    pn_status s = pn_reserve((void **)&b->F, &b->cap, b->n + 1, 3 * sizeof *b->F);
    if (s != PN_OK) return s;
    b->F[3 * b->n] = a; b->F[3 * b->n + 1] = c; b->F[3 * b->n + 2] = d;
    b->n++;
    return PN_OK;
}

/* Reads and discards property pr of entry i of e (a scalar, or a list with its values). */
static pn_status skip_property(reader *r, const element *e, long long i, const prop *pr) {
    double v;
    int c;
    if (pr->count_type == T_NONE) {
        if ((c = read_value(r, pr->type, &v))) return value_error(r, e, i, pr, c);
        return PN_OK;
    }
    if ((c = read_value(r, pr->count_type, &v))) return value_error(r, e, i, pr, c);
    if (v < 0)
        return PN_FAIL(PN_ERR_FORMAT, "%s: %s: list '%s' has negative length", r->name,
                       where(r, e, i), pr->name);
    for (long j = 0, n = (long)v; j < n; j++)   /* each value consumes input: bounded by the file */
        if ((c = read_value(r, pr->type, &v))) return value_error(r, e, i, pr, c);
    return PN_OK;
}

static pn_status read_vertices(reader *r, const element *e, pn_mesh *m) {
    int has[7] = {0};
    for (int k = 0; k < e->nprops; k++) has[e->props[k].role] = 1;
    if (!has[ROLE_X] || !has[ROLE_Y] || !has[ROLE_Z])
        return PN_FAIL(PN_ERR_FORMAT, "%s: vertex element lacks an x, y or z property", r->name);
    int color = has[ROLE_R] && has[ROLE_G] && has[ROLE_B];
    pn_status s = pn_mesh_alloc(m, (int)e->count, 0, color);
    if (s != PN_OK) return s;
    for (long long i = 0; i < e->count; i++) {
        for (int k = 0; k < e->nprops; k++) {
            const prop *pr = &e->props[k];
            double v;
            if (pr->count_type != T_NONE) {   /* a list on vertices: skip its values */
                if ((s = skip_property(r, e, i, pr)) != PN_OK) return s;
                continue;
            }
            int c = read_value(r, pr->type, &v);
            if (c) return value_error(r, e, i, pr, c);
            if (pr->role >= ROLE_X && pr->role <= ROLE_Z) {
                if (!isfinite(v))
                    return PN_FAIL(PN_ERR_FORMAT, "%s: %s: coordinate %s is %s", r->name,
                                   where(r, e, i), pr->name, isnan(v) ? "NaN" : "infinite");
                m->V[3 * i + (pr->role - ROLE_X)] = v;
            } else if (pr->role >= ROLE_R && pr->role <= ROLE_B && color) {
                double c8 = pr->type == T_U8 ? v : floor(v * 255.0 + 0.5);
                if (!(c8 >= 0)) c8 = 0;   /* NaN and negatives */
                if (c8 > 255) c8 = 255;
                m->vcolor[3 * i + (pr->role - ROLE_R)] = (uint8_t)c8;
            }
        }
    }
    return PN_OK;
}

static pn_status read_faces(reader *r, const element *e, tri_buf *tb, int *npoly, long nv_known) {
    int has_idx = 0;
    for (int k = 0; k < e->nprops; k++) has_idx |= e->props[k].role == ROLE_INDICES;
    if (!has_idx)
        return PN_FAIL(PN_ERR_FORMAT, "%s: face element has no 'vertex_indices' (or "
                       "'vertex_index') list", r->name);
    int32_t idx[256];
    for (long long i = 0; i < e->count; i++) {
        for (int k = 0; k < e->nprops; k++) {
            const prop *pr = &e->props[k];
            double v;
            int c;
            if (pr->role != ROLE_INDICES) {
                pn_status s = skip_property(r, e, i, pr);
                if (s != PN_OK) return s;
                continue;
            }
            if ((c = read_value(r, pr->count_type, &v))) return value_error(r, e, i, pr, c);
            long n = (long)v;
            if (n < 3)
                return PN_FAIL(PN_ERR_FORMAT, "%s: %s: face has %ld corner(s); at least 3 needed",
                               r->name, where(r, e, i), n);
            if (n > 256)
                return PN_FAIL(PN_ERR_FORMAT, "%s: %s: face has %ld corners (at most 256 "
                               "supported)", r->name, where(r, e, i), n);
            for (long j = 0; j < n; j++) {
                if ((c = read_value(r, pr->type, &v))) return value_error(r, e, i, pr, c);
                if (v < 0 || (nv_known >= 0 && v >= (double)nv_known) || v > INT32_MAX)
                    return PN_FAIL(PN_ERR_FORMAT, "%s: %s: vertex index %.0f out of range [0, %ld)",
                                   r->name, where(r, e, i), v, nv_known >= 0 ? nv_known : INT_MAX);
                idx[j] = (int32_t)v;
            }
            if (n > 3) (*npoly)++;
            for (long j = 1; j + 1 < n; j++) {
                pn_status s = tri_push(tb, idx[0], idx[j], idx[j + 1], r->name);
                if (s != PN_OK) return s;
            }
        }
    }
    return PN_OK;
}

static pn_status skip_element(reader *r, const element *e) {
    for (long long i = 0; i < e->count; i++)
        for (int k = 0; k < e->nprops; k++) {
            pn_status s = skip_property(r, e, i, &e->props[k]);
            if (s != PN_OK) return s;
        }
    return PN_OK;
}

pn_status pn_ply_parse(pn_mesh *m, const char *name, const unsigned char *data, size_t size) {
    element *el = NULL;
    int nel = 0, npoly = 0;
    size_t body = 0;
    long hlines = 0;
    plyfmt fmt = FMT_ASCII;
    tri_buf tb = {0};
    pn_status s;
    memset(m, 0, sizeof *m);
    if ((s = parse_header(name, data, size, &fmt, &el, &nel, &body, &hlines)) != PN_OK) return s;
    reader r = {name, data + body, data + size, fmt, hlines + 1};
    int vi = -1, fi = -1;
    for (int i = 0; i < nel; i++) {
        if (el[i].is_vertex && vi < 0) vi = i;
        if (el[i].is_face && fi < 0) fi = i;
    }
    if (vi < 0) { s = PN_FAIL(PN_ERR_FORMAT, "%s: no 'vertex' element", name); goto fail; }
    if (fi < 0 || el[fi].count == 0) {
        s = PN_FAIL(PN_ERR_FORMAT, "%s: no faces (a triangle mesh is needed, not a point cloud)",
                    name);
        goto fail;
    }
    if (el[vi].count == 0) { s = PN_FAIL(PN_ERR_FORMAT, "%s: no vertices", name); goto fail; }
    /* Refuse counts the remaining bytes cannot hold, before allocating anything. */
    size_t left = size - body;
    {
        size_t total = 0;
        for (int i = 0; i < nel; i++) {
            size_t per = min_entry_bytes(&el[i], fmt);
            if ((size_t)el[i].count > (SIZE_MAX / 2 - total) / per ||
                total + (size_t)el[i].count * per > left + (fmt == FMT_ASCII)) {
                s = PN_FAIL(PN_ERR_FORMAT, "%s: truncated or bad header: %lld '%s' entries cannot "
                            "fit in the %zu bytes after the header", name, el[i].count,
                            el[i].name, left);
                goto fail;
            }
            total += (size_t)el[i].count * per;
        }
    }
    for (int i = 0; i < nel; i++) {
        if (i == vi) s = read_vertices(&r, &el[i], m);
        else if (i == fi) s = read_faces(&r, &el[i], &tb, &npoly, vi < fi ? el[vi].count : -1);
        else s = skip_element(&r, &el[i]);
        if (s != PN_OK) goto fail;
    }
    if (tb.n == 0) { s = PN_FAIL(PN_ERR_FORMAT, "%s: no faces", name); goto fail; }
    pn_free(m->F);   /* the empty block of pn_mesh_alloc */
    m->F = tb.F;
    m->nf = (int)tb.n;
    tb.F = NULL;
    m->n_polygons = npoly;
    free_elements(el, nel);
    el = NULL;
    nel = 0;
    if ((s = pn_mesh_validate(m, name)) != PN_OK) goto fail;   /* faces before vertices */
    return PN_OK;
fail:
    pn_free(tb.F);
    pn_mesh_free(m);
    free_elements(el, nel);
    return s;
}

/* ---- writer ------------------------------------------------------------------------------- */

static int fits_float(const pn_mesh *m) {
    for (long i = 0; i < 3L * m->nv; i++)
        if ((double)(float)m->V[i] != m->V[i]) return 0;
    return 1;
}

pn_status pn_ply_write(const pn_mesh *m, const char *path, const uint8_t *vcolor,
                       const uint8_t *fcolor) {
    pn_atomic_file a;
    pn_status s = pn_atomic_open(&a, path);
    if (s != PN_OK) return s;
    int as_float = fits_float(m);
    const char *t = as_float ? "float" : "double";
    fprintf(a.f, "ply\nformat binary_little_endian 1.0\ncomment written by pandas %s\n"
            "element vertex %d\nproperty %s x\nproperty %s y\nproperty %s z\n",
            PN_VERSION_STRING, m->nv, t, t, t);
    if (vcolor) fputs("property uchar red\nproperty uchar green\nproperty uchar blue\n", a.f);
    fprintf(a.f, "element face %d\nproperty list uchar int vertex_indices\n", m->nf);
    if (fcolor) fputs("property uchar red\nproperty uchar green\nproperty uchar blue\n", a.f);
    fputs("end_header\n", a.f);
    size_t vsz = (as_float ? 12 : 24) + (vcolor ? 3 : 0), fsz = 13 + (fcolor ? 3 : 0);
    unsigned char *buf = pn_malloc(vsz > fsz ? vsz * 1024 : fsz * 1024);
    if (!buf) { pn_atomic_abort(&a); return PN_ERR_NOMEM; }
    for (int i0 = 0; i0 < m->nv; i0 += 1024) {
        unsigned char *q = buf;
        for (int i = i0; i < m->nv && i < i0 + 1024; i++) {
            for (int k = 0; k < 3; k++) {
                if (as_float) {
                    float f = (float)m->V[3 * i + k];
                    uint32_t u;
                    memcpy(&u, &f, 4);
                    pn_put_le32(q, u);
                    q += 4;
                } else {
                    uint64_t u;
                    memcpy(&u, &m->V[3 * i + k], 8);
                    pn_put_le64(q, u);
                    q += 8;
                }
            }
            if (vcolor) { memcpy(q, vcolor + 3 * i, 3); q += 3; }
        }
        fwrite(buf, 1, (size_t)(q - buf), a.f);
    }
    for (int f0 = 0; f0 < m->nf; f0 += 1024) {
        unsigned char *q = buf;
        for (int f = f0; f < m->nf && f < f0 + 1024; f++) {
            *q++ = 3;
            for (int k = 0; k < 3; k++) { pn_put_le32(q, (uint32_t)m->F[3 * f + k]); q += 4; }
            if (fcolor) { memcpy(q, fcolor + 3 * f, 3); q += 3; }
        }
        fwrite(buf, 1, (size_t)(q - buf), a.f);
    }
    pn_free(buf);
    return pn_atomic_commit(&a);
}
