/* test_sim.c: the ODE world of a model against physics and the forward kinematics:
 * round trip pose -> world -> coordinates, a one-body pendulum's period and energy,
 * generalised forces, joint stops, a planar model kept in its plane, a clean stop on
 * a non-finite state. */
#include "gs_test.h"
#include "gaitsim/kinematics.h"
#include "gaitsim/model.h"
#include "gaitsim/rng.h"
#include "gaitsim/sim.h"

#include <ode/ode.h>
#include <pthread.h>
#include <stdlib.h>
#include <string.h>

static gs_model *load(const char *path)
{
    char err[512];
    gs_model *m = gs_model_load(path, NULL, err, sizeof err);
    if (!m) printf("  %s\n", err);
    return m;
}

/* Random pose within the coordinate ranges (rotations clipped to +-1.2 rad) and random
 * speeds; locked coordinates at their defaults. */
static void random_state(const gs_model *m, gs_rng *r, double *q, double *qd)
{
    for (int c = 0; c < m->ncoord; c++) {
        const gs_coordinate *C = &m->coords[c];
        double lo = C->range[0], hi = C->range[1];
        if (C->motion == GS_COORD_ROTATIONAL) { lo = fmax(lo, -1.2); hi = fmin(hi, 1.2); }
        q[c] = C->locked ? C->default_value : lo + (hi - lo) * gs_rng_uniform(r);
        qd[c] = C->locked ? 0.0 : 2.0 * gs_rng_normal(r);
    }
}

static void round_trip(const char *path)
{
    gs_model *m = load(path);
    CHECK(m != NULL, "load %s", path);
    if (!m) return;
    char err[512];
    gs_sim *s = gs_sim_create(m, NULL, NULL, err, sizeof err);
    CHECK(s != NULL, "create: %s", err);
    if (!s) { gs_model_free(m); return; }
    int n = m->ncoord;
    double *q = calloc(n, sizeof *q), *qd = calloc(n, sizeof *qd);
    double *q2 = calloc(n, sizeof *q2), *qd2 = calloc(n, sizeof *qd2);
    gs_kin *k = gs_kin_create(m);
    gs_rng r;
    gs_rng_seed(&r, 3, 0);
    double maxq = 0.0, maxqd = 0.0, maxp = 0.0;
    for (int trial = 0; trial < 50; trial++) {
        random_state(m, &r, q, qd);
        CHECK(gs_sim_reset(s, q, qd) == GS_SIM_OK, "reset");
        gs_sim_state(s, q2, qd2);
        for (int c = 0; c < n; c++) {
            maxq = fmax(maxq, fabs(q2[c] - q[c]));
            maxqd = fmax(maxqd, fabs(qd2[c] - qd[c]));
        }
        /* every body frame where the forward kinematics puts it */
        gs_kin_forward(m, k, q);
        for (int b = 0; b < m->nbody; b++) {
            gs_pose P;
            gs_sim_body_pose(s, b, &P);
            for (int i = 0; i < 3; i++) maxp = fmax(maxp, fabs(P.p[i] - k->body[b].p[i]));
            for (int i = 0; i < 9; i++) maxp = fmax(maxp, fabs(P.R[i] - k->body[b].R[i]));
        }
    }
    printf("  %s: max |dq| %.2e, max |dqdot| %.2e, max body pose error %.2e\n", m->name, maxq, maxqd, maxp);
    CHECK(maxq < 1e-9, "coordinates round trip: %g", maxq);
    CHECK(maxqd < 1e-9, "speeds round trip: %g", maxqd);
    CHECK(maxp < 1e-9, "body poses: %g", maxp);
    free(q); free(qd); free(q2); free(qd2);
    gs_kin_free(k);
    gs_sim_free(s);
    gs_model_free(m);
}

TEST(round_trip_fullbody92) { round_trip("models/fullbody92.osim"); }
TEST(round_trip_planar18) { round_trip("models/planar18.osim"); }
TEST(round_trip_gait2392) { round_trip("models/opensim/gait2392_thelen2003muscle.osim"); }

/* Complete elliptic integral of the first kind by the arithmetic-geometric mean. */
static double ellip_k(double k)
{
    double a = 1.0, b = sqrt(1.0 - k * k);
    for (int i = 0; i < 30; i++) { double t = 0.5 * (a + b); b = sqrt(a * b); a = t; }
    return M_PI / (2.0 * a);
}

