/* src/core/pn.h — status codes, last-error message, asserts and counted allocation.
 *
 * Every module includes this header.  Conventions (docs/design.md "Style", and README):
 *   - data or environment can cause it  -> return a pn_status and record a message with PN_FAIL;
 *   - a programmer error (shape mismatch, NULL where forbidden) -> PN_ASSERT, always on
 *     (define PN_NO_ASSERT to compile asserts out; no build does so today).
 *   - every allocation goes through pn_malloc / pn_calloc / pn_realloc / pn_free, which count live
 *     blocks (tests assert zero at their end) and can be told to fail (pn_alloc_fail_after).
 */
#ifndef PN_CORE_PN_H
#define PN_CORE_PN_H

#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#if defined(__GNUC__)
#define PN_PRINTF(a, b) __attribute__((format(printf, a, b)))
#define PN_NORETURN     __attribute__((noreturn))
#else
#define PN_PRINTF(a, b)
#define PN_NORETURN
#endif

/* The version has one literal, PANDAS_VERSION_STRING of the public header (which the Makefile,
 * the shared library's soname and the Python package read too); the library's name for it: */
#include "pandas.h"
#define PN_VERSION_STRING PANDAS_VERSION_STRING

/* The source revision of this build (`git describe --always --dirty` when built from a git
 * checkout with the Makefile, else "unknown"); recorded in checkpoints and experiment reports. */
const char *pn_git_revision(void);

/* ---- status and errors ----------------------------------------------------------------------- */

/* Every fallible library function returns a pn_status; on failure the thread-local message of
 * pn_last_error() names the file, the element and what is wrong.  The values equal the public
 * pandas_status codes of include/pandas.h (src/api checks it at compile time). */
typedef enum pn_status {
    PN_OK          =  0,
    PN_ERR_NOMEM   = -1,  /* allocation failed (or was injected to fail in tests) */
    PN_ERR_IO      = -2,  /* file could not be opened, read, written or renamed */
    PN_ERR_FORMAT  = -3,  /* file contents malformed */
    PN_ERR_INVALID = -4,  /* argument or data inconsistent (mismatched meshes, bad option) */
    PN_ERR_NUMERIC = -5,  /* not positive definite, non-finite values, no convergence */
} pn_status;

/* Short constant name of a status ("format error", ...).  Never NULL. */
const char *pn_status_str(pn_status s);

/* The message of the latest failure on this thread ("" if none).  Valid until the next failure on
 * the same thread.  pn_last_error_where() gives the source location "src/mesh/ply.c:123" that
 * recorded it (useful in bug reports). */
const char *pn_last_error(void);
const char *pn_last_error_where(void);

/* Records "message" (and file:line as its location) as this thread's last error; returns s. */
pn_status pn_fail_at(const char *file, int line, pn_status s, const char *fmt, ...) PN_PRINTF(4, 5);
#define PN_FAIL(s, ...) pn_fail_at(__FILE__, __LINE__, (s), __VA_ARGS__)

/* Messages speak of parameters, not of command-line flags: a parameter (an options field, e.g.
 * "lr", "loss_scale", "resume") is named with PN_PARAM in the format,
 *     PN_FAIL(PN_ERR_INVALID, PN_PARAM("lr") " %g must be > 0", lr)
 * pn_last_error() reads "lr 0 must be > 0"; pn_last_error_marked() keeps the marks (the control
 * characters RS and US around the name) for a front end that spells its parameters otherwise:
 * the command line prints "--lr 0 must be > 0" (cli/main.c, cli_error_message). */
#define PN_PARAM(name) "\036" name "\037"
const char *pn_last_error_marked(void);

/* Prepends formatted text to the current last-error message (adds context as a failure travels
 * up: the reader says "face 12: index 907 out of range", the caller prefixes "mesh.ply: "). */
void pn_error_prefix(const char *fmt, ...) PN_PRINTF(1, 2);

/* Clears the last error of this thread. */
void pn_error_clear(void);

PN_NORETURN void pn_abort_at(const char *file, int line, const char *fmt, ...) PN_PRINTF(3, 4);

