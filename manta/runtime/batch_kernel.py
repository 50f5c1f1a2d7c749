"""The vectorised batch kernel: one C loop over the copies of a world, SIMD across copies.

casadi's code generator writes the checked step as straight-line scalar code
(`a12=(a07*a03);`, `if (res[0]!=0) res[0][4]=a12;`). Mapped with `Function.map(N)` the C
calls that scalar function once per copy, which no compiler vectorises. Here the same
straight-line body becomes the body of a `#pragma omp simd` loop over the copies, whose arrays
are stored copy-minor (component j of all copies contiguous), so each arithmetic line runs on 4
copies at once (AVX2). The operations and their order are casadi's own, compiled without FMA
contraction, so results agree with the VM to the last bit wherever libm agrees; one test step
against casadi guards the transform (`_self_check`).

The noise of all copies is generated in C too, with `manta/runtime/csrc/manta_rng.h` (the `manta.runtime.rng`
contract), written copy-minor like the other arrays.

`build(tick, batch)` returns `(kernel, None)` or `(None, why)` where the code does not have the
simple form (calls to other casadi functions, work vectors): callers then use casadi's map.
"""
from __future__ import annotations

import ctypes
import functools
import platform
import re
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

from .backend import checked_step, compile_shared, generate_c

if TYPE_CHECKING:
    from ..trace.tick import Tick

_TILE = 128  # thread blocks are whole multiples of this many copies
#: -fno-trapping-math: with it, GCC treats a comparison as free of side effects and keeps
#: `c = (a >= b)` and the selects on it branch-free, so a loop with selects (a controller's
#: clips, `ops.where`, its atan2) is vectorised; without it the loop keeps a branch and runs
#: one copy at a time. It changes no value (no reassociation, no contraction, signed zeros
#: kept): only which floating-point exception flags could be raised.
_FLAGS = ("-O3", "-march=native", "-mprefer-vector-width=256", "-ffp-contract=off",
          "-fno-math-errno", "-fno-trapping-math", "-fopenmp-simd", "-pthread")

_BODY = re.compile(r"static int casadi_f0\(.*?\) \{\n(.*?)\n  return 0;\n\}", re.S)
_HELPER = re.compile(r"^casadi_real (casadi_\w+)\(([^)]*)\) \{", re.M)
_ARG = re.compile(r"arg\[(\d+)\]\? arg\[\1\]\[(\d+)\] : 0")
_RES = re.compile(r"if \(res\[(\d+)\]!=0\) res\[\1\]\[(\d+)\]=")
_LINE_OK = re.compile(r"^  (a\d+|R\d\[\d+\*S\+i\])=[^;{}]*;$")

_RNG_H = Path(__file__).resolve().parent / "csrc" / "manta_rng.h"  # the generator, in C
_NOISE_C = r"""
/* w[j*S + i] = sigma[j] * normal(seeds[i], block*nw + j) for copies lo .. lo + n - 1. */
void manta_batch_noise(const int64_t* seeds, uint64_t block, long nw, const double* sigma,
                       double* w, long S, long lo, long n) {
  long i;
  for (i = lo; i < lo + n; ++i) {
    manta_rng_block_strided(manta_rng_key(seeds[i]), block, (int)nw, sigma, w + i, S);
  }
}
"""


_TICK_C = Path(__file__).resolve().parent / "csrc" / "manta_batch_tick.c"
_SCHEDULE_H = Path(__file__).resolve().parent / "csrc" / "manta_schedule.h"
_LANES_H = Path(__file__).resolve().parent / "csrc" / "manta_rng_lanes.h"
_POOL_C = Path(__file__).resolve().parent / "csrc" / "manta_batch_pool.c"
_BATCH_FIELDS = ("t", "x", "u_user", "u", "w", "p", "x_next", "y", "check", "held", "keys",
                 "sigma", "u_rate", "y_rate", "y_slot_rate", "w_rate", "ok", "diverged", "fresh")


_BATCH_STATE: list[tuple[str, type[ctypes._SimpleCData[Any]]]] = [
    *[(name, ctypes.c_void_p) for name in _BATCH_FIELDS],
    *[(name, ctypes.c_int64) for name in ("n", "nx", "nu", "nw", "ny", "n_out_slots", "stride",
                                          "noise_on")],
    ("t0", ctypes.c_double), ("dt", ctypes.c_double)]