/* The default options, or those with the iterative solver even for a one-body world
 * (which uses the direct one by default): the iterative solver must pass the same
 * physics. */
static gs_sim_options solver_options(int iterative)
{
    gs_sim_options o;
    gs_sim_options_default(&o);
    if (iterative) o.direct_max_bodies = 0;
    return o;
}

/* tests/models/pendulum.osim: m = 2 kg, L = 1 m, I_O = 2.002 kg m^2 (a point mass on a
 * massless rod: the hardest conditioning for an iterative solver). Released from rest at
 * 0.5 rad, the exact period is 4 sqrt(I_O / (m g L)) K(sin(0.25)). */
static void pendulum_period_and_energy(int iterative)
{
    gs_model *m = load("tests/models/pendulum.osim");
    CHECK(m != NULL, "load");
    if (!m) return;
    char err[512];
    gs_sim_options o = solver_options(iterative);
    gs_sim *s = gs_sim_create(m, NULL, &o, err, sizeof err);
    CHECK(s != NULL, "%s", err);
    if (!s) { gs_model_free(m); return; }
    CHECK(strcmp(gs_sim_solver(s), iterative ? "dWorldQuickStep" : "dWorldStep") == 0, "solver %s", gs_sim_solver(s));
    CHECK(strcmp(gs_sim_joint_kind(s, 0), "hinge") == 0, "pin joint is a hinge");
    const double th0 = 0.5, g = 9.80665, IO = 2.002, mgl = 2.0 * g * 1.0;
    double q = th0, qd = 0.0, prev_q = th0, crossings[16];
    int ncross = 0;
    gs_sim_reset(s, &q, &qd);
    double e0 = gs_sim_energy(s), emax_dev = 0.0;
    CHECK_NEAR(e0, 2.0 * g * (2.0 - cos(th0)), 1e-9, "potential energy at release (bob 2 - cos th0 m up)");
    for (int i = 0; i < 12000 && ncross < 16; i++) {
        gs_sim_step(s);
        gs_sim_state(s, &q, &qd);
        emax_dev = fmax(emax_dev, fabs(gs_sim_energy(s) - e0));
        if (prev_q > 0.0 && q <= 0.0) /* downward zero crossing, linearly interpolated */
            crossings[ncross++] = gs_sim_time(s) - 1e-3 * q / (q - prev_q);
        prev_q = q;
    }
    double period = (crossings[ncross - 1] - crossings[0]) / (ncross - 1);
    double exact = 4.0 * sqrt(IO / mgl) * ellip_k(sin(th0 / 2.0));
    double swing = mgl * (1.0 - cos(th0));
    printf("  %s: period %.5f s (exact %.5f), energy deviation %.2e J of %.3f J\n", gs_sim_solver(s), period, exact,
           emax_dev, swing);
    CHECK(ncross >= 5, "%d periods", ncross);
    CHECK_NEAR(period, exact, 1e-3 * exact, "period");
    CHECK(emax_dev < 5e-3 * swing, "energy conserved within 0.5 %% of the swing energy: %g J", emax_dev);
    gs_sim_free(s);
    gs_model_free(m);
}

TEST(pendulum_period_and_energy_direct) { pendulum_period_and_energy(0); }
TEST(pendulum_period_and_energy_iterative) { pendulum_period_and_energy(1); }

/* A generalised force holds the pendulum where gravity's moment m g L sin(th) balances
 * it: exactly with the direct solver (the default for one body), and within `tol` with
 * the iterative one, whose few sweeps leave the point mass's rod a little stretched. */
static void coordinate_force_balances_gravity(int iterative, double tol)
{
    gs_model *m = load("tests/models/pendulum.osim");
    if (!m) { CHECK(0, "load"); return; }
    char err[512];
    gs_sim_options o = solver_options(iterative);
    gs_sim *s = gs_sim_create(m, NULL, &o, err, sizeof err);
    double th = 0.7, qd = 0.0, tau = 2.0 * 9.80665 * sin(0.7);
    gs_sim_reset(s, &th, &qd);
    for (int i = 0; i < 500; i++) { gs_sim_add_coord_force(s, 0, tau); gs_sim_step(s); }
    gs_sim_state(s, &th, &qd);
    printf("  %s: held at %.9f rad\n", gs_sim_solver(s), th);
    CHECK_NEAR(th, 0.7, tol, "held at 0.7 rad");
    gs_sim_reset(s, NULL, NULL);
    for (int i = 0; i < 500; i++) { gs_sim_add_coord_force(s, 0, 0.5 * tau); gs_sim_step(s); }
    gs_sim_state(s, &th, &qd);
    CHECK(th > 0.1, "half the torque lifts it too: %g", th);
    gs_sim_free(s);
    gs_model_free(m);
}

