/* manta's runtime in C: the step rules of manta/stepping/rules.py (`StepEngine`) for one copy, so a Python
 * step (`Sim.step`, `Sim.advance`) is one C call and `Sim.run` a C loop.
 *
 * Generated per tick (manta/runtime/c_step.py): the model table (RT_* constants: sizes, dt,
 * the distinct rates, the runs of input and output components of one rate, the output slots'
 * rates, the noise sigmas) comes before this file, and casadi's C of the tick's step after
 * manta_rng.h: `rt_tick_step`, and where its body is straight-line code the same lines as
 * `rt_tick_body` (RT_TICK_BODY), so the compiler schedules the whole tick in one function. The
 * rules, in the order of `StepEngine.advance` (docs/interfaces.md, "Step engine"):
 *   - tick n latches the rated inputs due at n (`u_applied` = `u` there, kept elsewhere);
 *   - it reads noise block n + 1 (channel j = sigma[j] normal(seed, (n + 1) nw + j)); a
 *     channel that only outputs of one rate read (RT_W_RATE_INDEX, manta.stepping.noise.
 *     noise_rates) is drawn only where that rate publishes at n + 1, else w[j] keeps an
 *     earlier draw that no published number, state or fresh set depends on;
 *   - the new state, the fresh outputs and the applied inputs must be finite, else nothing is
 *     committed (the counter stays, x stays) and `err_*` says what and where;
 *   - x = x_next, n = n + 1, and the outputs due at the new n are published into `held`
 *     (sample-and-hold), `fresh[s]` = 1 for every output slot published.
 * `due` is manta_schedule.h's (`manta.stepping.rates.due`), asked once per distinct rate and
 * tick. Compiled with -ffp-contract=off: the arithmetic is the Python reference's (numpy and
 * casadi's VM), operation for operation. */
#include <math.h>
#include <stdint.h>
#include <string.h>

/* The runtime's named buffers (numpy arrays owned by Python) and counters. Every field is 8
 * bytes wide, so the ctypes mirror (`c_step.RtState`) has no padding to get wrong. */
typedef struct {
    double *x, *x_next, *u, *u_applied, *w, *p, *y, *held;
    unsigned char *fresh;   /* per output slot: published at the last tick */
    int64_t n;              /* ticks since reset */
    double t0;
    int64_t seed;           /* the noise stream (manta.rng) */
    int64_t noise_on;
    int64_t err_what;       /* after a refused tick: 1 state, 2 output, 3 input */
    int64_t err_index;      /* ... its component */
} manta_rt;

int64_t manta_rt_struct_size(void) { return (int64_t)sizeof(manta_rt); }

static int rt_first_nonfinite(const double *v, int n) {
    int i;
    for (i = 0; i < n; ++i) {
        if (!isfinite(v[i])) return i;
    }
    return -1;
}

/* Whether any of v[0 .. n - 1] is an infinity or a NaN (all exponent bits set): integer
 * operations and no branch, so the common all-finite case is a few instructions per number. */
static inline uint64_t rt_any_nonfinite(const double *v, int n) {
    const uint64_t exponent = 0x7FF0000000000000ULL;
    uint64_t bad = 0, bits;
    int i;
    for (i = 0; i < n; ++i) {
        memcpy(&bits, v + i, sizeof bits);
        bad |= (uint64_t)((bits & exponent) == exponent);
    }
    return bad;
}

/* The bare tick: (x_next, y) = step(t, x, u_applied, w, p); nonzero when x_next or y has a
 * non-finite number. */
static uint64_t rt_eval(manta_rt *rt, double t) {
#ifdef RT_TICK_BODY
    return !(rt_tick_body(&t, rt->x, rt->u_applied, rt->w, rt->p, rt->x_next, rt->y) == 0.0);
#else
    const double *arg[RT_SZ_ARG + 1];
    double *res[RT_SZ_RES + 1];
    double work[RT_SZ_W + 1];
    casadi_int iwork[RT_SZ_IW + 1];
    arg[0] = &t;
    arg[1] = rt->x;
    arg[2] = rt->u_applied;
    arg[3] = rt->w;
    arg[4] = rt->p;
    res[0] = rt->x_next;
    res[1] = rt->y;
    rt_tick_step(arg, res, iwork, work, 0);
    return rt_any_nonfinite(rt->x_next, RT_NX) | rt_any_nonfinite(rt->y, RT_NY);
#endif
}

/* due[r] = manta_due(n, dt, RT_RATES[r]) for every distinct rate r of the table. */
static inline void rt_rates_due(int64_t n, unsigned char *due) {
    int r;
    for (r = 0; r < RT_N_RATES; ++r) due[r] = (unsigned char)manta_due(n, RT_DT, RT_RATES[r]);
}

/* dst = src over every run {first, count, rate index} whose rate is due (-1: every tick). */
static inline void rt_copy_runs(double *dst, const double *src, const int (*runs)[3], int n_runs,
                                const unsigned char *due) {
    int i;
    for (i = 0; i < n_runs; ++i) {
        if (runs[i][2] < 0 || due[runs[i][2]]) {
            memcpy(dst + runs[i][0], src + runs[i][0], sizeof(double) * (size_t)runs[i][1]);
        }
    }
}

