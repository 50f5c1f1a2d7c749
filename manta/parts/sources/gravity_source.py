"""GravitySource: a softened point mass riding its craft, felt by every other craft."""
from __future__ import annotations

from typing import TYPE_CHECKING, Any

from ...fields import GravityField
from ...fields.sources import PointMass
from .._declarations import Parameter
from .._util import positive
from .base import FieldSource

if TYPE_CHECKING:  # pragma: no cover
    from ...craft import Craft


class GravitySource(FieldSource):
    """Adds a point-mass gravity disturbance that rides the carrying craft.

    Parameters: `GM` (m^3/s^2), the gravitational parameter G M (Earth ~3.986e14, Moon
    ~4.903e12, a 1000-ton asteroid ~6.7e-5); `eps` (m), the softening length capping the
    singularity: `a(p) = -GM (p - s) / (|p - s|^2 + eps^2)^(3/2)` at the source position s.

    Every other craft feels it (through its Mass parts, IMU specific force, ...); its own
    craft does not. Two crafts each carrying one orbit their common centre of mass.
    """

    field_type = GravityField

    GM = Parameter(1.0e6, unit="m^3/s^2", description="gravitational parameter G M")
    eps = Parameter(1.0, unit="m", description="softening length")

    def __init__(self, name: str, **overrides: Any) -> None:
        super().__init__(name, **overrides)
        self.GM = positive(self.GM, who=self.who, what="GM (m^3/s^2)")
        self.eps = positive(self.eps, who=self.who, what="eps (m)")

    def emitter(self, craft: Craft, offset: tuple) -> PointMass:
        return PointMass(GM=self.GM, eps=self.eps, offset=offset, **self._where(craft))
