/* tests/test_core_simd.c — the run-time SIMD choice (core/simd.h): a PN_SIMD_CLONES function
 * (a vectorised axpy and a dot product, compiled for AVX-512F, AVX2 and the baseline) gives what
 * the same loops give compiled once, elementwise bit for bit (the same operations on each
 * element) and the sum to rounding; pn_simd_variant names the variant this CPU has, and
 * pn_build_flags what the Makefile recorded. */
#include "test_util.h"

#include "core/simd.h"

#include <math.h>
#include <string.h>

PN_SIMD_CLONES
static void axpy_clones(int n, double a, const double *x, double *y) {
#pragma omp simd
    for (int i = 0; i < n; i++) y[i] = y[i] + a * x[i];
}

PN_SIMD_CLONES
static double dot_clones(int n, const double *x, const double *y) {
    double s = 0;
#pragma omp simd reduction(+ : s)
    for (int i = 0; i < n; i++) s += x[i] * y[i];
    return s;
}

static void axpy_once(int n, double a, const double *x, double *y) {
    for (int i = 0; i < n; i++) y[i] = y[i] + a * x[i];
}

PN_TEST(core, simd_clones_match_one_version) {
    enum { N = 1027 };   /* not a multiple of any vector width: the remainder loop runs too */
    static double x[N], y[N], z[N];
    double ref = 0, mag = 0;
    for (int i = 0; i < N; i++) {
        x[i] = sin(0.37 * i) * 1e3;
        y[i] = z[i] = cos(0.11 * i) - 0.5;
        ref += x[i] * y[i];
        mag += fabs(x[i] * y[i]);
    }
    axpy_clones(N, 0.731, x, y);
    axpy_once(N, 0.731, x, z);
    CHECK(t, !memcmp(y, z, sizeof y), "the cloned axpy differs from the single version");
    for (int i = 0; i < N; i++) y[i] = z[i] = cos(0.11 * i) - 0.5;
    double d = dot_clones(N, x, y);
    CHECK(t, fabs(d - ref) <= 1e-14 * mag, "dot %.17g, one version %.17g", d, ref);
    const char *v = pn_simd_variant();
    const char *known[] = {"avx512f", "avx2", "baseline", "native", "single"};
    int ok = 0;
    for (int i = 0; i < 5; i++) ok |= !strcmp(v, known[i]);
    CHECK(t, ok, "pn_simd_variant() = '%s'", v);
#if PN_SIMD_HAVE_CLONES
    __builtin_cpu_init();
    const char *want = __builtin_cpu_supports("avx512f") ? "avx512f"
                       : __builtin_cpu_supports("avx2") ? "avx2" : "baseline";
    CHECK(t, !strcmp(v, want), "variant '%s', the CPU has '%s'", v, want);
#endif
    CHECK(t, pn_build_flags() && pn_build_flags()[0], "no build flags recorded");
}
