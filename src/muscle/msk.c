/* msk.c: the musculoskeletal simulation: skeleton, muscles and stable-PD actuators coupled
 * once per physics step (see include/gaitsim/msk.h for the scheme). */
#include "gaitsim/msk.h"
#include "gaitsim/stiffness.h"
#include "base/mat3.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

struct gs_msk {
    const gs_model *m;
    gs_msk_options opt;
    gs_sim *sim;
    gs_muscles *mus;
    gs_kin *kin;
    gs_msk_status status;
    double *q, *qdot;        /* ncoord: state at the start of the step */
    double *mtu_length;      /* nmuscle: L at the start of the step (m) */
    double *prev_length;     /* nmuscle: L at the start of the previous step (m) */
    double *mtu_speed;       /* nmuscle: (L - prev_length) / dt (m/s) */
    int muscles_current;     /* 1 right after a reset: the muscle states are already at t */
    double *tendon_force;    /* nmuscle (N) */
    double *excitation;      /* nmuscle, in [0, 1] */
    double *pd_target;       /* nactuator (rad) */
    double *pd_matrix;       /* nactuator^2: LU of M + dt kd over the actuated coordinates */
    double *pd_rhs, *pd_x;   /* nactuator: stable-PD scratch */
    double *pd_torque;       /* nactuator (N m) */
    double *k_mtu;           /* nmuscle: muscle-tendon stiffness scratch (N/m) */
    double *body_wrench;     /* nbody x 6: path forces summed per body (N) and their moment
                                about the body's origin (N m), applied once per body */
    gs_msk_timing timing;
};

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

void gs_msk_options_default(gs_msk_options *o)
{
    memset(o, 0, sizeof *o);
    gs_sim_options_default(&o->sim);
    gs_muscle_options_default(&o->muscle);
    /* In the coupled simulation the muscles see the skeleton's jolts (contacts, falls) and
     * CVODE takes 10-25 internal steps per millisecond: rtol 1e-5 halves that cost
     * against 1e-6 for a force error near 3e-3 F_max (docs/muscles.md, bench_msk). */
    o->muscle.rtol = 1e-5;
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
    free(s->excitation); free(s->pd_target); free(s->pd_matrix); free(s->pd_rhs); free(s->pd_x); free(s->pd_torque); free(s->prev_length); free(s->body_wrench);
    free(s->k_mtu);
    free(s);
}

