"""Craft-borne field sources: what a source part leaves in a field at `World.finalize()`.

A source rides its craft: it sits at the static mount offset of its part and turns with the
craft's attitude, both read from the craft's symbolic state inside the current trace
(`trace.craft_kinematics(name)`), so a moving source is felt where it is this tick.

- `PointMass` (in GravityField): softened inverse-square pull
  `a(p) = -GM (p - s) / (|p - s|^2 + eps^2)^(3/2)` on every *other* craft.
- `Dipole` (in MagneticField): the field of a magnetic moment `m` fixed in the craft body,
  `B(p) = mu0/(4 pi) [3 r (m.r) / r_s^5 - m / r_s^3]` with `r = p - s`, `r_s^2 = |r|^2 + eps^2`.
- `Ellipsoid` (in OpticalField): a labelled bounding ellipsoid with `semi_axes` along the body
  axes, for cameras.
"""
from __future__ import annotations

import math
from typing import Any

import casadi as ca

from ..ir.frames import CraftFrame
from ..ir.values import Rotation, Vec3

#: Vacuum permeability over 4 pi (T m / A).
MU0_OVER_4PI = 1e-7


class CraftBorne:
    """A source fixed to a craft at `offset` (m, craft frame, from the craft origin).

    `name` is `<craft>_<part>`: an identifier, unique in the world, used by consumers that name
    per-source slots (a camera's `<S>_u`). `craft_name` is the carrying craft.
    """

    def __init__(self, *, craft_name: str, part_name: str, offset: Any) -> None:
        self.craft_name = craft_name
        self.part_name = part_name
        self.name = f"{craft_name}_{part_name}"
        self.offset = tuple(float(x) for x in offset)

    def pose(self, trace: Any) -> tuple[Vec3, Rotation]:
        """(position of the source in the world, Rotation[CraftFrame, WorldFrame] of its craft)
        inside `trace`."""
        kin = trace.craft_kinematics(self.craft_name)
        r = Vec3[CraftFrame].constant(self.offset)
        return kin.position + kin.attitude.apply(r), kin.attitude

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name!r})"


class PointMass(CraftBorne):
    """A softened point mass of gravitational parameter `GM` (m^3/s^2), softening `eps` (m)."""

    def __init__(self, *, GM: float, eps: float, **kw: Any) -> None:
        super().__init__(**kw)
        self.GM, self.eps = float(GM), float(eps)

    def acceleration_at(self, p: Vec3, trace: Any) -> Vec3:
        s, _ = self.pose(trace)
        d = p - s
        r2 = d.dot(d).sx + self.eps ** 2
        return d * (-self.GM / (r2 * ca.sqrt(r2)))


class Dipole(CraftBorne):
    """A magnetic dipole of moment `moment` (A m^2, craft body frame), softening `eps` (m)."""

    def __init__(self, *, moment: Any, eps: float, **kw: Any) -> None:
        super().__init__(**kw)
        self.moment = tuple(float(x) for x in moment)
        self.eps = float(eps)

    def field_at(self, p: Vec3, trace: Any) -> Vec3:
        s, R = self.pose(trace)
        m = R.apply(Vec3[CraftFrame].constant(self.moment))
        r = p - s
        r2 = r.dot(r).sx + self.eps ** 2
        inv3 = 1.0 / (r2 * ca.sqrt(r2))
        return (r * (3.0 * m.dot(r).sx * inv3 / r2) - m * inv3) * MU0_OVER_4PI


class Ellipsoid(CraftBorne):
    """A labelled ellipsoid: half-extents `semi_axes` (m) along the craft body axes, centred at
    the mount point, integer class `label`."""

    def __init__(self, *, semi_axes: Any, label: int, **kw: Any) -> None:
        super().__init__(**kw)
        self.semi_axes = tuple(float(x) for x in semi_axes)
        self.label = int(label)

    def shape_matrix(self, trace: Any) -> Any:
        """The world-frame quadric Q = R diag(a^-2, b^-2, c^-2) R^T (casadi 3x3): the surface is
        (p - centre)^T Q (p - centre) = 1."""
        _, R = self.pose(trace)
        Rm = R.matrix()
        inv = ca.diag(ca.DM([1.0 / (a * a) for a in self.semi_axes]))
        return ca.mtimes([Rm, inv, Rm.T])

    @property
    def volume(self) -> float:
        a, b, c = self.semi_axes
        return 4.0 / 3.0 * math.pi * a * b * c


__all__ = ["CraftBorne", "PointMass", "Dipole", "Ellipsoid", "MU0_OVER_4PI"]
