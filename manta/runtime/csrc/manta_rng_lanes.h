/* manta_rng.h's normals four at a time (AVX2), for the batch kernel's C tick: the same integer and
 * floating-point operations lane by lane, so the same numbers bit for bit.
 *
 *   manta_lanes_normal(key, c, m)   normal number c of stream `key`, given m = c * golden
 *   manta_lanes_fill(out, keys, n, c, sigma)
 *       out[i] = sigma * normal(keys[i], c), i < n: one counter, a key per lane (N copies'
 *       channel j of one noise block), the counter's product with golden shared by the lanes.
 *
 * Two passes per chunk of lanes: the vector pass writes every lane's fast-path number (98.5 %
 * of draws) and lists the groups of four that hold a slow lane, with no data-dependent branch,
 * so the out-of-order core overlaps the groups' hash chains; the slow pass then redraws those
 * lanes one by one through manta_rng.h's own manta_rng_normal_slow. Without AVX2 the same loop
 * runs one number at a time. Include after manta_rng.h. */
#ifndef MANTA_RNG_LANES_H
#define MANTA_RNG_LANES_H

#include <math.h>
#include <stdint.h>

static inline double manta_lanes_normal(uint64_t key, uint64_t c, uint64_t m) {
    uint64_t bits = manta_rng_mix(key + m);   /* = manta_rng_bits(key, c) */
    int l = (int)(bits & 255);
    double u = 2.0 * manta_rng_u(bits) - 1.0;
    if (fabs(u) < MANTA_RNG_ZIG_RATIO[l]) return u * MANTA_RNG_ZIG_X[l];
    return manta_rng_normal_slow(key, c, bits);
}

#if defined(__AVX2__)
#include <immintrin.h>

/* a * b modulo 2**64 per 64-bit lane, b a constant (AVX2 has no 64-bit multiply): exact. */
static inline __m256i manta_lanes_mul64(__m256i a, uint64_t b) {
    const __m256i lo32 = _mm256_set1_epi64x((long long)b);
    const __m256i hi32 = _mm256_set1_epi64x((long long)(b >> 32));
    __m256i cross = _mm256_add_epi64(_mm256_mul_epu32(_mm256_srli_epi64(a, 32), lo32),
                                     _mm256_mul_epu32(a, hi32));
    return _mm256_add_epi64(_mm256_mul_epu32(a, lo32), _mm256_slli_epi64(cross, 32));
}

/* manta_rng_mix on 4 lanes. */
static inline __m256i manta_lanes_mix(__m256i x) {
    __m256i z = _mm256_add_epi64(x, _mm256_set1_epi64x((long long)MANTA_RNG_GOLDEN));
    z = manta_lanes_mul64(_mm256_xor_si256(z, _mm256_srli_epi64(z, 30)), MANTA_RNG_M1);
    z = manta_lanes_mul64(_mm256_xor_si256(z, _mm256_srli_epi64(z, 27)), MANTA_RNG_M2);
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

/* The vector pass over lanes i .. end - 1 (whole groups of 4): fast-path numbers into out;
 * returns how many groups hold a slow lane, listed in slow[] (first lane) and masks[] (bit k
 * set: lane k was fast). */
static inline int manta_lanes_fast(double *out, const uint64_t *keys, long i, long end,
                                   uint64_t m, double sigma, long *slow, int *masks) {
    const __m256d sign = _mm256_set1_pd(-0.0), sg = _mm256_set1_pd(sigma);
    const __m256i mc = _mm256_set1_epi64x((long long)m);
    int ns = 0;
    for (; i + 4 <= end; i += 4) {
        __m256i bits = manta_lanes_mix(_mm256_add_epi64(
            _mm256_loadu_si256((const __m256i *)(keys + i)), mc));
        int64_t l[4];
        __m256d u, ratio, v;
        int fast;
        _mm256_storeu_si256((__m256i *)l, _mm256_and_si256(bits, _mm256_set1_epi64x(255)));
        u = _mm256_sub_pd(_mm256_mul_pd(_mm256_set1_pd(2.0), _mm256_mul_pd(
            _mm256_add_pd(manta_lanes_u53(bits), _mm256_set1_pd(0.5)),
            _mm256_set1_pd(MANTA_RNG_INV_2_53))), _mm256_set1_pd(1.0));
        /* table loads one by one: gathers are slow on some x86 cores */
        ratio = _mm256_set_pd(MANTA_RNG_ZIG_RATIO[l[3]], MANTA_RNG_ZIG_RATIO[l[2]],
                              MANTA_RNG_ZIG_RATIO[l[1]], MANTA_RNG_ZIG_RATIO[l[0]]);
        v = _mm256_mul_pd(u, _mm256_set_pd(MANTA_RNG_ZIG_X[l[3]], MANTA_RNG_ZIG_X[l[2]],
                                           MANTA_RNG_ZIG_X[l[1]], MANTA_RNG_ZIG_X[l[0]]));
        fast = _mm256_movemask_pd(_mm256_cmp_pd(_mm256_andnot_pd(sign, u), ratio, _CMP_LT_OQ));
        _mm256_storeu_pd(out + i, _mm256_mul_pd(sg, v));
        slow[ns] = i;
        masks[ns] = fast;
        ns += fast != 15;
    }
    return ns;
}
#endif

#define MANTA_LANES_CHUNK 256   /* lanes per vector pass: its slow list lives on the stack */

static inline void manta_lanes_fill(double *out, const uint64_t *keys, long n, uint64_t c,
                                    double sigma) {
    const uint64_t m = c * MANTA_RNG_GOLDEN;
    long i = 0;
#if defined(__AVX2__)
    while (i + 4 <= n) {
        long end = i + MANTA_LANES_CHUNK < n ? i + MANTA_LANES_CHUNK : n, g;
        long slow[MANTA_LANES_CHUNK / 4];
        int masks[MANTA_LANES_CHUNK / 4], ns, s, k;
        ns = manta_lanes_fast(out, keys, i, end, m, sigma, slow, masks);
        i += (end - i) & ~3L;
        for (s = 0; s < ns; ++s) {
            for (k = 0, g = slow[s]; k < 4; ++k) {
                if (!(masks[s] >> k & 1)) {
                    uint64_t bits = manta_rng_mix(keys[g + k] + m);
                    out[g + k] = sigma * manta_rng_normal_slow(keys[g + k], c, bits);
                }
            }
        }
    }
#endif
    for (; i < n; ++i) out[i] = sigma * manta_lanes_normal(keys[i], c, m);
}

#endif /* MANTA_RNG_LANES_H */
