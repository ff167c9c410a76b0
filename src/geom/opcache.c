/* src/geom/opcache.c — on-disk cache of operator bundles: <dir>/<key>.pnops (docs/formats.md).
 *
 * File = 64-byte header (magic, version, key, payload size, payload checksum, sizes, mesh hash)
 * + payload (options, eigen diagnostics, normals, frames, mass, L, eigenpairs, gradX, gradY), all
 * little-endian.  Loading verifies every field and re-checks the eigenpairs against L and M.
 * Shape legend: nv, nf, K as operators.h; CSR = nnz (i64), rowptr (nv+1 i64), col (i32), val (f64).
 */
#include "geom/operators.h"

#include "core/fileio.h"
#include "geom/operators_impl.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static const char MAGIC[8] = {'P', 'N', 'O', 'P', 'S', 0x1a, '\r', '\n'};
#define HEADER_BYTES 64

/* ---- growable little-endian writer --------------------------------------------------------- */

typedef struct wbuf {
    unsigned char *p;
    size_t n, cap;
    int nomem;
} wbuf;

static unsigned char *wb_take(wbuf *w, size_t n) {
    if (w->nomem) return NULL;
    if (w->n + n > w->cap) {
        size_t cap = w->cap ? w->cap : 1 << 16;
        while (cap < w->n + n) cap *= 2;
        unsigned char *p = pn_realloc(w->p, cap);
        if (!p) {
            w->nomem = 1;
            return NULL;
        }
        w->p = p;
        w->cap = cap;
    }
    unsigned char *r = w->p + w->n;
    w->n += n;
    return r;
}
static void wb_u32(wbuf *w, uint32_t v) {
    unsigned char *p = wb_take(w, 4);
    if (p) pn_put_le32(p, v);
}
static void wb_u64(wbuf *w, uint64_t v) {
    unsigned char *p = wb_take(w, 8);
    if (p) pn_put_le64(p, v);
}
static void wb_f64(wbuf *w, double v) {
    uint64_t u;
    memcpy(&u, &v, 8);
    wb_u64(w, u);
}
static void wb_f64s(wbuf *w, const double *a, size_t n) {
    unsigned char *p = wb_take(w, 8 * n);
    if (!p) return;
    for (size_t i = 0; i < n; i++) {
        uint64_t u;
        memcpy(&u, &a[i], 8);
        pn_put_le64(p + 8 * i, u);
    }
}
static void wb_csr(wbuf *w, const pn_csr *A) {
    wb_u64(w, (uint64_t)A->nnz);
    for (int i = 0; i <= A->rows; i++) wb_u64(w, (uint64_t)A->rowptr[i]);
    unsigned char *p = wb_take(w, 4 * (size_t)A->nnz);
    if (p)
        for (long k = 0; k < A->nnz; k++) pn_put_le32(p + 4 * k, (uint32_t)A->col[k]);
    wb_f64s(w, A->val, (size_t)A->nnz);
}

/* ---- bounds-checked reader ----------------------------------------------------------------- */

typedef struct rbuf {
    const unsigned char *p;
    size_t n, at;
    int bad;
} rbuf;

