/* bench_msk: physics plus muscles: fullbody92 on flat ground from the reference
 * walk with every muscle excited at 0.1 and the arms on stable PD, 1 ms steps, one core;
 * the same on OpenSim's gait2392 with the pelvis fixed (to compare one-to-one with
 * OpenSim's forward simulation of that model: about 0.3x real time on a machine like
 * this), and planar18. Then, pelvis fixed, gait10dof18musc with its 18 Millard muscles
 * against planar18 with the same muscles as Thelen's, and Rajagopal 2016 (80
 * Millard muscles over 40 wrap cylinders, walker knees, patellae by their couplers; read
 * from ../shared/opensim, skipped when absent). Real-time factor (median of 5 runs) and
 * where the time goes.
 * Then fullbody92 with excitations that change every 10 ms, as a 100 Hz controller's do,
 * at three CVODE tolerances: CVODE's internal steps per millisecond, and the real-time
 * factor the rest of the step (geometry, forces, physics) would allow if the muscles
 * cost nothing. */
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

/* Excitation of muscle i in the 10 ms control interval k: a fixed pseudo-random pattern
 * in [0.05, 0.45]. */
static double controller_excitation(int i, long k)
{
    unsigned h = (unsigned)i * 2654435761u ^ (unsigned)k * 40503u;
    h ^= h >> 13;
    h *= 0x5bd1e995u;
    h ^= h >> 15;
    return 0.05 + 0.4 * (h % 1000) / 999.0;
}

typedef struct {
    double rtf;                 /* real-time factor, median of the runs */
    double cv_steps_per_ms;     /* CVODE internal steps per 1 ms step (middle run) */
    double us_per_step;         /* wall time per 1 ms step (median run) */
    double geometry_us, muscles_us, forces_us, physics_us; /* middle run, per step */
} msk_figures;

/* rtol <= 0: the default tolerance; controller: excitations of controller_excitation
 * (else 0.1 throughout). */
static int bench(const char *model_path, const char *ref_path, int fix_pelvis, double seconds, double rtol,
                 int controller, msk_figures *out)
{
    char err[512];
    gs_model *m = gs_model_load(model_path, NULL, err, sizeof err);
    if (!m) { printf("%s: %s\n", model_path, err); return -1; }
    gs_reference *r = ref_path ? gs_reference_load(ref_path, m, err, sizeof err) : NULL;
    double *q = calloc((size_t)m->ncoord, sizeof *q), *qd = calloc((size_t)m->ncoord, sizeof *qd);
    double *u = calloc((size_t)m->nmuscle, sizeof *u);
    gs_msk_options o;
    gs_msk_options_default(&o);
    o.sim.fix_pelvis = fix_pelvis;
    if (rtol > 0) o.muscle.rtol = rtol;
    gs_terrain t;
    gs_terrain_flat(&t, 0.8);
    enum { RUNS = 5 };
    double rtf[RUNS];
    gs_msk_timing tm = {0};
    long steps = 0, cv_steps = 0;
    for (int run = 0; run < RUNS; run++) {
        gs_msk *s = gs_msk_create(m, &t, &o, err, sizeof err);
        if (!s) { printf("%s: %s\n", model_path, err); return -1; }
        for (int i = 0; i < m->nmuscle; i++) u[i] = 0.1;
        if (r) gs_reference_sample(r, 0.2, q, qd);
        else gs_model_default_q(m, q);
        if (r && r->forward >= 0) q[r->forward] = 0;
        gs_msk_reset(s, q, r ? qd : NULL, u);
        gs_msk_set_excitation(s, u);
        long n = (long)(seconds / o.sim.dt), k = 0;
        double t0 = now();
        for (; k < n; k++) {
            if (controller && k % 10 == 0) {
                for (int i = 0; i < m->nmuscle; i++) u[i] = controller_excitation(i, k / 10);
                gs_msk_set_excitation(s, u);
            }
            if (gs_msk_step(s) != GS_MSK_OK) break;
        }
        double wall = now() - t0;
        rtf[run] = k * o.sim.dt / wall;
        if (run == RUNS / 2) {
            tm = gs_msk_get_timing(s);
            steps = k;
            cv_steps = gs_muscles_get_stats(gs_msk_muscles(s)).cv_steps;
        }
        gs_msk_free(s);
    }
    qsort(rtf, RUNS, sizeof rtf[0], cmp);
    *out = (msk_figures){.rtf = rtf[RUNS / 2], .us_per_step = 1e3 / rtf[RUNS / 2]};
    if (steps) {
        out->cv_steps_per_ms = (double)cv_steps / steps;
        out->geometry_us = 1e6 * tm.geometry / steps, out->muscles_us = 1e6 * tm.muscles / steps;
        out->forces_us = 1e6 * tm.forces / steps, out->physics_us = 1e6 * tm.physics / steps;
    }
    free(q); free(qd); free(u);
    gs_reference_free(r);
    gs_model_free(m);
    return steps ? 0 : -1;
}