gs_msk *gs_msk_create(const gs_model *m, const gs_terrain *t, const gs_msk_options *o, char *err, size_t errsz)
{
    gs_msk *s = calloc(1, sizeof *s);
    if (!s) { snprintf(err, errsz, "out of memory"); return NULL; }
    s->m = m;
    if (o) s->opt = *o; else gs_msk_options_default(&s->opt);
    size_t nc = (size_t)m->ncoord + 1, nm = (size_t)m->nmuscle + 1, na = (size_t)m->nactuator + 1;
    s->q = calloc(nc, sizeof(double));
    s->qdot = calloc(nc, sizeof(double));
    s->mtu_length = calloc(nm, sizeof(double));
    s->mtu_speed = calloc(nm, sizeof(double));
    s->tendon_force = calloc(nm, sizeof(double));
    s->excitation = calloc(nm, sizeof(double));
    s->pd_target = calloc(na, sizeof(double));
    s->pd_matrix = calloc(na * na, sizeof(double));
    s->pd_rhs = calloc(na, sizeof(double));
    s->pd_x = calloc(na, sizeof(double));
    s->pd_torque = calloc(na, sizeof(double));
    s->prev_length = calloc(nm, sizeof(double));
    s->body_wrench = calloc((size_t)m->nbody * 6, sizeof(double));
    s->k_mtu = calloc(nm, sizeof(double));
    s->kin = gs_kin_create(m);
    if (!s->q || !s->qdot || !s->mtu_length || !s->mtu_speed || !s->tendon_force || !s->excitation || !s->pd_target ||
        !s->pd_matrix || !s->pd_rhs || !s->pd_x || !s->pd_torque || !s->prev_length || !s->body_wrench || !s->k_mtu || !s->kin) {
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
 * moving and conditional points) from its joints; muscle-tendon lengths. */
static void measure_paths(gs_msk *s)
{
    const gs_model *m = s->m;
    gs_kin *k = s->kin;
    gs_sim_state(s->sim, s->q, s->qdot);
    memcpy(k->q, s->q, (size_t)m->ncoord * sizeof *s->q);
    for (int b = 0; b < m->nbody; b++) gs_sim_body_pose(s->sim, b, &k->body[b]);
    gs_path_lengths(m, k);
    memcpy(s->prev_length, s->mtu_length, (size_t)m->nmuscle * sizeof *s->mtu_length);
    memcpy(s->mtu_length, k->mtu_length, (size_t)m->nmuscle * sizeof *s->mtu_length);
    for (int i = 0; i < m->nmuscle; i++) s->mtu_speed[i] = (s->mtu_length[i] - s->prev_length[i]) / s->opt.sim.dt;
}

/* A moving path point also slides in its body as its coordinates change; the tension
 * does work on that motion too, which no point force carries. Its share of -F dL/dq goes
 * to the coordinates directly (as OpenSim's GeometryPath does for MovingPathPoints):
 * Q_c = F (u_out - u_in) . R_B dloc/dq_c, u_in and u_out the unit vectors of the segments
 * arriving at and leaving the point. */
static void apply_moving_point_forces(gs_msk *s, int mus, double F)
{
    const gs_model *m = s->m;
    const gs_kin *k = s->kin;
    const gs_muscle *mu = &m->muscles[mus];
    int idx[256], n = 0;
    for (int p = mu->point_begin; p < mu->point_begin + mu->npoint && n < 256; p++)
        if (k->point_active[p]) idx[n++] = p;
    for (int a = 0; a < n; a++) {
        const gs_path_point *pt = &m->points[idx[a]];
        if (pt->type != GS_POINT_MOVING) continue;
        const double *pos = &k->point_pos[3 * idx[a]];
        double pull[3] = {0, 0, 0}; /* u_out - u_in: the direction the tension pulls the point */
        for (int side = -1; side <= 1; side += 2) {
            int b = a + side;
            if (b < 0 || b >= n) continue;
            const double *o = &k->point_pos[3 * idx[b]];
            double d[3] = {o[0] - pos[0], o[1] - pos[1], o[2] - pos[2]};
            double len = sqrt(gs_v3_dot(d, d));
            if (len > 0)
                for (int i = 0; i < 3; i++) pull[i] += d[i] / len;
        }
        double pull_local[3];
        gs_m3_tapply(k->body[pt->body].R, pull, pull_local);
        for (int i = 0; i < 3; i++) {
            int c = pt->loc_coord[i];
            if (c < 0) continue;
            gs_sim_add_coord_force(s->sim, c, F * pull_local[i] * gs_function_deriv(&pt->loc_fn[i], s->q[c]));
        }
    }
}

/* Adds force f (N), acting at point (m, ground), to body b's wrench about its origin. */
static void wrench_add(double *w, const double origin[3], const double f[3], const double point[3])
{
    double r[3] = {point[0] - origin[0], point[1] - origin[1], point[2] - origin[2]}, m[3];
    gs_v3_cross(r, f, m);
    for (int i = 0; i < 3; i++) { w[i] += f[i]; w[3 + i] += m[i]; }
}

/* Tendon force F_i along each path segment that joins two bodies, equal and opposite at
 * the segment's ends. The point forces are summed per body into a force at the body's
 * origin and a moment about it (the same wrench), so ODE gets two calls per body instead
 * of two per segment. */
static void apply_muscle_forces(gs_msk *s)
{
    const gs_model *m = s->m;
    const gs_kin *k = s->kin;
    double *W = s->body_wrench;
    memset(W, 0, (size_t)m->nbody * 6 * sizeof *W);
    for (int i = 0; i < m->nmuscle; i++) {
        const gs_muscle *mu = &m->muscles[i];
        double F = s->tendon_force[i];
        if (!(F > 0)) continue;
        apply_moving_point_forces(s, i, F);
        int prev = -1;
        for (int p = mu->point_begin; p < mu->point_begin + mu->npoint; p++) {
            if (!k->point_active[p]) continue;
            int ba = prev >= 0 ? m->points[prev].body : -1, bb = m->points[p].body;
            if (ba >= 0 && ba != bb) {
                const double *a = &k->point_pos[3 * prev], *b = &k->point_pos[3 * p];
                double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
                double len = sqrt(gs_v3_dot(u, u));
                if (len > 0) {
                    double fa[3] = {F * u[0] / len, F * u[1] / len, F * u[2] / len};
                    double fb[3] = {-fa[0], -fa[1], -fa[2]};
                    wrench_add(&W[6 * ba], k->body[ba].p, fa, a);
                    wrench_add(&W[6 * bb], k->body[bb].p, fb, b);
                }
            }
            prev = p;
        }
    }
    for (int b = 0; b < m->nbody; b++) {
        const double *w = &W[6 * b];
        if (w[0] == 0 && w[1] == 0 && w[2] == 0 && w[3] == 0 && w[4] == 0 && w[5] == 0) continue;
        gs_sim_add_force(s->sim, b, w, k->body[b].p);
        gs_sim_add_torque(s->sim, b, w + 3);
    }
}

/* Mass-matrix entry M_ij of coordinates ci, cj: the kinetic energy cross term of every
 * body both move (mass centre velocities w x c + v0, spins w). */
static double mass_matrix_entry(const gs_model *m, const gs_kin *k, int ci, int cj)
{
    double M = 0.0;
    for (int b = 0; b < m->nbody; b++) {
        if (!m->coord_moves_body[(size_t)ci * m->nbody + b] || !m->coord_moves_body[(size_t)cj * m->nbody + b]) continue;
        const gs_body *body = &m->bodies[b];
        double com[3], vi[3], vj[3], wi[3], wj[3];
        gs_kin_point(k, b, body->com, com);
        gs_v3_cross(&k->coord_w[3 * ci], com, vi);
        gs_v3_cross(&k->coord_w[3 * cj], com, vj);
        for (int d = 0; d < 3; d++) { vi[d] += k->coord_v0[3 * ci + d]; vj[d] += k->coord_v0[3 * cj + d]; }
        gs_m3_tapply(k->body[b].R, &k->coord_w[3 * ci], wi); /* spins in body axes */
        gs_m3_tapply(k->body[b].R, &k->coord_w[3 * cj], wj);
        const double *J = body->inertia; /* xx yy zz xy xz yz */
        double Jwj[3] = {J[0] * wj[0] + J[3] * wj[1] + J[4] * wj[2], J[3] * wj[0] + J[1] * wj[1] + J[5] * wj[2],
                         J[4] * wj[0] + J[5] * wj[1] + J[2] * wj[2]};
        M += body->mass * gs_v3_dot(vi, vj) + gs_v3_dot(wi, Jwj);
    }
    return M;
}

/* The mass-matrix block of the actuated coordinates at the current coordinates, plus
 * dt kd on its diagonal, factorised (LU without pivoting: it is symmetric positive definite). */
static void update_pd_matrix(gs_msk *s)
{
    const gs_model *m = s->m;
    int n = m->nactuator;
    if (!n) return;
    gs_kin_forward(m, s->kin, s->q);
    gs_kin_partials(m, s->kin);
    double dtkd = s->opt.sim.dt * s->opt.pd_kd, *A = s->pd_matrix;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++)
            A[i * n + j] = mass_matrix_entry(m, s->kin, m->actuators[i].coord, m->actuators[j].coord) + (i == j ? dtkd : 0.0);
    for (int p = 0; p < n; p++) {
        if (!(A[p * n + p] > 1e-12)) A[p * n + p] = 1e-12;
        for (int i = p + 1; i < n; i++) {
            double f = A[i * n + p] /= A[p * n + p];
            for (int j = p + 1; j < n; j++) A[i * n + j] -= f * A[p * n + j];
        }
    }
}

