/* manta's counter-based noise generator, bit-identical to manta/rng.py (the contract).
 *
 *   mix(x)      = splitmix64 finaliser of (x + 0x9E3779B97F4A7C15)   (uint64, wrapping)
 *   key(seed)   = mix(seed)
 *   bits(s, c)  = mix(key(s) ^ mix(c))                   draw number c of stream s
 *   uniform     = ((bits >> 11) + 0.5) * 2**-53          in (0, 1), never 0 or 1
 *   pair k      = r = sqrt(-2 ln U(s, 2k)), a = 2 pi U(s, 2k + 1)    (Box-Muller, both outputs)
 *   normal(s,n) = r cos(a) for n = 2k, r sin(a) for n = 2k + 1       (since manta 0.2.0)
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

/* Both normals of pair k of the stream with `key`: numbers 2k (*z0) and 2k + 1 (*z1). */
static inline void manta_rng_pair(uint64_t key, uint64_t k, double *z0, double *z1) {
    double u1 = manta_rng_uniform(key, 2 * k);
    double u2 = manta_rng_uniform(key, 2 * k + 1);
    double r = sqrt(-2.0 * log(u1));
    double a = MANTA_RNG_TWO_PI * u2;
    *z0 = r * cos(a);
    *z1 = r * sin(a);
}

/* Standard normal number n of the stream with `key`. */
static inline double manta_rng_normal(uint64_t key, uint64_t n) {
    double z0, z1;
    manta_rng_pair(key, n >> 1, &z0, &z1);
    return (n & 1) ? z1 : z0;
}

/* out[j * stride] = sigma[j] * normal(key, block * n + j), j < n: one log, sqrt, sin and cos
 * per two channels (a pair that straddles the block's ends is computed for its one member). */
static inline void manta_rng_block_strided(uint64_t key, uint64_t block, int n,
                                           const double *sigma, double *out, long stride) {
    uint64_t c = block * (uint64_t)n;
    int j = 0;
    double z0, z1;
    if (n > 0 && (c & 1)) {
        out[0] = sigma[0] * manta_rng_normal(key, c);
        j = 1;
    }
    for (; j + 1 < n; j += 2) {
        manta_rng_pair(key, (c + (uint64_t)j) >> 1, &z0, &z1);
        out[(long)j * stride] = sigma[j] * z0;
        out[(long)(j + 1) * stride] = sigma[j + 1] * z1;
    }
    if (j < n) out[(long)j * stride] = sigma[j] * manta_rng_normal(key, c + (uint64_t)j);
}

/* out[j] = sigma[j] * normal(key, block * n + j), j < n. */
static inline void manta_rng_block(uint64_t key, uint64_t block, int n, const double *sigma,
                                   double *out) {
    manta_rng_block_strided(key, block, n, sigma, out, 1);
}

#endif /* MANTA_RNG_H */
