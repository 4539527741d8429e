/* bench_muscle.c: cost of the 92 Gait2392 muscles per 1 ms physics step (Thelen equations
 * + CVODE), with a prescribed MTU length and excitation history, for both Jacobian
 * layouts and two tolerances; and the cost of one muscle right-hand side. Medians of
 * repeats, one core. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "../tests/gs_muscle_fixture.h"
#include "gaitsim/muscle.h"

#define DT 1e-3
#define STEPS 300   /* physics steps per repeat (0.5 s) */
#define REPEATS 5

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(double *v, int n)
{
    qsort(v, (size_t)n, sizeof *v, cmp_double);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

static double length_at(const gs_muscle *m, int i, double t)
{
    double L0 = 1.02 * m->optimal_fiber_length * cos(m->pennation_angle) + 1.03 * m->tendon_slack_length;
    double amp = 0.15 * m->optimal_fiber_length;
    return L0 + amp * sin(2 * M_PI * 1.1 * t + 0.3 * i) + 0.1 * amp * sin(2 * M_PI * 9.0 * t);
}

static double excitation_at(int i, double t)
{
    double phase = fmod(t + 0.01 * i, 1.0);
    return phase < 0.3 ? 0.05 : (phase < 0.5 ? 0.8 : 0.2);
}

/* Median microseconds per physics step; counters of the last repeat into *st. Tendon
 * forces of every step into F (STEPS x n) when not NULL; when ref is not NULL, *err gets
 * the worst |F - ref| / F_max over the run. */
static double run(const gs_model *model, gs_muscle_layout layout, double rtol, int restart,
                  gs_muscle_stats *st, double *F, const double *ref, double *err)
{
    int n = model->nmuscle;
    double *L = malloc(sizeof(double) * STEPS * n), *V = malloc(sizeof(double) * STEPS * n);
    double *u = malloc(sizeof(double) * STEPS * n), us[REPEATS], *Fk = malloc(sizeof(double) * n);
    for (int k = 0; k < STEPS; k++)
        for (int i = 0; i < n; i++) {
            double t = k * DT;
            L[k * n + i] = length_at(&model->muscles[i], i, t);
            V[k * n + i] = (length_at(&model->muscles[i], i, t + DT) - L[k * n + i]) / DT;
            u[k * n + i] = excitation_at(i, t);
        }
    gs_muscle_options opt;
    gs_muscle_options_default(&opt);
    opt.layout = layout;
    opt.rtol = rtol;
    opt.restart_each_step = restart;
    int repeats = F ? 1 : REPEATS;
    for (int r = 0; r < repeats; r++) {
        char why[256];
        gs_muscles *g = gs_muscles_create(model, &opt, why, sizeof why);
        if (!g) {
            fprintf(stderr, "bench_muscle: %s\n", why);
            exit(1);
        }
        gs_muscles_init_equilibrium(g, L, NULL);
        double t0 = now();
        for (int k = 0; k < STEPS; k++) {
            int flag = gs_muscles_step(g, L + k * n, V + k * n, u + k * n, DT);
            if (flag) {
                const char *msg;
                gs_muscles_status(g, &msg);
                fprintf(stderr, "bench_muscle: unstable at step %d: %s\n", k, msg);
                exit(1);
            }
        }
        us[r] = (now() - t0) / STEPS * 1e6;
        *st = gs_muscles_get_stats(g);
        gs_muscles_free(g);
    }
    if (F || ref) { /* forces, outside the timed runs */
        gs_muscles *g = gs_muscles_create(model, &opt, NULL, 0);
        gs_muscles_init_equilibrium(g, L, NULL);
        double worst = 0;
        for (int k = 0; k < STEPS; k++) {
            gs_muscles_step(g, L + k * n, V + k * n, u + k * n, DT);
            gs_muscles_tendon_forces(g, Fk);
            for (int i = 0; i < n; i++) {
                if (F) F[k * n + i] = Fk[i];
                if (ref) worst = fmax(worst, fabs(Fk[i] - ref[k * n + i]) / model->muscles[i].max_isometric_force);
            }
        }
        if (err) *err = worst;
        gs_muscles_free(g);
    }
    free(Fk);
    free(L);
    free(V);
    free(u);
    return median(us, repeats);
}

/* Nanoseconds per muscle right-hand side (gs_thelen_derivative). */
static double rhs_cost(const gs_model *model)
{
    int n = model->nmuscle, reps = 20000;
    gs_thelen par[128];
    double L[128], a[128], l[128], ns[REPEATS], sink = 0;
    for (int i = 0; i < n; i++) {
        gs_thelen_init(&par[i], &model->muscles[i]);
        L[i] = length_at(&model->muscles[i], i, 0);
        a[i] = 0.2;
        l[i] = model->muscles[i].optimal_fiber_length * 1.01;
    }
    for (int r = 0; r < REPEATS; r++) {
        double t0 = now();
        for (int k = 0; k < reps; k++)
            for (int i = 0; i < n; i++) {
                double ad, ld;
                gs_thelen_derivative(&par[i], a[i], l[i] + 1e-9 * k, 0.3, L[i], &ad, &ld);
                sink += ad + ld;
            }
        ns[r] = (now() - t0) / ((double)reps * n) * 1e9;
    }
    if (sink == 12345.678) printf(" ");
    return median(ns, REPEATS);
}

int main(void)
{
    gs_model model;
    if (fixture_load_muscles(&model) != 0) {
        fprintf(stderr, "bench_muscle: cannot read %s (run from the repository root)\n", FIXTURE_MUSCLES_CSV);
        return 1;
    }
    double rhs = rhs_cost(&model);
    printf("muscle right-hand side (Thelen 2003, one muscle): %.1f ns (median of %d)\n", rhs, REPEATS);
    printf("92 muscles, 1 ms physics steps, %d steps x %d repeats, prescribed MTU lengths and excitations\n",
           STEPS, REPEATS);
    gs_muscle_stats st;
    double *ref = malloc(sizeof(double) * STEPS * model.nmuscle);
    run(&model, GS_MUSCLE_LAYOUT_BANDED, 1e-10, 1, &st, ref, NULL, NULL);
    printf("force error: worst |F - F_ref| / F_max over the run, F_ref at rtol 1e-10\n");
    printf("%-11s %-8s %-6s %10s %12s %14s %8s %10s %12s\n", "layout", "restart", "rtol", "us/step",
           "CVODE st/st", "muscle RHS/st", "Jac/st", "RHS share", "force error");
    double tol[] = {1e-4, 1e-5, 1e-6};
    for (int it = 0; it < 3; it++)
        for (int restart = 1; restart >= 0; restart--)
            for (int lay = 0; lay < 2; lay++) {
                gs_muscle_layout layout = lay ? GS_MUSCLE_LAYOUT_PER_MUSCLE : GS_MUSCLE_LAYOUT_BANDED;
                double ferr = 0;
                double us = run(&model, layout, tol[it], restart, &st, NULL, ref, &ferr);
                double per = (double)st.steps;
                double rhs_us = st.rhs_evals / per * rhs * 1e-3;
                printf("%-11s %-8s %-6.0e %10.1f %12.2f %14.1f %8.2f %9.0f%% %12.2g\n",
                       lay ? "per-muscle" : "banded", restart ? "ReInit" : "continue", tol[it], us,
                       st.cv_steps / per, st.rhs_evals / per, st.jac_evals / per, 100 * rhs_us / us, ferr);
            }
    printf("(CVODE st/st and Jac/st for per-muscle are sums over the 92 systems.)\n");
    free(ref);
    free(model.muscles);
    return 0;
}
