/* sim_internal.h: the data of one simulation instance, shared by the sim_*.c stages
 * (build and reset, readout, contact, step). Not a public header. */
#ifndef GS_SRC_SIM_INTERNAL_H
#define GS_SRC_SIM_INTERNAL_H

#include "gaitsim/sim.h"

#include <ode/ode.h>

typedef enum {
    SIM_MERGED,  /* no free coordinate: the child's mass is part of the parent's ODE body */
    SIM_FIXED,   /* a root without free coordinates (or --fix-pelvis): kinematic body */
    SIM_FREE,    /* root with 3 rotations and 3 translations */
    SIM_PLANAR,  /* root with 1 rotation about world z and 2 translations in the xy plane */
    SIM_HINGE,   /* 1 rotational coordinate */
    SIM_BALL     /* 2 or 3 rotational coordinates: ball joint + user-mode angular motor */
} sim_joint_kind;

typedef struct {
    sim_joint_kind kind;
    int child_group, parent_group; /* ODE bodies (index into groups); parent -1: ground */
    dJointID joint;                /* hinge, ball or plane2d (NULL otherwise) */
    dJointID motor;                /* ball: the angular motor */
    int slot_coord[6];             /* unlocked coordinate driving each transform axis, or -1 */
    int rot_slot;                  /* hinge and planar: the driven rotation slot */
    double hinge_theta0;           /* hinge: slot angle at the reset pose (rad) */
    dQuaternion base_q;            /* planar: the root body's orientation at zero rotation */
    double lo[3], hi[3];           /* rotation slot stops (rad); lo > hi: none */
    /* the joint at the last readout */
    double theta[3];               /* rotation slot angles (rad) */
    double w_rot[9];               /* rotation slot axes in ground, column k = slot k */
    double d_rot[9];               /* their dual basis, column k: d_k . w_j = delta_kj */
    double d_trans[9];             /* dual basis of the translation axes in ground */
    double pM[3];                  /* origin of the child frame M in ground (m) */
} sim_joint;

typedef struct {
    dBodyID body;
    int root;   /* model body at the root of the group */
} sim_group;

typedef struct {
    dGeomID geom;
    int body;     /* model body */
    int group;
    int foot;     /* GS_FOOT_R, GS_FOOT_L, or -1 for segment spheres */
    double radius;/* m */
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
    double *q, *qdot;  /* ncoord: state at the last readout */
    double *q_default; /* ncoord: defaults (locked coordinates stay there) */
    double *coord_force; /* ncoord: generalised forces for the next step */
    int readout_valid; /* q, qdot and joint frames match the bodies */
    double time;       /* s */
    gs_sim_status status;
};

/* sim_build.c */
void sim_thread_ready(void);

/* sim_readout.c */
void sim_readout(gs_sim *s);                    /* q, qdot and joint axes from the bodies */
void sim_joint_frames(const gs_sim *s, int j, double RGF[9], double pGF[3], double RGM[9], double pGM[3]);
void sim_slot_axes_world(const gs_sim *s, int j, const double RGF[9], const double theta[3], double W[9]);
double sim_slot_value(const gs_sim *s, int j, int slot, const double *q);
void sim_apply_coord_forces(gs_sim *s);
void sim_update_motors(gs_sim *s);

/* sim_contact.c */
void sim_collide(gs_sim *s);
void sim_contact_forces(gs_sim *s);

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
