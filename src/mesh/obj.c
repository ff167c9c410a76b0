/* src/mesh/obj.c — Wavefront OBJ reader and writer (geometry only).
 *
 * Reads `v` (x y z, optional w, optional r g b colours) and `f` corners `i`, `i/j`, `i//k`,
 * `i/j/k` with 1-based or negative (relative) indices; polygons are fan-triangulated; every other
 * statement is skipped.  A first pass counts the vertices so that a positive index can be checked
 * on its own line.  Errors name the file and the line.
 */
#include "mesh/mesh.h"
#include "core/fileio.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct {
    const char *name;
    const unsigned char *p, *end;
    long line;
} cursor;

/* Next line as [*s, *e) without the newline; returns 0 at the end. */
static int next_line(cursor *c, const char **s, const char **e) {
    if (c->p >= c->end) return 0;
    const unsigned char *q = c->p;
    while (q < c->end && *q != '\n') q++;
    *s = (const char *)c->p;
    *e = (const char *)q;
    c->p = q < c->end ? q + 1 : q;
    c->line++;
    return 1;
}

static int is_blank(char ch) { return ch == ' ' || ch == '\t' || ch == '\r' || ch == '\0'; }

/* Copies the next whitespace-separated token of [*s, e) into buf; returns its length (0: none). */
static size_t next_token(const char **s, const char *e, char *buf, size_t n) {
    const char *p = *s;
    while (p < e && is_blank(*p)) p++;
    const char *t = p;
    while (p < e && !is_blank(*p)) p++;
    size_t len = (size_t)(p - t);
    *s = p;
    if (len >= n) len = n - 1;   /* over-long tokens are caught as bad numbers */
    memcpy(buf, t, len);
    buf[len] = 0;
    return (size_t)(p - t);
}

static int keyword_is(const char *s, const char *e, const char *kw) {
    size_t n = strlen(kw);
    return (size_t)(e - s) >= n && !memcmp(s, kw, n) && (s + n == e || is_blank(s[n]));
}

typedef struct { void *p; long n, cap; size_t elem; } vec;

static pn_status vec_reserve(vec *v, long more) {
    return pn_reserve(&v->p, &v->cap, v->n + more, v->elem);
}

/* The values of a 'v x y z [w] [r g b]' line after its keyword ([p, le), line c->line): the vertex
 * appended to V and its colour to C (black without one; *ncolor counts the lines with one). */
static pn_status obj_vertex_line(const cursor *c, const char *p, const char *le, vec *V, vec *C,
                                 long *ncolor) {
    const char *name = c->name;
    char tok[128];
    double x[7];
    int n = 0;
    size_t len;
    pn_status s;
    while ((len = next_token(&p, le, tok, sizeof tok)) > 0) {
        char *e;
        if (n == 7)
            return PN_FAIL(PN_ERR_FORMAT, "%s: line %ld: too many values on a 'v' line", name,
                           c->line);
        errno = 0;
        x[n] = strtod(tok, &e);
        if (e == tok || *e || len >= sizeof tok)
            return PN_FAIL(PN_ERR_FORMAT, "%s: line %ld: '%s' is not a number", name, c->line,
                           tok);
        n++;
    }
    if (n < 3)
        return PN_FAIL(PN_ERR_FORMAT, "%s: line %ld: a 'v' line needs x y z (got %d value%s)",
                       name, c->line, n, n == 1 ? "" : "s");
    for (int k = 0; k < 3; k++)
        if (!isfinite(x[k]))
            return PN_FAIL(PN_ERR_FORMAT, "%s: line %ld: vertex %ld: coordinate %c is %s", name,
                           c->line, V->n, "xyz"[k], isnan(x[k]) ? "NaN" : "infinite");
    if ((s = vec_reserve(V, 1)) != PN_OK || (s = vec_reserve(C, 1)) != PN_OK) return s;
    memcpy((double *)V->p + 3 * V->n, x, 3 * sizeof(double));
    double *col = (double *)C->p + 3 * C->n;
    if (n >= 6) { memcpy(col, x + n - 3, 3 * sizeof(double)); (*ncolor)++; }
    else col[0] = col[1] = col[2] = 0;
    V->n++;
    C->n++;
    return PN_OK;
}

/* The corners of an 'f' line after its keyword ([p, le), line c->line; nv vertices read so far,
 * nv_total in the file): its fan of triangles appended to F (*npoly counts the faces of more
 * than 3 corners). */
static pn_status obj_face_line(const cursor *c, const char *p, const char *le, long nv,
                               long nv_total, vec *F, int *npoly) {
    const char *name = c->name;
    char tok[128];
    int32_t idx[256];
    int n = 0;
    size_t len;
    while ((len = next_token(&p, le, tok, sizeof tok)) > 0) {
        if (n == 256)
            return PN_FAIL(PN_ERR_FORMAT, "%s: line %ld: face with over 256 corners", name,
                           c->line);
        char *e;
        errno = 0;
        long v = strtol(tok, &e, 10);
        int ok = e != tok && (*e == 0 || *e == '/') && errno == 0 && len < sizeof tok;
        for (const char *q = e; ok && *q; q++)   /* texture/normal part: digits, '-', '/' */
            ok = (*q >= '0' && *q <= '9') || *q == '-' || *q == '/';
        if (!ok)
            return PN_FAIL(PN_ERR_FORMAT, "%s: line %ld: bad face corner '%s'", name, c->line,
                           tok);
        long r = v > 0 ? v - 1 : nv + v;   /* negative: relative to vertices so far */
        if (v == 0 || r < 0 || r >= nv_total)
            return PN_FAIL(PN_ERR_FORMAT, "%s: line %ld: vertex index %ld out of range (%ld "
                           "vertices%s)", name, c->line, v, v < 0 ? nv : nv_total,
                           v < 0 ? " so far" : " in the file");
        idx[n++] = (int32_t)r;
    }
    if (n < 3)
        return PN_FAIL(PN_ERR_FORMAT, "%s: line %ld: face has %d corner(s); at least 3 needed",
                       name, c->line, n);
    if (n > 3) (*npoly)++;
    if (F->n + n - 2 > INT_MAX)
        return PN_FAIL(PN_ERR_FORMAT, "%s: over %d triangles", name, INT_MAX);
    pn_status s = vec_reserve(F, n - 2);
    if (s != PN_OK) return s;
    for (int j = 1; j + 1 < n; j++) {
        int32_t *t = (int32_t *)F->p + 3 * F->n++;
        t[0] = idx[0]; t[1] = idx[j]; t[2] = idx[j + 1];
    }
    return PN_OK;
}

