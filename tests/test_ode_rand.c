/* test_ode_rand.c: gaitsim's dRandInt and ODE's own, in a program linked the other way
 * round: libode before libgaitsim.so (the Makefile's rule for this test), so libode's
 * dRandInt is the one its quickstep calls and gaitsim takes the locked way
 * (src/physics/sim_build.c).
 *   - Outside a step gaitsim's dRandInt (found in libgaitsim.so with dlsym) draws exactly
 *     what libode's does, on ODE's one seed: 100,000 draws over ranges 0 to 2^31 - 1 and
 *     negative n, each from the same seed, give the same value and leave the same seed.
 *   - Two fullbody92 sims stepped in turn, with other draws from ODE's generator between
 *     steps, each match a lone run bit for bit, and a reset replays it; two threads too.
 *     With 20 sweeps a step: libode 0.16 shuffles the rows at sweeps 8, 16, ..., so at
 *     the default 5 it never draws (this program counts the draws through dRand).
 *   - A step leaves ODE's seed as it found it. */
#include "gs_test.h"
#include "gaitsim/model.h"
#include "gaitsim/sim.h"

#include <dlfcn.h>
#include <ode/ode.h>
#include <pthread.h>
#include <string.h>

typedef int (*rand_int_fn)(int);

/* ODE's generator, counted: libode's dRandInt and gaitsim's call it through their PLTs. */
static long draws;
unsigned long dRand(void)
{
    static unsigned long (*real)(void);
    if (!real) real = (unsigned long (*)(void))dlsym(RTLD_NEXT, "dRand");
    __atomic_fetch_add(&draws, 1, __ATOMIC_RELAXED);
    return real();
}

enum { SWEEPS = 20 };

static gs_sim *create(const gs_model *m, char *err, size_t errsz)
{
    gs_sim_options o;
    gs_sim_options_default(&o);
    o.solver_iterations = SWEEPS;
    return gs_sim_create(m, NULL, &o, err, errsz);
}

TEST(libode_wins_here)
{
    void *ode = dlopen("libode.so.8", RTLD_NOW | RTLD_NOLOAD), *gs = dlopen("libgaitsim.so.0", RTLD_NOW | RTLD_NOLOAD);
    CHECK(ode && gs, "libode.so.8 and libgaitsim.so.0 loaded");
    if (!ode || !gs) return;
    CHECK(dlsym(RTLD_DEFAULT, "dRandInt") == dlsym(ode, "dRandInt"), "libode's dRandInt is the one bound");
    CHECK(dlsym(gs, "dRandInt") != dlsym(ode, "dRandInt"), "libgaitsim.so has its own");
}

TEST(outside_a_step_equals_libode)
{
    void *ode = dlopen("libode.so.8", RTLD_NOW | RTLD_NOLOAD), *gs = dlopen("libgaitsim.so.0", RTLD_NOW | RTLD_NOLOAD);
    if (!ode || !gs) { CHECK(0, "libraries loaded"); return; }
    rand_int_fn theirs = (rand_int_fn)dlsym(ode, "dRandInt"), ours = (rand_int_fn)dlsym(gs, "dRandInt");
    if (!theirs || !ours) { CHECK(0, "dlsym"); return; }
    static const int special[] = { 0, 1, 2, 3, 4, 5, 15, 16, 17, 255, 256, 257, 65535, 65536, 65537,
                                   2147483647, -1, -2, -65536, (int)0x80000000u };
    int nspecial = (int)(sizeof special / sizeof special[0]), differ = 0;
    dRandSetSeed(12345);
    unsigned long x = 88172645463325252ull & 0xffffffffu;
    for (int i = 0; i < 100000; i++) {
        int n;
        if (i < 20 * nspecial) n = special[i % nspecial];
        else { /* ranges of every size: a random number of bits, then random bits */
            x ^= x << 13; x &= 0xffffffffu; x ^= x >> 17; x ^= x << 5; x &= 0xffffffffu;
            n = (int)((x >> 5) & ((1u << (x % 31)) - 1u)) + 1;
        }
        unsigned long seed = dRandGetSeed();
        int a = ours(n);
        unsigned long seed_a = dRandGetSeed();
        dRandSetSeed(seed);
        int b = theirs(n);
        if (a != b || seed_a != dRandGetSeed()) {
            if (differ++ < 5) printf("  n %d, seed %lu: ours %d (seed %lu), libode's %d (seed %lu)\n", n, seed, a, seed_a, b,
                                     dRandGetSeed());
        }
    }
    CHECK(differ == 0, "%d of 100000 draws differ", differ);
}

