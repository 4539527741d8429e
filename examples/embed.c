/* embed.c: gaitsim inside a program of your own.
 *
 * Loads the OpenSim model named on the command line, puts it in its default pose on flat
 * ground, and simulates one second with every muscle driven: a constant excitation (0.1
 * unless given), or with --random SEED a new random excitation in [0, 0.5) for each
 * muscle every 10 ms, as a 100 Hz controller would send. Every 0.1 s it prints the time,
 * the pelvis height and the first muscle's tendon force, then the real-time factor
 * (simulated seconds per wall-clock second).
 *
 * Builds against an installed gaitsim with nothing but pkg-config:
 *   cc embed.c $(pkg-config --cflags --libs gaitsim) -o embed
 *   ./embed /usr/local/share/gaitsim/models/planar18.osim [EXCITATION | --random SEED]
 */
#include <gaitsim.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

static double wall_seconds(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

int main(int argc, char **argv)
{
    if (argc < 2 || argc > 4 || (argc == 4 && strcmp(argv[2], "--random") != 0)) {
        fprintf(stderr, "usage: %s MODEL.osim [EXCITATION | --random SEED]\n", argv[0]);
        return 2;
    }
    int random = argc == 4;
    double level = argc == 3 ? atof(argv[2]) : 0.1;
    gs_rng rng;
    gs_rng_seed(&rng, random ? strtoull(argv[3], NULL, 10) : 0, 0);

    /* The model is constant once loaded; any number of simulations can share it. */
    char err[1024];
    gs_model *m = gs_model_load(argv[1], NULL, err, sizeof err);
    if (!m) {
        fprintf(stderr, "embed: %s\n", err);
        return 1;
    }
    /* One musculoskeletal simulation (skeleton on ODE, muscle states on CVODE, 1 ms steps)
     * on flat ground (terrain NULL) with the default options, reset to the default pose. */
    gs_msk *s = gs_msk_create(m, NULL, NULL, err, sizeof err);
    if (!s) {
        fprintf(stderr, "embed: %s\n", err);
        gs_model_free(m);
        return 1;
    }
    gs_msk_reset(s, NULL, NULL, NULL);

    int pelvis = gs_model_body(m, "pelvis");
    if (pelvis < 0) pelvis = 0; /* else the root body */
    double *u = calloc((size_t)m->nmuscle, sizeof *u);
    const double dt = 1e-3, duration = 1.0;
    int steps = (int)(duration / dt + 0.5), status = GS_MSK_OK;
    printf("model %s: %d bodies, %d coordinates, %d muscles; excitation %s\n", argv[1], m->nbody, m->ncoord,
           m->nmuscle, random ? "random every 10 ms" : "constant");
    printf("%6s %12s  tendon force of %s (N)\n", "t (s)", "pelvis y (m)", m->muscles[0].name);

    double start = wall_seconds();
    for (int k = 0; k < steps && status == GS_MSK_OK; k++) {
        if (k % 10 == 0) { /* new excitations every 10 ms, held in between */
            for (int i = 0; i < m->nmuscle; i++) u[i] = random ? 0.5 * gs_rng_uniform(&rng) : level;
            gs_msk_set_excitation(s, u);
        }
        status = gs_msk_step(s);
        if ((k + 1) % 100 == 0) {
            gs_pose p;
            gs_sim_body_pose(gs_msk_sim(s), pelvis, &p); /* p.p[1]: height, y up */
            printf("%6.3f %12.4f  %8.1f\n", gs_sim_time(gs_msk_sim(s)), p.p[1], gs_msk_tendon_force(s)[0]);
        }
    }
    double wall = wall_seconds() - start;
    if (status != GS_MSK_OK)
        printf("the run ended early: %s\n", gs_msk_status_text((gs_msk_status)status));
    printf("real-time factor: %.2f (%.3f s simulated in %.3f s)\n", gs_sim_time(gs_msk_sim(s)) / wall,
           gs_sim_time(gs_msk_sim(s)), wall);

    free(u);
    gs_msk_free(s);
    gs_model_free(m);
    return status == GS_MSK_OK ? 0 : 1;
}