static void print_model(const char *model_path, int fix_pelvis, const msk_figures *f)
{
    double total = f->geometry_us + f->muscles_us + f->forces_us + f->physics_us;
    printf("%-48s %s: %.1fx real time (median of 5; %.1f us per 1 ms step)\n", model_path,
           fix_pelvis ? "pelvis fixed" : "free, flat ground", f->rtf, f->us_per_step);
    printf("    where the time goes: path geometry %.1f us (%.0f %%), muscles (CVODE) %.1f us (%.0f %%), "
           "forces %.1f us (%.0f %%), physics %.1f us (%.0f %%)\n",
           f->geometry_us, 100 * f->geometry_us / total, f->muscles_us, 100 * f->muscles_us / total, f->forces_us,
           100 * f->forces_us / total, f->physics_us, 100 * f->physics_us / total);
}

int main(void)
{
    const struct { const char *model, *ref; int fix_pelvis; } cases[] = {
        {"models/fullbody92.osim", "data/walk_fullbody92.mot", 0},
        {"models/opensim/gait2392_thelen2003muscle.osim", NULL, 1},
        {"models/planar18.osim", "data/walk_planar18.mot", 0},
    };
    msk_figures f;
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++)
        if (bench(cases[c].model, cases[c].ref, cases[c].fix_pelvis, 1.0, 0, 0, &f) == 0)
            print_model(cases[c].model, cases[c].fix_pelvis, &f);
    printf("Millard against Thelen, the same 18 muscles, pelvis fixed at the default pose:\n");
    const char *same[] = {"models/opensim/gait10dof18musc.osim", "models/planar18.osim",
                          "../shared/opensim/rajagopal/Rajagopal2016.osim"};
    for (size_t c = 0; c < sizeof same / sizeof same[0]; c++) {
        FILE *probe = fopen(same[c], "r");
        if (!probe) { printf("%-48s absent: skipped\n", same[c]); continue; }
        fclose(probe);
        if (bench(same[c], NULL, 1, 1.0, 0, 0, &f) == 0) print_model(same[c], 1, &f);
    }
    printf("fullbody92, excitations changing every 10 ms (0.05-0.45), by CVODE rtol (1e-5 is the default):\n");
    printf("    %-6s %10s %12s %14s %12s %26s\n", "rtol", "real time", "us per step", "CVODE st / ms", "muscles us",
           "without muscles: us, x real");
    const double rtols[] = {1e-5, 1e-4, 1e-3};
    for (size_t k = 0; k < sizeof rtols / sizeof rtols[0]; k++) {
        if (bench("models/fullbody92.osim", "data/walk_fullbody92.mot", 0, 1.0, rtols[k], 1, &f)) continue;
        double rest = f.geometry_us + f.forces_us + f.physics_us;
        printf("    %-6.0e %9.1fx %12.1f %14.2f %12.1f %17.1f, %5.1fx\n", rtols[k], f.rtf, f.us_per_step,
               f.cv_steps_per_ms, f.muscles_us, rest, 1e3 / rest);
    }
    return 0;
}
