/* ppo.c: configuration, trainer lifetime and the update loop (see gaitsim/ppo.h). */
#include "learn/ppo_internal.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

void gs_ppo_config_default(gs_ppo_config *c)
{
    memset(c, 0, sizeof *c);
    snprintf(c->env, sizeof c->env, "%s", "gait");
    c->n_envs = 200;          /* paper: 200 parallel environments */
    c->n_steps = 200;         /* paper: 2.0 s at 100 Hz */
    c->n_hidden = 2;
    c->hidden[0] = 512;       /* paper: 512 and 256 nodes */
    c->hidden[1] = 256;
    c->activation = GS_ACT_ELU;
    c->init_log_std = -1.0f;
    c->gamma = 0.99;
    c->lambda = 0.95;
    c->clip = 0.2;            /* Schulman et al. 2017, Table 3 */
    c->value_clip = 0.0;
    c->vf_coef = 0.5;
    c->ent_coef = 0.0;
    c->lr = 1e-4;
    c->lr_schedule = GS_LR_CONSTANT;
    c->total_updates = 65000; /* paper: 65,000 updates */
    c->epochs = 4;
    c->minibatch = 4000;
    c->max_grad_norm = 0.5;
    c->target_kl = 0.02;
    c->adam_beta1 = 0.9;      /* Kingma & Ba 2015 */
    c->adam_beta2 = 0.999;
    c->adam_eps = 1e-5;
    c->normalise_obs = 1;
    c->obs_clip = 10.0f;
    c->normalise_adv = 1;
    c->seed = 1;
}

void gs_ppo_config_pendulum(gs_ppo_config *c)
{
    gs_ppo_config_default(c);
    snprintf(c->env, sizeof c->env, "%s", "pendulum");
    c->n_envs = 16;
    c->n_steps = GS_PENDULUM_STEPS;
    c->hidden[0] = 64;
    c->hidden[1] = 64;
    c->activation = GS_ACT_TANH;
    c->init_log_std = 0.0f;
    c->gamma = 0.95;
    c->lr = 1e-3;
    c->lr_schedule = GS_LR_LINEAR;
    c->total_updates = 100;
    c->epochs = 10;
    c->minibatch = 320;
    c->target_kl = 0.0;
}

#define FIELD_CHECK(cond, ...)                          \
    do {                                                \
        if (!(cond)) {                                  \
            snprintf(err, errsz, __VA_ARGS__);          \
            return -1;                                  \
        }                                               \
    } while (0)

int gs_ppo_config_check(const gs_ppo_config *c, char *err, size_t errsz)
{
    FIELD_CHECK(c->n_envs >= 1 && c->n_envs <= 100000, "n_envs is %d, expected 1 to 100000", c->n_envs);
    FIELD_CHECK(c->n_steps >= 1 && c->n_steps <= 1000000, "n_steps is %d, expected 1 to 10^6", c->n_steps);
    FIELD_CHECK((double)c->n_envs * c->n_steps <= 1e8, "n_envs x n_steps is over 10^8 samples");
    FIELD_CHECK(c->n_hidden >= 0 && c->n_hidden < GS_MLP_MAX_LAYERS, "n_hidden is %d, expected 0 to %d",
                c->n_hidden, GS_MLP_MAX_LAYERS - 1);
    for (int i = 0; i < c->n_hidden; i++)
        FIELD_CHECK(c->hidden[i] >= 1 && c->hidden[i] <= 65536, "hidden width %d is %d, expected 1 to 65536",
                    i, c->hidden[i]);
    FIELD_CHECK((unsigned)c->activation <= GS_ACT_IDENTITY, "activation %d is unknown", (int)c->activation);
    FIELD_CHECK(c->gamma >= 0 && c->gamma <= 1, "gamma is %g, expected 0 to 1", c->gamma);
    FIELD_CHECK(c->lambda >= 0 && c->lambda <= 1, "lambda is %g, expected 0 to 1", c->lambda);
    FIELD_CHECK(c->clip > 0 && c->clip < 1, "clip is %g, expected in (0, 1)", c->clip);
    FIELD_CHECK(c->lr > 0 && c->lr < 1, "lr is %g, expected in (0, 1)", c->lr);
    FIELD_CHECK(c->lr_schedule == GS_LR_CONSTANT || c->lr_schedule == GS_LR_LINEAR,
                "lr_schedule %d is unknown", (int)c->lr_schedule);
    FIELD_CHECK(c->total_updates >= 1, "total_updates is %d, expected >= 1", c->total_updates);
    FIELD_CHECK(c->epochs >= 1 && c->epochs <= 1000, "epochs is %d, expected 1 to 1000", c->epochs);
    FIELD_CHECK(c->minibatch >= 1 && c->minibatch <= c->n_envs * c->n_steps,
                "minibatch is %d, expected 1 to n_envs x n_steps = %d", c->minibatch, c->n_envs * c->n_steps);
    FIELD_CHECK(c->adam_beta1 >= 0 && c->adam_beta1 < 1 && c->adam_beta2 >= 0 && c->adam_beta2 < 1 &&
                    c->adam_eps > 0, "Adam betas must be in [0, 1) and eps > 0");
    FIELD_CHECK(c->vf_coef >= 0 && c->ent_coef >= 0, "vf_coef and ent_coef must be >= 0");
    FIELD_CHECK(isfinite(c->init_log_std) && isfinite(c->max_grad_norm) && isfinite(c->target_kl) &&
                    isfinite(c->value_clip) && isfinite(c->obs_clip), "a setting is not finite");
    return 0;
}

