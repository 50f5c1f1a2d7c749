"""Timing helpers shared by the benchmarks (ratios are taken within one run)."""
from __future__ import annotations

import time
from typing import Callable


def best(fn: Callable[[], object], n: int, repeat: int = 5) -> float:
    """Minimum over `repeat` runs of the mean seconds per call of fn() over n calls."""
    fastest = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(n):
            fn()
        fastest = min(fastest, (time.perf_counter() - t0) / n)
    return fastest
