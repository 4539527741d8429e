/* train_job.c: the exchanges of a training run between the ranks of a job (docs/cluster.md).
 *
 * An update moves two messages. Each rank but 0 sends rank 0 its share: a stop request
 * (int32), the gait stats of each of its environments, then its rollout samples
 * (gs_ppo_share_pack). Rank 0 learns on all of them and sends every rank a control word
 * (int32) and the new parameters and observation statistics (gs_ppo_state_pack); at the
 * start it sends the full state instead, so that only rank 0 reads the run folder. */
#include "train/train_internal.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static size_t gait_bytes(const gs_train *t, int r)
{
    return t->model ? (size_t)gsi_train_share_count(t, r) * sizeof(gs_gait_stats) : 0;
}

static size_t state_bytes(const gs_train *t, int full) { return sizeof(int32_t) + gs_ppo_state_size(t->ppo, full); }

int gsi_train_job_alloc(gs_train *t, char *err, size_t errsz)
{
    int n = t->ppo->cfg.n_envs, mine = t->rank ? 1 : t->ranks;
    t->env_gait = calloc((size_t)n, sizeof *t->env_gait);
    t->share = calloc((size_t)t->ranks, sizeof *t->share);
    t->share_cap = calloc((size_t)t->ranks, sizeof *t->share_cap);
    t->share_len = calloc((size_t)t->ranks, sizeof *t->share_len);
    t->state = malloc(state_bytes(t, 1));
    if (!t->env_gait || !t->share || !t->share_cap || !t->share_len || !t->state) goto oom;
    for (int k = 0; k < mine; k++) {
        int r = t->rank ? t->rank : k;
        if (r == 0 && t->rank == 0) continue; /* rank 0's share is in place */
        t->share_cap[k] = sizeof(int32_t) + gait_bytes(t, r) +
                          gs_ppo_share_cap(t->ppo, gsi_train_share_first(t, r), gsi_train_share_count(t, r));
        t->share[k] = malloc(t->share_cap[k]);
        if (!t->share[k]) goto oom;
    }
    return 0;
oom:
    snprintf(err, errsz, "out of memory for the exchanges of %d ranks", t->ranks);
    return -1;
}

void gsi_train_job_free(gs_train *t)
{
    for (int k = 0; t->share && k < t->ranks; k++) free(t->share[k]);
    free(t->share);
    free(t->share_cap);
    free(t->share_len);
    free(t->env_gait);
    free(t->state);
}

static int asked_to_stop(const gs_train *t) { return t->stop_flag && *t->stop_flag; }

int gsi_train_job_gather(gs_train *t, char *err, size_t errsz)
{
    gs_ppo *p = t->ppo;
    for (int e = p->env_first; t->model && e < p->env_first + p->env_count; e++) {
        memset(&t->env_gait[e], 0, sizeof t->env_gait[e]);
        gs_gait_take_stats(p->envs[e], &t->env_gait[e]);
    }
    if (t->ranks == 1) return 0;
    size_t n = 0;
    if (t->rank) {
        unsigned char *b = t->share[0];
        int32_t stop = asked_to_stop(t);
        memcpy(b, &stop, sizeof stop);
        memcpy(b + sizeof stop, t->env_gait + p->env_first, gait_bytes(t, t->rank));
        n = sizeof stop + gait_bytes(t, t->rank);
        n += gs_ppo_share_pack(p, b + n);
    }
    char what[64];
    snprintf(what, sizeof what, "the samples of update %ld", p->update + 1);
    if (gs_dist_gather(t->dist, t->share[0], n, (void *const *)t->share, t->share_cap, t->share_len, what, err, errsz))
        return -1;
    for (int r = 1; t->rank == 0 && r < t->ranks; r++) {
        const unsigned char *b = t->share[r];
        size_t len = t->share_len[r], head = sizeof(int32_t) + gait_bytes(t, r);
        int first = gsi_train_share_first(t, r), count = gsi_train_share_count(t, r);
        int32_t stop = 0;
        if (len >= head) memcpy(&stop, b, sizeof stop);
        if (len < head || gs_ppo_share_unpack(p, first, count, b + head, len - head)) {
            snprintf(err, errsz, "%s: rank %d (%s) sent %zu bytes that are not a share of environments %d..%d", what,
                     r, gs_dist_host(t->dist, r), len, first, first + count - 1);
            return -1;
        }
        memcpy(t->env_gait + first, b + sizeof stop, gait_bytes(t, r));
        if (stop) t->stopping = 1;
    }
    return 0;
}

int gsi_train_job_bcast(gs_train *t, int full, int *control, char *err, size_t errsz)
{
    int32_t word = *control;
    memcpy(t->state, &word, sizeof word);
    if (t->rank == 0 && *control != GS_TRAIN_FAILED) gs_ppo_state_pack(t->ppo, full, t->state + sizeof word);
    char what[64];
    if (full) snprintf(what, sizeof what, "the starting state");
    else snprintf(what, sizeof what, "the parameters of update %ld", t->ppo->update + (t->rank ? 1 : 0));
    if (gs_dist_bcast(t->dist, t->state, state_bytes(t, full), what, err, errsz)) return -1;
    memcpy(&word, t->state, sizeof word);
    *control = word;
    if (t->rank && word != GS_TRAIN_FAILED) gs_ppo_state_unpack(t->ppo, full, t->state + sizeof word);
    return 0;
}
