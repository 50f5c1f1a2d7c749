"""Integrators over the tick's state vector: RK4 (default) and semi-implicit Euler.

Continuous slots (the rigid body, joint coordinates and rates) are integrated; discrete slots (part
States, random-walk biases) take the value `PartUpdate.new_state` computed once per tick at the
start-of-tick state. Quaternions are renormalised after every step.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any, Callable

import casadi as ca

from ..trace.layout import Layout, SlotRole

if TYPE_CHECKING:
    from ..trace.layout import Slot


def _on_manifold(slot: Slot, v: Any) -> Any:
    """A slot's next value kept on its manifold: rotation slots (rigid or part-owned) unit-norm."""
    return slot.manifold.normalize(v) if slot.manifold.is_rotation else v


def _assemble(state: Layout, x: Any, cont: Any, disc: Any) -> Any:
    parts = []
    for s in state.slots:
        src = cont if SlotRole(s.role).is_continuous else disc
        parts.append(_on_manifold(s, src[s.offset:s.offset + s.size]))
    return ca.vertcat(*parts) if parts else x


def rk4(f: Callable, state: Layout, t: Any, x: Any, dt: float) -> Any:
    """Classical RK4; `f(t, x) -> (xdot, x_discrete_next)`. Parts are re-traced per stage."""
    k1, disc = f(t, x)
    k2, _ = f(t + dt / 2, x + dt / 2 * k1)
    k3, _ = f(t + dt / 2, x + dt / 2 * k2)
    k4, _ = f(t + dt, x + dt * k3)
    return _assemble(state, x, x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4), disc)


def semi_implicit_euler(f: Callable, state: Layout, t: Any, x: Any, dt: float) -> Any:
    """Velocities first, then every slot that declares a velocity (`Slot.velocity`: positions,
    attitudes, joint coordinates) with the new velocity, by its manifold's boxplus."""
    k, disc = f(t, x)
    new = {}
    for s in state.slots:
        if SlotRole(s.role).is_velocity:
            new[s.name] = x[s.offset:s.offset + s.size] + dt * k[s.offset:s.offset + s.size]
    parts = []
    for s in state.slots:
        xs = x[s.offset:s.offset + s.size]
        if s.velocity is not None and SlotRole(s.role).is_continuous:
            moved = s.manifold.boxplus(xs, dt * new[s.velocity])
            parts.append(_on_manifold(s, moved))
        elif s.name in new:
            parts.append(new[s.name])
        elif SlotRole(s.role).is_continuous:
            parts.append(xs + dt * k[s.offset:s.offset + s.size])
        else:
            parts.append(_on_manifold(s, disc[s.offset:s.offset + s.size]))
    return ca.vertcat(*parts) if parts else x


INTEGRATORS: dict[str, Callable] = {"rk4": rk4, "euler": semi_implicit_euler}


def integrator(name: str) -> Callable:
    try:
        return INTEGRATORS[name]
    except KeyError:
        raise ValueError(f"unknown integrator {name!r}; choose one of {sorted(INTEGRATORS)}") from None
