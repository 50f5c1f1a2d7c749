"""Manifolds of state, parameter and noise slots: R1, R3 and SO3 (unit quaternions).

Each manifold knows its ambient and tangent dimension and its boxplus/boxminus. The operations
accept casadi nodes (inside the traced graph) and numpy arrays (the EKF's numerics) alike.
SO3 uses the right perturbation: `boxplus(q, d) = q * exp(d)`, with `d` in the from-frame
(body rates' frame), and `boxminus(a, b) = log(b^-1 * a)`.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import casadi as ca
import numpy as np

from .frames import Frame, frame_name
from .values import quat_mul

_SMALL = 1e-8


class Manifold:
    """Base of the manifolds. `kind` keys every backend registry.

    A layout slot's `kind` is one of these objects; code asks it (`is_rotation`,
    `tangent_dim`, `boxplus`) instead of comparing strings. For code written against the
    string kinds, a manifold compares equal to its kind string and hashes like it
    (`slot.kind == "SO3"`, `{"SO3": ...}.get(slot.kind)` keep working); `str()` is the kind.
    """

    kind: str = ""
    ambient_dim: int = 0
    tangent_dim: int = 0
    #: unit quaternions: kept unit-norm by the step and normalised at reset
    is_rotation: bool = False

    def __eq__(self, other: object) -> bool:
        if isinstance(other, str):
            return self.kind == other
        if isinstance(other, Manifold):
            return type(self) is type(other) and vars(self) == vars(other)
        return NotImplemented

    def __hash__(self) -> int:
        return hash(self.kind)

    def __str__(self) -> str:
        return self.kind

    def boxplus(self, x: Any, d: Any) -> Any:
        return x + d

    def boxminus(self, a: Any, b: Any) -> Any:
        return a - b

    def normalize(self, x: Any) -> Any:
        return x

    def zero(self) -> np.ndarray:
        return np.zeros(self.ambient_dim)


@dataclass(frozen=True, eq=False)
class R1Manifold(Manifold):
    kind = "R1"
    ambient_dim = 1
    tangent_dim = 1

    def __repr__(self) -> str:
        return "R1"


@dataclass(frozen=True, eq=False)
class R3Manifold(Manifold):
    frame: type[Frame] | None = None
    kind = "R3"
    ambient_dim = 3
    tangent_dim = 3

    def __repr__(self) -> str:
        return f"R3({frame_name(self.frame)})"


def _is_sym(x: Any) -> bool:
    return isinstance(x, (ca.SX, ca.MX, ca.DM))


def _so3_exp(d: Any) -> Any:
    """Unit quaternion of the rotation vector d (rad)."""
    if _is_sym(d):
        half = d / 2
        n2 = ca.dot(half, half)
        n = ca.sqrt(n2)
        small = n2 < _SMALL ** 2
        # Both branches guarded: d cos(sqrt(n2)) is 0/0 at n2 = 0 (the hover/trim point).
        sinc = ca.if_else(small, 1 - n2 / 6, ca.sin(n) / n)
        cos = ca.if_else(small, 1 - n2 / 2, ca.cos(n))
        return ca.vertcat(cos, sinc * half)
    half = np.asarray(d, dtype=float).reshape(3) / 2
    n = float(np.linalg.norm(half))
    sinc = 1 - n * n / 6 if n < _SMALL else np.sin(n) / n
    return np.concatenate([[np.cos(n)], sinc * half])


def _so3_log(q: Any) -> Any:
    """Rotation vector of a unit quaternion (shortest: w is made non-negative first)."""
    if _is_sym(q):
        s = ca.if_else(q[0] < 0, -1, 1)
        w, v = s * q[0], s * q[1:4]
        n = ca.sqrt(ca.dot(v, v))
        scale = ca.if_else(n < _SMALL, 2 / w, 2 * ca.atan2(n, w) / n)
        return scale * v
    q = np.asarray(q, dtype=float).reshape(4)
    if q[0] < 0:
        q = -q
    w, v = q[0], q[1:]
    n = float(np.linalg.norm(v))
    scale = 2.0 / w if n < _SMALL else 2 * np.arctan2(n, w) / n
    return scale * v


def _conj(q: Any) -> Any:
    if _is_sym(q):
        return ca.vertcat(q[0], -q[1], -q[2], -q[3])
    q = np.asarray(q, dtype=float).reshape(4)
    return np.array([q[0], -q[1], -q[2], -q[3]])


@dataclass(frozen=True, eq=False)
class SO3Manifold(Manifold):
    """Rotations from `from_frame` to `to_frame`, stored as unit quaternions (w, x, y, z)."""

    from_frame: type[Frame] | None = None
    to_frame: type[Frame] | None = None
    kind = "SO3"
    ambient_dim = 4
    tangent_dim = 3
    is_rotation = True

    def boxplus(self, q: Any, d: Any) -> Any:
        out = quat_mul(q, _so3_exp(d))
        return out if _is_sym(out) else np.asarray(out, dtype=float)

    def boxminus(self, a: Any, b: Any) -> Any:
        return _so3_log(quat_mul(_conj(b), a))

    def normalize(self, q: Any) -> Any:
        if _is_sym(q):
            return q / ca.sqrt(ca.dot(q, q))
        q = np.asarray(q, dtype=float)
        return q / np.linalg.norm(q)

    def zero(self) -> np.ndarray:
        return np.array([1.0, 0.0, 0.0, 0.0])

    def __repr__(self) -> str:
        return f"SO3({frame_name(self.from_frame)}->{frame_name(self.to_frame)})"


#: Shortcut strings accepted by State, Parameter and Noise declarations.
_SHORTCUTS: dict[str, Callable[..., Manifold]] = {
    "R1": lambda frame=None: R1Manifold(),
    "R3": lambda frame=None: R3Manifold(frame=frame),
}


def manifold_from_shortcut(m: Any, *, frame: type[Frame] | None = None) -> Manifold:
    """A Manifold from a shortcut ('R1', 'R3' with `frame`) or a Manifold instance."""
    if isinstance(m, Manifold):
        return m
    try:
        return _SHORTCUTS[m](frame=frame)
    except (KeyError, TypeError):
        raise ValueError(
            f"unknown manifold shortcut {m!r}; known shortcuts: {sorted(_SHORTCUTS)}. For "
            f"SO(3) pass SO3Manifold(from_frame=..., to_frame=...).") from None


#: Manifold by layout kind (the registry the EKF and LQR use for tangent-space numerics).
BY_KIND: dict[str, Manifold] = {
    "R1": R1Manifold(), "R3": R3Manifold(), "SO3": SO3Manifold(),
}


def for_kind(kind: str | Manifold, size: int) -> Manifold:
    """The manifold to use for a layout slot of `kind` (Rn for anything unregistered)."""
    if isinstance(kind, Manifold):
        return kind
    if kind in BY_KIND:
        return BY_KIND[kind]
    return RnManifold(size)


def manifold_for(kind: str | Manifold | None, size: int) -> Manifold:
    """A layout slot's manifold from a declaration's manifold or kind string: R1, R3 and SO3
    as declared (frames kept), anything else (or a mismatched size) Rn of `size`."""
    if isinstance(kind, Manifold):
        if kind.kind in BY_KIND and kind.ambient_dim == size:
            return kind
        return R1Manifold() if size == 1 else RnManifold(size)
    if kind in BY_KIND and BY_KIND[kind].ambient_dim == size:
        return BY_KIND[kind]
    return R1Manifold() if size == 1 and not kind else RnManifold(size)


@dataclass(frozen=True, eq=False)
class RnManifold(Manifold):
    """Euclidean space of any dimension `n` (inputs, outputs, part states of other sizes)."""

    n: int = 1
    kind = "Rn"

    @property
    def ambient_dim(self) -> int:  # type: ignore[override]
        return self.n

    @property
    def tangent_dim(self) -> int:  # type: ignore[override]
        return self.n

    def __repr__(self) -> str:
        return f"Rn({self.n})"


_Rn = RnManifold  # the old private name
