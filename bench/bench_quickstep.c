/* bench_quickstep: dWorldQuickStep's two ways to keep each sim's random row shuffles its
 * own (src/physics/sim_build.c), as throughput of fullbody92 skeletons (no muscles) stepped by 1
 * and 2 threads, one sim each, at the default 5 sweeps a step (libode 0.16 then draws no
 * random numbers) and at 20 (it shuffles at sweeps 8 and 16). The Makefile builds this
 * twice: bench_quickstep links the archive (libgaitsim's dRandInt is bound: no lock), and
 * bench_quickstep_locked links libode before libgaitsim.so (libode's is bound: one mutex
 * around every dWorldQuickStep). Steps per second of all threads together, median of 5. */
#include "gaitsim/model.h"
#include "gaitsim/sim.h"

#include <dlfcn.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

enum { STEPS = 1000, REPS = 5 };

typedef struct { const gs_model *m; int sweeps; } job;

static double now(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static void *run(void *arg)
{
    const job *j = arg;
    gs_sim_options o;
    gs_sim_options_default(&o);
    o.solver_iterations = j->sweeps;
    char err[512];
    gs_sim *s = gs_sim_create(j->m, NULL, &o, err, sizeof err);
    if (!s) { fprintf(stderr, "bench_quickstep: %s\n", err); exit(1); }
    for (int i = 0; i < STEPS; i++)
        if (gs_sim_step(s) != GS_SIM_OK) gs_sim_reset(s, NULL, NULL);
    gs_sim_free(s);
    return NULL;
}

static int cmp(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

/* Steps per second of n threads together, median of REPS. */
static double throughput(const gs_model *m, int sweeps, int n)
{
    double r[REPS];
    job j = { m, sweeps };
    for (int k = 0; k < REPS; k++) {
        pthread_t t[2];
        double t0 = now();
        for (int i = 0; i < n; i++) pthread_create(&t[i], NULL, run, &j);
        for (int i = 0; i < n; i++) pthread_join(t[i], NULL);
        r[k] = n * STEPS / (now() - t0);
    }
    qsort(r, REPS, sizeof r[0], cmp);
    return r[REPS / 2];
}

int main(void)
{
    char err[512];
    gs_model *m = gs_model_load("models/fullbody92.osim", NULL, err, sizeof err);
    if (!m) { fprintf(stderr, "bench_quickstep: %s\n", err); return 1; }
    Dl_info d;
    void *f = dlsym(RTLD_DEFAULT, "dRandInt");
    int ode_own = f && dladdr(f, &d) && d.dli_fname && strstr(d.dli_fname, "libode");
    printf("fullbody92 skeleton, dRandInt bound in %s: %s\n", f && dladdr(f, &d) ? d.dli_fname : "?",
           ode_own ? "locked way (one mutex around dWorldQuickStep)" : "gaitsim's (no lock)");
    for (int sweeps = 5; sweeps <= 20; sweeps += 15) {
        double one = throughput(m, sweeps, 1), two = throughput(m, sweeps, 2);
        printf("  %2d sweeps: 1 thread %6.0f steps/s, 2 threads %6.0f steps/s (x%.2f)\n", sweeps, one, two, two / one);
    }
    gs_model_free(m);
    return 0;
}
