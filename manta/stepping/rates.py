"""Rate gating: sample-and-hold outputs and latched inputs, the one definition Sim and the EKF use.

Tick index n counts steps since reset; `window(n) = floor(n * dt * rate + 1e-9)`. A rated output
is published at n = 0 and whenever its window changes, and held in between; a rated input is
latched at the start of every window. Sim, BatchSim and the EKF use these functions; the FMU's
C wrapper mirrors them exactly.
"""
from __future__ import annotations

import math

import numpy as np


_EPS = 1e-9


def window(n: int, dt: float, rate: float) -> int:
    return math.floor(n * dt * rate + _EPS)


def due(n: int, dt: float, rate: float | None) -> bool:
    """Whether a port with `rate` (Hz, None = every tick) refreshes at tick index n."""
    if rate is None or n == 0:
        return True
    return window(n, dt, rate) != window(n - 1, dt, rate)


def due_mask(ns: np.ndarray, dt: float, rate: float | None) -> np.ndarray:
    """Vectorised `due` over an array of tick indices."""
    ns = np.asarray(ns)
    if rate is None:
        return np.ones(ns.shape, dtype=bool)
    w = np.floor(ns * dt * rate + _EPS)
    wprev = np.floor((ns - 1) * dt * rate + _EPS)
    return (w != wprev) | (ns == 0)


def due_range(n0: int, count: int, dt: float, rate: float | None) -> np.ndarray:
    """`due_mask(n0 + arange(count), dt, rate)` for consecutive tick indices, each window
    computed once (tick n's previous window is tick n - 1's own)."""
    if rate is None:
        return np.ones(count, dtype=bool)
    w = np.floor(np.arange(n0 - 1, n0 + count) * dt * rate + _EPS)
    is_due = w[1:] != w[:-1]
    if n0 == 0 and count:
        is_due[0] = True
    return is_due


def next_due(n: int, dt: float, rate: float | None) -> int:
    """The first tick index after n at which a port with `rate` refreshes."""
    if rate is None:
        return n + 1
    w = window(n, dt, rate)
    m = max(n + 1, math.floor((w + 1) / (dt * rate)) - 1)
    while window(m, dt, rate) == w:
        m += 1
    while m - 1 > n and window(m - 1, dt, rate) != w:
        m -= 1
    return m
