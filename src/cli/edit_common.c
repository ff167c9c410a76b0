/* src/cli/edit_common.c — what the editing commands (interp, partial, deform, transfer, mix,
 * stats, mask) share: `--render FILE`, a
 * strip of the source and the meshes a command wrote with the mask in colour and one camera for
 * all panels (src/render/render.h), or an animation when FILE ends in .gif; and the anchor of
 * `--anchor` (deform, interp): vertex sets and masks turned into the decode's anchor weights. */
#include "cli/cli.h"
#include "core/fileio.h"
#include "core/npy.h"
#include "edit/mask.h"
#include "edit/session.h"
#include "render/render.h"

#include <ctype.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#define TRY(e) do { pn_status s_ = (e); if (s_ != PN_OK) return s_; } while (0)

int cli_render_results(const char *path, const pn_mesh *X, const double *const *V, int n,
                       const char *const *captions, const double *mask) {
    return pn_render_results(path, X, V, n, captions, mask, NULL) == PN_OK ? 0 : cli_fail();
}

cli_anchor_kind cli_anchor_parse(const char *spec, const char **file) {
    *file = NULL;
    if (!spec || !strcmp(spec, "centroid")) return CLI_ANCHOR_CENTROID;
    static const char *const pre[2] = {"vertices:", "mask:"};
    for (int k = 0; k < 2; k++) {
        size_t n = strlen(pre[k]);
        if (!strncmp(spec, pre[k], n) && spec[n]) {
            *file = spec + n;
            return k == 0 ? CLI_ANCHOR_VERTICES : CLI_ANCHOR_MASK;
        }
    }
    return CLI_ANCHOR_BAD;
}

/* A text list of vertex indices (whitespace or commas, '#' comments) -> a (*n values, allocated). */
static pn_status text_indices(const char *path, const char *p, double **a, long *n) {
    long cap = 64, k = 0;
    int line = 1;
    double *v = pn_malloc_array((size_t)cap, sizeof *v);
    while (v && *p) {
        if (*p == '#') { while (*p && *p != '\n') p++; continue; }
        if (*p == '\n') line++;
        if (isspace((unsigned char)*p) || *p == ',') { p++; continue; }
        char *e;
        long x = strtol(p, &e, 10);
        if (e == p || (*e && !isspace((unsigned char)*e) && *e != ',' && *e != '#')) {
            int len = 0;
            while (p[len] && !isspace((unsigned char)p[len]) && p[len] != ',' && len < 40) len++;
            pn_free(v);
            return PN_FAIL(PN_ERR_FORMAT, "%s: line %d: '%.*s' is not a vertex index", path, line,
                           len, p);
        }
        if (k == cap) {
            double *nv = pn_realloc(v, (size_t)(cap *= 2) * sizeof *v);
            if (!nv) { pn_free(v); v = NULL; break; }
            v = nv;
        }
        v[k++] = (double)x;
        p = e;
    }
    if (!v) return PN_ERR_NOMEM;
    *a = v;
    *n = k;
    return PN_OK;
}

typedef enum { VSET_TEXT, VSET_INT, VSET_FLOAT, VSET_BOOL } vset_kind;

/* The values of a vertex-set file (a, *n values, allocated): an .npy array (1-D; *k its dtype's
 * kind) or a text index list (*k = VSET_TEXT). */
static pn_status vertex_file_values(const char *path, double **a, long *n, vset_kind *k) {
    unsigned char *buf;
    size_t size;
    *k = VSET_TEXT;
    TRY(pn_read_file(path, PN_NPY_MAX_FILE_BYTES, &buf, &size));
    pn_status s = PN_OK;
    if (size >= 6 && !memcmp(buf, "\x93NUMPY", 6)) {
        pn_npy raw, d;
        if ((s = pn_npy_parse(&raw, path, buf, size, PN_NPY_AS_STORED)) == PN_OK) {
            *k = raw.dtype == PN_NPY_FLOAT32 || raw.dtype == PN_NPY_FLOAT64 ? VSET_FLOAT
               : raw.dtype == PN_NPY_BOOL ? VSET_BOOL : VSET_INT;
            const int one_d = raw.ndim == 1 || (raw.ndim == 2 && (raw.shape[0] == 1 || raw.shape[1] == 1));
            if (!one_d)
                s = PN_FAIL(PN_ERR_INVALID, "%s: a vertex set is a 1-D array (n), (n, 1) or (1, n);"
                            " this one has %d dimensions", path, raw.ndim);
            pn_npy_free(&raw);
        }
        if (s == PN_OK && (s = pn_npy_parse(&d, path, buf, size, PN_NPY_FLOAT64)) == PN_OK) {
            *a = d.data;   /* owned by the caller now */
            *n = (long)d.n;
        }
    } else if (size >= 4 && (!memcmp(buf, "ply\n", 4) || !memcmp(buf, "ply\r", 4))) {
        s = PN_FAIL(PN_ERR_INVALID, "%s: a painted mesh is a mask: give it as --anchor mask:%s",
                    path, path);
    } else {
        s = text_indices(path, (const char *)buf, a, n);
    }
    pn_free(buf);
    return s;
}