/* Stable PD (Tan et al. 2011, eq. 8-9): the gains act on the state one step ahead,
 *   tau = -kp (q + dt qdot - target) - kd (qdot + dt qddot),
 *   qddot = (M + dt kd)^-1 (-kp (q + dt qdot - target) - kd qdot),
 * with M the mass-matrix block of the actuated coordinates (the other forces left out of
 * the prediction); each torque then bounded by its actuator. */
static void apply_pd_torques(gs_msk *s)
{
    const gs_model *m = s->m;
    int n = m->nactuator;
    if (!n) return;
    double dt = s->opt.sim.dt, kp = s->opt.pd_kp, kd = s->opt.pd_kd;
    double *rhs = s->pd_rhs, *x = s->pd_x;
    const double *A = s->pd_matrix;
    for (int a = 0; a < n; a++) {
        int c = m->actuators[a].coord;
        rhs[a] = -kp * (s->q[c] + dt * s->qdot[c] - s->pd_target[a]) - kd * s->qdot[c];
    }
    for (int i = 0; i < n; i++) { /* forward substitution (unit lower) */
        x[i] = rhs[i];
        for (int j = 0; j < i; j++) x[i] -= A[i * n + j] * x[j];
    }
    for (int i = n - 1; i >= 0; i--) { /* back substitution */
        for (int j = i + 1; j < n; j++) x[i] -= A[i * n + j] * x[j];
        x[i] /= A[i * n + i];
    }
    for (int a = 0; a < n; a++) {
        const gs_coord_actuator *act = &m->actuators[a];
        double tau = rhs[a] - kd * dt * x[a];
        double hi = act->optimal_force * (isfinite(act->max_control) ? act->max_control : 1.0);
        double lo = act->optimal_force * (isfinite(act->min_control) ? act->min_control : -1.0);
        tau = tau > hi ? hi : tau < lo ? lo : tau;
        s->pd_torque[a] = tau;
        gs_sim_add_coord_force(s->sim, act->coord, tau);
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
    memcpy(s->prev_length, s->mtu_length, (size_t)m->nmuscle * sizeof *s->mtu_length);
    memset(s->mtu_speed, 0, (size_t)m->nmuscle * sizeof *s->mtu_speed);
    s->muscles_current = 1;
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
    update_pd_matrix(s);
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
    update_pd_matrix(s);
}

gs_msk_status gs_msk_step(gs_msk *s)
{
    if (s->status != GS_MSK_OK) return s->status;
    double t0 = now();
    measure_paths(s);
    double t1 = now(), t2 = t1;
    if (s->mus) {
        /* the muscles catch up with the skeleton over the step just taken, along the lengths
         * it went through (so the input is continuous from step to step) */
        if (!s->muscles_current &&
            gs_muscles_step(s->mus, s->prev_length, s->mtu_speed, s->excitation, s->opt.sim.dt) != 0) {
            s->status = GS_MSK_MUSCLE_FAILED;
            return s->status;
        }
        s->muscles_current = 0;
        gs_muscles_tendon_forces(s->mus, s->tendon_force);
        t2 = now();
        apply_muscle_forces(s);
    }
    apply_pd_torques(s);
    double t3 = now();
    s->status = from_sim(gs_sim_step(s->sim));
    double t4 = now();
    s->timing.geometry += t1 - t0;
    s->timing.muscles += t2 - t1;
    s->timing.forces += t3 - t2;
    s->timing.physics += t4 - t3;
    s->timing.steps++;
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
    return gs_joint_stiffness_at(m, s->kin, s->q, force, s->k_mtu, coords, n, K);
}

gs_msk_timing gs_msk_get_timing(const gs_msk *s) { return s->timing; }
