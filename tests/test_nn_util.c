/* tests/test_nn_util.c — reference-fixture reader, operator builders and the FD gradient checker.
 *
 * Shape legend: nv vertices, nf faces, K eigenpairs (see test_nn_util.h).
 */
#include "test_nn_util.h"
#include "core/fileio.h"
#include "core/rng.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

static const unsigned char ref_magic[8] = {'P', 'N', 'R', 'E', 'F', 0, 0, 0};

bool pn_ref_load(pn_test_ctx *t, pn_ref *r, const char *file) {
    char path[512];
    snprintf(path, sizeof path, "tests/data/%s", file);
    memset(r, 0, sizeof *r);
    unsigned char *b = NULL;
    size_t size = 0;
    if (pn_read_file(path, (size_t)64 << 20, &b, &size) != PN_OK)
        return CHECK(t, false, "%s: %s (HINT: run `make fixtures`)", path, pn_last_error());
    bool ok = false;
    size_t at = 16;
    if (size < 16 || memcmp(b, ref_magic, 8) != 0) {
        CHECK(t, false, "%s: not a reference fixture (bad magic; HINT: run `make fixtures`)", path);
        goto done;
    }
    if (pn_le32(b + 8) != PN_REF_VERSION) {
        CHECK(t, false,
              "%s: fixture version %u, the tests read version %d (HINT: run `make "
              "fixtures`)",
              path, pn_le32(b + 8), PN_REF_VERSION);
        goto done;
    }
    int count = (int)pn_le32(b + 12);
    r->a = pn_calloc((size_t)count + 1, sizeof *r->a);
    if (!r->a) goto done;
    for (int k = 0; k < count; k++) {
        pn_ref_array *a = &r->a[k];
        if (at + 4 > size) goto trunc;
        uint32_t nl = pn_le32(b + at);
        at += 4;
        if (at + nl + 8 > size) goto trunc;
        a->name = pn_malloc(nl + 1);
        memcpy(a->name, b + at, nl);
        a->name[nl] = 0;
        at += nl;
        r->n = k + 1;
        a->dtype = (int)pn_le32(b + at);
        a->ndim = (int)pn_le32(b + at + 4);
        at += 8;
        if (a->ndim > 4 || at + 4u * (unsigned)a->ndim > size) goto trunc;
        a->n = 1;
        for (int d = 0; d < a->ndim; d++) {
            a->dims[d] = (int)pn_le32(b + at);
            at += 4;
            a->n *= a->dims[d];
        }
        size_t es = a->dtype == 0 ? 8 : 4;
        if (at + es * (size_t)a->n > size) goto trunc;
        if (a->dtype == 0) {
            a->f = pn_malloc_array((size_t)a->n + 1, sizeof *a->f);
            for (long i = 0; i < a->n; i++) {
                uint64_t u = pn_le64(b + at + 8 * i);
                memcpy(&a->f[i], &u, 8);
            }
        } else {
            a->i = pn_malloc_array((size_t)a->n + 1, sizeof *a->i);
            for (long i = 0; i < a->n; i++) a->i[i] = (int32_t)pn_le32(b + at + 4 * i);
        }
        at += es * (size_t)a->n;
    }
    ok = true;
    goto done;
trunc:
    CHECK(t, false, "%s: truncated fixture (HINT: run `make fixtures`)", path);
done:
    pn_free(b);
    if (!ok) pn_ref_free(r);
    return ok;
}

void pn_ref_free(pn_ref *r) {
    for (int k = 0; k < r->n; k++) {
        pn_free(r->a[k].name);
        pn_free(r->a[k].f);
        pn_free(r->a[k].i);
    }
    pn_free(r->a);
    memset(r, 0, sizeof *r);
}

const pn_ref_array *pn_ref_get(pn_test_ctx *t, const pn_ref *r, const char *name) {
    for (int k = 0; k < r->n; k++)
        if (strcmp(r->a[k].name, name) == 0) return &r->a[k];
    CHECK(t, false, "fixture array %s missing (HINT: run `make fixtures`)", name);
    return NULL;
}

static pn_status dense_to_csr(pn_csr *A, const double *D, int n) {
    long nnz = 0;
    for (long i = 0; i < (long)n * n; i++) nnz += D[i] != 0;
    int *ri = pn_malloc_array((size_t)nnz + 1, sizeof *ri),
        *ci = pn_malloc_array((size_t)nnz + 1, sizeof *ci);
    double *v = pn_malloc_array((size_t)nnz + 1, sizeof *v);
    long k = 0;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++)
            if (D[(long)i * n + j] != 0) {
                ri[k] = i;
                ci[k] = j;
                v[k] = D[(long)i * n + j];
                k++;
            }
    pn_status s = pn_csr_from_triplets(A, n, n, nnz, ri, ci, v);
    pn_free(ri);
    pn_free(ci);
    pn_free(v);
    return s;
}