static const unsigned char *rb_take(rbuf *r, size_t n) {
    if (r->bad || n > r->n - r->at) {
        r->bad = 1;
        return NULL;
    }
    const unsigned char *p = r->p + r->at;
    r->at += n;
    return p;
}
static uint32_t rb_u32(rbuf *r) {
    const unsigned char *p = rb_take(r, 4);
    return p ? pn_le32(p) : 0;
}
static uint64_t rb_u64(rbuf *r) {
    const unsigned char *p = rb_take(r, 8);
    return p ? pn_le64(p) : 0;
}
static double rb_f64(rbuf *r) {
    uint64_t u = rb_u64(r);
    double v;
    memcpy(&v, &u, 8);
    return v;
}
static double *rb_f64s(rbuf *r, size_t n) {
    const unsigned char *p = rb_take(r, 8 * n);
    if (!p) return NULL;
    double *a = pn_malloc_array(n + 1, sizeof *a);
    if (!a) {
        r->bad = 2;
        return NULL;
    }
    for (size_t i = 0; i < n; i++) {
        uint64_t u = pn_le64(p + 8 * i);
        memcpy(&a[i], &u, 8);
    }
    return a;
}
/* Reads a CSR of shape n x n and checks its structure. */
static int rb_csr(rbuf *r, pn_csr *A, int n) {
    memset(A, 0, sizeof *A);
    uint64_t nnz = rb_u64(r);
    if (r->bad || nnz > (r->n - r->at) / 12) {
        r->bad = 1;
        return 0;
    }
    A->rows = A->cols = n;
    A->nnz = (long)nnz;
    A->rowptr = pn_malloc_array((size_t)n + 1, sizeof *A->rowptr);
    A->col = pn_malloc_array((size_t)nnz + 1, sizeof *A->col);
    if (!A->rowptr || !A->col) {
        r->bad = 2;
        return 0;
    }
    for (int i = 0; i <= n; i++) A->rowptr[i] = (long)rb_u64(r);
    const unsigned char *p = rb_take(r, 4 * (size_t)nnz);
    if (!p) return 0;
    for (uint64_t k = 0; k < nnz; k++) A->col[k] = (int)pn_le32(p + 4 * k);
    A->val = rb_f64s(r, (size_t)nnz);
    if (!A->val) return 0;
    if (A->rowptr[0] != 0 || A->rowptr[n] != (long)nnz) {
        r->bad = 1;
        return 0;
    }
    for (int i = 0; i < n; i++) {
        if (A->rowptr[i + 1] < A->rowptr[i]) {
            r->bad = 1;
            return 0;
        }
        for (long k = A->rowptr[i]; k < A->rowptr[i + 1]; k++)
            if (A->col[k] < 0 || A->col[k] >= n ||
                (k > A->rowptr[i] && A->col[k] <= A->col[k - 1])) {
                r->bad = 1;
                return 0;
            }
    }
    return 1;
}

static uint64_t mesh_hash(const pn_mesh *m) {
    uint64_t h = pn_hash64(PN_HASH_INIT, "mesh", 4);
    h = pn_hash64(h, m->V, (size_t)m->nv * 3 * sizeof *m->V);
    return pn_hash64(h, m->F, (size_t)m->nf * 3 * sizeof *m->F);
}

/* ---- save ---------------------------------------------------------------------------------- */

pn_status pn_operators_save(const pn_operators *op, const char *path) {
    PN_ASSERT(op && op->evecs && path);
    wbuf w = {0};
    const pn_operators_opts *o = &op->opts;
    wb_f64(&w, o->mass_eps);
    wb_f64(&w, o->grad_reg);
    wb_f64(&w, o->sigma_rel);
    const pn_operators_info *in = &op->info;
    wb_u32(&w, (uint32_t)in->eig_method);
    wb_u32(&w, (uint32_t)in->eig_attempts);
    wb_u32(&w, (uint32_t)in->eig_n_op);
    wb_u32(&w, 0);
    wb_f64(&w, in->eig_sigma);
    wb_u64(&w, (uint64_t)in->eig_factor_nnz);
    wb_f64(&w, in->t_eig_factor);
    wb_f64(&w, in->t_eigensolve);
    wb_f64s(&w, op->vertex_normal, (size_t)op->nv * 3);
    wb_f64s(&w, op->frames, (size_t)op->nv * 9);
    wb_f64s(&w, op->mass, (size_t)op->nv);
    wb_csr(&w, &op->L);
    wb_f64s(&w, op->evals, (size_t)op->K);
    wb_f64s(&w, op->evecs, (size_t)op->nv * op->K);
    wb_csr(&w, &op->gradX);
    wb_csr(&w, &op->gradY);
    if (w.nomem) {
        pn_free(w.p);
        return PN_ERR_NOMEM;
    }

    unsigned char h[HEADER_BYTES] = {0};
    memcpy(h, MAGIC, 8);
    pn_put_le32(h + 8, PN_OPERATORS_CACHE_VERSION);
    pn_put_le32(h + 12, HEADER_BYTES);
    pn_put_le64(h + 16, op->key);
    pn_put_le64(h + 24, (uint64_t)w.n);
    pn_put_le64(h + 32, pn_hash64(PN_HASH_INIT, w.p, w.n));
    pn_put_le32(h + 40, (uint32_t)op->nv);
    pn_put_le32(h + 44, (uint32_t)op->nf);
    pn_put_le32(h + 48, (uint32_t)op->K);
    pn_put_le32(h + 52, (uint32_t)(o->poisson | (o->eig_method << 8)));

    pn_atomic_file af;
    pn_status s = pn_atomic_open(&af, path);
    if (s != PN_OK) {
        pn_free(w.p);
        return s;
    }
    pn_put_le64(h + 56, op->mesh_hash); /* the mesh alone: tells a stale file from a collision */
    if (fwrite(h, 1, HEADER_BYTES, af.f) != HEADER_BYTES || fwrite(w.p, 1, w.n, af.f) != w.n) {
        pn_atomic_abort(&af);
        pn_free(w.p);
        return PN_FAIL(PN_ERR_IO, "%s: write failed: %s", path, strerror(errno));
    }
    pn_free(w.p);
    return pn_atomic_commit(&af);
}