class BatchState(ctypes.Structure):
    """The ctypes mirror of `manta_batch` (csrc/manta_batch_tick.c)."""

    _fields_ = _BATCH_STATE


class RecState(ctypes.Structure):
    """The ctypes mirror of `manta_rec` (csrc/manta_batch_tick.c): what a recording C loop
    copies after each tick (column lists of x, held and u; the sample arrays; every, the run's
    length and its ticks so far)."""

    _fields_ = [*[(name, ctypes.c_void_p) for name in ("xcols", "ycols", "ucols", "X", "Y", "U")],
                *[(name, ctypes.c_int64) for name in ("nxc", "nyc", "nuc", "every", "n_steps",
                                                      "done")]]


class SimdKernel:
    """The batched checked step (the `manta.runtime.kernel.Kernel` protocol, as `MapKernel`).
    Its (N, n) arrays are Fortran-ordered (copy-minor), so the C loop over copies reads each
    component contiguously.

    Besides the bare step (`__call__`, the `Kernel` protocol), one whole tick of the runtime's
    rules in C (`begin`, `end`, `tick`, `run`: csrc/manta_batch_tick.c) on the buffers `bind`
    names: the user's inputs, the published outputs, the diverged flags and the noise keys. The
    tick counter `n`, t0 and which of the two state buffers is `x` live in the C state
    (`state`), so a tick is one C call (`tick_now`) with no Python around it.

    With `threads` > 1 the copies are split into that many blocks (whole multiples of _TILE
    copies), each stepped by one thread of a pool of C threads made once, at the first tick
    that uses them (csrc/manta_batch_pool.c: one barrier per tick, the caller one of the
    threads); ctypes releases the GIL for the call. The other entry points (`begin`, `end`,
    `__call__`, `fill_noise`: the refusal path and the bare step) go over the blocks one after
    the other: the same numbers.
    """

    def __init__(self, lib: ctypes.CDLL, tick: Tick, batch: int, threads: int = 1) -> None:
        s = tick.sizes
        N = batch
        soa = lambda n: np.zeros((N, n), order="F")  # noqa: E731
        self.t, self.check = np.zeros(N), np.zeros(N)
        self.u, self.w, self.p = soa(s["u"]), soa(s["w"]), soa(s["p"])
        self._states = (soa(s["x"]), soa(s["x"]))   # x and x_next, in the order `state` says
        self.y = soa(s["y"])
        self.ok = np.ones(N, dtype=np.uint8)
        self._lib = lib
        self._stride = ctypes.c_long(N)
        self._blocks = _row_blocks(N, threads)
        self.threads = len(self._blocks)
        # Two argument sets, x -> x_next and back: committing a step swaps them (no copy).
        self._step_args = {}
        for key, (a, b) in enumerate((self._states, self._states[::-1])):
            arrays = (self.t, a, self.u, self.w, self.p, b, self.y, self.check)
            ptrs = [ctypes.c_void_p(v.ctypes.data) for v in arrays]
            self._step_args[key] = [ptrs + [self._stride, ctypes.c_long(lo),
                                            ctypes.c_long(hi - lo)] for lo, hi in self._blocks]
        self.state = BatchState(nx=s["x"], nu=s["u"], nw=s["w"], ny=s["y"],
                                n_out_slots=len(tick.output.slots), stride=N, dt=tick.dt)
        for name in ("t", "u", "w", "p", "y", "check", "ok"):
            setattr(self.state, name, getattr(self, name).ctypes.data)
        self._x0 = self._states[0].ctypes.data
        self.state.x, self.state.x_next = self._x0, self._states[1].ctypes.data
        self._addr = ctypes.addressof(self.state)
        self._tick_blocks = [(self._addr, lo, hi - lo) for lo, hi in self._blocks]
        self._pool: tuple[int, int] | None = None   # (the C pool, the pid it was made in)
        addr = ctypes.c_void_p(self._addr)
        if self.threads > 1:
            self.tick_now = self._tick_pool
        else:   # the common case: one C call, its arguments made once
            self.tick_now = functools.partial(lib.manta_batch_tick, addr, ctypes.c_long(0),
                                              ctypes.c_long(N))
        self._commit_c = functools.partial(lib.manta_batch_commit, addr)
        self.evaluate: Callable[[], None] = self.__call__

    def _pool_now(self) -> int | None:
        """The C thread pool of this process (made at the first use; a forked child makes its
        own), or None where no thread could be started (then one thread does the work)."""
        import os
        import weakref
        pid = os.getpid()
        if self._pool is None or self._pool[1] != pid:
            lo = np.array([a for a, _ in self._blocks], dtype=np.int64)
            n = np.array([b - a for a, b in self._blocks], dtype=np.int64)
            ptr = self._lib.manta_pool_new(len(self._blocks), lo.ctypes.data, n.ctypes.data)
            if not ptr:
                return None
            self._pool = (ptr, pid)
            weakref.finalize(self, self._lib.manta_pool_free, ctypes.c_void_p(ptr))
        return self._pool[0]

    def _tick_pool(self) -> int:
        """`tick_now` on the thread pool (`manta_pool_tick`): the blocks end together, or none
        does."""
        pool = self._pool_now()
        if pool is None:
            return int(self._lib.manta_batch_tick(self._addr, 0, self._stride))
        return int(self._lib.manta_pool_tick(pool, self._addr))

    @property
    def _side(self) -> int:
        """0 while the first state buffer is `x`, 1 after an odd number of commits."""
        return 0 if self.state.x == self._x0 else 1

    @property
    def x(self) -> np.ndarray:
        return self._states[self._side]

    @x.setter
    def x(self, value: np.ndarray) -> None:   # the Kernel protocol's: written in place
        self.x[...] = value

    @property
    def x_next(self) -> np.ndarray:
        return self._states[1 - self._side]

    @x_next.setter
    def x_next(self, value: np.ndarray) -> None:
        self.x_next[...] = value

    def bind(self, **arrays: np.ndarray) -> None:
        """Point the C tick at arrays the runtime owns (u_user, held: (N, n) Fortran-ordered;
        diverged, fresh: uint8 or bool; keys: uint64; sigma and the rates: float64), kept alive
        here as long as the pointers are used."""
        self._bound = getattr(self, "_bound", {})
        for name, a in arrays.items():
            self._bound[name] = a
            setattr(self.state, name, a.ctypes.data)

    @staticmethod
    def _parallel(fn: Any, jobs: list) -> list:
        """fn over the blocks, one after the other (the pool steps only whole ticks)."""
        return [fn(*args) for args in jobs]

    def begin(self, n: int, t0: float, noise: bool) -> int:
        """Latch, noise block n + 1, step and check every copy (no commit) from tick n; the
        number of copies whose step is refused or that diverged before (`ok` says which)."""
        st = self.state
        st.n, st.t0, st.noise_on = n, t0, int(noise)
        return self._begin_now()

    def _begin_now(self) -> int:
        return sum(self._parallel(self._lib.manta_batch_begin, self._tick_blocks))

    def end(self) -> None:
        """Publish the tick begun (refused copies keep their state, publish NaN) and commit it
        (the state buffers swap, n + 1)."""
        self._parallel(self._lib.manta_batch_end, self._tick_blocks)
        self._commit_c()

    def tick(self, n: int, t0: float, noise: bool) -> int:
        """`begin` from tick n, and where no copy is refused `end` too. Returns begin's count;
        nonzero means the tick is begun, not ended (the caller decides)."""
        st = self.state
        st.n, st.t0, st.noise_on = n, t0, int(noise)
        return self.tick_now()

    def run(self, k: int) -> int:
        """Up to k ticks from the C state's tick n (`tick_now` k times) in one C call, on the
        thread pool where there is one; the number done: k, or fewer where the next tick
        refused a copy (that tick begun, not ended)."""
        return self._run(None, k)

    def run_recorded(self, rec: RecState, k: int) -> int:
        """`run`, recording into `rec` after every tick (`manta_rec_after_tick`); the number of
        ticks done (fewer than k: the next tick refused a copy, begun, not ended or recorded)."""
        return self._run(rec, k)

    def _run(self, rec: RecState | None, k: int) -> int:
        """`run` (rec None) and `run_recorded`: one C loop, over the thread pool where there
        is one."""
        addr = None if rec is None else ctypes.addressof(rec)
        pool = self._pool_now() if self.threads > 1 else None
        if pool is not None:
            return int(self._lib.manta_pool_run(pool, self._addr, addr, k))
        if addr is None:
            return int(self._lib.manta_batch_run(self._addr, k))
        return int(self._lib.manta_batch_run_rec(self._addr, addr, k))

    def record_sample(self, rec: RecState, s: int) -> None:
        """Sample s of `rec` from the state and published outputs as they are now."""
        self._lib.manta_rec_sample(self._addr, ctypes.addressof(rec), s)

    def record_tick(self, rec: RecState) -> None:
        """What the recording loop keeps after a tick, for a tick ended outside it."""
        self._lib.manta_rec_after_tick(self._addr, ctypes.addressof(rec))

    def cut_record(self, data: np.ndarray, first: int, size: int) -> np.ndarray:
        """Columns first .. first + size - 1 of a record's (K, C, N) samples (`RecState`'s
        layout) as a C-ordered (N, K, size) array (`manta_rec_cut`: a cache-tiled transpose)."""
        K, C, N = data.shape
        out = np.empty((N, K, size))
        self._lib.manta_rec_cut(data.ctypes.data, K, C, N, first, size, out.ctypes.data)
        return out

    def fill_noise(self, seeds: np.ndarray, block: int, sigma: np.ndarray) -> None:
        seeds = np.ascontiguousarray(seeds, dtype=np.int64)
        sig = np.ascontiguousarray(sigma, dtype=float)
        key = (seeds.ctypes.data, sig.ctypes.data)
        if getattr(self, "_noise_key", None) != key:  # pointers change only on reseed
            self._keep = (seeds, sig)  # alive as long as the pointers are used
            head = (ctypes.c_void_p(seeds.ctypes.data),)
            tail = (ctypes.c_long(self.w.shape[1]), ctypes.c_void_p(sig.ctypes.data),
                    ctypes.c_void_p(self.w.ctypes.data), self._stride)
            self._noise_args = [(head, tail, ctypes.c_long(lo), ctypes.c_long(hi - lo))
                                for lo, hi in self._blocks]
            self._noise_key = key
        b = ctypes.c_uint64(block)
        jobs = [(*head, b, *tail, lo, n) for head, tail, lo, n in self._noise_args]
        self._parallel(self._lib.manta_batch_noise, jobs)

    def __call__(self) -> None:
        self._parallel(self._lib.manta_batch_step, self._step_args[self._side])

    def commit(self, ok: np.ndarray | None) -> None:
        """The stepped state becomes the state (only the rows where `ok`, if given): the two
        state buffers swap roles (the tick counter is the runtime's: it does not move)."""
        if ok is not None:
            self.x_next[~ok] = self.x[~ok]
        st = self.state   # addresses, not `.ctypes`: it is slow
        st.x, st.x_next = st.x_next, st.x


