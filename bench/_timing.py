"""Timing helpers shared by the benchmarks (ratios are taken within one run)."""
from __future__ import annotations

import time
from typing import Callable


def best(fn: Callable[[], object], n: int, repeat: int = 5, *,
         setup: Callable[[], object] | None = None,
         clock: Callable[[], float] = time.perf_counter) -> float:
    """Minimum over `repeat` runs of the mean seconds per call of fn() over n calls.

    `setup()` runs untimed before each run (a reset, new peers); `clock` is wall time by
    default, `time.process_time` where a loaded machine's other processes must not count."""
    fastest = float("inf")
    for _ in range(repeat):
        if setup is not None:
            setup()
        t0 = clock()
        for _ in range(n):
            fn()
        fastest = min(fastest, (clock() - t0) / n)
    return fastest
