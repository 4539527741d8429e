/* gaitsim/task_gait.h: the gait imitation task of Koo, Hwangbo & Koo, Sci Rep 2023 (Methods: "Reinforcement
 * learning of the standard gait controller", "Fine-tuning ... for different objectives")
 * as a gs_env for the PPO trainer, and the one definition of a fall that training and
 * evaluation share.
 *
 * Control at 100 Hz over the 1 ms physics (substeps configurable).
 *
 * Observation (72 values for fullbody92), in this order:
 *   pelvis orientation: the root joint's rotational coordinates (3; rad)
 *   pelvis angular velocity, then linear velocity of the pelvis origin, in the pelvis frame (3 + 3)
 *   pelvis height above the ground under it (1; m)
 *   every other free coordinate (25; rad) and its speed (25; rad/s)
 *   ground reaction force of each foot, right then left, in the pelvis frame (2 x 3; N / body weight)
 *   centre of pressure of each foot relative to the pelvis origin, in the pelvis frame (2 x 3; m)
 * Planar models have fewer: pelvis_tilt (1), angular 1 + linear 2, height, joints, and the
 * sagittal (x, y) parts of GRF and COP.
 * With reference_obs set (not in the paper), the reference's clock and target follow:
 *   sin and cos of 2 pi x the reference phase (2; phase = reference time / period, looped)
 *   the reference mass centre minus the model's, in ground axes: forward x, and lateral z
 *   in 3D (1 or 2; m)
 * Without them the reward depends on two things the controller cannot observe (the clock
 * of the looping reference and the forward position it has reached), so a small error of
 * cadence or speed accumulates over a long walk unseen (docs/task.md, "Long walks").
 *
 * Action (100 for fullbody92): one excitation per muscle (clipped to [0, 1]), then one
 * position offset per coordinate actuator (rad): the PD target is the reference angle plus
 * this offset, velocity target 0.
 *
 * Reward r_total = w_track r_track + w_A r_A + w_S r_S with (the paper's constants)
 *   r_track = 0.65 r_pos + 0.1 r_vel + 0.15 r_end + 0.1 r_com
 *   r_pos = exp(-0.4 sum_j dq_j^2), r_vel = exp(-0.000625 sum_j dqdot_j^2) over the joint
 *           coordinates (the free coordinates outside the root joint),
 *   r_end = exp(-1.25 sum_e |dp_e|^2) over head, hands and feet (model.h end-effectors),
 *           each expressed relative to the pelvis origin, in ground axes (so a walk that
 *           drifts or turns is not punished twice: r_com sees the drift),
 *   r_com = exp(-0.5 |dp_com|^2), the mass centre in ground against the looping reference;
 *   r_A = exp(-sum_i a_i^2) over the muscle activations;
 *   r_S = exp(-sum_k (S_target,k - S_k)^2) over hip flexion, knee and ankle of both legs,
 *         S the joint stiffness (gs_msk_joint_stiffness) in the configured unit;
 *   both with optional scales (gs_objective) that give them a gradient on a given model.
 *
 * Episodes start by reference state initialisation at a random phase of the cycle; the
 * controller's first action sets both the excitations and the activations; fibers start
 * at optimal length with zero velocity. The walk starts at x = 0 (the reference's forward
 * translation is shifted to match). Episodes end at a fall (terminated) or after
 * episode_s (truncated). */
#ifndef GAITSIM_TASK_GAIT_H
#define GAITSIM_TASK_GAIT_H

#include <stdint.h>

#include "gaitsim/env.h"
#include "gaitsim/msk.h"
#include "gaitsim/reference.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum { GS_STIFFNESS_NM_PER_DEG = 0, GS_STIFFNESS_NM_PER_RAD = 1 } gs_stiffness_unit;

typedef struct {
    char name[32];               /* preset name or "custom" */
    double w_track, w_act, w_stiff;
    double stiff_target[3];      /* hip flexion, knee, ankle, in `unit` */
    gs_stiffness_unit unit;
    /* Scales of r_A and r_S (1 in the paper; docs/task.md, "Learnable forms of r_A and r_S"):
     * r_A = exp(-sum_i a_i^2 / act_scale),
     * r_S = exp(-sum_k ((S_target,k - stiff_scale_k S_k) / stiff_tolerance)^2), with S_k the
     * stiffness now (stiff_window 0, the paper) or its exponential moving average over
     * stiff_window seconds of the episode (the gait cycle's mean rather than its swings). */
    double act_scale;
    double stiff_scale[3];       /* hip flexion, knee, ankle */
    double stiff_tolerance;
    double stiff_window;         /* s; 0: instantaneous */
    double mu_lo, mu_hi;         /* friction per episode, uniform in [mu_lo, mu_hi] */
} gs_objective;

/* Presets of the paper's Table 3: "standard", "ACT", "STIF0".."STIF3", "ACT-random".
 * Returns 0, or -1 for an unknown name. Stiffness targets are in N m/deg (see docs). */
int gs_objective_preset(gs_objective *o, const char *name);

