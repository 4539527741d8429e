/* sim_internal.h: the data of one simulation instance, shared by the sim_*.c stages
 * (build and reset, readout, contact, step). Not a public header. */
#ifndef GS_SRC_SIM_INTERNAL_H
#define GS_SRC_SIM_INTERNAL_H

#include "gaitsim/sim.h"

#include <ode/ode.h>
#include <setjmp.h>
#include <stdint.h>

#define SIM_RAND_SEED 0x9e3779b9u /* the quickstep shuffle's generator after a reset */

typedef enum {
    SIM_MERGED,  /* no free coordinate: the child's mass is part of the parent's ODE body */
    SIM_FIXED,   /* a root without free coordinates (or --fix-pelvis): kinematic body */
    SIM_FREE,    /* root with 3 rotations and 3 translations */
    SIM_PLANAR,  /* root with 1 rotation about world z and 2 translations in the xy plane */
    SIM_HINGE,   /* 1 rotational coordinate */
    SIM_BALL,    /* 2 or 3 rotational coordinates: ball joint + user-mode angular motor */
    SIM_PATH,    /* 1 rotational coordinate driving several axes (sim_path.c): a hinge about
                    the instantaneous screw axis, re-aimed every step, and the child's
                    subtree projected onto the joint's path after the step */
    SIM_COUPLED  /* only coupler-dependent coordinates: the child rides in its parent's ODE
                    body (mass lumped at the default pose), posed by the coupler (sim_path.c) */
} sim_joint_kind;

typedef struct {
    sim_joint_kind kind;
    int child_group, parent_group; /* ODE bodies (index into groups); parent -1: ground */
    dJointID joint;                /* hinge, ball or plane2d (NULL otherwise) */
    dJointID motor;                /* ball: the angular motor */
    int slot_coord[6];             /* unlocked coordinate driving each transform axis, or -1 */
    int rot_slot;                  /* hinge and planar: the driven rotation slot */
    double hinge_theta0;           /* hinge: slot angle at the reset pose (rad) */
    double A_fix[9], B_fix[9];     /* hinge, planar: R_FM = A_fix R(a_i, theta_i) B_fix */
    double axis_F[3];              /* hinge, planar: A_fix a_i, the driven axis in F */
    double F_R[9], F_p[3];         /* frame F in the parent's ODE body frame (m) */
    double M_R[9], M_p[3];         /* frame M in the child's ODE body frame (m) */
    double lo[3], hi[3];           /* rotation slot stops (rad); lo > hi: none */
    /* SIM_PATH */
    int path_coord;                /* the coordinate */
    double path_q;                 /* its value, kept by the projection (rad) */
    double path_w[3], path_v0[3];  /* its partial velocities at the last readout (ground):
                                      child relative to parent, a child point x moves at
                                      (path_w x x + path_v0) per unit coordinate speed */
    /* the joint at the last readout */
    double theta[3];               /* rotation slot angles (rad) */
    double d_rot[9];               /* their dual basis, column k: d_k . w_j = delta_kj */
    double d_trans[9];             /* dual basis of the translation axes in ground */
    double pM[3];                  /* origin of the child frame M in ground (m) */
    /* warm start (sim_step.c): the joint's constraint load of the last step, applied as
     * external loads before the next one, so the solver finds only its change */
    dJointFeedback feedback;       /* ODE's report: the change found in this step */
    double warm_f[3];              /* force on the child at the anchor (N) */
    double warm_t[3];              /* hinge: torque of its angular rows on the child (N m) */
    double warm_r1[3], warm_r2[3]; /* anchor from the child's / parent's mass centre at the last step (m) */
    double warm_applied[6];        /* force and torque on the child applied before the last step */
} sim_joint;

typedef struct {
    dBodyID body;
    int root;     /* model body at the root of the group */
    double reach; /* farthest sphere surface from the mass centre (m); 0: no spheres */
    int planar;   /* 1: moves in its plane (planar root, or a hinge about ground z on one) */
    dQuaternion base_q; /* planar: orientation = R(z, phi) base_q */
    double base_z;      /* planar: its mass centre's z (m) */
} sim_group;

typedef struct {
    dGeomID geom;
    int body;     /* model body */
    int group;
    int foot;     /* GS_FOOT_R, GS_FOOT_L, or -1 for segment spheres */
    double radius;/* m */
    double off[3];/* centre in the ODE body's frame (m) */
} sim_geom;

struct gs_sim {
    const gs_model *m;
    gs_terrain terrain;
    gs_sim_options opt;
    dWorldID world;
    dSpaceID space;
    dJointGroupID contact_group;
    dThreadingImplementationID threading; /* this world's own stepping implementation: ODE's
                                             default one is shared by every world, so two
                                             threads stepping two worlds would corrupt it */

