/* src/train/dist.c — MPI wrapper of the data-parallel trainer (see dist.h). */
#define _GNU_SOURCE   /* sched_getaffinity, CPU_COUNT */
#include "train/dist.h"

#include <limits.h>
#include <sched.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#ifndef PN_NO_MPI
#include <mpi.h>
#endif

static int    g_active, g_rank, g_size = 1, g_local = 1;
static double g_ar_seconds;
static long   g_ar_calls;

static int launched_by_mpi(void) {
    const char *force = getenv("PANDAS_MPI");
    if (force && *force) return strcmp(force, "0") != 0;
    static const char *vars[] = {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK", "PMI_SIZE"};
    for (size_t i = 0; i < sizeof vars / sizeof *vars; i++)
        if (getenv(vars[i])) return 1;
    return 0;
}

int pn_dist_active(void) { return g_active; }
int pn_dist_rank(void) { return g_rank; }
int pn_dist_size(void) { return g_size; }
int pn_dist_local_size(void) { return g_local; }
double pn_dist_allreduce_seconds(void) { return g_ar_seconds; }
long pn_dist_allreduce_calls(void) { return g_ar_calls; }

int pn_dist_default_threads(void) {
    if (!g_active) return 0;
    long online = sysconf(_SC_NPROCESSORS_ONLN);
    if (online < 1) online = 1;
    long t = online / (g_local > 0 ? g_local : 1);   /* this node's CPUs over its ranks */
    cpu_set_t set;
    CPU_ZERO(&set);
    if (sched_getaffinity(0, sizeof set, &set) == 0) {
        int bound = CPU_COUNT(&set);                 /* fewer when the launcher bound us */
        if (bound >= 1 && bound < t) t = bound;
    }
    return t >= 1 ? (int)t : 1;
}

#ifdef PN_NO_MPI

pn_status pn_dist_init(int *argc, char ***argv) {
    if (launched_by_mpi())
        return PN_FAIL(PN_ERR_INVALID, "started by an MPI launcher, but this build has no MPI "
                       "(mpicc was missing when it was built: install libopenmpi-dev and rebuild, "
                       "or set PANDAS_MPI=0 to run each process alone)");
    return PN_OK;
}
void pn_dist_finalize(void) {}
void pn_dist_abort(int code) { exit(code); }
pn_status pn_dist_allreduce_sum_real(pn_real *x, long n) { return PN_OK; }
pn_status pn_dist_allreduce_sum_double(double *x, int n) { return PN_OK; }
pn_status pn_dist_bcast(void *buf, size_t bytes, int root) { return PN_OK; }
pn_status pn_dist_barrier(void) { return PN_OK; }
pn_status pn_dist_check_same(uint64_t h, const char *what) { return PN_OK; }

#else

static int g_finalized;

pn_status pn_dist_init(int *argc, char ***argv) {
    if (g_active || !launched_by_mpi()) return PN_OK;
    int provided = 0;
    if (MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS)
        return PN_FAIL(PN_ERR_INVALID, "MPI_Init failed");
    g_active = 1;
    MPI_Comm_rank(MPI_COMM_WORLD, &g_rank);
    MPI_Comm_size(MPI_COMM_WORLD, &g_size);
    MPI_Comm node;
    if (MPI_Comm_split_type(MPI_COMM_WORLD, MPI_COMM_TYPE_SHARED, g_rank, MPI_INFO_NULL, &node) ==
        MPI_SUCCESS) {
        MPI_Comm_size(node, &g_local);
        MPI_Comm_free(&node);
    }
    return PN_OK;
}

void pn_dist_finalize(void) {
    if (g_active && !g_finalized) {
        MPI_Finalize();
        g_finalized = 1;
    }
}

void pn_dist_abort(int code) {
    if (g_active && !g_finalized) MPI_Abort(MPI_COMM_WORLD, code);
    exit(code);
}

/* MPI counts are int: large buffers go in chunks. */
#define CHUNK (INT_MAX / 8)

pn_status pn_dist_allreduce_sum_real(pn_real *x, long n) {
    if (!g_active || g_size == 1) return PN_OK;
    g_ar_calls++;
#ifdef PN_TEST_HOOKS
    /* Test hook, compiled only into the test build's `pandas-hooks` (tests/test_train.c):
     * PANDAS_TEST_KILL_RANK=R:N kills rank R on entering its N-th gradient all-reduce. */
    const char *kill = getenv("PANDAS_TEST_KILL_RANK");
    if (kill) {
        int r = -1;
        long at = -1;
        if (sscanf(kill, "%d:%ld", &r, &at) == 2 && r == g_rank && at == g_ar_calls)
            raise(SIGKILL);
    }
#endif
    double t = pn_now();
    MPI_Datatype type = sizeof(pn_real) == sizeof(double) ? MPI_DOUBLE : MPI_FLOAT;
    for (long off = 0; off < n; off += CHUNK) {
        int c = (int)(n - off < CHUNK ? n - off : CHUNK);
        MPI_Allreduce(MPI_IN_PLACE, x + off, c, type, MPI_SUM, MPI_COMM_WORLD);
    }
    g_ar_seconds += pn_now() - t;
    return PN_OK;
}

pn_status pn_dist_allreduce_sum_double(double *x, int n) {
    if (!g_active || g_size == 1) return PN_OK;
    MPI_Allreduce(MPI_IN_PLACE, x, n, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
    return PN_OK;
}

pn_status pn_dist_bcast(void *buf, size_t bytes, int root) {
    if (!g_active || g_size == 1) return PN_OK;
    unsigned char *p = buf;
    for (size_t off = 0; off < bytes; off += CHUNK) {
        int c = (int)(bytes - off < CHUNK ? bytes - off : CHUNK);
        MPI_Bcast(p + off, c, MPI_BYTE, root, MPI_COMM_WORLD);
    }
    return PN_OK;
}

pn_status pn_dist_barrier(void) {
    if (g_active && g_size > 1) MPI_Barrier(MPI_COMM_WORLD);
    return PN_OK;
}

pn_status pn_dist_check_same(uint64_t h, const char *what) {
    if (!g_active || g_size == 1) return PN_OK;
    uint64_t h0 = h;
    MPI_Bcast(&h0, 1, MPI_UINT64_T, 0, MPI_COMM_WORLD);
    double differ = h0 != h;
    MPI_Allreduce(MPI_IN_PLACE, &differ, 1, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
    if (h0 != h) return PN_FAIL(PN_ERR_INVALID, "%s differ on rank %d from rank 0", what, g_rank);
    if (differ > 0)
        return PN_FAIL(PN_ERR_INVALID, "%s differ on %.0f rank(s) from rank 0", what, differ);
    return PN_OK;
}

#endif
