/* gaitsim/rng.h: deterministic random numbers for learning.
 *
 * xoshiro256** (Blackman & Vigna, "Scrambled linear pseudorandom number generators",
 * ACM TOMS 47(4), 2021), seeded through splitmix64 (Steele, Lea & Flood, OOPSLA 2014).
 * A generator is 32 bytes of plain state: copy it, save it in a checkpoint, restore it.
 * Independent streams come from gs_rng_seed(seed, stream): every environment and the
 * trainer own one, so results never depend on which thread drew a number. */
#ifndef GAITSIM_RNG_H
#define GAITSIM_RNG_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct {
    uint64_t s[4]; /* xoshiro256** state, never all zero */
} gs_rng;

/* Stream `stream` of seed `seed`: splitmix64 applied to a mix of both. */
void gs_rng_seed(gs_rng *r, uint64_t seed, uint64_t stream);
uint64_t gs_rng_u64(gs_rng *r);
double gs_rng_uniform(gs_rng *r);              /* [0, 1), 53 random bits */
double gs_rng_normal(gs_rng *r);               /* standard normal (Box-Muller; the sine half is dropped so the state stays 32 bytes) */
uint32_t gs_rng_below(gs_rng *r, uint32_t n);  /* uniform integer in [0, n), n > 0, unbiased */
void gs_rng_shuffle(gs_rng *r, int *idx, int n); /* Fisher-Yates */

#ifdef __cplusplus
}
#endif

#endif