double gs_ppo_lr(const gs_ppo_config *c, long u)
{
    if (c->lr_schedule == GS_LR_LINEAR) {
        double f = 1.0 - (double)u / c->total_updates;
        return c->lr * (f > 0.05 ? f : 0.05); /* floor: a resumed run past the end still moves */
    }
    return c->lr;
}

static void *alloc_floats(size_t n) { return aligned_alloc(64, (n * sizeof(float) + 63) / 64 * 64); }

gs_ppo *gs_ppo_create(const gs_ppo_config *cfg, gs_env **envs, int n_threads, char *err,
                      size_t errsz)
{
    return gs_ppo_create_share(cfg, envs, 0, cfg->n_envs, n_threads, err, errsz);
}

gs_ppo *gs_ppo_create_share(const gs_ppo_config *cfg, gs_env **envs, int first, int count, int n_threads,
                            char *err, size_t errsz)
{
    gs_ppo *p = NULL;
    int n = cfg->n_envs;
    if (gs_ppo_config_check(cfg, err, errsz)) goto fail_envs;
    if (first < 0 || count < 1 || first + count > n) {
        snprintf(err, errsz, "environments %d..%d are not a share of %d", first, first + count - 1, n);
        goto fail_envs;
    }
    for (int e = 0; e < count; e++) {
        if (!envs[e]) {
            snprintf(err, errsz, "environment %d could not be created", first + e);
            goto fail_envs;
        }
        if (envs[e]->obs_size != envs[0]->obs_size || envs[e]->action_size != envs[0]->action_size) {
            snprintf(err, errsz, "environment %d has other sizes than environment %d", first + e, first);
            goto fail_envs;
        }
    }
    p = calloc(1, sizeof *p);
    if (!p) goto oom_envs;
    p->cfg = *cfg;
    p->envs = calloc((size_t)n, sizeof *p->envs);
    if (!p->envs) goto oom_envs;
    memcpy(p->envs + first, envs, (size_t)count * sizeof *envs);
    p->env_first = first;
    p->env_count = count;
    int D = p->obs_size = envs[0]->obs_size, A = p->action_size = envs[0]->action_size;
    size_t S = (size_t)n * cfg->n_steps;

    gs_rng_seed(&p->rng, cfg->seed, 0);
    gs_rng init_rng;
    gs_rng_seed(&init_rng, cfg->seed, 1);
    if (gs_agent_init(&p->agent, D, A, cfg->hidden, cfg->n_hidden, cfg->activation,
                      cfg->init_log_std, &init_rng, err, errsz)) {
        gs_ppo_free(p);
        return NULL;
    }
    p->env_rng = calloc((size_t)n, sizeof *p->env_rng);
    p->env_stats = calloc((size_t)n, sizeof *p->env_stats);
    if (!p->env_rng || !p->env_stats || gs_normaliser_init(&p->norm, D, cfg->obs_clip)) goto oom;
    for (int e = 0; e < n; e++) {
        gs_rng_seed(&p->env_rng[e], cfg->seed, 1000 + (uint64_t)e);
        if (gs_normaliser_init(&p->env_stats[e], D, cfg->obs_clip)) goto oom;
    }
    p->max_batch = cfg->minibatch > n ? cfg->minibatch : n;
    p->obs_raw = alloc_floats((size_t)n * D);
    p->final_obs = alloc_floats((size_t)n * D);
    p->trunc_obs = alloc_floats(S * D);
    p->pair_obs = alloc_floats(2 * (size_t)D);
    p->obs = alloc_floats(S * D);
    p->act = alloc_floats(S * A);
    p->logp = alloc_floats(S);
    p->value = alloc_floats(S);
    p->reward = alloc_floats(S);
    p->status = calloc(S, 1);
    p->boot = alloc_floats(S);
    p->adv = alloc_floats(S);
    p->ret = alloc_floats(S);
    p->last_value = alloc_floats((size_t)n);
    p->ep_return = calloc((size_t)n, sizeof *p->ep_return);
    p->ep_sum = calloc((size_t)n, sizeof *p->ep_sum);
    p->ep_count = calloc((size_t)n, sizeof *p->ep_count);
    p->mb_obs = alloc_floats((size_t)p->max_batch * D);
    p->mb_act = alloc_floats((size_t)p->max_batch * A);
    p->mb_logp = alloc_floats((size_t)p->max_batch);
    p->mb_adv = alloc_floats((size_t)p->max_batch);
    p->mb_ret = alloc_floats((size_t)p->max_batch);
    p->mb_val = alloc_floats((size_t)p->max_batch);
    p->dmean = alloc_floats((size_t)p->max_batch * A);
    p->dvalue = alloc_floats((size_t)p->max_batch);
    p->perm = calloc(S, sizeof *p->perm);
    if (!p->obs_raw || !p->final_obs || !p->trunc_obs || !p->pair_obs || !p->obs || !p->act || !p->logp || !p->value || !p->reward ||
        !p->status || !p->boot || !p->adv || !p->ret || !p->last_value || !p->ep_return ||
        !p->ep_sum || !p->ep_count || !p->mb_obs || !p->mb_act || !p->mb_logp || !p->mb_adv ||
        !p->mb_ret || !p->mb_val || !p->dmean || !p->dvalue || !p->perm)
        goto oom;
    if (gs_mlp_cache_create(&p->pi_cache, &p->agent.pi_arch, p->max_batch) ||
        gs_mlp_cache_create(&p->v_cache, &p->agent.v_arch, p->max_batch) ||
        gs_mlp_packed_create(&p->pi_packed, &p->agent.pi_arch) || gs_mlp_packed_create(&p->v_packed, &p->agent.v_arch))
        goto oom;
    p->pool = gs_pool_create(n_threads);
    if (!p->pool) {
        snprintf(err, errsz, "cannot start %d threads", n_threads);
        gs_ppo_free(p);
        return NULL;
    }
    p->pi_cache.pool = p->v_cache.pool = p->pool;
    return p;

oom:
    snprintf(err, errsz, "out of memory for %d environments x %d steps", n, cfg->n_steps);
    gs_ppo_free(p);
    return NULL;
oom_envs:
    snprintf(err, errsz, "out of memory");
fail_envs:
    if (p) free(p->envs);
    free(p);
    for (int e = 0; e < count; e++)
        if (envs[e]) envs[e]->free(envs[e]);
    return NULL;
}

