"""The example quadrotor standing on the ground, as PX4 SITL needs it to arm:

    manta sitl examples/px4_quadrotor.py            # then start PX4 with PX4_SIM_MODEL=none_iris

While PX4 boots (disarmed, motors off) the craft settles on its four landing legs; the IMU then
reads +g at rest and the noisy sensors let PX4's health checks pass.

Its rotors lag their commands as in PX4's Gazebo Iris (`motor_model`: timeConstantUp 0.0125 s,
timeConstantDown 0.025 s): each Thruster's motor lag, so PX4's rate loop flies the same plant it
is tuned for.
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import quadrotor  # noqa: E402

from manta.parts import Thruster  # noqa: E402

SPIN_UP_TIME = 0.0125           # s, PX4-SITL_gazebo-classic models/iris/iris.sdf.jinja timeConstantUp
SPIN_DOWN_TIME = 0.025          # s, timeConstantDown


def build(noise: bool = True):
    world = quadrotor.build(noise=noise, ground=True)
    for part in world.craft("quad").parts():
        if isinstance(part, Thruster):
            part.set_motor_lag(spin_up_time=SPIN_UP_TIME, spin_down_time=SPIN_DOWN_TIME)
    return world
