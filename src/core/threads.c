/* src/core/threads.c — the one explicit place where the process's thread counts are set. */
#include "core/pn.h"

#include <cblas.h>
#include <omp.h>

void pn_set_threads(int n) {
    if (n <= 0) return;
    omp_set_num_threads(n);
    openblas_set_num_threads(n);
}

int pn_row_range_threads(void) { return omp_in_parallel() ? 1 : omp_get_max_threads(); }
