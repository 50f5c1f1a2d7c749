"""The vectorised batch kernel: one C loop over the copies of a world, SIMD across copies.

casadi's code generator writes the checked step as straight-line scalar code
(`a12=(a07*a03);`, `if (res[0]!=0) res[0][4]=a12;`). Mapped with `Function.map(N)` the C
calls that scalar function once per copy, which no compiler vectorises. Here the same
straight-line body becomes the body of a `#pragma omp simd` loop over a tile of copies, stored
lane by lane, so each arithmetic line runs on 4 copies at once (AVX2). The operations and their
order are casadi's own, compiled without FMA contraction, so results agree with the VM to the
last bit wherever libm agrees.

The noise of all copies is generated in C too (the `manta.rng` contract, as `fmu/c/manta_rng.h`).

`build(tick, batch)` returns `(kernel, None)` or `(None, why)` where the code does not have the
simple form (calls to other casadi functions, work vectors): callers then use casadi's map.
"""
from __future__ import annotations

import ctypes
import platform
import re
from pathlib import Path
from typing import Any

import numpy as np

from .backend import compile_shared, generate_c

_TILE = 128  # copies per SIMD tile: a tile's lanes stay in L1/L2
_FLAGS = ("-O3", "-march=native", "-mprefer-vector-width=256", "-ffp-contract=off",
          "-fno-math-errno", "-fopenmp-simd")

_BODY = re.compile(r"static int casadi_f0\(.*?\) \{\n(.*?)\n  return 0;\n\}", re.S)
_HELPER = re.compile(r"^casadi_real (casadi_\w+)\(([^)]*)\) \{", re.M)
_ARG = re.compile(r"arg\[(\d+)\]\? arg\[\1\]\[(\d+)\] : 0")
_RES = re.compile(r"if \(res\[(\d+)\]!=0\) res\[\1\]\[(\d+)\]=")
_LINE_OK = re.compile(r"^  (a\d+|R\d\[\d+\*T\+i\])=[^;{}]*;$")

_RNG_C = r"""
#define RNG_GOLDEN 0x9E3779B97F4A7C15ULL
static inline uint64_t rng_mix(uint64_t x) {
  uint64_t z = x + RNG_GOLDEN;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}
static inline double rng_uniform(uint64_t key, uint64_t c) {
  uint64_t bits = rng_mix(key ^ rng_mix(c));
  return ((double)(bits >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}
/* w[i*nw + j] = sigma[j] * normal(seed_i, block*nw + j): manta.rng's contract. */
void manta_batch_noise(const int64_t* seeds, uint64_t block, long nw, const double* sigma,
                       double* w, long n) {
  long i, j;
  for (i = 0; i < n; ++i) {
    uint64_t key = rng_mix((uint64_t)seeds[i]);
    for (j = 0; j < nw; ++j) {
      uint64_t c = 2 * (block * (uint64_t)nw + (uint64_t)j);
      double u1 = rng_uniform(key, c), u2 = rng_uniform(key, c + 1);
      w[i * nw + j] = (sqrt(-2.0 * log(u1)) * cos(6.283185307179586 * u2)) * sigma[j];
    }
  }
}
"""


