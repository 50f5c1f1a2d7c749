"""The `Stepper` protocol: a model advanced one fixed tick at a time, with named signals.

Signals use manta's names (`<craft>.<part>.<slot>`, `<craft>.position`, ...). A vector signal is
one name with a size; the FMU form (`name[1]`, `name[2]`, ...) is folded back into that name by
the FMU stepper, so the mapping and the codecs see the same catalogue from either stepper.
"""
from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Iterable, Mapping, Protocol, Sequence, runtime_checkable


class Role(enum.Enum):
    INPUT = "input"
    OUTPUT = "output"
    STATE = "state"


@dataclass(frozen=True)
class Signal:
    """One named signal of a stepper: its size, role, publication rate (Hz, None = every tick),
    for a noisy output the per-tick 1-sigma of its noise (None where unknown), and the unit the
    model declares (an FMU's; None where it declares none)."""

    name: str
    size: int
    role: Role
    rate: float | None = None
    sigma: float | None = None
    unit: str | None = None


@runtime_checkable
class Stepper(Protocol):
    """A fixed-step model: `reset()`, then `step(inputs)` n times; `values()` reads the present.

    - `dt_us`: the tick, an integer number of microseconds (the bridge's clock is n * dt_us).
    - `signals`: name -> Signal for every input, output and readable state.
    - `n`: ticks since the last reset.
    - `step(inputs)`: advance one tick holding `inputs` (name -> float, inputs only; names not
      given keep their last value).
    - `values()`: name -> sequence of floats for every output and state at tick n.
    - `select(names)`: the names a consumer will read from `values()` (a codec reads a dozen of
      a model's signals every tick): `values()` must give these and may give more; a stepper
      with nothing to save by narrowing keeps giving everything. KeyError on an unknown name.
    """

    @property
    def dt_us(self) -> int: ...

    @property
    def signals(self) -> Mapping[str, Signal]: ...

    @property
    def n(self) -> int: ...

    def reset(self) -> None: ...

    def step(self, inputs: Mapping[str, float]) -> None: ...

    def values(self) -> Mapping[str, Sequence[float]]: ...

    def select(self, names: Iterable[str]) -> None: ...


def dt_to_us(dt: float, *, who: str) -> int:
    """`dt` in seconds as a whole number of microseconds, or a ValueError naming `who`."""
    us = round(dt * 1e6)
    if us <= 0 or abs(us - dt * 1e6) > 1e-6 * max(1.0, dt * 1e6):
        raise ValueError(f"{who}: the tick dt = {dt!r} s is not a whole number of microseconds. "
                         "Use a dt such as 0.004 (4000 us), which PX4's 250 Hz IMU expects.")
    return int(us)
