/* gaitsim/sim.h: rigid-body simulation of a gs_model on ODE 0.16, one instance per
 * environment (its own dWorld, dSpace and contact dJointGroup), built from the constant
 * model and safe to run side by side in threads (each thread's ODE data is allocated on
 * first use, as ODE 0.16 requires: dInitODE2 once, dAllocateODEDataForThread per thread).
 *
 * World layout (docs/simulation.md has the details):
 *   - bodies joined by joints without a free coordinate (welds, locked coordinates) are
 *     merged into one ODE body carrying their combined mass; no fixed joints;
 *   - the root joint with 6 coordinates is a free body; with 1 rotation + 2 translations
 *     (planar models) a body kept in the z = 0 plane by a Plane2D joint;
 *   - 1 rotational coordinate: a hinge about the rotation axis at the reset pose;
 *     translations coupled to it by splines (the Gait2392 knee) are held at their value
 *     at that pose;
 *   - 2 or 3 rotational coordinates: a ball joint plus an angular motor in user mode whose
 *     axes are the dual basis of the joint's rotation axes, so that stops act on each
 *     coordinate exactly, for orthogonal axes or not (2 coordinates: the third rotation
 *     is held at its constant value by the motor);
 *   - coordinate ranges are joint stops.
 * Contact: the model's contact spheres, and a few spheres along every other body, are
 * collided analytically with the terrain's height function.
 *
 * Use: create, reset(q, qdot), then per step: add forces, step, read state and contacts. */
#ifndef GAITSIM_SIM_H
#define GAITSIM_SIM_H

#include "gaitsim/kinematics.h"
#include "gaitsim/model.h"
#include "gaitsim/terrain.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    double dt;                /* fixed time step (s); 1e-3 */
    int solver_iterations;    /* dWorldQuickStep's Gauss-Seidel sweeps per step; 5. 0: dWorldStep
                               * (direct LCP) always (docs/simulation.md: cost and accuracy) */
    int direct_max_bodies;    /* worlds of at most this many moving ODE bodies use dWorldStep,
                               * exact and no dearer there; 2 */
    double warm_start;        /* iterative solver: fraction of last step's joint forces it
                               * starts from (0: none); 0.85 */
    double sor_w;             /* iterative solver: over-relaxation (dWorldSetQuickStepW); 1.3 */
    double contact_stiffness; /* normal spring per contact (N/m); 1e6 */
    double contact_damping;   /* normal damper per contact (N s/m); 5e3 */
    double joint_erp;         /* joint error reduction per step; 0.2 */
    double joint_cfm;         /* joint constraint force mixing; 1e-10 */
    double stop_erp, stop_cfm;/* joint stops; 0.2 and 1e-8 */
    int joint_stops;          /* 1: coordinate ranges are joint stops */
    int fix_pelvis;           /* 1: the root body is held where reset puts it */
    int segment_contacts;     /* 1: bodies without contact spheres get collision spheres */
    double max_speed;         /* any body faster (m/s) counts as an explosion; 50 */
    double max_angular_speed; /* rad/s; 500 */
} gs_sim_options;

typedef enum {
    GS_SIM_OK = 0,
    GS_SIM_NONFINITE = 1,  /* a position, velocity or applied force is NaN or infinite */
    GS_SIM_EXPLODED = 2    /* a body exceeds max_speed or max_angular_speed */
} gs_sim_status;

enum { GS_FOOT_R = 0, GS_FOOT_L = 1, GS_FOOT_COUNT = 2 };

typedef struct {
    double force[3]; /* ground reaction force on the foot, world frame (N) */
    double cop[3];   /* centre of pressure on the ground (m); the foot's last value when unloaded */
    double normal;   /* sum of the normal contact forces (N) */
    int ncontact;    /* spheres of this foot touching the ground */
} gs_foot_contact;

typedef struct gs_sim gs_sim;

void gs_sim_options_default(gs_sim_options *o);

/* Builds the world of model m (which must outlive the sim) on terrain t (copied).
 * o may be NULL. The bodies start at the model's default pose. Returns NULL and writes
 * the reason into err when the model has a joint this layout cannot represent. */
gs_sim *gs_sim_create(const gs_model *m, const gs_terrain *t, const gs_sim_options *o,
                      char *err, size_t errsz);
void gs_sim_free(gs_sim *s);

/* Places every body at coordinates q with speeds qdot (ncoord each, NULL: the model's
 * defaults), time 0, contacts cleared; does not rebuild the world. Locked coordinates
 * keep their default values. Returns the status (GS_SIM_NONFINITE for non-finite input). */
gs_sim_status gs_sim_reset(gs_sim *s, const double *q, const double *qdot);

/* External loads, accumulated until the next step. World frame, N and N m. */
void gs_sim_add_force(gs_sim *s, int body, const double force[3], const double point[3]);
void gs_sim_add_torque(gs_sim *s, int body, const double torque[3]);
/* A generalised force on coordinate c (N m for rotations, N for translations), applied
 * as equal and opposite loads on the joint's child and parent bodies, so that its power
 * is tau * qdot_c and the other coordinates of the joint feel none of it. */
void gs_sim_add_coord_force(gs_sim *s, int c, double tau);

/* One fixed time step: contacts, loads, ODE step, checks. A sim whose status is not
 * GS_SIM_OK stays so (and does not step) until the next reset. */
gs_sim_status gs_sim_step(gs_sim *s);
gs_sim_status gs_sim_status_now(const gs_sim *s);
double gs_sim_time(const gs_sim *s); /* s since the reset */

/* Coordinates (rad, m) and speeds (rad/s, m/s), ncoord each, read from the ODE bodies
 * with the forward kinematics' conventions; either may be NULL. */
void gs_sim_state(gs_sim *s, double *q, double *qdot);

/* Pose of model body b in ground (OpenSim's body frame, not ODE's mass-centre frame),
 * and the velocity (m/s) of a world point moving with it. */
void gs_sim_body_pose(const gs_sim *s, int b, gs_pose *pose);
void gs_sim_point_velocity(const gs_sim *s, int b, const double point[3], double v[3]);

/* Contacts of the last step. */
const gs_foot_contact *gs_sim_foot(const gs_sim *s, int foot);
int gs_sim_non_foot_contacts(const gs_sim *s); /* model bodies other than feet touching the ground */
int gs_sim_body_touches(const gs_sim *s, int b);  /* 1 when body b's geometry touched */

/* Replaces the terrain (copied), e.g. a new friction per episode; takes effect at the
 * next step. Ground height h(x, z) of the current terrain (m). */
void gs_sim_set_terrain(gs_sim *s, const gs_terrain *t);
double gs_sim_ground_height(const gs_sim *s, double x, double z);

/* Kinetic plus gravitational potential energy of all bodies (J), zero height at y = 0. */
double gs_sim_energy(const gs_sim *s);

/* How joint j was built: "free", "planar", "hinge", "ball", "merged", "fixed", "path" (one
 * coordinate driving several rotation axes, as a walker knee), "coupled" (posed by a
 * CoordinateCouplerConstraint inside its parent's body). */
const char *gs_sim_joint_kind(const gs_sim *s, int j);

/* The constraint solver this sim steps with: "dWorldStep" or "dWorldQuickStep". */
const char *gs_sim_solver(const gs_sim *s);

#ifdef __cplusplus
}
#endif

#endif
