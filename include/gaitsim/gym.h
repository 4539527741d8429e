/* gaitsim/gym.h: the gait task for language bindings (python/, docs/python.md).
 *
 * A gs_gym is one task (a model and its reference, loaded once and shared read-only) and
 * N environments of it, stepped together in one call on a thread pool: N = 1 is a single
 * environment. Every array is a flat row-major block of a fixed C type that the caller
 * owns (a NumPy array's buffer, say); nothing here keeps or copies the caller's pointers.
 *
 * The task is gaitsim-train's (task_gait.h), set up from the same `key = value` task keys
 * (train.h, docs/training.md): observation, action, reward, episode length, reference
 * state initialisation and fall are the C task's own, not a re-implementation.
 *
 * Seeds: environment i starts with the seed stream the trainer gives its environment i
 * (gs_rng_seed(seed key, 1000 + i)); a reset without a seed starts an episode with the
 * next seed of that stream, and a reset with seed s starts it with s and restarts the
 * stream from s alone, so an environment reset with s runs the same episodes wherever it
 * sits in a set.
 *
 * Errors: constructors return NULL and write the reason into err; the other functions
 * return -1 and keep the reason on the handle (gs_gym_error). Nothing aborts or prints. */
#ifndef GAITSIM_GYM_H
#define GAITSIM_GYM_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct gs_gym gs_gym;

/* Reward components per environment and step, gs_gait_reward's order. */
enum { GS_GYM_NREWARD = 8 };
extern const char *const gs_gym_reward_names[GS_GYM_NREWARD]; /* "r_pos" ... "r_total" */

/* The task of the nkeys task keys keys[k] = values[k] (gaitsim-train's: model, reference,
 * objective, weights, friction, terrain, episode_s, substeps, fall_height, reference_obs,
 * seed, ...; training keys such as lr are refused) with num_envs environments stepped on
 * threads threads (1: the caller's thread alone). autoreset 1: an environment whose
 * episode ended is reset by the next gs_gym_step, which ignores its action and returns its
 * first observation with reward 0 and no flags (Gymnasium's "next step" autoreset of
 * vector environments); 0: stepping it again before a reset is an error. */
gs_gym *gs_gym_create(const char *const *keys, const char *const *values, int nkeys, int num_envs, int threads,
                      int autoreset, char *err, size_t errsz);
void gs_gym_free(gs_gym *g);

/* The reason of the last failed call on g ("" when none). */
const char *gs_gym_error(const gs_gym *g);

int gs_gym_num_envs(const gs_gym *g);
int gs_gym_obs_size(const gs_gym *g);       /* floats per observation */
int gs_gym_action_size(const gs_gym *g);    /* floats per action: excitations, then PD offsets */
int gs_gym_muscle_count(const gs_gym *g);   /* the excitations among them (clipped to [0, 1]) */
double gs_gym_control_dt(const gs_gym *g);  /* s per step */
double gs_gym_episode_s(const gs_gym *g);   /* time limit (s) */
/* Resolved settings: "model", "reference", "objective" (preset name or "custom"), "terrain";
 * NULL for another key. */
const char *gs_gym_setting(const gs_gym *g, const char *key);
/* Names of observation entry i and action entry i, into buf. */
const char *gs_gym_obs_name(const gs_gym *g, int i, char *buf, size_t n);
const char *gs_gym_action_name(const gs_gym *g, int i, char *buf, size_t n);

/* Starts an episode in every environment i with mask[i] != 0 (mask NULL: all) by the
 * task's reference state initialisation, with seed seeds[i] (seeds NULL: the next seed of
 * its stream), and writes its first observation into row i of obs (num_envs x obs_size;
 * rows of the others untouched). Returns 0, or -1. */
int gs_gym_reset(gs_gym *g, const uint64_t *seeds, const unsigned char *mask, float *obs);

/* One control step of every environment, on the pool: actions (num_envs x action_size)
 * in; obs (num_envs x obs_size), rewards, terminated, truncated (num_envs each),
 * components (num_envs x GS_GYM_NREWARD; NULL: not wanted) and fall (num_envs, a
 * gs_fall_cause; NULL: not wanted) out. terminated: a fall; truncated: the time limit.
 * Returns 0, or -1 (an environment never reset, or stepped after its end without
 * autoreset) with nothing stepped. */
int gs_gym_step(gs_gym *g, const float *actions, float *obs, float *rewards, unsigned char *terminated,
                unsigned char *truncated, double *components, int32_t *fall);

/* A side view of environment i (ground axes x forward, y up; the camera follows the
 * pelvis): bodies as sticks (right side red, left blue), contact spheres, the ground.
 * rgb: height x width x 3 bytes. Returns 0, or -1 (sizes from 16 to 4096). */
int gs_gym_render(gs_gym *g, int i, int width, int height, unsigned char *rgb);

/* ---- a controller from a checkpoint ---- */

typedef struct gs_gym_policy gs_gym_policy;

/* The policy of a gaitsim checkpoint (gs_checkpoint_load_policy: any task). NULL with the
 * reason in err. */
gs_gym_policy *gs_gym_policy_load(const char *path, char *err, size_t errsz);
void gs_gym_policy_free(gs_gym_policy *p);
const char *gs_gym_policy_error(const gs_gym_policy *p);
int gs_gym_policy_obs_size(const gs_gym_policy *p);
int gs_gym_policy_action_size(const gs_gym_policy *p);

/* The actions of n observations (n x obs_size, raw: the checkpoint's normaliser is
 * applied) into action (n x action_size). task NULL: the policy mean; task given (of the
 * policy's sizes): the deterministic action gaitsim-eval runs on that task, the mean
 * excitation of the clipped Gaussian (gs_gait_expected_action). One thread at a time per
 * policy. Returns 0, or -1. */
int gs_gym_policy_act(gs_gym_policy *p, const gs_gym *task, const float *obs, int n, float *action);

#ifdef __cplusplus
}
#endif

#endif
