/* gaitsim/dist.h: the processes of one job (docs/cluster.md).
 *
 * Started by mpirun or srun, a tool is one rank of an MPI job; started alone it is the
 * only process, and MPI is neither initialised nor asked anything. The job knows which
 * case it is from the launcher's environment (OMPI_COMM_WORLD_SIZE, PMIX_RANK, PMI_SIZE).
 * A build without MPI (make MPI=0) links src/base/dist_serial.c instead of src/base/dist_mpi.c: it
 * runs alone, and refuses to start as one of several ranks.
 *
 * Only the calling (main) thread talks to the other ranks. Every exchange waits at most
 * the job's timeout, testing its messages (for 20 ms back to back, then between sleeps
 * of up to 200 us, so that a rank that waits long leaves its core to the others); when the
 * timeout passes, the error names the rank and host that did not answer and what was
 * being exchanged. */
#ifndef GAITSIM_DIST_H
#define GAITSIM_DIST_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct gs_dist gs_dist; /* NULL everywhere stands for a process alone */

/* The job of this process. NULL with a message when MPI cannot start or the build has no
 * MPI but the launcher started several ranks. */
gs_dist *gs_dist_open(int *argc, char ***argv, char *err, size_t errsz);
/* Ends the job's communication (MPI_Finalize); NULL is a no-op. */
void gs_dist_close(gs_dist *d);
/* Ends every rank at once with this exit status (MPI_Abort), or exits when alone. */
void gs_dist_abort(gs_dist *d, int status);

int gs_dist_rank(const gs_dist *d);
int gs_dist_size(const gs_dist *d);
/* 1 when started by an MPI launcher (even with one rank): the tools then print their layout. */
int gs_dist_launched(const gs_dist *d);
/* The host name of rank r, as MPI names it ("" when alone). */
const char *gs_dist_host(const gs_dist *d, int r);
/* Seconds an exchange may wait for another rank before it fails (default 600). */
void gs_dist_set_timeout(gs_dist *d, double seconds);

/* buf (n bytes) of rank 0 to every rank. 0, or -1 with a message naming `what`. */
int gs_dist_bcast(gs_dist *d, void *buf, size_t n, const char *what, char *err, size_t errsz);
/* Every rank's send (its own length) to rank 0: rank r's bytes land in recv[r], which can
 * take cap[r] bytes, and their count in got[r] (rank 0's own are copied). recv, cap and
 * got matter only on rank 0. A rank that sends more than cap, or nothing within the
 * timeout, fails the exchange with a message naming it. */
int gs_dist_gather(gs_dist *d, const void *send, size_t n, void *const *recv, const size_t *cap, size_t *got,
                   const char *what, char *err, size_t errsz);

/* The first environment (or trial) of rank r when n are dealt out in contiguous blocks,
 * the first n % size ranks taking one more; rank r holds [gs_dist_first(n, r, size),
 * gs_dist_first(n, r + 1, size)). */
static inline int gs_dist_first(int n, int r, int size)
{
    int base = n / size, extra = n % size;
    return r * base + (r < extra ? r : extra);
}

#ifdef __cplusplus
}
#endif

#endif
