"""Shared helpers for the stock-part tests: one-craft worlds and finite-difference probes."""
from __future__ import annotations

from typing import Any, Iterable

import numpy as np

from manta import Craft, World
from manta.parts import Mass

MOI = (0.1, 0.1, 0.1)


def world_with(*fields: Any) -> World:
    w = World()
    for f in fields:
        w.add(f)
    return w


def body(world: World, name: str = "c", *, mass: float = 1.0, parts: Iterable[Any] = (),
         moi: tuple = MOI, **state: Any) -> Craft:
    """A craft with a Mass at its origin (so forces at the origin give a = F / m)."""
    c = world.add(Craft(name, **state))
    c.add(Mass("body", mass=mass, moi=moi))
    for p in parts:
        c.add(p)
    return c


def accelerations(world: World, craft: str = "c", state: dict | None = None
                  ) -> tuple[np.ndarray, np.ndarray]:
    """(linear acceleration in world, angular acceleration in body) of `craft` at `state`:
    the continuous dynamics of the traced world evaluated exactly (no integration step)."""
    import casadi as ca
    from manta.trace.tracing import collect, evaluate
    world.finalize()
    spec = collect(world, 1e-3, ())
    t, x, u, w, p = (ca.SX.sym("t"), ca.SX.sym("x", spec.state.size),
                     ca.SX.sym("u", spec.inputs.size), ca.SX.sym("w", spec.noise.size),
                     ca.SX.sym("p", spec.params.size))
    ev = evaluate(spec, world.fields, t, x, u, w, p)
    f = ca.Function("xdot", [t, x, u, w, p], [ev.xdot[f"{craft}.velocity"],
                                              ev.xdot[f"{craft}.angular_velocity"]])
    x0 = spec.state.pack(state or {})
    a, alpha = f(0.0, x0, spec.inputs.defaults(), np.zeros(spec.noise.size),
                 spec.params.defaults())
    return np.array(a).ravel(), np.array(alpha).ravel()


def quat_about(axis: Iterable[float], angle: float) -> np.ndarray:
    a = np.asarray(list(axis), dtype=float)
    a = a / np.linalg.norm(a)
    return np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * a])


def rotation_matrix(q: np.ndarray) -> np.ndarray:
    from manta.ir import quat_to_matrix
    return quat_to_matrix(np.asarray(q, dtype=float))
