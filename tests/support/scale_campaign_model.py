"""Campaign fixtures that workers import by name (tests/conftest.py puts this folder on
sys.path, and Dask's spawned local workers inherit it): the quadrotor, its metrics and fault
injectors."""
from __future__ import annotations

import os
import signal
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import quadrotor

HOVER = {f"quad.m{k}.throttle": quadrotor.hover_throttle() for k in range(1, 5)}
ALTITUDE = 5.0  # m: start well clear of any ground the example airframe may grow


def airborne(world, z: float = ALTITUDE):
    """`world` with the quadrotor starting at altitude `z` (m)."""
    world.craft("quad").position = np.array([0.0, 0.0, z])
    return world


def build():
    return airborne(quadrotor.build())


def final_altitude(traj):
    return traj["quad.position"][:, -1, 2]


def gps_spread(traj):
    """Standard deviation of the (held) GPS altitude error over the run."""
    err = traj["quad.gps.position"][:, :, 2] - traj["quad.position"][:, :, 2]
    return err.std(axis=1)


METRICS = {"final_z": final_altitude, "gps_sd": gps_spread}


@dataclass(frozen=True)
class Sabotage:
    """A metric that misbehaves in the chunk starting at run `first`: `mode="kill"` SIGKILLs
    its worker process once, "raise_once" raises once, "raise" always (markers in `folder`)."""

    folder: str
    first: int
    mode: str

    def __call__(self, traj):
        if int(traj.seeds[0]) == self.first:
            marker = Path(self.folder) / f"{self.mode}-{self.first}"
            if self.mode == "raise" or not marker.exists():
                marker.write_text(str(os.getpid()))
                if self.mode == "kill":
                    os.kill(os.getpid(), signal.SIGKILL)
                raise RuntimeError(f"sabotaged chunk at run {self.first}")
        return np.zeros(traj.batch)


def altitude_hold(t, sim):
    """Closed loop on the chunk's BatchSim: every copy climbs 1 m whatever its mass."""
    z, vz = sim.state["quad.position"][:, 2], sim.state["quad.velocity"][:, 2]
    thrust = quadrotor.MASS * (quadrotor.G + 6.0 * (ALTITUDE + 1.0 - z) - 4.0 * vz)
    u = np.clip(np.sqrt(np.maximum(thrust, 0.0) / (4 * quadrotor.MAX_THRUST)), 0.0, 1.0)
    return {f"quad.m{k}.throttle": u for k in range(1, 5)}