TEST(coordinate_force_balances_gravity_direct) { coordinate_force_balances_gravity(0, 1e-6); }
TEST(coordinate_force_balances_gravity_iterative) { coordinate_force_balances_gravity(1, 1e-4); }

/* fullbody92 on a fixed pelvis, without gravity: a generalised force drives a hinge
 * coordinate (knee) or a ball-joint one (hip flexion) into its range's end, where the
 * stop holds; reaching the stop it pushes towards also shows the force's sign. */
static void drive_to_stop(const char *coord, double tau, const char *kind)
{
    gs_model *m = load("models/fullbody92.osim");
    if (!m) { CHECK(0, "load"); return; }
    m->gravity[1] = 0.0;
    gs_sim_options o;
    gs_sim_options_default(&o);
    o.fix_pelvis = 1;
    char err[512];
    gs_sim *s = gs_sim_create(m, NULL, &o, err, sizeof err);
    CHECK(s != NULL, "%s", err);
    if (!s) { gs_model_free(m); return; }
    int c = gs_model_coord(m, coord);
    CHECK(strcmp(gs_sim_joint_kind(s, m->coords[c].joint), kind) == 0, "%s is a %s", coord, kind);
    double *q = calloc(m->ncoord, sizeof *q), stop = tau > 0 ? m->coords[c].range[1] : m->coords[c].range[0];
    gs_model_default_q(m, q);
    q[gs_model_coord(m, "pelvis_ty")] = 2.0;
    gs_sim_reset(s, q, NULL);
    double worst = 0.0;
    for (int i = 0; i < 1000; i++) {
        gs_sim_add_coord_force(s, c, tau);
        gs_sim_step(s);
        gs_sim_state(s, q, NULL);
        if (i >= 600) worst = fmax(worst, fabs(q[c] - stop));
    }
    printf("  %s: within %.4f rad of its stop %.4f over the last 0.4 s\n", coord, worst, stop);
    CHECK(worst < 0.02, "%s held at its stop", coord);
    CHECK(gs_sim_status_now(s) == GS_SIM_OK, "status");
    free(q);
    gs_sim_free(s);
    gs_model_free(m);
}

TEST(joint_stops_hold)
{
    drive_to_stop("knee_angle_r", -10.0, "hinge");
    drive_to_stop("hip_flexion_r", -40.0, "ball");
}

/* planar18 falls and stays in its plane: pelvis z and its out-of-plane rotation stay 0. */
TEST(planar_model_stays_in_plane)
{
    gs_model *m = load("models/planar18.osim");
    if (!m) { CHECK(0, "load"); return; }
    char err[512];
    gs_sim *s = gs_sim_create(m, NULL, NULL, err, sizeof err);
    CHECK(s != NULL, "%s", err);
    if (!s) { gs_model_free(m); return; }
    CHECK(strcmp(gs_sim_joint_kind(s, 0), "planar") == 0, "planar root");
    double worst = 0.0;
    for (int i = 0; i < 1500; i++) {
        gs_sim_step(s);
        for (int b = 0; b < m->nbody; b++) {
            gs_pose P;
            gs_sim_body_pose(s, b, &P);
            /* body z axes stay along ground z: every joint turns about z */
            worst = fmax(worst, fabs(P.R[8] - 1.0));
        }
        gs_pose P;
        gs_sim_body_pose(s, 0, &P);
        worst = fmax(worst, fabs(P.p[2]));
    }
    CHECK(worst < 1e-6, "out-of-plane motion %g", worst);
    CHECK(gs_sim_status_now(s) == GS_SIM_OK, "status");
    gs_sim_free(s);
    gs_model_free(m);
}

