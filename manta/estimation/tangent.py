"""Tangent-space calculus over a tick's layouts: charts, and exact Jacobians by casadi AD.

The error state of a layout lives on its tangent space (an SO3 slot has a 3-dim tangent).
`chart(layout, x, d)` is a retraction `x [+] d` whose first derivative at d = 0 equals the
manifold's boxplus (right perturbation `q * exp(d)`), but written so that casadi's AD is finite
at d = 0 (the exact exponential has a removable 0/0 there). `minus(layout, a, b)` is the
manifolds' boxminus. The Jacobians these give at d = 0 are exact, never finite differences.
Numerical updates of a mean use `boxplus` (the exact exponential, numpy).
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any

import casadi as ca
import numpy as np

from ..ir.values import quat_mul
from ..trace.layout import Layout, Slot

if TYPE_CHECKING:
    from ..trace.tick import Tick


def tangent_layout(layout: Layout, *, what: str = "tangent") -> Layout:
    """A Layout naming the blocks of the tangent space of `layout` (SO3 slots: 3 entries)."""
    return Layout([Slot(s.name, s.tangent_size, s.kind, unit=s.unit, description=s.description,
                        frame=s.frame, part=s.part, role=s.role) for s in layout.slots], what=what)


def chart(layout: Layout, x: Any, d: Any) -> Any:
    """Symbolic `x [+] d` (first-order exact retraction; see the module docstring)."""
    parts, off = [], 0
    for s in layout.slots:
        xs = x[s.offset:s.offset + s.size]
        ds = d[off:off + s.tangent_size]
        off += s.tangent_size
        if s.manifold.is_rotation:
            q = quat_mul(xs, ca.vertcat(1, ds / 2))
            parts.append(q / ca.sqrt(ca.dot(q, q)))
        else:
            parts.append(xs + ds)
    return ca.vertcat(*parts) if parts else x


def minus(layout: Layout, a: Any, b: Any) -> Any:
    """Symbolic `a [-] b` per slot (the manifolds' boxminus)."""
    parts = []
    for s in layout.slots:
        sa, sb = a[s.offset:s.offset + s.size], b[s.offset:s.offset + s.size]
        parts.append(s.manifold.boxminus(sa, sb) if s.manifold.is_rotation else sa - sb)
    return ca.vertcat(*parts) if parts else ca.SX(0, 1)


def boxplus(layout: Layout, x: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Numeric `x [+] d` with the exact exponential (SO3: `q * exp(d)`)."""
    out = np.array(x, dtype=float, copy=True)
    off = 0
    for s in layout.slots:
        ds = d[off:off + s.tangent_size]
        off += s.tangent_size
        if s.manifold.is_rotation:
            out[s.index] = s.manifold.normalize(s.manifold.boxplus(out[s.index], ds))
        else:
            out[s.index] = out[s.index] + ds
    return out


def boxminus(layout: Layout, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Numeric `a [-] b` on the tangent space of `layout`."""
    out = np.zeros(layout.tangent_size)
    off = 0
    for s in layout.slots:
        k = s.tangent_size
        if s.manifold.is_rotation:
            out[off:off + k] = s.manifold.boxminus(a[s.index], b[s.index])
        else:
            out[off:off + k] = a[s.index] - b[s.index]
        off += k
    return out


def symbols(tick: Tick) -> dict[str, Any]:
    """Fresh casadi symbols for the tick's arguments: t, x, u, w, p and the tangent dx."""
    return {"t": ca.SX.sym("t"), "x": ca.SX.sym("x", tick.state.size),
            "u": ca.SX.sym("u", tick.inputs.size), "w": ca.SX.sym("w", tick.noise.size),
            "p": ca.SX.sym("p", tick.params.size),
            "dx": ca.SX.sym("dx", tick.state.tangent_size)}


def step_jacobians(tick: Tick, s: dict[str, Any]) -> tuple[Any, Any, Any, Any, Any]:
    """(x_next, A, B, G, Dp) at (t, x, u, w=0, p): the tangent-space Jacobians of one tick,
    A = d(x_next [-] f)/d dx, B = d/du, G = d/dw, Dp = d/dp, exact, evaluated at dx = 0, w = 0."""
    t, x, u, w, p, dx = (s[k] for k in ("t", "x", "u", "w", "p", "dx"))
    du, dp = ca.SX.sym("du", u.shape[0]), ca.SX.sym("dp", p.shape[0])
    ref = ca.SX.sym("ref", x.shape[0])
    f0 = tick.step(t, x, u, ca.DM.zeros(w.shape[0]), p)[0]
    fd = tick.step(t, chart(tick.state, x, dx), u + du, w, p + dp)[0]
    err = minus(tick.state, fd, ref)
    jac = [ca.jacobian(err, v) for v in (dx, du, w, dp)]
    zeros = [ca.DM.zeros(v.shape) for v in (dx, du, w, dp)]
    jac = ca.substitute(jac, [dx, du, w, dp], zeros)
    jac = ca.substitute(jac, [ref], [f0])
    return (f0, *jac)


def output_jacobian(tick: Tick, s: dict[str, Any], y: Any) -> Any:
    """d y(x [+] dx)/d dx at dx = 0, for `y` an expression of s['x'] (and t, u, p)."""
    x, dx = s["x"], s["dx"]
    yd = ca.substitute([y], [x], [chart(tick.state, x, dx)])[0]
    H = ca.jacobian(yd, dx)
    return ca.substitute([H], [dx], [ca.DM.zeros(dx.shape)])[0]