static gs_model *load_fullbody(void)
{
    char err[512];
    gs_model *m = gs_model_load("models/fullbody92.osim", NULL, err, sizeof err);
    if (!m) printf("  %s\n", err);
    return m;
}

static double max_diff(const double *a, const double *b, int n)
{
    double d = 0.0;
    for (int i = 0; i < n; i++) d = fmax(d, fabs(a[i] - b[i]));
    return d;
}

TEST(locked_way_reproducible)
{
    gs_model *m = load_fullbody();
    if (!m) { CHECK(0, "load"); return; }
    char err[512];
    gs_sim *a = create(m, err, sizeof err), *b = create(m, err, sizeof err);
    CHECK(a && b, "%s", err);
    if (!a || !b) { gs_sim_free(a); gs_sim_free(b); gs_model_free(m); return; }
    CHECK(strcmp(gs_sim_solver(a), "dWorldQuickStep") == 0, "fullbody92 steps with %s", gs_sim_solver(a));
    int n = m->ncoord;
    double *q0 = calloc(n, sizeof *q0), *q1 = calloc(n, sizeof *q1), *q2 = calloc(n, sizeof *q2);
    long before = draws;
    for (int i = 0; i < 300; i++) gs_sim_step(a);
    CHECK(draws - before > 300, "the steps drew %ld numbers", draws - before);
    gs_sim_state(a, q0, NULL);
    gs_sim_reset(a, NULL, NULL);
    int seed_kept = 1;
    for (int i = 0; i < 300; i++) {
        dRandInt(7); /* other code drawing from ODE's generator */
        unsigned long seed = dRandGetSeed();
        gs_sim_step(a);
        seed_kept &= dRandGetSeed() == seed;
        gs_sim_step(b);
    }
    gs_sim_state(a, q1, NULL);
    gs_sim_state(b, q2, NULL);
    double moved = 0.0;
    for (int c = 0; c < n; c++) moved = fmax(moved, fabs(q0[c] - m->coords[c].default_value));
    CHECK(moved > 1e-2, "the model moved: %g", moved);
    CHECK(max_diff(q1, q0, n) == 0.0 && max_diff(q2, q0, n) == 0.0, "interleaved runs differ from the lone one by %g and %g",
          max_diff(q1, q0, n), max_diff(q2, q0, n));
    CHECK(seed_kept, "a step changed ODE's seed");
    free(q0); free(q1); free(q2);
    gs_sim_free(a);
    gs_sim_free(b);
    gs_model_free(m);
}

typedef struct { const gs_model *m; double q[128]; } thread_job;

static void *thread_run(void *arg)
{
    thread_job *job = arg;
    char err[512];
    gs_sim *s = create(job->m, err, sizeof err);
    if (!s) return NULL;
    for (int i = 0; i < 300; i++) gs_sim_step(s);
    gs_sim_state(s, job->q, NULL);
    gs_sim_free(s);
    return NULL;
}

TEST(locked_way_threads)
{
    gs_model *m = load_fullbody();
    if (!m) { CHECK(0, "load"); return; }
    if (m->ncoord > 128) { CHECK(0, "%d coordinates", m->ncoord); gs_model_free(m); return; }
    static thread_job alone, jobs[2];
    alone.m = jobs[0].m = jobs[1].m = m;
    thread_run(&alone);
    pthread_t t[2];
    for (int i = 0; i < 2; i++) pthread_create(&t[i], NULL, thread_run, &jobs[i]);
    for (int i = 0; i < 2; i++) pthread_join(t[i], NULL);
    CHECK(max_diff(jobs[0].q, alone.q, m->ncoord) == 0.0 && max_diff(jobs[1].q, alone.q, m->ncoord) == 0.0,
          "threads differ from the lone run by %g and %g", max_diff(jobs[0].q, alone.q, m->ncoord),
          max_diff(jobs[1].q, alone.q, m->ncoord));
    gs_model_free(m);
}

int main(void)
{
    RUN(libode_wins_here);
    RUN(outside_a_step_equals_libode);
    RUN(locked_way_reproducible);
    RUN(locked_way_threads);
    return TEST_SUMMARY();
}