#ifdef PN_NO_ASSERT
#define PN_ASSERT(x) ((void)0)
#else
#define PN_ASSERT(x) ((x) ? (void)0 : pn_abort_at(__FILE__, __LINE__, "assert(%s)", #x))
#endif

/* Evaluate a status expression and jump to `fail` (with s set) when it is not PN_OK. */
#define PN_TRY(expr) do { if ((s = (expr)) != PN_OK) goto fail; } while (0)

/* ---- threads -------------------------------------------------------------------------------- */

/* Thread counts are changed in src/core/threads.c only, through these two functions.
 *
 * Sets the OpenMP and OpenBLAS thread counts of the whole process to n (n <= 0: leaves them as
 * they are).  The library never calls it by itself: the command line (--threads, or one thread
 * where only ARPACK runs) or an embedding program does (pandas_set_threads), once, before the
 * work. */
void pn_set_threads(int n);
/* Sets OpenBLAS's thread count to n (n >= 1; no call when it is n already) and returns the count
 * it had.  The library's one scoped change, documented in include/pandas.h "Threads": an ARPACK
 * eigensolve runs with one BLAS thread and restores the count after (linalg/eigs.h). */
int pn_set_blas_threads(int n);
/* Threads a loop over row ranges should plan for: omp_get_max_threads() outside a parallel
 * region, 1 inside one (a nested region runs one thread: one range, the whole rows). */
int pn_row_range_threads(void);

/* ---- allocation ------------------------------------------------------------------------------ */

/* malloc/calloc/realloc that record a PN_ERR_NOMEM message and count live blocks.
 * pn_malloc(0) returns a unique non-NULL block (freed as usual).  pn_free(NULL) is a no-op.
 * pn_malloc_array(n, size) checks n*size for overflow (data-sized allocations use it). */
void *pn_malloc(size_t size);
void *pn_calloc(size_t n, size_t size);
void *pn_malloc_array(size_t n, size_t size);
void *pn_realloc(void *p, size_t size);   /* p == NULL acts as pn_malloc */
void  pn_free(void *p);
char *pn_strdup(const char *s);
/* Growable arrays: makes *p (capacity *cap elements of elem bytes) hold at least need elements,
 * doubling from 1024; *p and *cap are unchanged on failure (PN_ERR_NOMEM, message recorded). */
pn_status pn_reserve(void **p, long *cap, long need, size_t elem);

/* Number of blocks currently allocated through pn_malloc & co. (all threads). */
long  pn_alloc_live(void);
/* Failure injection for tests: the n-th allocation from now fails (n >= 1); n = 0 disables. */
void  pn_alloc_fail_after(long n);
#ifdef PN_FUZZING
/* Fuzzing build only (docs/reliability.md): abort when the bytes held through pn_malloc & co.
 * exceed `bytes` (0 = no limit); the bytes held now. */
void   pn_fuzz_alloc_limit(size_t bytes);
size_t pn_fuzz_alloc_live_bytes(void);
#endif

/* ---- small utilities ------------------------------------------------------------------------- */

/* Monotonic wall clock in seconds. */
double pn_now(void);

/* 64-bit FNV-1a style hash of bytes, continuing from h (start with PN_HASH_INIT). */
#define PN_HASH_INIT 0xcbf29ce484222325ull
uint64_t pn_hash64(uint64_t h, const void *data, size_t n);


/* ---- network scalar type (docs/design.md D9) ------------------------------------------ */
/* The network computes in pn_real: float in the product, double in the gradient-check build
 * (compiled with -DPN_REAL_DOUBLE, see the Makefile's f64 objects).  Geometry is always double. */
#ifndef PN_CORE_REAL_DEFINED
#define PN_CORE_REAL_DEFINED
#ifdef PN_REAL_DOUBLE
typedef double pn_real;
#define PN_REAL_IS_DOUBLE 1
#else
typedef float pn_real;
#define PN_REAL_IS_DOUBLE 0
#endif
#endif

#endif /* PN_CORE_PN_H */
