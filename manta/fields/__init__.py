"""World fields: gravity, magnetic, density, flow (wind or current), collision, optical.

A field is registered on the World (`world.add(GravityField())`). Parts sample it through
`ctx.field(GravityField).at(p_world)`. An unregistered field reads as its `empty()` default
(zero gravity, zero magnetic field, no fluid, still air), so a part never special-cases it.
Field sources riding crafts (GravitySource, MagneticSource, ...) are gathered into the fields by
`World.finalize()`; they sample the source crafts' current state through the trace.
"""
from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from ..ir.frames import WorldFrame
from ..ir.module import finite_vec3
from ..ir.values import Scalar, Vec3


def _vec(v: Any, who: str, what: str) -> tuple[float, float, float]:
    return finite_vec3(v, who=who, what=what, frame="world ENU")


class Field:
    """Base of world fields. `sources` are the craft-borne contributions set by finalize()."""

    #: True for a field World.finalize() made for a craft-borne source (a FieldSource on a
    #: world without that field): rebuilt by every finalize, replaced by a field the user adds.
    implicit: bool = False

    def __init__(self) -> None:
        self.sources: list[Any] = []

    @classmethod
    def empty(cls) -> "Field":
        raise NotImplementedError

    def bind(self, trace: Any) -> "BoundField":
        return BoundField(self, trace)

    def sample(self, p: Vec3, trace: Any, exclude: str | None) -> Any:
        raise NotImplementedError


class BoundField:
    """A field seen from one part inside one trace (knows which craft asks)."""

    def __init__(self, field: Field, trace: Any, craft: str | None = None) -> None:
        self.field, self.trace, self.craft = field, trace, craft

    def at(self, p: Vec3) -> Any:
        return self.field.sample(Vec3[WorldFrame].coerce(p), self.trace, self.craft)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.field, name)


class GravityField(Field):
    """Uniform gravity `g` (m/s^2, world ENU) plus every GravitySource on other crafts."""

    def __init__(self, g: Any = (0.0, 0.0, -9.81)) -> None:
        super().__init__()
        self.g = _vec(g, "GravityField", "g")

    @classmethod
    def empty(cls) -> "GravityField":
        return cls(g=(0.0, 0.0, 0.0))

    def sample(self, p: Vec3, trace: Any, exclude: str | None) -> Vec3:
        g = Vec3[WorldFrame].constant(self.g)
        for src in self.sources:
            if src.craft_name != exclude:
                g = g + src.acceleration_at(p, trace)
        return g


class MagneticField(Field):
    """Uniform magnetic flux density `B` (tesla, world ENU) plus every MagneticSource."""

    def __init__(self, B: Any = (0.0, 2.1e-5, -4.3e-5)) -> None:
        super().__init__()
        self.B = _vec(B, "MagneticField", "B")

    @classmethod
    def empty(cls) -> "MagneticField":
        return cls(B=(0.0, 0.0, 0.0))

    def sample(self, p: Vec3, trace: Any, exclude: str | None) -> Vec3:
        b = Vec3[WorldFrame].constant(self.B)
        for src in self.sources:
            b = b + src.field_at(p, trace)
        return b


class DensityField(Field):
    """Fluid density (kg/m^3). Uniform `rho`, or water below a free `surface` (world z):
    `rho` below and `rho_above` above, blended smoothly over `thickness` metres."""

    def __init__(self, rho: float = 1.225, *, surface: float | None = None,
                 rho_above: float = 1.225, thickness: float = 0.01) -> None:
        super().__init__()
        for what, v in (("rho", rho), ("rho_above", rho_above)):
            if not (np.isfinite(float(v)) and float(v) >= 0):
                raise ValueError(f"DensityField: {what} must be >= 0 kg/m^3, got {v!r}")
        if thickness <= 0:
            raise ValueError(f"DensityField: thickness must be > 0 m, got {thickness!r}")
        self.rho, self.surface = float(rho), surface
        self.rho_above, self.thickness = float(rho_above), float(thickness)

    @classmethod
    def empty(cls) -> "DensityField":
        return cls(rho=0.0)

    def sample(self, p: Vec3, trace: Any, exclude: str | None) -> Scalar:
        if self.surface is None:
            return Scalar(self.rho)
        # 0 below the surface, 1 above, smooth (tanh) in between.
        above = 0.5 * (1 + ca.tanh((p.sx[2] - self.surface) / self.thickness))
        return Scalar(self.rho + (self.rho_above - self.rho) * above)


class FlowField(Field):
    """Velocity of the surrounding air or water (m/s, world ENU): wind or current."""

    def __init__(self, velocity: Any = (0.0, 0.0, 0.0)) -> None:
        super().__init__()
        self.velocity = _vec(velocity, "FlowField", "velocity")

    @classmethod
    def empty(cls) -> "FlowField":
        return cls()

    def sample(self, p: Vec3, trace: Any, exclude: str | None) -> Vec3:
        return Vec3[WorldFrame].constant(self.velocity)


# Defined after Field (they subclass it).
from .collision import CollisionField, Plane, Sphere  # noqa: E402
from .optical import OpticalField  # noqa: E402
from .sources import CraftBorne, Dipole, Ellipsoid, PointMass  # noqa: E402

__all__ = ["Field", "BoundField", "GravityField", "MagneticField", "DensityField", "FlowField",
           "CollisionField", "Plane", "Sphere", "OpticalField", "CraftBorne", "PointMass",
           "Dipole", "Ellipsoid"]
