"""manta's noise generator: counter-based, so Python, the batched Sim and the FMU's C agree.

The algorithm (the contract; `manta/runtime/csrc/manta_rng.h` implements the same in C, for long runs,
batches and the FMU):

    mix(x)      = splitmix64 finaliser of (x + 0x9E3779B97F4A7C15)   (all uint64, wrapping)
    key(seed)   = mix(seed)
    bits(k, c)  = mix(k + c * 0x9E3779B97F4A7C15)       draw c of the stream with key k
                  (SplitMix64 seeded with k: one finaliser per draw)
    U(b)        = ((b >> 11) + 0.5) * 2**-53             in (0, 1), never 0 or 1
    normal(s,c) = a 256-layer ziggurat on b = bits(key(s), c): layer i = b & 255,
                  u = 2 U(b) - 1; if |u| < RATIO[i] (98.8 % of draws) the normal is u X[i];
                  else attempt a = 0, 1, ... uses ka = mix(key ^ mix(SALT + a)),
                  U1 = U(bits(ka, 4c + 1)), U2 = U(bits(ka, 4c + 2)) for the tail (i = 0:
                  x = -ln U1 / R, accept if -2 ln U2 > x^2, normal sign(u) (R + x)) or the
                  wedge test (x = u X[i], accept if f1 + U1 (f0 - f1) < 1 with f0, f1 =
                  E(-(X[i]^2 - x^2) / 2), E(-(X[i+1]^2 - x^2) / 2)), and on rejection
                  b = bits(ka, 4c + 3) for the next attempt.
    E(a)        = exp(a) for |a| < 0.73 in + and * only: p(a / 4)**4, p the degree-10 Taylor
                  polynomial of exp in Estrin's form (`_exp_small`; the C's own order), so
                  numpy, the C and its AVX2 lanes round it alike without libm.

The tables X (257) and RATIO (256) are read from `manta/runtime/csrc/manta_rng.h`, their one copy.
(Since manta 0.2.0: before, every normal was a Box-Muller cosine, about 8x the work per draw,
and the seeded streams were different; within 0.2.0 the draw's hash went from two finalisers,
mix(k ^ mix(c)), to SplitMix64's one, which changed the streams again, and then the wedge
test's exp from libm's to E: the two decided alike on every one of 879 134 wedge tests
checked, so a number changes only where a test lands within ~1e-15 of 1.)

Noise block n belongs to time t_n = t_0 + n dt: the outputs published at t_n and the process
noise of the step that ends at t_n both read block n. Channel j of block n is
`normal(seed, n * n_channels + j)`, scaled by the channel's per-tick sigma. Block 0 feeds the
initial outputs. A batched copy i uses stream `seed + i`.

Being counter-based, the generator has no hidden state: the FMU serialises only the block
counter, and any run can be replayed from its seed alone.
"""
from __future__ import annotations

import ctypes
import functools
import math
import subprocess
from pathlib import Path
from typing import Any

import numpy as np

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_INV_2_53 = 1.0 / 9007199254740992.0
_ZIG_R = 3.6541528853610088
_ZIG_SALT = np.uint64(0x5A16C0FFEE5EED01)


def _mix(x: np.ndarray | np.uint64) -> Any:   # an array or one np.uint64, the same back
    with np.errstate(over="ignore"):
        z = x + _GOLDEN
        z = (z ^ (z >> np.uint64(30))) * _M1
        z = (z ^ (z >> np.uint64(27))) * _M2
    return z ^ (z >> np.uint64(31))


def seed_key(seed: int | np.ndarray) -> np.ndarray:
    """The stream key for a seed (any Python int is reduced modulo 2**64)."""
    s = np.asarray(seed)
    if s.dtype.kind in "iu":
        s = s.astype(np.int64).astype(np.uint64) if s.dtype.kind == "i" else s.astype(np.uint64)
    else:
        s = np.asarray(int(seed) % (1 << 64), dtype=np.uint64)
    return _mix(s)


def uniform(key: np.ndarray, counter: np.ndarray) -> np.ndarray:
    """U(0, 1) for draw numbers `counter` of the stream with `key` (broadcasting)."""
    return _u(_bits(np.asarray(key, dtype=np.uint64), np.asarray(counter, dtype=np.uint64)))


def normals(seed: int, block: int, n_channels: int) -> np.ndarray:
    """Standard normals of one noise block: channel j is normal(seed, block*n_channels + j)."""
    key = seed_key(seed)
    n = np.uint64(block) * np.uint64(n_channels) + np.arange(n_channels, dtype=np.uint64)
    return _box_muller(key, n)


def as_int64_seeds(seeds) -> np.ndarray:
    """Seeds reduced modulo 2**64, as the int64 bit patterns the C generator takes."""
    flat = [int(x) % (1 << 64) for x in np.asarray(seeds, dtype=object).reshape(-1)]
    return np.array(flat, dtype=np.uint64).view(np.int64)


