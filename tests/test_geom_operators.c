/* tests/test_geom_operators.c — the operator bundle: built twice = bitwise identical; cache round
 * trip (identical arrays), corrupt / truncated / stale files rebuilt; bundles of every mesh in
 * ../shared/data.  Shape legend: nv, nf, K. */
#include "test_util.h"

#include "core/fileio.h"
#include "geom/operators.h"
#include "geom/primitives.h"
#include "mesh/mesh.h"

#include <dirent.h>
#include <pthread.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>

static int same(const void *a, const void *b, size_t n) {
    return (!a && !b) || (a && b && !memcmp(a, b, n));
}
static int same_csr(const pn_csr *a, const pn_csr *b) {
    return a->rows == b->rows && a->nnz == b->nnz &&
           same(a->rowptr, b->rowptr, ((size_t)a->rows + 1) * sizeof *a->rowptr) &&
           same(a->col, b->col, (size_t)a->nnz * sizeof *a->col) &&
           same(a->val, b->val, (size_t)a->nnz * sizeof *a->val);
}
/* Every array of the bundle equal byte for byte. */
static int bundles_identical(const pn_operators *a, const pn_operators *b) {
    const size_t nv = (size_t)a->nv, nf = (size_t)a->nf, K = (size_t)a->K;
    return a->nv == b->nv && a->nf == b->nf && a->K == b->K && a->key == b->key &&
           same(a->face_area, b->face_area, nf * 8) &&
           same(a->face_normal, b->face_normal, nf * 24) &&
           same(a->vertex_normal, b->vertex_normal, nv * 24) &&
           same(a->frames, b->frames, nv * 72) && same(a->mass, b->mass, nv * 8) &&
           same_csr(&a->L, &b->L) && same(a->evals, b->evals, K * 8) &&
           same(a->evecs, b->evecs, nv * K * 8) && same_csr(&a->gradX, &b->gradX) &&
           same_csr(&a->gradY, &b->gradY) && same(a->face_basis, b->face_basis, nf * 72) &&
           same_csr(&a->poisson.G, &b->poisson.G) &&
           same(a->poisson.dblarea, b->poisson.dblarea, nf * 8);
}

PN_TEST(geom, operators_deterministic) {
    pn_mesh m;
    CHECK_OK(t, pn_icosphere(&m, 4, 0.2)); /* 2562 v: the ARPACK path */
    pn_operators_opts o;
    pn_operators_opts_default(&o);
    o.K = 24;
    pn_operators a, b;
    CHECK_OK(t, pn_operators_init(&a, &m, &o));
    CHECK_OK(t, pn_operators_init(&b, &m, &o));
    CHECK(t, a.info.eig_method == PN_EIGS_ARPACK, "ARPACK path");
    CHECK(t, bundles_identical(&a, &b), "the same bundle built twice is bitwise identical");
    CHECK(t, a.info.max_residual < 1e-10, "residual %g", a.info.max_residual);
    CHECK(t,
          a.info.n_components == 1 && a.info.n_degenerate_faces == 0 &&
              a.info.n_isolated_vertices == 0,
          "diagnostics: %d components", a.info.n_components);
    pn_operators_free(&a);
    pn_operators_free(&b);
    pn_operators_free(&b);
    o.K = m.nv + 1;
    CHECK_FAILS(t, pn_operators_init(&a, &m, &o), PN_ERR_INVALID, "eigenpairs requested");
    pn_mesh_free(&m);
}

