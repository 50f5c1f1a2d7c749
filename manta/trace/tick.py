"""Tick: the compiled, pure step of a world, and how it is built from a trace.

`tick.step(t, x, u, w, p) -> (x_next, y)` advances one dt; `y` are the outputs at the end of the
step. `tick.outputs(t, x, u, w, p) -> y` evaluates the outputs at a state. The layouts name every
entry of the flat vectors (see docs/interfaces.md).
"""
from __future__ import annotations

import hashlib
from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from ..dynamics.integrators import integrator as get_integrator
from ..dynamics.articulated import check_joint_inertia
from ..dynamics.rigid_body import check_mass_properties
from .layout import Layout, Slot, SlotRole
from ..parts.articulation.joint import ArticulatedJoint
from .tracing import TickSpec, collect, evaluate

if TYPE_CHECKING:
    from ..world import World

_ARGS = ["t", "x", "u", "w", "p"]


class Tick:
    """A compiled world step with its named layouts."""

    def __init__(self, *, world: World, dt: float, integrator: str, step: ca.Function,
                 outputs: ca.Function, state: Layout, inputs: Layout, noise: Layout,
                 params: Layout, output: Layout, dynamics: ca.Function | None = None) -> None:
        self.world, self.dt, self.integrator = world, float(dt), integrator
        # (t, x, u, w, p) -> (xdot, x_discrete_next, y): the function the integrator's stages
        # call (model exchange exports it, fmu/model_exchange.py).
        self.dynamics = dynamics
        self.step, self.outputs = step, outputs
        self.state, self.inputs, self.noise, self.params, self.output = (
            state, inputs, noise, params, output)
        self._graph_hash: tuple[tuple[int, int], str] | None = None
        self._serialized: tuple[int, str] | None = None

    @property
    def sizes(self) -> dict[str, int]:
        return {"x": self.state.size, "u": self.inputs.size, "w": self.noise.size,
                "p": self.params.size, "y": self.output.size}

    def graph_hash(self) -> str:
        """A stable hash of the step graph and layouts (the compiled-library cache key),
        computed once (`step` and `outputs` are never replaced)."""
        key = (id(self.step), id(self.outputs))
        if self._graph_hash is None or self._graph_hash[0] != key:
            h = hashlib.sha256()
            h.update(self.serialized_step().encode())
            h.update(self.outputs.serialize().encode())
            self._graph_hash = (key, h.hexdigest()[:16])
        return self._graph_hash[1]

    def serialized_step(self) -> str:
        """`step.serialize()`, made once (the cache key and a background build both read it)."""
        if self._serialized is None or self._serialized[0] != id(self.step):
            self._serialized = (id(self.step), self.step.serialize())
        return self._serialized[1]

    def __repr__(self) -> str:
        s = self.sizes
        return (f"Tick(dt={self.dt}, {self.integrator}, nx={s['x']}, nu={s['u']}, "
                f"nw={s['w']}, np={s['p']}, ny={s['y']})")


def build(world: World, dt: float, *, integrator: str = "rk4", parameters: Any = ()) -> Tick:
    """Trace every part of a finalized world and compose the step function."""
    dt = float(dt)
    if not np.isfinite(dt) or dt <= 0:
        raise ValueError(f"World.compile: dt must be a positive number of seconds, got {dt!r}")
    step_rule = get_integrator(integrator)
    spec = collect(world, dt, parameters)
    t, x, u, w, p = (ca.SX.sym("t"), ca.SX.sym("x", spec.state.size),
                     ca.SX.sym("u", spec.inputs.size), ca.SX.sym("w", spec.noise.size),
                     ca.SX.sym("p", spec.params.size))
    ev = evaluate(spec, world.fields, t, x, u, w, p)
    output = _output_layout(ev)
    inputs = _with_input_rates(spec.inputs, ev.input_rates)
    xdot = _stack(spec.state, ev.xdot, lambda s: ca.SX.zeros(s.size, 1))
    xdisc = _stack(spec.state, ev.discrete, lambda s: x[s.offset:s.offset + s.size])
    y = ca.vertcat(*ev.outputs.values()) if ev.outputs else ca.SX(0, 1)
    f = ca.Function("f", [t, x, u, w, p], [xdot, xdisc, y])
    x_next = step_rule(lambda tt, xx: tuple(f(tt, xx, u, w, p)[:2]), spec.state, t, x, dt)
    y_next = f(t + dt, x_next, u, w, p)[2]
    # cse: the RK4 stages share subexpressions (rotation matrices, mass terms) worth merging.
    step = ca.Function("step", [t, x, u, w, p], [x_next, y_next], _ARGS, ["x_next", "y"],
                       {"cse": True})
    outs = ca.Function("outputs", [t, x, u, w, p], [y], _ARGS, ["y"], {"cse": True})
    _check_masses(spec, ev, x, p)
    return Tick(world=world, dt=dt, integrator=integrator, step=step, outputs=outs,
                state=spec.state, inputs=inputs, noise=spec.noise, params=spec.params,
                output=output, dynamics=f)


def _stack(layout: Layout, values: dict, missing: Any) -> Any:
    parts = [values[s.name] if s.name in values else missing(s) for s in layout.slots]
    return ca.vertcat(*parts) if parts else ca.SX(0, 1)


def _output_layout(ev: Any) -> Layout:
    slots = []
    for name, sx in ev.outputs.items():
        m = ev.output_meta[name]
        size = sx.numel()
        kind = "R1" if size == 1 else ("R3" if size == 3 else "Rn")
        slots.append(Slot(name, size, kind, unit=m["unit"], description=m["description"],
                          rate=m["rate"], frame=m["frame"], part=m["part"],
                          role=SlotRole.OUTPUT))
    return Layout(slots, what="outputs")


def _with_input_rates(inputs: Layout, rates: dict) -> Layout:
    from dataclasses import replace
    return Layout([replace(s, rate=rates.get(s.name)) for s in inputs.slots], what="inputs")


def _check_masses(spec: TickSpec, ev: Any, x: Any, p: Any) -> None:
    """Promoted mass parameters or joints: check the mass properties at the default values
    (of the parameters, and of the state: an articulated craft's inertia moves with its
    joints)."""
    for craft, mp in ev.mass.items():
        if mp.mass.is_constant() and mp.inertia.is_constant():
            continue  # already checked during the trace
        fn = ca.Function("mp", [x, p], [mp.mass, mp.about_com()])
        m, i_com = fn(spec.state.defaults(), spec.params.defaults())
        check_mass_properties(craft, float(m), np.array(i_com))
    for craft, M in ev.joint_mass_matrix.items():
        joints = [e.part for e in spec.entries
                  if e.craft.name == craft and isinstance(e.part, ArticulatedJoint)]
        M0 = ca.Function("M", [x, p], [M])(spec.state.defaults(), spec.params.defaults())
        check_joint_inertia(craft, joints, np.array(M0))
