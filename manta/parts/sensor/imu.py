"""IMU: accelerometer (specific force) and gyroscope with the Kalibr four-parameter noise."""
from __future__ import annotations

from typing import Any

from ...ir.frames import CraftFrame
from .._declarations import Output, Parameter, PartUpdate, RandomWalkNoise, WhiteNoise
from ..base import Part
from ._rate import check_rate
from ...ir.wrench import Wrench


class IMU(Part):
    """Inertial-measurement unit in its own frame (CraftFrame on the root).

    Outputs: `accel` (m/s^2): specific force, what an accelerometer reads (f = a - g; +9.81 up
    at rest); `gyro` (rad/s): body rates.
    Noise (Kalibr): `gyro_noise` (white, per-tick rad/s), `accel_noise` (white, per-tick m/s^2),
    `gyro_bias` (random walk, rad/s^2/sqrt(Hz)), `accel_bias` (random walk, m/s^3/sqrt(Hz)).
    The random-walk channels add bias state slots `<craft>.<imu>.gyro_bias` that the EKF can
    estimate; leaving a sigma at 0 adds nothing to the graph. `rate` (Hz) is optional.
    """

    accel = Output(unit="m/s^2", description="specific force, sensor frame")
    gyro = Output(unit="rad/s", description="angular velocity, sensor frame")
    gyro_noise = WhiteNoise("R3", unit="rad/s", description="gyro white noise (per tick)")
    accel_noise = WhiteNoise("R3", unit="m/s^2", description="accel white noise (per tick)")
    gyro_bias = RandomWalkNoise("R3", unit="rad/s", description="gyro bias random walk")
    accel_bias = RandomWalkNoise("R3", unit="m/s^2", description="accel bias random walk")
    rate = Parameter(None, unit="Hz", description="sample rate (None: every tick)")

    def __init__(self, name: str, **overrides: Any) -> None:
        super().__init__(name, **overrides)
        check_rate(self)

    def update(self, ctx: Any) -> PartUpdate:
        accel = ctx.specific_force() + self.accel_bias + self.accel_noise
        gyro = ctx.angular_velocity + self.gyro_bias + self.gyro_noise
        return PartUpdate(Wrench.zero(CraftFrame), outputs={"accel": accel, "gyro": gyro},
                          rates={"accel": self.rate, "gyro": self.rate})
