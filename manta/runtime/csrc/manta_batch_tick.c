/* The step rules of manta/stepping/rules.py (`StepEngine` of N copies) for the batch kernel:
 * N copies stored copy-minor (component j of copy i at [j * S + i]), one tick in three calls
 * so that nothing is committed when a copy fails under nonfinite="raise":
 *
 *   manta_batch_begin: latch the rated inputs due at tick n (manta_schedule.h), t = t0 + n dt,
 *     noise block n + 1 (channel j of copy i = sigma[j] normal(seed_i, (n + 1) nw + j), the
 *     counter's mix hoisted out of the loop over copies: the same numbers as manta_rng.h's
 *     manta_rng_block), the step, and ok[i] = the copy's check is finite and it has not
 *     diverged before; returns how many copies are not ok;
 *   manta_batch_end: copies not ok keep their state (x_next = x) and publish NaN outputs; the
 *     outputs due at n + 1 are published into `held` (sample-and-hold), fresh[s] set per
 *     output slot;
 *   manta_batch_commit: x and x_next swap (the new state becomes the state), n = n + 1;
 *   manta_batch_tick: all three in one call where no copy is refused (one C call per step);
 *   manta_batch_run: up to k ticks, stopping before a tick where a copy is refused.
 * begin and end take a block of copies (lo, n) so threads can split them; commit is once.
 * Appended to the kernel's C after manta_rng.h, manta_rng_lanes.h, manta_schedule.h and
 * manta_batch_step. */

/* Every field 8 bytes wide (the ctypes mirror is batch_kernel.BatchState). */
typedef struct {
    double *t, *x, *u_user, *u, *w, *p, *x_next, *y, *check, *held;
    const uint64_t *keys;     /* manta_rng_key(seed_i) */
    const double *sigma, *u_rate, *y_rate, *y_slot_rate;   /* rate 0: every tick */
    const double *w_rate;     /* per noise channel: the ticks that read it (NULL: every one) */
    unsigned char *ok, *diverged, *fresh;
    int64_t n, nx, nu, nw, ny, n_out_slots, stride, noise_on;
    double t0, dt;
} manta_batch;

int64_t manta_batch_struct_size(void) { return (int64_t)sizeof(manta_batch); }

/* w[j*S + i] = sigma[j] * normal(key_i, block*nw + j), copies lo .. lo + n - 1: the numbers
 * of manta_rng_block, four copies at a time (manta_rng_lanes.h), the counter's mix hoisted
 * out of the copies (bits(k, c) = mix(k + c * golden)). A channel that only rated outputs
 * read (w_rate[j] > 0, manta.stepping.noise.noise_rates) is drawn only for the ticks that
 * publish them and keeps its last value otherwise: no number of the step changes. */