/* Evaluate the tick on the buffers as they are (no schedule, no noise, no commit): the
 * `Kernel.__call__` of the runtime protocol. */
void manta_rt_eval(manta_rt *rt) {
    (void)rt_eval(rt, rt->t0 + (double)rt->n * RT_DT);
}

/* Noise block n + 1 into w: every channel, or (RT_N_RATED_NOISE) those whose rate is due at
 * n + 1 (`due`, from rt_rates_due(n + 1)). */
static inline void rt_noise(manta_rt *rt, int64_t n, const unsigned char *due) {
    uint64_t key = manta_rng_key(rt->seed), c = (uint64_t)(n + 1) * (uint64_t)RT_NW;
    int j;
    if (!RT_N_RATED_NOISE) {
        manta_rng_block(key, (uint64_t)(n + 1), RT_NW, RT_SIGMA, rt->w);
        return;
    }
    for (j = 0; j < RT_NW; ++j) {
        if (RT_W_RATE_INDEX[j] < 0 || due[RT_W_RATE_INDEX[j]]) {
            rt->w[j] = RT_SIGMA[j] * manta_rng_normal(key, c + (uint64_t)j);
        }
    }
}

/* After a failed quick check: whether a non-finite number is in the new state, the outputs
 * or the applied inputs, and if so err_what (1 state, 2 outputs, 3 inputs, in that order of
 * precedence) and err_index, its first non-finite component. */
static int rt_refused(manta_rt *rt) {
    int bad;
    if ((bad = rt_first_nonfinite(rt->x_next, RT_NX)) >= 0) {
        rt->err_what = 1;
    } else if ((bad = rt_first_nonfinite(rt->y, RT_NY)) >= 0) {
        rt->err_what = 2;
    } else if ((bad = rt_first_nonfinite(rt->u_applied, RT_NU)) >= 0) {
        rt->err_what = 3;
    } else {
        return 0;
    }
    rt->err_index = bad;
    return 1;
}

/* One tick from n under the rules above; 0, or 1 when refused (see err_what). */
int manta_rt_step(manta_rt *rt) {
    int64_t n = rt->n;
    unsigned char due[RT_N_RATES + 1], due_next[RT_N_RATES + 1];   /* at n, at n + 1 */
    int s;
    if (RT_N_RATED_INPUTS) {
        rt_rates_due(n, due);
        rt_copy_runs(rt->u_applied, rt->u, RT_U_RUNS, RT_N_U_RUNS, due);
    } else if (RT_NU) {
        memcpy(rt->u_applied, rt->u, sizeof(double) * RT_NU);
    }
    if (RT_N_RATED_OUTPUTS || RT_N_RATED_NOISE) rt_rates_due(n + 1, due_next);
    if (rt->noise_on && RT_NW) {   /* scalar: 64-bit products are cheap one at a time, and
                                     AVX2 lanes (manta_rng_lanes.h) pay off only where the
                                     counter's mix is shared (N copies) */
        rt_noise(rt, n, due_next);
    }
    if ((rt_eval(rt, rt->t0 + (double)n * RT_DT) | rt_any_nonfinite(rt->u_applied, RT_NU)) &&
        rt_refused(rt)) {
        return 1;
    }
    if (RT_NX) memcpy(rt->x, rt->x_next, sizeof(double) * RT_NX);
    rt->n = n + 1;
    if (RT_N_RATED_OUTPUTS) {
        rt_copy_runs(rt->held, rt->y, RT_Y_RUNS, RT_N_Y_RUNS, due_next);
        for (s = 0; s < RT_N_OUT_SLOTS; ++s) {
            rt->fresh[s] = (unsigned char)(RT_Y_SLOT_RATE_INDEX[s] < 0 ||
                                           due_next[RT_Y_SLOT_RATE_INDEX[s]]);
        }
    } else if (RT_NY) {
        memcpy(rt->held, rt->y, sizeof(double) * RT_NY);
    }
    return 0;
}

/* k ticks (Sim.run): row i of X, Y, U gets the state, the published outputs and the applied
 * inputs of tick i, row i of F the fresh flags of the output slots (X, Y, U, F C-ordered
 * (k, nx), (k, ny), (k, nu), (k, output slots) of bytes; NULL records nothing).
 * Returns the number of ticks done: k, or the index of the refused tick. */
int64_t manta_rt_run(manta_rt *rt, int64_t k, double *X, double *Y, double *U,
                     unsigned char *F) {
    int64_t i;
    for (i = 0; i < k; ++i) {
        if (manta_rt_step(rt)) return i;
        if (X && RT_NX) memcpy(X + i * RT_NX, rt->x, sizeof(double) * RT_NX);
        if (Y && RT_NY) memcpy(Y + i * RT_NY, rt->held, sizeof(double) * RT_NY);
        if (U && RT_NU) memcpy(U + i * RT_NU, rt->u_applied, sizeof(double) * RT_NU);
        if (F && RT_N_OUT_SLOTS) memcpy(F + i * RT_N_OUT_SLOTS, rt->fresh, RT_N_OUT_SLOTS);
    }
    return k;
}
