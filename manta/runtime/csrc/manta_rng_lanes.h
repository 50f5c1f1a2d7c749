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
 * so the out-of-order core overlaps the groups' hash chains; the slow pass gathers those lanes
 * and runs their first wedge test four at a time (the exp of manta_rng.h is a polynomial, so
 * the lanes round it as the scalar code does); the tail and rejected draws go on one by one
 * through manta_rng.h's own slow path. Without AVX2 the same loop runs one number at a time.
 * Include after manta_rng.h. */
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

/* u = 2 U(bits) - 1 on 4 lanes, exactly as manta_rng_u: x = bits >> 11 (< 2**53) as a
 * double through the 2**84 / 2**52 exponent trick (each half exact, their sum exact), then
 * (x + 0.5) 2**-52 - 1 (the two power-of-two scalings of 2 U - 1 in one product: exact). */
static inline __m256d manta_lanes_u(__m256i bits) {
    const __m256i magic52 = _mm256_set1_epi64x(0x4330000000000000LL);   /* 2**52 */
    const __m256i magic84 = _mm256_set1_epi64x(0x4530000000000000LL);   /* 2**84 */
    __m256i x = _mm256_srli_epi64(bits, 11);
    __m256d hi = _mm256_sub_pd(_mm256_castsi256_pd(_mm256_or_si256(_mm256_srli_epi64(x, 32),
                                                                    magic84)),
                               _mm256_set1_pd(19342813118337666422669312.0));  /* 2**84 + 2**52 */
    __m256d lo = _mm256_castsi256_pd(_mm256_blend_epi32(x, magic52, 0xAA));
    return _mm256_sub_pd(_mm256_mul_pd(_mm256_add_pd(_mm256_add_pd(hi, lo), _mm256_set1_pd(0.5)),
                                       _mm256_set1_pd(2.0 * MANTA_RNG_INV_2_53)),
                         _mm256_set1_pd(1.0));
}

/* The vector pass over lanes i .. end - 1 (whole groups of 4): fast-path numbers into out;
 * returns how many groups hold a slow lane, listed in slow[] (first lane) and masks[] (bit k
 * set: lane k was fast). */
static inline int manta_lanes_fast(double *out, const uint64_t *keys, long i, long end,
                                   uint64_t m, double sigma, long *slow, int *masks,
                                   uint64_t *gbits) {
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
        u = manta_lanes_u(bits);
        /* table loads one by one: gathers are slow on some x86 cores */
        ratio = _mm256_set_pd(MANTA_RNG_ZIG_RATIO[l[3]], MANTA_RNG_ZIG_RATIO[l[2]],
                              MANTA_RNG_ZIG_RATIO[l[1]], MANTA_RNG_ZIG_RATIO[l[0]]);
        v = _mm256_mul_pd(u, _mm256_set_pd(MANTA_RNG_ZIG_X[l[3]], MANTA_RNG_ZIG_X[l[2]],
                                           MANTA_RNG_ZIG_X[l[1]], MANTA_RNG_ZIG_X[l[0]]));
        fast = _mm256_movemask_pd(_mm256_cmp_pd(_mm256_andnot_pd(sign, u), ratio, _CMP_LT_OQ));
        _mm256_storeu_pd(out + i, _mm256_mul_pd(sg, v));
        slow[ns] = i;
        masks[ns] = fast;
        _mm256_storeu_si256((__m256i *)(gbits + 4 * ns), bits);
        ns += fast != 15;
    }
    return ns;
}

/* U(bits) = ((bits >> 11) + 0.5) 2**-53 on 4 lanes (manta_rng_u), exactly. */
static inline __m256d manta_lanes_uniform(__m256i bits) {
    const __m256i magic52 = _mm256_set1_epi64x(0x4330000000000000LL);
    const __m256i magic84 = _mm256_set1_epi64x(0x4530000000000000LL);
    __m256i x = _mm256_srli_epi64(bits, 11);
    __m256d hi = _mm256_sub_pd(_mm256_castsi256_pd(_mm256_or_si256(_mm256_srli_epi64(x, 32),
                                                                    magic84)),
                               _mm256_set1_pd(19342813118337666422669312.0));
    __m256d lo = _mm256_castsi256_pd(_mm256_blend_epi32(x, magic52, 0xAA));
    return _mm256_mul_pd(_mm256_add_pd(_mm256_add_pd(hi, lo), _mm256_set1_pd(0.5)),
                         _mm256_set1_pd(MANTA_RNG_INV_2_53));
}

/* manta_rng_exp_small on 4 lanes: the same operations in the same order. */
static inline __m256d manta_lanes_exp_small(__m256d a) {
#define MANTA_LANES_C(k) _mm256_set1_pd(MANTA_RNG_EXP_TAYLOR[k])
#define MANTA_LANES_PAIR(k, x) \
    _mm256_add_pd(MANTA_LANES_C(k), _mm256_mul_pd(MANTA_LANES_C(k + 1), x))
    __m256d r = _mm256_mul_pd(_mm256_set1_pd(0.25), a), r2 = _mm256_mul_pd(r, r);
    __m256d r4 = _mm256_mul_pd(r2, r2), p;
    __m256d s0 = _mm256_add_pd(MANTA_LANES_PAIR(0, r), _mm256_mul_pd(MANTA_LANES_PAIR(2, r), r2));
    __m256d s1 = _mm256_add_pd(MANTA_LANES_PAIR(4, r), _mm256_mul_pd(MANTA_LANES_PAIR(6, r), r2));
    __m256d s2 = _mm256_add_pd(MANTA_LANES_PAIR(8, r), _mm256_mul_pd(MANTA_LANES_C(10), r2));
    p = _mm256_add_pd(_mm256_add_pd(s0, _mm256_mul_pd(s1, r4)),
                      _mm256_mul_pd(s2, _mm256_mul_pd(r4, r4)));
#undef MANTA_LANES_PAIR
#undef MANTA_LANES_C
    p = _mm256_mul_pd(p, p);
    return _mm256_mul_pd(p, p);
}

