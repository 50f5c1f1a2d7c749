"""CollisionField: static world geometry that Collider parts press against.

Surfaces are solids described by a signed distance `d(p)` (> 0 outside, < 0 inside) and the
outward unit normal `n(p)`:

- `Plane(point, normal)`: the half-space behind the plane is solid; `d = (p - point).n`.
  `Plane()` is the ground, z = 0 with +z up.
- `Sphere(center, radius)`: a solid ball; `d = |p - center| - radius`, `n` radial.

    CollisionField()                                       # the ground plane z = 0
    CollisionField(planes=[Plane((0, 0, -2), (0, 0, 1))],
                   spheres=[Sphere((3, 0, 0), 1.0)])       # lower ground and a boulder
    CollisionField(planes=[], spheres=[Sphere((0, 0, 0), 6.4e6)])   # a planet, no ground

`smoothing` (m) is the length over which a Collider's contact switches on: its penetration is
softplus-smoothed, `delta_s = s log(1 + exp(-d / s))`, so the contact force and its Jacobians
are smooth (the EKF linearises through touchdown). It is small next to a resting penetration
(m g / stiffness) so a resting contact is fully engaged.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

from ..ir.frames import WorldFrame
from ..ir.values import Scalar, Vec3
from .base import Field


def _triple(v: Any, what: str, problems: list[str]) -> tuple[float, float, float]:
    try:
        t = tuple(float(x) for x in v)
    except (TypeError, ValueError):
        t = ()
    if len(t) != 3 or not all(math.isfinite(x) for x in t):
        problems.append(f"{what} must be a finite (x, y, z) in world ENU, got {v!r}")
        return (0.0, 0.0, 0.0)
    return t


@dataclass(frozen=True)
class Plane:
    """An infinite plane through `point` with outward `normal` (normalised); solid behind it."""

    point: tuple = (0.0, 0.0, 0.0)
    normal: tuple = (0.0, 0.0, 1.0)

    def __post_init__(self) -> None:
        problems: list[str] = []
        p = _triple(self.point, "point", problems)
        n = _triple(self.normal, "normal", problems)
        norm = math.sqrt(sum(x * x for x in n))
        if not problems and norm < 1e-12:
            problems.append(f"normal must be non-zero, got {self.normal!r}")
        if problems:
            raise ValueError("Plane: " + "; ".join(problems) + ". Pass Plane(point=(x, y, z), "
                             "normal=(nx, ny, nz)), the normal pointing out of the solid.")
        object.__setattr__(self, "point", p)
        object.__setattr__(self, "normal", tuple(x / norm for x in n))

    def contact(self, p: Vec3) -> tuple[Scalar, Vec3]:
        """(signed distance, outward normal) at world point `p`."""
        n = Vec3[WorldFrame].constant(self.normal)
        return (p - Vec3[WorldFrame].constant(self.point)).dot(n), n


@dataclass(frozen=True)
class Sphere:
    """A solid ball of `radius` (m, > 0) about `center` (world ENU)."""

    center: tuple = (0.0, 0.0, 0.0)
    radius: float = 1.0

    def __post_init__(self) -> None:
        problems: list[str] = []
        c = _triple(self.center, "center", problems)
        try:
            r = float(self.radius)
        except (TypeError, ValueError):
            r = float("nan")
        if not (math.isfinite(r) and r > 0):
            problems.append(f"radius must be a finite number > 0 m, got {self.radius!r}")
        if problems:
            raise ValueError("Sphere: " + "; ".join(problems) + ". Pass Sphere(center=(x, y, "
                             "z), radius=r).")
        object.__setattr__(self, "center", c)
        object.__setattr__(self, "radius", r)

    def contact(self, p: Vec3) -> tuple[Scalar, Vec3]:
        d = p - Vec3[WorldFrame].constant(self.center)
        # safe_norm keeps the normal defined (if meaningless) at the very centre.
        return d.safe_norm() - self.radius, d.safe_normalize()


class CollisionField(Field):
    """Static collision geometry: `planes` (default: the ground z = 0) and `spheres`.

    `sample(p)` (through `ctx.field(CollisionField).at(p)`) returns one
    `(signed_distance, outward_normal)` pair per surface; Collider sums their contact forces.
    Without a registered CollisionField nothing collides.
    """

    def __init__(self, *, planes: Sequence[Plane] = (Plane(),), spheres: Sequence[Sphere] = (),
                 smoothing: float = 1e-4) -> None:
        super().__init__()
        problems = []
        planes, spheres = tuple(planes), tuple(spheres)
        for i, pl in enumerate(planes):
            if not isinstance(pl, Plane):
                problems.append(f"planes[{i}] must be a Plane(point, normal), got {pl!r}")
        for i, sp in enumerate(spheres):
            if not isinstance(sp, Sphere):
                problems.append(f"spheres[{i}] must be a Sphere(center, radius), got {sp!r}")
        try:
            s = float(smoothing)
        except (TypeError, ValueError):
            s = float("nan")
        if not (math.isfinite(s) and s > 0):
            problems.append(f"smoothing must be a finite length > 0 m, got {smoothing!r}")
        if problems:
            raise ValueError("CollisionField:\n  " + "\n  ".join(problems))
        self.planes, self.spheres, self.smoothing = planes, spheres, s

    @classmethod
    def empty(cls) -> "CollisionField":
        return cls(planes=(), spheres=())

    @property
    def surfaces(self) -> tuple:
        return self.planes + self.spheres

    def sample(self, p: Vec3, trace: Any, exclude: str | None) -> list[tuple[Scalar, Vec3]]:
        return [s.contact(p) for s in self.surfaces]

    def __repr__(self) -> str:
        return f"CollisionField(planes={list(self.planes)}, spheres={list(self.spheres)})"


__all__ = ["Plane", "Sphere", "CollisionField"]
