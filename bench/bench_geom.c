/* bench/bench_geom.c — time and peak memory of one operator bundle (K = 64) by stage, for
 * mh_hand (800 v), mh_body (2000 v) and mh_body midpoint-subdivided once (7994 v, >= 6890), and
 * of one batched Poisson solve + adjoint.  Medians of several builds (the machine is noisy).
 * Keys: ops/<mesh>/{total,frames,laplacian,eig_factor,eigensolve,gradients,poisson},
 * poisson/<mesh>/{solve_b1,adjoint_b1,solve_b8}.  One BLAS thread while it runs.
 * Shape legend: nv, nf, K. */
#include "bench_util.h"

#include "geom/operators.h"
#include "geom/primitives.h"
#include "mesh/mesh.h"

#include <cblas.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define REPS 5

static int cmp_d(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}
static double median(double *v, int n) {
    qsort(v, (size_t)n, sizeof *v, cmp_d);
    return v[n / 2];
}

typedef struct {
    const pn_poisson *P;
    const double *J;
    double *U;
    double *dJ;
    int B;
    int adj;
} solve_arg;
static void solve_fn(void *p) {
    solve_arg *a = p;
    pn_status s = a->adj ? pn_poisson_solve_adjoint(a->P, a->U, a->dJ, a->B)
                         : pn_poisson_solve(a->P, a->J, a->U, a->B);
    PN_ASSERT(s == PN_OK);
}

static void bench_mesh_bundle(pn_bench_ctx *b, const pn_mesh *m, const char *name) {
    pn_operators_opts o;
    pn_operators_opts_default(&o);
    double st[8][REPS];
    pn_operators op = {0};
    for (int r = 0; r < REPS; r++) {
        pn_operators_free(&op);
        if (pn_operators_init(&op, m, &o) != PN_OK) {
            pn_bench_fail(b, name);
            return;
        }
        const pn_operators_info *in = &op.info;
        const double v[8] = {in->t_total,      in->t_frames,    in->t_laplacian, in->t_eig_factor,
                             in->t_eigensolve, in->t_gradients, in->t_poisson,   0};
        for (int k = 0; k < 8; k++) st[k][r] = v[k] * 1e3;
    }
    const char *stage[7] = {"total",      "frames",    "laplacian", "eig_factor",
                            "eigensolve", "gradients", "poisson"};
    const double peak = pn_bench_peak_rss_mib();
    char key[128];
    printf("  %s: nv %d nf %d K %d, %s, eig factor nnz %ld, Poisson factor nnz %ld, %d ARPACK ops,"
           " bundle %.2f MiB\n",
           name, m->nv, m->nf, op.K, op.info.eig_method == PN_EIGS_ARPACK ? "ARPACK" : "dense",
           op.info.eig_factor_nnz, op.info.poisson_factor_nnz, op.info.eig_n_op,
           pn_operators_bytes(&op) / 1048576.0);
    for (int k = 0; k < 7; k++) {
        snprintf(key, sizeof key, "ops/%s/%s", name, stage[k]);
        pn_bench_report(b, key, median(st[k], REPS), 0, k == 0 ? peak : 0);
    }
    /* Poisson solve / adjoint, B = 1 and B = 8 */
    const int nf = m->nf, nv = m->nv;
    double *J = pn_malloc_array((size_t)8 * nf * 9, sizeof *J),
           *U = pn_malloc_array((size_t)8 * nv * 3, sizeof *U);
    double *dJ = pn_calloc((size_t)8 * nf * 9, sizeof *dJ);
    if (!J || !U || !dJ) {
        pn_bench_fail(b, "alloc");
        goto done;
    }
    for (size_t k = 0; k < (size_t)8 * nf * 9; k++)
        J[k] = (k % 9 == 0 || k % 9 == 4 || k % 9 == 8) ? 1.0 : 0.01 * (double)(k % 7);
    solve_arg a = {&op.poisson, J, U, dJ, 1, 0};
    snprintf(key, sizeof key, "poisson/%s/solve_b1", name);
    pn_bench_report(b, key, pn_bench_median_ms(solve_fn, &a, 21), 0, 0);
    a.adj = 1;
    snprintf(key, sizeof key, "poisson/%s/adjoint_b1", name);
    pn_bench_report(b, key, pn_bench_median_ms(solve_fn, &a, 21), 0, 0);
    a.adj = 0;
    a.B = 8;
    snprintf(key, sizeof key, "poisson/%s/solve_b8", name);
    pn_bench_report(b, key, pn_bench_median_ms(solve_fn, &a, 11), 0, 0);
done:
    pn_free(J);
    pn_free(U);
    pn_free(dJ);
    pn_operators_free(&op);
}

static void bench_bundles(pn_bench_ctx *b);
/* Bundles are built with one BLAS thread, as `pandas prepare` does (see linalg/eigs.h); the
 * thread count of the other benchmarks is restored afterwards. */
PN_BENCH(geom_bundle) {
    const int threads = openblas_get_num_threads();
    openblas_set_num_threads(1);
    bench_bundles(b);
    openblas_set_num_threads(threads);
}

static void bench_bundles(pn_bench_ctx *b) {
    char hand[2048], body_path[2048]; /* pn_bench_shared_data reuses one buffer: copy */
    const char *p = pn_bench_shared_data("mh_hand/templates/h01_rest.ply");
    if (!p) return;
    snprintf(hand, sizeof hand, "%s", p);
    if (!(p = pn_bench_shared_data("mh_body/templates/b01_rest.ply"))) return;
    snprintf(body_path, sizeof body_path, "%s", p);
    pn_mesh m, s;
    if (pn_mesh_read(&m, hand) != PN_OK) {
        pn_bench_fail(b, hand);
        return;
    }
    bench_mesh_bundle(b, &m, "mh_hand");
    pn_mesh_free(&m);
    if (pn_mesh_read(&m, body_path) != PN_OK) {
        pn_bench_fail(b, body_path);
        return;
    }
    bench_mesh_bundle(b, &m, "mh_body");
    if (pn_subdivide_midpoint(&s, &m) != PN_OK) {
        pn_bench_fail(b, "subdivide");
        pn_mesh_free(&m);
        return;
    }
    bench_mesh_bundle(b, &s, "mh_body_sub1");
    pn_mesh_free(&s);
    pn_mesh_free(&m);
}