/* Attempt 0 of four slow draws (keys k, draws bits, counter c; k0 = mix(SALT), m1 and m3 =
 * (4c + 1) and (4c + 3) times golden) as manta_rng_normal_slow does it, the wedge test in the
 * lanes; a tail draw (layer 0) and a rejected one go on one by one. out[idx[q]] = sigma times
 * the normal, for the first `valid` lanes. */
static inline void manta_lanes_slow4(double *out, const long *idx, const uint64_t *k,
                                   const uint64_t *bits, int valid, uint64_t c, uint64_t k0,
                                   uint64_t m1, uint64_t m3, double sigma) {
    __m256i vb = _mm256_loadu_si256((const __m256i *)bits);
    __m256i ka = manta_lanes_mix(_mm256_xor_si256(_mm256_loadu_si256((const __m256i *)k),
                                                _mm256_set1_epi64x((long long)k0)));
    __m256d u1 = manta_lanes_uniform(manta_lanes_mix(_mm256_add_epi64(
        ka, _mm256_set1_epi64x((long long)m1))));
    uint64_t b3[4];
    int64_t l[4];
    double xs[4];
    __m256d u = manta_lanes_u(vb), xi, xi1, xx, xx2, f0, f1;
    int acc, q;
    _mm256_storeu_si256((__m256i *)b3, manta_lanes_mix(_mm256_add_epi64(
        ka, _mm256_set1_epi64x((long long)m3))));
    _mm256_storeu_si256((__m256i *)l, _mm256_and_si256(vb, _mm256_set1_epi64x(255)));
    xi = _mm256_set_pd(MANTA_RNG_ZIG_X[l[3]], MANTA_RNG_ZIG_X[l[2]], MANTA_RNG_ZIG_X[l[1]],
                       MANTA_RNG_ZIG_X[l[0]]);
    xi1 = _mm256_set_pd(MANTA_RNG_ZIG_X[l[3] + 1], MANTA_RNG_ZIG_X[l[2] + 1],
                        MANTA_RNG_ZIG_X[l[1] + 1], MANTA_RNG_ZIG_X[l[0] + 1]);
    xx = _mm256_mul_pd(u, xi);
    xx2 = _mm256_mul_pd(xx, xx);
    f0 = manta_lanes_exp_small(_mm256_mul_pd(_mm256_set1_pd(-0.5),
                                           _mm256_sub_pd(_mm256_mul_pd(xi, xi), xx2)));
    f1 = manta_lanes_exp_small(_mm256_mul_pd(_mm256_set1_pd(-0.5),
                                           _mm256_sub_pd(_mm256_mul_pd(xi1, xi1), xx2)));
    acc = _mm256_movemask_pd(_mm256_cmp_pd(_mm256_add_pd(f1, _mm256_mul_pd(
        u1, _mm256_sub_pd(f0, f1))), _mm256_set1_pd(1.0), _CMP_LT_OQ));
    _mm256_storeu_pd(xs, xx);
    for (q = 0; q < valid; ++q) {
        double v;
        if (l[q] == 0) v = manta_rng_normal_slow(k[q], c, bits[q]);            /* the tail */
        else if (acc >> q & 1) v = xs[q];
        else v = manta_rng_normal_slow_from(k[q], c, b3[q], 1);
        out[idx[q]] = sigma * v;
    }
}
#endif

#define MANTA_LANES_CHUNK 256   /* lanes per vector pass: its slow list lives on the stack */

static inline void manta_lanes_fill(double *out, const uint64_t *keys, long n, uint64_t c,
                                    double sigma) {
    const uint64_t m = c * MANTA_RNG_GOLDEN;
    const uint64_t k0 = manta_rng_mix(MANTA_RNG_ZIG_SALT), m1 = (4 * c + 1) * MANTA_RNG_GOLDEN,
                   m3 = (4 * c + 3) * MANTA_RNG_GOLDEN;
    long i = 0;
#if defined(__AVX2__)
    while (i + 4 <= n) {
        long end = i + MANTA_LANES_CHUNK < n ? i + MANTA_LANES_CHUNK : n, g;
        long slow[MANTA_LANES_CHUNK / 4], idx[MANTA_LANES_CHUNK + 4];
        int masks[MANTA_LANES_CHUNK / 4], ns, s, q = 0, r;
        uint64_t gbits[MANTA_LANES_CHUNK], sk[MANTA_LANES_CHUNK + 4], sb[MANTA_LANES_CHUNK + 4];
        ns = manta_lanes_fast(out, keys, i, end, m, sigma, slow, masks, gbits);
        i += (end - i) & ~3L;
        for (s = 0; s < ns; ++s) {
            int todo = ~masks[s] & 15;
            for (; todo; todo &= todo - 1) {
                int k = __builtin_ctz((unsigned)todo);
                idx[q] = slow[s] + k;
                sk[q] = keys[slow[s] + k];
                sb[q++] = gbits[4 * s + k];
            }
        }
        for (r = 0; r < q; r += 4) {   /* the slow lanes, gathered, four at a time */
            manta_lanes_slow4(out, idx + r, sk + r, sb + r, q - r < 4 ? q - r : 4, c, k0, m1,
                              m3, sigma);
        }
    }
#endif
    for (; i < n; ++i) out[i] = sigma * manta_lanes_normal(keys[i], c, m);
}

#endif /* MANTA_RNG_LANES_H */