static void batch_noise(const manta_batch *b, uint64_t block, long lo, long n) {
    long S = (long)b->stride;
    int j;
    for (j = 0; j < (int)b->nw; ++j) {
        if (b->w_rate && !manta_due((int64_t)block, b->dt, b->w_rate[j])) continue;
        manta_lanes_fill(b->w + (long)j * S + lo, b->keys + lo, n,
                         block * (uint64_t)b->nw + (uint64_t)j, b->sigma[j]);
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

/* manta_batch_end's part for copies lo .. lo + n - 1 (what each thread does on its block). */
void manta_batch_end_copies(manta_batch *b, long lo, long n) {
    long S = (long)b->stride, i;
    int j;
    for (i = lo; i < lo + n; ++i) {
        if (b->ok[i]) continue;
        for (j = 0; j < (int)b->nx; ++j) b->x_next[(long)j * S + i] = b->x[(long)j * S + i];
        for (j = 0; j < (int)b->ny; ++j) b->y[(long)j * S + i] = NAN;
    }
    manta_copy_due(b->held, b->y, b->y_rate, (int)b->ny, b->n + 1, b->dt, S, lo, n);
}

/* manta_batch_end's part for the batch: which output slots the tick publishes. */
void manta_batch_fresh(manta_batch *b) {
    int s;
    for (s = 0; s < (int)b->n_out_slots; ++s) {
        b->fresh[s] = (unsigned char)manta_due(b->n + 1, b->dt, b->y_slot_rate[s]);
    }
}

void manta_batch_end(manta_batch *b, long lo, long n) {
    manta_batch_end_copies(b, lo, n);
    manta_batch_fresh(b);
}

/* The stepped state becomes the state (the buffers swap roles) and the tick is counted. */
void manta_batch_commit(manta_batch *b) {
    double *x = b->x;
    b->x = b->x_next;
    b->x_next = x;
    b->n += 1;
}

/* One whole tick of copies lo .. lo + n - 1 (all of them: commit is for the batch) in one call:
 * begin, and end and commit where every copy is ok (the common case); returns begin's count
 * (nonzero: the tick is begun, not ended; the caller decides, then ends and commits). */
int64_t manta_batch_tick(manta_batch *b, long lo, long n) {
    int64_t bad = manta_batch_begin(b, lo, n);
    if (bad == 0) {
        manta_batch_end(b, lo, n);
        manta_batch_commit(b);
    }
    return bad;
}

/* Up to k whole ticks of every copy; returns how many were done: k, or fewer where the next
 * tick refuses a copy (that tick begun, not ended, as manta_batch_tick leaves it). */
int64_t manta_batch_run(manta_batch *b, int64_t k) {
    int64_t i;
    for (i = 0; i < k; ++i) {
        if (manta_batch_tick(b, 0, (long)b->stride)) return i;
    }
    return k;
}

/* A run's record kept by the C loop (BatchSim.run's recorder, bit for bit: the values are
 * copies of the buffers the Python recorder read): chosen columns of the state, the published
 * outputs and the applied inputs at samples taken every `every` ticks of a run of `n_steps`
 * ticks, and after its last tick. Sample s of column c is X[(s * nxc + c) * S + i] (copy i:
 * each column of a sample is one contiguous memcpy from the copy-minor buffers). The input
 * row of a sample is what the first tick after it applied (latched rated inputs); the last
 * sample repeats the last tick's. `done` counts the run's ticks so far. */
typedef struct {
    const int64_t *xcols, *ycols, *ucols;
    double *X, *Y, *U;
    int64_t nxc, nyc, nuc, every, n_steps, done;
} manta_rec;

int64_t manta_rec_struct_size(void) { return (int64_t)sizeof(manta_rec); }

/* Columns `cols` of copies lo .. lo + n - 1 (all S of them: one memcpy per column). */
static void rec_cols(double *dst, const double *src, const int64_t *cols, int64_t nc, long S,
                     long lo, long n) {
    int64_t c;
    for (c = 0; c < nc; ++c) {
        memcpy(dst + c * S + lo, src + cols[c] * S + lo, (size_t)n * sizeof(double));
    }
}

static void rec_sample(const manta_batch *b, manta_rec *r, int64_t s, long lo, long n) {
    long S = (long)b->stride;
    rec_cols(r->X + s * r->nxc * S, b->x, r->xcols, r->nxc, S, lo, n);
    rec_cols(r->Y + s * r->nyc * S, b->held, r->ycols, r->nyc, S, lo, n);
}

/* Sample s of the state and the published outputs, as they are now. */
void manta_rec_sample(const manta_batch *b, manta_rec *r, int64_t s) {
    rec_sample(b, r, s, 0, (long)b->stride);
}

/* After one more committed tick of the run, for copies lo .. lo + n - 1: its applied inputs
 * where it followed a sample (or was the last), and the sample it ends at, if any. */
static void rec_after_tick(const manta_batch *b, manta_rec *r, long lo, long n) {
    long S = (long)b->stride;
    int64_t i = r->done, e = r->every;
    r->done = ++i;
    if ((i - 1) % e == 0) {
        rec_cols(r->U + ((i - 1) / e) * r->nuc * S, b->u, r->ucols, r->nuc, S, lo, n);
    }
    if (i % e == 0 || i == r->n_steps) {
        int64_t s = (i + e - 1) / e;
        rec_sample(b, r, s, lo, n);
        if (i == r->n_steps) rec_cols(r->U + s * r->nuc * S, b->u, r->ucols, r->nuc, S, lo, n);
    }
}

void manta_rec_after_tick(const manta_batch *b, manta_rec *r) {
    rec_after_tick(b, r, 0, (long)b->stride);
}

/* manta_batch_run, recording into r after every tick: up to k ticks; how many were done (fewer
 * where the next tick refuses a copy: begun, not ended, and not recorded). */
int64_t manta_batch_run_rec(manta_batch *b, manta_rec *r, int64_t k) {
    int64_t i;
    for (i = 0; i < k; ++i) {
        if (manta_batch_tick(b, 0, (long)b->stride)) return i;
        manta_rec_after_tick(b, r);
    }
    return k;
}

/* A recorded slot in the trajectory's layout: dst[(i K + k) size + c] = src[(k C + c0 + c) S + i]
 * for copies i < S, samples k < K, the slot's columns c0 .. c0 + size - 1 of the C recorded
 * (src as manta_rec keeps it). Tiles of 8 copies (one cache line of each source column) by 64
 * samples, so the reads stay in cache while each copy's rows are written in order. */
void manta_rec_cut(const double *src, int64_t K, int64_t C, int64_t S, int64_t c0, int64_t size,
                   double *dst) {
    int64_t i0, k0, i, k, c;
    for (i0 = 0; i0 < S; i0 += 8) {
        int64_t i1 = i0 + 8 < S ? i0 + 8 : S;
        for (k0 = 0; k0 < K; k0 += 64) {
            int64_t k1 = k0 + 64 < K ? k0 + 64 : K;
            for (i = i0; i < i1; ++i)
                for (k = k0; k < k1; ++k)
                    for (c = 0; c < size; ++c)
                        dst[(i * K + k) * size + c] = src[(k * C + c0 + c) * S + i];
        }
    }
}
