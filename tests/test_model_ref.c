/* tests/test_model_ref.c — one training step of the whole model (two targets, spectral
 * aggregation, normal loss) against the PyTorch reference of tools/make_model_reference.py:
 * losses, the Poisson output and the gradient of every parameter tensor. */
#include "test_nn_util.h"
#include "geom/operators.h"
#include "model/model.h"

#include <math.h>
#include <string.h>

/* Mesh and operators of fixture mesh `tag` ("X", "Y0", "Y1"): the C bundle, with everything the
 * network consumes replaced by the fixture's values (so both sides see the same inputs). */
static bool fixture_mesh(pn_test_ctx *t, const pn_ref *r, const char *tag, int K, pn_mesh *m,
                         pn_operators *op) {
    char nm[64];
    const pn_ref_array *F = pn_ref_get(t, r, "mesh/faces");
    snprintf(nm, sizeof nm, "%s/V", tag);
    const pn_ref_array *V = pn_ref_get(t, r, nm);
    if (!F || !V) return false;
    int nv = V->dims[0], nf = F->dims[0];
    if (pn_mesh_alloc(m, nv, nf, 0) != PN_OK) return false;
    memcpy(m->V, V->f, sizeof(double) * 3 * (size_t)nv);
    memcpy(m->F, F->i, sizeof(int32_t) * 3 * (size_t)nf);
    pn_operators_opts o;
    pn_operators_opts_default(&o);
    o.K = K;
    pn_status s = pn_operators_init(op, m, &o);
    CHECK(t, s == PN_OK, "operators of %s: %s", tag, pn_last_error());
    if (s != PN_OK) return false;
    struct { const char *key; double *dst; long n; } rep[] = {
        {"lam", op->evals, K}, {"phi", op->evecs, (long)nv * K}, {"mass", op->mass, nv},
        {"area", op->face_area, nf}, {"nrm", op->vertex_normal, 3L * nv}};
    for (size_t i = 0; i < sizeof rep / sizeof rep[0]; i++) {
        snprintf(nm, sizeof nm, "%s/%s", tag, rep[i].key);
        const pn_ref_array *a = pn_ref_get(t, r, nm);
        if (!a || !CHECK(t, a->n == rep[i].n, "%s: %ld values, expected %ld", nm, a->n, rep[i].n))
            return false;
        memcpy(rep[i].dst, a->f, sizeof(double) * (size_t)a->n);
    }
    pn_csr *G[2] = {&op->gradX, &op->gradY};
    const char *gk[2] = {"gx", "gy"};
    for (int g = 0; g < 2; g++) {   /* dense fixture -> CSR of its nonzeros */
        snprintf(nm, sizeof nm, "%s/%s", tag, gk[g]);
        const pn_ref_array *a = pn_ref_get(t, r, nm);
        if (!a) return false;
        long nnz = 0;
        for (long k = 0; k < a->n; k++) nnz += a->f[k] != 0;
        int *ri = pn_malloc_array((size_t)nnz + 1, sizeof *ri), *ci = pn_malloc_array((size_t)nnz + 1, sizeof *ci);
        double *v = pn_malloc_array((size_t)nnz + 1, sizeof *v);
        long q = 0;
        for (long k = 0; ri && ci && v && k < a->n; k++)
            if (a->f[k] != 0) { ri[q] = (int)(k / nv); ci[q] = (int)(k % nv); v[q++] = a->f[k]; }
        pn_csr_free(G[g]);
        s = ri && ci && v ? pn_csr_from_triplets(G[g], nv, nv, nnz, ri, ci, v) : PN_ERR_NOMEM;
        pn_free(ri); pn_free(ci); pn_free(v);
        if (!CHECK(t, s == PN_OK, "%s to CSR", nm)) return false;
    }
    return true;
}

