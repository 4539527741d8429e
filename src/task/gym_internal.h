/* gym_internal.h: a gs_gym's state, shared by gym.c (task, reset, step), gym_render.c
 * and gym_policy.c (include/gaitsim/gym.h). */
#ifndef GAITSIM_GYM_INTERNAL_H
#define GAITSIM_GYM_INTERNAL_H

#include "gaitsim/gym.h"
#include "gaitsim/rng.h"
#include "gaitsim/task_gait.h"
#include "gaitsim/threadpool.h"
#include "gaitsim/train.h"

typedef struct {
    gs_env *env;     /* the C task (task_gait.h) */
    gs_rng stream;   /* seeds of the resets given none */
    int started;     /* reset at least once */
    int done;        /* its last step ended the episode */
} gs_gym_slot;

struct gs_gym {
    gs_train_settings s;   /* the resolved task keys (s.gait: the task; s.ppo.seed: the seed key) */
    gs_model *model;       /* shared by the environments, read-only */
    gs_reference *ref;     /* idem */
    int n;                 /* environments */
    int autoreset;         /* 1: Gymnasium's next-step autoreset */
    gs_gym_slot *slot;     /* (n) */
    gs_pool *pool;         /* NULL: the caller's thread alone */
    char error[2048];      /* the last failure's reason */
};

/* Writes the reason of a failure on g; returns -1. */
int gsi_gym_fail(gs_gym *g, const char *fmt, ...) __attribute__((format(printf, 2, 3)));

#endif