bool pn_ref_ops(pn_test_ctx *t, const pn_ref *r, pn_nn_ops *ops) {
    const pn_ref_array *ev = pn_ref_get(t, r, "ops/evals"), *ec = pn_ref_get(t, r, "ops/evecs"),
                       *m = pn_ref_get(t, r, "ops/mass"), *gx = pn_ref_get(t, r, "ops/gradX"),
                       *gy = pn_ref_get(t, r, "ops/gradY"), *fa = pn_ref_get(t, r, "ops/farea"),
                       *F = pn_ref_get(t, r, "ops/faces");
    memset(ops, 0, sizeof *ops);
    if (!ev || !ec || !m || !gx || !gy || !fa || !F) return false;
    int nv = (int)m->n, K = (int)ev->n, nf = F->dims[0];
    pn_csr X = {0}, Y = {0};
    pn_status s = dense_to_csr(&X, gx->f, nv);
    if (s == PN_OK) s = dense_to_csr(&Y, gy->f, nv);
    if (s == PN_OK) s = pn_nn_ops_init(ops, nv, K, ev->f, ec->f, m->f, &X, &Y, nf, F->i, fa->f);
    pn_csr_free(&X);
    pn_csr_free(&Y);
    return CHECK(t, s == PN_OK, "fixture operators: %s", pn_last_error());
}

bool pn_ref_params(pn_test_ctx *t, const pn_ref *r, const char *tag, pn_params *P) {
    bool ok = true;
    for (int i = 0; i < P->n; i++) {
        char nm[300];
        snprintf(nm, sizeof nm, "%s/param/%s", tag, P->t[i].name);
        const pn_ref_array *a = pn_ref_get(t, r, nm);
        if (!a) {
            ok = false;
            continue;
        }
        if (!CHECK(t, a->n == P->t[i].numel, "%s: %ld values, model has %ld", nm, a->n,
                   P->t[i].numel)) {
            ok = false;
            continue;
        }
        for (long k = 0; k < a->n; k++) P->data[P->t[i].offset + k] = (pn_real)a->f[k];
    }
    return ok;
}

double *pn_real_to_double(const pn_real *x, long n) {
    double *d = pn_malloc_array((size_t)n + 1, sizeof *d);
    for (long i = 0; i < n; i++) d[i] = x[i];
    return d;
}

bool pn_check_close_real(pn_test_ctx *t, const char *what, const pn_real *got, const double *want,
                         long n, double rtol, double atol) {
    double *g = pn_real_to_double(got, n);
    bool ok = check_close(t, what, g, want, n, rtol, atol);
    pn_free(g);
    return ok;
}

pn_status pn_test_random_ops(pn_nn_ops *ops, int nv, int nf, int K, int deg, uint64_t seed) {
    pn_rng r;
    pn_rng_init(&r, seed);
    double *evals = pn_malloc_array((size_t)K + 1, sizeof *evals);
    double *evecs = pn_malloc_array((size_t)nv * K + 1, sizeof *evecs);
    double *mass = pn_malloc_array((size_t)nv, sizeof *mass);
    double *farea = pn_malloc_array((size_t)nf + 1, sizeof *farea);
    int32_t *F = pn_malloc_array((size_t)nf * 3 + 1, sizeof *F);
    long nnz = (long)nv * (deg + 1);
    int *ri = pn_malloc_array((size_t)nnz, sizeof *ri),
        *ci = pn_malloc_array((size_t)nnz, sizeof *ci);
    double *vx = pn_malloc_array((size_t)nnz, sizeof *vx),
           *vy = pn_malloc_array((size_t)nnz, sizeof *vy);
    for (int k = 0; k < K; k++) evals[k] = k * 2.0 / K;
    for (int v = 0; v < nv; v++) mass[v] = (0.5 + pn_rng_uniform(&r)) / nv;
    for (long i = 0; i < (long)nv * K; i++) evecs[i] = pn_rng_normal(&r) * sqrt((double)1.0);
    for (int f = 0; f < nf; f++) {
        int a = (int)pn_rng_below(&r, (uint64_t)nv), b, c;
        do b = (int)pn_rng_below(&r, (uint64_t)nv);
        while (b == a);
        do c = (int)pn_rng_below(&r, (uint64_t)nv);
        while (c == a || c == b);
        F[3 * f] = a;
        F[3 * f + 1] = b;
        F[3 * f + 2] = c;
        farea[f] = 0.5 + pn_rng_uniform(&r);
    }
    long k = 0;
    for (int v = 0; v < nv; v++)
        for (int d = 0; d <= deg; d++, k++) {
            ri[k] = v;
            ci[k] = d == 0 ? v : (int)pn_rng_below(&r, (uint64_t)nv);
            vx[k] = pn_rng_normal(&r);
            vy[k] = pn_rng_normal(&r);
        }
    pn_csr X = {0}, Y = {0};
    pn_status s = pn_csr_from_triplets(&X, nv, nv, nnz, ri, ci, vx);
    if (s == PN_OK) s = pn_csr_from_triplets(&Y, nv, nv, nnz, ri, ci, vy);
    if (s == PN_OK) s = pn_nn_ops_init(ops, nv, K, evals, evecs, mass, &X, &Y, nf, F, farea);
    pn_csr_free(&X);
    pn_csr_free(&Y);
    pn_free(evals);
    pn_free(evecs);
    pn_free(mass);
    pn_free(farea);
    pn_free(F);
    pn_free(ri);
    pn_free(ci);
    pn_free(vx);
    pn_free(vy);
    return s;
}

