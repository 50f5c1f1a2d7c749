"""The autopilots' own fixed-wing and VTOL flown by the real PX4 from the SDF alone, each under
its own airframe at its defaults (no parameter set, no map: the model's own actuator map), as
scenarios on manta's truth: PX4-SITL_gazebo-classic's plane_lidar (the plane with the zoo's
lidar, which airframe 1030's FW_LND_USETER 1 needs to land: docs/models.md) under
gazebo-classic_plane, its standard_vtol under gazebo-classic_standard_vtol.

Skips without a PX4 SITL build (MANTA_PX4_BUILD; docs/sitl.md) or the zoo (MANTA_SDF_ZOO, or
GAZEBO_MODEL_PATH holding its models: tests/manta/sdf/conftest.py says how to fetch it). PX4
instances 30 and 31 (engineer W's 30-39). On the project's shared 2-core machine (load 15-17)
these ran at 0.1-0.9x real time: give them their wall budget."""
from __future__ import annotations

import os

import numpy as np
import pytest

from peers import require

#: a sea-level field: PX4's TECS altitude reference does not follow the step to the field's
#: altitude before the EKF has its origin (docs/sitl.md, "Fixed-wing")
HOME = [47.397742, 8.545594, 0.0]
ZOO_HINT = ("set MANTA_SDF_ZOO to a folder holding a clone of PX4/PX4-SITL_gazebo-classic: "
            "mkdir -p $MANTA_SDF_ZOO && cd $MANTA_SDF_ZOO && git clone --depth 1 "
            "https://github.com/PX4/PX4-SITL_gazebo-classic")

#: the runway circuit of examples/px4_plane_mission.py (the plane faces east at boot)
PLANE = {
    "name": "zoo_plane", "model": "model://plane_lidar", "autopilot": "px4",
    "airframe": "gazebo-classic_plane", "home": HOME, "speed": "max", "arm_after": 30,
    "timeout": 400,
    "mission": [
        {"kind": "takeoff", "north": 0, "east": 400, "alt": 30},
        {"kind": "loiter", "north": 250, "east": 250, "alt": 40, "time": 30},
        {"kind": "waypoint", "north": 150, "east": -450, "alt": 30},
        {"kind": "land_start"},
        {"kind": "waypoint", "north": 0, "east": -300, "alt": 15},
        {"kind": "land"}],
    # (no landed_within: that needs the plane at rest 2 s after PX4 disarms, and the imported
    # wheels, manta's default contact without the SDF's <surface> friction, still roll at ~3 m/s)
    "criteria": {"max_tilt": 60, "no_ground_contact_before_landing": True},
}

#: multicopter takeoff, transition, a fixed-wing loiter, back-transition, land at home
VTOL = {
    "name": "zoo_standard_vtol", "model": "model://standard_vtol", "autopilot": "px4",
    "airframe": "gazebo-classic_standard_vtol", "home": HOME, "speed": "max",
    "arm_after": 10, "timeout": 420,
    "mission": [
        {"kind": "takeoff", "alt": 20},
        {"kind": "transition_fw"},
        {"kind": "waypoint", "north": 0, "east": 400, "alt": 30},
        {"kind": "loiter", "north": 300, "east": 400, "alt": 30, "time": 30},
        {"kind": "waypoint", "north": 100, "east": 0, "alt": 30},
        {"kind": "transition_mc"},
        {"kind": "land"}],
    "criteria": {"landed_within": 30, "max_tilt": 60,
                 "no_ground_contact_before_landing": True},
}


@pytest.fixture(autouse=True)
def _zoo(monkeypatch):
    root = os.environ.get("MANTA_SDF_ZOO")
    models = [p for p in os.environ.get("GAZEBO_MODEL_PATH", "").split(os.pathsep) if p]
    if root:
        models.insert(0, os.path.join(root, "PX4-SITL_gazebo-classic", "models"))
    if not any(os.path.isdir(os.path.join(m, "plane_lidar")) for m in models):
        pytest.skip(f"needs the SDF zoo: {ZOO_HINT}")
    monkeypatch.setenv("GAZEBO_MODEL_PATH", os.pathsep.join(models))


@pytest.mark.slow
def test_px4_flies_the_zoo_plane_off_the_runway_around_its_circuit_and_lands_it(manta_flight):
    build = require("px4")
    flight = manta_flight(PLANE, instance=30, px4=build)
    result = flight.wait(timeout_s=3600)          # wall seconds: 0.1-0.9x real time here
    assert result.passed, result.summary()
    pos = flight.truth("plane_lidar.position")
    vel = flight.truth("plane_lidar.velocity")
    t = flight.times
    flying = t > flight.watch.armed_at
    assert pos[flying, 2].max() > 30.0, "climbed to the loiter"
    # down on the runway at the end, on its wheels (back at its start height), on the centre
    # line (east-west through home), down the runway from the landing point, rolling out
    assert abs(pos[-1, 2] - pos[0, 2]) < 0.1 and abs(pos[-1, 1]) < 5.0
    assert 0.0 < pos[-1, 0] < 200.0 and np.linalg.norm(vel[-1]) < 5.0
    # the final approach from 300 m west at 15 m: on the centre line below 10 m (the takeoff
    # rolled east from home: only the final is west of it that low)
    final = flying & (pos[:, 2] - pos[0, 2] < 10.0) & (pos[:, 0] < 0.0)
    assert final.any() and np.abs(pos[final, 1]).max() < 5.0
    messages = " ".join(m for _, m in flight.watch.messages)
    assert "abort" not in messages.lower() and "Holding" not in messages, messages


@pytest.mark.slow
def test_px4_flies_the_zoo_vtol_up_over_to_wings_around_a_loiter_and_back_down(manta_flight):
    build = require("px4")
    flight = manta_flight(VTOL, instance=31, px4=build)
    result = flight.wait(timeout_s=3600)
    assert result.passed, result.summary()
    vel = flight.truth("standard_vtol.velocity")
    speed = np.linalg.norm(vel[:, :2], axis=1)
    # on its wings: faster than the multicopter ever flies here (MPC_XY_VEL_MAX 12 m/s)
    assert speed.max() > 14.0
    messages = " ".join(m for _, m in flight.watch.messages)
    assert "quadchute" not in messages.lower(), messages
