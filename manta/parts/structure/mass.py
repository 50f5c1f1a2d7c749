"""Mass: a lump of mass with a diagonal inertia, pulled by gravity at its mount point."""
from __future__ import annotations

from typing import Any

from ...fields import GravityField
from ...ir.frames import CraftFrame
from ...ir.values import Scalar, Vec3
from ...ir.wrench import Wrench
from .._declarations import Parameter
from .._util import positive, vec3_param
from ..base import Part


class Mass(Part):
    """A lump of mass (kg) with diagonal inertia `moi` (Ixx, Iyy, Izz) about its own centre,
    in the part frame (kg m^2). Both are promotable (system-identification targets).

    Gravity acts automatically: F = m g(p) at the mount point, zero without a GravityField.
    The craft rolls every Mass up into total mass, centre of mass and inertia (parallel axis).
    """

    mass = Parameter(1.0, manifold="R1", unit="kg", description="mass")
    moi = Parameter((0.0, 0.0, 0.0), manifold="R3", frame=CraftFrame, unit="kg m^2",
                    description="diagonal inertia about the part's own centre")

    def __init__(self, name: str, **overrides: Any) -> None:
        super().__init__(name, **overrides)
        if float(self.mass) < 0.0:
            raise ValueError(f"{type(self).__name__} {name!r}: mass must be >= 0, got "
                             f"{self.mass!r}")
        try:
            moi = tuple(float(x) for x in self.moi)
        except (TypeError, ValueError):
            moi = ()
        if len(moi) != 3 or any(x < 0.0 for x in moi):
            raise ValueError(f"{type(self).__name__} {name!r}: moi must be three non-negative "
                             f"diagonal entries, got {self.moi!r}")
        self.mass = positive(self.mass, who=self.who, what="mass")
        self.moi = vec3_param(moi, who=self.who, what="moi", nonnegative=True)

    def inertial(self) -> tuple[Scalar, Vec3]:
        """(mass, diagonal moi) as IR values: constants, or graph inputs when promoted."""
        return Scalar.coerce(self.mass), Vec3[CraftFrame].coerce(self.moi)

    def update(self, ctx: Any) -> Wrench:
        g = ctx.field(GravityField).at(ctx.part_position)
        return Wrench(ctx.to_craft(g) * Scalar.coerce(self.mass))
