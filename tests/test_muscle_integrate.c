/* test_muscle_integrate.c: the analytic muscle Jacobian against finite differences, the
 * CVODE integration of muscle states against an independent fine explicit RK4 written
 * here, the two Jacobian layouts against each other, the default (history-keeping)
 * integrator against the original one at tight tolerance, failure reporting, and
 * independent integrators in parallel threads. */
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "gs_test.h"
#include "gs_muscle_fixture.h"
#include "gaitsim/muscle.h"

#include <cvode/cvode.h> /* flag values */

#define DT 1e-3 /* physics step (s) */

static gs_model model; /* Gait2392's 92 muscles */

/* Prescribed MTU length of muscle i at time t: a walking-like swing about the length
 * where fiber and tendon are near optimal and slack, plus a faster ripple. */
static double prescribed_length(const gs_muscle *m, int i, double t)
{
    double L0 = 1.02 * m->optimal_fiber_length * cos(m->pennation_angle) + 1.03 * m->tendon_slack_length;
    double amp = 0.15 * m->optimal_fiber_length;
    return L0 + amp * sin(2 * M_PI * 1.1 * t + 0.3 * i) + 0.1 * amp * sin(2 * M_PI * 9.0 * t);
}

/* Excitation pattern: low, a burst, then a moderate level. */
static double prescribed_excitation(int i, double t)
{
    double t0 = 0.04 + 0.001 * (i % 7);
    return t < t0 ? 0.05 : (t < t0 + 0.08 ? 0.9 : 0.2);
}

/* Reference: classical RK4 with `sub` substeps per physics step, on the same
 * piecewise-linear MTU length (chord between step ends) and held excitation. */
static void rk4_step(const gs_thelen *p, double x[2], double u, double L0, double V, int sub)
{
    double h = DT / sub;
    for (int s = 0; s < sub; s++) {
        double t = s * h, k[4][2], y[2];
        gs_thelen_derivative(p, x[0], x[1], u, L0 + V * t, &k[0][0], &k[0][1]);
        for (int j = 0; j < 2; j++) y[j] = x[j] + 0.5 * h * k[0][j];
        gs_thelen_derivative(p, y[0], y[1], u, L0 + V * (t + 0.5 * h), &k[1][0], &k[1][1]);
        for (int j = 0; j < 2; j++) y[j] = x[j] + 0.5 * h * k[1][j];
        gs_thelen_derivative(p, y[0], y[1], u, L0 + V * (t + 0.5 * h), &k[2][0], &k[2][1]);
        for (int j = 0; j < 2; j++) y[j] = x[j] + h * k[2][j];
        gs_thelen_derivative(p, y[0], y[1], u, L0 + V * (t + h), &k[3][0], &k[3][1]);
        for (int j = 0; j < 2; j++) x[j] += h / 6 * (k[0][j] + 2 * k[1][j] + 2 * k[2][j] + k[3][j]);
    }
}