static double fd_scale; /* sum |w_i y_i| of the latest pn_fd_dot */

double pn_fd_dot(const pn_real *w, const pn_real *y, long n) {
    double s = 0, a = 0;
    for (long i = 0; i < n; i++) {
        s += (double)w[i] * y[i];
        a += fabs((double)w[i] * y[i]);
    }
    fd_scale = a;
    return s;
}

uint64_t pn_sign_hash(uint64_t h, const pn_real *x, long n) {
    for (long i = 0; i < n; i++) {
        h ^= (uint64_t)(x[i] > 0) + (uint64_t)i * 0x9e3779b97f4a7c15ull;
        h *= 0x100000001b3ull;
    }
    return h;
}

bool pn_fd_check(pn_test_ctx *t, const char *what, pn_fd_fn f, void *ctx, pn_real *x,
                 const pn_real *g, long n, int sample, double tol, uint64_t seed,
                 uint64_t (*pattern)(void *ctx)) {
    pn_rng r;
    pn_rng_init(&r, seed);
    long m = n <= 200 ? n : sample;
    double worst = 0;
    long worst_i = -1, failed = 0, checked = 0, skipped = 0;
    for (long j = 0; j < m; j++) {
        long i = n <= 200 ? j : (long)pn_rng_below(&r, (uint64_t)n);
        const pn_real x0 = x[i];
        const double h = 1e-6 * fmax(1.0, fabs((double)x0));
        fd_scale = 0;
        x[i] = (pn_real)(x0 + h);
        double fp = f(ctx);
        double sc = fmax(fd_scale, fabs(fp));
        uint64_t pp = pattern ? pattern(ctx) : 0;
        x[i] = (pn_real)(x0 - h);
        double fm = f(ctx);
        uint64_t pm = pattern ? pattern(ctx) : 0;
        x[i] = (pn_real)(x0 + 2 * h);
        double fp2 = f(ctx);
        uint64_t pp2 = pattern ? pattern(ctx) : 0;
        x[i] = (pn_real)(x0 - 2 * h);
        double fm2 = f(ctx);
        uint64_t pm2 = pattern ? pattern(ctx) : 0;
        x[i] = x0;
        if (pp != pm || pp2 != pm2 || pp != pp2) {
            skipped++;
            continue;
        }
        double fd = (8 * (fp - fm) - (fp2 - fm2)) / (12 * h), an = g[i]; /* 4-point central */
        /* round-off floor of the difference quotient: the loss is evaluated to ~ a few ulps */
        const double noise = 8 * DBL_EPSILON * sc / h;
        double err = fabs(an - fd) / fmax(1e-10, fabs(an) + fabs(fd));
        checked++;
        if (fabs(an - fd) <= noise) continue; /* agrees to the floor: passes, not ranked */
        if (err > worst) {
            worst = err;
            worst_i = i;
        }
        if (err > tol && failed++ < 5)
            printf("    %s[%ld]: analytic %.12g, finite difference %.12g, rel err %.3g\n", what, i,
                   an, fd, err);
    }
    pn_test_note_error(t, what, worst);
    CHECK(t, skipped * 10 <= m, "%s: %ld of %ld coordinates skipped at ReLU kinks", what, skipped,
          m);
    return CHECK(t, failed == 0 && checked > 0,
                 "%s: %ld of %ld coordinates above %.1e (worst %.3g at %ld)", what, failed, checked,
                 tol, worst, worst_i);
}