PN_TEST(geom, operators_cache) {
    pn_mesh m;
    CHECK_OK(t, pn_icosphere(&m, 3, 1.0));
    pn_operators_opts o;
    pn_operators_opts_default(&o);
    o.K = 16;
    char dir[1024], path[1200];
    snprintf(dir, sizeof dir, "%s", pn_test_tmp_path(t, "cache/sub"));
    pn_operators a, b;
    int loaded = -1;
    CHECK_OK(t, pn_operators_load_or_build(&a, &m, &o, dir, &loaded));
    CHECK(t, loaded == 0, "first call builds");
    CHECK_OK(t, pn_operators_cache_path(path, sizeof path, dir, a.key));
    struct stat st;
    CHECK(t, stat(path, &st) == 0 && st.st_size > 1000, "cache file written: %s", path);
    CHECK_OK(t, pn_operators_load_or_build(&b, &m, &o, dir, &loaded));
    CHECK(t, loaded == 1 && b.info.from_cache, "second call loads");
    CHECK(t, bundles_identical(&a, &b), "loaded bundle identical to the built one");
    CHECK(t, b.poisson.chol.n == m.nv - 1, "Poisson factor rebuilt on load");
    pn_operators_free(&b);

    /* corruption: flip one byte in the eigenvectors -> checksum mismatch -> rebuilt */
    unsigned char *data;
    size_t size;
    CHECK_OK(t, pn_read_file(path, 1 << 30, &data, &size));
    data[size / 2] ^= 0x40;
    pn_test_write_file(t, path, data, size);
    CHECK_FAILS(t, pn_operators_load(&b, &m, &o, path), PN_ERR_FORMAT, "checksum mismatch");
    CHECK_OK(t, pn_operators_load_or_build(&b, &m, &o, dir, &loaded));
    CHECK(t, loaded == 0 && bundles_identical(&a, &b), "corrupt file rebuilt, result identical");
    pn_operators_free(&b);
    CHECK_OK(t, pn_operators_load_or_build(&b, &m, &o, dir, &loaded));
    CHECK(t, loaded == 1, "rewritten file is valid again");
    pn_operators_free(&b);

    /* truncation */
    data[size / 2] ^= 0x40;
    pn_test_write_file(t, path, data, size - 100);
    CHECK_FAILS(t, pn_operators_load(&b, &m, &o, path), PN_ERR_FORMAT, "truncated");
    pn_test_write_file(t, path, data, 40);
    CHECK_FAILS(t, pn_operators_load(&b, &m, &o, path), PN_ERR_FORMAT, "truncated");
    CHECK_OK(t, pn_operators_load_or_build(&b, &m, &o, dir, &loaded));
    CHECK(t, loaded == 0 && bundles_identical(&a, &b), "truncated file rebuilt");
    pn_operators_free(&b);

    /* stale: a valid file of other options / another mesh at this path */
    pn_operators_opts o2 = o;
    o2.K = 12;
    CHECK_OK(t, pn_operators_init(&b, &m, &o2));
    CHECK_OK(t, pn_operators_save(&b, path));
    pn_operators_free(&b);
    CHECK_FAILS(t, pn_operators_load(&b, &m, &o, path), PN_ERR_FORMAT, "stale");
    pn_mesh m2;
    CHECK_OK(t, pn_mesh_copy(&m2, &m));
    m2.V[7] += 1e-9;
    CHECK(t, pn_operators_key(&m2, &o) != a.key, "key depends on the vertex bytes");
    CHECK_OK(t, pn_operators_save(&a, path));
    CHECK_FAILS(t, pn_operators_load(&b, &m2, &o, path), PN_ERR_FORMAT, "stale");
    pn_mesh_free(&m2);
    CHECK(t, pn_operators_key(&m, &o2) != a.key, "key depends on K");

    /* garbage with a valid header shape */
    memset(data, 0, 64);
    pn_test_write_file(t, path, data, size);
    CHECK_FAILS(t, pn_operators_load(&b, &m, &o, path), PN_ERR_FORMAT, "bad magic");
    pn_free(data);
    pn_operators_free(&a);
    pn_mesh_free(&m);
}

/* Bundles of every template (K = 64) and of every pose/expression (K = 8, to keep
 * the test fast; the eigen path is the same) in ../shared/data. */
