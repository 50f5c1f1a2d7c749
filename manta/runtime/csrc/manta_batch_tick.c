/* The step rules of manta/stepping/rules.py (`Runtime` of N copies) for the batch kernel:
 * N copies stored copy-minor (component j of copy i at [j * S + i]), one tick in two calls
 * so that nothing is committed when a copy fails under nonfinite="raise":
 *
 *   manta_batch_begin: latch the rated inputs due at tick n (manta_schedule.h), t = t0 + n dt,
 *     noise block n + 1 (channel j of copy i = sigma[j] normal(seed_i, (n + 1) nw + j), the
 *     counter's mix hoisted out of the loop over copies: the same numbers as manta_rng.h's
 *     manta_rng_block), the step, and ok[i] = the copy's check is finite and it has not
 *     diverged before; returns how many copies are not ok;
 *   manta_batch_end: copies not ok keep their state (x_next = x) and publish NaN outputs; the
 *     outputs due at n + 1 are published into `held` (sample-and-hold), fresh[s] set per
 *     output slot. The caller then swaps x and x_next (the commit) and counts the tick.
 * Appended to the kernel's C after manta_rng.h, manta_schedule.h and manta_batch_step. */

/* Every field 8 bytes wide (the ctypes mirror is batch_kernel.BatchState). */
typedef struct {
    double *t, *x, *u_user, *u, *w, *p, *x_next, *y, *check, *held;
    const uint64_t *keys;     /* manta_rng_key(seed_i) */
    const double *sigma, *u_rate, *y_rate, *y_slot_rate;   /* rate 0: every tick */
    unsigned char *ok, *diverged, *fresh;
    int64_t n, nx, nu, nw, ny, n_out_slots, stride, noise_on;
    double t0, dt;
} manta_batch;

int64_t manta_batch_struct_size(void) { return (int64_t)sizeof(manta_batch); }

/* Normal number c of stream `key` given m = mix(c), exactly manta_rng_normal(key, c). */
static inline double batch_normal(uint64_t key, uint64_t c, uint64_t m) {
    uint64_t bits = manta_rng_mix(key ^ m);
    int l = (int)(bits & 255);
    double u = 2.0 * manta_rng_u(bits) - 1.0;
    if (fabs(u) < MANTA_RNG_ZIG_RATIO[l]) return u * MANTA_RNG_ZIG_X[l];
    return manta_rng_normal_slow(key, c, bits);
}

#if defined(__AVX2__)
#include <immintrin.h>

/* a * b modulo 2**64 per 64-bit lane (AVX2 has no 64-bit multiply): exact integers. */
static inline __m256i batch_mul64(__m256i a, __m256i b) {
    __m256i lo = _mm256_mul_epu32(a, b);
    __m256i cross = _mm256_add_epi64(_mm256_mul_epu32(_mm256_srli_epi64(a, 32), b),
                                     _mm256_mul_epu32(a, _mm256_srli_epi64(b, 32)));
    return _mm256_add_epi64(lo, _mm256_slli_epi64(cross, 32));
}

/* manta_rng_mix on 4 lanes (the same integer operations). */
static inline __m256i batch_mix4(__m256i x) {
    __m256i z = _mm256_add_epi64(x, _mm256_set1_epi64x((long long)MANTA_RNG_GOLDEN));
    z = batch_mul64(_mm256_xor_si256(z, _mm256_srli_epi64(z, 30)),
                    _mm256_set1_epi64x((long long)MANTA_RNG_M1));
    z = batch_mul64(_mm256_xor_si256(z, _mm256_srli_epi64(z, 27)),
                    _mm256_set1_epi64x((long long)MANTA_RNG_M2));
    return _mm256_xor_si256(z, _mm256_srli_epi64(z, 31));
}

/* (double)(bits >> 11) on 4 lanes, exactly: the high and low 32 bits converted through the
 * 2**52 trick and summed (every step exact: the integer is below 2**53). */
static inline __m256d batch_u53(__m256i bits) {
    const __m256i magic = _mm256_set1_epi64x(0x4330000000000000LL);
    const __m256d two52 = _mm256_set1_pd(4503599627370496.0);
    __m256i x = _mm256_srli_epi64(bits, 11);
    __m256d hi = _mm256_sub_pd(_mm256_castsi256_pd(_mm256_or_si256(_mm256_srli_epi64(x, 32),
                                                                    magic)), two52);
    __m256d lo = _mm256_sub_pd(_mm256_castsi256_pd(_mm256_or_si256(
        _mm256_and_si256(x, _mm256_set1_epi64x(0xFFFFFFFFLL)), magic)), two52);
    return _mm256_add_pd(_mm256_mul_pd(hi, _mm256_set1_pd(4294967296.0)), lo);
}
#endif

