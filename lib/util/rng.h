/* Deterministic pseudo-random numbers (splitmix64 seeding a xoshiro256** generator): the same
 * seed gives the same stream on every machine, which synthetic data and training need. */
#ifndef AVFACE_RNG_H
#define AVFACE_RNG_H

#include <stdint.h>

typedef struct {
    uint64_t s[4];
} rng_t;

void rng_seed(rng_t *r, uint64_t seed);
uint64_t rng_u64(rng_t *r);
/* Uniform in [0, 1). */
double rng_uniform(rng_t *r);
/* Uniform in [lo, hi). */
double rng_range(rng_t *r, double lo, double hi);
/* Standard normal (Box-Muller, one value per call). */
double rng_normal(rng_t *r);

#endif
