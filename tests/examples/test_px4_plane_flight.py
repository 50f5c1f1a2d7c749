"""A real PX4 flies examples/px4_plane.py through `manta sitl`: PX4 SITL with
PX4_SIM_MODEL=gazebo-classic_plane (airframe 1030, its defaults) takes off from the runway,
climbs to MIS_TAKEOFF_ALT, loiters, flies a circuit and lands on the mission's NAV_LAND, driven
by the ground station examples/px4_plane_mission.py: the three commands docs/sitl.md gives, in
one flight (about a minute of wall time at --speed max) that every test here reads. Skips
without a PX4 SITL build (MANTA_PX4_BUILD, or px4 on PATH: tests/support/peers.py)."""
from __future__ import annotations

import math
import os
import socket

import numpy as np
import pytest
import px4_plane as P
from peers import require
from plane_flight import (PLANE, assert_landed, assert_took_off_and_flew_the_mission, fly_mission,
                          port_free)

MAP = PLANE.with_name("px4_plane.toml")
INSTANCE = 3                    # PX4 -i 3: simulator TCP 4563, ground station UDP 18573
#: a sea-level field: PX4's TECS altitude reference, started before the EKF has its GPS origin,
#: does not follow the step to the field's altitude but slews to it at FW_T_CLMB_R_SP (3 m/s),
#: 163 s at PX4's default 488 m; at 0 m there is no step (docs/sitl.md)
HOME = "47.397742,8.545594,0"


@pytest.fixture(scope="module")
def px4_flight(tmp_path_factory):
    build = require("px4")          # MANTA_PX4_BUILD, then px4 on PATH
    # the simulator's TCP port is free again once its session has begun; PX4's ground-station
    # UDP port stays bound for the whole flight (a second instance 3 would fly it too)
    if not port_free(4560 + INSTANCE) or not port_free(18570 + INSTANCE, socket.SOCK_DGRAM):
        pytest.skip(f"TCP {4560 + INSTANCE} or UDP {18570 + INSTANCE} is taken (another PX4 "
                    f"instance {INSTANCE}?)")
    folder = tmp_path_factory.mktemp("px4_plane")
    r, rows = fly_mission(
        folder, sitl_args=["--map", str(MAP), "--home", HOME, "--port", str(4560 + INSTANCE),
                           "--speed", "max"],
        autopilot=[str(build / "bin" / "px4"), "-d", "-i", str(INSTANCE), "-w",
                   str(folder / "autopilot"), str(build / "etc")],
        env=dict(os.environ, PX4_SIM_MODEL="gazebo-classic_plane"),
        gcs_args=["--instance", str(INSTANCE), "--arm-after", "30"],
        timeout_s=300)                  # ~60 s of wall time here (~200 s of PX4's)
    return r, rows, folder


@pytest.mark.slow
def test_px4_takes_the_plane_off_the_runway_and_flies_its_mission(px4_flight):
    r, rows, folder = px4_flight
    assert_took_off_and_flew_the_mission(r, rows, loiter_item=1)
    assert (folder / "flight_1.png").exists()


@pytest.mark.slow
def test_px4_lands_the_plane_on_the_runway(px4_flight):
    """PX4 says it landed and disarmed (its view), and manta's truth agrees: the wheels on the
    runway, upright, stopped, down the runway from the landing point (home, eastbound) and on
    its centreline; after the touchdown it never banked a wing tip onto the runway."""
    r, rows, _ = px4_flight
    assert_landed(r, rows)
    why = f"PX4 said: {r['statustext'][-15:]}"
    assert "Landing detected\t" in r["statustext"] and not any(
        "Holding" in t or "abort" in t.lower() for t in r["statustext"]), why
    east, north, up, roll, pitch, ve, vn, armed = (
        np.array([float(row[f"plane.{k}"]) for row in rows])
        for k in ("east", "north", "up", "roll_deg", "pitch_deg", "v_east", "v_north", "armed"))
    end = rows[-1]
    assert float(end["plane.up"]) == pytest.approx(-px4_plane_wheel_height(), abs=0.01), \
        "on its wheels"
    assert float(end["plane.pitch_deg"]) == pytest.approx(math.degrees(P.GROUND_PITCH), abs=1.0)
    assert abs(float(end["plane.roll_deg"])) < 3
    assert math.hypot(ve[-1], vn[-1]) < 0.3 and not armed[-1]
    assert 0.0 < east[-1] < 150.0 and abs(north[-1]) < 5.0, "down the runway, on it"
    # the touchdown: the first time after the flight's highest point that it came down to
    # 0.3 m; from then on it stayed on the runway (no hop: it lands on its mains, behind the
    # centre of mass, and they pitch it down onto its nose wheel), wings level
    touchdown = int(np.argmax(up)) + int(np.flatnonzero(up[np.argmax(up):] < 0.3)[0])
    assert -50.0 < east[touchdown] < 100.0 and abs(north[touchdown]) < 5.0
    assert up[touchdown:].max() < 0.5
    assert np.abs(roll[touchdown:]).max() < 10.0 and np.abs(pitch[touchdown:]).max() < 15.0


def px4_plane_wheel_height() -> float:
    """How far the plane's origin sits below where it starts (2 cm over the runway) when it
    stands on its wheels, nose down at GROUND_PITCH."""
    x_main = P.WHEELS[1][1]
    p = P.GROUND_PITCH
    return -(P.GROUND_Z - x_main * math.sin(p) - P.WHEEL_Z * math.cos(p))
