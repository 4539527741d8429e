/* sim_step.c: external loads, the fixed time step, the planar projection and the
 * checks that end a run cleanly when the state goes non-finite or explodes. */
#include "sim_internal.h"
#include "mat3.h"

#include <math.h>

static int finite3(const double *v) { return isfinite(v[0]) && isfinite(v[1]) && isfinite(v[2]); }

void gs_sim_add_force(gs_sim *s, int b, const double force[3], const double point[3])
{
    if (!finite3(force) || !finite3(point)) { s->status = GS_SIM_NONFINITE; return; }
    dBodyAddForceAtPos(s->groups[s->body_group[b]].body, force[0], force[1], force[2],
                       point[0], point[1], point[2]);
}

void gs_sim_add_torque(gs_sim *s, int b, const double torque[3])
{
    if (!finite3(torque)) { s->status = GS_SIM_NONFINITE; return; }
    dBodyAddTorque(s->groups[s->body_group[b]].body, torque[0], torque[1], torque[2]);
}

void gs_sim_add_coord_force(gs_sim *s, int c, double tau)
{
    if (!isfinite(tau)) { s->status = GS_SIM_NONFINITE; return; }
    s->coord_force[c] += tau;
}

/* Plane2D keeps the body's z and the rotations about x and y from moving, but not from
 * drifting; as ODE's manual advises, the orientation is projected back onto rotations
 * about z (relative to the base orientation), and z, vz, wx, wy are zeroed. */
static void project_planar(gs_sim *s)
{
    for (int j = 0; j < s->m->njoint; j++) {
        const sim_joint *sj = &s->joints[j];
        if (sj->kind != SIM_PLANAR) continue;
        dBodyID body = s->groups[sj->child_group].body;
        const dReal *qb = dBodyGetQuaternion(body);
        dQuaternion conj = { sj->base_q[0], -sj->base_q[1], -sj->base_q[2], -sj->base_q[3] }, rel, out;
        dQuaternion body_q = { qb[0], qb[1], qb[2], qb[3] };
        dQMultiply0(rel, body_q, conj);
        double len = hypot(rel[0], rel[3]);
        if (len > 0.0) {
            dQuaternion proj = { rel[0] / len, 0.0, 0.0, rel[3] / len };
            dQMultiply0(out, proj, sj->base_q);
            dBodySetQuaternion(body, out);
        }
        const dReal *w = dBodyGetAngularVel(body), *p = dBodyGetPosition(body), *v = dBodyGetLinearVel(body);
        dBodySetAngularVel(body, 0.0, 0.0, w[2]);
        dBodySetPosition(body, p[0], p[1], 0.0);
        dBodySetLinearVel(body, v[0], v[1], 0.0);
    }
}

static gs_sim_status check_state(const gs_sim *s)
{
    gs_sim_status st = GS_SIM_OK;
    for (int g = 0; g < s->ngroup; g++) {
        dBodyID b = s->groups[g].body;
        const dReal *p = dBodyGetPosition(b), *q = dBodyGetQuaternion(b);
        const dReal *v = dBodyGetLinearVel(b), *w = dBodyGetAngularVel(b);
        double pv[3] = { p[0], p[1], p[2] }, vv[3] = { v[0], v[1], v[2] }, wv[3] = { w[0], w[1], w[2] };
        if (!finite3(pv) || !finite3(vv) || !finite3(wv) || !isfinite(q[0]) || !isfinite(q[1]) ||
            !isfinite(q[2]) || !isfinite(q[3]))
            return GS_SIM_NONFINITE;
        if (sqrt(gs_v3_dot(vv, vv)) > s->opt.max_speed || sqrt(gs_v3_dot(wv, wv)) > s->opt.max_angular_speed)
            st = GS_SIM_EXPLODED;
    }
    for (int f = 0; f < GS_FOOT_COUNT; f++)
        if (!finite3(s->foot[f].force)) return GS_SIM_NONFINITE;
    return st;
}

gs_sim_status gs_sim_step(gs_sim *s)
{
    if (s->status != GS_SIM_OK) return s->status;
    sim_thread_ready();
    sim_readout(s);
    sim_collide(s);
    sim_apply_coord_forces(s);
    sim_update_motors(s);
    if (s->opt.solver_iterations > 0) dWorldQuickStep(s->world, s->opt.dt);
    else dWorldStep(s->world, s->opt.dt);
    project_planar(s);
    s->readout_valid = 0;
    s->time += s->opt.dt;
    sim_contact_forces(s);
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
    return e;
}

const char *gs_sim_joint_kind(const gs_sim *s, int j)
{
    static const char *names[] = { "merged", "fixed", "free", "planar", "hinge", "ball" };
    return names[s->joints[j].kind];
}
