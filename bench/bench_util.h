/* bench/bench_util.h — the benchmark harness (build/pn_bench, run by `make bench`).
 *
 *   PN_BENCH(geom_bundle_hand) { ... pn_bench_report(b, "ops/hand", ms, gflop, peak_mib); }
 *
 * registers a benchmark (constructor, like the tests).  Run: build/pn_bench [PREFIX...].
 * Each result is printed as a human line and as a machine line
 *     RESULT <key> <median_ms> <gflop_per_call or 0> <peak_rss_mib or 0>
 * bench/run.sh joins the RESULT lines of the C side with those of the PyTorch scripts
 * (bench/torch_*.py print "RESULT torch:<key> ...") and prints ratios for matching keys.
 * Use pn_bench_median_ms to time a closure several times and take the median (machines are noisy).
 */
#ifndef PN_BENCH_UTIL_H
#define PN_BENCH_UTIL_H

#include "core/pn.h"

typedef struct pn_bench_ctx { const char *name; int failed; } pn_bench_ctx;
typedef void (*pn_bench_fn)(pn_bench_ctx *b);
void pn_bench_register(const char *name, pn_bench_fn fn);

#define PN_BENCH(name)                                                                        \
    static void bench_##name(pn_bench_ctx *b);                                                \
    __attribute__((constructor)) static void register_bench_##name(void) {                    \
        pn_bench_register(#name, bench_##name);                                               \
    }                                                                                         \
    static void bench_##name(pn_bench_ctx *b)

/* Calls fn(arg) `reps` times (after one warm-up call) and returns the median wall time in ms.
 * The median CPU time of the same calls (all threads of the process, ms; less sensitive to other
 * processes on the machine than the wall time) is kept for pn_bench_last_cpu_ms and printed by
 * the next pn_bench_report on its human line ("(cpu X ms)"; the RESULT line is unchanged). */
double pn_bench_median_ms(void (*fn)(void *), void *arg, int reps);
double pn_bench_last_cpu_ms(void);
/* Prints the result lines.  gflop: floating-point work of one call in GFLOP (0 if not counted). */
void pn_bench_report(pn_bench_ctx *b, const char *key, double median_ms, double gflop,
                     double peak_mib);
/* Peak resident set size of this process so far (MiB), from getrusage. */
double pn_bench_peak_rss_mib(void);
/* Path in ../shared/data (or $PN_SHARED_DATA); NULL and a note when absent. */
const char *pn_bench_shared_data(const char *rel);
/* Marks the benchmark failed with the last error (the run exits non-zero). */
void pn_bench_fail(pn_bench_ctx *b, const char *what);

#endif
