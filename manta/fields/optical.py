"""OpticalField: the labelled ellipsoids that cameras see.

It holds no uniform part: every entry is an `Ellipsoid` left by an `OpticalSource` riding a
craft (gathered by `World.finalize()`). A camera reads `targets(exclude=<its craft>)` (or
`ctx.field(OpticalField).at(p)`, which excludes the asking craft) and, per target, its
`name` (`<craft>_<part>`), `label`, `semi_axes`, `pose(trace)` and `shape_matrix(trace)`.
"""
from __future__ import annotations

from typing import Any

from ..ir.values import Vec3
from .base import Field


class OpticalField(Field):
    """The world's camera-visible ellipsoids (see `manta.fields.sources.Ellipsoid`)."""

    @classmethod
    def empty(cls) -> "OpticalField":
        return cls()

    def targets(self, exclude: str | None = None) -> list[Any]:
        """Every ellipsoid not carried by craft `exclude`, in registration order."""
        return [s for s in self.sources if s.craft_name != exclude]

    def sample(self, p: Vec3, trace: Any, exclude: str | None) -> list[Any]:
        return self.targets(exclude)


__all__ = ["OpticalField"]
