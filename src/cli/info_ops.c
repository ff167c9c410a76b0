/* src/cli/info_ops.c — `pandas info ops MESH [--json]`: build (or load) one operator bundle and
 * print its contents: sizes, every eigenvalue, factor fill, diagnostics and the time of each stage.
 */
#include "cli/cli.h"
#include "geom/operators.h"
#include "mesh/mesh.h"

#include <stdlib.h>
#include <string.h>

static const char description[] =
    "Builds the per-mesh operator bundle of MESH (PLY/OBJ), or loads it from the operator cache,\n"
    "and prints: vertices, faces, K, the cache key and file, the cotan Laplacian's nnz, the mass\n"
    "(= surface area), the eigensolver used (ARPACK shift-invert or dense LAPACK), its attempts,\n"
    "shift and operator applications, the fill (nnz) of the CHOLMOD factors (eigen shift and\n"
    "Poisson system), the eigenpair residual max ||L phi - lambda M phi|| / (||L||_1 ||phi||) and\n"
    "M-orthonormality error, degenerate faces / isolated vertices / components, the time of each\n"
    "stage (frames, laplacian, eig_factor, eigensolve, gradients, poisson, cache, total; for a\n"
    "bundle loaded from the cache the eigen stages are 0 and 'cache' is the load time) and every\n"
    "eigenvalue.\n";

static const char notes[] =
    "Exit status: 0 on success, 1 when the mesh cannot be read or an operator fails (the message\n"
    "says which and why), 2 for bad usage.\n";

static void print_text(const char *path, const pn_operators *op, const char *cache_file) {
    const pn_operators_info *in = &op->info;
    double area = 0;
    for (int v = 0; v < op->nv; v++) area += op->mass[v];
    printf("%s\n", path);
    printf("  vertices           %d\n  faces              %d\n  K                  %d\n", op->nv,
           op->nf, op->K);
    printf("  cache key          %016llx\n", (unsigned long long)op->key);
    printf("  cache file         %s%s\n", cache_file ? cache_file : "(none)",
           cache_file ? (in->from_cache ? " (loaded)" : " (built and written)") : "");
    printf("  bundle size        %.2f MiB in memory\n", pn_operators_bytes(op) / 1048576.0);
    printf("  laplacian nnz      %ld\n  mass sum           %.9g\n", op->L.nnz, area);
    printf("  gradX/gradY nnz    %ld / %ld\n", op->gradX.nnz, op->gradY.nnz);
    printf("  eigensolver        %s, %d attempt%s, shift %.3g, %d operator applications\n",
           in->eig_method == PN_EIGS_ARPACK ? "ARPACK shift-invert" : "dense LAPACK",
           in->eig_attempts, in->eig_attempts == 1 ? "" : "s", in->eig_sigma, in->eig_n_op);
    printf("  eig factor nnz     %ld\n  poisson factor nnz %ld (G %d x %d, %ld nnz)\n",
           in->eig_factor_nnz, in->poisson_factor_nnz, op->poisson.G.rows, op->poisson.G.cols,
           op->poisson.G.nnz);
    printf("  residual           %.3g\n  M-orthonormality   %.3g\n", in->max_residual,
           in->max_orth_error);
    printf("  components         %d\n  degenerate faces   %d\n  isolated vertices  %d\n",
           in->n_components, in->n_degenerate_faces, in->n_isolated_vertices);
    printf("  time (ms)          frames %.2f  laplacian %.2f  eig_factor %.2f  eigensolve %.2f  "
           "gradients %.2f  poisson %.2f  cache %.2f  total %.2f\n",
           1e3 * in->t_frames, 1e3 * in->t_laplacian, 1e3 * in->t_eig_factor,
           1e3 * in->t_eigensolve, 1e3 * in->t_gradients, 1e3 * in->t_poisson, 1e3 * in->t_cache,
           1e3 * in->t_total);
    printf("  eigenvalues");
    for (int k = 0; k < op->K; k++) printf("%s%.9g", k % 6 ? "  " : "\n    ", op->evals[k]);
    printf("\n");
}