typedef struct {
    gs_objective objective;
    double episode_s;        /* episode length in training (s); 2 */
    int substeps;            /* physics steps per control step; 10 (100 Hz at 1 ms) */
    double fall_height;      /* pelvis height above ground below which the model fell (m); 0.6 */
    int reference_obs;       /* 1: the observation ends with the reference inputs (above); 0 */
    char terrain[64];        /* terrain spec (gs_terrain_parse); "flat" uses the objective's friction */
    gs_msk_options msk;
} gs_gait_config;

void gs_gait_config_default(gs_gait_config *c);

typedef enum {
    GS_FALL_NONE = 0,
    GS_FALL_PELVIS_LOW = 1,     /* pelvis below fall_height */
    GS_FALL_BODY_CONTACT = 2,   /* a body other than the feet touched the ground */
    GS_FALL_UNSTABLE = 3        /* the simulation went non-finite, exploded, or CVODE failed */
} gs_fall_cause;

const char *gs_fall_cause_name(gs_fall_cause c);

/* The shared fall test on a simulation's current state. */
gs_fall_cause gs_gait_fall(gs_msk *s, double fall_height);

/* Reward components of one control step. */
typedef struct {
    double r_pos, r_vel, r_end, r_com, r_track, r_act, r_stiff, r_total;
} gs_gait_reward;

/* Running sums of the reward components over the steps taken since the last take. */
typedef struct {
    gs_gait_reward sum;
    double sum_sq_activation;   /* sum over steps of sum_i a_i^2 */
    long steps;
    long episodes, falls;
    double episode_steps;       /* sum of lengths of the episodes that ended */
} gs_gait_stats;

/* The task on model m (outlives it) tracking reference r (outlives it). Returns NULL and
 * writes the reason into err on failure. */
gs_env *gs_env_gait_create(const gs_model *m, const gs_reference *r, const gs_gait_config *c,
                           char *err, size_t errsz);

/* Sizes the task would have on m: the paper's observation, and the entries the reference
 * inputs add to it (reference_obs). */
int gs_gait_obs_size(const gs_model *m);
int gs_gait_reference_obs_size(const gs_model *m);
int gs_gait_action_size(const gs_model *m);
/* The deterministic action of a Gaussian controller (mean mu, log standard deviation
 * log_std per entry) on this task, in place: each excitation becomes the mean of what the
 * trained, stochastic controller delivers, E[clip(mu + sigma z, 0, 1)] with z ~ N(0, 1),
 *   mu (Phi(b) - Phi(a)) + sigma (phi(a) - phi(b)) + 1 - Phi(b),  a = -mu / sigma, b = (1 - mu) / sigma,
 * and the arm targets (not clipped) stay mu. clip(mu) alone is a different controller when
 * sigma is large: with sigma 0.3 an excitation whose mean is 0 delivers 0.12 in training
 * (docs/task.md, "Long walks"). */
void gs_gait_expected_action(const gs_model *m, const float *log_std, float *action);

/* Name of observation entry i / action entry i (for docs and tests); writes into buf.
 * Entries past the paper's observation are the reference inputs. */
const char *gs_gait_obs_name(const gs_model *m, int i, char *buf, size_t n);
const char *gs_gait_action_name(const gs_model *m, int i, char *buf, size_t n);

/* Adds this env's stats since the last call into *into and clears its own. */
void gs_gait_take_stats(gs_env *env, gs_gait_stats *into);
/* into += s, field by field. */
void gs_gait_stats_add(gs_gait_stats *into, const gs_gait_stats *s);

/* Streams this env's state over LCM (gaitsim/stream.h) as environment `id`, once per
 * control step when due, with episode start and fall/end events; NULL stops it. The
 * stream must be published from one thread at a time: the trainer steps one env in one
 * thread at a time, and publishes its own messages only between rollouts. */
struct gs_stream;
void gs_gait_set_stream(gs_env *env, struct gs_stream *lcm, int id);

/* Reward components and fall cause of the env's last step (zeros and GS_FALL_NONE after a
 * reset, before the first step). */
void gs_gait_last_step(gs_env *env, gs_gait_reward *r, gs_fall_cause *fall);

/* The env's simulation (for evaluation and tests). */
gs_msk *gs_gait_msk(gs_env *env);

/* Reset to reference time t_ref with a given friction (evaluation and tests use this
 * instead of a random phase); writes the observation. */
void gs_gait_reset_at(gs_env *env, double t_ref, double mu, float *obs);

/* Observation of the env's current state (obs_size floats), as a step would write it. */
void gs_gait_observe(gs_env *env, float *obs);

/* Reward components at the env's current state against the reference at its current time. */
void gs_gait_reward_now(gs_env *env, gs_gait_reward *out);

/* Joint stiffness used by r_S of the last step, hip/knee/ankle right then left, in the
 * objective's unit. */
void gs_gait_last_stiffness(gs_env *env, double out[6]);

#ifdef __cplusplus
}
#endif

#endif