/* One muscle, 0.3 s, CVODE at tight tolerances against RK4 at 1 us. */
static void one_muscle_vs_rk4(const char *name, gs_muscle_layout layout, int restart)
{
    int i = fixture_muscle_index(&model, name);
    CHECK(i >= 0, "muscle %s", name);
    if (i < 0) return;
    gs_model one = {0};
    one.nmuscle = 1;
    one.muscles = &model.muscles[i];
    gs_muscle_options opt;
    gs_muscle_options_default(&opt);
    opt.rtol = 1e-11;
    opt.atol_activation = 1e-13;
    opt.atol_fiber_length = 1e-14;
    opt.layout = layout;
    opt.restart_each_step = restart;
    char err[256];
    gs_muscles *g = gs_muscles_create(&one, &opt, err, sizeof err);
    CHECK(g != NULL, "create: %s", err);
    if (!g) return;
    const gs_thelen *p = gs_muscles_params(g, 0);
    double L = prescribed_length(one.muscles, i, 0), a0 = 0.05;
    gs_muscles_init_equilibrium(g, &L, &a0);
    double x[2] = {gs_muscles_activation(g, 0), gs_muscles_fiber_length(g, 0)};
    double worst_a = 0, worst_l = 0, worst_f = 0, lmin = 1e9, lmax = 0;
    int nsteps = 300;
    for (int k = 0; k < nsteps; k++) {
        double t = k * DT, L0 = prescribed_length(one.muscles, i, t);
        double V = (prescribed_length(one.muscles, i, t + DT) - L0) / DT;
        double u = prescribed_excitation(i, t);
        int flag = gs_muscles_step(g, &L0, &V, &u, DT);
        CHECK(flag == 0, "%s step %d: flag %d", name, k, flag);
        if (flag) break;
        rk4_step(p, x, u, L0, V, 1000);
        double a = gs_muscles_activation(g, 0), l = gs_muscles_fiber_length(g, 0), F;
        gs_muscles_tendon_forces(g, &F);
        double Fref = gs_thelen_tendon_force(p, x[1], L0 + V * DT);
        worst_a = fmax(worst_a, fabs(a - x[0]) / fabs(x[0]));
        worst_l = fmax(worst_l, fabs(l - x[1]) / fabs(x[1]));
        worst_f = fmax(worst_f, fabs(F - Fref) / p->max_isometric_force);
        lmin = fmin(lmin, l);
        lmax = fmax(lmax, l);
    }
    CHECK(worst_a < 1e-6, "%s: activation relative error %.3g", name, worst_a);
    CHECK(worst_l < 1e-6, "%s: fiber length relative error %.3g", name, worst_l);
    CHECK(worst_f < 1e-6, "%s: tendon force error %.3g of max isometric force", name, worst_f);
    /* The history must exercise the dynamics, not sit still. */
    CHECK((lmax - lmin) / p->optimal_fiber_length > 0.05, "%s: fiber length range %g..%g", name, lmin, lmax);
    gs_muscle_stats st = gs_muscles_get_stats(g);
    printf("  %s (%s, %s): worst relative error a %.2g, l_M %.2g, force %.2g F_max; %ld CVODE steps\n", name,
           layout == GS_MUSCLE_LAYOUT_BANDED ? "banded" : "per-muscle", restart ? "ReInit" : "continue", worst_a, worst_l, worst_f,
           st.cv_steps);
    gs_muscles_free(g);
}

TEST(one_muscle_matches_rk4_banded)
{
    one_muscle_vs_rk4("soleus_r", GS_MUSCLE_LAYOUT_BANDED, 1);
    one_muscle_vs_rk4("glut_med1_r", GS_MUSCLE_LAYOUT_BANDED, 0);
}

TEST(one_muscle_matches_rk4_per_muscle)
{
    one_muscle_vs_rk4("vas_int_r", GS_MUSCLE_LAYOUT_PER_MUSCLE, 1);
    one_muscle_vs_rk4("tib_ant_r", GS_MUSCLE_LAYOUT_PER_MUSCLE, 0);
}

/* Runs all 92 muscles for nsteps with the prescribed histories; final states into x (2n). */
/* The prescribed run of every muscle over nsteps; with `repeats` > 1 the same object runs
 * it that many times, each from a fresh init, and x holds the last run's end state. */
static int run_all_repeated(gs_muscle_layout layout, double rtol, int nsteps, int repeats, double *x,
                            gs_muscle_stats *stats)
{
    gs_muscle_options opt;
    gs_muscle_options_default(&opt);
    opt.layout = layout;
    opt.rtol = rtol;
    opt.atol_activation = 1e-3 * rtol;
    opt.atol_fiber_length = 1e-5 * rtol;
    char err[256];
    gs_muscles *g = gs_muscles_create(&model, &opt, err, sizeof err);
    if (!g) return -1;
    int n = model.nmuscle, flag = 0;
    double L[128], V[128], u[128];
    for (int rep = 0; rep < repeats && !flag; rep++) {
        for (int i = 0; i < n; i++) L[i] = prescribed_length(&model.muscles[i], i, 0);
        gs_muscles_init_equilibrium(g, L, NULL);
        for (int k = 0; k < nsteps && !flag; k++) {
            double t = k * DT;
            for (int i = 0; i < n; i++) {
                L[i] = prescribed_length(&model.muscles[i], i, t);
                V[i] = (prescribed_length(&model.muscles[i], i, t + DT) - L[i]) / DT;
                u[i] = prescribed_excitation(i, t);
            }
            flag = gs_muscles_step(g, L, V, u, DT);
        }
    }
    for (int i = 0; i < n; i++) {
        x[2 * i] = gs_muscles_activation(g, i);
        x[2 * i + 1] = gs_muscles_fiber_length(g, i);
    }
    if (stats) *stats = gs_muscles_get_stats(g);
    gs_muscles_free(g);
    return flag;
}

