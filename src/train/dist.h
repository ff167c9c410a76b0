/* src/train/dist.h — the data-parallel layer of the trainer: a thin wrapper over MPI (Open MPI
 * from Debian; docs/train.md).
 *
 * One binary serves both uses.  pn_dist_init calls MPI_Init only when the process was started by
 * an MPI launcher (mpirun/mpiexec, or srun with PMI/PMIx: one of OMPI_COMM_WORLD_SIZE,
 * PMIX_RANK, PMI_RANK, PMI_SIZE is in the environment; PANDAS_MPI=0 or 1 forces the choice).
 * Otherwise it makes no MPI call at all: an Open MPI singleton init costs about a second, may
 * warn about the network, and leaves MPI's allocations behind for the leak checker — none of
 * which a single-machine run should pay.  Without initialisation, rank is 0, size 1 and every
 * collective below is a no-op returning PN_OK, so the trainer calls them unconditionally.
 *
 * Built without Open MPI (the Makefile defines PN_NO_MPI when `mpicc` is absent), the same
 * functions exist and behave as the single-process case; pn_dist_init with a launcher present
 * then fails with a message saying the build has no MPI.
 *
 * Errors: MPI's default error handler (errors are fatal, the job ends with MPI's message) stays
 * in place, so a rank that dies ends the whole job (mpirun names the rank and its signal) rather
 * than leaving the others waiting.  A rank that fails cleanly (bad input, non-finite loss) calls
 * pn_dist_abort after its message was printed (the CLI does so): MPI_Abort ends every rank.
 *
 * Not thread-safe: call from the main thread only (MPI_THREAD_FUNNELED; OpenMP regions inside
 * the model never call MPI).
 */
#ifndef PN_TRAIN_DIST_H
#define PN_TRAIN_DIST_H

#include "core/pn.h"

/* Initialises MPI when launched by an MPI launcher (above); otherwise does nothing.  argc/argv
 * may be NULL.  Errors: PN_ERR_INVALID when a launcher is present but this build has no MPI, or
 * MPI_Init failed. */
pn_status pn_dist_init(int *argc, char ***argv);
/* MPI_Finalize when pn_dist_init initialised MPI; safe to call in any case, and twice. */
void pn_dist_finalize(void);
/* Ends every rank of the job now (MPI_Abort with code), or exits with code when MPI was not
 * initialised.  Prints nothing: the caller prints the reason first (the CLI, naming the rank). */
PN_NORETURN void pn_dist_abort(int code);

int pn_dist_active(void);       /* 1 when MPI was initialised (even with one rank) */
int pn_dist_rank(void);         /* this process's rank in MPI_COMM_WORLD (0 when not active) */
int pn_dist_size(void);         /* number of ranks (1 when not active) */
int pn_dist_local_size(void);   /* ranks on this node (shared-memory domain; 1 when not active) */

/* OpenMP/OpenBLAS threads a rank should use when the user did not say (no --threads and no
 * OMP_NUM_THREADS): the node's online CPUs divided by its ranks, or the CPUs the launcher bound
 * the rank to when fewer (at least 1).  0 when not active (keep the single-process default). */
int pn_dist_default_threads(void);

/* In-place sum over all ranks of n network scalars (MPI_FLOAT, or MPI_DOUBLE in the double
 * build), identical on every rank afterwards.  The caller scales before (the trainer's
 * gradients are already divided by the global batch, so the sum is the mean). */
pn_status pn_dist_allreduce_sum_real(pn_real *x, long n);
/* In-place sum of n doubles over all ranks (losses, counts, the stop decision). */
pn_status pn_dist_allreduce_sum_double(double *x, int n);
/* Copies bytes of rank root's buf into every rank's buf. */
pn_status pn_dist_bcast(void *buf, size_t bytes, int root);
pn_status pn_dist_barrier(void);
/* Fails (PN_ERR_INVALID, "what differs on rank R from rank 0") on every rank whose value of h
 * differs from rank 0's: the trainer's check that the replicas still hold the same parameters. */
pn_status pn_dist_check_same(uint64_t h, const char *what);

/* Seconds spent inside pn_dist_allreduce_sum_real so far (waiting for slower ranks included),
 * and the number of calls: what `pandas train` reports as the all-reduce time. */
double pn_dist_allreduce_seconds(void);
long   pn_dist_allreduce_calls(void);

/* Test hook: PANDAS_TEST_KILL_RANK="R:N" makes rank R raise SIGKILL on entering its N-th call of
 * pn_dist_allreduce_sum_real (tests/test_dist.c: a rank that dies mid-training). */

#endif
