/* examples/reconstruct.c — reconstruct a pose with a trained model (libpandas, include/pandas.h).
 *
 *   reconstruct MODEL.safetensors SOURCE.ply TARGET.ply OUT.ply
 *
 * Encodes the source once, codes the target (any connectivity), decodes the full deformation
 * plainly (the paper's reconstruction, `pandas deform`) and writes OUT.ply.  When the target is
 * registered to the source (same vertex count) it prints the per-vertex MSE of the
 * reconstruction and of the identity baseline (both centred).
 * Build: cc reconstruct.c $(pkg-config --cflags --libs pandas) -o reconstruct
 */
#include <pandas.h>

#include <stdio.h>
#include <stdlib.h>

/* (1/n) sum |A_v - mean A - (B_v - mean B)|^2 over n vertices. */
static double centred_mse(const double *A, const double *B, int n) {
    double ma[3] = {0, 0, 0}, mb[3] = {0, 0, 0}, s = 0;
    for (int v = 0; v < n; v++)
        for (int c = 0; c < 3; c++) {
            ma[c] += A[3 * v + c] / n;
            mb[c] += B[3 * v + c] / n;
        }
    for (int v = 0; v < n; v++)
        for (int c = 0; c < 3; c++) {
            double d = (A[3 * v + c] - ma[c]) - (B[3 * v + c] - mb[c]);
            s += d * d;
        }
    return s / n;
}

int main(int argc, char **argv) {
    if (argc != 5) {
        fprintf(stderr, "usage: %s MODEL SOURCE TARGET OUT.ply\n", argv[0]);
        return 2;
    }
    pandas_model *M = NULL;
    pandas_mesh *X = NULL, *Y = NULL;
    pandas_source *S = NULL;
    pandas_field *F = NULL;
    float *z = NULL;
    double *V = NULL;
    int rc = 1;
    if (pandas_model_open(argv[1], &M) || pandas_mesh_read(argv[2], &X) ||
        pandas_mesh_read(argv[3], &Y) || pandas_source_new(M, X, &S) ||
        pandas_field_new(S, &F))
        goto done;
    int nv = pandas_mesh_nv(X);
    z = malloc(sizeof *z * (size_t)pandas_model_latent(M));
    V = malloc(sizeof *V * 3 * (size_t)nv);
    if (!z || !V) goto done;
    if (pandas_code(S, Y, z)) goto done;
    pandas_field_deform(F, z);
    if (pandas_decode(S, F, PANDAS_PLAIN, V) || pandas_source_write(S, V, NULL, argv[4])) goto done;
    printf("wrote %s (%d vertices)\n", argv[4], nv);
    if (pandas_mesh_nv(Y) == nv)
        printf("mse_vertex %.6g identity %.6g\n", centred_mse(V, pandas_mesh_vertices(Y), nv),
               centred_mse(pandas_mesh_vertices(X), pandas_mesh_vertices(Y), nv));
    rc = 0;
done:
    if (rc) fprintf(stderr, "reconstruct: %s\n", pandas_last_error());
    free(z);
    free(V);
    pandas_field_free(F);
    pandas_source_free(S);
    pandas_mesh_free(Y);
    pandas_mesh_free(X);
    pandas_model_free(M);
    return rc;
}
