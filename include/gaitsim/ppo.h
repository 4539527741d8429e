/* gaitsim/ppo.h: proximal policy optimisation over N environments stepped in parallel.
 *
 * One update = a rollout of n_steps control steps in each of n_envs environments (every
 * environment starts a fresh episode at the start of an update, as in the paper: 200
 * environments x 200 steps = 40,000 samples), GAE advantages, then `epochs` passes of
 * shuffled minibatches over the clipped-surrogate loss (Schulman et al. 2017,
 * arXiv:1707.06347, eq. 7 and 9), stopped early when the approximate KL divergence to the
 * rollout policy exceeds 1.5 target_kl.
 *
 * Determinism: environment e draws its reset seeds and action noise only from its own
 * stream env_rng[e]; the networks run in the calling thread with a fixed summation order;
 * observation statistics gathered per environment are merged in environment order. So the
 * same configuration and seed give bitwise identical parameters for any thread count.
 *
 * Over several processes (gs_train with an MPI job, docs/cluster.md) each process steps a
 * block of the environments (gs_ppo_create_share) with gs_ppo_collect, and one process,
 * holding every share (gs_ppo_share_pack/_unpack), finishes the rollout and learns
 * (gs_ppo_finish_rollout, gs_ppo_improve); its state then reaches the others
 * (gs_ppo_state_pack/_unpack). The networks give each row of a batch the bits they give
 * it in the whole batch (gs_mlp_forward_rows), and the bootstrap values are computed with
 * the batches of one process, so the result is the same for any split. */
#ifndef GAITSIM_PPO_H
#define GAITSIM_PPO_H

#include <stddef.h>
#include <stdint.h>

#include "gaitsim/env.h"
#include "gaitsim/policy.h"
#include "gaitsim/rng.h"
#include "gaitsim/threadpool.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum { GS_LR_CONSTANT = 0, GS_LR_LINEAR = 1 } gs_lr_schedule;

typedef struct {
    char env[32];            /* task name: "pendulum" */
    int n_envs;              /* parallel environments */
    int n_steps;             /* control steps per environment per update */
    int n_hidden;            /* hidden layers (policy and value alike) */
    int hidden[GS_MLP_MAX_LAYERS - 1]; /* their widths */
    gs_activation activation;          /* hidden activation */
    float init_log_std;      /* initial log standard deviation of every action */
    double gamma;            /* discount per control step */
    double lambda;           /* GAE lambda */
    double clip;             /* ratio clip epsilon */
    double value_clip;       /* value-change clip (PPO2 style); <= 0: plain squared error */
    double vf_coef;          /* value-loss weight */
    double ent_coef;         /* entropy-bonus weight */
    double lr;               /* Adam step size at update 0 */
    gs_lr_schedule lr_schedule;
    int total_updates;       /* updates of the whole run (the linear schedule reaches 0 there) */
    int epochs;              /* passes over the rollout per update */
    int minibatch;           /* samples per gradient step */
    double max_grad_norm;    /* global-norm clip; <= 0: none */
    double target_kl;        /* early-stop bound; <= 0: none */
    double adam_beta1, adam_beta2, adam_eps;
    int normalise_obs;       /* 1: running mean/std normalisation of observations */
    float obs_clip;          /* clip of normalised observations */
    int normalise_adv;       /* 1: advantages standardised per minibatch */
    uint64_t seed;
} gs_ppo_config;

/* The paper's scale: 200 envs x 200 steps, 512-256 ELU, 4 epochs of 4,000-sample batches. */
void gs_ppo_config_default(gs_ppo_config *c);
/* Settings for the built-in pendulum (learns in about 10^5 steps). */
void gs_ppo_config_pendulum(gs_ppo_config *c);
/* 0, or -1 with a message naming the bad field. */
int gs_ppo_config_check(const gs_ppo_config *c, char *err, size_t errsz);

typedef struct {
    long update;            /* updates done after this one */
    long samples;           /* environment steps done after this one */
    int episodes;           /* episodes finished in this rollout */
    double mean_return;     /* their mean undiscounted return (NaN when none) */
    double policy_loss, value_loss, entropy, approx_kl, clip_frac; /* means over minibatches */
    double grad_norm;       /* mean global norm before clipping */
    int minibatches;        /* gradient steps taken (fewer after a KL stop) */
    double lr;              /* step size used */
    double rollout_s, learn_s; /* wall time (s) */
    /* learn_s by stage: network forward passes, backward passes, gradient clip + Adam;
     * the rest (gathers, loss terms, shuffles) is learn_s minus these */
    double forward_s, backward_s, optim_s;
} gs_ppo_stats;

/* Monotonic wall clock in seconds. */
double gs_ppo_clock(void);

/* A PPO trainer: its environments, networks, rollout buffers and learning scratch
 * (opaque; src/learn/ppo_internal.h). */
