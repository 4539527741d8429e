/* dist_mpi.c: the job over MPI (gaitsim/dist.h; docs/cluster.md). Built when MPI=1. */
#include "gaitsim/dist.h"

#include <mpi.h>
#include <sched.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

enum { HOST_LEN = 64, GATHER_TAG = 13, BCAST_TAG = 14 };

struct gs_dist {
    int launched;       /* 1: MPI is initialised */
    int rank, size;
    double timeout_s;
    char (*host)[HOST_LEN]; /* (size) */
};

/* Set by mpirun (Open MPI), srun --mpi=pmix (PMIx) or PMI-2 launchers. */
static int launched_by_mpi(void)
{
    return getenv("OMPI_COMM_WORLD_SIZE") || getenv("PMIX_RANK") || getenv("PMI_SIZE");
}

static void mpi_message(int rc, char *buf, size_t n)
{
    char text[MPI_MAX_ERROR_STRING];
    int len = 0;
    if (MPI_Error_string(rc, text, &len) != MPI_SUCCESS) len = 0;
    text[len] = 0;
    snprintf(buf, n, "%s", len ? text : "unknown MPI error");
}

gs_dist *gs_dist_open(int *argc, char ***argv, char *err, size_t errsz)
{
    gs_dist *d = calloc(1, sizeof *d);
    if (!d) {
        snprintf(err, errsz, "out of memory");
        return NULL;
    }
    d->size = 1;
    d->timeout_s = 600;
    if (!launched_by_mpi()) return d;
    int provided;
    if (MPI_Init_thread(argc, argv, MPI_THREAD_FUNNELED, &provided) != MPI_SUCCESS) {
        snprintf(err, errsz, "MPI_Init_thread failed");
        free(d);
        return NULL;
    }
    d->launched = 1;
    if (provided < MPI_THREAD_FUNNELED) {
        snprintf(err, errsz, "this MPI cannot share a process with threads (thread level %d)", provided);
        MPI_Finalize();
        free(d);
        return NULL;
    }
    MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
    MPI_Comm_rank(MPI_COMM_WORLD, &d->rank);
    MPI_Comm_size(MPI_COMM_WORLD, &d->size);
    d->host = calloc((size_t)d->size, sizeof *d->host);
    char me[MPI_MAX_PROCESSOR_NAME] = "";
    int len = 0;
    MPI_Get_processor_name(me, &len);
    char mine[HOST_LEN];
    snprintf(mine, sizeof mine, "%s", me);
    int rc = d->host ? MPI_Allgather(mine, HOST_LEN, MPI_CHAR, d->host, HOST_LEN, MPI_CHAR, MPI_COMM_WORLD) : -1;
    if (rc != MPI_SUCCESS) {
        fprintf(stderr, "rank %d: cannot learn the other ranks' host names\n", d->rank);
        gs_dist_abort(d, 1);
    }
    return d;
}

void gs_dist_close(gs_dist *d)
{
    if (!d) return;
    if (d->launched) MPI_Finalize();
    free(d->host);
    free(d);
}

void gs_dist_abort(gs_dist *d, int status)
{
    fflush(stdout);
    fflush(stderr);
    if (d && d->launched) MPI_Abort(MPI_COMM_WORLD, status);
    exit(status);
}

int gs_dist_rank(const gs_dist *d) { return d ? d->rank : 0; }
int gs_dist_size(const gs_dist *d) { return d ? d->size : 1; }
int gs_dist_launched(const gs_dist *d) { return d && d->launched; }
const char *gs_dist_host(const gs_dist *d, int r) { return d && d->host && r >= 0 && r < d->size ? d->host[r] : ""; }
void gs_dist_set_timeout(gs_dist *d, double seconds)
{
    if (d) d->timeout_s = seconds;
}