/* A NaN load ends the run cleanly; an absurd one is reported as an explosion; reset recovers. */
TEST(non_finite_and_explosion)
{
    gs_model *m = load("tests/models/pendulum.osim");
    if (!m) { CHECK(0, "load"); return; }
    char err[512];
    gs_sim *s = gs_sim_create(m, NULL, NULL, err, sizeof err);
    gs_sim_add_coord_force(s, 0, NAN);
    CHECK(gs_sim_step(s) == GS_SIM_NONFINITE, "NaN load");
    CHECK(gs_sim_step(s) == GS_SIM_NONFINITE, "stays stopped");
    CHECK(gs_sim_reset(s, NULL, NULL) == GS_SIM_OK, "reset recovers");
    double huge[3] = { 0, 0, 1e9 };
    gs_sim_add_torque(s, 0, huge);
    CHECK(gs_sim_step(s) == GS_SIM_EXPLODED, "absurd torque explodes");
    double qnan = NAN;
    CHECK(gs_sim_reset(s, &qnan, NULL) == GS_SIM_NONFINITE, "NaN pose rejected");
    gs_sim_free(s);
    gs_model_free(m);
}

/* Speeds that are finite but overflow within one step (1e300 rad/s) make ODE fail its
 * own checks (a NaN quaternion in dNormalize4): the run ends as non-finite instead of an
 * abort, and after a reset the same world steps normally again. */
TEST(overflowing_state_ends_the_run_without_an_abort)
{
    gs_model *m = load("models/planar18.osim");
    if (!m) { CHECK(0, "load"); return; }
    char err[512];
    gs_sim *s = gs_sim_create(m, NULL, NULL, err, sizeof err);
    CHECK(s != NULL, "%s", err);
    if (!s) { gs_model_free(m); return; }
    double *q = calloc((size_t)m->ncoord, sizeof *q), *qd = calloc((size_t)m->ncoord, sizeof *qd);
    gs_model_default_q(m, q);
    for (int c = 0; c < m->ncoord; c++) qd[c] = 1e300;
    CHECK(gs_sim_reset(s, q, qd) == GS_SIM_OK, "finite speeds are accepted by reset");
    gs_sim_status st = GS_SIM_OK;
    for (int i = 0; i < 5 && st == GS_SIM_OK; i++) st = gs_sim_step(s);
    CHECK(st == GS_SIM_NONFINITE, "the run ends as non-finite (status %d)", (int)st);
    CHECK(gs_sim_step(s) == GS_SIM_NONFINITE, "and stays stopped");
    CHECK(gs_sim_reset(s, NULL, NULL) == GS_SIM_OK, "reset recovers");
    st = GS_SIM_OK;
    for (int i = 0; i < 200 && st == GS_SIM_OK; i++) st = gs_sim_step(s);
    CHECK(st == GS_SIM_OK, "the same world steps again after the reset (status %d)", (int)st);
    free(q); free(qd);
    gs_sim_free(s);
    gs_model_free(m);
}

/* Options left unset (zero over-relaxation) or out of range are refused with a reason. */
TEST(bad_solver_options_refused)
{
    gs_model *m = load("tests/models/pendulum.osim");
    if (!m) { CHECK(0, "load"); return; }
    char err[512] = "";
    gs_sim_options o;
    memset(&o, 0, sizeof o);
    o.dt = 1e-3;
    CHECK(gs_sim_create(m, NULL, &o, err, sizeof err) == NULL, "zeroed options refused");
    CHECK(strstr(err, "over-relaxation") != NULL, "reason: %s", err);
    gs_sim_options_default(&o);
    o.warm_start = 1.5;
    CHECK(gs_sim_create(m, NULL, &o, err, sizeof err) == NULL, "warm start 1.5 refused");
    gs_model_free(m);
}

/* Simulations in two threads, side by side, give the same trajectory as one alone. */
typedef struct { const gs_model *m; double q_end[64]; int ok; } thread_job;

static void *thread_run(void *arg)
{
    thread_job *job = arg;
    char err[512];
    gs_sim *s = gs_sim_create(job->m, NULL, NULL, err, sizeof err);
    if (!s) return NULL;
    for (int i = 0; i < 400; i++) gs_sim_step(s);
    gs_sim_state(s, job->q_end, NULL);
    job->ok = gs_sim_status_now(s) == GS_SIM_OK;
    gs_sim_free(s);
    return NULL;
}

