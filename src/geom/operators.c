/* src/geom/operators.c — build the per-mesh operator bundle (stages timed; see operators.h).
 *
 * Order: frames (face areas/normals, vertex normals, frames) -> cotan L and mass -> eigenpairs
 * of L phi = lambda M phi -> tangent gradients -> face bases, G and the Poisson factor.
 * Shape legend: nv, nf, K as in operators.h.
 */
#include "geom/operators.h"

#include "geom/operators_impl.h"

#include "geom/cotan.h"
#include "geom/face_grad.h"
#include "geom/frames.h"
#include "geom/tangent_grad.h"
#include "mesh/mesh.h"

#include <math.h>
#include <string.h>

void pn_operators_opts_default(pn_operators_opts *o) {
    memset(o, 0, sizeof *o);
    o->K = 64;
    o->mass_eps = 1e-8;
    o->grad_reg = 1e-5;
    o->sigma_rel = 1e-8;
    o->eig_method = PN_EIGS_AUTO;
    o->poisson = 1;
}

void pn_operators_free(pn_operators *op) {
    if (!op) return;
    pn_free(op->face_area);
    pn_free(op->face_normal);
    pn_free(op->vertex_normal);
    pn_free(op->frames);
    pn_free(op->mass);
    pn_csr_free(&op->L);
    pn_free(op->evals);
    pn_free(op->evecs);
    pn_csr_free(&op->gradX);
    pn_csr_free(&op->gradY);
    pn_free(op->face_basis);
    pn_poisson_free(&op->poisson);
    memset(op, 0, sizeof *op);
}

static size_t csr_bytes(const pn_csr *A) {
    return A->rowptr ? ((size_t)A->rows + 1) * sizeof(long) + (size_t)A->nnz * 12 : 0;
}

size_t pn_operators_bytes(const pn_operators *op) {
    const size_t nv = (size_t)op->nv, nf = (size_t)op->nf, K = (size_t)op->K;
    size_t b = 8 * (nf + 3 * nf + 3 * nv + 9 * nv + nv + K + nv * K + 9 * nf);
    b += csr_bytes(&op->L) + csr_bytes(&op->gradX) + csr_bytes(&op->gradY);
    const pn_poisson *P = &op->poisson;
    if (P->dblarea)
        b += csr_bytes(&P->G) + 8 * (nf + 9 * nf) + 4 * (3 * nf + 2 * nv + (size_t)P->ncomp) +
             (size_t)P->chol.factor_nnz * 12;
    return b;
}

uint64_t pn_operators_key(const pn_mesh *m, const pn_operators_opts *opts) {
    pn_operators_opts o;
    if (opts)
        o = *opts;
    else
        pn_operators_opts_default(&o);
    uint64_t h = PN_HASH_INIT;
    const uint32_t version = PN_OPERATORS_CACHE_VERSION;
    const int32_t sizes[2] = {m->nv, m->nf};
    const int32_t iopt[3] = {o.K, (int32_t)o.eig_method, o.poisson};
    const double dopt[3] = {o.mass_eps, o.grad_reg, o.sigma_rel};
    h = pn_hash64(h, "pandas-ops", 10);
    h = pn_hash64(h, &version, sizeof version);
    h = pn_hash64(h, sizes, sizeof sizes);
    h = pn_hash64(h, m->V, (size_t)m->nv * 3 * sizeof *m->V);
    h = pn_hash64(h, m->F, (size_t)m->nf * 3 * sizeof *m->F);
    h = pn_hash64(h, iopt, sizeof iopt);
    h = pn_hash64(h, dopt, sizeof dopt);
    return h;
}

