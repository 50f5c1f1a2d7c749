"""A manta `Sim` as a Stepper."""
from __future__ import annotations

from typing import TYPE_CHECKING, Any, Iterable, Mapping

from .base import Role, Signal, dt_to_us

if TYPE_CHECKING:
    from manta.stepping.sim import Sim
    from manta.trace.tick import Tick
    from manta.world import World


class SimStepper:
    """Drives a `manta.Sim`; `values()` gives its published outputs and its state by name.

    A manta Sim is stepped through its runtime's flat buffers (`sim.advance()`, `sim.y`,
    `sim.state_vector`): no outputs dict per tick. Another object with `step(inputs) -> dict`,
    `outputs` and `state` works too (the slow path).
    `select(names)` narrows `values()` to the names a consumer reads (the bridge reads a dozen
    of them every tick; unpacking everything costs more than the codec).
    """

    def __init__(self, sim: Sim, *, dt_us: int | None = None) -> None:
        self.sim = sim
        # dt_us: the tick as the bridge's clock counts it, for a Sim whose dt is not whole
        # microseconds (bridge/ardupilot/follow.py keeps its own exact clock)
        self.dt_us = dt_to_us(sim.tick.dt, who="manta Sim") if dt_us is None else dt_us
        self.signals = _signals(sim.tick)
        self.n = 0
        self._flat = all(hasattr(sim, a) for a in ("advance", "y", "state_vector"))
        self._index = {sl.name: ("y", sl.index) for sl in sim.tick.output.slots}
        self._index.update({sl.name: ("x", sl.index) for sl in sim.tick.state.slots
                            if sl.name not in self._index})
        self._selected: list[str] | None = None
        self._plan: tuple | None = None
        self._outputs: Mapping[str, Any] = {} if self._flat else sim.outputs

    @classmethod
    def from_world(cls, world: World, *, dt_us: int = 4000, seed: int = 0, noise: bool = True,
                   **sim_options: Any) -> "SimStepper":
        from manta import Sim
        return cls(Sim(world, dt_us / 1e6, seed=seed, noise=noise, **sim_options))

    def select(self, names: Iterable[str]) -> None:
        names = list(dict.fromkeys(names))
        unknown = [n for n in names if n not in self.signals]
        if unknown:
            raise KeyError(f"SimStepper: no signals {unknown}; known: {list(self.signals)}")
        self._selected = names
        self._plan = None

    def reset(self) -> None:
        self.sim.reset()
        self.n = 0
        if not self._flat:
            self._outputs = self.sim.outputs

    def step(self, inputs: Mapping[str, float]) -> None:
        if self._flat:
            if inputs:
                self.sim.set_inputs(inputs)
            self.sim.advance()
        else:
            self._outputs = self.sim.step(inputs)
        self.n += 1

    def values(self) -> dict[str, list[float]]:
        if not self._flat:
            return self._values_slow()
        if self._plan is None:
            names = self._selected if self._selected is not None else list(self.signals)
            plan = tuple((n, where == "x", idx.start, idx.stop)
                         for n, (where, idx) in ((n, self._index[n]) for n in names
                                                 if n in self._index))
            self._plan = (plan, any(not in_x for _, in_x, _, _ in plan),
                          any(in_x for _, in_x, _, _ in plan))
        plan, some_y, some_x = self._plan
        # one list of each flat vector, then slices: a dozen numpy indexings cost more
        y = self.sim.y.tolist() if some_y else []
        x = self.sim.state_vector.tolist() if some_x else []
        return {n: (x if in_x else y)[a:b] for n, in_x, a, b in plan}

    def _values_slow(self) -> dict[str, list[float]]:
        outputs, state = self._outputs, self.sim.state
        names = self._selected if self._selected is not None else self.signals
        return {n: _floats(outputs[n] if n in outputs else state[n]) for n in names
                if n in outputs or n in state}


def _floats(v: Any) -> list[float]:
    try:
        out = v.tolist()
    except AttributeError:
        return [float(v)]
    return out if isinstance(out, list) else [out]


def _signals(tick: Tick) -> dict[str, Signal]:
    out: dict[str, Signal] = {}
    for role, layout in ((Role.STATE, tick.state), (Role.INPUT, tick.inputs),
                         (Role.OUTPUT, tick.output)):
        for s in layout.slots:
            out[s.name] = Signal(s.name, s.size, role, getattr(s, "rate", None))
    _attach_sigmas(out, tick)
    return out


def _attach_sigmas(signals: dict[str, Signal], tick: Tick) -> None:
    """An output `<p>.<x>` whose noise slot is `<p>.<x>_noise` learns that noise's sigma."""
    for s in getattr(tick.noise, "slots", ()):
        if not s.name.endswith("_noise") or s.sigma is None:
            continue
        base = s.name[: -len("_noise")]
        if base in signals and signals[base].role is Role.OUTPUT:
            old = signals[base]
            signals[base] = Signal(old.name, old.size, old.role, old.rate,
                                   float(max(s.sigma)) if len(s.sigma) else None)
