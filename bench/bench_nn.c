/* bench/bench_nn.c — one DiffusionNet (C 128, 4 blocks, K 64, C_in 6, outputs at vertices):
 * forward (eval) and forward + backward (training, dropout on) on mh_hand (800 v) and mh_body
 * (2000 v), with GFLOP/s from reference-spec §9.1's formulas.  bench/torch_nn.py measures the same
 * network in PyTorch under the same keys (nn/diffnet_fwd/<mesh>, nn/diffnet_fwdbwd/<mesh>).
 *
 * Operators: the geometry bundle (src/geom/operators.h: cotan Laplacian eigenpairs, 1-ring
 * tangent gradients) of the first template of each data set; random operators of the same sizes
 * and a 7-entry-per-row pattern when the data are absent (the output line says which).
 * Shape legend: nv vertices, nf faces, K eigenpairs, C width.
 */
#include "bench_util.h"
#include "core/rng.h"
#include "geom/operators.h"
#include "mesh/mesh.h"
#include "nn/diffnet.h"

#include <stdio.h>
#include <string.h>

typedef struct {
    pn_diffnet net;
    pn_params P;
    pn_diffnet_ws ws;
    pn_nn_ops ops;
    pn_real *x, *out, *dout;
    pn_rng rng;
} nn_bench;

static void run_fwd(void *p) {
    nn_bench *b = p;
    pn_diffnet_forward(&b->net, b->P.data, &b->ws, b->x, &b->ops, NULL, b->out);
}

static void run_fwdbwd(void *p) {
    nn_bench *b = p;
    pn_rng_init(&b->rng, 7);
    pn_diffnet_forward(&b->net, b->P.data, &b->ws, b->x, &b->ops, &b->rng, b->out);
    pn_params_zero_grad(&b->P);
    pn_diffnet_backward(&b->net, b->P.data, b->P.grad, &b->ws, b->dout, &b->ops, NULL);
}

/* Operators of the mesh at rel (or random ones of nv_fallback vertices) and the 6-channel input
 * (xyz + vertex normals). */
static pn_status setup_ops(nn_bench *b, const char *rel, int nv_fb, int nf_fb, const char **src) {
    const int K = 64;
    const char *path = pn_bench_shared_data(rel);
    pn_status s = PN_ERR_IO;
    if (path) {
        pn_mesh m = {0};
        pn_operators op;
        pn_operators_opts o;
        pn_operators_opts_default(&o);
        o.K = K;
        o.poisson = 0;
        s = pn_mesh_read(&m, path);
        if (s == PN_OK) s = pn_operators_init(&op, &m, &o);
        if (s == PN_OK) {
            s = pn_nn_ops_init(&b->ops, op.nv, K, op.evals, op.evecs, op.mass, &op.gradX, &op.gradY,
                               op.nf, m.F, op.face_area);
            b->x = pn_malloc_array((size_t)op.nv * 6, sizeof *b->x);
            for (int v = 0; s == PN_OK && v < op.nv; v++)
                for (int k = 0; k < 3; k++) {
                    b->x[v * 6 + k] = (pn_real)m.V[v * 3 + k];
                    b->x[v * 6 + 3 + k] = (pn_real)op.vertex_normal[v * 3 + k];
                }
            pn_operators_free(&op);
            *src = "geometry operators";
        }
        pn_mesh_free(&m);
        if (s == PN_OK) return s;
        fprintf(stderr, "bench nn: %s: %s; using random operators\n", path, pn_last_error());
    }
    /* random operators of the right sizes: M-orthonormality does not change the cost */
    pn_rng r;
    pn_rng_init(&r, 3);
    const int nv = nv_fb, nf = nf_fb, deg = 6;
    double *ev = pn_malloc_array(K, sizeof *ev), *E = pn_malloc_array((size_t)nv * K, sizeof *E);
    double *mass = pn_malloc_array(nv, sizeof *mass), *fa = pn_malloc_array(nf, sizeof *fa);
    int32_t *F = pn_malloc_array((size_t)nf * 3, sizeof *F);
    long nnz = (long)nv * (deg + 1);
    int *ri = pn_malloc_array(nnz, sizeof *ri), *ci = pn_malloc_array(nnz, sizeof *ci);
    double *val = pn_malloc_array(nnz, sizeof *val);
    for (int k = 0; k < K; k++) ev[k] = k;
    for (long i = 0; i < (long)nv * K; i++) E[i] = pn_rng_normal(&r) / 30;
    for (int v = 0; v < nv; v++) mass[v] = 1.0 / nv;
    for (int f = 0; f < nf; f++) {
        fa[f] = 1.0 / nf;
        for (int j = 0; j < 3; j++) F[3 * f + j] = (f + j) % nv;
    }
    for (long k = 0; k < nnz; k++) {
        ri[k] = (int)(k / (deg + 1));
        ci[k] = (int)((ri[k] + k % (deg + 1) * 37) % nv);
        val[k] = pn_rng_normal(&r);
    }
    pn_csr G = {0};
    s = pn_csr_from_triplets(&G, nv, nv, nnz, ri, ci, val);
    if (s == PN_OK) s = pn_nn_ops_init(&b->ops, nv, K, ev, E, mass, &G, &G, nf, F, fa);
    b->x = pn_malloc_array((size_t)nv * 6, sizeof *b->x);
    for (long i = 0; i < (long)nv * 6; i++) b->x[i] = (pn_real)pn_rng_normal(&r);
    pn_csr_free(&G);
    pn_free(ev);
    pn_free(E);
    pn_free(mass);
    pn_free(fa);
    pn_free(F);
    pn_free(ri);
    pn_free(ci);
    pn_free(val);
    *src = "random operators";
    return s;
}

