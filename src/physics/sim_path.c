/* sim_path.c: joints that ODE has no joint for, built from its hinge and rigid bodies.
 *
 * Path joints (SIM_PATH): one rotational coordinate q drives several rotation axes
 * through functions, and maybe translations too (Rajagopal 2016's walker knee: three
 * rotations and two translations, splines of the knee angle). The child moves on a
 * one-parameter path X_FM(q). At every step the joint is an ODE hinge about the path's
 * instantaneous screw axis (the line through w x v0 / |w|^2 along w, w and v0 the partial
 * velocities of the joint, gsi_sim_update_paths); after the step the child and every body
 * below it are moved rigidly back onto the path at the q the step reached (q from the
 * child's rotation, by Newton's method on the rotation error). Velocities are left to
 * ODE: the next step's hinge, on the new axis, removes the relative motion off the path
 * with constraint impulses of the whole system's inertia (setting the velocities by hand
 * instead feeds energy in or out at every step, O(1) over a run). The pose is then
 * exactly OpenSim's X_FM(q); what a hinge cannot do is the screw's pitch
 * h = w.v0 / |w|^2, the sliding along the axis (Rajagopal's knees: 0.1-1.2 mm per rad):
 * the projection moves the child along it, but its velocity is not in the dynamics,
 * which changes accelerations by up to 0.3 % (test_sim_path.c).
 *
 * Coupled joints (SIM_COUPLED): a joint whose free coordinates are all dependent ones of
 * CoordinateCouplerConstraints (q_dep = scale f(q_ind); Rajagopal's patellae). The
 * dependent coordinate is eliminated: the child rides in its parent's ODE body (its mass
 * and inertia lumped there at the default pose, sim_build.c), its pose comes from the
 * coupler, and a load on it acts on the parent's ODE body plus, through the work it does
 * on the dependent coordinate, as the generalised force Q_dep = f . dx/dq_dep + T . w_dep
 * on it, which gsi_sim_apply_coord_forces passes to the independent coordinate as
 * Q_dep dq_dep/dq_ind (the virtual work of the constrained motion). Its weight is applied
 * where the coupler puts it (gsi_sim_driven_gravity); only its inertia stays lumped at the
 * default pose (Rajagopal's patellae: 0.0862 kg each). */
#include "physics/sim_internal.h"
#include "gaitsim/kinematics.h"
#include "base/mat3.h"

#include <math.h>
#include <string.h>

#define PATH_NEWTON_MAX 8 /* Newton steps for q from the child's rotation */

int gsi_sim_coupler_of(const gs_model *m, int c)
{
    for (int i = 0; i < m->ncoupler; i++)
        if (m->couplers[i].dependent == c) return i;
    return -1;
}

/* Partial velocities (w, v0) of coordinate c of joint j (ground), for the parent pose P
 * and child pose C, at coordinates q. s->kin's partials are the scratch. */
static void joint_partial(const gs_sim *s, int j, const gs_pose *P, const gs_pose *C, const double *q, int c,
                          double w[3], double v0[3])
{
    const gs_joint *J = &s->m->joints[j];
    gs_kin *k = s->kin;
    for (int a = 0; a < 6; a++)
        if (J->axes[a].coord >= 0) {
            memset(&k->coord_w[3 * J->axes[a].coord], 0, 3 * sizeof(double));
            memset(&k->coord_v0[3 * J->axes[a].coord], 0, 3 * sizeof(double));
        }
    gs_kin_joint_partials(s->m, j, P, C, q, k->coord_w, k->coord_v0);
    memcpy(w, &k->coord_w[3 * c], 3 * sizeof(double));
    memcpy(v0, &k->coord_v0[3 * c], 3 * sizeof(double));
}

/* ---- coupled joints ---- */

void gsi_sim_driven_pose(const gs_sim *s, int b, gs_pose *pose)
{
    gs_pose P;
    gs_sim_body_pose(s, s->m->bodies[b].parent, &P);
    gs_kin_joint_child(s->m, b, &P, s->q, pose);
}