pn_status pn_obj_parse(pn_mesh *m, const char *name, const unsigned char *data, size_t size) {
    pn_status s = PN_OK;
    cursor c = {name, data, data + size, 0};
    const char *ls, *le;
    memset(m, 0, sizeof *m);

    long nv_total = 0;   /* pass 1: count vertices */
    while (next_line(&c, &ls, &le)) {
        while (ls < le && is_blank(*ls)) ls++;
        if (keyword_is(ls, le, "v")) nv_total++;
    }
    if (nv_total > INT_MAX)
        return PN_FAIL(PN_ERR_FORMAT, "%s: %ld vertices, over the limit of %d", name, nv_total,
                       INT_MAX);
    if (nv_total == 0) return PN_FAIL(PN_ERR_FORMAT, "%s: no vertices ('v' lines)", name);

    vec V = {NULL, 0, 0, 3 * sizeof(double)}, C = {NULL, 0, 0, 3 * sizeof(double)};
    vec F = {NULL, 0, 0, 3 * sizeof(int32_t)};
    long ncolor = 0;
    int npoly = 0;
    c = (cursor){name, data, data + size, 0};
    while (next_line(&c, &ls, &le)) {
        while (ls < le && is_blank(*ls)) ls++;
        if (keyword_is(ls, le, "v"))
            PN_TRY(obj_vertex_line(&c, ls + 1, le, &V, &C, &ncolor));
        else if (keyword_is(ls, le, "f"))
            PN_TRY(obj_face_line(&c, ls + 1, le, V.n, nv_total, &F, &npoly));
        /* everything else (#, vt, vn, g, o, s, usemtl, mtllib, l, p, ...) is skipped */
    }
    if (F.n == 0) { s = PN_FAIL(PN_ERR_FORMAT, "%s: no faces ('f' lines)", name); goto fail; }
    PN_TRY(pn_mesh_alloc(m, (int)V.n, 0, ncolor == V.n));
    memcpy(m->V, V.p, (size_t)V.n * 3 * sizeof(double));
    if (m->vcolor)
        for (long i = 0; i < 3 * V.n; i++) {
            double x = floor(((double *)C.p)[i] * 255.0 + 0.5);
            m->vcolor[i] = (uint8_t)(x < 0 ? 0 : x > 255 ? 255 : x);
        }
    pn_free(m->F);
    m->F = F.p;
    m->nf = (int)F.n;
    F.p = NULL;
    m->n_polygons = npoly;
    pn_free(V.p);
    pn_free(C.p);
    V.p = C.p = NULL;
    /* the invariants every consumer relies on, as the PLY reader checks them (coordinates
     * within +-PN_MESH_MAX_COORD among them) */
    if ((s = pn_mesh_validate(m, name)) != PN_OK) goto fail;
    return PN_OK;
fail:
    pn_free(V.p);
    pn_free(C.p);
    pn_free(F.p);
    pn_mesh_free(m);
    return s;
}

/* Shortest of %.9g / %.17g that reads back to exactly x. */
static void fmt_exact(char *buf, size_t n, double x) {
    snprintf(buf, n, "%.9g", x);
    if (strtod(buf, NULL) != x) snprintf(buf, n, "%.17g", x);
}

pn_status pn_obj_write(const pn_mesh *m, const char *path) {
    pn_atomic_file a;
    pn_status s = pn_atomic_open(&a, path);
    if (s != PN_OK) return s;
    fprintf(a.f, "# written by pandas %s: %d vertices, %d triangles\n", PN_VERSION_STRING, m->nv,
            m->nf);
    char x[32], y[32], z[32];
    for (int i = 0; i < m->nv; i++) {
        fmt_exact(x, sizeof x, m->V[3 * i]);
        fmt_exact(y, sizeof y, m->V[3 * i + 1]);
        fmt_exact(z, sizeof z, m->V[3 * i + 2]);
        if (m->vcolor)
            fprintf(a.f, "v %s %s %s %.6g %.6g %.6g\n", x, y, z, m->vcolor[3 * i] / 255.0,
                    m->vcolor[3 * i + 1] / 255.0, m->vcolor[3 * i + 2] / 255.0);
        else fprintf(a.f, "v %s %s %s\n", x, y, z);
    }
    for (int f = 0; f < m->nf; f++)
        fprintf(a.f, "f %ld %ld %ld\n", (long)m->F[3 * f] + 1, (long)m->F[3 * f + 1] + 1,
                (long)m->F[3 * f + 2] + 1);
    return pn_atomic_commit(&a);
}