static void bench_mesh(pn_bench_ctx *bc, const char *rel, const char *tag, int nv_fb, int nf_fb) {
    nn_bench b;
    memset(&b, 0, sizeof b);
    const char *src = "";
    pn_diffnet_config c = pn_diffnet_config_default(6, 64); /* C 128, 4 blocks, vertices */
    if (setup_ops(&b, rel, nv_fb, nf_fb, &src) != PN_OK ||
        pn_diffnet_init(&b.net, &c, &b.P, "") != PN_OK || pn_params_alloc(&b.P) != PN_OK ||
        pn_diffnet_ws_reserve(&b.ws, &b.net, b.ops.nv, b.ops.nf, b.ops.K) != PN_OK) {
        pn_bench_fail(bc, "diffnet setup");
        goto done;
    }
    pn_params_init_values(&b.P, 1);
    const long no = pn_diffnet_out_size(&b.net, b.ops.nv, b.ops.nf);
    b.out = pn_malloc_array((size_t)no, sizeof *b.out);
    b.dout = pn_malloc_array((size_t)no, sizeof *b.dout);
    for (long i = 0; i < no; i++) b.dout[i] = (pn_real)(1.0 / no);
    printf("  %s: nv %d, nf %d, K %d, nnz(gradX) %ld (%s)\n", tag, b.ops.nv, b.ops.nf, b.ops.K,
           b.ops.gx.nnz, src);
    const double gf = pn_diffnet_flops(&b.net, b.ops.nv, b.ops.nf, b.ops.K, b.ops.gx.nnz, 0) * 1e-9;
    const double gb = pn_diffnet_flops(&b.net, b.ops.nv, b.ops.nf, b.ops.K, b.ops.gx.nnz, 1) * 1e-9;
    char key[96];
    double ms = pn_bench_median_ms(run_fwd, &b, 15);
    snprintf(key, sizeof key, "nn/diffnet_fwd/%s", tag);
    pn_bench_report(bc, key, ms, gf, pn_bench_peak_rss_mib());
    ms = pn_bench_median_ms(run_fwdbwd, &b, 9);
    snprintf(key, sizeof key, "nn/diffnet_fwdbwd/%s", tag);
    pn_bench_report(bc, key, ms, gf + gb, pn_bench_peak_rss_mib());
done:
    pn_free(b.x);
    pn_free(b.out);
    pn_free(b.dout);
    pn_diffnet_ws_free(&b.ws);
    pn_params_free(&b.P);
    pn_nn_ops_free(&b.ops);
}

PN_BENCH(nn_diffnet) {
    bench_mesh(b, "mh_hand/templates/h01_rest.ply", "hand", 800, 1574);
    bench_mesh(b, "mh_body/templates/b01_rest.ply", "body", 2000, 3996);
}