/* Calls fn for every coupled joint a between body b and its ODE body's root, with the
 * partial velocities of its dependent coordinates. */
typedef void (*coupled_fn)(const gs_sim *s, int c, const double w[3], const double v0[3], void *arg);

static void each_coupled(const gs_sim *s, int b, coupled_fn fn, void *arg)
{
    const gs_model *m = s->m;
    for (int a = b; a >= 0 && s->body_driven[a]; a = m->bodies[a].parent) {
        if (s->joints[a].kind != SIM_COUPLED) continue;
        const gs_joint *J = &m->joints[a];
        gs_pose P, C;
        gs_sim_body_pose(s, m->bodies[a].parent, &P);
        gs_sim_body_pose(s, a, &C);
        for (int c = J->coord_begin; c < J->coord_begin + J->ncoord; c++) {
            if (m->coords[c].locked) continue;
            double w[3], v0[3];
            joint_partial(s, a, &P, &C, s->q, c, w, v0);
            fn(s, c, w, v0, arg);
        }
    }
}

struct point_arg { const double *x, *f, *t; double *out; };

static void add_velocity(const gs_sim *s, int c, const double w[3], const double v0[3], void *arg)
{
    struct point_arg *pa = arg;
    double wx[3];
    gs_v3_cross(w, pa->x, wx);
    for (int i = 0; i < 3; i++) pa->out[i] += (wx[i] + v0[i]) * s->qdot[c];
}

void gsi_sim_driven_velocity(const gs_sim *s, int b, const double point[3], double v[3])
{
    dVector3 r;
    dBodyGetPointVel(s->groups[s->body_group[b]].body, point[0], point[1], point[2], r);
    for (int i = 0; i < 3; i++) v[i] = r[i];
    struct point_arg pa = { point, NULL, NULL, v };
    each_coupled(s, b, add_velocity, &pa);
}

static void add_load(const gs_sim *s, int c, const double w[3], const double v0[3], void *arg)
{
    struct point_arg *pa = arg;
    double Q = 0.0;
    if (pa->f) {
        double wx[3];
        gs_v3_cross(w, pa->x, wx);
        for (int i = 0; i < 3; i++) Q += pa->f[i] * (wx[i] + v0[i]);
    }
    if (pa->t) Q += gs_v3_dot(pa->t, w);
    pa->out[c] += Q;
}

void gsi_sim_driven_load(gs_sim *s, int b, const double *force, const double *point, const double *torque)
{
    struct point_arg pa = { point, force, torque, s->coord_force };
    each_coupled(s, b, add_load, &pa);
}

/* Mass centre of driven body b in ground where the ODE body carries it (lumped at the
 * default pose) and where the coupler puts it now. */
static void driven_com(const gs_sim *s, int b, double lumped[3], double now[3])
{
    const gs_body *B = &s->m->bodies[b];
    dBodyID body = s->groups[s->body_group[b]].body;
    double Ro[9], c[3], x[3];
    sim_rot_from_ode(dBodyGetRotation(body), Ro);
    gs_m3_apply(&s->body_R[9 * b], B->com, c);
    for (int i = 0; i < 3; i++) c[i] += s->body_p[3 * b + i];
    gs_m3_apply(Ro, c, x);
    const dReal *po = dBodyGetPosition(body);
    for (int i = 0; i < 3; i++) lumped[i] = x[i] + po[i];
    gs_pose P;
    gs_sim_body_pose(s, b, &P);
    gs_m3_apply(P.R, B->com, now);
    for (int i = 0; i < 3; i++) now[i] += P.p[i];
}

/* The weight of a driven body acts where the body is: ODE's gravity on the lumped mass is
 * cancelled and m g applied at the current mass centre (which also loads the coupled
 * coordinates). Only the driven body's inertia stays lumped at the default pose. */