#: The fewest copies per thread for which `threads=None` (the default) adds a thread. A thread
#: of the pool costs the tick a wake-up and one barrier, about 1-3 us on an idle machine
#: (csrc/manta_batch_pool.c), while a copy's tick costs 0.1-0.2 us (the quadrotor: 5-9 M
#: craft-steps/s on one core), so a block of 512 copies (50-100 us) leaves the pool's cost
#: under 5 %: two threads pay from 1024 copies on (bench/batch.py prints 1 vs 2 threads at
#: 1,000 and 10,000 copies). Below, one thread: no pool, no waiting.
THREAD_MIN_COPIES = 512


def usable_cpus() -> int:
    """The CPUs this process may run on (its affinity mask where the OS has one)."""
    import os
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        return os.cpu_count() or 1


def default_threads(copies: int, cpus: int | None = None) -> int:
    """`threads=None`: one per THREAD_MIN_COPIES copies, at most one per usable CPU (`cpus`,
    default `usable_cpus()`) and 64 (the pool's most)."""
    cpus = usable_cpus() if cpus is None else cpus
    return max(1, min(cpus, copies // THREAD_MIN_COPIES, 64))


def _row_blocks(n: int, threads: int) -> list[tuple[int, int]]:
    """Up to `threads` contiguous ranges of copies, whole multiples of _TILE each (the last
    takes the rest), so no two threads write the same cache line."""
    tiles = -(-n // _TILE)
    k = max(1, min(int(threads), tiles))
    cuts = [min(n, round(i * tiles / k) * _TILE) for i in range(k + 1)]
    return [(a, b) for a, b in zip(cuts[:-1], cuts[1:]) if b > a]


def build(tick: Tick, batch: int, threads: int | None = 1
          ) -> tuple[SimdKernel | None, str | None]:
    """The vectorised kernel for `tick` over `batch` copies, or (None, the reason); `threads`
    None is `default_threads(batch)`."""
    threads = default_threads(batch) if threads is None else threads
    src = generate_c(checked_step(tick.step), "sim_step")
    try:
        code, why = kernel_source(src, tick.sizes)
    except OSError as e:  # the generator's C header is not installed
        return None, f"cannot read {_RNG_H.name} ({e})"
    if code is None:
        return None, why
    so = compile_shared(code, "manta_batch", flags=_FLAGS)
    if so is None:
        return None, "compiling the kernel failed"
    try:
        lib = ctypes.CDLL(str(so))
    except OSError as e:
        return None, f"loading the kernel failed ({e})"
    lib.manta_batch_step.restype = None
    lib.manta_batch_noise.restype = None
    lib.manta_batch_begin.restype = ctypes.c_int64
    lib.manta_batch_begin.argtypes = [ctypes.c_void_p, ctypes.c_long, ctypes.c_long]
    lib.manta_batch_end.restype = None
    lib.manta_batch_tick.restype = ctypes.c_int64
    lib.manta_batch_tick.argtypes = [ctypes.c_void_p, ctypes.c_long, ctypes.c_long]
    lib.manta_batch_end.argtypes = [ctypes.c_void_p, ctypes.c_long, ctypes.c_long]
    lib.manta_batch_commit.restype = None
    lib.manta_batch_commit.argtypes = [ctypes.c_void_p]
    lib.manta_batch_run.restype = ctypes.c_int64
    lib.manta_batch_run.argtypes = [ctypes.c_void_p, ctypes.c_int64]
    lib.manta_batch_struct_size.restype = ctypes.c_int64
    lib.manta_batch_run_rec.restype = ctypes.c_int64
    lib.manta_batch_run_rec.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int64]
    for name in ("manta_rec_after_tick", "manta_rec_sample"):
        getattr(lib, name).restype = None
    lib.manta_rec_after_tick.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
    lib.manta_rec_sample.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int64]
    lib.manta_rec_struct_size.restype = ctypes.c_int64
    lib.manta_pool_new.restype = ctypes.c_void_p
    lib.manta_pool_new.argtypes = [ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p]
    lib.manta_pool_free.restype = None
    lib.manta_pool_free.argtypes = [ctypes.c_void_p]
    lib.manta_pool_run.restype = ctypes.c_int64
    lib.manta_pool_run.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                                   ctypes.c_int64]
    lib.manta_pool_tick.restype = ctypes.c_int64
    lib.manta_pool_tick.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
    lib.manta_rec_cut.restype = None
    lib.manta_rec_cut.argtypes = [ctypes.c_void_p, *[ctypes.c_int64] * 5, ctypes.c_void_p]
    if lib.manta_rec_struct_size() != ctypes.sizeof(RecState):
        return None, "manta_rec and its ctypes mirror disagree in size"
    if lib.manta_batch_struct_size() != ctypes.sizeof(BatchState):
        return None, "manta_batch and its ctypes mirror disagree in size"
    kernel = SimdKernel(lib, tick, batch, threads)
    why = _self_check(kernel, tick)
    return (kernel, None) if why is None else (None, why)


