"""The uniform environment fields: gravity, magnetic, density (with a free surface), flow."""
from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from ..ir.frames import WorldFrame
from ..ir.module import finite_vec3
from ..ir.values import Scalar, Vec3
from .base import Field


def _vec(v: Any, who: str, what: str) -> tuple[float, float, float]:
    return finite_vec3(v, who=who, what=what, frame="world ENU")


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
