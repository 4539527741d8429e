/* gaitsim/terrain.h: the grounds of Koo, Hwangbo & Koo, Sci Rep 2023 (Methods), laid
 * along +X, the walking direction, with Y up.
 *
 *   flat          a plane y = 0 with one friction coefficient mu
 *   slippery:MU   y = 0; mu for x < run_in (5 m), then MU (the paper used 0.20 to 0.40)
 *   uneven:H      y = 0 for x < run_in, then improved Perlin noise (Perlin 2002) of height
 *                 scale H (the paper used 0.01 to 0.04 m), faded in from zero height over
 *                 `blend` metres with a quintic step so that the surface and its slope are
 *                 continuous everywhere: there is no edge for a sphere to catch on.
 *
 * The surface is a function y = h(x, z) that spheres are collided against analytically
 * (sim_contact.c), so it has no extent and no cells. A terrain is plain data: copy it. */
#ifndef GAITSIM_TERRAIN_H
#define GAITSIM_TERRAIN_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef enum { GS_TERRAIN_FLAT, GS_TERRAIN_SLIPPERY, GS_TERRAIN_UNEVEN } gs_terrain_type;

typedef struct {
    gs_terrain_type type;
    double mu;           /* friction coefficient on flat ground and on the run-in (0.8) */
    double mu_far;       /* slippery: friction coefficient for x >= run_in */
    double run_in;       /* length along +X before the terrain changes (m, 5) */
    double height_scale; /* uneven: H (m); |h(x, z)| < H everywhere */
    double blend;        /* uneven: length over which the noise fades in after run_in (m, 1) */
    double wavelength;   /* uneven: period of the first noise octave (m, 1) */
    int octaves;         /* uneven: octaves, each half the wavelength and half the amplitude (3) */
    uint64_t seed;       /* uneven: seed of the permutation */
    unsigned char perm[512]; /* uneven: Perlin's permutation of 0..255, repeated twice */
} gs_terrain;

/* Terrain constructors; each fills every field (defaults above). */
void gs_terrain_flat(gs_terrain *t, double mu);
void gs_terrain_slippery(gs_terrain *t, double mu_far);
void gs_terrain_uneven(gs_terrain *t, double height_scale, uint64_t seed);

/* Parses "flat", "flat:MU", "slippery:MU" or "uneven:H". Returns 0, or -1 with "what
 * was expected" in err. */
int gs_terrain_parse(gs_terrain *t, const char *spec, uint64_t seed, char *err, size_t errsz);

/* Ground height h(x, z) (m); grad (may be NULL) gets dh/dx and dh/dz. */
double gs_terrain_height(const gs_terrain *t, double x, double z, double grad[2]);

/* Coulomb friction coefficient at ground point (x, z). */
double gs_terrain_mu(const gs_terrain *t, double x, double z);

/* Improved Perlin noise (Perlin, "Improving noise", ACM TOG 21(3) 681-682, 2002) at
 * (x, y, z), from permutation perm[512]; grad (may be NULL) gets its three partial
 * derivatives. The value lies within about [-1, 1]. */
double gs_perlin3(const unsigned char perm[512], double x, double y, double z, double grad[3]);

/* Fills perm[512] with a permutation of 0..255 (twice) drawn from seed. */
void gs_perlin_permutation(unsigned char perm[512], uint64_t seed);

#ifdef __cplusplus
}
#endif

#endif