pn_status pn_operators_build_uncached_(pn_operators *op, const pn_mesh *m) {
    pn_status s;
    const int nv = m->nv, nf = m->nf;
    double t0 = pn_now();
    op->face_area = pn_malloc_array((size_t)nf, sizeof *op->face_area);
    op->face_normal = pn_malloc_array((size_t)nf * 3, sizeof *op->face_normal);
    op->face_basis = pn_malloc_array((size_t)nf * 9, sizeof *op->face_basis);
    if (!op->face_area || !op->face_normal || !op->face_basis) return PN_ERR_NOMEM;
    pn_face_areas(m, op->face_area);
    pn_face_normals(m, op->face_normal);
    pn_face_local_basis(m, op->face_basis);
    op->info.t_frames += pn_now() - t0;
    int ndeg = 0;
    for (int f = 0; f < nf; f++) ndeg += !(op->face_area[f] > 0);
    op->info.n_degenerate_faces = ndeg;
    char *used = pn_calloc((size_t)nv, 1);
    if (!used) return PN_ERR_NOMEM;
    for (int f = 0; f < nf; f++)
        if (op->face_area[f] > 0)
            for (int k = 0; k < 3; k++) used[m->F[3 * (size_t)f + k]] = 1;
    int niso = 0;
    for (int v = 0; v < nv; v++) niso += !used[v];
    pn_free(used);
    op->info.n_isolated_vertices = niso;
    if (op->opts.poisson) {
        t0 = pn_now();
        if ((s = pn_poisson_init(&op->poisson, m)) != PN_OK) return s;
        op->info.t_poisson = pn_now() - t0;
        op->info.poisson_factor_nnz = op->poisson.chol.factor_nnz;
        op->info.n_components = op->poisson.ncomp - niso;
    }
    return PN_OK;
}

pn_status pn_operators_init(pn_operators *op, const pn_mesh *m, const pn_operators_opts *opts) {
    pn_status s;
    memset(op, 0, sizeof *op);
    if (opts)
        op->opts = *opts;
    else
        pn_operators_opts_default(&op->opts);
    const double t_start = pn_now();
    const int nv = m->nv, nf = m->nf, K = op->opts.K;
    PN_TRY(pn_mesh_validate(m, "operators"));
    if (K < 1 || K > nv) {
        s = PN_FAIL(PN_ERR_INVALID,
                    "operators: K = %d eigenpairs requested but the mesh has %d vertices", K, nv);
        goto fail;
    }
    op->nv = nv;
    op->nf = nf;
    op->K = K;
    op->key = pn_operators_key(m, &op->opts);
    op->mesh_hash = pn_hash64(
        pn_hash64(pn_hash64(PN_HASH_INIT, "mesh", 4), m->V, (size_t)nv * 3 * sizeof *m->V), m->F,
        (size_t)nf * 3 * sizeof *m->F);

    double t0 = pn_now();
    op->vertex_normal = pn_malloc_array((size_t)nv * 3, sizeof *op->vertex_normal);
    op->frames = pn_malloc_array((size_t)nv * 9, sizeof *op->frames);
    op->mass = pn_malloc_array((size_t)nv, sizeof *op->mass);
    if (!op->vertex_normal || !op->frames || !op->mass) {
        s = PN_ERR_NOMEM;
        goto fail;
    }
    pn_vertex_normals(m, op->vertex_normal);
    pn_vertex_frames(op->vertex_normal, nv, op->frames);
    op->info.t_frames = pn_now() - t0;

    t0 = pn_now();
    PN_TRY(pn_cotan_laplacian(&op->L, m));
    PN_TRY(pn_lumped_mass(m, op->opts.mass_eps, op->mass));
    op->info.t_laplacian = pn_now() - t0;

    pn_eigs E;
    pn_eigs_opts eo;
    pn_eigs_opts_default(&eo);
    eo.K = K;
    eo.sigma_rel = op->opts.sigma_rel;
    eo.method = op->opts.eig_method;
    PN_TRY(pn_eigs_smallest(&E, &op->L, op->mass, &eo));
    op->evals = E.evals;
    op->evecs = E.evecs;
    op->info.t_eig_factor = E.t_factor;
    op->info.t_eigensolve = E.t_solve;
    op->info.eig_method = E.method;
    op->info.eig_attempts = E.attempts;
    op->info.eig_sigma = E.sigma;
    op->info.eig_n_op = E.n_op;
    op->info.eig_factor_nnz = E.factor_nnz;
    op->info.max_residual = E.max_residual;
    op->info.max_orth_error = E.max_orth_error;

    t0 = pn_now();
    PN_TRY(pn_tangent_grad(&op->gradX, &op->gradY, m, &op->L, op->frames, op->opts.grad_reg));
    op->info.t_gradients = pn_now() - t0;

    PN_TRY(pn_operators_build_uncached_(op, m));
    op->info.t_total = pn_now() - t_start;
    return PN_OK;
fail:
    pn_operators_free(op);
    return s;
}