static void model_against_reference(pn_test_ctx *t, double rtol) {
    pn_ref r;
    if (!pn_ref_load(t, &r, "ref_model.bin")) return;
    const pn_ref_array *cf = pn_ref_get(t, &r, "config"), *nl = pn_ref_get(t, &r, "config_normal_loss");
    if (!cf || !nl) { pn_ref_free(&r); return; }
    pn_model_config c = pn_model_config_default();
    c.input_normals = cf->i[0] == 6;
    c.width = cf->i[1]; c.n_block = cf->i[2]; c.latent = cf->i[3]; c.spectral_s = cf->i[4];
    c.k_eig = cf->i[5]; c.dec_width = cf->i[6]; c.dec_layers = cf->i[7]; c.dec_groups = cf->i[8];
    c.normal_loss = nl->f[0];
    c.dropout = 0;
    pn_model M;
    CHECK_OK(t, pn_model_init(&M, &c, 1));
    pn_mesh m[3] = {{0}};
    pn_operators op[3];
    memset(op, 0, sizeof op);
    pn_model_mesh mm[3];
    memset(mm, 0, sizeof mm);
    const char *tags[3] = {"X", "Y0", "Y1"};
    bool ok = pn_ref_params(t, &r, "model", &M.P);
    for (int i = 0; ok && i < 3; i++) {
        ok = fixture_mesh(t, &r, tags[i], c.k_eig, &m[i], &op[i]);
        if (ok) CHECK_OK(t, pn_model_mesh_init(&mm[i], &M, &m[i], &op[i]));
    }
    if (ok) {
        for (int i = 1; i < 3; i++)
            CHECK(t, pn_model_mesh_align_signs(&mm[i], &mm[0]) == 0,
                  "fixture targets are already sign-aligned");
        pn_model_ws ws = {0};
        const pn_model_mesh *tg[2] = {&mm[1], &mm[2]};
        pn_model_losses L;
        pn_params_zero_grad(&M.P);
        CHECK_OK(t, pn_model_step(&M, &ws, &mm[0], tg, 2, NULL, &L));
        const pn_ref_array *lt = pn_ref_get(t, &r, "model/loss_total"),
                           *lr = pn_ref_get(t, &r, "model/loss_rec"),
                           *ln = pn_ref_get(t, &r, "model/loss_normal"),
                           *U1 = pn_ref_get(t, &r, "model/U1");
        if (lt && lr && ln && U1) {
            check_close(t, "loss total", &L.total, lt->f, 1, rtol, 0);
            check_close(t, "loss rec", &L.rec, lr->f, 1, rtol, 0);
            check_close(t, "loss normal", &L.normal, ln->f, 1, rtol, 0);
            double umax = 0;
            for (long k = 0; k < U1->n; k++) umax = fmax(umax, fabs(U1->f[k]));
            check_close(t, "Poisson output U (target 1)", ws.U, U1->f, U1->n, rtol, rtol * umax);
        }
        double gmax = 0;   /* the tolerance floor scales with the largest gradient */
        for (int i = 0; i < M.P.n; i++) {
            char nm[300];
            snprintf(nm, sizeof nm, "model/grad/%s", M.P.t[i].name);
            const pn_ref_array *g = pn_ref_get(t, &r, nm);
            for (long k = 0; g && k < g->n; k++) gmax = fmax(gmax, fabs(g->f[k]));
        }
        for (int i = 0; i < M.P.n; i++) {
            char nm[300];
            snprintf(nm, sizeof nm, "model/grad/%s", M.P.t[i].name);
            const pn_ref_array *g = pn_ref_get(t, &r, nm);
            if (!g || !CHECK(t, g->n == M.P.t[i].numel, "%s size", nm)) continue;
            pn_check_close_real(t, M.P.t[i].name, M.P.grad + M.P.t[i].offset, g->f, g->n, rtol,
                                rtol * 1e-2 * gmax);
        }
        pn_model_ws_free(&ws);
    }
    for (int i = 0; i < 3; i++) {
        pn_model_mesh_free(&mm[i]);
        pn_operators_free(&op[i]);
        pn_mesh_free(&m[i]);
    }
    pn_model_free(&M);
    pn_ref_free(&r);
}

/* float network: inputs exact in float32, products in float -> about 1e-5 relative */
PN_TEST(model, step_matches_pytorch_reference) { model_against_reference(t, 1e-4); }
#if PN_REAL_IS_DOUBLE
PN_TEST_F64(model, step_matches_pytorch_reference_f64) { model_against_reference(t, 1e-9); }
#endif
