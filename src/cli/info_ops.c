/* src/cli/info_ops.c — `pandas info ops MESH [--json]`: build (or load) one operator bundle and
 * print its contents: sizes, every eigenvalue, factor fill, diagnostics and the time of each stage.
 */
#include "cli/cli.h"
#include "geom/operators.h"
#include "mesh/mesh.h"

#include <cblas.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>

static const char help[] =
    "usage: pandas info ops MESH [-k K] [--cache DIR | --no-cache] [--eig auto|dense|arpack] "
    "[--json]\n"
    "\n"
    "Builds the per-mesh operator bundle of MESH (PLY/OBJ), or loads it from the operator cache,\n"
    "and prints: vertices, faces, K, the cache key and file, the cotan Laplacian's nnz, the mass\n"
    "(= surface area), the eigensolver used (ARPACK shift-invert or dense LAPACK), its attempts,\n"
    "shift and operator applications, the fill (nnz) of the CHOLMOD factors (eigen shift and\n"
    "Poisson system), the eigenpair residual max ||L phi - lambda M phi|| / (||L||_1 ||phi||) and\n"
    "M-orthonormality error, degenerate faces / isolated vertices / components, the time of each\n"
    "stage (frames, laplacian, eig_factor, eigensolve, gradients, poisson, cache, total; for a\n"
    "bundle loaded from the cache the eigen stages are 0 and 'cache' is the load time) and every\n"
    "eigenvalue.\n"
    "\n"
    "  -k K          eigenpairs (default 64)\n"
    "  --cache DIR   operator cache folder (default $PANDAS_CACHE, else "
    "$XDG_CACHE_HOME/pandas/ops,\n"
    "                else ~/.cache/pandas/ops); the bundle is written there when built\n"
    "  --no-cache    build in memory only (nothing read or written)\n"
    "  --eig M       auto (default: dense LAPACK up to 400 vertices, ARPACK above), dense, arpack\n"
    "  --json        one JSON object on stdout instead of text\n"
    "\n"
    "Exit status: 0 on success, 1 when the mesh cannot be read or an operator fails (the message\n"
    "says which and why), 2 for bad usage.\n"
    "Example: pandas info ops ../shared/data/mh_hand/templates/h01_rest.ply --no-cache\n";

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
    int json = 0, no_cache = 0, bad = 0;
    const char *mesh_path = NULL, *cache = NULL, *val = NULL;
    pn_operators_opts o;
    pn_operators_opts_default(&o);
    for (int i = 1; i < argc; i++) {
        if (cli_is_help(argv[i])) {
            fputs(help, stdout);
            return 0;
        }
        if (!strcmp(argv[i], "--json"))
            json = 1;
        else if (!strcmp(argv[i], "--no-cache"))
            no_cache = 1;
        else if (cli_opt(argc, argv, &i, "--cache", &cache, &bad)) {
            if (bad) return 2;
        } else if (cli_opt(argc, argv, &i, "-k", &val, &bad)) {
            long k;
            if (bad) return 2;
            if (!cli_parse_int(argv[0], "-k", val, 1, 100000, &k)) return 2;
            o.K = (int)k;
        } else if (cli_opt(argc, argv, &i, "--eig", &val, &bad)) {
            if (bad) return 2;
            if (!strcmp(val, "auto"))
                o.eig_method = PN_EIGS_AUTO;
            else if (!strcmp(val, "dense"))
                o.eig_method = PN_EIGS_DENSE;
            else if (!strcmp(val, "arpack"))
                o.eig_method = PN_EIGS_ARPACK;
            else
                return cli_usage_error(argv[0], "--eig: '%s' is not auto, dense or arpack", val);
        } else if (argv[i][0] == '-' && argv[i][1])
            return cli_usage_error(argv[0], "unknown option '%s'", argv[i]);
        else if (mesh_path)
            return cli_usage_error(argv[0], "one mesh at a time ('%s')", argv[i]);
        else
            mesh_path = argv[i];
    }
    if (!mesh_path) return cli_usage_error(argv[0], "no mesh file given");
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
    openblas_set_num_threads(1);
    omp_set_num_threads(1);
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
