/* src/core/buildinfo.c — how this library was built: its compile flags and the SIMD variant its
 * multi-versioned loops run (core/simd.h). */
#include "core/simd.h"

/* The Makefile defines PN_BUILD_FLAGS for this file only (its compiler, OPT, MARCH and SAN). */
#ifndef PN_BUILD_FLAGS
#define PN_BUILD_FLAGS "unknown"
#endif

const char *pn_build_flags(void) { return PN_BUILD_FLAGS; }

const char *pn_simd_variant(void) {
#if PN_SIMD_HAVE_CLONES
    __builtin_cpu_init();
    if (__builtin_cpu_supports("avx512f")) return "avx512f";
    if (__builtin_cpu_supports("avx2")) return "avx2";
    return "baseline";
#elif defined(__AVX512F__)
    return "native";
#else
    return "single";
#endif
}
