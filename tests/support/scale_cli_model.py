"""A MODEL.py for `manta campaign`: the quadrotor at hover throttle, dispersed mass."""
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "examples"))

import quadrotor  # noqa: E402

from manta.campaign import normal  # noqa: E402

dispersions = {"quad.body.mass": normal(1.5, 0.1)}
inputs = {f"quad.m{k}.throttle": quadrotor.hover_throttle() for k in range(1, 5)}


def build():
    world = quadrotor.build()
    world.craft("quad").position = np.array([0.0, 0.0, 5.0])  # clear of any ground
    return world


def _climb(traj):
    return traj["quad.position"][:, -1, 2] - traj["quad.position"][:, 0, 2]


metrics = {"climb": _climb}