void gsi_sim_driven_gravity(gs_sim *s)
{
    const gs_model *m = s->m;
    for (int b = 0; b < m->nbody; b++) {
        if (!s->body_driven[b] || !(m->bodies[b].mass > 0.0)) continue;
        double lumped[3], now[3], f[3];
        driven_com(s, b, lumped, now);
        for (int i = 0; i < 3; i++) f[i] = m->bodies[b].mass * m->gravity[i];
        dBodyAddForceAtPos(s->groups[s->body_group[b]].body, -f[0], -f[1], -f[2], lumped[0], lumped[1], lumped[2]);
        gs_sim_add_force(s, b, f, now);
    }
}

/* Potential energy of the driven bodies where they are, less where ODE carries them (J). */
double gsi_sim_driven_energy(const gs_sim *s)
{
    const gs_model *m = s->m;
    double e = 0.0;
    for (int b = 0; b < m->nbody; b++) {
        if (!s->body_driven[b]) continue;
        double lumped[3], now[3];
        driven_com(s, b, lumped, now);
        for (int i = 0; i < 3; i++) e -= m->bodies[b].mass * m->gravity[i] * (now[i] - lumped[i]);
    }
    return e;
}

void gsi_sim_coupled_readout(gs_sim *s)
{
    const gs_model *m = s->m;
    gs_coupler_apply(m, s->q);
    for (int i = 0; i < m->ncoupler; i++)
        s->qdot[m->couplers[i].dependent] = gs_coupler_slope(m, i, s->q) * s->qdot[m->couplers[i].independent];
}

/* ---- path joints ---- */

void gsi_sim_path_readout(gs_sim *s, int j)
{
    sim_joint *sj = &s->joints[j];
    int c = sj->path_coord;
    gs_pose P, C;
    s->q[c] = sj->path_q;
    gs_sim_body_pose(s, s->m->bodies[j].parent, &P);
    gs_sim_body_pose(s, j, &C);
    joint_partial(s, j, &P, &C, s->q, c, sj->path_w, sj->path_v0);
    const dReal *wc = dBodyGetAngularVel(s->groups[sj->child_group].body);
    const dReal *wp = dBodyGetAngularVel(s->groups[sj->parent_group].body);
    double wrel[3] = { wc[0] - wp[0], wc[1] - wp[1], wc[2] - wp[2] };
    s->qdot[c] = gs_v3_dot(wrel, sj->path_w) / gs_v3_dot(sj->path_w, sj->path_w);
}

/* The torque tau w / |w|^2 on the child, its opposite on the parent: power tau qdot. */
void gsi_sim_path_coord_force(gs_sim *s, int j, double tau)
{
    const sim_joint *sj = &s->joints[j];
    double k = tau / gs_v3_dot(sj->path_w, sj->path_w);
    double T[3] = { k * sj->path_w[0], k * sj->path_w[1], k * sj->path_w[2] };
    dBodyAddTorque(s->groups[sj->child_group].body, T[0], T[1], T[2]);
    dBodyAddTorque(s->groups[sj->parent_group].body, -T[0], -T[1], -T[2]);
}

/* The hinge for the coming step: on the screw axis of the path's twist (w, v0) at the
 * last readout, with its stops where the coordinate's range is. */
void gsi_sim_update_paths(gs_sim *s)
{
    for (int j = 0; j < s->m->njoint; j++) {
        const sim_joint *sj = &s->joints[j];
        if (sj->kind != SIM_PATH) continue;
        const double *w = sj->path_w, *v0 = sj->path_v0;
        double ww = gs_v3_dot(w, w), n = sqrt(ww), a[3];
        gs_v3_cross(w, v0, a);
        dJointSetHingeAnchor(sj->joint, a[0] / ww, a[1] / ww, a[2] / ww);
        dJointSetHingeAxis(sj->joint, w[0] / n, w[1] / n, w[2] / n);
        /* the hinge angle is zero here and moves by |w| per unit of q */
        const gs_coordinate *C = &s->m->coords[sj->path_coord];
        dJointSetHingeParam(sj->joint, dParamLoStop, -dInfinity);
        dJointSetHingeParam(sj->joint, dParamHiStop, dInfinity);
        if (s->opt.joint_stops && C->range[0] < C->range[1]) {
            double lo = fmin((C->range[0] - sj->path_q) * n, 0.0), hi = fmax((C->range[1] - sj->path_q) * n, 0.0);
            dJointSetHingeParam(sj->joint, dParamLoStop, lo < -M_PI ? -dInfinity : lo);
            dJointSetHingeParam(sj->joint, dParamHiStop, hi > M_PI ? dInfinity : hi);
        }
    }
}