PN_TEST(geom, operators_shared_data) {
    const char *sets[] = {"mh_hand/templates", "mh_body/templates", "ict_face/templates",
                          "mh_hand/poses",     "mh_body/poses",     "ict_face/expressions"};
    /* (ict_face/blendshapes are vertex-offset point clouds without faces: not meshes) */
    int built = 0;
    for (size_t si = 0; si < sizeof sets / sizeof *sets; si++) {
        const char *d = pn_test_shared_data(t, sets[si]);
        if (!d) return;
        char dirpath[1024];
        snprintf(dirpath, sizeof dirpath, "%s", d);
        DIR *dh = opendir(dirpath);
        CHECK(t, dh != NULL, "open %s", dirpath);
        if (!dh) continue;
        struct dirent *e;
        while ((e = readdir(dh))) {
            size_t l = strlen(e->d_name);
            if (l < 5 || strcmp(e->d_name + l - 4, ".ply")) continue;
            char p[2048];
            snprintf(p, sizeof p, "%s/%s", dirpath, e->d_name);
            pn_mesh m;
            pn_status s = pn_mesh_read(&m, p);
            CHECK(t, s == PN_OK, "%s: %s", p, pn_last_error());
            if (s != PN_OK) continue;
            pn_operators_opts o;
            pn_operators_opts_default(&o);
            o.K = si < 3 ? 64 : 8;
            pn_operators op;
            s = pn_operators_init(&op, &m, &o);
            CHECK(t, s == PN_OK, "bundle of %s: %s", p, pn_last_error());
            if (s == PN_OK) {
                CHECK(t, op.info.max_residual < 1e-8 && op.info.max_orth_error < 1e-8,
                      "%s: residual %g orth %g", p, op.info.max_residual, op.info.max_orth_error);
                CHECK(t, op.evals[0] < 1e-6 * op.evals[op.K - 1], "%s: lambda_0 = %g", p,
                      op.evals[0]);
                built++;
            }
            pn_operators_free(&op);
            pn_mesh_free(&m);
        }
        closedir(dh);
    }
    CHECK(t, built >= 300, "built %d bundles", built);
}

/* A bundle of a mesh with a zero-area face, a repeated-index face, an isolated vertex and two
 * components, through both eigen paths: everything finite, one zero eigenvalue per component. */
PN_TEST(geom, operators_degenerate_mesh) {
    pn_mesh g, m;
    CHECK_OK(t, pn_grid_patch(&g, 24, 20, 2.0, 1.7)); /* 480 vertices: ARPACK is allowed */
    CHECK_OK(t, pn_mesh_alloc(&m, g.nv + 2, g.nf + 2, 0));
    memcpy(m.V, g.V, (size_t)g.nv * 3 * sizeof *m.V);
    memcpy(m.F, g.F, (size_t)g.nf * 3 * sizeof *m.F);
    double *x = m.V + 3 * g.nv;
    x[0] = 0.5 * m.V[3];
    x[1] = 0;
    x[2] = 0; /* on edge 0-1: collinear face */
    x[3] = 9;
    x[4] = 9;
    x[5] = 9; /* isolated */
    int32_t *Fd = m.F + 3 * g.nf;
    Fd[0] = 0;
    Fd[1] = 1;
    Fd[2] = g.nv;
    Fd[3] = 5;
    Fd[4] = 6;
    Fd[5] = 5;
    for (int method = PN_EIGS_DENSE; method <= PN_EIGS_ARPACK; method++) {
        pn_operators_opts o;
        pn_operators_opts_default(&o);
        o.K = 12;
        o.eig_method = (pn_eigs_method)method;
        pn_operators op;
        CHECK_OK(t, pn_operators_init(&op, &m, &o));
        if (!op.evals) continue;
        CHECK(t, op.info.n_degenerate_faces == 2 && op.info.n_isolated_vertices == 2,
              "diagnostics: %d degenerate faces, %d isolated vertices (the collinear point too)",
              op.info.n_degenerate_faces, op.info.n_isolated_vertices);
        int finite = 1;
        for (int k = 0; k < m.nv * o.K; k++) finite &= isfinite(op.evecs[k]);
        for (int k = 0; k < 9 * m.nv; k++) finite &= isfinite(op.frames[k]);
        for (long k = 0; k < op.gradX.nnz; k++)
            finite &= isfinite(op.gradX.val[k]) && isfinite(op.gradY.val[k]);
        for (long k = 0; k < op.poisson.G.nnz; k++) finite &= isfinite(op.poisson.G.val[k]);
        CHECK(t, finite, "method %d: every output finite", method);
        /* zero modes: grid + two isolated vertices (the collinear point touches only a
         * degenerate face) = 3 components */
        CHECK(t, op.evals[2] < 1e-8 * op.evals[3] && op.evals[3] > 0,
              "method %d: three zero eigenvalues (%g %g %g | %g)", method, op.evals[0], op.evals[1],
              op.evals[2], op.evals[3]);
        CHECK(t, op.info.max_residual < 1e-8, "method %d: residual %g", method,
              op.info.max_residual);
        pn_operators_free(&op);
    }
    pn_mesh_free(&g);
    pn_mesh_free(&m);
}

