/* src/core/threads.c — the one explicit place where the process's thread counts are set. */
#include "core/pn.h"

#include <cblas.h>
#include <omp.h>

void pn_set_threads(int n) {
    if (n <= 0) return;
    omp_set_num_threads(n);
    openblas_set_num_threads(n);
}