    int ngroup;        sim_group *groups;
    int *body_group;   /* nbody */
    unsigned char *body_driven; /* nbody: 1 when a coupled joint (SIM_COUPLED) poses the body
                                   inside its ODE body (sim_path.c) */
    double *body_R;    /* nbody x 9: model body frame in its ODE body's frame */
    double *body_p;    /* nbody x 3 (m) */
    sim_joint *joints; /* njoint */

    int ngeom;         sim_geom *geoms;
    int ncontact;      /* contacts of the last step */
    int *contact_geom; /* ngeom: geom of each contact */
    double *contact_pos;     /* ngeom x 3: contact point on the ground (m) */
    double *contact_normal;  /* ngeom x 3: ground normal */
    dJointFeedback *feedback;/* ngeom */

    gs_foot_contact foot[GS_FOOT_COUNT];
    unsigned char *body_touch; /* nbody */
    int non_foot_contacts;

    gs_kin *kin;       /* forward kinematics scratch for reset */
    double *group_R, *group_p; /* ngroup x 9, x 3: ODE body rotations and positions at the last readout */
    double *q, *qdot;  /* ncoord: state at the last readout */
    double *q_default; /* ncoord: defaults (locked coordinates stay there) */
    double *coord_force; /* ncoord: generalised forces for the next step */
    int readout_valid; /* q, qdot and joint frames match the bodies */
    double time;       /* s */
    int iterative;     /* 1: dWorldQuickStep, 0: dWorldStep (sim_build.c decides) */
    uint32_t rand_state; /* dWorldQuickStep's row shuffles draw from here (sim_build.c) */
    gs_sim_status status;
};

/* sim_build.c */
void gsi_sim_thread_ready(void);
void gsi_sim_rand_begin(gs_sim *s); /* dRandInt draws from s's generator in this thread... */
void gsi_sim_rand_end(void);        /* ...until this */
int gsi_sim_rand_interposed(void);  /* 1: ODE's quickstep uses our dRandInt */
void gsi_sim_guard_begin(jmp_buf *guard); /* ODE's fatal checks longjmp to guard in this thread... */
void gsi_sim_guard_end(void);             /* ...until this */
void gsi_sim_replace_threading(gs_sim *s);  /* after a failed check: a new one; the old is kept */

/* sim_readout.c */
void gsi_sim_readout(gs_sim *s);                    /* q, qdot and joint axes from the bodies */
void gsi_sim_joint_frames(const gs_sim *s, int j, double RGF[9], double pGF[3], double RGM[9], double pGM[3]);
void gsi_sim_hinge_constants(gs_sim *s, int j);     /* A_fix, B_fix, axis_F of a hinge or planar joint */
void gsi_sim_joint_constants(gs_sim *s, int j);     /* F_R, F_p, M_R, M_p (after the groups' masses) */
void gsi_sim_slot_axes_world(const gs_sim *s, int j, const double RGF[9], const double theta[3], double W[9]);
double gsi_sim_slot_value(const gs_sim *s, int j, int slot, const double *q);
void gsi_sim_apply_coord_forces(gs_sim *s);
void gsi_sim_update_motors(gs_sim *s);

/* sim_path.c */
int gsi_sim_coupler_of(const gs_model *m, int c);  /* coupler whose dependent coordinate is c, or -1 */
void gsi_sim_path_readout(gs_sim *s, int j);       /* q, qdot, partials of a SIM_PATH joint */
void gsi_sim_coupled_readout(gs_sim *s);           /* dependent coordinates and speeds from theirs */
void gsi_sim_update_paths(gs_sim *s);              /* before a step: hinges on the screw axes, stops */
void gsi_sim_project_paths(gs_sim *s);             /* after a step: subtrees back onto the paths */
void gsi_sim_path_coord_force(gs_sim *s, int j, double tau);
void gsi_sim_driven_load(gs_sim *s, int b, const double *force, const double *point, const double *torque);
void gsi_sim_driven_pose(const gs_sim *s, int b, gs_pose *pose);
void gsi_sim_driven_velocity(const gs_sim *s, int b, const double point[3], double v[3]);
void gsi_sim_driven_gravity(gs_sim *s);            /* before a step: weights where the bodies are */
double gsi_sim_driven_energy(const gs_sim *s);     /* their potential energy's correction (J) */

/* sim_contact.c */
void gsi_sim_collide(gs_sim *s);
void gsi_sim_contact_forces(gs_sim *s);

/* small helpers on ODE's 3x4 matrices */
static inline void sim_rot_from_ode(const dReal *Ro, double R[9])
{
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) R[3 * i + j] = Ro[4 * i + j];
}
static inline void sim_rot_to_ode(const double R[9], dMatrix3 Ro)
{
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < 3; j++) Ro[4 * i + j] = R[3 * i + j];
        Ro[4 * i + 3] = 0.0;
    }
}

#endif
