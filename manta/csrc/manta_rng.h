/* manta's counter-based noise generator, bit-identical to manta/rng.py (the contract).
 *
 *   mix(x)      = splitmix64 finaliser of (x + 0x9E3779B97F4A7C15)   (uint64, wrapping)
 *   key(seed)   = mix(seed)
 *   bits(s, c)  = mix(key(s) ^ mix(c))                   draw number c of stream s
 *   uniform     = ((bits >> 11) + 0.5) * 2**-53          in (0, 1), never 0 or 1
 *   normal(s,n) = sqrt(-2 ln U(s, 2n)) * cos(2 pi U(s, 2n + 1))      (Box-Muller, cosine branch)
 *
 * Channel j of noise block n is normal(seed, n * n_channels + j). The generator has no hidden
 * state: everything is a pure function of (key, counter), so it is thread-safe by construction.
 * Compile without FMA contraction (-ffp-contract=off) to keep the products rounded like numpy.
 */
#ifndef MANTA_RNG_H
#define MANTA_RNG_H

#include <math.h>
#include <stdint.h>

#define MANTA_RNG_GOLDEN 0x9E3779B97F4A7C15ULL
#define MANTA_RNG_M1 0xBF58476D1CE4E5B9ULL
#define MANTA_RNG_M2 0x94D049BB133111EBULL
#define MANTA_RNG_TWO_PI 6.283185307179586
#define MANTA_RNG_INV_2_53 (1.0 / 9007199254740992.0)

static inline uint64_t manta_rng_mix(uint64_t x) {
    uint64_t z = x + MANTA_RNG_GOLDEN;
    z = (z ^ (z >> 30)) * MANTA_RNG_M1;
    z = (z ^ (z >> 27)) * MANTA_RNG_M2;
    return z ^ (z >> 31);
}

/* The stream key of a seed; negative seeds wrap modulo 2**64 like numpy's int64 -> uint64. */
static inline uint64_t manta_rng_key(int64_t seed) {
    return manta_rng_mix((uint64_t)seed);
}

static inline double manta_rng_uniform(uint64_t key, uint64_t counter) {
    uint64_t bits = manta_rng_mix(key ^ manta_rng_mix(counter));
    return ((double)(bits >> 11) + 0.5) * MANTA_RNG_INV_2_53;
}

/* Standard normal number n of the stream with `key`. */
static inline double manta_rng_normal(uint64_t key, uint64_t n) {
    double u1 = manta_rng_uniform(key, 2 * n);
    double u2 = manta_rng_uniform(key, 2 * n + 1);
    return sqrt(-2.0 * log(u1)) * cos(MANTA_RNG_TWO_PI * u2);
}

/* out[j] = sigma[j] * normal(key, block * n + j), j < n. */
static inline void manta_rng_block(uint64_t key, uint64_t block, int n, const double *sigma,
                                   double *out) {
    int j;
    for (j = 0; j < n; ++j) {
        out[j] = sigma[j] * manta_rng_normal(key, block * (uint64_t)n + (uint64_t)j);
    }
}

#endif /* MANTA_RNG_H */
