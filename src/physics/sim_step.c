/* sim_step.c: external loads, the fixed time step, the planar projection and the
 * checks that end a run cleanly when the state goes non-finite or explodes. */
#include "physics/sim_internal.h"
#include "base/mat3.h"

#include <math.h>
#include <string.h>

static int finite3(const double *v) { return isfinite(v[0]) && isfinite(v[1]) && isfinite(v[2]); }

void gs_sim_add_force(gs_sim *s, int b, const double force[3], const double point[3])
{
    if (!finite3(force) || !finite3(point)) { s->status = GS_SIM_NONFINITE; return; }
    dBodyAddForceAtPos(s->groups[s->body_group[b]].body, force[0], force[1], force[2],
                       point[0], point[1], point[2]);
    if (s->body_driven[b]) gsi_sim_driven_load(s, b, force, point, NULL);
}

void gs_sim_add_torque(gs_sim *s, int b, const double torque[3])
{
    if (!finite3(torque)) { s->status = GS_SIM_NONFINITE; return; }
    dBodyAddTorque(s->groups[s->body_group[b]].body, torque[0], torque[1], torque[2]);
    if (s->body_driven[b]) gsi_sim_driven_load(s, b, NULL, NULL, torque);
}

void gs_sim_add_coord_force(gs_sim *s, int c, double tau)
{
    if (!isfinite(tau)) { s->status = GS_SIM_NONFINITE; return; }
    s->coord_force[c] += tau;
}

/* Plane2D keeps the root's z and its rotations about x and y from moving, but not from
 * drifting, and an iterative solver leaves the hinges about z a little drift of their
 * own; as ODE's manual advises for Plane2D, every planar group's orientation is
 * projected back onto rotations about z (relative to its reset orientation), its z back
 * to its reset value, and vz, wx, wy are zeroed. */
static void project_planar(gs_sim *s)
{
    for (int g = 0; g < s->ngroup; g++) {
        const sim_group *G = &s->groups[g];
        if (!G->planar) continue;
        dBodyID body = G->body;
        const dReal *qb = dBodyGetQuaternion(body);
        dQuaternion conj = { G->base_q[0], -G->base_q[1], -G->base_q[2], -G->base_q[3] }, rel, out;
        dQuaternion body_q = { qb[0], qb[1], qb[2], qb[3] };
        dQMultiply0(rel, body_q, conj);
        double len = hypot(rel[0], rel[3]);
        if (len > 0.0) {
            dQuaternion proj = { rel[0] / len, 0.0, 0.0, rel[3] / len };
            dQMultiply0(out, proj, G->base_q);
            dBodySetQuaternion(body, out);
        }
        const dReal *w = dBodyGetAngularVel(body), *p = dBodyGetPosition(body), *v = dBodyGetLinearVel(body);
        dBodySetAngularVel(body, 0.0, 0.0, w[2]);
        dBodySetPosition(body, p[0], p[1], G->base_z);
        dBodySetLinearVel(body, v[0], v[1], 0.0);
    }
}

/* Warm start of the iterative solver. dWorldQuickStep starts every step from zero
 * constraint forces and stops after a fixed number of Gauss-Seidel sweeps, so a joint
 * carrying a steady load never gets all of it in one step; the rest comes late, from the
 * error correction. The bilateral rows of hinge and ball joints have no bounds, so
 * starting them from forces lambda0 is the same as applying J^T lambda0 as external
 * loads and letting the solver find the change, which ODE reports in the joint feedback.
 * lambda0 is kept as the force f at the anchor and, for a hinge, the torque of its two
 * angular rows, and J^T is rebuilt in the current pose (f at the anchor on each body,
 * the torque perpendicular to the current axis), so the loads do no work on the joint's
 * free motion. Stops are left out (a hinge's stop torque lies along its axis; a ball
 * joint's stops are in its angular motor), as are contacts and the planar root.
 * The start is a fraction opt.warm_start of the last forces: with all of them the
 * forces and the error correction overshoot each other and a 5-sweep pendulum diverges;
 * 0.85 is Bullet Physics' default warm-starting factor (btContactSolverInfo). */
static int hinged(const sim_joint *sj) { return sj->kind == SIM_HINGE || sj->kind == SIM_PATH; }
static int warm_started(const sim_joint *sj) { return hinged(sj) || sj->kind == SIM_BALL; }

