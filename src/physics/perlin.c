/* perlin.c: improved gradient noise, after Perlin, "Improving noise", ACM Transactions
 * on Graphics 21(3) 681-682 (2002): the quintic fade 6t^5 - 15t^4 + 10t^3 (continuous
 * second derivative across cells) and gradients taken from the 12 edge directions of a
 * cube, picked by hashing the cell corner through a permutation table. Written here
 * from the paper's description, with the analytic derivative added for contact normals. */
#include "gaitsim/terrain.h"
#include "gaitsim/rng.h"

#include <math.h>

static double fade(double t) { return t * t * t * (t * (t * 6.0 - 15.0) + 10.0); }
static double fade_deriv(double t) { return 30.0 * t * t * (t * (t - 2.0) + 1.0); }

/* Perlin 2002's gradient choice: the low 4 bits of the hash pick two of the three
 * offsets (12 cube edges, 4 of them repeated to make 16) and their signs. */
static void gradient(int hash, double g[3])
{
    int h = hash & 15;
    int u = h < 8 ? 0 : 1;                              /* x, else y */
    int v = h < 4 ? 1 : (h == 12 || h == 14 ? 0 : 2);   /* y, x or z */
    g[0] = g[1] = g[2] = 0.0;
    g[u] += (h & 1) ? -1.0 : 1.0;
    g[v] += (h & 2) ? -1.0 : 1.0;
}

double gs_perlin3(const unsigned char perm[512], double x, double y, double z, double grad[3])
{
    double fx = floor(x), fy = floor(y), fz = floor(z);
    int X = (int)((long long)fx & 255), Y = (int)((long long)fy & 255), Z = (int)((long long)fz & 255);
    double d[3] = { x - fx, y - fy, z - fz };
    double w[3], dw[3];
    for (int i = 0; i < 3; i++) { w[i] = fade(d[i]); dw[i] = fade_deriv(d[i]); }

    double value = 0.0, dv[3] = { 0.0, 0.0, 0.0 };
    for (int corner = 0; corner < 8; corner++) {
        int cx = corner & 1, cy = (corner >> 1) & 1, cz = (corner >> 2) & 1;
        int hash = perm[perm[perm[X + cx] + Y + cy] + Z + cz];
        double g[3], off[3] = { d[0] - cx, d[1] - cy, d[2] - cz };
        gradient(hash, g);
        double dot = g[0] * off[0] + g[1] * off[1] + g[2] * off[2];
        /* trilinear weight of this corner and its derivative along each axis */
        double wx = cx ? w[0] : 1.0 - w[0], wy = cy ? w[1] : 1.0 - w[1], wz = cz ? w[2] : 1.0 - w[2];
        double sx = cx ? dw[0] : -dw[0], sy = cy ? dw[1] : -dw[1], sz = cz ? dw[2] : -dw[2];
        double weight = wx * wy * wz;
        value += weight * dot;
        dv[0] += sx * wy * wz * dot + weight * g[0];
        dv[1] += wx * sy * wz * dot + weight * g[1];
        dv[2] += wx * wy * sz * dot + weight * g[2];
    }
    if (grad) { grad[0] = dv[0]; grad[1] = dv[1]; grad[2] = dv[2]; }
    return value;
}

void gs_perlin_permutation(unsigned char perm[512], uint64_t seed)
{
    int p[256];
    gs_rng rng;
    gs_rng_seed(&rng, seed, 0x7e77a1);
    for (int i = 0; i < 256; i++) p[i] = i;
    gs_rng_shuffle(&rng, p, 256);
    for (int i = 0; i < 512; i++) perm[i] = (unsigned char)p[i & 255];
}
