/* The batch kernel's threads: a pool of T - 1 C threads made once per kernel (the caller is the
 * T-th), which step the copies of manta_batch_tick.c in T blocks (lo[t] .. lo[t] + n[t] - 1,
 * whole multiples of 128 copies, so no two threads write one cache line).
 *
 * Why a pool and not threads per call: a thread started per call (or a Python executor per
 * tick, as before) costs 30-100 us, more than a tick of 1000 copies split in two. Here a call
 * (`manta_pool_run`: k ticks, or one for a step) wakes the parked workers, and within the call
 * the ticks keep in step with ONE barrier per tick: each thread begins the tick on its block
 * (latch, noise, step, check), the barrier sums the blocks' refused copies, and where there
 * are none each ends (holds, publishes) and commits the tick on its block and on its own copy
 * of the tick counter and state pointers (the commit is a swap of two pointers, so every
 * thread can do it for itself: no second barrier, no thread 0 alone). A refused tick stops
 * every thread at the same tick (they all read the same sum), begun, not ended, as the
 * one-thread loop leaves it. The copies are independent, so a block's numbers do not depend
 * on which thread steps it, nor on how the copies are split: the runs are the one-thread
 * loop's, bit for bit.
 *
 * Waiting: a waiter (a barrier, the caller waiting for the workers, a worker waiting for the
 * next call) spins for a bounded time (MANTA_SPIN_NS, MANTA_IDLE_NS), then sleeps on a
 * condition variable; a releaser wakes sleepers only where there are some. On an idle machine
 * the barrier costs about a microsecond; on a loaded one a descheduled partner costs at most
 * the spin before the waiter gives its core away.
 *
 * Appended to the kernel's C after manta_batch_tick.c (manta_batch_begin, manta_batch_end_copies,
 * manta_batch_fresh, rec_after_tick). */
#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <time.h>
#include <unistd.h>

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define MANTA_PAUSE() _mm_pause()
#elif defined(__aarch64__)
#define MANTA_PAUSE() __asm__ __volatile__("yield")
#else
#define MANTA_PAUSE() ((void)0)
#endif

#define MANTA_POOL_MAX 64
#define MANTA_SPIN_NS 100000L     /* a barrier's or the caller's spin before sleeping: 0.1 ms */
#define MANTA_IDLE_NS 300000L     /* a worker's spin for the next call before parking: 0.3 ms */

static long pool_now_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (long)ts.tv_sec * 1000000000L + ts.tv_nsec;
}

typedef struct {
    atomic_long gen;              /* bumped by each release */
    atomic_int sleepers;          /* waiters asleep on cond (or about to be) */
    pthread_mutex_t lock;
    pthread_cond_t cond;
} manta_signal;

/* Until s->gen differs from `seen`: spin up to `spin_ns`, then sleep. (seq_cst: a waiter counts
 * itself a sleeper before it reads gen, a releaser bumps gen before it reads the sleepers, so
 * at least one of them sees the other: no lost wake-up.) */
static void signal_wait(manta_signal *s, long seen, long spin_ns) {
    long until = 0;
    int i = 0;
    while (atomic_load_explicit(&s->gen, memory_order_acquire) == seen) {
        MANTA_PAUSE();
        if ((++i & 63) == 0) {
            long now = pool_now_ns();
            if (!until) until = now + spin_ns;
            else if (now > until) break;
        }
    }
    if (atomic_load_explicit(&s->gen, memory_order_acquire) != seen) return;
    pthread_mutex_lock(&s->lock);
    atomic_fetch_add(&s->sleepers, 1);
    while (atomic_load(&s->gen) == seen) pthread_cond_wait(&s->cond, &s->lock);
    atomic_fetch_sub(&s->sleepers, 1);
    pthread_mutex_unlock(&s->lock);
}

static void signal_bump(manta_signal *s) {
    atomic_fetch_add(&s->gen, 1);
    if (atomic_load(&s->sleepers)) {
        pthread_mutex_lock(&s->lock);
        pthread_cond_broadcast(&s->cond);
        pthread_mutex_unlock(&s->lock);
    }
}

static void signal_init(manta_signal *s) {
    atomic_init(&s->gen, 0);
    atomic_init(&s->sleepers, 0);
    pthread_mutex_init(&s->lock, NULL);
    pthread_cond_init(&s->cond, NULL);
}

static void signal_destroy(manta_signal *s) {
    pthread_mutex_destroy(&s->lock);
    pthread_cond_destroy(&s->cond);
}

typedef struct manta_pool manta_pool;

typedef struct {
    manta_pool *pool;
    int id;
} manta_pool_arg;

struct manta_pool {
    int T;                                  /* threads, the caller's included */
    pid_t pid;                              /* the process that made it (a fork has none) */
    long lo[MANTA_POOL_MAX], n[MANTA_POOL_MAX];
    pthread_t th[MANTA_POOL_MAX];
    manta_pool_arg args[MANTA_POOL_MAX];
    manta_signal job;                       /* a call posted (or quit) */
    manta_signal fin;                       /* the last worker finished it */
    manta_signal bar;                       /* the per-tick barrier's release */
    atomic_int running, arrived;
    /* the call */
    manta_batch *b;
    manta_rec *r;
    int64_t k, done, refused;
    int quit;
    int64_t bad[2][MANTA_POOL_MAX];         /* refused copies per block, by tick parity */
};