static void joint_anchors(const gs_sim *s, const sim_joint *sj, double r1[3], double r2[3], double axis[3])
{
    dVector3 a1, a2, ax = { 0, 0, 0 };
    if (hinged(sj)) {
        dJointGetHingeAnchor(sj->joint, a1);
        dJointGetHingeAnchor2(sj->joint, a2);
        dJointGetHingeAxis(sj->joint, ax);
    } else {
        dJointGetBallAnchor(sj->joint, a1);
        dJointGetBallAnchor2(sj->joint, a2);
    }
    const dReal *c1 = dBodyGetPosition(s->groups[sj->child_group].body);
    for (int i = 0; i < 3; i++) { r1[i] = a1[i] - c1[i]; r2[i] = 0.0; axis[i] = ax[i]; }
    if (sj->parent_group >= 0) {
        const dReal *c2 = dBodyGetPosition(s->groups[sj->parent_group].body);
        for (int i = 0; i < 3; i++) r2[i] = a2[i] - c2[i];
    }
}

static void warm_start_apply(gs_sim *s)
{
    double beta = s->opt.warm_start;
    for (int j = 0; j < s->m->njoint; j++) {
        sim_joint *sj = &s->joints[j];
        if (!warm_started(sj)) continue;
        double axis[3], F[3], T[3], T2[3], t[3];
        joint_anchors(s, sj, sj->warm_r1, sj->warm_r2, axis);
        double ta = gs_v3_dot(sj->warm_t, axis);
        for (int i = 0; i < 3; i++) {
            F[i] = beta * sj->warm_f[i];
            t[i] = beta * (sj->warm_t[i] - ta * axis[i]);
        }
        gs_v3_cross(sj->warm_r1, F, T);
        for (int i = 0; i < 3; i++) T[i] += t[i];
        memcpy(sj->warm_applied, F, sizeof F);
        memcpy(sj->warm_applied + 3, T, sizeof T);
        dBodyID child = s->groups[sj->child_group].body;
        dBodyAddForce(child, F[0], F[1], F[2]);
        dBodyAddTorque(child, T[0], T[1], T[2]);
        if (sj->parent_group >= 0) {
            double mF[3] = { -F[0], -F[1], -F[2] };
            gs_v3_cross(sj->warm_r2, mF, T2);
            dBodyID parent = s->groups[sj->parent_group].body;
            dBodyAddForce(parent, mF[0], mF[1], mF[2]);
            dBodyAddTorque(parent, T2[0] - t[0], T2[1] - t[1], T2[2] - t[2]);
        }
    }
}

/* The joint's whole load this step: what was applied plus the change ODE found, split
 * (in the pose the step started from) into the force at the anchor and the rest. */
static void warm_start_update(gs_sim *s)
{
    for (int j = 0; j < s->m->njoint; j++) {
        sim_joint *sj = &s->joints[j];
        if (!warm_started(sj)) continue;
        const dJointFeedback *fb = &sj->feedback;
        double T[3], rf[3];
        for (int i = 0; i < 3; i++) {
            sj->warm_f[i] = sj->warm_applied[i] + fb->f1[i];
            T[i] = sj->warm_applied[3 + i] + fb->t1[i];
        }
        gs_v3_cross(sj->warm_r1, sj->warm_f, rf);
        for (int i = 0; i < 3; i++) sj->warm_t[i] = hinged(sj) ? T[i] - rf[i] : 0.0;
    }
}

/* 1 when every body's position, orientation and velocities are finite. */
static int state_finite(const gs_sim *s)
{
    for (int g = 0; g < s->ngroup; g++) {
        dBodyID b = s->groups[g].body;
        const dReal *p = dBodyGetPosition(b), *q = dBodyGetQuaternion(b);
        const dReal *v = dBodyGetLinearVel(b), *w = dBodyGetAngularVel(b);
        double pv[3] = { p[0], p[1], p[2] }, vv[3] = { v[0], v[1], v[2] }, wv[3] = { w[0], w[1], w[2] };
        if (!finite3(pv) || !finite3(vv) || !finite3(wv) || !isfinite(q[0]) || !isfinite(q[1]) ||
            !isfinite(q[2]) || !isfinite(q[3]))
            return 0;
    }
    return 1;
}

