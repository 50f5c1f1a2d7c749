"""Array operations that run on numbers and trace on symbols: a controller written with them is
one function for both paths.

On numpy values (a campaign chunk's `(n, 3)` arrays, one Sim's `(3,)` vectors, floats) each
operation is numpy's; on casadi symbols (the values a controller sees while it is traced into
the tick, `manta.control.traced`) it is casadi's. The arithmetic operators (`+ - * /`) already
work on both. `component(v, i)` is `v[..., i]`: the i-th component of a vector, with or
without a leading batch axis.

    from manta.control import ops
    def controller(t, outputs, state):
        z = ops.component(state["quad.position"], 2)
        u = ops.sqrt(ops.clip(0.3 + 0.2 * (2.0 - z), 0.0, 1.0))
        return {"quad.m1.throttle": u}

Elementwise on each path, so a run's commands do not depend on how many runs share a call.
"""
from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

__all__ = ["is_symbolic", "component", "minimum", "maximum", "clip", "sqrt", "arctan2",
           "arcsin", "arccos", "sin", "cos", "tanh", "abs", "where", "hypot"]


def is_symbolic(*values: Any) -> bool:
    """Whether any value is a casadi symbol or expression (SX, MX)."""
    return any(isinstance(v, (ca.SX, ca.MX)) for v in values)


def component(v: Any, i: int) -> Any:
    """`v[..., i]`: the i-th component (a symbol's i-th entry)."""
    return v[i] if is_symbolic(v) else v[..., i]


def minimum(a: Any, b: Any) -> Any:
    return ca.fmin(a, b) if is_symbolic(a, b) else np.minimum(a, b)


def maximum(a: Any, b: Any) -> Any:
    return ca.fmax(a, b) if is_symbolic(a, b) else np.maximum(a, b)


def clip(a: Any, lo: Any, hi: Any) -> Any:
    """`min(max(a, lo), hi)`, in that order on both paths."""
    return minimum(maximum(a, lo), hi)


def sqrt(a: Any) -> Any:
    return ca.sqrt(a) if is_symbolic(a) else np.sqrt(a)


def arctan2(y: Any, x: Any) -> Any:
    return ca.atan2(y, x) if is_symbolic(y, x) else np.arctan2(y, x)


def arcsin(a: Any) -> Any:
    return ca.asin(a) if is_symbolic(a) else np.arcsin(a)


def arccos(a: Any) -> Any:
    return ca.acos(a) if is_symbolic(a) else np.arccos(a)


def sin(a: Any) -> Any:
    return ca.sin(a) if is_symbolic(a) else np.sin(a)


def cos(a: Any) -> Any:
    return ca.cos(a) if is_symbolic(a) else np.cos(a)


def tanh(a: Any) -> Any:
    return ca.tanh(a) if is_symbolic(a) else np.tanh(a)


def abs(a: Any) -> Any:  # noqa: A001 - numpy's name
    return ca.fabs(a) if is_symbolic(a) else np.abs(a)


def hypot(a: Any, b: Any) -> Any:
    s = a * a + b * b    # not np.hypot: the same rounding on both paths
    return ca.sqrt(s) if is_symbolic(s) else np.sqrt(s)


def where(condition: Any, a: Any, b: Any) -> Any:
    """`a` where `condition` holds, else `b` (`np.where` / `casadi.if_else`)."""
    if is_symbolic(condition, a, b):
        return ca.if_else(condition, a, b)
    return np.where(condition, a, b)