typedef struct gs_ppo gs_ppo;

/* Creates a trainer over n_envs environments (which it then owns, also on failure).
 * Returns NULL with a message when the configuration does not fit the environments. */
gs_ppo *gs_ppo_create(const gs_ppo_config *cfg, gs_env **envs, int n_threads, char *err,
                      size_t errsz);
/* The same for a process that steps only environments [first, first + count) of
 * cfg->n_envs, given as envs[0..count). */
gs_ppo *gs_ppo_create_share(const gs_ppo_config *cfg, gs_env **envs, int first, int count, int n_threads,
                            char *err, size_t errsz);
void gs_ppo_free(gs_ppo *p);

/* The trainer's settings, sizes, counters, networks and environments. */
const gs_ppo_config *gs_ppo_settings(const gs_ppo *p);
int gs_ppo_obs_size(const gs_ppo *p);       /* floats per observation */
int gs_ppo_action_size(const gs_ppo *p);    /* floats per action */
long gs_ppo_updates_done(const gs_ppo *p);  /* updates done */
long gs_ppo_samples_done(const gs_ppo *p);  /* environment steps done */
gs_agent *gs_ppo_agent(gs_ppo *p);          /* the networks and their Adam moments */
gs_normaliser *gs_ppo_normaliser(gs_ppo *p); /* the observation statistics the networks use */
/* Environment e of settings->n_envs; NULL outside this process's share. */
gs_env *gs_ppo_env(const gs_ppo *p, int e);
/* One rollout and one learning phase. Returns 0, or -1 on NaN parameters. */
int gs_ppo_update(gs_ppo *p, gs_ppo_stats *st);
/* Step size at update u under the configured schedule. */
double gs_ppo_lr(const gs_ppo_config *c, long u);

/* The stages of gs_ppo_update: rollout = collect + finish_rollout; improve = GAE, the
 * learning phase and the counters (-1 on NaN parameters). */
void gs_ppo_collect(gs_ppo *p);
void gs_ppo_finish_rollout(gs_ppo *p, gs_ppo_stats *st);
int gs_ppo_improve(gs_ppo *p, gs_ppo_stats *st);

/* A share's samples after gs_ppo_collect, as bytes: at most gs_ppo_share_cap bytes; unpack
 * (into the process that learns) returns 0, or -1 when n is not what the share's
 * truncations make it. */
size_t gs_ppo_share_cap(const gs_ppo *p, int first, int count);
size_t gs_ppo_share_pack(const gs_ppo *p, unsigned char *buf);
int gs_ppo_share_unpack(gs_ppo *p, int first, int count, const unsigned char *buf, size_t n);
/* The learner's state as bytes: the parameters, the observation statistics and the
 * counters, and with full also the Adam moments and every random stream (what a
 * checkpoint holds). */
size_t gs_ppo_state_size(const gs_ppo *p, int full);
void gs_ppo_state_pack(const gs_ppo *p, int full, unsigned char *buf);
void gs_ppo_state_unpack(gs_ppo *p, int full, const unsigned char *buf);

/* Internals, exposed for the tests. */
void gs_ppo_rollout(gs_ppo *p, gs_ppo_stats *st);
void gs_ppo_gae(gs_ppo *p);
void gs_ppo_learn(gs_ppo *p, gs_ppo_stats *st);

typedef struct {
    int n;                   /* rows */
    const float *obs;        /* (n x obs) normalised */
    const float *act;        /* (n x action) */
    const float *logp_old;   /* (n) */
    const float *adv;        /* (n) advantages, already standardised if wanted */
    const float *ret;        /* (n) value targets */
    const float *value_old;  /* (n) values when sampled (for the value clip) */
} gs_ppo_batch;

typedef struct {
    double loss, policy_loss, value_loss, entropy, approx_kl, clip_frac;
    double forward_s, backward_s; /* wall time of the network passes */
} gs_ppo_loss_terms;

/* The loss L = policy_loss + vf_coef value_loss - ent_coef entropy of one minibatch:
 *   policy_loss = -mean_i min(r_i A_i, clip(r_i, 1 - eps, 1 + eps) A_i), r_i = exp(logp - logp_old)
 *   value_loss  = mean_i 0.5 max((V_i - R_i)^2, (V_old + clip(V_i - V_old, +-value_clip) - R_i)^2)
 * (the max only when value_clip > 0). Adds dL/dparams into a->grads; dmean (n x action) and
 * dvalue (n) are scratch. Caches must hold n rows. */
void gs_ppo_loss(gs_agent *a, const gs_ppo_config *cfg, gs_mlp_cache *pi_cache,
                 gs_mlp_cache *v_cache, const gs_ppo_batch *b, float *dmean, float *dvalue,
                 gs_ppo_loss_terms *out);

#ifdef __cplusplus
}
#endif

#endif
