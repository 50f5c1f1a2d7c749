"""PositionSensor: the world position of its mount point (GPS, mocap marker)."""
from __future__ import annotations

from typing import Any

from ...ir.frames import CraftFrame, WorldFrame
from ...ir.wrench import Wrench
from .._declarations import Output, Parameter, PartUpdate, WhiteNoise
from ..base import Part
from ._rate import check_rate


class PositionSensor(Part):
    """Output `position` (m, world ENU) of the mount point. `position_noise` is world-frame
    white noise (per tick, m). `rate` (Hz): None gives a fresh fix every tick; a rate publishes
    once per 1/rate window and holds in between (the EKF folds each fix in exactly once)."""

    position = Output(unit="m", description="mount-point position, world ENU")
    position_noise = WhiteNoise("R3", frame=WorldFrame, unit="m",
                                description="white noise (per tick), world frame")
    rate = Parameter(None, unit="Hz", description="fix rate (None: every tick)")

    def __init__(self, name: str, **overrides: Any) -> None:
        super().__init__(name, **overrides)
        check_rate(self)

    def update(self, ctx: Any) -> PartUpdate:
        return PartUpdate(Wrench.zero(CraftFrame),
                          outputs={"position": ctx.part_position + self.position_noise},
                          rates={"position": self.rate})