def _self_check(kernel: SimdKernel, tick: Tick) -> str | None:
    """One step of the first and last copy against casadi's own evaluation of the step, so a
    transform that went wrong falls back to casadi's map instead of giving wrong numbers."""
    gen = np.random.default_rng(0)
    args = (np.array([0.1]), tick.state.defaults(), tick.inputs.defaults(),
            1e-3 * gen.standard_normal(tick.noise.size), tick.params.defaults())
    for buf, v in zip((kernel.t, kernel.x, kernel.u, kernel.w, kernel.p), args):
        buf[:] = v if buf.ndim == 1 else v[None, :]
    kernel()
    ref = [np.array(r).reshape(-1) for r in checked_step(tick.step)(*args)]
    got = [kernel.x_next, kernel.y, kernel.check[:, None]]
    for buf in (kernel.t, kernel.x, kernel.u, kernel.w, kernel.p):
        buf[:] = 0.0  # leave no trace: with noise off, w must stay zero
    for r, g in zip(ref, got):
        if not np.allclose(g[[0, -1]], r[None, :], rtol=1e-9, atol=1e-12, equal_nan=True):
            return "the kernel disagrees with casadi on a test step"
    return None


def kernel_source(src: str, sizes: dict[str, int]) -> tuple[str | None, str | None]:
    """C source of the SIMD kernel from casadi's C of the checked step, or (None, why)."""
    if re.search(r"casadi_f[1-9]", src):
        return None, "the step calls other casadi functions"
    m = _BODY.search(src)
    if m is None:
        return None, "unexpected casadi code layout"
    body = m.group(1)
    decls = [ln for ln in body.splitlines() if ln.startswith("  casadi_real ")]
    lines = [ln for ln in body.splitlines() if not ln.startswith("  casadi_real ")]
    lines = [_RES.sub(lambda r: f"R{r.group(1)}[{r.group(2)}*S+i]=", _ARG.sub(
        lambda a: f"A{a.group(1)}[{a.group(2)}*S+i]", ln)) for ln in lines]
    lines = [_TERNARY.sub(r"=manta_select(\1,\2,\3);", ln) for ln in lines]
    bad = [ln for ln in lines if not _LINE_OK.match(ln)]
    if bad:
        return None, f"a line the kernel does not handle: {bad[0].strip()[:80]}"
    return _assemble(decls, lines, "\n".join(_helpers(src))), None


