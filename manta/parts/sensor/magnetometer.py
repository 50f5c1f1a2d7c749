"""Magnetometer: the magnetic flux density at the sensor, in the sensor's frame (tesla)."""
from __future__ import annotations

from typing import Any

from ...fields import MagneticField
from ...ir.frames import CraftFrame
from ...ir.wrench import Wrench
from .._declarations import Output, Parameter, PartUpdate, WhiteNoise
from ..base import Part
from ._rate import check_rate


class Magnetometer(Part):
    """3-axis magnetometer. Output `B` (T): the world MagneticField plus every MagneticSource
    dipole at the sensor position, rotated into the sensor's frame. `B_noise` (white, per-tick
    T) engages the EKF's R for a heading fix. `rate` (Hz) is optional."""

    B = Output(unit="T", description="magnetic flux density, sensor frame")
    B_noise = WhiteNoise("R3", unit="T", description="white noise (per tick)")
    rate = Parameter(None, unit="Hz", description="sample rate (None: every tick)")

    def __init__(self, name: str, **overrides: Any) -> None:
        super().__init__(name, **overrides)
        check_rate(self)

    def update(self, ctx: Any) -> PartUpdate:
        b_world = ctx.field(MagneticField).at(ctx.part_position)
        return PartUpdate(Wrench.zero(CraftFrame),
                          outputs={"B": ctx.to_craft(b_world) + self.B_noise},
                          rates={"B": self.rate})
