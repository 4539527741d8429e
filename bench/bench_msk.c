/* bench_msk: physics plus muscles (issue 4): fullbody92 on flat ground from the reference
 * walk with every muscle excited at 0.1 and the arms on stable PD, 1 ms steps, one core;
 * the same on OpenSim's gait2392 with the pelvis fixed (to compare one-to-one with
 * OpenSim's forward simulation of that model: about 0.3x real time on a machine like
 * this), and planar18. Real-time factor (median of 5 runs) and where the time goes. */
#include "gaitsim/msk.h"
#include "gaitsim/reference.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static void bench(const char *model_path, const char *ref_path, int fix_pelvis, double seconds)
{
    char err[512];
    gs_model *m = gs_model_load(model_path, NULL, err, sizeof err);
    if (!m) { printf("%s: %s\n", model_path, err); return; }
    gs_reference *r = ref_path ? gs_reference_load(ref_path, m, err, sizeof err) : NULL;
    double *q = calloc((size_t)m->ncoord, sizeof *q), *qd = calloc((size_t)m->ncoord, sizeof *qd);
    double *u = calloc((size_t)m->nmuscle, sizeof *u);
    for (int i = 0; i < m->nmuscle; i++) u[i] = 0.1;
    gs_msk_options o;
    gs_msk_default_options(&o);
    o.sim.fix_pelvis = fix_pelvis;
    gs_terrain t;
    gs_terrain_flat(&t, 0.8);
    enum { RUNS = 5 };
    double rtf[RUNS];
    gs_msk_timing tm = {0};
    long steps = 0;
    for (int run = 0; run < RUNS; run++) {
        gs_msk *s = gs_msk_create(m, &t, &o, err, sizeof err);
        if (!s) { printf("%s: %s\n", model_path, err); return; }
        if (r) gs_reference_sample(r, 0.2, q, qd);
        else gs_model_default_q(m, q);
        if (r && r->forward >= 0) q[r->forward] = 0;
        gs_msk_reset(s, q, r ? qd : NULL, u);
        gs_msk_set_excitation(s, u);
        long n = (long)(seconds / o.sim.dt), k = 0;
        double t0 = now();
        for (; k < n; k++)
            if (gs_msk_step(s) != GS_MSK_OK) break;
        double wall = now() - t0;
        rtf[run] = k * o.sim.dt / wall;
        if (run == RUNS / 2) { tm = gs_msk_get_timing(s); steps = k; }
        gs_msk_free(s);
    }
    qsort(rtf, RUNS, sizeof rtf[0], cmp);
    double total = tm.geometry + tm.muscles + tm.forces + tm.physics;
    printf("%-48s %s: %.1fx real time (median of %d; %.1f us per 1 ms step)\n", model_path,
           fix_pelvis ? "pelvis fixed" : "free, flat ground", rtf[RUNS / 2], RUNS, 1e3 / rtf[RUNS / 2]);
    if (steps)
        printf("    where the time goes: path geometry %.1f us (%.0f %%), muscles (CVODE) %.1f us (%.0f %%), "
               "forces %.1f us (%.0f %%), physics %.1f us (%.0f %%)\n",
               1e6 * tm.geometry / steps, 100 * tm.geometry / total, 1e6 * tm.muscles / steps, 100 * tm.muscles / total,
               1e6 * tm.forces / steps, 100 * tm.forces / total, 1e6 * tm.physics / steps, 100 * tm.physics / total);
    free(q); free(qd); free(u);
    gs_reference_free(r);
    gs_model_free(m);
}

int main(void)
{
    bench("models/fullbody92.osim", "data/walk_fullbody92.mot", 0, 1.0);
    bench("models/opensim/gait2392_thelen2003muscle.osim", NULL, 1, 1.0);
    bench("models/planar18.osim", "data/walk_planar18.mot", 0, 1.0);
    return 0;
}