/* --anchor vertices:FILE -> w (nv): per-vertex flags or weights, or an index list (the rules of
 * docs/formats.md "Anchor vertex sets"). */
static pn_status vertex_set_weights(const char *path, int nv, double *w) {
    double *a = NULL;
    long n = 0;
    vset_kind k;
    TRY(vertex_file_values(path, &a, &n, &k));
    int zero_one = 1, integral = 1;
    long bad = -1;
    for (long i = 0; i < n; i++) {
        zero_one &= a[i] == 0 || a[i] == 1;
        integral &= a[i] == floor(a[i]);
        if (!(a[i] >= 0 && a[i] <= 1) && bad < 0) bad = i;
    }
    pn_status s = PN_OK;
    for (int v = 0; v < nv; v++) w[v] = 0;
    if (k != VSET_TEXT && n == nv && (zero_one || k == VSET_FLOAT)) {   /* one flag or weight per vertex */
        if (bad >= 0)
            s = PN_FAIL(PN_ERR_INVALID, "%s: vertex %ld has weight %g, outside [0, 1]", path, bad,
                        a[bad]);
        else
            memcpy(w, a, (size_t)nv * sizeof *w);
    } else if (k == VSET_BOOL || (k != VSET_TEXT && zero_one && n > 0)) {
        s = PN_FAIL(PN_ERR_INVALID, "%s: a 0/1 vertex set of %ld entries, but the source has %d "
                    "vertices (one flag per vertex: made for another mesh?  an index list naming "
                    "only vertices 0 and 1 is written as text or as flags)", path, n, nv);
    } else if (k == VSET_FLOAT && !integral) {
        s = PN_FAIL(PN_ERR_INVALID, "%s: %ld weights, but the source has %d vertices (one weight "
                    "per vertex, or a list of vertex indices)", path, n, nv);
    } else {
        for (long i = 0; i < n && s == PN_OK; i++) {
            if (a[i] < 0 || a[i] >= nv)
                s = PN_FAIL(PN_ERR_INVALID, "%s: element %ld: vertex index %.0f out of range "
                            "[0, %d) (the source has %d vertices)", path, i, a[i], nv, nv);
            else if (w[(long)a[i]] != 0)
                s = PN_FAIL(PN_ERR_INVALID, "%s: element %ld: vertex index %.0f listed twice",
                            path, i, a[i]);
            else
                w[(long)a[i]] = 1;
        }
    }
    pn_free(a);
    return s;
}

pn_status cli_anchor_weights(const char *spec, const pn_mesh *X, int vertex, pn_mask_rule rule,
                             double *w, int *n_fixed) {
    const char *file;
    const cli_anchor_kind k = cli_anchor_parse(spec, &file);
    *n_fixed = 0;
    if (k == CLI_ANCHOR_CENTROID || k == CLI_ANCHOR_BAD)
        return PN_FAIL(PN_ERR_INVALID, "--anchor %s: not a vertex set", spec ? spec : "(none)");
    if (k == CLI_ANCHOR_VERTICES) {
        TRY(vertex_set_weights(file, X->nv, w));
    } else {
        double *m = pn_malloc_array((size_t)X->nf + 1, sizeof *m);
        if (!m) return PN_ERR_NOMEM;
        pn_status s = pn_edit_mask_load(X, file, vertex, rule, 0, m);
        for (int v = 0; v < X->nv; v++) w[v] = 0;
        for (int t = 0; s == PN_OK && t < X->nf; t++)   /* w_v = largest value of v's faces */
            for (int c = 0; c < 3; c++) {
                const int v = X->F[3 * t + c];
                if (m[t] > w[v]) w[v] = m[t];
            }
        pn_free(m);
        if (s != PN_OK) return s;
    }
    for (int v = 0; v < X->nv; v++) *n_fixed += w[v] > 0;
    if (!*n_fixed)
        return PN_FAIL(PN_ERR_INVALID, "%s: the anchor selects no vertex of the %d", file, X->nv);
    return PN_OK;
}