static void print_json(const char *path, const pn_operators *op, const char *cache_file) {
    const pn_operators_info *in = &op->info;
    double area = 0;
    for (int v = 0; v < op->nv; v++) area += op->mass[v];
    printf("{\"file\": ");
    cli_json_string(stdout, path);
    printf(", \"vertices\": %d, \"faces\": %d, \"K\": %d, \"key\": \"%016llx\", \"cache_file\": ",
           op->nv, op->nf, op->K, (unsigned long long)op->key);
    if (cache_file)
        cli_json_string(stdout, cache_file);
    else
        printf("null");
    printf(
        ", \"from_cache\": %s, \"bytes\": %zu,\n  \"laplacian_nnz\": %ld, \"mass_sum\": %.17g, "
        "\"grad_nnz\": %ld,"
        " \"eig_method\": \"%s\", \"eig_attempts\": %d, \"eig_sigma\": %.17g, \"eig_n_op\": %d,\n"
        "  \"eig_factor_nnz\": %ld, \"poisson_factor_nnz\": %ld, \"G_nnz\": %ld,"
        " \"residual\": %.6g, \"orth_error\": %.6g,\n  \"components\": %d,"
        " \"degenerate_faces\": %d, \"isolated_vertices\": %d,\n",
        in->from_cache ? "true" : "false", pn_operators_bytes(op), op->L.nnz, area, op->gradX.nnz,
        in->eig_method == PN_EIGS_ARPACK ? "arpack" : "dense", in->eig_attempts, in->eig_sigma,
        in->eig_n_op, in->eig_factor_nnz, in->poisson_factor_nnz, op->poisson.G.nnz,
        in->max_residual, in->max_orth_error, in->n_components, in->n_degenerate_faces,
        in->n_isolated_vertices);
    printf("  \"time_ms\": {\"frames\": %.4f, \"laplacian\": %.4f, \"eig_factor\": %.4f, "
           "\"eigensolve\": %.4f, \"gradients\": %.4f, \"poisson\": %.4f, \"cache\": %.4f, "
           "\"total\": %.4f},\n  \"eigenvalues\": [",
           1e3 * in->t_frames, 1e3 * in->t_laplacian, 1e3 * in->t_eig_factor,
           1e3 * in->t_eigensolve, 1e3 * in->t_gradients, 1e3 * in->t_poisson, 1e3 * in->t_cache,
           1e3 * in->t_total);
    for (int k = 0; k < op->K; k++) printf("%s%.17g", k ? ", " : "", op->evals[k]);
    printf("]}\n");
}

int pn_info_ops(int argc, char **argv) {
    int json = 0, no_cache = 0, eig = PN_EIGS_AUTO;
    const char *mesh_path = NULL, *cache = NULL;
    pn_operators_opts o;
    pn_operators_opts_default(&o);
    const cli_option t[] = {
        {"MESH", CLI_STR, &mesh_path, NULL, "the mesh (PLY/OBJ)", .flags = CLI_REQ},
        {"--k-eig", CLI_INT, &o.K, "K", "eigenpairs", .lo = 1, .hi = 100000},
        {"-k", CLI_INT, &o.K, "K", "short for --k-eig", .flags = CLI_HIDDEN, .lo = 1, .hi = 100000},
        {"--cache", CLI_STR, &cache, "DIR", "operator cache folder; the bundle is written there when built",
         .def = "$PANDAS_CACHE, else $XDG_CACHE_HOME/pandas/ops, else ~/.cache/pandas/ops"},
        {"--no-cache", CLI_FLAG, &no_cache, NULL, "build in memory only (nothing read or written)", .set = 1},
        {"--eig", CLI_ENUM, &eig, NULL, "eigensolver: auto = dense LAPACK up to 400 vertices, ARPACK above",
         .choices = "auto|dense|arpack"},
        {"--json", CLI_FLAG, &json, NULL, "one JSON object on stdout instead of text", .set = 1},
        {0}};
    const cli_command c = {"info ops",
        "info ops MESH [--k-eig K] [--cache DIR | --no-cache] [--eig auto|dense|arpack] [--json]",
        description, t, notes, NULL,
        "  pandas info ops ../shared/data/mh_hand/templates/h01_rest.ply --no-cache\n"};
    int prc;
    if (!cli_parse(&c, argc, argv, &prc)) return prc;
    o.eig_method = (pn_eigs_method)eig;
    if (no_cache && cache)
        return cli_usage_error(argv[0], "--cache and --no-cache exclude each other");
    char dir[4096], file[4200];
    if (!no_cache) {
        if (cache)
            snprintf(dir, sizeof dir, "%s", cache);
        else if (pn_operators_cache_dir_default(dir, sizeof dir) != PN_OK)
            return cli_fail();
    }
    /* one BLAS thread: ARPACK's small products lose (up to 10x on a busy machine) with more */
    pn_set_threads(1);
    pn_mesh m;
    if (pn_mesh_read(&m, mesh_path) != PN_OK) return cli_fail();
    pn_operators op;
    int loaded = 0;
    if (pn_operators_load_or_build(&op, &m, &o, no_cache ? NULL : dir, &loaded) != PN_OK) {
        pn_error_prefix("%s: ", mesh_path);
        pn_mesh_free(&m);
        return cli_fail();
    }
    if (!no_cache && pn_operators_cache_path(file, sizeof file, dir, op.key) != PN_OK) file[0] = 0;
    if (json)
        print_json(mesh_path, &op, no_cache ? NULL : file);
    else
        print_text(mesh_path, &op, no_cache ? NULL : file);
    pn_operators_free(&op);
    pn_mesh_free(&m);
    return 0;
}
