/* gym.c: the gait task for bindings: settings from task keys, N environments, reset and
 * step on a thread pool (include/gaitsim/gym.h). */
#include "task/gym_internal.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

const char *const gs_gym_reward_names[GS_GYM_NREWARD] = {"r_pos",   "r_vel", "r_end",   "r_com",
                                                         "r_track", "r_act", "r_stiff", "r_total"};

/* The keys of gs_train_keys that set up the task; the others configure training. */
static const char *const TASK_KEYS[] = {
    "task", "model", "reference", "objective", "weights", "stiffness_target", "stiffness_unit",
    "activation_scale", "stiffness_scale", "stiffness_tolerance", "stiffness_window", "friction",
    "episode_s", "substeps", "fall_height", "reference_obs", "terrain", "seed", NULL,
};

#define SEEDED_STREAM 0x5eedULL /* the stream of a reset given seed s: gs_rng_seed(s, this) */
#define ENV_STREAM 1000ULL      /* environment i's first stream: the trainer's (ppo.c) */

int gsi_gym_fail(gs_gym *g, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(g->error, sizeof g->error, fmt, ap);
    va_end(ap);
    return -1;
}

static int listed(const char *const *list, const char *key)
{
    for (int i = 0; list[i]; i++)
        if (!strcmp(list[i], key)) return 1;
    return 0;
}

/* The entries of the task keys into s (train_config.c's parser and defaults). */
static int resolve(const char *const *keys, const char *const *values, int nkeys, gs_train_settings *s, char *err,
                   size_t errsz)
{
    gs_train_conf *c = calloc(1, sizeof *c);
    if (!c) {
        snprintf(err, errsz, "out of memory");
        return -1;
    }
    int rc = 0;
    for (int k = 0; k < nkeys && !rc; k++) {
        if (!keys[k] || !values[k]) {
            snprintf(err, errsz, "task key %d: NULL key or value", k);
            rc = -1;
        } else if (listed(gs_train_keys, keys[k]) && !listed(TASK_KEYS, keys[k])) {
            snprintf(err, errsz, "%s is a training setting of gaitsim-train, not a task key (task keys: model, "
                     "reference, objective, weights, friction, terrain, episode_s, substeps, fall_height, "
                     "reference_obs, seed, ...; docs/python.md)", keys[k]);
            rc = -1;
        } else {
            char origin[64];
            snprintf(origin, sizeof origin, "task key %.40s", keys[k]);
            rc = gs_train_conf_set(c, keys[k], values[k], origin, err, errsz);
        }
    }
    if (!rc) rc = gs_train_resolve(c, s, err, errsz);
    if (!rc && strcmp(s->task, "gait")) {
        snprintf(err, errsz, "task key task: only the gait task has environments here, got \"%s\"", s->task);
        rc = -1;
    }
    free(c);
    return rc;
}

gs_gym *gs_gym_create(const char *const *keys, const char *const *values, int nkeys, int num_envs, int threads,
                      int autoreset, char *err, size_t errsz)
{
    if (nkeys < 0 || (nkeys > 0 && (!keys || !values))) {
        snprintf(err, errsz, "task keys: %d keys without arrays", nkeys);
        return NULL;
    }
    if (num_envs < 1 || num_envs > 100000) {
        snprintf(err, errsz, "num_envs must be from 1 to 100000, got %d", num_envs);
        return NULL;
    }
    if (threads < 1 || threads > 256) {
        snprintf(err, errsz, "threads must be from 1 to 256, got %d", threads);
        return NULL;
    }
    gs_gym *g = calloc(1, sizeof *g);
    if (!g) {
        snprintf(err, errsz, "out of memory");
        return NULL;
    }
    g->n = num_envs;
    g->autoreset = autoreset != 0;
    char why[1024];
    if (resolve(keys, values, nkeys, &g->s, err, errsz)) goto fail;
    g->model = gs_model_load(g->s.model, NULL, why, sizeof why);
    if (!g->model) {
        snprintf(err, errsz, "model %s: %s", g->s.model, why);
        goto fail;
    }
    g->ref = gs_reference_load(g->s.reference, g->model, why, sizeof why);
    if (!g->ref) {
        snprintf(err, errsz, "reference %s: %s", g->s.reference, why);
        goto fail;
    }
    g->slot = calloc((size_t)num_envs, sizeof *g->slot);
    if (!g->slot) {
        snprintf(err, errsz, "out of memory");
        goto fail;
    }
    for (int i = 0; i < num_envs; i++) {
        g->slot[i].env = gs_env_gait_create(g->model, g->ref, &g->s.gait, err, errsz);
        if (!g->slot[i].env) goto fail;
        gs_rng_seed(&g->slot[i].stream, g->s.ppo.seed, ENV_STREAM + (uint64_t)i);
    }
    int nthreads = threads < num_envs ? threads : num_envs;
    if (nthreads > 1 && !(g->pool = gs_pool_create(nthreads))) {
        snprintf(err, errsz, "cannot start %d threads", nthreads);
        goto fail;
    }
    return g;
fail:
    gs_gym_free(g);
    return NULL;
}

void gs_gym_free(gs_gym *g)
{
    if (!g) return;
    for (int i = 0; g->slot && i < g->n; i++)
        if (g->slot[i].env) g->slot[i].env->free(g->slot[i].env);
    free(g->slot);
    gs_pool_free(g->pool);
    gs_reference_free(g->ref);
    gs_model_free(g->model);
    free(g);
}

