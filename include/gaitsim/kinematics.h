/* gaitsim/kinematics.h: forward kinematics and muscle path geometry at a pose, with
 * OpenSim's semantics (CustomJoint spatial transforms, conditional and moving path
 * points). All results live in a gs_kin, the per-thread scratch for one model. */
#ifndef GAITSIM_KINEMATICS_H
#define GAITSIM_KINEMATICS_H

#include "gaitsim/model.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    double R[9]; /* orientation in ground, row-major: x_ground = R x_local + p */
    double p[3]; /* origin in ground (m) */
} gs_pose;

typedef struct gs_kin {
    double *q;            /* ncoord: coordinates of the last gs_kin_forward (rad, m) */
    gs_pose *body;        /* nbody: body frames in ground */
    double *coord_w;      /* ncoord x 3: angular velocity of the coordinate's joint child
                             per unit coordinate speed, in ground (rad/s per unit) */
    double *coord_v0;     /* ncoord x 3: linear velocity, per unit coordinate speed, of the
                             child-fixed point at the ground origin, so that a point p on
                             any body the coordinate moves has dp/dq = w x p + v0 */
    double *mtu_length;   /* nmuscle: muscle-tendon length along the path (m) */
    double *moment_arm;   /* nmuscle x ncoord: r = -dL/dq (m or dimensionless) */
    double *point_pos;    /* npoint x 3: path point positions in ground (m) */
    unsigned char *point_active; /* npoint: 1 when the point is on the path at this pose */
    /* Paths with wraps: each such muscle's current path (active points and wrap tangent
     * points) as the last length evaluation left it, for its moment arms. */
    struct gs_path_node *wrap_nodes; /* per muscle wrap_node_begin[mus].., count wrap_node_count[mus] */
    int *wrap_node_begin, *wrap_node_count;
} gs_kin;

gs_kin *gs_kin_create(const gs_model *m);
void gs_kin_free(gs_kin *k);

/* Body frames from coordinates q (ncoord values, locked ones included). */
void gs_kin_forward(const gs_model *m, gs_kin *k, const double *q);

/* Partial velocities of every coordinate (coord_w, coord_v0); after gs_kin_forward. */
void gs_kin_partials(const gs_model *m, gs_kin *k);

/* One joint of the above: the pose of body b from its parent's pose (NULL: ground) and
 * coordinates q (couplers already applied); and the partial velocities of the joint's
 * coordinates for that pair of poses, added into coord_w and coord_v0 (ncoord x 3). */
void gs_kin_joint_child(const gs_model *m, int b, const gs_pose *parent, const double *q, gs_pose *child);
void gs_kin_joint_partials(const gs_model *m, int b, const gs_pose *parent, const gs_pose *child, const double *q,
                           double *coord_w, double *coord_v0);

/* Whole-body mass centre in ground (m); after gs_kin_forward. */
void gs_kin_com(const gs_model *m, const gs_kin *k, double com[3]);

/* A point fixed in body b, in ground. */
void gs_kin_point(const gs_kin *k, int b, const double local[3], double out[3]);

/* Path points, active flags and muscle-tendon lengths; after gs_kin_forward. */
void gs_path_lengths(const gs_model *m, gs_kin *k);

/* Moment arms of every muscle about every coordinate, r = -dL/dq (OpenSim's sign);
 * after gs_kin_forward, gs_kin_partials and gs_path_lengths. */
void gs_path_moment_arms(const gs_model *m, gs_kin *k);

/* Lengthening speed of each muscle-tendon unit, dL/dt = -sum_c r_c qdot_c (m/s), from the
 * moment arms of the last gs_path_moment_arms. */
void gs_path_speeds(const gs_model *m, const gs_kin *k, const double *qdot, double *speed);

/* dr/dq_c of every muscle about coordinate c at coordinates q (dr: nmuscle; 0 for the
 * muscles that do not cross c), by a forward difference of the analytic moment arms
 * (step h; 1e-6 rad is a good choice), backward where a conditional path point switches
 * on the forward side, 0 where it switches on both. Uses k as scratch: afterwards k holds
 * the poses, partials, lengths and the moment arms about c (only) at q. */
void gs_path_moment_arm_derivs(const gs_model *m, gs_kin *k, const double *q, int c, double h, double *dr);

/* The same for the n coordinates coords[0..n) at once, sharing the evaluation at q (n + 1
 * evaluations of the crossing muscles' moment arms, more only at conditional switches):
 * r and dr are n x nmuscle (row j: coordinate coords[j]), r the moment arms at q.
 * Afterwards k holds the poses, partials, lengths and the moment arms about coords at q. */
void gs_path_moment_arm_derivs_many(const gs_model *m, gs_kin *k, const double *q, const int *coords, int n,
                                    double h, double *r, double *dr);

/* Default coordinates of the model (ncoord). */
void gs_model_default_q(const gs_model *m, double *q);

#ifdef __cplusplus
}
#endif

#endif
