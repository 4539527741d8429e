/* msk.c: the musculoskeletal simulation: skeleton, muscles and stable-PD actuators coupled
 * once per physics step (see include/gaitsim/msk.h for the scheme). */
#include "gaitsim/msk.h"
#include "gaitsim/stiffness.h"
#include "mat3.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

struct gs_msk {
    const gs_model *m;
    gs_msk_options opt;
    gs_sim *sim;
    gs_muscles *mus;
    gs_kin *kin;
    gs_msk_status status;
    double *q, *qdot;        /* ncoord: state at the start of the step */
    double *mtu_length;      /* nmuscle (m) */
    double *mtu_speed;       /* nmuscle (m/s) */
    double *tendon_force;    /* nmuscle (N) */
    double *excitation;      /* nmuscle, in [0, 1] */
    double *pd_target;       /* nactuator (rad) */
    double *pd_inertia;      /* nactuator: the mass matrix's diagonal entry (kg m^2) */
    double *pd_torque;       /* nactuator (N m) */
    double *point_vel;       /* npoint x 3: path point velocities (m/s) */
    double *k_mtu;           /* nmuscle: muscle-tendon stiffness scratch (N/m) */
};

void gs_msk_default_options(gs_msk_options *o)
{
    memset(o, 0, sizeof *o);
    gs_sim_default_options(&o->sim);
    gs_muscle_options_default(&o->muscle);
    o->pd_kp = 300.0;
    o->pd_kd = 20.0;
}

const char *gs_msk_status_text(gs_msk_status st)
{
    switch (st) {
    case GS_MSK_OK: return "ok";
    case GS_MSK_SKELETON_NONFINITE: return "unstable: non-finite skeleton state";
    case GS_MSK_SKELETON_EXPLODED: return "unstable: skeleton exploded";
    case GS_MSK_MUSCLE_FAILED: return "unstable: muscle integration failed";
    }
    return "unknown";
}

void gs_msk_free(gs_msk *s)
{
    if (!s) return;
    gs_sim_free(s->sim);
    gs_muscles_free(s->mus);
    gs_kin_free(s->kin);
    free(s->q); free(s->qdot); free(s->mtu_length); free(s->mtu_speed); free(s->tendon_force);
    free(s->excitation); free(s->pd_target); free(s->pd_inertia); free(s->pd_torque); free(s->point_vel);
    free(s->k_mtu);
    free(s);
}

gs_msk *gs_msk_create(const gs_model *m, const gs_terrain *t, const gs_msk_options *o, char *err, size_t errsz)
{
    gs_msk *s = calloc(1, sizeof *s);
    if (!s) { snprintf(err, errsz, "out of memory"); return NULL; }
    s->m = m;
    if (o) s->opt = *o; else gs_msk_default_options(&s->opt);
    size_t nc = (size_t)m->ncoord + 1, nm = (size_t)m->nmuscle + 1, na = (size_t)m->nactuator + 1;
    s->q = calloc(nc, sizeof(double));
    s->qdot = calloc(nc, sizeof(double));
    s->mtu_length = calloc(nm, sizeof(double));
    s->mtu_speed = calloc(nm, sizeof(double));
    s->tendon_force = calloc(nm, sizeof(double));
    s->excitation = calloc(nm, sizeof(double));
    s->pd_target = calloc(na, sizeof(double));
    s->pd_inertia = calloc(na, sizeof(double));
    s->pd_torque = calloc(na, sizeof(double));
    s->point_vel = calloc(3 * (size_t)m->npoint + 1, sizeof(double));
    s->k_mtu = calloc(nm, sizeof(double));
    s->kin = gs_kin_alloc(m);
    if (!s->q || !s->qdot || !s->mtu_length || !s->mtu_speed || !s->tendon_force || !s->excitation || !s->pd_target ||
        !s->pd_inertia || !s->pd_torque || !s->point_vel || !s->k_mtu || !s->kin) {
        snprintf(err, errsz, "out of memory");
        gs_msk_free(s);
        return NULL;
    }
    s->sim = gs_sim_create(m, t, &s->opt.sim, err, errsz);
    if (!s->sim) { gs_msk_free(s); return NULL; }
    if (m->nmuscle) {
        s->mus = gs_muscles_create(m, &s->opt.muscle, err, errsz);
        if (!s->mus) { gs_msk_free(s); return NULL; }
    }
    return s;
}

/* Path geometry of the current ODE state: body poses from the sim, coordinates (for
 * moving and conditional points) from its joints; lengths and lengthening speeds. */