static int run_all(gs_muscle_layout layout, double rtol, int nsteps, double *x, gs_muscle_stats *stats)
{
    return run_all_repeated(layout, rtol, nsteps, 1, x, stats);
}

/* An object initialised again after a run behaves bit for bit as a fresh one (nothing of
 * the previous episode, such as CVODE's step-size hint, carries over), so a reused
 * training environment does not depend on its history. */
TEST(reinitialised_object_equals_a_fresh_one)
{
    double fresh[256], reused[256];
    int f1 = run_all(GS_MUSCLE_LAYOUT_BANDED, 1e-6, 60, fresh, NULL);
    int f2 = run_all_repeated(GS_MUSCLE_LAYOUT_BANDED, 1e-6, 60, 2, reused, NULL);
    CHECK(f1 == 0 && f2 == 0, "flags %d %d", f1, f2);
    CHECK(memcmp(fresh, reused, 2 * (size_t)model.nmuscle * sizeof(double)) == 0,
          "a second run on the same object differs from a run on a fresh object");
}

TEST(layouts_agree_on_all_muscles)
{
    double xb[256], xp[256];
    gs_muscle_stats sb, sp;
    int fb = run_all(GS_MUSCLE_LAYOUT_BANDED, 1e-9, 200, xb, &sb);
    int fp = run_all(GS_MUSCLE_LAYOUT_PER_MUSCLE, 1e-9, 200, xp, &sp);
    CHECK(fb == 0 && fp == 0, "flags %d %d", fb, fp);
    double worst = 0;
    for (int j = 0; j < 2 * model.nmuscle; j++) worst = fmax(worst, fabs(xb[j] - xp[j]) / fabs(xp[j]));
    CHECK(worst < 1e-6, "banded and per-muscle differ by %.3g relative", worst);
    printf("  92 muscles, 200 steps: layouts differ by %.2g; CVODE steps banded %ld, per-muscle %ld "
           "(sum over muscles); muscle RHS evaluations %ld vs %ld\n",
           worst, sb.cv_steps, sp.cv_steps, sb.rhs_evals, sp.rhs_evals);
}

/* Excitations as a 100 Hz controller gives them (the paper's control rate): all muscles
 * change together every 10 ms, by up to 0.9. */
static double controller_excitation(int i, double t)
{
    int c = (int)floor(t / 0.01 + 1e-9);
    return 0.05 + 0.9 * fabs(sin(1.7 * c + 0.5 * i));
}

/* Tendon forces of all 92 muscles over nsteps with options o, the prescribed MTU lengths
 * and controller_excitation; F: nsteps x n. Returns the first failing flag or 0. */
static int forces_over_run(const gs_muscle_options *o, int nsteps, double *F)
{
    char err[256];
    gs_muscles *g = gs_muscles_create(&model, o, err, sizeof err);
    if (!g) return -1;
    int n = model.nmuscle, flag = 0;
    double L[128], V[128], u[128];
    for (int i = 0; i < n; i++) L[i] = prescribed_length(&model.muscles[i], i, 0);
    gs_muscles_init_equilibrium(g, L, NULL);
    for (int k = 0; k < nsteps && !flag; k++) {
        double t = k * DT;
        for (int i = 0; i < n; i++) {
            L[i] = prescribed_length(&model.muscles[i], i, t);
            V[i] = (prescribed_length(&model.muscles[i], i, t + DT) - L[i]) / DT;
            u[i] = controller_excitation(i, t);
        }
        flag = gs_muscles_step(g, L, V, u, DT);
        gs_muscles_tendon_forces(g, F + (size_t)k * n);
    }
    gs_muscles_free(g);
    return flag;
}

static double worst_force_error(const double *F, const double *ref, int nsteps)
{
    double worst = 0;
    for (int k = 0; k < nsteps; k++)
        for (int i = 0; i < model.nmuscle; i++)
            worst = fmax(worst, fabs(F[k * model.nmuscle + i] - ref[k * model.nmuscle + i]) /
                                    model.muscles[i].max_isometric_force);
    return worst;
}