/* Threads: bundles built concurrently (ARPACK serialised by its lock) equal the serial one, and
 * concurrent solves on one Poisson factor equal the serial solve. */
typedef struct {
    const pn_mesh *m;
    const pn_operators_opts *o;
    pn_operators op;
    pn_status s;
    const pn_poisson *P;
    const double *J;
    double *U;
} thread_job;
static void *build_thread(void *p) {
    thread_job *j = p;
    j->s = pn_operators_init(&j->op, j->m, j->o);
    return NULL;
}
static void *solve_thread(void *p) {
    thread_job *j = p;
    j->s = PN_OK;
    for (int r = 0; r < 20 && j->s == PN_OK; r++) j->s = pn_poisson_solve(j->P, j->J, j->U, 1);
    return NULL;
}

PN_TEST(geom, operators_threads) {
    pn_mesh m;
    CHECK_OK(t, pn_icosphere(&m, 3, 1.0));
    pn_operators_opts o;
    pn_operators_opts_default(&o);
    o.K = 10;
    o.eig_method = PN_EIGS_ARPACK;
    pn_operators ref;
    CHECK_OK(t, pn_operators_init(&ref, &m, &o));
    thread_job j[2] = {{.m = &m, .o = &o}, {.m = &m, .o = &o}};
    pthread_t th[2];
    for (int k = 0; k < 2; k++) pthread_create(&th[k], NULL, build_thread, &j[k]);
    for (int k = 0; k < 2; k++) pthread_join(th[k], NULL);
    for (int k = 0; k < 2; k++) {
        CHECK(t, j[k].s == PN_OK, "thread %d built its bundle", k);
        if (j[k].s == PN_OK)
            CHECK(t, bundles_identical(&ref, &j[k].op), "thread %d: identical to serial", k);
        pn_operators_free(&j[k].op);
    }
    double *J = pn_calloc(9 * (size_t)m.nf, sizeof *J),
           *U0 = pn_malloc_array(3 * (size_t)m.nv, sizeof *U0);
    double *U[2] = {pn_malloc_array(3 * (size_t)m.nv, sizeof(double)),
                    pn_malloc_array(3 * (size_t)m.nv, sizeof(double))};
    for (int f = 0; f < m.nf; f++) {
        J[9 * f] = 1.2;
        J[9 * f + 4] = 1;
        J[9 * f + 8] = 0.9;
        J[9 * f + 1] = 0.1;
    }
    CHECK_OK(t, pn_poisson_solve(&ref.poisson, J, U0, 1));
    for (int k = 0; k < 2; k++) {
        j[k].P = &ref.poisson;
        j[k].J = J;
        j[k].U = U[k];
        pthread_create(&th[k], NULL, solve_thread, &j[k]);
    }
    for (int k = 0; k < 2; k++) pthread_join(th[k], NULL);
    for (int k = 0; k < 2; k++) {
        CHECK(t, j[k].s == PN_OK, "concurrent solve %d", k);
        CHECK(t, !memcmp(U[k], U0, 3 * (size_t)m.nv * sizeof *U0),
              "concurrent solve %d = serial solve", k);
    }
    pn_free(J);
    pn_free(U0);
    pn_free(U[0]);
    pn_free(U[1]);
    pn_operators_free(&ref);
    pn_mesh_free(&m);
}
