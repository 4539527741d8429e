/* gaitsim/checkpoint.h: one file that resumes a PPO run exactly.
 *
 * Layout (little-endian; docs/learning.md lists every field):
 *   header, 32 bytes: magic "GSPPOCKP", u32 version, u32 header size (32),
 *                     u64 payload size, u32 CRC-32 of the payload, u32 CRC-32 of bytes 0..27
 *   payload: configuration, architecture, counters, RNG states, normaliser statistics,
 *            parameters, Adam moments.
 * Written to a temporary file in the same folder, fsynced, renamed over the old file and
 * the folder fsynced: a crash at any moment leaves the old or the new checkpoint. */
#ifndef GAITSIM_CHECKPOINT_H
#define GAITSIM_CHECKPOINT_H

#include <stddef.h>
#include <stdint.h>

#include "gaitsim/ppo.h"

#ifdef __cplusplus
extern "C" {
#endif

#define GS_CHECKPOINT_VERSION 1
#define GS_CHECKPOINT_HEADER 32

/* CRC-32 (IEEE 802.3, reflected polynomial 0xEDB88320), crc = 0 to start. */
uint32_t gs_crc32(uint32_t crc, const void *data, size_t n);

/* 0, or -1 with a message naming the file and the failing step. */
int gs_checkpoint_save(const gs_ppo *p, const char *path, char *err, size_t errsz);
/* The training configuration stored in a checkpoint, to create a matching trainer. */
int gs_checkpoint_read_config(const char *path, gs_ppo_config *cfg, char *err, size_t errsz);
/* Restores parameters, Adam moments, normaliser, counters and RNG states into p (whose
 * configuration stays; create p from gs_checkpoint_read_config to resume exactly). A file that is not a checkpoint, truncated, corrupted
 * (checksum), of another version, or of another architecture or task is refused with a
 * message that says which, and p is left unchanged. */
int gs_checkpoint_load(gs_ppo *p, const char *path, char *err, size_t errsz);

/* ---- evaluation: the policy alone ---- */

/* What a controller needs to act, read from a checkpoint without creating a trainer:
 * the policy MLP (mean), its log standard deviation and the observation normaliser,
 * frozen at the statistics the training had reached. */
typedef struct {
    char task[32];          /* task name the checkpoint was trained on ("gait") */
    int obs_size;           /* floats per observation */
    int action_size;        /* floats per action */
    long update, samples;   /* training progress when saved */
    gs_mlp_arch arch;       /* obs -> hidden... -> action mean */
    float *params;          /* (gs_mlp_param_count(&arch)) owned */
    gs_mlp mlp;             /* views into params, no gradients */
    float *log_std;         /* (action_size) owned */
    gs_normaliser norm;     /* obs_size statistics, frozen */
} gs_policy_checkpoint;

/* Reads the policy of the checkpoint at path into *out. expect_task (NULL: any),
 * expect_obs and expect_action (<= 0: any) say what the caller will run it on. A file that
 * is not a checkpoint, truncated, corrupted (checksum, fields that do not add up), of
 * another version, of another task or architecture is refused with a message that says
 * which; *out is then zeroed. Returns 0 or -1. */
int gs_checkpoint_load_policy(const char *path, const char *expect_task, int expect_obs,
                              int expect_action, gs_policy_checkpoint *out, char *err, size_t errsz);
void gs_policy_checkpoint_free(gs_policy_checkpoint *p);

/* Deterministic action of n observations (n x obs_size, raw): the policy mean of the
 * normalised observation, into action (n x action_size). cache holds n rows of arch
 * (gs_mlp_cache_create); scratch holds n x obs_size floats. */
void gs_policy_checkpoint_act(const gs_policy_checkpoint *p, gs_mlp_cache *cache,
                              const float *obs, int n, float *scratch, float *action);

#ifdef __cplusplus
}
#endif

#endif