/* ---- load ---------------------------------------------------------------------------------- */

pn_status pn_operators_load(pn_operators *op, const pn_mesh *m, const pn_operators_opts *opts,
                            const char *path) {
    memset(op, 0, sizeof *op);
    const double t0 = pn_now();
    unsigned char *data = NULL;
    size_t size = 0;
    pn_status s = pn_read_file(path, (size_t)1 << 34, &data, &size);
    if (s != PN_OK) return s;
    s = pn_operators_parse(op, m, opts, path, data, size);
    pn_free(data);
    if (s == PN_OK) {
        op->info.t_cache += pn_now() - t0 - op->info.t_total;
        op->info.t_total = pn_now() - t0;
    }
    return s;
}

pn_status pn_operators_parse(pn_operators *op, const pn_mesh *m, const pn_operators_opts *opts,
                             const char *path, const unsigned char *data, size_t size) {
    memset(op, 0, sizeof *op);
    if (opts)
        op->opts = *opts;
    else
        pn_operators_opts_default(&op->opts);
    const double t0 = pn_now();
    pn_status s = PN_OK;
    const pn_operators_opts *o = &op->opts;
    const uint64_t key = pn_operators_key(m, o);
#define BAD(...)                                                                                   \
    do {                                                                                           \
        s = PN_FAIL(PN_ERR_FORMAT, __VA_ARGS__);                                                   \
        goto fail;                                                                                 \
    } while (0)
    if (size < HEADER_BYTES)
        BAD("%s: truncated (%zu bytes, header needs %d)", path, size, HEADER_BYTES);
    if (memcmp(data, MAGIC, 8)) BAD("%s: not an operator cache file (bad magic)", path);
    if (pn_le32(data + 8) != PN_OPERATORS_CACHE_VERSION)
        BAD("%s: stale: format version %u, expected %u", path, pn_le32(data + 8),
            PN_OPERATORS_CACHE_VERSION);
    if (pn_le32(data + 12) != HEADER_BYTES) BAD("%s: bad header size %u", path, pn_le32(data + 12));
    const uint64_t plen = pn_le64(data + 24);
    if (plen != size - HEADER_BYTES)
        BAD("%s: truncated or padded: payload %zu bytes, header says %llu", path,
            size - HEADER_BYTES, (unsigned long long)plen);
    if (pn_hash64(PN_HASH_INIT, data + HEADER_BYTES, plen) != pn_le64(data + 32))
        BAD("%s: checksum mismatch (corrupt file)", path);
    const int nv = (int)pn_le32(data + 40), nf = (int)pn_le32(data + 44),
              K = (int)pn_le32(data + 48);
    if (nv != m->nv || nf != m->nf)
        BAD("%s: stale: built for %d vertices / %d faces, mesh has %d / %d", path, nv, nf, m->nv,
            m->nf);
    if (K != o->K) BAD("%s: stale: built with K = %d, K = %d requested", path, K, o->K);
    if (pn_le32(data + 52) != (uint32_t)(o->poisson | (o->eig_method << 8)))
        BAD("%s: stale: built with other options", path);
    if (pn_le64(data + 56) != mesh_hash(m)) BAD("%s: stale: built for another mesh", path);
    if (pn_le64(data + 16) != key) BAD("%s: stale: key mismatch", path);

    rbuf r = {data + HEADER_BYTES, plen, 0, 0};
    double d0 = rb_f64(&r), d1 = rb_f64(&r), d2 = rb_f64(&r);
    if (d0 != o->mass_eps || d1 != o->grad_reg || d2 != o->sigma_rel)
        BAD("%s: stale: built with mass_eps %g, grad_reg %g, sigma_rel %g", path, d0, d1, d2);
    pn_operators_info *in = &op->info;
    in->eig_method = (int)rb_u32(&r);
    in->eig_attempts = (int)rb_u32(&r);
    in->eig_n_op = (int)rb_u32(&r);
    (void)rb_u32(&r);
    in->eig_sigma = rb_f64(&r);
    in->eig_factor_nnz = (long)rb_u64(&r);
    double t_fac = rb_f64(&r), t_eig = rb_f64(&r);
    (void)t_fac;
    (void)t_eig; /* build times of the original run; this run's are load times */
    op->nv = nv;
    op->nf = nf;
    op->K = K;
    op->key = key;
    op->mesh_hash = mesh_hash(m);
    op->vertex_normal = rb_f64s(&r, (size_t)nv * 3);
    op->frames = rb_f64s(&r, (size_t)nv * 9);
    op->mass = rb_f64s(&r, (size_t)nv);
    rb_csr(&r, &op->L, nv);
    op->evals = rb_f64s(&r, (size_t)K);
    op->evecs = rb_f64s(&r, (size_t)nv * K);
    rb_csr(&r, &op->gradX, nv);
    rb_csr(&r, &op->gradY, nv);
    if (r.bad == 2) {
        s = PN_ERR_NOMEM;
        goto fail;
    }
    if (r.bad) BAD("%s: malformed payload at byte %zu", path, HEADER_BYTES + r.at);
    if (r.at != r.n) BAD("%s: %zu unexpected bytes after the payload", path, r.n - r.at);
    for (int v = 0; v < nv; v++)
        if (!(op->mass[v] > 0)) BAD("%s: mass[%d] = %g", path, v, op->mass[v]);
    /* never trust: the eigenpairs must fit the stored L and M */
    s = pn_eigs_verify(&op->L, op->mass, op->evals, op->evecs, nv, K, &in->max_residual,
                       &in->max_orth_error);
    if (s != PN_OK) {
        pn_error_prefix("%s: ", path);
        s = PN_ERR_FORMAT;
        goto fail;
    }
    in->t_cache = pn_now() - t0;
    PN_TRY(pn_operators_build_uncached_(op, m));
    in->from_cache = 1;
    in->t_total = pn_now() - t0;
    return PN_OK;
#undef BAD
fail:
    pn_operators_free(op);
    return s;
}

