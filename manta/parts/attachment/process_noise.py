"""ProcessNoise: white force and torque forcing, the model uncertainty of a craft."""
from __future__ import annotations

from typing import Any

from ...ir.frames import WorldFrame
from ...ir.wrench import Wrench
from .._declarations import WhiteNoise
from ..base import Part


class ProcessNoise(Part):
    """White force/torque wrench: model uncertainty as Langevin forcing.

    `force_noise` (N) and `torque_noise` (N m): per-tick white noise in WORLD coordinates (a
    disturbance does not turn with the craft: `noise_frame = WorldFrame`), applied at the mount
    point. Set sigma to engage a channel (`force_noise_sigma=`, `torque_noise_sigma=`); both
    default to 0, a perfectly modelled craft (no channel in the graph). The EKF assembles Q from
    the engaged channels and the NoiseDriver excites the truth identically.
    """

    #: Frame the unresolved noise channels resolve to (see Noise.resolved_signal_manifold).
    noise_frame = WorldFrame

    force_noise = WhiteNoise("R3", unit="N", description="white force noise, world (per tick)")
    torque_noise = WhiteNoise("R3", unit="N m",
                              description="white torque noise, world (per tick)")

    def update(self, ctx: Any) -> Wrench:
        return Wrench(ctx.to_craft(self.force_noise), ctx.to_craft(self.torque_noise))
