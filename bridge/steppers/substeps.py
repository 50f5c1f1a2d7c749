"""A stepper seen several ticks at a time: one autopilot step (an ArduPilot frame, a fleet's
world tick) of k model ticks."""
from __future__ import annotations

from typing import Iterable, Mapping, Sequence

from .base import Stepper


class Substeps:
    """A stepper seen `k` ticks at a time (one ArduPilot frame = k model ticks), the inputs
    held over the k ticks."""

    def __init__(self, inner: Stepper, k: int) -> None:
        self.inner, self.k = inner, k
        self.dt_us = inner.dt_us * k
        self.signals = inner.signals
        self.n = 0

    def select(self, names: Iterable[str]) -> None:
        self.inner.select(names)

    def reset(self) -> None:
        self.inner.reset()
        self.n = 0

    def step(self, inputs: Mapping[str, float]) -> None:
        for _ in range(self.k):
            self.inner.step(inputs)
        self.n += 1

    def values(self) -> Mapping[str, Sequence[float]]:
        return self.inner.values()

    def close(self) -> None:
        close = getattr(self.inner, "close", None)
        if close is not None:
            close()