/* ---- cache folder -------------------------------------------------------------------------- */

pn_status pn_operators_cache_dir_default(char *buf, size_t n) {
    const char *e;
    int k;
    if ((e = getenv("PANDAS_CACHE")) && *e)
        k = snprintf(buf, n, "%s", e);
    else if ((e = getenv("XDG_CACHE_HOME")) && *e)
        k = snprintf(buf, n, "%s/pandas/ops", e);
    else if ((e = getenv("HOME")) && *e)
        k = snprintf(buf, n, "%s/.cache/pandas/ops", e);
    else
        return PN_FAIL(PN_ERR_INVALID, "no cache folder: set PANDAS_CACHE, XDG_CACHE_HOME or HOME");
    if (k < 0 || (size_t)k >= n) return PN_FAIL(PN_ERR_INVALID, "cache folder path too long");
    return PN_OK;
}

pn_status pn_operators_cache_path(char *buf, size_t n, const char *dir, uint64_t key) {
    int k = snprintf(buf, n, "%s/%016llx.pnops", dir, (unsigned long long)key);
    if (k < 0 || (size_t)k >= n) return PN_FAIL(PN_ERR_INVALID, "cache path too long: %s", dir);
    return PN_OK;
}

pn_status pn_operators_load_or_build(pn_operators *op, const pn_mesh *m,
                                     const pn_operators_opts *opts, const char *dir,
                                     int *loaded_out) {
    if (loaded_out) *loaded_out = 0;
    if (!dir) return pn_operators_init(op, m, opts);
    pn_operators_opts o;
    if (opts)
        o = *opts;
    else
        pn_operators_opts_default(&o);
    char path[4096];
    pn_status s = pn_operators_cache_path(path, sizeof path, dir, pn_operators_key(m, &o));
    if (s != PN_OK) {
        memset(op, 0, sizeof *op);
        return s;
    }
    struct stat st;
    if (stat(path, &st) == 0) {
        s = pn_operators_load(op, m, &o, path);
        if (s == PN_OK) {
            if (loaded_out) *loaded_out = 1;
            return PN_OK;
        }
        if (s == PN_ERR_NOMEM) return s;
        pn_error_clear(); /* invalid file: rebuild and replace it */
    }
    if ((s = pn_operators_init(op, m, &o)) != PN_OK) return s;
    const double t0 = pn_now();
    if ((s = pn_mkdir_p(dir)) == PN_OK) s = pn_operators_save(op, path);
    op->info.t_cache = pn_now() - t0;
    if (s != PN_OK) {
        pn_error_prefix("operator cache: ");
        pn_operators_free(op);
        return s;
    }
    return PN_OK;
}