static int body_below(const gs_model *m, int b, int ancestor)
{
    for (; b >= 0; b = m->bodies[b].parent)
        if (b == ancestor) return 1;
    return 0;
}

/* x' = R (x - c) + d for every ODE body at or below model body j, velocities turned by R. */
static void move_subtree(gs_sim *s, int j, const double R[9], const double c[3], const double d[3])
{
    for (int g = 0; g < s->ngroup; g++) {
        if (!body_below(s->m, s->groups[g].root, j)) continue;
        dBodyID b = s->groups[g].body;
        double Rb[9], Rn[9], x[3], y[3], v[3], w[3];
        const dReal *p = dBodyGetPosition(b), *lv = dBodyGetLinearVel(b), *av = dBodyGetAngularVel(b);
        for (int i = 0; i < 3; i++) { x[i] = p[i] - c[i]; v[i] = lv[i]; w[i] = av[i]; }
        gs_m3_apply(R, x, y);
        dBodySetPosition(b, y[0] + d[0], y[1] + d[1], y[2] + d[2]);
        sim_rot_from_ode(dBodyGetRotation(b), Rb);
        gs_m3_mul(R, Rb, Rn);
        dMatrix3 Ro;
        sim_rot_to_ode(Rn, Ro);
        dBodySetRotation(b, Ro);
        gs_m3_apply(R, v, y);
        dBodySetLinearVel(b, y[0], y[1], y[2]);
        gs_m3_apply(R, w, y);
        dBodySetAngularVel(b, y[0], y[1], y[2]);
    }
}

static void project_path(gs_sim *s, int j)
{
    const gs_model *m = s->m;
    sim_joint *sj = &s->joints[j];
    int c = sj->path_coord;
    double *q = s->kin->q;
    const double *w = sj->path_w;
    memcpy(q, s->q, (size_t)m->ncoord * sizeof *q);
    double ww = gs_v3_dot(w, w), qc = sj->path_q;
    gs_pose P, C, D;
    gs_sim_body_pose(s, m->bodies[j].parent, &P);
    gs_sim_body_pose(s, j, &C);
    /* q from the child's rotation: the error rotation C D(q)^T has no part along w */
    for (int it = 0; it < PATH_NEWTON_MAX; it++) {
        double E[9];
        q[c] = qc;
        gs_kin_joint_child(m, j, &P, q, &D);
        for (int r = 0; r < 3; r++)
            for (int k = 0; k < 3; k++)
                E[3 * r + k] = C.R[3 * r] * D.R[3 * k] + C.R[3 * r + 1] * D.R[3 * k + 1] + C.R[3 * r + 2] * D.R[3 * k + 2];
        double e[3] = { 0.5 * (E[7] - E[5]), 0.5 * (E[2] - E[6]), 0.5 * (E[3] - E[1]) };
        double dq = gs_v3_dot(e, w) / ww;
        qc += dq;
        if (fabs(dq) < 1e-14) break;
    }
    q[c] = qc;
    gs_kin_joint_child(m, j, &P, q, &D);
    double RT[9];
    for (int r = 0; r < 3; r++)
        for (int k = 0; k < 3; k++)
            RT[3 * r + k] = D.R[3 * r] * C.R[3 * k] + D.R[3 * r + 1] * C.R[3 * k + 1] + D.R[3 * r + 2] * C.R[3 * k + 2];
    move_subtree(s, j, RT, C.p, D.p);
    sj->path_q = qc;
}

void gsi_sim_project_paths(gs_sim *s)
{
    for (int j = 0; j < s->m->njoint; j++)
        if (s->joints[j].kind == SIM_PATH) project_path(s, j);
}
