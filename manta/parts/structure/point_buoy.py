"""PointBuoy: buoyancy of a fixed displaced volume, applied at its mount point."""
from __future__ import annotations

from typing import Any

from ...fields import DensityField, GravityField
from ...ir.values import Scalar
from ...ir.wrench import Wrench
from .._declarations import Parameter
from ..base import Part


class PointBuoy(Part):
    """Single-point buoyancy displacing a fixed volume.

    `volume` (m^3, >= 0, default 1e-3; promotable). Force `F = -rho(p) V g(p)` (world) at the
    mount point p, rotated into the craft frame and applied at the offset, so a buoy above the
    centre of mass rights a tilted hull. `rho` comes from the DensityField (with a free
    surface it fades out above the water), `g` from the GravityField; either missing gives 0.
    """

    volume = Parameter(1e-3, manifold="R1", unit="m^3", description="displaced volume")

    def __init__(self, name: str, **overrides: Any) -> None:
        super().__init__(name, **overrides)
        if float(self.volume) < 0.0:
            raise ValueError(f"{type(self).__name__} {name!r}: volume must be >= 0, got "
                             f"{self.volume!r}. Pass volume=V in m^3.")
        self.volume = float(self.volume)

    def update(self, ctx: Any) -> Wrench:
        p = ctx.part_position
        rho = ctx.field(DensityField).at(p)
        g = ctx.field(GravityField).at(p)
        return Wrench(ctx.to_craft(g) * (-(Scalar.coerce(rho) * Scalar.coerce(self.volume))))