static void pool_barrier(manta_pool *p) {
    long seen = atomic_load(&p->bar.gen);
    if (atomic_fetch_add(&p->arrived, 1) == p->T - 1) {
        atomic_store(&p->arrived, 0);
        signal_bump(&p->bar);
    } else {
        signal_wait(&p->bar, seen, MANTA_SPIN_NS);
    }
}

/* k ticks of block `id` (the call's), in step with the other blocks. */
static void pool_block(manta_pool *p, int id) {
    manta_batch b = *p->b;                  /* own tick counter and state pointers */
    manta_rec r;
    long lo = p->lo[id], n = p->n[id];
    int64_t i, total = 0;
    int t;
    if (p->r) r = *p->r;
    for (i = 0; i < p->k; ++i) {
        int par = (int)(i & 1);
        p->bad[par][id] = manta_batch_begin(&b, lo, n);
        pool_barrier(p);
        total = 0;
        for (t = 0; t < p->T; ++t) total += p->bad[par][t];
        if (total) break;                   /* every thread sees the same sum: all stop here */
        manta_batch_end_copies(&b, lo, n);
        if (id == 0) manta_batch_fresh(&b);
        manta_batch_commit(&b);
        if (p->r) rec_after_tick(&b, &r, lo, n);
    }
    if (id == 0) {   /* the others hold no pointer into *p->b after the first barrier */
        p->b->x = b.x;
        p->b->x_next = b.x_next;
        p->b->n = b.n;
        if (p->r) p->r->done = r.done;
        p->done = i;
        p->refused = total;
    }
}

static void *pool_worker(void *arg) {
    manta_pool_arg *a = (manta_pool_arg *)arg;
    manta_pool *p = a->pool;
    long seen = 0;
    for (;;) {
        signal_wait(&p->job, seen, MANTA_IDLE_NS);
        seen = atomic_load(&p->job.gen);
        if (p->quit) return NULL;
        pool_block(p, a->id);
        if (atomic_fetch_sub(&p->running, 1) == 1) signal_bump(&p->fin);
    }
}

void manta_pool_free(manta_pool *p) {
    int t;
    if (!p) return;
    if (p->pid == getpid()) {   /* in a fork the threads are not there to join */
        p->quit = 1;
        signal_bump(&p->job);
        for (t = 1; t < p->T; ++t) pthread_join(p->th[t], NULL);
        signal_destroy(&p->job);
        signal_destroy(&p->fin);
        signal_destroy(&p->bar);
    }
    free(p);
}

/* A pool of T threads over the blocks (lo[t], n[t]), T - 1 of them started here; NULL where
 * T is out of range or a thread could not be started (those started are stopped). */
manta_pool *manta_pool_new(int T, const long *lo, const long *n) {
    manta_pool *p;
    int t;
    if (T < 2 || T > MANTA_POOL_MAX) return NULL;
    p = (manta_pool *)calloc(1, sizeof(manta_pool));
    if (!p) return NULL;
    p->T = 1;
    p->pid = getpid();
    signal_init(&p->job);
    signal_init(&p->fin);
    signal_init(&p->bar);
    atomic_init(&p->running, 0);
    atomic_init(&p->arrived, 0);
    for (t = 0; t < T; ++t) {
        p->lo[t] = lo[t];
        p->n[t] = n[t];
        p->args[t].pool = p;
        p->args[t].id = t;
    }
    for (t = 1; t < T; ++t) {
        if (pthread_create(&p->th[t], NULL, pool_worker, &p->args[t]) != 0) {
            manta_pool_free(p);   /* joins the p->T - 1 started */
            return NULL;
        }
        p->T = t + 1;
    }
    return p;
}

int manta_pool_threads(const manta_pool *p) { return p->T; }

/* manta_batch_run (r NULL) or manta_batch_run_rec on the pool: up to k ticks of every copy;
 * the ticks done (fewer than k: the next tick refused `manta_pool_refused` copies, begun, not
 * ended or recorded); -1 in a process the pool was not made in (a fork: nothing stepped). */
int64_t manta_pool_run(manta_pool *p, manta_batch *b, manta_rec *r, int64_t k) {
    long fin;
    if (p->pid != getpid()) return -1;
    if (k <= 0) return 0;
    fin = atomic_load(&p->fin.gen);
    p->b = b;
    p->r = r;
    p->k = k;
    atomic_store(&p->running, p->T - 1);
    signal_bump(&p->job);
    pool_block(p, 0);
    signal_wait(&p->fin, fin, MANTA_SPIN_NS);
    return p->done;
}

int64_t manta_pool_refused(const manta_pool *p) { return p->refused; }

/* One tick on the pool (manta_batch_tick): begin's count of refused copies (0: ended and
 * committed); -1 as manta_pool_run. */
int64_t manta_pool_tick(manta_pool *p, manta_batch *b) {
    int64_t done = manta_pool_run(p, b, NULL, 1);
    return done < 0 ? -1 : (done ? 0 : p->refused);
}