const char *gs_gym_error(const gs_gym *g) { return g ? g->error : "no environment (NULL)"; }
int gs_gym_num_envs(const gs_gym *g) { return g->n; }
int gs_gym_obs_size(const gs_gym *g) { return g->slot[0].env->obs_size; }
int gs_gym_action_size(const gs_gym *g) { return g->slot[0].env->action_size; }
int gs_gym_muscle_count(const gs_gym *g) { return g->model->nmuscle; }
double gs_gym_control_dt(const gs_gym *g) { return g->s.gait.substeps * g->s.gait.msk.sim.dt; }
double gs_gym_episode_s(const gs_gym *g) { return g->s.gait.episode_s; }

const char *gs_gym_setting(const gs_gym *g, const char *key)
{
    if (!strcmp(key, "model")) return g->s.model;
    if (!strcmp(key, "reference")) return g->s.reference;
    if (!strcmp(key, "objective")) return g->s.gait.objective.name;
    if (!strcmp(key, "terrain")) return g->s.gait.terrain;
    return NULL;
}

const char *gs_gym_obs_name(const gs_gym *g, int i, char *buf, size_t n)
{
    if (i < 0 || i >= gs_gym_obs_size(g)) return NULL;
    return gs_gait_obs_name(g->model, i, buf, n);
}

const char *gs_gym_action_name(const gs_gym *g, int i, char *buf, size_t n)
{
    if (i < 0 || i >= gs_gym_action_size(g)) return NULL;
    return gs_gait_action_name(g->model, i, buf, n);
}

/* ---- reset and step, one environment per pool job ---- */

typedef struct {
    gs_gym *g;
    const uint64_t *seeds;
    const unsigned char *mask;
    const float *actions;
    float *obs, *rewards;
    unsigned char *terminated, *truncated;
    double *components;
    int32_t *fall;
} batch;

static void reset_slot(gs_gym *g, int i, const uint64_t *seed, float *obs)
{
    gs_gym_slot *s = &g->slot[i];
    uint64_t episode_seed;
    if (seed) {
        episode_seed = *seed;
        gs_rng_seed(&s->stream, *seed, SEEDED_STREAM);
    } else {
        episode_seed = gs_rng_u64(&s->stream);
    }
    s->env->reset(s->env, episode_seed, obs);
    s->started = 1;
    s->done = 0;
}

static void reset_one(void *ctx, int i)
{
    const batch *b = ctx;
    if (b->mask && !b->mask[i]) return;
    reset_slot(b->g, i, b->seeds ? &b->seeds[i] : NULL, b->obs + (size_t)i * gs_gym_obs_size(b->g));
}

static void step_one(void *ctx, int i)
{
    const batch *b = ctx;
    gs_gym *g = b->g;
    gs_gym_slot *s = &g->slot[i];
    float *obs = b->obs + (size_t)i * s->env->obs_size;
    gs_gait_reward r;
    gs_fall_cause cause = GS_FALL_NONE;
    gs_step_status st = GS_STEP_CONTINUE;
    if (s->done) { /* autoreset (gs_gym_step refused it otherwise) */
        reset_slot(g, i, NULL, obs);
        memset(&r, 0, sizeof r);
        b->rewards[i] = 0;
    } else {
        st = s->env->step(s->env, b->actions + (size_t)i * s->env->action_size, obs, &b->rewards[i]);
        gs_gait_last_step(s->env, &r, &cause);
        s->done = st != GS_STEP_CONTINUE;
    }
    b->terminated[i] = st == GS_STEP_TERMINATED;
    b->truncated[i] = st == GS_STEP_TRUNCATED;
    if (b->fall) b->fall[i] = (int32_t)cause;
    if (b->components) {
        double *c = b->components + (size_t)i * GS_GYM_NREWARD;
        const double v[GS_GYM_NREWARD] = {r.r_pos, r.r_vel, r.r_end, r.r_com, r.r_track, r.r_act, r.r_stiff, r.r_total};
        memcpy(c, v, sizeof v);
    }
}

static void run(gs_gym *g, void (*fn)(void *, int), batch *b)
{
    if (g->pool) gs_pool_run(g->pool, g->n, fn, b);
    else
        for (int i = 0; i < g->n; i++) fn(b, i);
}

int gs_gym_reset(gs_gym *g, const uint64_t *seeds, const unsigned char *mask, float *obs)
{
    if (!g) return -1;
    if (!obs) return gsi_gym_fail(g, "reset: obs is NULL");
    batch b = {.g = g, .seeds = seeds, .mask = mask, .obs = obs};
    run(g, reset_one, &b);
    g->error[0] = 0;
    return 0;
}

int gs_gym_step(gs_gym *g, const float *actions, float *obs, float *rewards, unsigned char *terminated,
                unsigned char *truncated, double *components, int32_t *fall)
{
    if (!g) return -1;
    if (!actions || !obs || !rewards || !terminated || !truncated)
        return gsi_gym_fail(g, "step: actions, obs, rewards, terminated and truncated are required (NULL given)");
    for (int i = 0; i < g->n; i++) {
        if (!g->slot[i].started)
            return gsi_gym_fail(g, "step: environment %d was never reset: call reset first", i);
        if (g->slot[i].done && !g->autoreset)
            return gsi_gym_fail(g, "step: the episode of environment %d has ended (terminated or truncated): "
                               "call reset before stepping again", i);
    }
    batch b = {.g = g, .actions = actions, .obs = obs, .rewards = rewards, .terminated = terminated,
               .truncated = truncated, .components = components, .fall = fall};
    run(g, step_one, &b);
    g->error[0] = 0;
    return 0;
}
