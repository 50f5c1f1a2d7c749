"""AirspeedSensor: a pitot-static tube's true airspeed, noisy in its differential pressure."""
from __future__ import annotations

from typing import Any

import casadi as ca

from ...fields import DensityField, FlowField
from ...ir.frames import CraftFrame
from ...ir.values import Scalar, Vec3
from ...ir.wrench import Wrench
from .._declarations import Output, Parameter, PartUpdate, WhiteNoise
from .._util import unit_axis
from ..base import Part
from ._rate import check_rate

_RHO_MIN = 1e-3     # kg/m^3: keeps 1/rho finite where the world has no air (reads ~0 there)
_EPS = 1e-4         # m/s: keeps d(airspeed)/d(pressure) finite at rest (bias below _EPS)


class AirspeedSensor(Part):
    """Pitot-static airspeed sensor. Output `airspeed` (m/s, true airspeed along `axis`, the
    pitot's direction in the part frame, default +x: forward), from the differential pressure
    the tube would read, with its noise:

        u  = (v - flow) . axis            the air's speed into the tube (v: the sensor's velocity)
        dp = rho u |u| / 2 + pressure_noise               (Pa; rho from the DensityField)
        airspeed = sign(dp) sqrt(2 |dp| / rho)

    so the noise is a pressure noise, as a real sensor's: large in m/s near rest, small at
    speed (PX4's Gazebo airspeed plugin: 0.01 hPa = 1 Pa, about 0.05 m/s at 15 m/s). `rate`
    (Hz) is optional. An autopilot bridge turns `airspeed` back into its differential pressure
    (PX4: HIL_SENSOR `diff_pressure`).
    """

    axis = Parameter((1.0, 0.0, 0.0), unit="1", description="pitot direction, part frame")
    airspeed = Output(unit="m/s", description="true airspeed along the pitot")
    pressure_noise = WhiteNoise("R1", unit="Pa", description="white differential-pressure noise")
    rate = Parameter(None, unit="Hz", description="sample rate (None: every tick)")

    def __init__(self, name: str, **overrides: Any) -> None:
        super().__init__(name, **overrides)
        self.axis = unit_axis(self.axis, who=self.who, what="axis")
        check_rate(self)

    def update(self, ctx: Any) -> PartUpdate:
        p = ctx.part_position
        rho = ca.fmax(Scalar.coerce(ctx.field(DensityField).at(p)).sx, _RHO_MIN)
        air = ctx.to_craft(ctx.part_velocity - ctx.field(FlowField).at(p))
        u = air.dot(Vec3[CraftFrame].constant(self.axis)).sx
        dp = 0.5 * rho * u * ca.fabs(u) + Scalar.coerce(self.pressure_noise).sx
        speed = ca.sign(dp) * (ca.sqrt(2.0 * ca.fabs(dp) / rho + _EPS * _EPS) - _EPS)
        return PartUpdate(Wrench.zero(CraftFrame), outputs={"airspeed": Scalar(speed)},
                          rates={"airspeed": self.rate})
