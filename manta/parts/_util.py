"""Small validation helpers shared by the stock parts."""
from __future__ import annotations

import math
from typing import Any


def unit_axis(v: Any, *, who: str, what: str) -> tuple[float, float, float]:
    """`v` normalised to a unit 3-vector; a zero or malformed axis is a ValueError."""
    try:
        t = tuple(float(x) for x in v)
    except (TypeError, ValueError):
        t = ()
    if len(t) != 3 or not all(math.isfinite(x) for x in t):
        raise ValueError(f"{who}: {what} must be a 3-vector, got {v!r}. Pass {what}=(x, y, z).")
    n = math.sqrt(sum(x * x for x in t))
    if n < 1e-12:
        raise ValueError(f"{who}: {what} must be non-zero, got {v!r}.")
    return (t[0] / n, t[1] / n, t[2] / n)


def vec3_param(v: Any, *, who: str, what: str, nonnegative: bool = False
               ) -> tuple[float, float, float]:
    """A finite 3-tuple from a config value (promoted IR values pass through untouched)."""
    if hasattr(v, "sx"):
        return v
    try:
        t = tuple(float(x) for x in v)
    except (TypeError, ValueError):
        t = ()
    if len(t) != 3 or not all(math.isfinite(x) for x in t) or (
            nonnegative and any(x < 0 for x in t)):
        need = "three non-negative numbers" if nonnegative else "a finite 3-vector"
        raise ValueError(f"{who}: {what} must be {need}, got {v!r}. Pass {what}=(x, y, z).")
    return t


def positive(v: Any, *, who: str, what: str, allow_zero: bool = True) -> float:
    try:
        x = float(v)
    except (TypeError, ValueError):
        x = float("nan")
    if not math.isfinite(x) or x < 0 or (x == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{who}: {what} must be a finite number {bound}, got {v!r}")
    return x