_as_int64_seeds = as_int64_seeds  # the old private name


def normals_batch(seeds: np.ndarray, block: int, n_channels: int) -> np.ndarray:
    """(len(seeds), n_channels) standard normals, row i from stream seeds[i]."""
    seeds = as_int64_seeds(seeds)
    fill = _c_fill()
    if fill is not None:
        return _fill_c(fill, seeds, block, 1, n_channels).reshape(len(seeds), n_channels)
    keys = seed_key(seeds)[:, None]
    n = np.uint64(block) * np.uint64(n_channels) + np.arange(n_channels, dtype=np.uint64)
    return _box_muller(keys, n[None, :])


def normals_blocks(seed: int, first_block: int, n_blocks: int, n_channels: int, *,
                   sigma: np.ndarray | None = None) -> np.ndarray:
    """(n_blocks, n_channels) standard normals for consecutive blocks (vectorised run loops),
    each channel scaled by `sigma` if given (in the same pass: the same product as after)."""
    fill = _c_fill(wait=False)   # a cold cache: numpy (the same bits) until it is built
    if fill is not None:
        seeds = as_int64_seeds([seed])
        return _fill_c(fill, seeds, first_block, n_blocks, n_channels,
                       sigma).reshape(n_blocks, n_channels)
    out = normals_blocks_numpy(seed, first_block, n_blocks, n_channels)
    return out if sigma is None else out * sigma


def normals_blocks_numpy(seed: int, first_block: int, n_blocks: int, n_channels: int
                         ) -> np.ndarray:
    """The pure-numpy form of `normals_blocks` (used without a C compiler)."""
    key = seed_key(seed)
    blocks = np.uint64(first_block) + np.arange(n_blocks, dtype=np.uint64)
    n = blocks[:, None] * np.uint64(n_channels) + np.arange(n_channels, dtype=np.uint64)[None, :]
    return _box_muller(key, n)


# -- the same generator in C (manta/runtime/csrc), ~20x faster for long runs and batches -----------------
_CSRC = Path(__file__).resolve().parent / "csrc"


_FLAGS = ("-O2", "-ffp-contract=off")
#: the loaded manta_rng_fill (None: not yet; False: it cannot be built here)
_fill: Any = None
#: the detached build of the library, where one was started and may still run
_building: subprocess.Popen[bytes] | None = None


def fill_job() -> dict[str, Any] | None:
    """What building manta_rng_fill takes: {"src", "so" (the library `compile_shared` caches
    it as), "cmd" (the compiler and flags)}; None without a C compiler."""
    from .backend import compiler, library_path
    cc = compiler()
    if cc is None:
        return None
    header = (_CSRC / "manta_rng.h").read_text()
    body = (_CSRC / "manta_rng_fill.c").read_text().replace('#include "manta_rng.h"', header)
    return {"src": body, "so": str(library_path(body, "manta_rng", _FLAGS, cc)),
            "cmd": [cc, *_FLAGS]}


def building(proc: subprocess.Popen[bytes]) -> None:
    """Note that `proc` (a detached build, `c_step.start_build`) builds manta_rng_fill."""
    global _building
    _building = proc


def _c_fill(wait: bool = True) -> Any:
    """ctypes handle of manta_rng_fill, compiled once and cached; None without a compiler.
    While a detached build of it runs (`building`), None unless `wait` (the numpy generator
    meanwhile: the same numbers, bit for bit); with `wait=False` and no build running, one
    is started."""
    global _fill
    if _fill is not None:
        return _fill or None
    job = fill_job()
    if job is None:
        return None
    if not Path(job["so"]).exists():
        if _building is None and not wait:
            from .backend import spawn_build
            building(spawn_build({"libraries": [job]}))
        if _building is not None:
            if not wait and _building.poll() is None:
                return None
            _building.wait()
    from .backend import compile_shared
    built = compile_shared(job["src"], "manta_rng", flags=_FLAGS, fallback="the numpy generator")
    if built is None:
        _fill = False
        return None
    lib = ctypes.CDLL(str(built))
    fn = lib.manta_rng_fill
    fn.restype = None
    fn.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_uint64, ctypes.c_int, ctypes.c_int,
                   ctypes.c_void_p, ctypes.c_void_p]
    _fill = fn
    return fn


def _fill_c(fn, seeds: np.ndarray, first: int, count: int, n: int,
            sigma: np.ndarray | None = None) -> np.ndarray:
    out = np.empty(len(seeds) * count * n)
    scale = np.ones(n) if sigma is None else np.ascontiguousarray(sigma, dtype=float)
    fn(seeds.ctypes.data, len(seeds), int(first) % (1 << 64), count, n, scale.ctypes.data,
       out.ctypes.data)
    return out


