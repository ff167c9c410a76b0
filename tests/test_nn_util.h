/* tests/test_nn_util.h — helpers of the network tests: reference fixtures, operators, FD checks.
 *
 * Fixtures (tests/data/ref_*.bin, written by tools/make_reference.py; format in
 * docs/formats.md) are tables of named f64 / i32 arrays.  pn_ref_load reads one; a missing
 * file or a version mismatch fails the test with the hint to run `make fixtures`.
 */
#ifndef PN_TESTS_TEST_NN_UTIL_H
#define PN_TESTS_TEST_NN_UTIL_H

#include "test_util.h"
#include "nn/params.h"
#include "nn/nnops.h"

#define PN_REF_VERSION 1

typedef struct pn_ref_array {
    char *name;
    int dtype; /* 0 = f64, 1 = i32 */
    int ndim;
    int dims[4];
    long n;
    double *f;  /* n values (dtype 0) */
    int32_t *i; /* n values (dtype 1) */
} pn_ref_array;

typedef struct pn_ref {
    int n;
    pn_ref_array *a;
} pn_ref;

/* Loads tests/data/<file>; fails the test (and returns false) when absent or of another version. */
bool pn_ref_load(pn_test_ctx *t, pn_ref *r, const char *file);
void pn_ref_free(pn_ref *r);
/* The array called name, or NULL (and a failed check naming it). */
const pn_ref_array *pn_ref_get(pn_test_ctx *t, const pn_ref *r, const char *name);

/* Builds pn_nn_ops from the fixture's "ops/..." arrays (dense gradX/gradY -> CSR of nonzeros). */
bool pn_ref_ops(pn_test_ctx *t, const pn_ref *r, pn_nn_ops *ops);

/* Copies every tensor of P from "<tag>/param/<name>" (names must match); false on failure. */
bool pn_ref_params(pn_test_ctx *t, const pn_ref *r, const char *tag, pn_params *P);

/* Converts n pn_real values to double (into a buffer the caller frees with pn_free). */
double *pn_real_to_double(const pn_real *x, long n);
/* check_close of n pn_real values against double ones. */
bool pn_check_close_real(pn_test_ctx *t, const char *what, const pn_real *got, const double *want,
                         long n, double rtol, double atol);

/* Random operators of a given size for tests and benches: M-orthonormal-ish random evecs,
 * positive mass, 1-ring-like random sparse gradX/gradY (each row: itself + `deg` random
 * neighbours), a face list of nf random distinct-corner triangles, positive face areas. */
pn_status pn_test_random_ops(pn_nn_ops *ops, int nv, int nf, int K, int deg, uint64_t seed);

/* Finite-difference check of a scalar function f(ctx) against the analytic gradient g over the
 * coordinates x[0..n) (perturbed in place and restored): 4-point central differences
 * (8(f(x+h) - f(x-h)) - (f(x+2h) - f(x-2h))) / 12h with h = 1e-6 max(1, |x|), error
 * |g - fd| / max(1e-10, |g| + |fd|) <= tol, every coordinate when n <= 200 else `sample` seeded
 * coordinates.  A coordinate also passes when |g - fd| is below the round-off floor of the
 * difference quotient, 8 eps S / h, where S = sum |w_i y_i| of the loss (pn_fd_dot): a gradient
 * component of 1e-6 next to an O(1) loss cannot be resolved to 1e-6 relative in double.
 * pattern(ctx) (may be NULL), called right after each evaluation of f, returns a hash of the ReLU
 * sign pattern of that evaluation: a coordinate whose +-h, +-2h evaluations differ in pattern
 * crosses a kink and is skipped (at most a tenth of the coordinates may be).  Records the worst
 * error; returns true when all pass. */
typedef double (*pn_fd_fn)(void *ctx);
bool pn_fd_check(pn_test_ctx *t, const char *what, pn_fd_fn f, void *ctx, pn_real *x,
                 const pn_real *g, long n, int sample, double tol, uint64_t seed,
                 uint64_t (*pattern)(void *ctx));
/* sum_i w_i y_i, also recording sum_i |w_i y_i| as the loss scale that pn_fd_check uses for its
 * round-off floor (loss functions of FD checks should compute their loss with it). */
double pn_fd_dot(const pn_real *w, const pn_real *y, long n);
/* Hash of the signs (> 0) of n values, for pattern callbacks (continue from h). */
uint64_t pn_sign_hash(uint64_t h, const pn_real *x, long n);

#endif
