/* examples/partial_loop.c — a live partial interpolation: one pose, one mask, alpha swept from 0
 * to 1 as a slider would, each step one decode (libpandas, include/pandas.h).
 *
 *   partial_loop MODEL.safetensors SOURCE.ply TARGET.ply MASK STEPS OUT.ply
 *
 * MASK is read with the editing commands' rules (`pandas partial --mask`).  For every alpha it
 * prints the mean displacement from the source inside and outside the mask and the decode time;
 * the last step is written to OUT.ply with the mask in colour (= `pandas partial --steps STEPS`).
 * Build: cc -std=c11 partial_loop.c $(pkg-config --cflags --libs pandas) -lm -o partial_loop
 * (-lm: this program calls sqrt itself; the library brings its own dependencies)
 */
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 199309L   /* clock_gettime under -std=c11: this file says so itself */
#endif
#include <pandas.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* Mean |V_v - X_v| over the vertices of faces in the mask (in = 1) or of no masked face. */
static double mean_disp(const pandas_mesh *X, const double *V, const double *m, int in) {
    int nv = pandas_mesh_nv(X), nf = pandas_mesh_nf(X), n = 0;
    const int32_t *F = pandas_mesh_faces(X);
    const double *P = pandas_mesh_vertices(X);
    char *touched = calloc((size_t)nv, 1);
    double s = 0;
    if (!touched) return NAN;
    for (int t = 0; t < nf; t++)
        if (m[t] >= 0.5)
            for (int c = 0; c < 3; c++) touched[F[3 * t + c]] = 1;
    for (int v = 0; v < nv; v++) {
        if (touched[v] != in) continue;
        double dx = V[3 * v] - P[3 * v], dy = V[3 * v + 1] - P[3 * v + 1],
               dz = V[3 * v + 2] - P[3 * v + 2];
        s += sqrt(dx * dx + dy * dy + dz * dz);
        n++;
    }
    free(touched);
    return n ? s / n : 0;
}

int main(int argc, char **argv) {
    if (argc != 7 || atoi(argv[5]) < 1) {
        fprintf(stderr, "usage: %s MODEL SOURCE TARGET MASK STEPS OUT.ply\n", argv[0]);
        return 2;
    }
    int steps = atoi(argv[5]), rc = 1;
    pandas_model *M = NULL;
    pandas_mesh *X = NULL, *Y = NULL;
    pandas_source *S = NULL;
    pandas_field *F = NULL;
    float *z = NULL;
    double *V = NULL, *m = NULL;
    if (pandas_model_open(argv[1], &M) || pandas_mesh_read(argv[2], &X) ||
        pandas_mesh_read(argv[3], &Y) || pandas_source_new(M, X, &S) || pandas_field_new(S, &F))
        goto done;
    const pandas_mesh *SX = pandas_source_mesh(S);
    z = malloc(sizeof *z * (size_t)pandas_model_latent(M));
    V = malloc(sizeof *V * 3 * (size_t)pandas_mesh_nv(SX));
    m = malloc(sizeof *m * (size_t)pandas_mesh_nf(SX));
    if (!z || !V || !m) goto done;
    if (pandas_code(S, Y, z) ||
        pandas_mask_read(SX, argv[4], 0, PANDAS_RULE_MAJORITY, 0, m))
        goto done;
    printf("mask: %d of %d faces\n", pandas_mask_count(SX, m), pandas_mesh_nf(SX));
    for (int k = 0; k < steps; k++) {
        double alpha = steps == 1 ? 1.0 : (double)k / (steps - 1), t0 = now();
        pandas_field_partial(F, NULL, z, alpha, m);
        if (pandas_decode(S, F, PANDAS_RESIDUAL, V)) goto done;
        printf("alpha %.3f inside %.6g outside %.6g decode %.2f ms\n", alpha,
               mean_disp(SX, V, m, 1), mean_disp(SX, V, m, 0), 1e3 * (now() - t0));
    }
    if (pandas_source_write(S, V, m, argv[6])) goto done;
    printf("wrote %s\n", argv[6]);
    rc = 0;
done:
    if (rc) fprintf(stderr, "partial_loop: %s\n", pandas_last_error());
    free(z);
    free(V);
    free(m);
    pandas_field_free(F);
    pandas_source_free(S);
    pandas_mesh_free(Y);
    pandas_mesh_free(X);
    pandas_model_free(M);
    return rc;
}
