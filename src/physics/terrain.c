/* terrain.c: the flat, slippery and uneven grounds (see gaitsim/terrain.h). */
#include "gaitsim/terrain.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define DEFAULT_MU 0.8     /* the paper's normal ground (Koo, Hwangbo & Koo, Sci Rep 2023, Methods) */
#define DEFAULT_RUN_IN 5.0 /* m of flat ground before the change (same source) */
/* Softness of the saturation of the octave sum: h = H tanh(n / NOISE_SOFT) keeps |h| < H
 * for any noise value n, so the height bound is exact rather than an empirical bound of
 * the noise, while values of n up to about 0.3 pass nearly linearly. */
#define NOISE_SOFT 0.5

static void terrain_defaults(gs_terrain *t)
{
    memset(t, 0, sizeof *t);
    t->type = GS_TERRAIN_FLAT;
    t->mu = DEFAULT_MU;
    t->mu_far = DEFAULT_MU;
    t->run_in = DEFAULT_RUN_IN;
    t->blend = 1.0;
    t->wavelength = 1.0;
    t->octaves = 3;
}

void gs_terrain_flat(gs_terrain *t, double mu)
{
    terrain_defaults(t);
    t->mu = t->mu_far = mu;
}

void gs_terrain_slippery(gs_terrain *t, double mu_far)
{
    terrain_defaults(t);
    t->type = GS_TERRAIN_SLIPPERY;
    t->mu_far = mu_far;
}

void gs_terrain_uneven(gs_terrain *t, double height_scale, uint64_t seed)
{
    terrain_defaults(t);
    t->type = GS_TERRAIN_UNEVEN;
    t->height_scale = height_scale;
    t->seed = seed;
    gs_perlin_permutation(t->perm, seed);
}

/* A number in [lo, hi] after "name:"; 0 on success. */
static int parse_value(const char *text, double lo, double hi, double *out)
{
    char *end;
    double v = strtod(text, &end);
    if (end == text || *end != '\0' || !isfinite(v) || v < lo || v > hi) return -1;
    *out = v;
    return 0;
}

int gs_terrain_parse(gs_terrain *t, const char *spec, uint64_t seed, char *err, size_t errsz)
{
    double v;
    if (strcmp(spec, "flat") == 0) { gs_terrain_flat(t, DEFAULT_MU); return 0; }
    if (strncmp(spec, "flat:", 5) == 0 && parse_value(spec + 5, 0.0, 10.0, &v) == 0) {
        gs_terrain_flat(t, v);
        return 0;
    }
    if (strncmp(spec, "slippery:", 9) == 0 && parse_value(spec + 9, 0.0, 10.0, &v) == 0) {
        gs_terrain_slippery(t, v);
        return 0;
    }
    if (strncmp(spec, "uneven:", 7) == 0 && parse_value(spec + 7, 0.0, 1.0, &v) == 0) {
        gs_terrain_uneven(t, v, seed);
        return 0;
    }
    snprintf(err, errsz, "terrain '%s': expected flat, flat:MU, slippery:MU (MU in [0, 10]) "
             "or uneven:H (H in [0, 1] m)", spec);
    return -1;
}

/* Quintic step from 0 at x = a to 1 at x = a + len, and its derivative. */
static double blend_in(double x, double a, double len, double *deriv)
{
    double t = (x - a) / len;
    *deriv = 0.0;
    if (t <= 0.0) return 0.0;
    if (t >= 1.0) return 1.0;
    *deriv = 30.0 * t * t * (t * (t - 2.0) + 1.0) / len;
    return t * t * t * (t * (t * 6.0 - 15.0) + 10.0);
}

double gs_terrain_height(const gs_terrain *t, double x, double z, double grad[2])
{
    if (grad) grad[0] = grad[1] = 0.0;
    if (t->type != GS_TERRAIN_UNEVEN || x <= t->run_in || t->height_scale <= 0.0) return 0.0;

    /* octave sum n(x, z), normalised by the sum of the amplitudes */
    double n = 0.0, nx = 0.0, nz = 0.0, amp = 1.0, amp_sum = 0.0, freq = 1.0 / t->wavelength;
    for (int k = 0; k < t->octaves; k++) {
        double g[3];
        /* each octave reads its own slice of the 3-D noise, away from the integer lattice */
        n += amp * gs_perlin3(t->perm, x * freq, z * freq, 0.371 + 1.618 * k, g);
        nx += amp * freq * g[0];
        nz += amp * freq * g[1];
        amp_sum += amp;
        amp *= 0.5;
        freq *= 2.0;
    }
    n /= amp_sum; nx /= amp_sum; nz /= amp_sum;

    double ds, s = blend_in(x, t->run_in, t->blend, &ds);
    double th = tanh(n / NOISE_SOFT), dth = (1.0 - th * th) / NOISE_SOFT;
    double H = t->height_scale;
    if (grad) {
        grad[0] = H * (ds * th + s * dth * nx);
        grad[1] = H * s * dth * nz;
    }
    return H * s * th;
}

double gs_terrain_mu(const gs_terrain *t, double x, double z)
{
    (void)z;
    if (t->type == GS_TERRAIN_SLIPPERY && x >= t->run_in) return t->mu_far;
    return t->mu;
}
