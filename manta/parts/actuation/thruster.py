"""Thruster: force and reaction torque polynomial (linear + quadratic) in its throttle."""
from __future__ import annotations

from typing import Any

from ...ir.frames import CraftFrame
from ...ir.values import Scalar, Vec3
from ...ir.wrench import Wrench
from .._declarations import Input, Parameter, WhiteNoise
from .._util import vec3_param
from ..base import Part


class Thruster(Part):
    """Polynomial-in-throttle thruster, coefficients as 3-vectors in the thruster's own frame:

        F   = force * u + force_quadratic * u^2 + force_noise           (N)
        tau = torque * u + torque_quadratic * u^2 + torque_noise        (N m, about the mount)

    On the craft root that frame is CraftFrame: `Thruster("t", force=(0, 0, 1))` pushes +z.
    `throttle` (u) is the input. `force_noise`/`torque_noise` are per-tick white process noise
    (sigma 0 = a clean actuator); the EKF builds Q from them.
    """

    force = Parameter((0.0, 0.0, 0.0), manifold="R3", frame=CraftFrame, unit="N",
                      description="force per unit throttle")
    torque = Parameter((0.0, 0.0, 0.0), manifold="R3", frame=CraftFrame, unit="N m",
                       description="torque per unit throttle")
    force_quadratic = Parameter((0.0, 0.0, 0.0), manifold="R3", frame=CraftFrame, unit="N",
                                description="force per unit throttle squared")
    torque_quadratic = Parameter((0.0, 0.0, 0.0), manifold="R3", frame=CraftFrame, unit="N m",
                                 description="torque per unit throttle squared")
    throttle = Input(0.0, unit="1", description="throttle command")
    force_noise = WhiteNoise("R3", unit="N", description="white force noise (process)")
    torque_noise = WhiteNoise("R3", unit="N m", description="white torque noise (process)")

    def __init__(self, name: str, **overrides: Any) -> None:
        super().__init__(name, **overrides)
        for k in ("force", "torque", "force_quadratic", "torque_quadratic"):
            setattr(self, k, vec3_param(getattr(self, k), who=self.who, what=k))

    def update(self, ctx: Any) -> Wrench:
        V = Vec3[CraftFrame]
        u = Scalar.coerce(self.throttle)
        u2 = u * u
        f = V.coerce(self.force) * u + V.coerce(self.force_quadratic) * u2 + self.force_noise
        t = V.coerce(self.torque) * u + V.coerce(self.torque_quadratic) * u2 + self.torque_noise
        return Wrench(f, t)