/* The default integrator (CVODE's history kept across physics steps, analytic Jacobian,
 * block solver, compiled vector operations, per-muscle error norm) against the original
 * one (CVodeReInit every step, finite-difference Jacobian, SUNDIALS' band LU and vector
 * operations, WRMS norm over all states) at rtol 1e-10: within 1e-3 F_max at the default
 * tolerance, and converging to the same solution (1e-5 F_max) at rtol 1e-9. */
TEST(history_mode_matches_reference)
{
    enum { NSTEPS = 200 };
    int n = model.nmuscle;
    double *ref = malloc(sizeof(double) * NSTEPS * n), *F = malloc(sizeof(double) * NSTEPS * n);
    gs_muscle_options o;
    gs_muscle_options_default(&o);
    o.restart_each_step = 1;
    o.finite_difference_jacobian = 1;
    o.linear_solver = GS_MUSCLE_SOLVER_BAND;
    o.library_vector_ops = 1;
    o.wrms_norm_over_all = 1;
    o.rtol = 1e-10;
    o.atol_activation = 1e-12;
    o.atol_fiber_length = 1e-13;
    CHECK(forces_over_run(&o, NSTEPS, ref) == 0, "reference run");
    gs_muscle_options_default(&o);
    CHECK(o.restart_each_step == 0 && o.rtol == 1e-6, "defaults: history kept, rtol 1e-6");
    CHECK(forces_over_run(&o, NSTEPS, F) == 0, "default run");
    double e_default = worst_force_error(F, ref, NSTEPS);
    CHECK(e_default < 1e-3, "default options: force error %.3g F_max", e_default);
    o.rtol = 1e-9;
    o.atol_activation = 1e-11;
    o.atol_fiber_length = 1e-12;
    CHECK(forces_over_run(&o, NSTEPS, F) == 0, "tight run");
    double e_tight = worst_force_error(F, ref, NSTEPS);
    CHECK(e_tight < 1e-5, "history mode at rtol 1e-9: force error %.3g F_max", e_tight);
    printf("  92 muscles, %d steps, 100 Hz excitations: force error %.2g F_max (defaults), %.2g (rtol 1e-9)\n",
           NSTEPS, e_default, e_tight);
    free(ref);
    free(F);
}

/* A non-finite MTU length ends the run as unstable with CVODE's flag and message; the
 * states keep their last good values; nothing crashes; an init restarts it. */
TEST(failure_is_reported_not_a_crash)
{
    for (int lay = 0; lay < 2; lay++) {
        gs_muscle_options opt;
        gs_muscle_options_default(&opt);
        opt.layout = lay ? GS_MUSCLE_LAYOUT_PER_MUSCLE : GS_MUSCLE_LAYOUT_BANDED;
        char err[256];
        gs_muscles *g = gs_muscles_create(&model, &opt, err, sizeof err);
        CHECK(g != NULL, "create: %s", err);
        if (!g) return;
        int n = model.nmuscle;
        double L[128], V[128] = {0}, u[128], F[128];
        for (int i = 0; i < n; i++) L[i] = prescribed_length(&model.muscles[i], i, 0), u[i] = 0.3;
        gs_muscles_init_equilibrium(g, L, NULL);
        CHECK(gs_muscles_step(g, L, V, u, DT) == 0, "a good step");
        double a5 = gs_muscles_activation(g, 5), l5 = gs_muscles_fiber_length(g, 5);
        L[5] = NAN;
        int flag = gs_muscles_step(g, L, V, u, DT);
        const char *msg = NULL;
        CHECK(flag < 0, "NaN length: flag %d", flag);
        CHECK(gs_muscles_status(g, &msg) == flag && msg && msg[0], "status %d, message '%s'",
              gs_muscles_status(g, NULL), msg ? msg : "(null)");
        printf("  %s: unstable: %s\n", lay ? "per-muscle" : "banded", msg ? msg : "");
        CHECK(gs_muscles_activation(g, 5) == a5 && gs_muscles_fiber_length(g, 5) == l5,
              "states restored to the last good step");
        L[5] = prescribed_length(&model.muscles[5], 5, 0);
        CHECK(gs_muscles_step(g, L, V, u, DT) == flag, "stays unstable until an init");
        gs_muscles_tendon_forces(g, F);
        for (int i = 0; i < n; i++) CHECK(isfinite(F[i]), "force %d finite", i);
        gs_muscles_init_optimal(g, L, NULL);
        CHECK(gs_muscles_status(g, NULL) == 0, "init clears the status");
        CHECK(gs_muscles_step(g, L, V, u, DT) == 0, "steps again after init");
        gs_muscles_free(g);
    }
    /* Too few internal steps allowed: CVODE's TOO_MUCH_WORK, reported. */
    gs_muscle_options opt;
    gs_muscle_options_default(&opt);
    opt.max_steps = 1;
    opt.rtol = 1e-12;
    opt.atol_activation = opt.atol_fiber_length = 1e-16;
    char err[256];
    gs_muscles *g = gs_muscles_create(&model, &opt, err, sizeof err);
    CHECK(g != NULL, "create: %s", err);
    if (!g) return;
    double L[128], V[128] = {0}, u[128];
    for (int i = 0; i < model.nmuscle; i++) L[i] = prescribed_length(&model.muscles[i], i, 0), u[i] = 1.0;
    gs_muscles_init_optimal(g, L, NULL);
    int flag = gs_muscles_step(g, L, V, u, DT);
    CHECK(flag == CV_TOO_MUCH_WORK, "max_steps 1: flag %d, expected %d", flag, CV_TOO_MUCH_WORK);
    gs_muscles_free(g);
    CHECK(gs_muscles_create(&model, &(gs_muscle_options){.rtol = -1}, err, sizeof err) == NULL,
          "negative tolerance refused");
    CHECK(strstr(err, "tolerance") != NULL, "message names the tolerance: %s", err);
}

