/* dist_serial.c: the job of a build without MPI (make MPI=0): one process (gaitsim/dist.h). */
#include "gaitsim/dist.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

struct gs_dist {
    int unused;
};

gs_dist *gs_dist_open(int *argc, char ***argv, char *err, size_t errsz)
{
    const char *ranks = getenv("OMPI_COMM_WORLD_SIZE");
    if (!ranks) ranks = getenv("PMI_SIZE");
    if (ranks && atoi(ranks) > 1) {
        snprintf(err, errsz, "started as one of %s ranks, but this build has no MPI (it was made with MPI=0); "
                 "install libopenmpi-dev and rebuild", ranks);
        return NULL;
    }
    gs_dist *d = calloc(1, sizeof *d);
    if (!d) snprintf(err, errsz, "out of memory");
    return d;
}

void gs_dist_close(gs_dist *d) { free(d); }
void gs_dist_abort(gs_dist *d, int status)
{
    fflush(stdout);
    fflush(stderr);
    exit(status);
}
int gs_dist_rank(const gs_dist *d) { return 0; }
int gs_dist_size(const gs_dist *d) { return 1; }
int gs_dist_launched(const gs_dist *d) { return 0; }
const char *gs_dist_host(const gs_dist *d, int r) { return ""; }
void gs_dist_set_timeout(gs_dist *d, double seconds) {}

int gs_dist_bcast(gs_dist *d, void *buf, size_t n, const char *what, char *err, size_t errsz) { return 0; }

int gs_dist_gather(gs_dist *d, const void *send, size_t n, void *const *recv, const size_t *cap, size_t *got,
                   const char *what, char *err, size_t errsz)
{
    if (n > cap[0]) {
        snprintf(err, errsz, "%s: %zu bytes for a place of %zu", what, n, cap[0]);
        return -1;
    }
    if (n) memcpy(recv[0], send, n);
    got[0] = n;
    return 0;
}