#: A select of one double by a condition's truth (c != 0, NaN true as in C's `c ? x : y`), as
#: bit masks: GCC if-converts a long loop body's ternaries only up to a budget, and a loop
#: that keeps a branch is not vectorised; this has none.
_SELECT = """static inline double manta_select(double c, double x, double y) {
  uint64_t m = (uint64_t)0 - (uint64_t)(c != 0), xb, yb;
  memcpy(&xb, &x, 8); memcpy(&yb, &y, 8); xb = (xb & m) | (yb & ~m); memcpy(&x, &xb, 8);
  return x;
}"""
#: casadi_fmax and casadi_fmin call C99's fmax and fmin, which GCC keeps as libm calls (their
#: NaN and signed-zero rules are not maxpd's), and a call keeps the loop scalar. These are
#: glibc's own rules, written as selects: the larger (smaller) of two ordered numbers, the
#: second where they compare equal (+0 and -0 included), the other where one is NaN
#: (tests/manta/runtime/test_batch_kernel_select.py checks them against the libm the one-copy
#: runtime and the VM call).
_MINMAX = {"casadi_fmax": "static inline casadi_real casadi_fmax(casadi_real x, casadi_real y) "
                          "{ return manta_select((double)((x > y) | (y != y)), x, y); }",
           "casadi_fmin": "static inline casadi_real casadi_fmin(casadi_real x, casadi_real y) "
                          "{ return manta_select((double)((x < y) | (y != y)), x, y); }"}
