/* gaitsim/env.h: the interface between the PPO trainer and a task.
 *
 * An environment is one instance of a task (one simulated subject). The trainer owns
 * batched arrays and hands each environment pointers to its own rows; an environment
 * reads its action row and writes its observation row, reward and flags, and nothing else,
 * so environments can be stepped in parallel with no locks. All randomness of a reset
 * comes from the seed argument, so a run does not depend on which thread stepped what. */
#ifndef GAITSIM_ENV_H
#define GAITSIM_ENV_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef enum {
    GS_STEP_CONTINUE = 0,   /* episode goes on */
    GS_STEP_TERMINATED = 1, /* the task ended (fall, goal): no value after this state */
    GS_STEP_TRUNCATED = 2   /* time limit: the state had a future, bootstrap from its value */
} gs_step_status;

typedef struct gs_env gs_env;
struct gs_env {
    const char *name;  /* task name, stored in checkpoints ("pendulum") */
    int obs_size;      /* floats per observation */
    int action_size;   /* floats per action */
    void *data;        /* the task's own state */
    /* Starts an episode; writes the first observation (obs_size). */
    void (*reset)(gs_env *env, uint64_t seed, float *obs);
    /* Applies action (action_size, unbounded: the task clips what it must), advances one
     * control step, writes the next observation and the reward. */
    gs_step_status (*step)(gs_env *env, const float *action, float *obs, float *reward);
    void (*free)(gs_env *env);
};

/* Pendulum swing-up with the dynamics, reward and limits of Gym's Pendulum-v1 (Brockman
 * et al., "OpenAI Gym", arXiv:1606.01540, 2016): torque in [-2, 2] N m, 200 steps of
 * 0.05 s, observation (cos th, sin th, thdot), reward -(th^2 + 0.1 thdot^2 + 0.001 u^2).
 * Returns NULL when out of memory. */
gs_env *gs_env_pendulum_create(void);

/* Pendulum state, exposed so tests can drive a known controller. */
typedef struct {
    double th;    /* angle from upright (rad) */
    double thdot; /* angular velocity (rad/s) */
    int t;        /* steps taken in this episode */
} gs_pendulum_state;

#define GS_PENDULUM_STEPS 200     /* time limit (steps) */
#define GS_PENDULUM_MAX_TORQUE 2.0 /* N m */

#ifdef __cplusplus
}
#endif

#endif
