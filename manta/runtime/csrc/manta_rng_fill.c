/* Fill noise blocks for Sim.run and batched sims: the vectorised form of manta_rng_block. */
#include <stddef.h>
#include "manta_rng.h"

/* out[b * n + j] = sigma[j] * normal(key(seeds[r]), (first + b) * n + j) for rows r of a batch:
 * out is (rows, count, n) row-major; each row r uses its own seed. */
void manta_rng_fill(const int64_t *seeds, int rows, uint64_t first, int count, int n,
                    const double *sigma, double *out) {
    int r, b;
    for (r = 0; r < rows; ++r) {
        uint64_t key = manta_rng_key(seeds[r]);
        for (b = 0; b < count; ++b) {
            manta_rng_block(key, first + (uint64_t)b, n, sigma,
                            out + ((size_t)r * (size_t)count + (size_t)b) * (size_t)n);
        }
    }
}
