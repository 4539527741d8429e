/* rng.c: xoshiro256** and splitmix64 (see gaitsim/rng.h for the references). */
#include "gaitsim/rng.h"

#include <math.h>

static uint64_t splitmix64(uint64_t *x)
{
    uint64_t z = (*x += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

static uint64_t rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

void gs_rng_seed(gs_rng *r, uint64_t seed, uint64_t stream)
{
    uint64_t x = seed;
    uint64_t salt = splitmix64(&x) ^ (stream * 0xD1B54A32D192ED03ull);
    x = salt;
    for (int i = 0; i < 4; i++) r->s[i] = splitmix64(&x);
    if (!(r->s[0] | r->s[1] | r->s[2] | r->s[3])) r->s[0] = 1;
}

uint64_t gs_rng_u64(gs_rng *r)
{
    uint64_t *s = r->s;
    uint64_t result = rotl(s[1] * 5, 7) * 9;
    uint64_t t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = rotl(s[3], 45);
    return result;
}

double gs_rng_uniform(gs_rng *r) { return (double)(gs_rng_u64(r) >> 11) * 0x1.0p-53; }

double gs_rng_normal(gs_rng *r)
{
    double u1 = 1.0 - gs_rng_uniform(r); /* (0, 1] so the log is finite */
    double u2 = gs_rng_uniform(r);
    return sqrt(-2.0 * log(u1)) * cos(6.283185307179586 * u2);
}

uint32_t gs_rng_below(gs_rng *r, uint32_t n)
{
    /* Lemire's multiply-shift with rejection (ACM TOMACS 29(1), 2019). */
    uint64_t m = (uint64_t)(uint32_t)(gs_rng_u64(r) >> 32) * n;
    uint32_t low = (uint32_t)m;
    if (low < n) {
        uint32_t threshold = (uint32_t)(-n) % n;
        while (low < threshold) {
            m = (uint64_t)(uint32_t)(gs_rng_u64(r) >> 32) * n;
            low = (uint32_t)m;
        }
    }
    return (uint32_t)(m >> 32);
}

void gs_rng_shuffle(gs_rng *r, int *idx, int n)
{
    for (int i = n - 1; i > 0; i--) {
        int j = (int)gs_rng_below(r, (uint32_t)(i + 1));
        int t = idx[i];
        idx[i] = idx[j];
        idx[j] = t;
    }
}
