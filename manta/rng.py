"""manta's noise generator: counter-based, so Python, the batched Sim and the FMU's C agree.

The algorithm (the contract; `manta/csrc/manta_rng.h` implements the same in C, for long runs,
batches and the FMU):

    mix(x)      = splitmix64 finaliser of (x + 0x9E3779B97F4A7C15)   (all uint64, wrapping)
    key(seed)   = mix(seed)
    bits(s, c)  = mix(key(s) ^ mix(c))                   draw number c of stream s
    uniform     = ((bits >> 11) + 0.5) * 2**-53          in (0, 1), never 0 or 1
    pair k      = r = sqrt(-2 ln U(s, 2k)), a = 2 pi U(s, 2k + 1)    (Box-Muller, both outputs)
    normal(s,n) = r cos(a) for n = 2k, r sin(a) for n = 2k + 1

(Since manta 0.2.0: before, every normal used its own pair's cosine branch, twice the work, and
the seeded streams were different.)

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
from pathlib import Path

import numpy as np

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)
_TWO_PI = 6.283185307179586
_INV_2_53 = 1.0 / 9007199254740992.0


def _mix(x: np.ndarray) -> np.ndarray:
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
    c = np.asarray(counter, dtype=np.uint64)
    bits = _mix(np.asarray(key, dtype=np.uint64) ^ _mix(c))
    return ((bits >> np.uint64(11)).astype(np.float64) + 0.5) * _INV_2_53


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


def normals_blocks(seed: int, first_block: int, n_blocks: int, n_channels: int) -> np.ndarray:
    """(n_blocks, n_channels) standard normals for consecutive blocks (vectorised run loops)."""
    fill = _c_fill()
    if fill is not None:
        seeds = as_int64_seeds([seed])
        return _fill_c(fill, seeds, first_block, n_blocks, n_channels).reshape(n_blocks,
                                                                               n_channels)
    return normals_blocks_numpy(seed, first_block, n_blocks, n_channels)


def normals_blocks_numpy(seed: int, first_block: int, n_blocks: int, n_channels: int
                         ) -> np.ndarray:
    """The pure-numpy form of `normals_blocks` (used without a C compiler)."""
    key = seed_key(seed)
    blocks = np.uint64(first_block) + np.arange(n_blocks, dtype=np.uint64)
    n = blocks[:, None] * np.uint64(n_channels) + np.arange(n_channels, dtype=np.uint64)[None, :]
    return _box_muller(key, n)


# -- the same generator in C (manta/csrc), ~20x faster for long runs and batches -----------------
_CSRC = Path(__file__).resolve().parent / "csrc"


@functools.lru_cache(maxsize=1)
def _c_fill():
    """ctypes handle of manta_rng_fill, compiled once and cached; None without a compiler."""
    from .backend import compile_shared, compiler
    if compiler() is None:
        return None
    header = (_CSRC / "manta_rng.h").read_text()
    body = (_CSRC / "manta_rng_fill.c").read_text().replace('#include "manta_rng.h"', header)
    so = compile_shared(body, "manta_rng", flags=("-O2", "-ffp-contract=off"),
                        fallback="the numpy generator")
    if so is None:
        return None
    lib = ctypes.CDLL(str(so))
    fn = lib.manta_rng_fill
    fn.restype = None
    fn.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_uint64, ctypes.c_int, ctypes.c_int,
                   ctypes.c_void_p, ctypes.c_void_p]
    return fn


def _fill_c(fn, seeds: np.ndarray, first: int, count: int, n: int) -> np.ndarray:
    out = np.empty(len(seeds) * count * n)
    ones = np.ones(n)
    fn(seeds.ctypes.data, len(seeds), int(first) % (1 << 64), count, n, ones.ctypes.data,
       out.ctypes.data)
    return out


def _box_muller(key: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Normal number n: pair n // 2's cosine output for even n, its sine output for odd n."""
    n = np.asarray(n, dtype=np.uint64)
    with np.errstate(over="ignore"):
        first = (n >> np.uint64(1)) * np.uint64(2)
        u1 = uniform(key, first)
        u2 = uniform(key, first + np.uint64(1))
    r = np.sqrt(-2.0 * np.log(u1))
    a = _TWO_PI * u2
    odd = (n & np.uint64(1)).astype(bool)
    return np.where(odd, r * np.sin(a), r * np.cos(a))
