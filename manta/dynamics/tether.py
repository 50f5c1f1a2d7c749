"""Tether: a taut-only elastic line between two TetherEndpoint parts, or one and a world anchor.

The tension is smooth in the state (EKF-friendly) and never pushes. With stretch
e = |p_b - p_a| - length, stretch rate de/dt along the line, smoothing length eps and
force scale s = stiffness * eps:

    T = sigmoid(e / eps) * s * softplus((stiffness * e + damping * de/dt) / s)  >= 0

which is max(stiffness e + damping de/dt, 0) once the line is taut by a few eps and vanishes
(exponentially) while it is slack. Endpoint a is pulled towards b with T n, b towards a with
-T n (n the unit vector from a to b): equal and opposite forces, each applied at its endpoint's
mount point (so an off-centre attachment also exerts a torque, and one on a rotor drives the
joint). A world anchor takes nothing.
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Any, Callable

import casadi as ca
import numpy as np

from ..ir.frames import WorldFrame
from ..ir.values import Vec3
from .coupling import Coupling

if TYPE_CHECKING:  # pragma: no cover
    from ..world import World

_SOFTPLUS_LINEAR = 30.0  # softplus(x) == x to double precision beyond this


def _softplus(x: Any) -> Any:
    return ca.if_else(x > _SOFTPLUS_LINEAR, x, ca.log1p(ca.exp(ca.fmin(x, _SOFTPLUS_LINEAR))))


def _sigmoid(x: Any) -> Any:
    return 0.5 * (1 + ca.tanh(0.5 * x))


class Tether(Coupling):
    """`Tether(a, b, *, length, stiffness, damping, smoothing=None)`: add it to the world
    (`world.add(tether)`) after (or before) the crafts carrying its endpoints.

    `a`, `b`: TetherEndpoint parts on crafts of the world; either one may instead be a fixed
    world anchor (x, y, z) in metres, world ENU. `length` (m, > 0): unstretched length.
    `stiffness` (N/m, > 0), `damping` (N s/m, >= 0). `smoothing` (m, > 0): the width of the
    slack-to-taut transition, default 1e-3 * length.
    """

    def __init__(self, a: Any, b: Any, *, length: float, stiffness: float, damping: float = 0.0,
                 smoothing: float | None = None) -> None:
        from ..parts.attachment import TetherEndpoint
        problems = []
        self.a, self.b = a, b
        self.anchor: tuple | None = None
        ends = []
        for what, e in (("a", a), ("b", b)):
            if isinstance(e, TetherEndpoint):
                ends.append(e)
                continue
            try:
                p = tuple(float(v) for v in e)
            except (TypeError, ValueError):
                p = ()
            if len(p) == 3 and all(np.isfinite(p)):
                self.anchor = p
            else:
                problems.append(f"{what} must be a TetherEndpoint part or a world anchor "
                                f"(x, y, z), got {e!r}")
        if not problems and not ends:
            problems.append("both ends are world anchors; at least one must be a "
                            "TetherEndpoint on a craft")
        self.length = self._number(problems, "length", length, strict=True)
        self.stiffness = self._number(problems, "stiffness", stiffness, strict=True)
        self.damping = self._number(problems, "damping", damping, strict=False)
        if smoothing is None:   # the default follows the length (whatever its validity)
            self.smoothing = 1e-3 * self.length if self.length > 0 else 1e-3
        else:
            self.smoothing = self._number(problems, "smoothing", smoothing, strict=True)
        if problems:
            raise ValueError("Tether: " + "; ".join(problems) + ".")
        # The anchor, if any, is always the b end inside: force on a is +T n.
        self.ends = ends if self.anchor is None else ends[:1]
        self.crafts: tuple[str, ...] = ()

    @staticmethod
    def _number(problems: list, what: str, v: Any, *, strict: bool) -> float:
        try:
            x = float(v)
        except (TypeError, ValueError):
            x = float("nan")
        if not np.isfinite(x) or x < 0 or (strict and x == 0):
            bound = "> 0" if strict else ">= 0"
            problems.append(f"{what} must be a finite number {bound}, got {v!r}")
            return 0.0
        return x

    def __repr__(self) -> str:
        names = [e.name for e in self.ends] + ([f"anchor {self.anchor}"] if self.anchor else [])
        return f"Tether({', '.join(names)}, length={self.length}, stiffness={self.stiffness})"

    # -- world coupling --------------------------------------------------------------------
    def attach(self, world: World) -> None:
        """Check each endpoint rides a craft of the world (the Coupling hook)."""
        crafts = []
        for end in self.ends:
            owner = next((c for c in world.crafts if any(p is end for p in c.parts())), None)
            if owner is None:
                raise ValueError(f"{self!r}: {end.who} is not on any craft of the world. Add it "
                                 f"to a craft (craft.add(TetherEndpoint(...))) and add the craft "
                                 f"to the world.")
            crafts.append(owner.name)
        self.crafts = tuple(crafts)

    def tension(self, stretch: Any, stretch_rate: Any) -> Any:
        """The line tension (N, >= 0) at stretch e (m) and stretch rate (m/s); works on casadi
        nodes and on floats."""
        eps = self.smoothing
        scale = self.stiffness * eps
        pull = (self.stiffness * stretch + self.damping * stretch_rate) / scale
        return _sigmoid(stretch / eps) * scale * _softplus(pull)

    def tension_between(self, p_a: Any, p_b: Any, v_a: Any, v_b: Any) -> float:
        """The tension for endpoint world positions and velocities (numbers)."""
        d = np.asarray(p_b, float) - np.asarray(p_a, float)
        L = float(np.linalg.norm(d))
        rate = float(np.dot(d / L, np.asarray(v_b, float) - np.asarray(v_a, float)))
        return float(self.tension(ca.DM(L - self.length), ca.DM(rate)))

    def forces(self, point: Callable) -> list:
        """The tension on each endpoint (the Coupling hook): [(endpoint, force), ...]."""
        p_a, v_a = point(self.ends[0])
        if self.anchor is None:
            p_b, v_b = point(self.ends[1])
        else:
            p_b, v_b = Vec3[WorldFrame].constant(self.anchor), Vec3[WorldFrame].zero()
        d = p_b - p_a
        L = d.safe_norm()
        n = d / L
        T = self.tension((L - self.length).sx, n.dot(v_b - v_a).sx)
        pull = n * T
        out = [(self.ends[0], pull)]
        if self.anchor is None:
            out.append((self.ends[1], -pull))
        return out
