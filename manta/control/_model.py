"""Shared plumbing of trim and LQR: the tick to linearise, its tangent-space Jacobians, weights
and operating points from dicts."""
from __future__ import annotations

from typing import TYPE_CHECKING, Any, Mapping

import casadi as ca
import numpy as np

from ..estimation import tangent as tg
from ..estimation.blocks import block_matrix
from ..trace.layout import Layout

if TYPE_CHECKING:
    from ..stepping.sim import Sim
    from ..trace.tick import Tick
    from ..world import World


def tick_of(world: World | Sim | Tick, dt: float | None, *, who: str) -> Tick:
    """A Tick from a World (compiled at `dt`), a Sim (its tick) or a Tick."""
    from ..stepping.sim import Sim
    from ..trace.tick import Tick
    from ..world import World
    if isinstance(world, Tick):
        return world
    if isinstance(world, Sim):
        return world.tick
    if not isinstance(world, World):
        raise TypeError(f"{who}: expected a World, a Sim or a Tick, got {world!r}")
    return world.compile(0.01 if dt is None else dt)


def jacobian_function(tick: Tick) -> ca.Function:
    """jac(t, x, u, p) -> (x_next, A, B): the step and its tangent-space Jacobians."""
    s = tg.symbols(tick)
    f0, A, B, _, _ = tg.step_jacobians(tick, s)
    return ca.Function("ctl_jac", [s["t"], s["x"], s["u"], s["p"]],
                       [ca.densify(v) for v in (f0, A, B)],
                       ["t", "x", "u", "p"], ["x_next", "A", "B"], {"cse": True})


def linearize(tick: Tick, x0: np.ndarray, u0: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                                    np.ndarray]:
    """(x_next, A, B) at (x0, u0), t = 0, default parameters."""
    f, A, B = jacobian_function(tick)(0.0, x0, u0, tick.params.defaults())
    return np.array(f).reshape(-1), np.array(A), np.array(B)


def weights(W: Any, layout: Layout, *, who: str, what: str) -> np.ndarray:
    """A weight matrix from a scalar, a vector (diagonal), a matrix, or a dict {slot name:
    weight | weights | block} on `layout` (blocks not named weigh 0)."""
    return block_matrix(W, layout, fill=0.0, who=who, what=what)


def pack(tick: Tick, layout: Layout, values: Mapping[str, Any], who: str, what: str
         ) -> np.ndarray:
    """A vector over `layout` from a dict; names of the tick's other layouts are skipped (so
    `world.initial_state()`, which holds both states and inputs, may be passed as either)."""
    v = layout.defaults()
    others = set(tick.state.names) | set(tick.inputs.names) | set(tick.params.names)
    for k, val in (values or {}).items():
        if k in layout:
            layout.write(v, k, val)
        elif k not in others:
            raise KeyError(f"{who}: {what} names {k!r}: {layout.describe_unknown(k)}")
    for s in layout.slots:
        if s.manifold.is_rotation:
            v[s.index] /= np.linalg.norm(v[s.index])
    return v
