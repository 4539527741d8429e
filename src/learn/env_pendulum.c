/* env_pendulum.c: the built-in sanity task, a torque-limited pendulum swing-up.
 *
 * Gym Pendulum-v1 (see gaitsim/env.h): g = 10 m/s^2, m = 1 kg, l = 1 m, dt = 0.05 s,
 * semi-implicit Euler
 *     thdot' = clip(thdot + (3 g / (2 l) sin th + 3 / (m l^2) u) dt, -8, 8)
 *     th'    = th + thdot' dt
 * with th measured from upright, and the cost on the state before the step. */
#include "gaitsim/env.h"
#include "gaitsim/rng.h"

#include <math.h>
#include <stdlib.h>

enum { PENDULUM_OBS = 3, PENDULUM_ACT = 1 };

static const double G = 10.0, M = 1.0, L = 1.0, DT = 0.05, MAX_SPEED = 8.0;

static void observe(const gs_pendulum_state *s, float *obs)
{
    obs[0] = (float)cos(s->th);
    obs[1] = (float)sin(s->th);
    obs[2] = (float)s->thdot;
}

static void pendulum_reset(gs_env *env, uint64_t seed, float *obs)
{
    gs_pendulum_state *s = env->data;
    gs_rng r;
    gs_rng_seed(&r, seed, 0);
    s->th = M_PI * (2.0 * gs_rng_uniform(&r) - 1.0);
    s->thdot = 2.0 * gs_rng_uniform(&r) - 1.0;
    s->t = 0;
    observe(s, obs);
}

static double angle_normalize(double x) { return fmod(fmod(x + M_PI, 2 * M_PI) + 2 * M_PI, 2 * M_PI) - M_PI; }

static gs_step_status pendulum_step(gs_env *env, const float *action, float *obs, float *reward)
{
    gs_pendulum_state *s = env->data;
    double u = action[0];
    if (!(u >= -GS_PENDULUM_MAX_TORQUE)) u = -GS_PENDULUM_MAX_TORQUE; /* also NaN */
    if (u > GS_PENDULUM_MAX_TORQUE) u = GS_PENDULUM_MAX_TORQUE;
    double th = angle_normalize(s->th);
    *reward = (float)-(th * th + 0.1 * s->thdot * s->thdot + 0.001 * u * u);
    double thdot = s->thdot + (3.0 * G / (2.0 * L) * sin(s->th) + 3.0 / (M * L * L) * u) * DT;
    if (thdot > MAX_SPEED) thdot = MAX_SPEED;
    if (thdot < -MAX_SPEED) thdot = -MAX_SPEED;
    s->th += thdot * DT;
    s->thdot = thdot;
    s->t++;
    observe(s, obs);
    return s->t >= GS_PENDULUM_STEPS ? GS_STEP_TRUNCATED : GS_STEP_CONTINUE;
}

static void pendulum_free(gs_env *env)
{
    if (!env) return;
    free(env->data);
    free(env);
}

gs_env *gs_env_pendulum_create(void)
{
    gs_env *env = calloc(1, sizeof *env);
    gs_pendulum_state *s = calloc(1, sizeof *s);
    if (!env || !s) {
        free(env);
        free(s);
        return NULL;
    }
    env->name = "pendulum";
    env->obs_size = PENDULUM_OBS;
    env->action_size = PENDULUM_ACT;
    env->data = s;
    env->reset = pendulum_reset;
    env->step = pendulum_step;
    env->free = pendulum_free;
    return env;
}
