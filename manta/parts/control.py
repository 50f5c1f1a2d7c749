"""ControlPart: a controller traced into the tick, the base of `manta.control`'s stock controllers.

A ControlPart sits in a craft's part tree like any part (its Parameters, States and Inputs
become the tick's slots `<craft>.<part>.<name>`: promotable gains, integrator states, a
setpoint the user sets with `sim.set_inputs`), adds no force or mass, and declares one more
hook, `control(ctx)`, traced once when the world compiles. It reads the tick's state slots,
outputs and inputs by name through `ctx` (a `ControlContext`) and returns a `ControlUpdate`:
the commands it writes into other parts' inputs (a rotor's throttle, a surface's deflection)
and its States' next values.

When it runs, in the words of the Python closed loop (`sim.run(inputs=lambda t, outputs: ...)`):
at the start of every step from tick n it reads the state at tick n and the outputs published at
tick n (the previous step's, or those of the reset), and its commands are the inputs that step
applies; its States advance by that step. `manta.trace.closed_loop` composes it with the world's
tick (docs/interfaces.md, "Controllers in the tick").
"""
from __future__ import annotations

from typing import Any, Mapping

import casadi as ca
import numpy as np

from .base import Part
from .hooks import hook

class ControlUpdate:
    """What `ControlPart.control(ctx)` returns: `commands` (input slot name -> value: a casadi
    expression, an IR value or a number, of the input's size) and `new_state` (this part's
    State name -> its value after the step; a State not named holds)."""

    __slots__ = ("commands", "new_state")

    def __init__(self, commands: Mapping[str, Any], new_state: Mapping[str, Any] | None = None
                 ) -> None:
        self.commands = dict(commands)
        self.new_state = dict(new_state) if new_state else {}


class ControlContext:
    """What a ControlPart sees while its `control(ctx)` is traced.

    `t` (s, symbolic), `dt` (s), `craft` (the part's craft name). `state(name)`, `output(name)`
    and `input(name)` return the slot's symbolic value (a casadi SX column; a scalar is 1x1) by
    its full name (`"quad.position"`, `"quad.imu.gyro"`, `"quad.ctl.setpoint"`); a name without
    a dot is taken on the part's own craft (`ctx.state("position")` is `"<craft>.position"`).
    `parameter(name)` reads a promoted parameter. The part's own States, Inputs and promoted
    Parameters are also bound on it (`self.integral`, `self.setpoint`, `self.kp`), as in
    `update(ctx)`.
    """

    def __init__(self, *, t: Any, dt: float, craft: str, part: Part, read: Any) -> None:
        self.t = t
        self.dt = float(dt)
        self.craft = craft
        self.part = part
        self._read = read

    def _full(self, name: str) -> str:
        return name if "." in name else f"{self.craft}.{name}"

    def state(self, name: str) -> ca.SX:
        return self._read("state", self._full(name))

    def output(self, name: str) -> ca.SX:
        return self._read("output", self._full(name))

    def input(self, name: str) -> ca.SX:
        return self._read("input", self._full(name))

    def parameter(self, name: str) -> ca.SX:
        return self._read("parameter", self._full(name))


class ControlPart(Part):
    """Base of a controller in the tick (see the module docstring). Subclasses implement
    `control(ctx)`; `update(ctx)` (no force, no outputs) is the base's."""

    def update(self, ctx: Any) -> Any:
        from ..ir.frames import CraftFrame
        from ..ir.wrench import Wrench
        return Wrench.zero(CraftFrame)

    @hook
    def control(self, ctx: ControlContext) -> ControlUpdate:
        """This step's commands and next States, traced once per compile (see ControlContext).
        Every ControlPart must override it."""
        raise NotImplementedError(f"{type(self).__name__}: must override control(self, ctx)")


def sx(value: Any) -> ca.SX:
    """A casadi SX column from an IR value (Scalar, Vec3: their `.sx`), an SX or DM expression,
    or numbers."""
    inner = getattr(value, "sx", None)
    if inner is not None:
        value = inner
    if isinstance(value, ca.SX):
        return ca.reshape(value, value.numel(), 1)
    if isinstance(value, ca.DM):
        return ca.SX(ca.reshape(value, value.numel(), 1))
    return ca.SX(ca.DM(np.asarray(value, dtype=float).reshape(-1, 1)))