static void measure_paths(gs_msk *s)
{
    const gs_model *m = s->m;
    gs_kin *k = s->kin;
    gs_sim_state(s->sim, s->q, s->qdot);
    memcpy(k->q, s->q, (size_t)m->ncoord * sizeof *s->q);
    for (int b = 0; b < m->nbody; b++) gs_sim_body_pose(s->sim, b, &k->body[b]);
    gs_path_lengths(m, k);
    for (int i = 0; i < m->nmuscle; i++) {
        const gs_muscle *mu = &m->muscles[i];
        const double *prev = NULL, *prev_v = NULL;
        double V = 0.0;
        for (int p = mu->point_begin; p < mu->point_begin + mu->npoint; p++) {
            if (!k->point_active[p]) continue;
            const gs_path_point *pt = &m->points[p];
            double *pos = &k->point_pos[3 * p], *vel = &s->point_vel[3 * p];
            gs_sim_point_velocity(s->sim, pt->body, pos, vel);
            if (pt->type == GS_POINT_MOVING) {
                /* the point also slides in its body as its coordinates change */
                double dl[3] = {0, 0, 0}, dv[3];
                for (int d = 0; d < 3; d++)
                    if (pt->loc_coord[d] >= 0)
                        dl[d] = gs_function_deriv(&pt->loc_fn[d], s->q[pt->loc_coord[d]]) * s->qdot[pt->loc_coord[d]];
                gs_m3_apply(k->body[pt->body].R, dl, dv);
                for (int d = 0; d < 3; d++) vel[d] += dv[d];
            }
            if (prev) {
                double u[3] = {pos[0] - prev[0], pos[1] - prev[1], pos[2] - prev[2]};
                double len = sqrt(gs_v3_dot(u, u));
                if (len > 0)
                    V += ((vel[0] - prev_v[0]) * u[0] + (vel[1] - prev_v[1]) * u[1] + (vel[2] - prev_v[2]) * u[2]) / len;
            }
            prev = pos;
            prev_v = vel;
        }
        s->mtu_length[i] = k->mtu_length[i];
        s->mtu_speed[i] = V;
    }
}

/* Tendon force F_i along each path segment that joins two bodies. */
static void apply_muscle_forces(gs_msk *s)
{
    const gs_model *m = s->m;
    const gs_kin *k = s->kin;
    for (int i = 0; i < m->nmuscle; i++) {
        const gs_muscle *mu = &m->muscles[i];
        double F = s->tendon_force[i];
        if (!(F > 0)) continue;
        int prev = -1;
        for (int p = mu->point_begin; p < mu->point_begin + mu->npoint; p++) {
            if (!k->point_active[p]) continue;
            if (prev >= 0 && m->points[prev].body != m->points[p].body) {
                const double *a = &k->point_pos[3 * prev], *b = &k->point_pos[3 * p];
                double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
                double len = sqrt(gs_v3_dot(u, u));
                if (len > 0) {
                    double fa[3] = {F * u[0] / len, F * u[1] / len, F * u[2] / len};
                    double fb[3] = {-fa[0], -fa[1], -fa[2]};
                    gs_sim_add_force(s->sim, m->points[prev].body, fa, a);
                    gs_sim_add_force(s->sim, m->points[p].body, fb, b);
                }
            }
            prev = p;
        }
    }
}

/* Diagonal entry of the mass matrix for coordinate c: the kinetic energy per unit
 * squared speed of every body c moves (mass centre velocity w x c + v0, spin w). */
static double coordinate_inertia(const gs_model *m, const gs_kin *k, int c)
{
    const double *w = &k->coord_w[3 * c], *v0 = &k->coord_v0[3 * c];
    double I = 0.0;
    for (int b = 0; b < m->nbody; b++) {
        if (!m->coord_moves_body[(size_t)c * m->nbody + b]) continue;
        const gs_body *body = &m->bodies[b];
        double com[3], v[3], wl[3];
        gs_kin_point(k, b, body->com, com);
        gs_v3_cross(w, com, v);
        for (int d = 0; d < 3; d++) v[d] += v0[d];
        gs_m3_tapply(k->body[b].R, w, wl); /* spin in body axes */
        const double *J = body->inertia;   /* xx yy zz xy xz yz */
        double Jw[3] = {J[0] * wl[0] + J[3] * wl[1] + J[4] * wl[2], J[3] * wl[0] + J[1] * wl[1] + J[5] * wl[2],
                        J[4] * wl[0] + J[5] * wl[1] + J[2] * wl[2]};
        I += body->mass * gs_v3_dot(v, v) + gs_v3_dot(wl, Jw);
    }
    return I;
}

static void update_pd_inertia(gs_msk *s)
{
    const gs_model *m = s->m;
    if (!m->nactuator) return;
    gs_kin_forward(m, s->kin, s->q);
    gs_kin_partials(m, s->kin);
    for (int a = 0; a < m->nactuator; a++) s->pd_inertia[a] = coordinate_inertia(m, s->kin, m->actuators[a].coord);
}

/* Stable PD (Tan et al. 2011): the torque that the gains would give one step ahead,
 * tau = -kp (q + dt qdot - target) - kd (qdot + dt qddot), with qddot = tau / I from the
 * coordinate's own inertia, solved for tau. */