_TERNARY = re.compile(r"=\((a\d+)\?([^:;()?]+):([^:;()?]+)\);$")


def _helpers(src: str) -> list[str]:
    """casadi's scalar helpers (casadi_sq, casadi_fmax, ...; one or several lines each) as
    static inline functions of the kernel's file, after `manta_select`; fmax and fmin as
    `_MINMAX` says."""
    out = ["#include <string.h>", _SELECT]
    for m in _HELPER.finditer(src):
        depth, i = 1, m.end()
        while depth and i < len(src):
            depth += {"{": 1, "}": -1}.get(src[i], 0)
            i += 1
        out.append(_MINMAX.get(m.group(1)) or "static inline " + src[m.start():i])
    return out


#: calls the compiler vectorises in the loop over copies (an instruction or casadi's inline
#: helpers); any other (atan2, asin, exp, ...) is libm's scalar function, which keeps GCC from
#: vectorising a loop that holds it
_VECTOR_CALLS = frozenset({"sqrt", "fabs", "floor", "ceil", "trunc", "copysign", "manta_select"})
_CALL = re.compile(r"\b([A-Za-z_]\w*)\(")
_VAR = re.compile(r"\ba\d+\b")
TILE = 32   # copies per tile of a split kernel: its spilled values stay in L1


def _scalar_call(line: str) -> bool:
    return any(not (f in _VECTOR_CALLS or f.startswith("casadi_")) for f in _CALL.findall(line))


