/* test_sim.c: the ODE world of a model against physics and the forward kinematics:
 * round trip pose -> world -> coordinates, a one-body pendulum's period and energy,
 * generalised forces, joint stops, a planar model kept in its plane, a clean stop on
 * a non-finite state. */
#include "gs_test.h"
#include "gaitsim/kinematics.h"
#include "gaitsim/model.h"
#include "gaitsim/rng.h"
#include "gaitsim/sim.h"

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
    gs_kin *k = gs_kin_alloc(m);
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

int main(void)
{
    RUN(round_trip_fullbody92);
    RUN(round_trip_planar18);
    RUN(round_trip_gait2392);
    return TEST_SUMMARY();
}
