/* The rate schedule of manta.stepping.rates in C, the one copy for the C runtimes (one copy:
 * manta_runtime.c; N copies: the batch kernel, manta/runtime/batch_kernel.py; the FMU's core,
 * fmu/c/manta_core.c, which ships this file in its sources):
 *
 *   due(n, dt, rate) = rate == 0 (every tick), or n == 0,
 *                      or floor(n dt rate + 1e-9) != floor((n - 1) dt rate + 1e-9)
 *
 * latching copies the rated inputs due at the start of tick n, sample-and-hold the outputs due
 * at tick n. Compiled with -ffp-contract=off: the products round like Python's. */
#ifndef MANTA_SCHEDULE_H
#define MANTA_SCHEDULE_H

#include <math.h>
#include <stdint.h>
#include <string.h>

static inline int manta_due(int64_t n, double dt, double rate) {
    if (rate <= 0.0 || n == 0) return 1;
    return floor((double)n * dt * rate + 1e-9) != floor((double)(n - 1) * dt * rate + 1e-9);
}

/* Components j < n_comp of `stride` doubles each (1 for one copy; N copies stored copy-minor:
 * component j of copies lo .. lo + count - 1 at j * stride + lo ..): dst = src for those due
 * at tick n. Runs of one rate ask `manta_due` once. */
static inline void manta_copy_due(double *dst, const double *src, const double *rate,
                                  int n_comp, int64_t n, double dt, long stride, long lo,
                                  long count) {
    int j = 0, k;
    while (j < n_comp) {
        double r = rate[j];
        for (k = j + 1; k < n_comp && rate[k] == r; ++k) {
        }
        if (manta_due(n, dt, r)) {
            if (stride == count) {   /* every copy: one contiguous block */
                memcpy(dst + (long)j * stride, src + (long)j * stride,
                       sizeof(double) * (size_t)((long)(k - j) * stride));
            } else {
                int c;
                for (c = j; c < k; ++c) {
                    memcpy(dst + (long)c * stride + lo, src + (long)c * stride + lo,
                           sizeof(double) * (size_t)count);
                }
            }
        }
        j = k;
    }
}

#endif /* MANTA_SCHEDULE_H */
