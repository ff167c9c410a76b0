/* tools/gemm/gemm.c — SGEMM on the shapes of a PaNDaS training step (hand: nv 800, nf 1574,
 * C 128, K 128; body: nv 2000, nf 3996) through cblas (OpenBLAS or BLIS, chosen by the link) or
 * oneDNN's dnnl_sgemm (-DUSE_DNNL).  Prints the median time and GFLOP/s of 9 batches of 50 calls
 * per shape, and the shapes of stacking a step's 8 targets.  Built and run by tools/gemm-libs.sh (docs/perf-log.md "Which GEMM library"). */
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#ifdef USE_DNNL
#include <dnnl.h>
#else
#include <cblas.h>
#endif

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int by_value(const void *a, const void *b) {
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* C (m x n, row-major) = op(A) op(B). */
static void gemm(char ta, char tb, int m, int n, int k, const float *A, const float *B, float *C) {
    const int lda = ta == 'N' ? k : m, ldb = tb == 'N' ? n : k;
#ifdef USE_DNNL
    dnnl_sgemm(ta, tb, m, n, k, 1.0f, A, lda, B, ldb, 0.0f, C, n);   /* row-major */
#else
    cblas_sgemm(CblasRowMajor, ta == 'N' ? CblasNoTrans : CblasTrans,
                tb == 'N' ? CblasNoTrans : CblasTrans, m, n, k, 1.0f, A, lda, B, ldb, 0.0f, C, n);
#endif
}

int main(void) {
    static const struct { const char *what; char ta, tb; int m, n, k; } s[] = {
        {"hand MLP in  (nv x 3C)(3C x C)", 'N', 'T', 800, 128, 384},
        {"hand MLP hid (nv x C)(C x C)", 'N', 'T', 800, 128, 128},
        {"hand decoder (nf x W)(W x W)", 'N', 'T', 1574, 128, 128},
        {"hand dW      (3C x nv)(nv x C)", 'T', 'N', 384, 128, 800},
        {"hand spectral (K x nv)(nv x C)", 'T', 'N', 128, 128, 800},
        {"body MLP in  (nv x 3C)(3C x C)", 'N', 'T', 2000, 128, 384},
        {"body decoder (nf x W)(W x W)", 'N', 'T', 3996, 128, 128},
        /* stacking the B = 8 targets of a step (issue 14): one thread's row range of a hand
         * layer, against the same range over 8 targets; a weight gradient over one target's
         * vertices against over 8 targets' */
        {"tile, 1 target (400 x C)(C x C)", 'N', 'T', 400, 128, 128},
        {"tile, 8 targets (3200 x C)(C x C)", 'N', 'T', 3200, 128, 128},
        {"dW, 1 target (C x nv)(nv x C)", 'T', 'N', 128, 128, 800},
        {"dW, 8 targets (C x 8nv)(8nv x C)", 'T', 'N', 128, 128, 6400},
    };
    const size_t big = 4000 * 400;
    float *A = malloc(sizeof(float) * big), *B = malloc(sizeof(float) * big),
          *C = malloc(sizeof(float) * big);
    if (!A || !B || !C) return 1;
    for (size_t i = 0; i < big; i++) {
        A[i] = (float)((i * 7919) % 1000) / 1000.0f;
        B[i] = (float)((i * 104729) % 1000) / 1000.0f;
    }
    for (size_t q = 0; q < sizeof s / sizeof s[0]; q++) {
        double r[9];
        const int reps = 50;
        for (int w = 0; w < 3; w++) gemm(s[q].ta, s[q].tb, s[q].m, s[q].n, s[q].k, A, B, C);
        for (int t = 0; t < 9; t++) {
            double t0 = now();
            for (int i = 0; i < reps; i++) gemm(s[q].ta, s[q].tb, s[q].m, s[q].n, s[q].k, A, B, C);
            r[t] = (now() - t0) / reps;
        }
        qsort(r, 9, sizeof r[0], by_value);
        const double flops = 2.0 * s[q].m * s[q].n * s[q].k;
        printf("  %-34s %8.1f us  %6.1f GFLOP/s\n", s[q].what, 1e6 * r[4], flops / r[4] * 1e-9);
    }
    free(A);
    free(B);
    free(C);
    return 0;
}