void gs_ppo_free(gs_ppo *p)
{
    if (!p) return;
    if (p->pool) gs_pool_free(p->pool);
    for (int e = 0; e < p->cfg.n_envs; e++) {
        if (p->envs && p->envs[e]) p->envs[e]->free(p->envs[e]);
        if (p->env_stats) gs_normaliser_free(&p->env_stats[e]);
    }
    free(p->envs);
    free(p->env_stats);
    free(p->env_rng);
    gs_normaliser_free(&p->norm);
    gs_agent_free(&p->agent);
    gs_mlp_cache_free(&p->pi_cache);
    gs_mlp_cache_free(&p->v_cache);
    gs_mlp_packed_free(&p->pi_packed);
    gs_mlp_packed_free(&p->v_packed);
    void *bufs[] = {p->obs_raw, p->final_obs, p->trunc_obs, p->pair_obs, p->obs,    p->act,    p->logp,   p->value,
                    p->reward,  p->status,    p->boot,   p->adv,    p->ret,    p->last_value,
                    p->ep_return, p->ep_sum,  p->ep_count, p->mb_obs, p->mb_act, p->mb_logp,
                    p->mb_adv,  p->mb_ret,    p->mb_val, p->dmean,  p->dvalue, p->perm};
    for (size_t i = 0; i < sizeof bufs / sizeof bufs[0]; i++) free(bufs[i]);
    free(p);
}

const gs_ppo_config *gs_ppo_settings(const gs_ppo *p) { return &p->cfg; }
int gs_ppo_obs_size(const gs_ppo *p) { return p->obs_size; }
int gs_ppo_action_size(const gs_ppo *p) { return p->action_size; }
long gs_ppo_updates_done(const gs_ppo *p) { return p->update; }
long gs_ppo_samples_done(const gs_ppo *p) { return p->samples; }
gs_agent *gs_ppo_agent(gs_ppo *p) { return &p->agent; }
gs_normaliser *gs_ppo_normaliser(gs_ppo *p) { return &p->norm; }

gs_env *gs_ppo_env(const gs_ppo *p, int e)
{
    return e >= 0 && e < p->cfg.n_envs && p->envs ? p->envs[e] : NULL;
}

double gs_ppo_clock(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}
