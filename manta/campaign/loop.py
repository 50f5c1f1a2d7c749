"""The closed loop: how a model's `inputs` (or controller) drive a Sim or a BatchSim.

`closed_loop(inputs, sim)` is the one rule, used by `manta run`, `Model.run`, a campaign's
chunks and `replay`: a dict (open loop) or None goes to `sim.run` as it is; a closed-loop
`inputs(t, sim)` (a MODEL.py's controller, `model_file.ControllerInputs`) becomes the
`f(t, outputs)` that `Sim.run` / `BatchSim.run` call, reading the sim it drives.
`run_batch` runs a chunk under it, on the fast path (`ArrayControl`) where the inputs offer
their controller. Before that, `controller_plan` puts a controller that traces into the tick
(`manta.control.traced`): its runs are the Python loop's, without Python between the steps.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Callable, Mapping

import numpy as np

if TYPE_CHECKING:
    from ..stepping.batch import BatchSim
    from ..stepping.sim import Sim


def closed_loop(inputs: Any, sim: "Sim | BatchSim") -> Any:
    """What `sim.run(..., inputs=)` takes for these inputs: a dict or None as they are, a
    closed-loop `inputs(t, sim)` as `f(t, outputs)` calling it with this `sim`."""
    if not callable(inputs):
        return inputs
    return lambda t, outputs: inputs(t, sim)


def model_controller(inputs: Any) -> Callable | None:
    """The `controller(t, outputs, state)` behind a campaign's `inputs`, or None: what a
    MODEL.py's controller (`model_file.ControllerInputs`) offers by its `controller()` method
    (looked up by name: the model loader imports this package, not the other way round)."""
    offer = getattr(inputs, "controller", None)
    return offer() if callable(offer) else None


def controller_plan(inputs: Any, world: Any, dt: float) -> Any:
    """How the controller behind `inputs` runs on `world` (asked before the world's Sim is
    built): a `manta.control.ControllerPlan`, its controller attached to the world where it
    traces (it then runs in the tick: start the sim with `manta.control.start` and run it
    without inputs), else left to the Python loop; None for inputs without a controller."""
    controller = model_controller(inputs)
    if controller is None:
        return None
    from ..control.traced import prepare
    return prepare(world, controller, dt)


def in_tick(plan: Any) -> bool:
    """Whether a `controller_plan` put the controller in the tick."""
    return plan is not None and bool(plan.traced)


def run_batch(sim: "BatchSim", duration: float, inputs: Any, *, record: Any = None,
              every: int = 1) -> Any:
    """`sim` run for `duration` under `inputs` (a campaign's chunk): a MODEL.py's controller on
    the fast path (arrays in and out, checked once), anything else through `closed_loop`."""
    controller = model_controller(inputs)
    if controller is not None:
        return sim.run_arrays(duration, control=ArrayControl(controller, sim), record=record,
                              every=every)
    return sim.run(duration, inputs=closed_loop(inputs, sim), record=record, every=every)


class ArrayControl:
    """A `controller(t, outputs, state) -> dict` driving a BatchSim through its flat arrays
    (`BatchSim.run_arrays`): a campaign's fast input path.

    The controller gets the published outputs and the state as mappings name -> array that
    copy a slot out of `sim.y` / `sim.state_vector` when it is first read in a step, in the
    layout `sim.outputs` / `sim.state` give (C-ordered (n, size), (n,) for a scalar), so it
    computes exactly what it computes on those dicts while only the slots it reads are
    copied. Its commands are written into `sim.u` by column. The first commands, and any
    whose names or shapes differ from those, go through `sim.set_inputs` (unknown names, bad
    shapes and non-finite values are refused there, naming them); later ones only have their
    values checked finite (else the same refusal). So the trajectory is the dict path's, bit
    for bit.
    """

    def __init__(self, controller: Callable, sim: Any) -> None:
        self.controller, self.sim = controller, sim
        self.state = StepSlots(sim.tick.state)
        self.outputs = StepSlots(sim.tick.output)
        self.plan: dict[str, tuple[Any, tuple]] = {}   # name -> (column(s) of u, shapes taken)

    def __call__(self, t: float) -> None:
        sim = self.sim
        commands = self.controller(t, self.outputs.at(sim.y), self.state.at(sim.state_vector))
        if commands and not self._write(commands):
            sim.set_inputs(commands)   # checks everything; raises before writing anything
            self.plan = self._plan(commands)

    def _write(self, commands: Mapping[str, Any]) -> bool:
        """Write commands of the planned names and shapes, all finite, into `sim.u`; False
        (nothing written) for anything else."""
        plan = self.plan
        if commands.keys() != plan.keys():
            return False
        staged = []
        for name, value in commands.items():
            a = value if type(value) is np.ndarray else np.asarray(value)
            cols, shapes = plan[name]
            if a.dtype != np.float64 or a.shape not in shapes:
                return False
            if not math.isfinite(np.add.reduce(a, axis=None)):  # NaN, inf (or an overflow)
                return False
            staged.append((cols, a))
        u = self.sim.u
        for cols, a in staged:
            u[:, cols] = a
        return True

    def _plan(self, commands: Mapping[str, Any]) -> dict[str, tuple[Any, tuple]]:
        """Where each accepted command goes, and the shapes that need no other check."""
        n, lay = self.sim.batch, self.sim.tick.inputs
        plan = {}
        for name in commands:
            s = lay[name]
            shapes = ((), (1,), (n,)) if s.size == 1 else ((s.size,), (n, s.size))
            plan[name] = (s.offset if s.size == 1 else s.index, shapes)
        return plan


class StepSlots(Mapping):
    """One step's slots of an (n, size) block by name, each copied out when first read."""

    def __init__(self, layout: Any) -> None:
        self.cuts = {s.name: s.offset if s.size == 1 else s.index for s in layout.slots}
        self.block = np.zeros((0, layout.size))   # the step's (n, size) block, set by `at`
        self.taken: dict[str, np.ndarray] = {}

    def at(self, block: np.ndarray) -> "StepSlots":
        self.block, self.taken = block, {}
        return self

    def __getitem__(self, name: str) -> np.ndarray:
        v = self.taken.get(name)
        if v is None:
            v = self.taken[name] = self.block[:, self.cuts[name]].copy()
        return v

    def __contains__(self, name: object) -> bool:
        return name in self.cuts   # (Mapping's own would copy the slot to find out)

    def __iter__(self) -> Any:
        return iter(self.cuts)

    def __len__(self) -> int:
        return len(self.cuts)