TEST(threads_side_by_side)
{
    gs_model *m = load("models/planar18.osim");
    if (!m) { CHECK(0, "load"); return; }
    thread_job alone = { m, { 0 }, 0 }, jobs[2] = { { m, { 0 }, 0 }, { m, { 0 }, 0 } };
    thread_run(&alone);
    pthread_t t[2];
    for (int i = 0; i < 2; i++) pthread_create(&t[i], NULL, thread_run, &jobs[i]);
    for (int i = 0; i < 2; i++) pthread_join(t[i], NULL);
    double diff = 0.0, moved = 0.0;
    for (int c = 0; c < m->ncoord; c++) {
        moved = fmax(moved, fabs(alone.q_end[c] - m->coords[c].default_value));
        for (int i = 0; i < 2; i++) diff = fmax(diff, fabs(jobs[i].q_end[c] - alone.q_end[c]));
    }
    CHECK(alone.ok && jobs[0].ok && jobs[1].ok, "all ran");
    CHECK(moved > 1e-3, "the model moved: %g", moved);
    CHECK_NEAR(diff, 0.0, 0.0, "threads reproduce the lone run");
    gs_model_free(m);
}

/* The iterative solver shuffles its rows with random numbers; each sim draws its own
 * (libode's dRandInt is replaced, this program linking the archive): two fullbody92 sims
 * stepped in turn, with ODE's process-wide generator stirred in between, each match a
 * lone run bit for bit, and a reset replays the same trajectory. 20 sweeps a step:
 * libode 0.16 shuffles at sweeps 8, 16, ..., never at the default 5
 * (tests/test_ode_rand.c counts the draws, and checks the other link order). */
TEST(iterative_solver_reproducible)
{
    gs_model *m = load("models/fullbody92.osim");
    if (!m) { CHECK(0, "load"); return; }
    char err[512];
    gs_sim_options o;
    gs_sim_options_default(&o);
    o.solver_iterations = 20;
    gs_sim *a = gs_sim_create(m, NULL, &o, err, sizeof err), *b = gs_sim_create(m, NULL, &o, err, sizeof err);
    CHECK(a && b, "%s", err);
    if (!a || !b) { gs_sim_free(a); gs_sim_free(b); gs_model_free(m); return; }
    CHECK(strcmp(gs_sim_solver(a), "dWorldQuickStep") == 0, "fullbody92 steps with %s", gs_sim_solver(a));
    int n = m->ncoord;
    double *q0 = calloc(n, sizeof *q0), *q1 = calloc(n, sizeof *q1), *q2 = calloc(n, sizeof *q2);
    for (int i = 0; i < 300; i++) gs_sim_step(a);
    gs_sim_state(a, q0, NULL);
    gs_sim_reset(a, NULL, NULL);
    for (int i = 0; i < 300; i++) {
        dRandInt(7); /* other code drawing from ODE's generator */
        gs_sim_step(a);
        gs_sim_step(b);
    }
    gs_sim_state(a, q1, NULL);
    gs_sim_state(b, q2, NULL);
    double d1 = 0.0, d2 = 0.0, moved = 0.0;
    for (int c = 0; c < n; c++) {
        d1 = fmax(d1, fabs(q1[c] - q0[c]));
        d2 = fmax(d2, fabs(q2[c] - q0[c]));
        moved = fmax(moved, fabs(q0[c] - m->coords[c].default_value));
    }
    CHECK(moved > 1e-2, "the model moved: %g", moved);
    CHECK(d1 == 0.0 && d2 == 0.0, "interleaved runs differ from the lone one by %g and %g", d1, d2);
    free(q0); free(q1); free(q2);
    gs_sim_free(a);
    gs_sim_free(b);
    gs_model_free(m);
}

int main(void)
{
    RUN(pendulum_period_and_energy_direct);
    RUN(pendulum_period_and_energy_iterative);
    RUN(coordinate_force_balances_gravity_direct);
    RUN(coordinate_force_balances_gravity_iterative);
    RUN(joint_stops_hold);
    RUN(planar_model_stays_in_plane);
    RUN(non_finite_and_explosion);
    RUN(overflowing_state_ends_the_run_without_an_abort);
    RUN(threads_side_by_side);
    RUN(iterative_solver_reproducible);
    RUN(bad_solver_options_refused);
    RUN(round_trip_fullbody92);
    RUN(round_trip_planar18);
    RUN(round_trip_gait2392);
    return TEST_SUMMARY();
}
