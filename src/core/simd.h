/* src/core/simd.h — the run-time choice of a vectorised loop's instruction set.
 *
 * The default build compiles for the architecture's baseline (x86-64: SSE2; the Makefile's
 * MARCH), so that an installed library runs on every CPU of it.  PN_SIMD_CLONES, written before
 * the definition of a function whose loops vectorise (`#pragma omp simd`, loops over arrays),
 * compiles that function three times, for AVX-512F, AVX2 and the baseline, and the dynamic
 * loader binds the best one the CPU has, once, at load time (GCC function multi-versioning:
 * an ifunc).  oneDNN and OpenBLAS choose their kernels at run time themselves.
 *
 *   PN_SIMD_CLONES
 *   void pn_thing_axpy(int n, float a, const float *x, float *y) { ... }
 *
 * The variants compute the same operations on each element; a reduction may be summed in another
 * order by another vector width (as between two -march settings), within the suite's tolerances.
 * PN_SIMD_CLONES is empty (one version, compiled by MARCH) where it does not apply: not x86-64,
 * a compiler without target_clones, a MARCH that already has AVX-512F (`make native` on such a
 * CPU), ThreadSanitizer builds (its runtime is not ready when ifunc resolvers run: they crash),
 * clang (its 14 leaves the clones of an external function undefined in a static library: the
 * fuzz harnesses did not link), or PN_NO_SIMD_CLONES defined.
 *
 * pn_simd_variant() names the variant these functions run on this CPU: "avx512f", "avx2",
 * "baseline", or "native" / "single" when PN_SIMD_CLONES is empty (native: MARCH has AVX-512F).
 */
#ifndef PN_CORE_SIMD_H
#define PN_CORE_SIMD_H

#if defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define PN_SIMD_TSAN_ 1
#endif
#endif
#if defined(__SANITIZE_THREAD__)
#define PN_SIMD_TSAN_ 1
#endif

#if defined(__x86_64__) && defined(__has_attribute) && !defined(PN_NO_SIMD_CLONES) &&          \
    !defined(__AVX512F__) && !defined(PN_SIMD_TSAN_) && !defined(__clang__)
#if __has_attribute(target_clones)
#define PN_SIMD_CLONES __attribute__((target_clones("avx512f", "avx2", "default")))
#define PN_SIMD_HAVE_CLONES 1
#endif
#endif
#ifndef PN_SIMD_CLONES
#define PN_SIMD_CLONES
#define PN_SIMD_HAVE_CLONES 0
#endif

/* The variant the PN_SIMD_CLONES functions of this library run here (see above); never NULL. */
const char *pn_simd_variant(void);

/* The flags the library was compiled with, as the Makefile recorded them ("cc -O2" for the
 * baseline build, "cc -O2 -march=native" for `make native`, plus sanitizers); "unknown" when it
 * was built without the Makefile. */
const char *pn_build_flags(void);

#endif