/* w[j*S + i] = sigma[j] * normal(key_i, block*nw + j), copies lo .. lo + n - 1: the numbers
 * of manta_rng_block, four copies at a time where AVX2 is there (the fast path of the
 * ziggurat in lanes, its 1.2 % slow draws one by one through manta_rng.h). */
static void batch_noise(const manta_batch *b, uint64_t block, long lo, long n) {
    long S = (long)b->stride, i;
    int j;
    for (j = 0; j < (int)b->nw; ++j) {
        uint64_t c = block * (uint64_t)b->nw + (uint64_t)j;
        uint64_t mc = manta_rng_mix(c);   /* bits(k, c) = mix(k ^ mix(c)): mix(c) is shared */
        double sg = b->sigma[j], *out = b->w + (long)j * S;
        i = lo;
#if defined(__AVX2__)
        {
            const __m256i vmc = _mm256_set1_epi64x((long long)mc);
            const __m256d sign = _mm256_set1_pd(-0.0), vsg = _mm256_set1_pd(sg);
            for (; i + 4 <= lo + n; i += 4) {
                __m256i bits = batch_mix4(_mm256_xor_si256(
                    _mm256_loadu_si256((const __m256i *)(b->keys + i)), vmc));
                __m256i layer = _mm256_and_si256(bits, _mm256_set1_epi64x(255));
                __m256d u = _mm256_sub_pd(_mm256_mul_pd(_mm256_set1_pd(2.0), _mm256_mul_pd(
                    _mm256_add_pd(batch_u53(bits), _mm256_set1_pd(0.5)),
                    _mm256_set1_pd(MANTA_RNG_INV_2_53))), _mm256_set1_pd(1.0));
                int64_t l[4];
                __m256d ratio, fast, v;
                _mm256_storeu_si256((__m256i *)l, layer);   /* table loads: gathers are slow
                                                              on some x86 cores */
                ratio = _mm256_set_pd(MANTA_RNG_ZIG_RATIO[l[3]], MANTA_RNG_ZIG_RATIO[l[2]],
                                      MANTA_RNG_ZIG_RATIO[l[1]], MANTA_RNG_ZIG_RATIO[l[0]]);
                fast = _mm256_cmp_pd(_mm256_andnot_pd(sign, u), ratio, _CMP_LT_OQ);
                v = _mm256_mul_pd(u, _mm256_set_pd(MANTA_RNG_ZIG_X[l[3]], MANTA_RNG_ZIG_X[l[2]],
                                                   MANTA_RNG_ZIG_X[l[1]], MANTA_RNG_ZIG_X[l[0]]));
                int m = _mm256_movemask_pd(fast), k;
                _mm256_storeu_pd(out + i, _mm256_mul_pd(vsg, v));
                if (m != 15) {
                    for (k = 0; k < 4; ++k) {
                        if (!(m >> k & 1)) out[i + k] = sg * batch_normal(b->keys[i + k], c, mc);
                    }
                }
            }
        }
#endif
        for (; i < lo + n; ++i) out[i] = sg * batch_normal(b->keys[i], c, mc);
    }
}

int64_t manta_batch_begin(manta_batch *b, long lo, long n) {
    long S = (long)b->stride, i;
    int64_t bad = 0;
    double t = b->t0 + (double)b->n * b->dt;
    manta_copy_due(b->u, b->u_user, b->u_rate, (int)b->nu, b->n, b->dt, S, lo, n);
    for (i = lo; i < lo + n; ++i) b->t[i] = t;
    if (b->noise_on && b->nw) batch_noise(b, (uint64_t)(b->n + 1), lo, n);
    manta_batch_step(b->t, b->x, b->u, b->w, b->p, b->x_next, b->y, b->check, S, lo, n);
    for (i = lo; i < lo + n; ++i) {
        b->ok[i] = (unsigned char)(isfinite(b->check[i]) && !b->diverged[i]);
        bad += !b->ok[i];
    }
    return bad;
}

void manta_batch_end(manta_batch *b, long lo, long n) {
    long S = (long)b->stride, i;
    int j, s;
    for (i = lo; i < lo + n; ++i) {
        if (b->ok[i]) continue;
        for (j = 0; j < (int)b->nx; ++j) b->x_next[(long)j * S + i] = b->x[(long)j * S + i];
        for (j = 0; j < (int)b->ny; ++j) b->y[(long)j * S + i] = NAN;
    }
    manta_copy_due(b->held, b->y, b->y_rate, (int)b->ny, b->n + 1, b->dt, S, lo, n);
    for (s = 0; s < (int)b->n_out_slots; ++s) {
        b->fresh[s] = (unsigned char)manta_due(b->n + 1, b->dt, b->y_slot_rate[s]);
    }
}
