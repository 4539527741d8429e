/* ppo_rollout.c: collect n_steps x n_envs samples with the current policy.
 *
 * The calling thread runs the networks on the process's environments at once and samples
 * actions (environment e from its own stream); the pool then steps the environments, each
 * writing only its own rows. A truncated episode's final observation is kept at its
 * sample's row; finishing the rollout values them in the batches of the whole rollout's
 * steps, whichever process stepped them. */
#include "learn/ppo_internal.h"

#include <math.h>
#include <string.h>

typedef struct {
    gs_ppo *p;
    int t; /* step being taken */
} step_job;

static void reset_env(gs_ppo *p, int e)
{
    float *obs = p->obs_raw + (size_t)e * p->obs_size;
    p->envs[e]->reset(p->envs[e], gs_rng_u64(&p->env_rng[e]), obs);
    p->ep_return[e] = 0.0;
}

static void start_env(void *ctx, int k)
{
    gs_ppo *p = ctx;
    int e = p->env_first + k;
    gs_normaliser_reset(&p->env_stats[e]);
    p->ep_sum[e] = 0.0;
    p->ep_count[e] = 0;
    reset_env(p, e);
}

static void step_env(void *ctx, int k)
{
    step_job *j = ctx;
    gs_ppo *p = j->p;
    int D = p->obs_size, N = p->cfg.n_envs, e = p->env_first + k;
    size_t i = (size_t)j->t * N + e;
    float *obs = p->obs_raw + (size_t)e * D;
    if (p->cfg.normalise_obs) gs_normaliser_add(&p->env_stats[e], obs);
    gs_step_status s = p->envs[e]->step(p->envs[e], p->act + i * p->action_size, obs, &p->reward[i]);
    p->status[i] = (uint8_t)s;
    p->ep_return[e] += p->reward[i];
    if (s == GS_STEP_CONTINUE) return;
    p->ep_sum[e] += p->ep_return[e];
    p->ep_count[e]++;
    if (s == GS_STEP_TRUNCATED) memcpy(p->trunc_obs + i * D, obs, (size_t)D * sizeof *obs);
    reset_env(p, e);
}

/* V of n raw observations (rows of raw), normalised through scratch, into out (n). */
static void values_of(gs_ppo *p, const float *raw, int n, float *out)
{
    gs_normaliser_apply(&p->norm, raw, p->mb_obs, n);
    const float *v = gs_mlp_forward(&p->agent.v, &p->v_cache, p->mb_obs, n);
    memcpy(out, v, (size_t)n * sizeof *out);
}

void gs_ppo_collect(gs_ppo *p)
{
    int N = p->cfg.n_envs, T = p->cfg.n_steps, D = p->obs_size, A = p->action_size;
    int first = p->env_first, n = p->env_count;
    gs_agent *ag = &p->agent;
    float std[A], inv_std[A], inv_var[A];
    for (int k = 0; k < A; k++) std[k] = expf(ag->log_std[k]);
    gs_gaussian_scales(ag->log_std, A, inv_std, inv_var);
    gs_mlp_pack(&ag->pi, &p->pi_packed);
    gs_mlp_pack(&ag->v, &p->v_packed);
    gs_pool_run(p->pool, n, start_env, p);
    for (int t = 0; t < T; t++) {
        size_t row = (size_t)t * N + first;
        float *obs = p->obs + row * D;
        gs_normaliser_apply(&p->norm, p->obs_raw + (size_t)first * D, obs, n);
        const float *mean = gs_mlp_forward_rows(&ag->pi, &p->pi_packed, &p->pi_cache, obs, N, first, n, p->pair_obs);
        const float *v = gs_mlp_forward_rows(&ag->v, &p->v_packed, &p->v_cache, obs, N, first, n, p->pair_obs);
        memcpy(p->value + row, v, (size_t)n * sizeof *v);
        for (int k = 0; k < n; k++) {
            float *a = p->act + (row + k) * A;
            const float *mu = mean + (size_t)k * A;
            for (int j = 0; j < A; j++) a[j] = mu[j] + std[j] * (float)gs_rng_normal(&p->env_rng[first + k]);
            p->logp[row + k] = gs_gaussian_logp_scaled(mu, ag->log_std, inv_std, a, A);
        }
        step_job job = {p, t};
        gs_pool_run(p->pool, n, step_env, &job);
    }
    gs_normaliser_apply(&p->norm, p->obs_raw + (size_t)first * D, p->mb_obs, n);
    const float *v = gs_mlp_forward_rows(&ag->v, &p->v_packed, &p->v_cache, p->mb_obs, N, first, n, p->pair_obs);
    memcpy(p->last_value + first, v, (size_t)n * sizeof *v);
}

void gs_ppo_finish_rollout(gs_ppo *p, gs_ppo_stats *st)
{
    int N = p->cfg.n_envs, T = p->cfg.n_steps, D = p->obs_size;
    int trunc_idx[N];
    for (int t = 0; t < T; t++) {
        size_t row = (size_t)t * N;
        /* Bootstrap values of the step's truncated episodes, gathered into contiguous rows. */
        int nt = 0;
        for (int e = 0; e < N; e++) {
            p->boot[row + e] = 0.0f;
            if (p->status[row + e] == GS_STEP_TRUNCATED) {
                memcpy(p->final_obs + (size_t)nt * D, p->trunc_obs + (row + e) * D, (size_t)D * sizeof(float));
                trunc_idx[nt++] = e;
            }
        }
        if (nt) {
            float vb[nt];
            values_of(p, p->final_obs, nt, vb);
            for (int k = 0; k < nt; k++) p->boot[row + trunc_idx[k]] = vb[k];
        }
    }
    double sum = 0.0;
    int count = 0;
    for (int e = 0; e < N; e++) {
        sum += p->ep_sum[e];
        count += p->ep_count[e];
        if (p->cfg.normalise_obs) gs_normaliser_merge(&p->norm, &p->env_stats[e]);
    }
    st->episodes = count;
    st->mean_return = count ? sum / count : NAN;
}

void gs_ppo_rollout(gs_ppo *p, gs_ppo_stats *st)
{
    gs_ppo_collect(p);
    gs_ppo_finish_rollout(p, st);
}
