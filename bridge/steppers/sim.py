"""A manta `Sim` as a Stepper."""
from __future__ import annotations

from typing import Any, Mapping

from .base import Role, Signal, dt_to_us


class SimStepper:
    """Drives a `manta.Sim`; `values()` merges its published outputs with its state."""

    def __init__(self, sim: Any) -> None:
        self.sim = sim
        self.dt_us = dt_to_us(sim.tick.dt, who="manta Sim")
        self.signals = _signals(sim.tick)
        self.n = 0
        self._outputs: Mapping[str, Any] = dict(sim.outputs)
        self._state: Mapping[str, Any] | None = None

    @classmethod
    def from_world(cls, world: Any, *, dt_us: int = 4000, seed: int = 0, noise: bool = True,
                   **sim_options: Any) -> "SimStepper":
        from manta import Sim
        return cls(Sim(world, dt_us / 1e6, seed=seed, noise=noise, **sim_options))

    def reset(self) -> None:
        self.sim.reset()
        self.n = 0
        self._outputs = dict(self.sim.outputs)
        self._state = None

    def step(self, inputs: Mapping[str, float]) -> None:
        self._outputs = self.sim.step(inputs)
        self._state = None
        self.n += 1

    def values(self) -> "_Values":
        return _Values(self)

    def state(self) -> Mapping[str, Any]:
        if self._state is None:
            self._state = self.sim.state
        return self._state


class _Values(Mapping):
    """Outputs first, then state, fetched from the Sim only when a state name is read."""

    def __init__(self, stepper: SimStepper) -> None:
        self._s = stepper

    def __getitem__(self, name: str):
        out = self._s._outputs
        if name in out:
            return _floats(out[name])
        return _floats(self._s.state()[name])

    def __iter__(self):
        yield from self._s._outputs
        yield from self._s.state()

    def __len__(self) -> int:
        return len(self._s._outputs) + len(self._s.state())


def _floats(v: Any):
    try:
        return v.reshape(-1).tolist()
    except AttributeError:
        return [float(v)]


def _signals(tick: Any) -> dict[str, Signal]:
    out: dict[str, Signal] = {}
    for role, layout in ((Role.STATE, tick.state), (Role.INPUT, tick.inputs),
                         (Role.OUTPUT, tick.output)):
        for s in layout.slots:
            out[s.name] = Signal(s.name, s.size, role, getattr(s, "rate", None))
    _attach_sigmas(out, tick)
    return out


def _attach_sigmas(signals: dict[str, Signal], tick: Any) -> None:
    """An output `<p>.<x>` whose noise slot is `<p>.<x>_noise` learns that noise's sigma."""
    for s in getattr(tick.noise, "slots", ()):
        if not s.name.endswith("_noise") or s.sigma is None:
            continue
        base = s.name[: -len("_noise")]
        if base in signals and signals[base].role is Role.OUTPUT:
            old = signals[base]
            signals[base] = Signal(old.name, old.size, old.role, old.rate,
                                   float(max(s.sigma)) if len(s.sigma) else None)
