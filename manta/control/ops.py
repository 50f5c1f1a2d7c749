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

`arctan2`, `arcsin` and `arccos` are manta's own, on both paths: one branch-free sequence of
`+ - * /`, `sqrt`, `copysign` and selects (Cephes' rational atan on [0, 1], the octants by
selects), within 2 ulp of libm's (tests/manta/control/test_ops.py measures it). So a
controller's angles cost no libm call in the tick: the batch kernel keeps its loop over copies
one SIMD loop (a libm call is scalar and splits it), and every path (numpy, the casadi VM, the
one-copy C runtime, the batch kernel, the FMU) computes the same operations in the same order:
the same bits. (`sin`, `cos`, `tanh` stay numpy's and casadi's.)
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


# Cephes' atan (S. L. Moshier): atan(r) = r + r z P(z) / Q(z), z = r^2, on |r| <= 0.66, with
# (r - 1) / (r + 1) + pi/4 above; MOREBITS is the part of pi/2 (and pi/4) a double drops.
_ATAN_P = (-8.750608600031904122785e-01, -1.615753718733365076637e+01,
           -7.500855792314704667340e+01, -1.228866684490136173410e+02,
           -6.485021904942025371773e+01)
_ATAN_Q = (2.485846490142306297962e+01, 1.650270098316988542046e+02,
           4.328810604912902668951e+02, 4.853903996359136964868e+02,
           1.945506571482613964425e+02)
_MOREBITS = 6.123233995736765886130e-17
_PI_2, _PI_4, _PI = 1.5707963267948966, 0.7853981633974483, 3.141592653589793


def _atan2(y: Any, x: Any, sym: bool) -> Any:
    """atan2 in `+ - * /`, selects and copysign: the same operations on numbers and symbols.
    Signed zeros as C's (atan2(+-0, -0) = +-pi); a NaN argument gives NaN; infinities are
    not special-cased (atan2(inf, inf) is NaN, not pi/4)."""
    if sym:
        sel, fmax, fmin, fabs, sign = ca.if_else, ca.fmax, ca.fmin, ca.fabs, ca.copysign
    else:
        sel, fmax, fmin, fabs, sign = np.where, np.fmax, np.fmin, np.abs, np.copysign
    a, b = fabs(y), fabs(x)
    big, small = fmax(a, b), fmin(a, b)
    r = small / sel(big == 0.0, 1.0, big)             # in [0, 1]; 0 where both are 0
    upper = r > 0.66
    v = sel(upper, (r - 1.0) / (r + 1.0), r)          # |v| <= 0.66
    z = v * v
    p = _ATAN_P[0]
    for c in _ATAN_P[1:]:
        p = p * z + c
    q = z + _ATAN_Q[0]
    for c in _ATAN_Q[1:]:
        q = q * z + c
    t = v * (z * p / q) + v
    t = sel(upper, (t + 0.5 * _MOREBITS) + _PI_4, t)  # atan(r), r in [0, 1]
    # the octants: pi/2 - t where |y| > |x|, pi - t where x < 0 (or -0), pi/2 + t for both
    steep, left = a > b, sign(1.0, x) < 0.0
    base = sel(steep, _PI_2, sel(left, _PI, 0.0))
    low = sel(steep, _MOREBITS, sel(left, 2.0 * _MOREBITS, 0.0))
    t = base + (sel(steep != left, -t, t) + low)
    nan = a + b                                       # NaN where y or x is (fmax skips NaN)
    return sel(nan == nan, sign(t, y), nan)


def arctan2(y: Any, x: Any) -> Any:
    """atan2(y, x), manta's branch-free one (see the module docstring)."""
    sym = is_symbolic(y, x)
    if sym:
        return _atan2(y, x, True)
    with np.errstate(invalid="ignore"):
        out = _atan2(np.asarray(y, dtype=float), np.asarray(x, dtype=float), False)
    return out[()] if out.ndim == 0 else out   # a number for numbers, as np.arctan2


def _cosine_side(a: Any) -> Any:
    """sqrt(1 - a^2), as (1 - a)(1 + a): exact differences near |a| = 1."""
    c = (1.0 - a) * (1.0 + a)
    return ca.sqrt(c) if is_symbolic(c) else np.sqrt(c)


def arcsin(a: Any) -> Any:
    """asin(a) = atan2(a, sqrt(1 - a^2)) (NaN outside [-1, 1])."""
    with np.errstate(invalid="ignore"):
        return arctan2(a, _cosine_side(a))


def arccos(a: Any) -> Any:
    """acos(a) = atan2(sqrt(1 - a^2), a) (NaN outside [-1, 1])."""
    with np.errstate(invalid="ignore"):
        return arctan2(_cosine_side(a), a)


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