static double now_s(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

/* Tests the n requests until all are done or the timeout passes. For the first 20 ms the
 * tests follow each other with only a sched_yield between them (a message moves only while
 * MPI is called: shared memory copies it a fragment per test); after that the rank sleeps
 * between tests, 50 us at first, then 100 and 200 us, so that a rank that waits for rank 0's
 * learning leaves the core to the ranks that work.
 * On success st (n, or MPI_STATUSES_IGNORE) holds the statuses. Returns the index of a
 * request still pending at the timeout, -1 when all are done, or -2 with the MPI error in err. */
static int wait_all(gs_dist *d, MPI_Request *req, int n, MPI_Status *st, char *err, size_t errsz)
{
    double start = now_s(), deadline = start + d->timeout_s;
    long nap_ns = 50000;
    for (;;) {
        int all = 0;
        int rc = MPI_Testall(n, req, &all, st);
        if (rc != MPI_SUCCESS) {
            mpi_message(rc, err, errsz);
            return -2;
        }
        if (all) return -1;
        if (now_s() > deadline) {
            for (int i = 0; i < n; i++) {
                int done = 0;
                MPI_Test(&req[i], &done, MPI_STATUS_IGNORE);
                if (!done) return i;
            }
            return -1;
        }
        if (now_s() - start < 0.02) {
            sched_yield();
            continue;
        }
        struct timespec nap = {0, nap_ns};
        nanosleep(&nap, NULL);
        if (nap_ns < 200000) nap_ns *= 2;
    }
}

/* A binomial tree of point-to-point messages (as MPICH's broadcast for short messages):
 * rank r takes buf from the rank that is r with its lowest set bit cleared, then passes it
 * to r + 2^k for each 2^k below that bit. Each rank waits for its own parent and children
 * only, so the rank that stalls is named by its neighbour in the tree: a child waits twice
 * the timeout, so that the rank nearest rank 0 reports first. */
int gs_dist_bcast(gs_dist *d, void *buf, size_t n, const char *what, char *err, size_t errsz)
{
    if (!d || !d->launched || d->size == 1) return 0;
    if (n > INT32_MAX) {
        snprintf(err, errsz, "%s: %zu bytes is more than one MPI message can carry", what, n);
        return -1;
    }
    char why[MPI_MAX_ERROR_STRING];
    int mask = 1, rc = MPI_SUCCESS, pending = -1;
    while (mask < d->size && !(d->rank & mask)) mask <<= 1;
    if (d->rank) {
        int parent = d->rank - mask;
        MPI_Request req;
        rc = MPI_Irecv(buf, (int)n, MPI_BYTE, parent, BCAST_TAG, MPI_COMM_WORLD, &req);
        double timeout = d->timeout_s;
        d->timeout_s *= 2;
        if (rc == MPI_SUCCESS) pending = wait_all(d, &req, 1, MPI_STATUSES_IGNORE, why, sizeof why);
        d->timeout_s = timeout;
        if (pending >= 0) {
            snprintf(err, errsz, "%s: nothing from rank %d (%s) for %.0f s: it is stuck, dead or "
                     "unreachable", what, parent, d->host[parent], 2 * timeout);
            return -1;
        }
    }
    MPI_Request req[32];
    int child[32], nchild = 0;
    for (mask >>= 1; mask > 0 && rc == MPI_SUCCESS && pending == -1; mask >>= 1) {
        if (d->rank + mask >= d->size) continue;
        child[nchild] = d->rank + mask;
        rc = MPI_Isend(buf, (int)n, MPI_BYTE, child[nchild], BCAST_TAG, MPI_COMM_WORLD, &req[nchild]);
        nchild += rc == MPI_SUCCESS;
    }
    if (rc == MPI_SUCCESS && pending == -1 && nchild) pending = wait_all(d, req, nchild, MPI_STATUSES_IGNORE, why, sizeof why);
    if (rc != MPI_SUCCESS) mpi_message(rc, why, sizeof why);
    if (pending >= 0)
        snprintf(err, errsz, "%s: rank %d (%s) took nothing for %.0f s: it is stuck, dead or "
                 "unreachable", what, child[pending], d->host[child[pending]], d->timeout_s);
    else if (rc != MPI_SUCCESS || pending == -2)
        snprintf(err, errsz, "%s: %s", what, why);
    return rc == MPI_SUCCESS && pending == -1 ? 0 : -1;
}

int gs_dist_gather(gs_dist *d, const void *send, size_t n, void *const *recv, const size_t *cap, size_t *got,
                   const char *what, char *err, size_t errsz)
{
    if (n > INT32_MAX) {
        snprintf(err, errsz, "%s: %zu bytes is more than one MPI message can carry", what, n);
        return -1;
    }
    if (!d || d->rank == 0) {
        if (n > cap[0]) {
            snprintf(err, errsz, "%s: rank 0 has %zu bytes for a place of %zu", what, n, cap[0]);
            return -1;
        }
        if (n) memcpy(recv[0], send, n);
        got[0] = n;
    }
    if (!d || !d->launched || d->size == 1) return 0;
    char why[MPI_MAX_ERROR_STRING + 64];
    int rc = MPI_SUCCESS;
    if (d->rank != 0) {
        MPI_Request req;
        rc = MPI_Isend(send, (int)n, MPI_BYTE, 0, GATHER_TAG, MPI_COMM_WORLD, &req);
        if (rc == MPI_SUCCESS) {
            int pending = wait_all(d, &req, 1, MPI_STATUSES_IGNORE, why, sizeof why);
            if (pending >= 0) {
                snprintf(err, errsz, "%s: rank 0 (%s) took nothing for %.0f s: it is stuck, dead or unreachable",
                         what, d->host[0], d->timeout_s);
                return -1;
            }
            if (pending == -2) rc = MPI_ERR_OTHER;
        } else {
            mpi_message(rc, why, sizeof why);
        }
        if (rc != MPI_SUCCESS) snprintf(err, errsz, "%s: %s", what, why);
        return rc == MPI_SUCCESS ? 0 : -1;
    }
    int others = d->size - 1;
    MPI_Request *req = calloc((size_t)others, sizeof *req);
    MPI_Status *st = calloc((size_t)others, sizeof *st);
    if (!req || !st) {
        free(req);
        free(st);
        snprintf(err, errsz, "out of memory");
        return -1;
    }
    for (int r = 1; r <= others && rc == MPI_SUCCESS; r++) {
        int capacity = cap[r] > INT32_MAX ? INT32_MAX : (int)cap[r];
        rc = MPI_Irecv(recv[r], capacity, MPI_BYTE, r, GATHER_TAG, MPI_COMM_WORLD, &req[r - 1]);
    }
    int pending = -2;
    if (rc == MPI_SUCCESS) pending = wait_all(d, req, others, st, why, sizeof why);
    else mpi_message(rc, why, sizeof why);
    if (pending >= 0)
        snprintf(err, errsz, "%s: nothing from rank %d (%s) for %.0f s: it is stuck, dead or unreachable", what,
                 pending + 1, d->host[pending + 1], d->timeout_s);
    else if (pending == -2)
        snprintf(err, errsz, "%s: %s (a rank sent more than expected, or failed)", what, why);
    for (int r = 1; pending == -1 && r <= others; r++) {
        int count = 0;
        MPI_Get_count(&st[r - 1], MPI_BYTE, &count);
        got[r] = (size_t)count;
    }
    free(req);
    free(st);
    return pending == -1 ? 0 : -1;
}
