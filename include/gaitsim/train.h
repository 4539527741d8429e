/* gaitsim/train.h: a training run of gaitsim-train, as a library (docs/training.md).
 *
 * Settings come from `key = value` entries (a config file, then command-line flags, the
 * last entry of a key winning), resolved in a fixed order: the task, the objective preset,
 * then every other key (so `weights` after `objective` in any order refines the preset).
 * A run lives in one folder:
 *   config.txt      the resolved settings as `key = value` lines (written atomically), which
 *                   --resume reads back to rebuild the same task
 *   checkpoint.bin  the PPO state (gaitsim/checkpoint.h), every K updates and at the end
 *   progress.csv    one row per update (GS_TRAIN_CSV_HEADER), each row one write(2): a kill
 *                   loses at most the row being written; a resume drops the rows after the
 *                   checkpoint, so no update appears twice. */
#ifndef GAITSIM_TRAIN_H
#define GAITSIM_TRAIN_H

#include <signal.h>
#include <stddef.h>

#include "gaitsim/dist.h"
#include "gaitsim/ppo.h"
#include "gaitsim/task_gait.h"

#ifdef __cplusplus
extern "C" {
#endif

#define GS_TRAIN_VALUE 1024     /* longest value (paths included) + 1 */
#define GS_TRAIN_ORIGIN 1100    /* "file:line" or "--flag" */
#define GS_TRAIN_MAX_ENTRIES 64

typedef struct {
    char key[32];
    char value[GS_TRAIN_VALUE];
    char origin[GS_TRAIN_ORIGIN]; /* where it was given, for error messages */
} gs_train_entry;

typedef struct {
    int n;
    gs_train_entry e[GS_TRAIN_MAX_ENTRIES]; /* one per key: setting a key again replaces it */
} gs_train_conf;

/* Sets key (one of gs_train_keys) to value. 0, or -1 with "origin: unknown key ...". */
int gs_train_conf_set(gs_train_conf *c, const char *key, const char *value, const char *origin, char *err,
                      size_t errsz);
/* The value of key, or NULL. */
const char *gs_train_conf_get(const gs_train_conf *c, const char *key);
/* Adds the entries of a config file: `key = value` per line, blank lines and lines starting
 * with # ignored, surrounding spaces trimmed. Errors name the file and the line. */
int gs_train_conf_read(gs_train_conf *c, const char *path, char *err, size_t errsz);
/* The known keys, NULL-terminated. */
extern const char *const gs_train_keys[];

typedef struct {
    char task[32];                     /* "gait" or "pendulum" */
    char model[GS_TRAIN_VALUE];        /* .osim file (gait) */
    char reference[GS_TRAIN_VALUE];    /* .mot file (gait); default data/walk_<model name>.mot */
    char init[GS_TRAIN_VALUE];         /* checkpoint to fine-tune from, "" for none */
    gs_gait_config gait;               /* objective, episode, substeps, fall height, terrain */
    gs_ppo_config ppo;                 /* networks and PPO (a resumed run takes the checkpoint's) */
    int threads;                       /* threads stepping environments, per rank (results do not depend on it) */
    int checkpoint_every;              /* updates between checkpoints */
    int keep_checkpoints;              /* 1: each checkpoint also kept as checkpoints/update_N.bin */
} gs_train_settings;

/* Settings from entries: defaults of the task, then the entries. Errors name the entry's
 * origin and what was expected. */
int gs_train_resolve(const gs_train_conf *c, gs_train_settings *s, char *err, size_t errsz);
/* The settings as `key = value` lines that gs_train_conf_read + gs_train_resolve read back
 * to the same settings; written to a temporary file, fsynced and renamed over path. */
int gs_train_write_config(const gs_train_settings *s, const char *path, char *err, size_t errsz);

/* Figures of one update. Reward components are means over the update's control steps. */
typedef struct {
    gs_ppo_stats ppo;
    double samples_per_s;        /* samples of this update / its wall time (rollout + learn) */
    double mean_episode_length;  /* control steps per episode: samples / (episodes ended + episodes cut by the rollout's end) */
    gs_gait_reward mean;         /* gait only (NaN otherwise) */
    double mean_sq_activation;   /* mean over steps of sum_i a_i^2 (gait only) */
    long episodes_ended, falls;  /* in this update (falls: gait only) */
    double eta_s;                /* remaining updates x mean wall time per update so far (s) */
} gs_train_progress;

#define GS_TRAIN_CSV_HEADER                                                                          \
    "update,samples,samples_per_s,mean_episode_length,r_track,r_pos,r_vel,r_end,r_com,r_act,r_stiff," \
    "r_total,mean_sq_activation,episodes,falls,mean_return,policy_loss,value_loss,entropy,approx_kl," \
    "clip_frac,grad_norm,lr,minibatches,rollout_s,learn_s\n"

typedef struct gs_train gs_train;

/* A fresh run in run_dir (created if missing; refused when it already holds a checkpoint),
 * or, with resume, the run in run_dir continued from its checkpoint with the settings s
 * (normally resolved from run_dir/config.txt; the PPO configuration except total_updates
 * comes from the checkpoint). With s->init set on a fresh run, the parameters and the
 * observation normaliser of that checkpoint are loaded (see docs/training.md). NULL with a
 * message on failure. */
gs_train *gs_train_open(const gs_train_settings *s, const char *run_dir, int resume, char *err, size_t errsz);
/* The same run as one rank of the job d (docs/cluster.md; gs_train_open is d = NULL):
 * every rank steps its block of the environments, rank 0 alone reads and writes run_dir,
 * learns, and sends the new parameters to the others. s must be the same on every rank.
 * The result does not depend on the number of ranks. When rank 0 fails (here or in
 * gs_train_update), the others fail with it and an empty message: rank 0's says why. */
gs_train *gs_train_open_job(const gs_train_settings *s, const char *run_dir, int resume, gs_dist *d, char *err,
                            size_t errsz);
/* One update; rank 0 appends its progress row and writes a checkpoint when due (every K
 * updates and at the last); the others' progress holds only the counters. Returns 0, or
 * -1 with a message (non-finite parameters, I/O, a rank that does not answer). */
int gs_train_update(gs_train *t, gs_train_progress *out, char *err, size_t errsz);
/* A flag that a signal handler sets to ask for a stop. Each update reads it (rank 0 last
 * of all, as it sends the parameters); a request on any rank stops every rank after the
 * same update, which gs_train_stopping then tells. */
void gs_train_watch_stop(gs_train *t, const volatile sig_atomic_t *flag);
int gs_train_stopping(const gs_train *t);
/* 1 when the run has done its total updates. */
int gs_train_done(const gs_train *t);
/* Writes the checkpoint now (no-op when it is already up to date, and on ranks but 0). */
int gs_train_checkpoint(gs_train *t, char *err, size_t errsz);
gs_ppo *gs_train_ppo(gs_train *t);
const gs_train_settings *gs_train_settings_of(const gs_train *t);
const gs_model *gs_train_model(const gs_train *t);         /* NULL for the pendulum */
const gs_reference *gs_train_reference(const gs_train *t); /* NULL for the pendulum */
void gs_train_close(gs_train *t);

#ifdef __cplusplus
}
#endif

#endif
