/* src/core/threads.c — the one place where the process's thread counts are changed (core/pn.h
 * "threads"; include/pandas.h "Threads"): no other file of src/ calls omp_set_num_threads or
 * openblas_set_num_threads (tools/check-owners.sh). */
#include "core/pn.h"

#include <cblas.h>
#include <omp.h>

void pn_set_threads(int n) {
    if (n <= 0) return;
    omp_set_num_threads(n);
    openblas_set_num_threads(n);
}

int pn_set_blas_threads(int n) {
    const int before = openblas_get_num_threads();
    if (n >= 1 && n != before) openblas_set_num_threads(n);
    return before;
}

int pn_row_range_threads(void) { return omp_in_parallel() ? 1 : omp_get_max_threads(); }
