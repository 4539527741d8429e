/* ppo_internal.h: a gs_ppo trainer's state (include/gaitsim/ppo.h), shared by ppo.c,
 * ppo_rollout.c, ppo_update.c, ppo_share.c, checkpoint.c and the training run
 * (src/train/); the white-box tests read it too. Not a public header. */
#ifndef GS_SRC_PPO_INTERNAL_H
#define GS_SRC_PPO_INTERNAL_H

#include "gaitsim/ppo.h"

struct gs_ppo {
    gs_ppo_config cfg;
    int obs_size, action_size;
    gs_env **envs;           /* (n_envs), owned; NULL outside this process's share */
    int env_first, env_count;/* the share this process steps: environments [first, first + count) */
    gs_pool *pool;
    gs_agent agent;
    gs_normaliser norm;      /* observation statistics used by the networks */
    gs_normaliser *env_stats;/* (n_envs) gathered during one rollout */
    gs_rng rng;              /* trainer stream: minibatch shuffles */
    gs_rng *env_rng;         /* (n_envs) one stream per environment */
    long update;             /* updates done */
    long samples;            /* environment steps done */

    /* Rollout, sample i = t * n_envs + e; S = n_steps * n_envs. */
    float *obs_raw;          /* (n_envs x obs) current raw observations */
    float *final_obs;        /* (n_envs x obs) scratch: the final observations of one step's truncations */
    float *trunc_obs;        /* (S x obs) raw observation that ended truncated sample i, at row i */
    float *pair_obs;         /* (2 x obs) scratch of gs_mlp_forward_rows */
    float *obs;              /* (S x obs) normalised observations given to the networks */
    float *act;              /* (S x action) sampled actions */
    float *logp;             /* (S) their log-probability when sampled */
    float *value;            /* (S) V(obs) when sampled */
    float *reward;           /* (S) */
    uint8_t *status;         /* (S) gs_step_status of the step */
    float *boot;             /* (S) V(final obs) when truncated, else 0 */
    float *adv, *ret;        /* (S) GAE advantages and value targets */
    float *last_value;       /* (n_envs) V of the state after the last step */
    double *ep_return;       /* (n_envs) return of the running episode */
    double *ep_sum;          /* (n_envs) sum of returns of finished episodes this rollout */
    int *ep_count;           /* (n_envs) episodes finished this rollout */

    /* Learning scratch. */
    int max_batch;           /* rows of the caches: max(minibatch, n_envs) */
    gs_mlp_cache pi_cache, v_cache;
    gs_mlp_packed pi_packed, v_packed; /* the networks' weights packed at a rollout's start */
    float *mb_obs, *mb_act, *mb_logp, *mb_adv, *mb_ret, *mb_val; /* minibatch gathers */
    float *dmean;            /* (max_batch x action) */
    float *dvalue;           /* (max_batch) */
    int *perm;               /* (S) sample order */
};

#endif
