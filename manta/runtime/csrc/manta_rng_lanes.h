/* manta_rng.h's normals four at a time (AVX2), for the batch kernel's C tick: the same integer and
 * floating-point operations lane by lane, so the same numbers bit for bit; the ziggurat's
 * 1.2 % slow draws go one by one through manta_rng.h's own manta_rng_normal_slow.
 *
 *   manta_lanes_normal(key, c, m)   normal number c of stream `key`, given m = mix(c)
 *   manta_lanes_fill(out, keys, ks, counters, mixed, cs, n, sigma, ss)
 *       out[i] = sigma[i*ss] * normal(keys[i*ks], c_i), i < n, where c_i = counters[i*cs]
 *       and mix(c_i) = mixed[i*cs] (NULL: computed here): a key per lane (N copies, one
 *       counter: ks = 1, cs = 0) or a counter per lane (one copy's channels: ks = 0,
 *       cs = 1); ss is 0 (one sigma) or 1 (one per lane).
 * Without AVX2 the same loop runs one number at a time. Include after manta_rng.h. */
#ifndef MANTA_RNG_LANES_H
#define MANTA_RNG_LANES_H

#include <math.h>
#include <stdint.h>

static inline double manta_lanes_normal(uint64_t key, uint64_t c, uint64_t m) {
    uint64_t bits = manta_rng_mix(key ^ m);   /* = manta_rng_bits(key, c) */
    int l = (int)(bits & 255);
    double u = 2.0 * manta_rng_u(bits) - 1.0;
    if (fabs(u) < MANTA_RNG_ZIG_RATIO[l]) return u * MANTA_RNG_ZIG_X[l];
    return manta_rng_normal_slow(key, c, bits);
}

#if defined(__AVX2__)
#include <immintrin.h>

/* a * b modulo 2**64 per 64-bit lane (AVX2 has no 64-bit multiply): exact integers. */
static inline __m256i manta_lanes_mul64(__m256i a, __m256i b) {
    __m256i lo = _mm256_mul_epu32(a, b);
    __m256i cross = _mm256_add_epi64(_mm256_mul_epu32(_mm256_srli_epi64(a, 32), b),
                                     _mm256_mul_epu32(a, _mm256_srli_epi64(b, 32)));
    return _mm256_add_epi64(lo, _mm256_slli_epi64(cross, 32));
}

/* manta_rng_mix on 4 lanes. */
static inline __m256i manta_lanes_mix(__m256i x) {
    __m256i z = _mm256_add_epi64(x, _mm256_set1_epi64x((long long)MANTA_RNG_GOLDEN));
    z = manta_lanes_mul64(_mm256_xor_si256(z, _mm256_srli_epi64(z, 30)),
                          _mm256_set1_epi64x((long long)MANTA_RNG_M1));
    z = manta_lanes_mul64(_mm256_xor_si256(z, _mm256_srli_epi64(z, 27)),
                          _mm256_set1_epi64x((long long)MANTA_RNG_M2));
    return _mm256_xor_si256(z, _mm256_srli_epi64(z, 31));
}

/* (double)(bits >> 11) on 4 lanes, exactly: the high and low 32 bits through the 2**52
 * trick, summed (every step exact: the integer is below 2**53). */
static inline __m256d manta_lanes_u53(__m256i bits) {
    const __m256i magic = _mm256_set1_epi64x(0x4330000000000000LL);
    const __m256d two52 = _mm256_set1_pd(4503599627370496.0);
    __m256i x = _mm256_srli_epi64(bits, 11);
    __m256d hi = _mm256_sub_pd(_mm256_castsi256_pd(_mm256_or_si256(_mm256_srli_epi64(x, 32),
                                                                    magic)), two52);
    __m256d lo = _mm256_sub_pd(_mm256_castsi256_pd(_mm256_or_si256(
        _mm256_and_si256(x, _mm256_set1_epi64x(0xFFFFFFFFLL)), magic)), two52);
    return _mm256_add_pd(_mm256_mul_pd(hi, _mm256_set1_pd(4294967296.0)), lo);
}

static inline __m256i manta_lanes_load(const uint64_t *p, long stride) {
    if (stride == 1) return _mm256_loadu_si256((const __m256i *)p);
    if (stride == 0) return _mm256_set1_epi64x((long long)p[0]);
    return _mm256_set_epi64x((long long)p[3 * stride], (long long)p[2 * stride],
                             (long long)p[stride], (long long)p[0]);
}
#endif

static inline void manta_lanes_fill(double *out, const uint64_t *keys, long ks,
                                    const uint64_t *counters, const uint64_t *mixed, long cs,
                                    long n, const double *sigma, long ss) {
    long i = 0;
#if defined(__AVX2__)
    const __m256d sign = _mm256_set1_pd(-0.0);
    for (; i + 4 <= n; i += 4) {
        __m256i mc = mixed ? manta_lanes_load(mixed + i * cs, cs)
                           : manta_lanes_mix(manta_lanes_load(counters + i * cs, cs));
        __m256i bits = manta_lanes_mix(_mm256_xor_si256(manta_lanes_load(keys + i * ks, ks),
                                                        mc));
        int64_t l[4];
        __m256d u, ratio, v, sg;
        int m, k;
        _mm256_storeu_si256((__m256i *)l, _mm256_and_si256(bits, _mm256_set1_epi64x(255)));
        u = _mm256_sub_pd(_mm256_mul_pd(_mm256_set1_pd(2.0), _mm256_mul_pd(
            _mm256_add_pd(manta_lanes_u53(bits), _mm256_set1_pd(0.5)),
            _mm256_set1_pd(MANTA_RNG_INV_2_53))), _mm256_set1_pd(1.0));
        /* table loads one by one: gathers are slow on some x86 cores */
        ratio = _mm256_set_pd(MANTA_RNG_ZIG_RATIO[l[3]], MANTA_RNG_ZIG_RATIO[l[2]],
                              MANTA_RNG_ZIG_RATIO[l[1]], MANTA_RNG_ZIG_RATIO[l[0]]);
        v = _mm256_mul_pd(u, _mm256_set_pd(MANTA_RNG_ZIG_X[l[3]], MANTA_RNG_ZIG_X[l[2]],
                                           MANTA_RNG_ZIG_X[l[1]], MANTA_RNG_ZIG_X[l[0]]));
        m = _mm256_movemask_pd(_mm256_cmp_pd(_mm256_andnot_pd(sign, u), ratio, _CMP_LT_OQ));
        sg = ss ? _mm256_loadu_pd(sigma + i) : _mm256_set1_pd(sigma[0]);
        _mm256_storeu_pd(out + i, _mm256_mul_pd(sg, v));
        for (k = 0; m != 15 && k < 4; ++k) {
            if (!(m >> k & 1)) {
                long r = i + k;
                uint64_t c = counters[r * cs];
                out[r] = sigma[r * ss] * manta_lanes_normal(
                    keys[r * ks], c, mixed ? mixed[r * cs] : manta_rng_mix(c));
            }
        }
    }
#endif
    for (; i < n; ++i) {
        uint64_t c = counters[i * cs];
        out[i] = sigma[i * ss] * manta_lanes_normal(keys[i * ks], c,
                                                    mixed ? mixed[i * cs] : manta_rng_mix(c));
    }
}

#endif /* MANTA_RNG_LANES_H */
