/* bench_dist.c: the two exchanges of a distributed PPO update (docs/cluster.md) at the
 * paper's scale, fullbody92 and planar18 with 200 envs x 200 steps and 512-256 networks:
 * the bytes of every rank's share of the samples and of the state rank 0 sends back
 * (gs_ppo_share_cap and gs_ppo_state_size of real trainers), and the wall time of
 * gs_dist_gather and gs_dist_bcast of those bytes (median of 9), and, for the design not
 * chosen (every rank learning on the whole batch), of the batch sent to every rank. Run under mpirun
 * (scripts/bench_mpi.sh does, over shared memory and TCP); alone it prints the sizes. */
#include "gaitsim/dist.h"
#include "gaitsim/model.h"
#include "gaitsim/ppo.h"
#include "gaitsim/task_gait.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { ENVS = 200, STEPS = 200, REPEATS = 9 };

static void stub_reset(gs_env *env, uint64_t seed, float *obs) { memset(obs, 0, (size_t)env->obs_size * sizeof *obs); }
static gs_step_status stub_step(gs_env *env, const float *action, float *obs, float *reward)
{
    *reward = 0;
    return GS_STEP_CONTINUE;
}
static void stub_free(gs_env *env) { free(env); }

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* A trainer holding rank r's share, on environments of the task's sizes that do nothing. */
static gs_ppo *trainer(int obs, int act, int first, int count)
{
    gs_ppo_config c;
    gs_ppo_config_default(&c);
    c.n_envs = ENVS;
    c.n_steps = STEPS;
    gs_env **envs = calloc((size_t)count, sizeof *envs);
    for (int e = 0; envs && e < count; e++) {
        envs[e] = calloc(1, sizeof *envs[e]);
        if (envs[e])
            *envs[e] = (gs_env){.name = "stub", .obs_size = obs, .action_size = act, .reset = stub_reset,
                                .step = stub_step, .free = stub_free};
    }
    char err[256];
    gs_ppo *p = envs ? gs_ppo_create_share(&c, envs, first, count, 1, err, sizeof err) : NULL;
    free(envs);
    if (!p) fprintf(stderr, "bench_dist: %s\n", err);
    return p;
}

static int bench(gs_dist *d, const char *model_path)
{
    char err[1024];
    gs_model *m = gs_model_load(model_path, NULL, err, sizeof err);
    if (!m) {
        fprintf(stderr, "bench_dist: %s\n", err);
        return -1;
    }
    int R = gs_dist_size(d), me = gs_dist_rank(d);
    int obs = gs_gait_obs_size(m), act = gs_gait_action_size(m);
    int first = gs_dist_first(ENVS, me, R), count = gs_dist_first(ENVS, me + 1, R) - first;
    gs_ppo *p = trainer(obs, act, first, count);
    if (!p) {
        gs_model_free(m);
        return -1;
    }
    /* every share as sent (no truncations), the gait stats of its environments ahead */
    size_t share = gs_ppo_share_cap(p, first, count) -
                   (size_t)STEPS * count * obs * sizeof(float) + sizeof(int) +
                   (size_t)count * sizeof(gs_gait_stats);
    size_t state = sizeof(int) + gs_ppo_state_size(p, 0), all = 0;
    void **recv = calloc((size_t)R, sizeof *recv);
    size_t *cap = calloc((size_t)R, sizeof *cap), *got = calloc((size_t)R, sizeof *got);
    unsigned char *send = calloc(share, 1), *params = calloc(state, 1);
    for (int r = 0; r < R && recv && cap; r++) {
        cap[r] = 2 * share + 4096; /* the shares differ by one environment at most */
        recv[r] = me == 0 ? malloc(cap[r]) : NULL;
    }
    /* the alternative design, every rank learning on the whole batch, would also send each
     * rank every other rank's samples: timed as the batch broadcast from rank 0 */
    size_t batch = (size_t)R * share;
    unsigned char *whole = calloc(batch, 1);
    double tg[REPEATS], tb[REPEATS], ta[REPEATS];
    int rc = 0;
    for (int k = 0; k < REPEATS && !rc && send && params && whole; k++) {
        double t0 = gs_ppo_clock();
        rc = gs_dist_gather(d, send, me ? share : 0, recv, cap, got, "bench", err, sizeof err);
        double t1 = gs_ppo_clock();
        rc = rc || gs_dist_bcast(d, params, state, "bench", err, sizeof err);
        double t2 = gs_ppo_clock();
        rc = rc || gs_dist_bcast(d, whole, batch, "bench", err, sizeof err);
        ta[k] = gs_ppo_clock() - t2;
        tb[k] = t2 - t1;
        tg[k] = t1 - t0;
    }
    for (int r = 1; me == 0 && !rc && r < R; r++) all += got[r];
    if (rc) fprintf(stderr, "bench_dist: %s\n", err);
    if (me == 0 && !rc) {
        qsort(tg, REPEATS, sizeof *tg, cmp_double);
        qsort(tb, REPEATS, sizeof *tb, cmp_double);
        qsort(ta, REPEATS, sizeof *ta, cmp_double);
        printf("%-11s obs %3d act %3d params %6zu | share %5.2f MB (%.0f B/sample), to rank 0 %5.2f MB in %6.2f ms"
               " | state %4.2f MB to each rank in %5.2f ms | (batch %5.2f MB to each rank in %6.2f ms)\n",
               m->name, obs, act, gs_ppo_agent(p)->n_params, share / 1e6, (double)share / ((double)count * STEPS),
               all / 1e6, 1e3 * tg[REPEATS / 2], state / 1e6, 1e3 * tb[REPEATS / 2], batch / 1e6, 1e3 * ta[REPEATS / 2]);
    }
    for (int r = 0; recv && r < R; r++) free(recv[r]);
    free(recv);
    free(cap);
    free(got);
    free(send);
    free(params);
    free(whole);
    gs_ppo_free(p);
    gs_model_free(m);
    return rc;
}

int main(int argc, char **argv)
{
    char err[512];
    gs_dist *d = gs_dist_open(&argc, &argv, err, sizeof err);
    if (!d) {
        fprintf(stderr, "bench_dist: %s\n", err);
        return 1;
    }
    if (gs_dist_rank(d) == 0)
        printf("bench_dist: %d ranks, %d envs x %d steps, 512-256 networks%s\n", gs_dist_size(d), ENVS, STEPS,
               gs_dist_size(d) == 1 ? " (alone: run it under mpirun -np 2 to time the exchanges)" : "");
    int rc = bench(d, "models/planar18.osim") || bench(d, "models/fullbody92.osim");
    gs_dist_close(d);
    return rc;
}
