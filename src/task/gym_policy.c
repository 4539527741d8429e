/* gym_policy.c: a checkpoint's controller for bindings (include/gaitsim/gym.h). */
#include "gaitsim/checkpoint.h"
#include "task/gym_internal.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

struct gs_gym_policy {
    gs_policy_checkpoint ck;
    gs_mlp_cache cache;   /* rows observations at a time */
    float *scratch;       /* (rows x obs_size) the normalised observations */
    int rows;             /* 0: none yet */
    char error[1024];
};

gs_gym_policy *gs_gym_policy_load(const char *path, char *err, size_t errsz)
{
    if (!path) {
        snprintf(err, errsz, "policy: no checkpoint path (NULL)");
        return NULL;
    }
    gs_gym_policy *p = calloc(1, sizeof *p);
    if (!p) {
        snprintf(err, errsz, "out of memory");
        return NULL;
    }
    if (gs_checkpoint_load_policy(path, NULL, 0, 0, &p->ck, err, errsz)) {
        free(p);
        return NULL;
    }
    return p;
}

void gs_gym_policy_free(gs_gym_policy *p)
{
    if (!p) return;
    gs_mlp_cache_free(&p->cache);
    free(p->scratch);
    gs_policy_checkpoint_free(&p->ck);
    free(p);
}

const char *gs_gym_policy_error(const gs_gym_policy *p) { return p ? p->error : "no policy (NULL)"; }
int gs_gym_policy_obs_size(const gs_gym_policy *p) { return p->ck.obs_size; }
int gs_gym_policy_action_size(const gs_gym_policy *p) { return p->ck.action_size; }

static int fail(gs_gym_policy *p, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static int fail(gs_gym_policy *p, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(p->error, sizeof p->error, fmt, ap);
    va_end(ap);
    return -1;
}

/* Room for n rows in the cache and the scratch. */
static int reserve(gs_gym_policy *p, int n)
{
    if (n <= p->rows) return 0;
    gs_mlp_cache_free(&p->cache);
    free(p->scratch);
    p->rows = 0;
    p->scratch = malloc((size_t)n * (size_t)p->ck.obs_size * sizeof *p->scratch);
    if (!p->scratch || gs_mlp_cache_create(&p->cache, &p->ck.arch, n)) return -1;
    p->rows = n;
    return 0;
}

int gs_gym_policy_act(gs_gym_policy *p, const gs_gym *task, const float *obs, int n, float *action)
{
    if (!p) return -1;
    if (!obs || !action || n < 1) return fail(p, "act: needs observations and room for actions (n >= 1, got %d)", n);
    if (task && (gs_gym_obs_size(task) != p->ck.obs_size || gs_gym_action_size(task) != p->ck.action_size))
        return fail(p, "act: the controller has observation %d, action %d; the task on %s has observation %d, "
                    "action %d (reference_obs = %d)", p->ck.obs_size, p->ck.action_size, task->model->name,
                    gs_gym_obs_size(task), gs_gym_action_size(task), task->s.gait.reference_obs);
    if (reserve(p, n)) return fail(p, "act: out of memory for %d rows", n);
    gs_policy_checkpoint_act(&p->ck, &p->cache, obs, n, p->scratch, action);
    if (task)
        for (int i = 0; i < n; i++)
            gs_gait_expected_action(task->model, p->ck.log_std, action + (size_t)i * p->ck.action_size);
    p->error[0] = 0;
    return 0;
}
