"""Square matrices from the forms users write them in: a scalar (times I), a vector (the
diagonal), a matrix, or a dict of blocks by slot name. Shared by P0, R, and LQR's Q and R."""
from __future__ import annotations

from typing import Any

import numpy as np

from ..trace.layout import Layout


def square(value: Any, k: int, *, who: str, what: str) -> np.ndarray:
    """A (k, k) float array from a scalar, k diagonal entries or a (k, k) matrix."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = float(arr) * np.eye(k)
    elif arr.ndim == 1 and arr.size == k:
        arr = np.diag(arr)
    if arr.shape != (k, k):
        raise ValueError(f"{who}: {what} must be a number, {k} diagonal entries or a {k}x{k} "
                         f"matrix, got shape {np.shape(value)}.")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{who}: {what} must be finite, got {arr}.")
    return arr


def block_matrix(value: Any, layout: Layout, *, fill: float, who: str, what: str
                 ) -> np.ndarray:
    """A (n, n) matrix over `layout` from `square`'s forms or a dict {slot name: block};
    blocks not named are `fill` * I. The result is checked symmetric."""
    n = layout.size
    if isinstance(value, dict):
        M = fill * np.eye(n)
        for name, v in value.items():
            if name not in layout:
                raise KeyError(f"{who}: {what} names {name!r}, which is not one of "
                               f"{list(layout.names)}")
            s = layout[name]
            M[s.index, s.index] = square(v, s.size, who=who, what=f"{what}[{name!r}]")
    else:
        M = square(value, n, who=who, what=f"{what} (blocks {list(layout.names)})")
    if not np.allclose(M, M.T, rtol=1e-9, atol=1e-300):
        raise ValueError(f"{who}: {what} must be symmetric.")
    return M
