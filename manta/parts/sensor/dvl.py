"""DVL: the body-frame velocity of its mount point over the ground (seafloor lock)."""
from __future__ import annotations

from typing import Any

from ...ir.frames import CraftFrame
from ...ir.wrench import Wrench
from .._declarations import Output, Parameter, PartUpdate, WhiteNoise
from ..base import Part
from ._rate import check_rate


class DVL(Part):
    """Body-frame linear-velocity sensor.

    Output `velocity` (m/s, the sensor's frame: CraftFrame on the root): `R^T v_anchor`, the
    mount point's world velocity (craft velocity plus w x r) rotated into the body, what a DVL
    reads when locked to the seafloor or the ground (not the water: a current does not enter).
    `velocity_noise` (white, per-tick m/s, body frame) engages the EKF's R, as PositionSensor's
    `position_noise` does; 0 (the default) is an ideal read. `rate` (Hz) is optional.
    """

    velocity = Output(unit="m/s", description="ground velocity of the mount point, body frame")
    velocity_noise = WhiteNoise("R3", unit="m/s", description="white noise (per tick)")
    rate = Parameter(None, unit="Hz", description="ping rate (None: every tick)")

    def __init__(self, name: str, **overrides: Any) -> None:
        super().__init__(name, **overrides)
        check_rate(self)

    def update(self, ctx: Any) -> PartUpdate:
        v = ctx.to_craft(ctx.part_velocity) + self.velocity_noise
        return PartUpdate(Wrench.zero(CraftFrame), outputs={"velocity": v},
                          rates={"velocity": self.rate})