def _zig_tables() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """X, RATIO and the exp polynomial's coefficients, parsed from the C header (one copy of
    the numbers, bit for bit)."""
    import re
    text = (_CSRC / "manta_rng.h").read_text()
    out = []
    for name in ("MANTA_RNG_ZIG_X", "MANTA_RNG_ZIG_RATIO", "MANTA_RNG_EXP_TAYLOR"):
        found = re.search(name + r"\[\d+\] = \{(.*?)\};", text, re.S)
        if found is None:
            raise RuntimeError(f"manta: {_CSRC / 'manta_rng.h'} has no {name} table; the "
                               f"installed C sources are damaged (reinstall manta)")
        body = re.sub(r"/\*.*?\*/", "", found.group(1))
        out.append(np.array([float.fromhex(v) for v in body.replace("\n", " ").split(",")
                             if v.strip()]))
    return out[0], out[1], out[2]


_ZIG_X, _ZIG_RATIO, _EXP_C = _zig_tables()


def _exp_small(a: np.ndarray) -> np.ndarray:
    """manta_rng_exp_small: exp(a) for |a| < 0.73 as exp(a / 4)**4, the Taylor polynomial of
    degree 10 in Estrin's form, in the C's operations and order (so the same bits)."""
    c = _EXP_C
    r = 0.25 * a
    r2 = r * r
    r4 = r2 * r2
    s0 = (c[0] + c[1] * r) + (c[2] + c[3] * r) * r2
    s1 = (c[4] + c[5] * r) + (c[6] + c[7] * r) * r2
    s2 = (c[8] + c[9] * r) + c[10] * r2
    p = (s0 + s1 * r4) + s2 * (r4 * r4)
    p = p * p
    return p * p


def _bits(key: np.ndarray, counter: np.ndarray) -> np.ndarray:
    """bits(key, counter) = mix(key + counter * golden), uint64 wrapping (broadcasting)."""
    with np.errstate(over="ignore"):
        return _mix(key + counter * _GOLDEN)


def _u(bits: np.ndarray) -> np.ndarray:
    return ((bits >> np.uint64(11)).astype(np.float64) + 0.5) * _INV_2_53


def _libm_log(a: np.ndarray) -> np.ndarray:
    """log of each number by the C library's `log` (Python's math.log), the function the C
    generator calls: numpy's own log may round the last digit otherwise. Only the rare
    ziggurat tail draws take a log, so a Python loop costs nothing."""
    return np.array([math.log(v) for v in a.tolist()], dtype=float)


def _box_muller(key: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Normal numbers `n` of the streams with `key` (broadcasting): the ziggurat of the module
    docstring, vectorised; the rare slow draws are resolved attempt by attempt."""
    key, n = np.broadcast_arrays(np.asarray(key, dtype=np.uint64),
                                 np.asarray(n, dtype=np.uint64))
    shape = n.shape
    key, n = key.reshape(-1), n.reshape(-1)
    bits = _bits(key, n)
    out = np.empty(n.shape)
    todo = np.arange(n.size)
    attempt = 0
    with np.errstate(over="ignore"):
        while todo.size:
            b = bits[todo]
            i = (b & np.uint64(255)).astype(np.intp)
            u = 2.0 * _u(b) - 1.0
            fast = np.abs(u) < _ZIG_RATIO[i]
            out[todo[fast]] = u[fast] * _ZIG_X[i[fast]]
            slow = ~fast
            todo, i, u = todo[slow], i[slow], u[slow]
            if not todo.size:
                break
            k, c4 = key[todo], n[todo] * np.uint64(4)
            ka = _mix(k ^ _mix(np.uint64(_ZIG_SALT + np.uint64(attempt))))
            u1 = _u(_bits(ka, c4 + np.uint64(1)))
            u2 = _u(_bits(ka, c4 + np.uint64(2)))
            ok = np.zeros(todo.size, dtype=bool)
            tail = i == 0
            if tail.any():
                x = -_libm_log(u1[tail]) / _ZIG_R
                y = -_libm_log(u2[tail])
                acc = y + y > x * x
                val = np.where(u[tail] < 0, -(_ZIG_R + x), _ZIG_R + x)
                out[todo[tail][acc]] = val[acc]
                ok[np.flatnonzero(tail)[acc]] = True
            wedge = ~tail
            if wedge.any():
                iw, uw = i[wedge], u[wedge]
                xx = uw * _ZIG_X[iw]
                f0 = _exp_small(-0.5 * (_ZIG_X[iw] * _ZIG_X[iw] - xx * xx))
                f1 = _exp_small(-0.5 * (_ZIG_X[iw + 1] * _ZIG_X[iw + 1] - xx * xx))
                acc = f1 + u1[wedge] * (f0 - f1) < 1.0
                out[todo[wedge][acc]] = xx[acc]
                ok[np.flatnonzero(wedge)[acc]] = True
            again = ~ok
            bits[todo[again]] = _bits(ka[again], c4[again] + np.uint64(3))
            todo = todo[again]
            attempt += 1
    return out.reshape(shape)