class SimdKernel:
    """The batched checked step on (N, n) C-order arrays; same attributes as batch._MapKernel.

    With `threads` > 1 the copies are split into that many row blocks, stepped (and their noise
    drawn) in parallel: ctypes releases the GIL for the duration of each C call.
    """

    def __init__(self, lib: ctypes.CDLL, tick: Any, batch: int, threads: int = 1) -> None:
        s = tick.sizes
        N = batch
        self.t = np.zeros(N)
        self.x, self.u = np.zeros((N, s["x"])), np.zeros((N, s["u"]))
        self.w, self.p = np.zeros((N, s["w"])), np.zeros((N, s["p"]))
        self.x_next, self.y, self.check = np.zeros((N, s["x"])), np.zeros((N, s["y"])), np.zeros(N)
        self._lib = lib
        arrays = (self.t, self.x, self.u, self.w, self.p, self.x_next, self.y, self.check)
        self._blocks = _row_blocks(N, threads)
        self._step_args = [[_row_ptr(a, lo) for a in arrays] + [ctypes.c_long(hi - lo)]
                           for lo, hi in self._blocks]
        self._pool = None
        if len(self._blocks) > 1:
            from concurrent.futures import ThreadPoolExecutor
            self._pool = ThreadPoolExecutor(max_workers=len(self._blocks),
                                            thread_name_prefix="manta-batch")

    def _parallel(self, fn: Any, jobs: list) -> None:
        if self._pool is None:
            for args in jobs:
                fn(*args)
        else:
            for f in [self._pool.submit(fn, *args) for args in jobs]:
                f.result()

    def fill_noise(self, seeds: np.ndarray, block: int, sigma: np.ndarray) -> None:
        seeds = np.ascontiguousarray(seeds, dtype=np.int64)
        sig = np.ascontiguousarray(sigma, dtype=float)
        key = (seeds.ctypes.data, sig.ctypes.data)
        if getattr(self, "_noise_key", None) != key:  # pointers change only on reseed
            self._keep = (seeds, sig)  # alive as long as the pointers are used
            nw = ctypes.c_long(self.w.shape[1])
            self._noise_args = [(_row_ptr(seeds, lo), nw, _row_ptr(sig, 0),
                                 _row_ptr(self.w, lo), ctypes.c_long(hi - lo))
                                for lo, hi in self._blocks]
            self._noise_key = key
        b = ctypes.c_uint64(block)
        jobs = [(sp, b, nw, sg, wp, n) for sp, nw, sg, wp, n in self._noise_args]
        self._parallel(self._lib.manta_batch_noise, jobs)

    def __call__(self) -> None:
        self._parallel(self._lib.manta_batch_step, self._step_args)


