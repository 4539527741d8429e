/* bench_sim: physics only (no muscles), one core, at 1 ms: steps per second and the
 * real-time factor of fullbody92 and planar18, passive from the default pose lifted onto
 * flat ground, in two phases: the first 0.3 s (standing and buckling on the feet: the
 * contact load of walking) and 0.3 s after 2 s (fallen, lying on many segment
 * contacts). ODE's direct solver (dWorldStep) and its iterative one (dWorldQuickStep).
 * Medians of 5 repeats. */
#include "gaitsim/kinematics.h"
#include "gaitsim/model.h"
#include "gaitsim/sim.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define REPEATS 5
#define STEPS 300
#define FALLEN_AT 2000

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static void bench(const char *path, int iterations)
{
    char err[512];
    gs_model *m = gs_model_load(path, NULL, err, sizeof err);
    if (!m) { printf("%s\n", err); return; }
    gs_sim_options o;
    gs_sim_default_options(&o);
    o.solver_iterations = iterations;
    gs_sim *s = gs_sim_create(m, NULL, &o, err, sizeof err);
    if (!s) { printf("%s\n", err); gs_model_free(m); return; }
    double *q = calloc(m->ncoord, sizeof *q);
    gs_model_default_q(m, q);
    gs_kin *k = gs_kin_alloc(m);
    gs_kin_forward(m, k, q);
    double lowest = 1e9;
    for (int i = 0; i < m->nsphere; i++) {
        double c[3];
        gs_kin_point(k, m->spheres[i].body, m->spheres[i].location, c);
        if (c[1] - m->spheres[i].radius < lowest) lowest = c[1] - m->spheres[i].radius;
    }
    int ty = gs_model_coord(m, "pelvis_ty");
    if (ty >= 0 && m->nsphere) q[ty] -= lowest;
    double rate[2][REPEATS];
    for (int r = 0; r < REPEATS; r++) {
        gs_sim_reset(s, q, NULL);
        double t0 = now();
        for (int i = 0; i < STEPS; i++) gs_sim_step(s);
        rate[0][r] = STEPS / (now() - t0);
        for (int i = STEPS; i < FALLEN_AT; i++) gs_sim_step(s);
        t0 = now();
        for (int i = 0; i < STEPS; i++) gs_sim_step(s);
        rate[1][r] = STEPS / (now() - t0);
    }
    char solver[32];
    snprintf(solver, sizeof solver, iterations ? "quickstep %d" : "dWorldStep", iterations);
    for (int p = 0; p < 2; p++) {
        qsort(rate[p], REPEATS, sizeof *rate[p], cmp);
        double med = rate[p][REPEATS / 2];
        printf("%-22s %-14s %-8s %8.0f steps/s %6.1fx real time\n", m->name, solver,
               p ? "fallen" : "on feet", med, med * o.dt);
    }
    free(q);
    gs_kin_free(k);
    gs_sim_free(s);
    gs_model_free(m);
}

int main(void)
{
    const char *models[] = { "models/fullbody92.osim", "models/planar18.osim" };
    for (int i = 0; i < 2; i++) {
        bench(models[i], 0);
        bench(models[i], 20);
        bench(models[i], 10);
    }
    return 0;
}
