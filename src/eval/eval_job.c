/* eval_job.c: an experiment's trials sent from the ranks of a job to rank 0, which alone
 * reports and writes (docs/cluster.md). */
#include "eval/eval_internal.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

/* A rank's trials as bytes: per trial its index, whether it failed, its message and, when
 * it ran, its measures (gs_trial_result_pack). */
static size_t trials_bytes(const gs_experiment *x)
{
    size_t n = 0;
    for (int k = 0; k < x->nmine; k++) {
        int i = x->mine[k];
        n += 2 * sizeof(int32_t) + sizeof x->errs[i] + (x->failed[i] ? 0 : gs_trial_result_packed_size(&x->res[i]));
    }
    return n;
}

static void trials_pack(const gs_experiment *x, unsigned char *b)
{
    for (int k = 0; k < x->nmine; k++) {
        int32_t i = x->mine[k], failed = x->failed[i];
        memcpy(b, &i, sizeof i);
        memcpy(b + sizeof i, &failed, sizeof failed);
        memcpy(b + 2 * sizeof i, x->errs[i], sizeof x->errs[i]);
        b += 2 * sizeof i + sizeof x->errs[i];
        if (failed) continue;
        gs_trial_result_pack(&x->res[i], b);
        b += gs_trial_result_packed_size(&x->res[i]);
    }
}

/* Rank r's trials into x; -1 when the bytes are not trials of rank r. */
static int trials_unpack(gs_experiment *x, int r, const unsigned char *b, size_t n)
{
    size_t head = 2 * sizeof(int32_t) + sizeof x->errs[0];
    while (n) {
        int32_t i, failed;
        if (n < head) return -1;
        memcpy(&i, b, sizeof i);
        memcpy(&failed, b + sizeof i, sizeof failed);
        if (i < 0 || i >= x->total || gsi_experiment_rank_of(x, i) != r) return -1;
        memcpy(x->errs[i], b + 2 * sizeof i, sizeof x->errs[i]);
        x->errs[i][sizeof x->errs[i] - 1] = 0;
        b += head;
        n -= head;
        size_t used = failed ? 0 : gs_trial_result_unpack(&x->res[i], b, n);
        if (!failed && !used) return -1;
        b += used;
        n -= used;
        x->failed[i] = failed != 0;
        x->failures += failed != 0;
        x->falls += !failed && !x->res[i].survived;
        if (!failed) x->simulated += x->res[i].survived ? x->s->duration : x->res[i].fall_time;
    }
    return 0;
}

/* Every rank's trials to rank 0: their sizes, then the trials. 0, or -1 with a message. */
int gsi_experiment_gather(gs_experiment *x, char *err, size_t errsz)
{
    gs_dist *job = x->dist;
    int R = gs_dist_size(job), me = gs_dist_rank(job);
    uint64_t mine = me ? trials_bytes(x) : 0, *sizes = calloc((size_t)R, sizeof *sizes);
    size_t *cap = calloc((size_t)R, sizeof *cap), *got = calloc((size_t)R, sizeof *got);
    void **recv = calloc((size_t)R, sizeof *recv);
    unsigned char *send = malloc(mine + 1);
    int rc = -1;
    if (!sizes || !cap || !got || !recv || !send) {
        snprintf(err, errsz, "out of memory for the trials of %d ranks", R);
        goto out;
    }
    for (int r = 0; r < R; r++) {
        recv[r] = &sizes[r];
        cap[r] = sizeof sizes[r];
    }
    if (gs_dist_gather(job, &mine, sizeof mine, recv, cap, got, "the sizes of the trials' results", err, errsz))
        goto out;
    for (int r = 1; me == 0 && r < R; r++) {
        cap[r] = sizes[r];
        recv[r] = malloc(sizes[r] + 1);
        if (!recv[r]) {
            snprintf(err, errsz, "out of memory for the trials of rank %d", r);
            goto out;
        }
    }
    recv[0] = NULL;
    cap[0] = 0;
    if (me) trials_pack(x, send);
    if (gs_dist_gather(job, send, mine, recv, cap, got, "the trials' results", err, errsz)) goto out;
    rc = 0;
    for (int r = 1; me == 0 && r < R && !rc; r++)
        if (trials_unpack(x, r, recv[r], got[r])) {
            snprintf(err, errsz, "rank %d (%s) sent %zu bytes that are not its trials", r, gs_dist_host(job, r), got[r]);
            rc = -1;
        }
out:
    for (int r = 1; me == 0 && recv && r < R; r++)
        if (recv[r] != &sizes[r]) free(recv[r]);
    free(sizes);
    free(cap);
    free(got);
    free(recv);
    free(send);
    return rc;
}
