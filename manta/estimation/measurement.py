"""Measurement models for the EKF: a named Output of the tick, or a user function traced like a
part; and the measurement-noise covariance R from the sensor's Noise declaration."""
from __future__ import annotations

from typing import TYPE_CHECKING, Any, Callable

import casadi as ca
import numpy as np

from ..trace.layout import Layout
from .blocks import block_matrix, square

if TYPE_CHECKING:
    from ..trace.tick import Tick
    from ..world import World


def output_expr(tick: Tick, name: str, s: dict[str, Any]) -> Any:
    """The symbolic Output `name` at (t, x, u, w=0, p): the tick's own measurement model."""
    y = tick.outputs(s["t"], s["x"], s["u"], ca.DM.zeros(tick.noise.size), s["p"])
    slot = tick.output[name]
    return y[slot.offset:slot.offset + slot.size]


def traced_expr(tick: Tick, h: Callable, s: dict[str, Any]) -> Any:
    """Trace `h(view)`: `view[name]` is the casadi node of a state, input or promoted parameter
    slot (and `view["t"]` the time). The result may be a casadi node, a Scalar/Vec3 or a list."""
    view: dict[str, Any] = {"t": s["t"]}
    for layout, vec in ((tick.state, s["x"]), (tick.inputs, s["u"]), (tick.params, s["p"])):
        for sl in layout.slots:
            view[sl.name] = vec[sl.offset:sl.offset + sl.size]
    try:
        y = h(view)
    except Exception as e:  # the user's function: say which call failed and why
        raise type(e)(f"EKF.update: tracing the measurement function {function_name(h)} "
                      f"failed: {e}. It is called with a dict of casadi nodes keyed by slot "
                      f"name (states, inputs, parameters and 't').") from e
    y = getattr(y, "sx", y)
    if isinstance(y, (list, tuple)):
        y = ca.vertcat(*[getattr(v, "sx", v) for v in y])
    y = ca.SX(y) if not isinstance(y, ca.SX) else y
    if y.numel() == 0 or not ca.depends_on(y, s["x"]):
        raise ValueError(f"EKF.update: the measurement function {function_name(h)} does not "
                         f"depend on the state; it must return an expression of the state slots "
                         f"it is given (e.g. lambda s: s['quad.position'][2]).")
    return ca.reshape(y, y.numel(), 1)


def function_name(h: Any) -> str:
    """How messages (and an update kernel's name) call a measurement function `h`: its
    qualified name, else its repr."""
    return getattr(h, "__qualname__", None) or repr(h)


def noise_R(world: World, tick: Tick, name: str, *, who: str = "EKF.update",
            remedy: str = "pass R=... to update()") -> np.ndarray:
    """R of Output `<craft>.<part>.<out>` from the part's Noise `<out>_noise` (sigma^2 I).

    A missing declaration or a zero sigma is a ValueError naming the part and the remedy."""
    slot = tick.output[name]
    craft_name, _, rest = name.partition(".")
    part_name, _, out = rest.rpartition(".")
    part = world.craft(craft_name).part(part_name)
    noise = f"{out}_noise"
    if noise not in part.noise_declarations():
        raise ValueError(f"{who}({name!r}): {part.who} declares no Noise {noise!r} for its "
                         f"output {out!r}, so there is no {slot.size}x{slot.size} R to take; "
                         f"{remedy}.")
    R = np.atleast_2d(np.asarray(part.noise_R(noise), dtype=float))
    if R.shape == (1, 1) and slot.size > 1:
        R = float(R[0, 0]) * np.eye(slot.size)
    if not np.any(R):
        raise ValueError(f"{who}({name!r}): {part.who} has {noise}_sigma = 0 (a noise-free "
                         f"sensor), so R would be singular. Give the sensor a sigma "
                         f"({part.name}: {noise}_sigma=...) or {remedy}.")
    return R


def check_R(R: Any, m: int, *, who: str) -> np.ndarray:
    """R as an (m, m) symmetric positive-definite array, else a ValueError saying why."""
    arr = square(R, m, who=who, what="R (the measurement covariance)")
    if not np.allclose(arr, arr.T, rtol=1e-9, atol=1e-300):
        raise ValueError(f"{who}: R must be symmetric, got {arr}.")
    try:
        np.linalg.cholesky(arr)
    except np.linalg.LinAlgError:
        eig = np.linalg.eigvalsh(arr)
        raise ValueError(f"{who}: R is singular or not positive definite (eigenvalues "
                         f"{eig}); every measurement needs noise: give each component a "
                         f"positive variance.") from None
    return arr


def check_z(z: Any, m: int, *, who: str) -> np.ndarray:
    """z as m floats (finiteness is checked by the update itself: a non-finite z makes NIS
    non-finite)."""
    if type(z) is np.ndarray and z.shape == (m,):
        return z
    arr = np.asarray(z, dtype=float).reshape(-1) if np.size(z) else np.zeros(0)
    if arr.size != m or np.ndim(z) > 1 and np.shape(z) not in ((m,), (m, 1), (1, m)):
        raise ValueError(f"{who}: the measurement takes {m} number(s), got shape "
                         f"{np.shape(z)} ({z!r}).")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{who}: the measurement must be finite, got {arr}.")
    return arr


def tangent_covariance(layout: Layout, P0: Any) -> np.ndarray:
    """An initial tangent-space covariance from None (identity), a scalar, n variances, an
    (n, n) matrix, or a dict {slot name: variance | variances | block} (others: 1)."""
    if P0 is None:
        return np.eye(layout.size)
    return _check_P0(block_matrix(P0, layout, fill=1.0, who="EKF", what="P0"), layout)


def _check_P0(P: np.ndarray, layout: Layout) -> np.ndarray:
    if not np.all(np.isfinite(P)) or not np.allclose(P, P.T):
        raise ValueError("EKF: P0 must be a finite symmetric matrix.")
    if np.min(np.linalg.eigvalsh(P)) < 0:
        raise ValueError("EKF: P0 must be positive semi-definite.")
    return np.array(P, dtype=float)
