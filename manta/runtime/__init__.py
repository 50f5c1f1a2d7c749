"""What executes a tick: the one registry of backends and the compiler tools (`backend`), the
one executor protocol and casadi's kernels (`kernel`), the tick's generated C runtime
(`c_step`), the SIMD batch kernel (`batch_kernel`), the step rules run in C over them
(`c_engine`), the one factory that builds an engine from a backend name (`factory`), and the
counter-based noise generator (`rng`, with its C form in `csrc/`)."""
