/* test_terrain.c: the three grounds against their definitions: friction switch at the
 * run-in, heights bounded by H, zero before the run-in and continuous across it,
 * reproducible per seed, analytic slopes against finite differences. */
#include "gs_test.h"
#include "gaitsim/terrain.h"

#include <string.h>

TEST(flat_and_slippery_friction)
{
    gs_terrain t;
    char err[256];
    CHECK(gs_terrain_parse(&t, "flat", 0, err, sizeof err) == 0, "%s", err);
    CHECK_NEAR(gs_terrain_mu(&t, 100.0, 3.0), 0.8, 0.0, "flat default mu");
    CHECK_NEAR(gs_terrain_height(&t, 7.0, 1.0, NULL), 0.0, 0.0, "flat height");
    CHECK(gs_terrain_parse(&t, "slippery:0.25", 0, err, sizeof err) == 0, "%s", err);
    CHECK_NEAR(gs_terrain_mu(&t, 4.999, 0.0), 0.8, 0.0, "before 5 m");
    CHECK_NEAR(gs_terrain_mu(&t, 5.0, 0.0), 0.25, 0.0, "at 5 m");
    CHECK_NEAR(gs_terrain_mu(&t, 12.0, -2.0), 0.25, 0.0, "far");
    t.run_in = 2.0;
    CHECK_NEAR(gs_terrain_mu(&t, 2.5, 0.0), 0.25, 0.0, "configurable run-in");
    CHECK_NEAR(gs_terrain_height(&t, 7.0, 1.0, NULL), 0.0, 0.0, "slippery is flat");
}

TEST(parse_rejects_bad_specs)
{
    gs_terrain t;
    char err[256] = "";
    const char *bad[] = { "", "ice", "slippery", "slippery:", "slippery:abc", "slippery:-1",
                          "uneven:0.02x", "uneven:2", "flat:nan" };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        err[0] = '\0';
        CHECK(gs_terrain_parse(&t, bad[i], 0, err, sizeof err) == -1, "'%s' accepted", bad[i]);
        CHECK(strstr(err, "expected") != NULL, "message for '%s': %s", bad[i], err);
    }
}

TEST(perlin_lattice_zero_and_gradient)
{
    unsigned char perm[512];
    gs_perlin_permutation(perm, 7);
    /* gradient noise is zero at every lattice point (Perlin 2002) */
    for (int i = -3; i < 4; i++)
        CHECK_NEAR(gs_perlin3(perm, i, 2 * i, 5 - i, NULL), 0.0, 1e-15, "lattice %d", i);
    double maxabs = 0.0, maxerr = 0.0;
    for (int i = 0; i < 2000; i++) {
        double p[3] = { 0.0137 * i, 0.0291 * i - 7.0, 0.5 + 0.00713 * i }, g[3];
        double v = gs_perlin3(perm, p[0], p[1], p[2], g);
        if (fabs(v) > maxabs) maxabs = fabs(v);
        for (int k = 0; k < 3; k++) {
            double h = 1e-6, a[3] = { p[0], p[1], p[2] }, b[3] = { p[0], p[1], p[2] };
            a[k] += h; b[k] -= h;
            double fd = (gs_perlin3(perm, a[0], a[1], a[2], NULL) - gs_perlin3(perm, b[0], b[1], b[2], NULL)) / (2 * h);
            if (fabs(fd - g[k]) > maxerr) maxerr = fabs(fd - g[k]);
        }
    }
    CHECK(maxabs > 0.3 && maxabs <= 1.1, "noise range %g", maxabs);
    CHECK(maxerr < 1e-6, "analytic gradient vs central difference: %g", maxerr);
}

TEST(uneven_bounded_and_smooth)
{
    const double H = 0.04;
    gs_terrain t;
    gs_terrain_uneven(&t, H, 42);
    double maxabs = 0.0, max_before = 0.0, maxerr = 0.0;
    for (int i = 0; i < 300; i++)
        for (int j = 0; j < 40; j++) {
            double x = -1.0 + 0.05 * i, z = -1.0 + 0.05 * j, g[2];
            double h = gs_terrain_height(&t, x, z, g);
            if (x <= 5.0 && fabs(h) > max_before) max_before = fabs(h);
            if (fabs(h) > maxabs) maxabs = fabs(h);
            double e = 1e-6;
            double fx = (gs_terrain_height(&t, x + e, z, NULL) - gs_terrain_height(&t, x - e, z, NULL)) / (2 * e);
            double fz = (gs_terrain_height(&t, x, z + e, NULL) - gs_terrain_height(&t, x, z - e, NULL)) / (2 * e);
            if (fabs(fx - g[0]) > maxerr) maxerr = fabs(fx - g[0]);
            if (fabs(fz - g[1]) > maxerr) maxerr = fabs(fz - g[1]);
        }
    CHECK(maxabs < H, "max |h| = %g, H = %g", maxabs, H);
    CHECK(maxabs > 0.3 * H, "terrain is not flat: max |h| = %g", maxabs);
    CHECK_NEAR(max_before, 0.0, 0.0, "flat over the run-in");
    CHECK(maxerr < 1e-6, "slope vs central difference: %g", maxerr);
    /* the fade-in is C2: height and slope start from zero at the run-in */
    double g[2];
    double h = gs_terrain_height(&t, 5.0 + 1e-3, 0.3, g);
    CHECK(fabs(h) < 1e-7 && fabs(g[0]) < 1e-4, "just past 5 m: h %g slope %g", h, g[0]);
}

TEST(uneven_seeds)
{
    gs_terrain a, b, c;
    gs_terrain_uneven(&a, 0.03, 1);
    gs_terrain_uneven(&b, 0.03, 1);
    gs_terrain_uneven(&c, 0.03, 2);
    double same = 0.0, diff = 0.0;
    for (int i = 0; i < 500; i++) {
        double x = 6.0 + 0.02 * i, z = 0.1 * (i % 7) - 0.3;
        double ha = gs_terrain_height(&a, x, z, NULL);
        same = fmax(same, fabs(ha - gs_terrain_height(&b, x, z, NULL)));
        diff = fmax(diff, fabs(ha - gs_terrain_height(&c, x, z, NULL)));
    }
    CHECK_NEAR(same, 0.0, 0.0, "same seed, same terrain");
    CHECK(diff > 0.01, "different seeds differ: max difference %g m", diff);
}

int main(void)
{
    RUN(flat_and_slippery_friction);
    RUN(parse_rejects_bad_specs);
    RUN(perlin_lattice_zero_and_gradient);
    RUN(uneven_bounded_and_smooth);
    RUN(uneven_seeds);
    return TEST_SUMMARY();
}