typedef struct {
    double x[256];
    int flag;
} thread_result;

static void *thread_run(void *arg)
{
    thread_result *r = arg;
    r->flag = run_all(GS_MUSCLE_LAYOUT_BANDED, 1e-6, 100, r->x, NULL);
    return NULL;
}

/* One integrator per simulation: two threads at once give exactly the serial result. */
TEST(parallel_simulations_are_independent)
{
    thread_result serial, r[2];
    serial.flag = run_all(GS_MUSCLE_LAYOUT_BANDED, 1e-6, 100, serial.x, NULL);
    pthread_t th[2];
    for (int k = 0; k < 2; k++) pthread_create(&th[k], NULL, thread_run, &r[k]);
    for (int k = 0; k < 2; k++) pthread_join(th[k], NULL);
    CHECK(serial.flag == 0 && r[0].flag == 0 && r[1].flag == 0, "flags %d %d %d", serial.flag, r[0].flag,
          r[1].flag);
    for (int k = 0; k < 2; k++)
        CHECK(memcmp(serial.x, r[k].x, 2 * (size_t)model.nmuscle * sizeof(double)) == 0,
              "thread %d differs from the serial run", k);
}

/* The analytic 2x2 Jacobian (gs_thelen_derivative_jacobian) against central finite
 * differences of gs_thelen_derivative, for all 92 muscles over a grid of activations,
 * fiber lengths, MTU lengths and excitations that covers shortening and lengthening, the
 * force-velocity extrapolations, slack and stretched tendons. A difference with step h
 * that disagrees with the one with step h/2 straddles a kink of the model (the tau switch
 * at u = a, the concentric/eccentric switch, the toe and passive onsets): those points are
 * skipped, and most points must be smooth. */