def _row_blocks(n: int, threads: int) -> list[tuple[int, int]]:
    """Up to `threads` contiguous row ranges, whole tiles each (the last one takes the rest)."""
    tiles = -(-n // _TILE)
    k = max(1, min(int(threads), tiles))
    cuts = [min(n, round(i * tiles / k) * _TILE) for i in range(k + 1)]
    return [(a, b) for a, b in zip(cuts[:-1], cuts[1:]) if b > a]


def _row_ptr(a: np.ndarray, row: int) -> ctypes.c_void_p:
    """Address of row `row` of a C-order array (its first element for 1-D arrays)."""
    stride = a.strides[0] if a.ndim else 0
    return ctypes.c_void_p(a.ctypes.data + row * stride)


def build(tick: Any, batch: int, threads: int = 1) -> tuple[SimdKernel | None, str | None]:
    """The vectorised kernel for `tick` over `batch` copies, or (None, the reason)."""
    from .sim import _checked_step
    src = generate_c(_checked_step(tick.step), "sim_step")
    code, why = kernel_source(src, tick.sizes)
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
    kernel = SimdKernel(lib, tick, batch, threads)
    why = _self_check(kernel, tick)
    return (kernel, None) if why is None else (None, why)


def _self_check(kernel: SimdKernel, tick: Any) -> str | None:
    """One step of the first and last copy against casadi's own evaluation of the step, so a
    transform that went wrong falls back to casadi's map instead of giving wrong numbers."""
    from .sim import _checked_step
    gen = np.random.default_rng(0)
    args = (np.array([0.1]), tick.state.defaults(), tick.inputs.defaults(),
            1e-3 * gen.standard_normal(tick.noise.size), tick.params.defaults())
    for buf, v in zip((kernel.t, kernel.x, kernel.u, kernel.w, kernel.p), args):
        buf[:] = v if buf.ndim == 1 else v[None, :]
    kernel()
    ref = [np.array(r).reshape(-1) for r in _checked_step(tick.step)(*args)]
    got = [kernel.x_next, kernel.y, kernel.check[:, None]]
    for buf in (kernel.t, kernel.x, kernel.u, kernel.w, kernel.p):
        buf[:] = 0.0  # leave no trace: with noise off, w must stay zero
    for r, g in zip(ref, got):
        if not np.allclose(g[[0, -1]], r[None, :], rtol=1e-9, atol=1e-12, equal_nan=True):
            return "the kernel disagrees with casadi on a test step"
    return None


def kernel_source(src: str, sizes: dict[str, int]) -> tuple[str | None, str | None]:
    """C source of the tiled SIMD kernel from casadi's C of the checked step, or (None, why)."""
    if re.search(r"casadi_f[1-9]", src):
        return None, "the step calls other casadi functions"
    m = _BODY.search(src)
    if m is None:
        return None, "unexpected casadi code layout"
    body = m.group(1)
    decls = [ln for ln in body.splitlines() if ln.startswith("  casadi_real ")]
    lines = [ln for ln in body.splitlines() if not ln.startswith("  casadi_real ")]
    lines = [_RES.sub(lambda r: f"R{r.group(1)}[{r.group(2)}*T+i]=", _ARG.sub(
        lambda a: f"A{a.group(1)}[{a.group(2)}*T+i]", ln)) for ln in lines]
    bad = [ln for ln in lines if not _LINE_OK.match(ln)]
    if bad:
        return None, f"a line the kernel does not handle: {bad[0].strip()[:80]}"
    helpers = "\n".join(_helpers(src))
    n_in = (1, sizes["x"], sizes["u"], sizes["w"], sizes["p"])
    n_out = (sizes["x"], sizes["y"], 1)
    return _assemble(decls, lines, helpers, n_in, n_out), None


def _helpers(src: str) -> list[str]:
    """casadi's scalar helpers (casadi_sq, casadi_fmax, ...; one or several lines each) as
    static inline functions of the kernel's file."""
    out = []
    for m in _HELPER.finditer(src):
        depth, i = 1, m.end()
        while depth and i < len(src):
            depth += {"{": 1, "}": -1}.get(src[i], 0)
            i += 1
        out.append("static inline " + src[m.start():i])
    return out


def _assemble(decls: list[str], lines: list[str], helpers: str, n_in: tuple, n_out: tuple) -> str:
    ins = ", ".join(f"const double* restrict A{k}" for k in range(5))
    outs = ", ".join(f"double* restrict R{k}" for k in range(3))
    # Per-copy arrays are (N, n) rows; the tile stores them lane-major: A_k[j*T + i].
    tin = "\n".join(f"    for (i = 0; i < n; ++i) for (j = 0; j < {sz}; ++j) "
                    f"A{k}[j*T+i] = in{k}[(s+i)*{sz}+j];" for k, sz in enumerate(n_in) if sz)
    tout = "\n".join(f"    for (i = 0; i < n; ++i) for (j = 0; j < {sz}; ++j) "
                     f"out{k}[(s+i)*{sz}+j] = R{k}[j*T+i];" for k, sz in enumerate(n_out) if sz)
    bufs = "\n".join([f"  double A{k}[{max(sz, 1)}*T];" for k, sz in enumerate(n_in)]
                     + [f"  double R{k}[{max(sz, 1)}*T];" for k, sz in enumerate(n_out)])
    cpu = re.sub(r"\W+", " ", platform.processor() or platform.machine())
    return f"""/* manta batch kernel (generated; built for: {cpu} {_cpu_flags()}) */
#include <math.h>
#include <stdint.h>
typedef double casadi_real;
#define T {_TILE}
{helpers}

static void tile({ins}, {outs}, long n) {{
  long i;
  #pragma omp simd
  for (i = 0; i < n; ++i) {{
{chr(10).join(decls)}
{chr(10).join(lines)}
  }}
}}

void manta_batch_step(const double* in0, const double* in1, const double* in2,
                      const double* in3, const double* in4, double* out0, double* out1,
                      double* out2, long N) {{
  long s, i, j, n;
{bufs}
  for (s = 0; s < N; s += T) {{
    n = N - s < T ? N - s : T;
{tin}
    tile(A0, A1, A2, A3, A4, R0, R1, R2, n);
{tout}
  }}
}}
{_RNG_C}
"""


def _cpu_flags() -> str:
    """A short digest of this CPU's feature flags: `-march=native` builds are cached per CPU."""
    import hashlib
    try:
        text = Path("/proc/cpuinfo").read_text()
        flags = next((ln for ln in text.splitlines() if ln.startswith("flags")), "")
    except OSError:
        flags = platform.platform()
    return hashlib.sha256(flags.encode()).hexdigest()[:12]