static gs_sim_status check_state(const gs_sim *s)
{
    if (!state_finite(s)) return GS_SIM_NONFINITE;
    gs_sim_status st = GS_SIM_OK;
    for (int g = 0; g < s->ngroup; g++) {
        const dReal *v = dBodyGetLinearVel(s->groups[g].body), *w = dBodyGetAngularVel(s->groups[g].body);
        double vv[3] = { v[0], v[1], v[2] }, wv[3] = { w[0], w[1], w[2] };
        if (sqrt(gs_v3_dot(vv, vv)) > s->opt.max_speed || sqrt(gs_v3_dot(wv, wv)) > s->opt.max_angular_speed)
            st = GS_SIM_EXPLODED;
    }
    for (int f = 0; f < GS_FOOT_COUNT; f++)
        if (!finite3(s->foot[f].force)) return GS_SIM_NONFINITE;
    return st;
}

/* A failed ODE check inside the step (sim_build.c's handlers) lands here. The step was
 * left midway: ODE's working memory is released and the world gets a fresh threading
 * implementation (gsi_sim_replace_threading), so that the next step after a reset starts
 * from a clean context. */
static gs_sim_status ode_check_failed(gs_sim *s)
{
    gsi_sim_guard_end();
    gsi_sim_rand_end();
    dWorldCleanupWorkingMemory(s->world);
    gsi_sim_replace_threading(s);
    dJointGroupEmpty(s->contact_group);
    s->readout_valid = 0;
    s->status = GS_SIM_NONFINITE;
    return s->status;
}

gs_sim_status gs_sim_step(gs_sim *s)
{
    if (s->status != GS_SIM_OK) return s->status;
    gsi_sim_thread_ready();
    if (!state_finite(s)) return s->status = GS_SIM_NONFINITE;
    jmp_buf guard;
    if (setjmp(guard)) return ode_check_failed(s);
    gsi_sim_guard_begin(&guard);
    gsi_sim_readout(s);
    gsi_sim_collide(s);
    if (s->m->ncoupler) gsi_sim_driven_gravity(s);
    gsi_sim_apply_coord_forces(s);
    gsi_sim_update_motors(s);
    gsi_sim_update_paths(s);
    if (s->iterative) {
        warm_start_apply(s);
        gsi_sim_rand_begin(s);
        dWorldQuickStep(s->world, s->opt.dt);
        gsi_sim_rand_end();
        warm_start_update(s);
    } else {
        dWorldStep(s->world, s->opt.dt);
    }
    project_planar(s);
    gsi_sim_project_paths(s);
    s->readout_valid = 0;
    if (s->m->ncoupler) gsi_sim_readout(s); /* driven bodies are posed from the coordinates */
    s->time += s->opt.dt;
    gsi_sim_contact_forces(s);
    gsi_sim_guard_end();
    s->status = check_state(s);
    return s->status;
}

gs_sim_status gs_sim_status_now(const gs_sim *s) { return s->status; }
double gs_sim_time(const gs_sim *s) { return s->time; }

double gs_sim_energy(const gs_sim *s)
{
    const double *g = s->m->gravity;
    double e = 0.0;
    for (int k = 0; k < s->ngroup; k++) {
        dBodyID b = s->groups[k].body;
        if (dBodyIsKinematic(b)) continue;
        dMass mass;
        dBodyGetMass(b, &mass);
        double R[9], I[9], wl[3], Iwl[3];
        sim_rot_from_ode(dBodyGetRotation(b), R);
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) I[3 * i + j] = mass.I[4 * i + j];
        const dReal *v = dBodyGetLinearVel(b), *w = dBodyGetAngularVel(b), *p = dBodyGetPosition(b);
        double wv[3] = { w[0], w[1], w[2] };
        gs_m3_tapply(R, wv, wl); /* body-frame angular velocity */
        gs_m3_apply(I, wl, Iwl);
        e += 0.5 * mass.mass * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) + 0.5 * gs_v3_dot(wl, Iwl);
        e -= mass.mass * (g[0] * p[0] + g[1] * p[1] + g[2] * p[2]);
    }
    return s->m->ncoupler ? e + gsi_sim_driven_energy(s) : e;
}

const char *gs_sim_solver(const gs_sim *s) { return s->iterative ? "dWorldQuickStep" : "dWorldStep"; }

const char *gs_sim_joint_kind(const gs_sim *s, int j)
{
    static const char *names[] = { "merged", "fixed", "free", "planar", "hinge", "ball", "path", "coupled" };
    return names[s->joints[j].kind];
}
