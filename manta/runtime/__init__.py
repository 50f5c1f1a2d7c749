"""What executes a tick: the backends (CasADi's VM or generated C, `backend`), the SIMD batch
kernel (`batch_kernel`), the counter-based noise generator (`rng`, with its C form in `csrc/`)."""