def _split_body(decls: list[str], lines: list[str]) -> str:
    """The loop body over copies, as one `omp simd` loop; or, where some lines call libm's
    scalar functions, tiles of TILE copies each run as a sequence of loops: the lines between
    such calls vectorised, the calls' lines one copy at a time. A value that a later loop
    reads is stored at the end of the loop that last set it and loaded where it is read, in a
    tile-sized array on the stack. Every line runs as written, in the same order for each
    copy, so each copy's numbers are the single loop's (and the one-copy C runtime's) bit for
    bit; only which copies share an instruction changes."""
    body = "\n".join(decls + lines)
    if not any(_scalar_call(ln) for ln in lines):
        return ("  long i;\n  #pragma omp simd\n  for (i = lo; i < lo + n; ++i) {\n"
                + body + "\n  }")
    segments: list[tuple[bool, list[str]]] = []
    for ln in lines:
        scalar = _scalar_call(ln)
        if segments and segments[-1][0] == scalar:
            segments[-1][1].append(ln)
        else:
            segments.append((scalar, [ln]))
    # reads before writes (live in) and writes of each segment, then what is live out
    ins_, outs_ = [], []
    for _, seg in segments:
        written: set[str] = set()
        live_in: set[str] = set()
        for ln in seg:
            lhs, rhs = ln.split("=", 1)
            live_in |= set(_VAR.findall(rhs)) - written
            if _VAR.fullmatch(lhs.strip()):
                written.add(lhs.strip())
        ins_.append(live_in)
        outs_.append(written)
    slot: dict[str, int] = {}
    loops = []
    for k, (scalar, seg) in enumerate(segments):
        later: set[str] = set()
        for j in range(k + 1, len(segments)):   # read later before being set again
            later |= ins_[j] - set().union(*outs_[k + 1:j])
        store = sorted(outs_[k] & later, key=lambda v: int(v[1:]))
        load = sorted(ins_[k], key=lambda v: int(v[1:]))
        for v in store + load:
            slot.setdefault(v, len(slot))
        code = ([f"    {v}=T[{slot[v]}][i-t0];" for v in load] + [ln.replace("  ", "    ", 1)
                for ln in seg] + [f"    T[{slot[v]}][i-t0]={v};" for v in store])
        pragma = "" if scalar else "    #pragma omp simd\n"
        loops.append(f"{pragma}    for (i = t0; i < t1; ++i) {{\n" + "\n".join(
            ["  " + d for d in decls] + code) + "\n    }")
    return (f"  long i, t0, t1;\n  for (t0 = lo; t0 < lo + n; t0 = t1) {{\n"
            f"    double T[{max(len(slot), 1)}][{TILE}];\n"
            f"    t1 = t0 + {TILE} < lo + n ? t0 + {TILE} : lo + n;\n"
            + "\n".join(loops) + "\n  }")


def _assemble(decls: list[str], lines: list[str], helpers: str) -> str:
    ins = ", ".join(f"const double* restrict A{k}" for k in range(5))
    outs = ", ".join(f"double* restrict R{k}" for k in range(3))
    cpu = re.sub(r"\W+", " ", platform.processor() or platform.machine())
    return f"""/* manta batch kernel (generated; built for: {cpu} {cpu_signature()}) */
#include <math.h>
#include <stdint.h>
typedef double casadi_real;
{helpers}

/* GCC: schedule the step's straight-line body before register allocation, register-pressure
 * aware: it spills less (about 12 % off the step here; the noise is faster without). Moving
 * instructions changes no result. */
#if defined(__GNUC__) && !defined(__clang__)
#define MANTA_STEP_SCHEDULE __attribute__((optimize("schedule-insns", "sched-pressure")))
#else
#define MANTA_STEP_SCHEDULE
#endif

/* Copies lo .. lo + n - 1 of arrays stored copy-minor: component j of copy i at [j*S + i]. */
MANTA_STEP_SCHEDULE void manta_batch_step({ins}, {outs}, long S, long lo, long n) {{
{_split_body(decls, lines)}
}}
{_RNG_H.read_text()}
{_LANES_H.read_text()}
{_SCHEDULE_H.read_text()}
{_NOISE_C}
{_TICK_C.read_text()}
{_POOL_C.read_text()}
"""


def cpu_signature() -> str:
    """A short digest of this CPU's feature flags: `-march=native` builds are cached per CPU."""
    import hashlib
    try:
        text = Path("/proc/cpuinfo").read_text()
        flags = next((ln for ln in text.splitlines() if ln.startswith("flags")), "")
    except OSError:
        flags = platform.platform()
    return hashlib.sha256(flags.encode()).hexdigest()[:12]