static void apply_pd_torques(gs_msk *s)
{
    const gs_model *m = s->m;
    double dt = s->opt.sim.dt, kp = s->opt.pd_kp, kd = s->opt.pd_kd;
    for (int a = 0; a < m->nactuator; a++) {
        const gs_coord_actuator *act = &m->actuators[a];
        int c = act->coord;
        double I = s->pd_inertia[a] > 1e-9 ? s->pd_inertia[a] : 1e-9;
        double tau = (-kp * (s->q[c] + dt * s->qdot[c] - s->pd_target[a]) - kd * s->qdot[c]) / (1.0 + dt * kd / I);
        double hi = act->optimal_force * (isfinite(act->max_control) ? act->max_control : 1.0);
        double lo = act->optimal_force * (isfinite(act->min_control) ? act->min_control : -1.0);
        tau = tau > hi ? hi : tau < lo ? lo : tau;
        s->pd_torque[a] = tau;
        gs_sim_add_coord_force(s->sim, c, tau);
    }
}

static gs_msk_status from_sim(gs_sim_status st)
{
    return st == GS_SIM_OK ? GS_MSK_OK : st == GS_SIM_NONFINITE ? GS_MSK_SKELETON_NONFINITE : GS_MSK_SKELETON_EXPLODED;
}

gs_msk_status gs_msk_reset(gs_msk *s, const double *q, const double *qdot, const double *activation)
{
    const gs_model *m = s->m;
    s->status = from_sim(gs_sim_reset(s->sim, q, qdot));
    if (s->status != GS_MSK_OK) return s->status;
    measure_paths(s);
    if (s->mus) {
        if (s->opt.init_equilibrium) gs_muscles_init_equilibrium(s->mus, s->mtu_length, activation);
        else gs_muscles_init_optimal(s->mus, s->mtu_length, activation);
        for (int i = 0; i < m->nmuscle; i++) s->excitation[i] = gs_muscles_activation(s->mus, i);
        gs_muscles_tendon_forces(s->mus, s->tendon_force);
    }
    for (int a = 0; a < m->nactuator; a++) {
        s->pd_target[a] = s->q[m->actuators[a].coord];
        s->pd_torque[a] = 0.0;
    }
    update_pd_inertia(s);
    return s->status;
}

void gs_msk_set_excitation(gs_msk *s, const double *u)
{
    for (int i = 0; i < s->m->nmuscle; i++) {
        double v = u[i];
        s->excitation[i] = v > 1.0 ? 1.0 : v >= 0.0 ? v : 0.0; /* NaN -> 0 */
    }
}

void gs_msk_set_pd_targets(gs_msk *s, const double *target)
{
    for (int a = 0; a < s->m->nactuator; a++) s->pd_target[a] = isfinite(target[a]) ? target[a] : s->pd_target[a];
    update_pd_inertia(s);
}

gs_msk_status gs_msk_step(gs_msk *s)
{
    if (s->status != GS_MSK_OK) return s->status;
    measure_paths(s);
    if (s->mus) {
        if (gs_muscles_step(s->mus, s->mtu_length, s->mtu_speed, s->excitation, s->opt.sim.dt) != 0) {
            s->status = GS_MSK_MUSCLE_FAILED;
            return s->status;
        }
        gs_muscles_tendon_forces(s->mus, s->tendon_force);
        apply_muscle_forces(s);
    }
    apply_pd_torques(s);
    s->status = from_sim(gs_sim_step(s->sim));
    return s->status;
}

gs_msk_status gs_msk_status_now(const gs_msk *s) { return s->status; }
gs_sim *gs_msk_sim(gs_msk *s) { return s->sim; }
gs_muscles *gs_msk_muscles(gs_msk *s) { return s->mus; }
const gs_model *gs_msk_model(const gs_msk *s) { return s->m; }
const double *gs_msk_q(const gs_msk *s) { return s->q; }
const double *gs_msk_qdot(const gs_msk *s) { return s->qdot; }
const double *gs_msk_mtu_length(const gs_msk *s) { return s->mtu_length; }
const double *gs_msk_mtu_speed(const gs_msk *s) { return s->mtu_speed; }
const double *gs_msk_tendon_force(const gs_msk *s) { return s->tendon_force; }
const double *gs_msk_pd_torque(const gs_msk *s) { return s->pd_torque; }
gs_kin *gs_msk_kin(gs_msk *s) { return s->kin; }

int gs_msk_joint_stiffness(gs_msk *s, const int *coords, int n, double *K)
{
    const gs_model *m = s->m;
    if (!s->mus) {
        for (int j = 0; j < n; j++) K[j] = 0.0;
        return 0;
    }
    double *force = s->tendon_force;
    for (int i = 0; i < m->nmuscle; i++) {
        gs_thelen_eval ev;
        gs_muscles_evaluate(s->mus, i, s->excitation[i], &ev);
        force[i] = ev.tendon_force;
        s->k_mtu[i] = ev.mtu_stiffness;
    }
    gs_sim_state(s->sim, s->q, s->qdot);
    gs_kin_forward(m, s->kin, s->q);
    gs_kin_partials(m, s->kin);
    gs_path_lengths(m, s->kin);
    return gs_joint_stiffness_at(m, s->kin, s->q, force, s->k_mtu, coords, n, K);
}