TEST(analytic_jacobian_matches_finite_differences)
{
    const double acts[] = {0.011, 0.05, 0.2, 0.5, 0.9, 0.995}; /* inside the clamps */
    const double lNs[] = {0.4, 0.7, 0.95, 1.05, 1.3, 1.6};
    const double strains[] = {-0.01, 0.004, 0.012, 0.02, 0.04, 0.06}; /* tendon strain at l_M */
    const double exc[] = {0.0, 0.3, 1.0};
    long checked = 0, skipped = 0;
    long regimes[5] = {0}; /* force-velocity: extrapolated below 0, concentric, eccentric,
                              extrapolated above the threshold; fiber clamped at its minimum */
    double worst = 0;
    for (int i = 0; i < model.nmuscle; i++) {
        gs_thelen p;
        gs_thelen_init(&p, &model.muscles[i]);
        for (int ia = 0; ia < 6; ia++)
            for (int il = 0; il < 6; il++)
                for (int is = 0; is < 6; is++)
                    for (int iu = 0; iu < 3; iu++) {
                        double x[2] = {acts[ia], lNs[il] * p.optimal_fiber_length};
                        double L = x[1] * gs_thelen_cos_pennation(&p, x[1], NULL) +
                                   (1 + strains[is]) * p.tendon_slack_length;
                        double f[2], J[2][2], f0[2];
                        gs_thelen_eval ev;
                        gs_thelen_evaluate(&p, x[0], x[1], exc[iu], L, &ev);
                        regimes[ev.clamped ? 4 : ev.fv <= 0 ? 0 : ev.fv <= 1 ? 1 : ev.fv < p.fv_threshold * p.Flen ? 2 : 3]++;
                        gs_thelen_derivative_jacobian(&p, x[0], x[1], exc[iu], L, f, J);
                        gs_thelen_derivative(&p, x[0], x[1], exc[iu], L, &f0[0], &f0[1]);
                        CHECK(f[0] == f0[0] && f[1] == f0[1], "%s: derivative differs from gs_thelen_derivative",
                              model.muscles[i].name);
                        for (int c = 0; c < 2; c++) {
                            double h = c == 0 ? 1e-6 : 1e-7 * p.optimal_fiber_length, fd[2][2];
                            for (int k = 0; k < 2; k++) {
                                double hk = k ? h / 2 : h, xp[2] = {x[0], x[1]}, xm[2] = {x[0], x[1]}, fp[2], fm[2];
                                xp[c] += hk;
                                xm[c] -= hk;
                                gs_thelen_derivative(&p, xp[0], xp[1], exc[iu], L, &fp[0], &fp[1]);
                                gs_thelen_derivative(&p, xm[0], xm[1], exc[iu], L, &fm[0], &fm[1]);
                                for (int r = 0; r < 2; r++) fd[k][r] = (fp[r] - fm[r]) / (2 * hk);
                            }
                            for (int r = 0; r < 2; r++) {
                                double scale = fabs(fd[1][r]) + (r == 1 ? p.max_fiber_velocity / (c ? p.optimal_fiber_length : 1.0)
                                                                         : 1.0 / p.tau_activation) * 1e-6 +
                                               1e-10 * fabs(f[r]) / h; /* rounding in the difference */
                                if (fabs(fd[0][r] - fd[1][r]) > 1e-5 * scale) {
                                    skipped++;
                                    continue;
                                }
                                double e = fabs(J[r][c] - fd[1][r]) / scale;
                                checked++;
                                worst = fmax(worst, e);
                                CHECK(e < 1e-5, "%s a %g lN %g strain %g u %g: J[%d][%d] = %.10g, difference %.10g",
                                      model.muscles[i].name, x[0], lNs[il], strains[is], exc[iu], r, c, J[r][c], fd[1][r]);
                            }
                        }
                    }
    }
    CHECK(checked > 9 * skipped, "%ld entries checked, %ld at kinks skipped", checked, skipped);
    for (int r = 0; r < 4; r++) CHECK(regimes[r] > 100, "force-velocity regime %d has %ld states", r, regimes[r]);
    printf("  states per force-velocity regime (F < 0, concentric, eccentric, extrapolated, clamped): "
           "%ld %ld %ld %ld %ld\n", regimes[0], regimes[1], regimes[2], regimes[3], regimes[4]);
    printf("  %ld Jacobian entries: worst relative difference %.2g (%ld at kinks skipped)\n", checked, worst, skipped);
}

int main(void)
{
    if (fixture_load_muscles(&model) != 0) {
        printf("FAIL fixture: cannot read the Gait2392 muscle table\n");
        return 1;
    }
    RUN(analytic_jacobian_matches_finite_differences);
    RUN(one_muscle_matches_rk4_banded);
    RUN(one_muscle_matches_rk4_per_muscle);
    RUN(layouts_agree_on_all_muscles);
    RUN(history_mode_matches_reference);
    RUN(failure_is_reported_not_a_crash);
    RUN(parallel_simulations_are_independent);
    RUN(reinitialised_object_equals_a_fresh_one);
    free(model.muscles);
    return TEST_SUMMARY();
}
