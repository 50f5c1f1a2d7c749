"""MagneticSource: a magnetic dipole fixed in its craft's body (a motor magnet, a payload)."""
from __future__ import annotations

from typing import TYPE_CHECKING, Any

from ...fields import MagneticField
from ...fields.sources import Dipole
from .._declarations import Parameter
from .._util import positive, vec3_param
from .base import FieldSource

if TYPE_CHECKING:  # pragma: no cover
    from ...craft import Craft


class MagneticSource(FieldSource):
    """Adds a magnetic dipole disturbance that rides the carrying craft.

    Parameters: `moment` (mx, my, mz), the dipole moment in the craft BODY frame (A m^2; a
    small hobby motor magnet is ~1e-2 to 1e-1); `eps` (m), the softening length at the dipole:

        B(p) = mu0/(4 pi) [3 r (m.r) / r_s^5 - m / r_s^3],  r = p - s,  r_s^2 = |r|^2 + eps^2

    with m rotated into the world by the craft's attitude. Every Magnetometer reads it, one on
    the carrying craft included (the classic motor-interference problem).
    """

    field_type = MagneticField

    moment = Parameter((0.0, 0.0, 1.0e-2), unit="A m^2", description="dipole moment, body frame")
    eps = Parameter(1.0e-3, unit="m", description="softening length")

    def __init__(self, name: str, **overrides: Any) -> None:
        super().__init__(name, **overrides)
        self.moment = vec3_param(self.moment, who=self.who, what="moment")
        self.eps = positive(self.eps, who=self.who, what="eps (m)")

    def emitter(self, craft: Craft, offset: tuple) -> Dipole:
        return Dipole(moment=self.moment, eps=self.eps, offset=offset, **self._where(craft))
