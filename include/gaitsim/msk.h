/* gaitsim/msk.h: the musculoskeletal simulation, one per environment: the skeleton on
 * ODE (gs_sim), the muscle states integrated by CVODE (gs_muscles) and the stable-PD
 * coordinate actuators (the arms of fullbody92), coupled once per physics step:
 *
 *   1. muscle-tendon lengths L_k from the ODE body poses at t_k (and the coordinates, for
 *      moving and conditional path points);
 *   2. CVODE brings every muscle from t_k-1 to t_k along the lengths the skeleton went
 *      through, L_k-1 + (L_k - L_k-1) (s - t_k-1) / dt, so that the muscles' input is
 *      continuous from step to step (an extrapolated L + V dt, with V from the ODE
 *      velocities, jumps at every step: CVODE then took twice the internal steps);
 *   3. the tendon force F of each muscle at t_k, from its state and L_k, pulls along its
 *      path over the coming step: at each segment between
 *      points on different bodies, F u on the first body and -F u on the second (u the
 *      unit vector from the first point to the second), which is the generalised force
 *      -F dL/dq (with the share of moving path points, which slide in their body, given
 *      to their coordinates as generalised forces);
 *   4. each actuated coordinate gets its stable-PD torque (Tan, Liu & Turk 2011, "Stable
 *      proportional-derivative controllers", IEEE CG&A 31(4):34-44) with the coordinate's
 *      own inertia as the mass matrix (its diagonal entry), velocity target 0, bounded by
 *      the actuator's optimal force times its control bounds;
 *   5. ODE steps.
 * Failures (a non-finite or exploding skeleton, a CVODE failure) end the run: the status
 * stays non-zero until the next reset. */
#ifndef GAITSIM_MSK_H
#define GAITSIM_MSK_H

#include "gaitsim/kinematics.h"
#include "gaitsim/muscle.h"
#include "gaitsim/sim.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    gs_sim_options sim;
    gs_muscle_options muscle;   /* gs_muscle_options_default, but rtol 1e-5 (see msk.c) */
    double pd_kp;         /* stable-PD stiffness (N m/rad); 300 */
    double pd_kd;         /* stable-PD damping (N m s/rad); 20 */
    int init_equilibrium; /* 0: fibers at optimal length, zero velocity (the paper); 1: static equilibrium */
} gs_msk_options;

typedef enum {
    GS_MSK_OK = 0,
    GS_MSK_SKELETON_NONFINITE = 1, /* gs_sim reported NaN/Inf */
    GS_MSK_SKELETON_EXPLODED = 2,  /* gs_sim reported a body too fast */
    GS_MSK_MUSCLE_FAILED = 3       /* CVODE failed on the muscle states */
} gs_msk_status;

typedef struct gs_msk gs_msk;

void gs_msk_options_default(gs_msk_options *o);

/* Model m must outlive the simulation; terrain t is copied; o may be NULL. */
gs_msk *gs_msk_create(const gs_model *m, const gs_terrain *t, const gs_msk_options *o, char *err, size_t errsz);
void gs_msk_free(gs_msk *s);

/* Skeleton at q, qdot (ncoord each; NULL: model defaults); muscles at optimal fiber length
 * (or equilibrium, per the options) with `activation` (nmuscle; NULL: each muscle's
 * default); excitations set equal to the activations; PD targets at the current
 * coordinates. Returns the status. */
gs_msk_status gs_msk_reset(gs_msk *s, const double *q, const double *qdot, const double *activation);

/* Excitations (nmuscle, clipped to [0, 1]) and PD position targets (one per actuator,
 * in model->actuators order, rad) held until changed. */
void gs_msk_set_excitation(gs_msk *s, const double *u);
void gs_msk_set_pd_targets(gs_msk *s, const double *target);

/* One physics step (the sim's dt). */
gs_msk_status gs_msk_step(gs_msk *s);
gs_msk_status gs_msk_status_now(const gs_msk *s);
const char *gs_msk_status_text(gs_msk_status st);

gs_sim *gs_msk_sim(gs_msk *s);
gs_muscles *gs_msk_muscles(gs_msk *s);
const gs_model *gs_msk_model(const gs_msk *s);

/* State at the start of the last step (after reset: the reset state): coordinates and
 * speeds (ncoord), muscle-tendon lengths and their mean speed over the step before
 * (nmuscle), tendon forces applied over the last step (nmuscle). */
const double *gs_msk_q(const gs_msk *s);
const double *gs_msk_qdot(const gs_msk *s);
const double *gs_msk_mtu_length(const gs_msk *s);
const double *gs_msk_mtu_speed(const gs_msk *s);
const double *gs_msk_tendon_force(const gs_msk *s);
const double *gs_msk_pd_torque(const gs_msk *s); /* per actuator (N m), last step */

/* Wall time spent in each stage since creation (s), for benchmarks: path geometry
 * (lengths and speeds), muscle integration, force application (muscles and PD) and the
 * physics step; and the steps taken. */
typedef struct {
    double geometry, muscles, forces, physics;
    long steps;
} gs_msk_timing;
gs_msk_timing gs_msk_get_timing(const gs_msk *s);

/* Geometry of the current state (gs_kin with poses, lengths), for stiffness and rewards. */
gs_kin *gs_msk_kin(gs_msk *s);

/* Joint stiffness K (N m/rad) about coordinates coords[0..n) at the current skeleton and
 * muscle states (gs_joint_stiffness_at: the paper's Methods). Returns 0, or -1 (K NaN). */
int gs_msk_joint_stiffness(gs_msk *s, const int *coords, int n, double *K);

#ifdef __cplusplus
}
#endif

#endif
