/* train_internal.h: a training run's state, shared by train_run.c (the run in its folder)
 * and train_job.c (its exchanges between the ranks of a job). */
#ifndef GAITSIM_TRAIN_INTERNAL_H
#define GAITSIM_TRAIN_INTERNAL_H

#include "gaitsim/train.h"
#include "learn/ppo_internal.h"

#include <limits.h>

struct gs_train {
    gs_train_settings s;
    char ckpt[PATH_MAX], csv[PATH_MAX], config[PATH_MAX];
    char kept[PATH_MAX];    /* the folder of the kept checkpoints (keep_checkpoints) */
    gs_model *model;        /* gait only */
    gs_reference *ref;      /* gait only */
    gs_ppo *ppo;
    int csv_fd;             /* progress.csv, O_APPEND (rank 0) */
    long ckpt_update;       /* update the checkpoint on disk holds, -1 none */
    double wall_s;          /* wall time of the updates of this session (s) */
    long wall_updates;      /* their count */

    gs_dist *dist;          /* the job; NULL: this process alone */
    int rank, ranks;
    const volatile sig_atomic_t *stop_flag; /* set by a signal to ask for a stop, or NULL */
    int stopping;           /* 1: the job stops after the update just made */
    gs_gait_stats *env_gait;/* (n_envs) each environment's gait stats of the update (gait only) */
    unsigned char **share;  /* (ranks) rank 0: the shares received; other ranks: [0] its own */
    size_t *share_cap, *share_len; /* (ranks) */
    unsigned char *state;   /* what rank 0 sends at the start and after an update */
};

/* Rank r's block of the environments: its first, and how many. */
int gsi_train_share_first(const gs_train *t, int r);
int gsi_train_share_count(const gs_train *t, int r);

/* The buffers of the exchanges (once t->ppo exists); 0, or -1 out of memory. */
int gsi_train_job_alloc(gs_train *t, char *err, size_t errsz);
void gsi_train_job_free(gs_train *t);
/* After gs_ppo_collect: the gait stats of this rank's environments into t->env_gait, and
 * every rank's share to rank 0, which unpacks them; a stop asked on any rank sets
 * t->stopping on rank 0. */
int gsi_train_job_gather(gs_train *t, char *err, size_t errsz);
/* A control word and rank 0's state (full: as a checkpoint holds it, at the start; else
 * what changes in an update) to every rank; the others unpack it. */
enum { GS_TRAIN_GO = 0, GS_TRAIN_STOP = 1, GS_TRAIN_FAILED = 2 };
int gsi_train_job_bcast(gs_train *t, int full, int *control, char *err, size_t errsz);

#endif
