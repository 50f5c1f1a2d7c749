"""The example quadrotor standing on the ground, as PX4 SITL needs it to arm:

    manta sitl examples/px4_quadrotor.py            # then start PX4 with PX4_SIM_MODEL=none_iris

While PX4 boots (disarmed, motors off) the craft settles on its four landing legs; the IMU then
reads +g at rest and the noisy sensors let PX4's health checks pass.
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import quadrotor  # noqa: E402


def build():
    return quadrotor.build(ground=True)
