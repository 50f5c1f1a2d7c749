"""A real ArduPlane flies examples/px4_plane.py through `manta sitl --autopilot ardupilot`
(the JSON backend, examples/ardupilot_plane.toml, ArduPlane's own frame rate, its SITL defaults
for a plain plane, Tools/autotest/models/plane.parm, and examples/ardupilot_plane.parm): a
takeoff from the runway, a loiter, a circuit and a landing, driven by
examples/px4_plane_mission.py, the commands of docs/sitl.md. One flight, shared by the tests;
each checks manta's truth, not only what ArduPlane says. Skips without an ArduPlane SITL binary
(MANTA_ARDUPLANE, or arduplane on PATH: tests/support/peers.py)."""
from __future__ import annotations

import math
import os
import socket

import numpy as np
import pytest
from peers import require
from plane_flight import (PLANE, assert_landed, assert_took_off_and_flew_the_mission, fly_mission,
                          port_free)

MAP = PLANE.with_name("ardupilot_plane.toml")
PARAMS = PLANE.with_name("ardupilot_plane.parm")
INSTANCE = 3                    # -I 3: JSON UDP 9032, ground station TCP 5790


@pytest.fixture(scope="module")
def flight(tmp_path_factory):
    """One mission flown by ArduPlane: (the ground station's summary, manta's flight log)."""
    binary = require("arduplane").resolve()   # MANTA_ARDUPLANE, then arduplane on PATH
    defaults = binary.parents[3] / "Tools" / "autotest" / "models" / "plane.parm"
    if not defaults.is_file():
        pytest.fail(f"{binary} is not in an ardupilot checkout's build/sitl/bin/ (no "
                    f"{defaults}): point MANTA_ARDUPLANE at the arduplane that checkout built",
                    pytrace=False)
    if not port_free(9002 + 10 * INSTANCE, socket.SOCK_DGRAM) or not port_free(
            5760 + 10 * INSTANCE):
        pytest.skip(f"ArduPilot instance {INSTANCE}'s ports are taken")
    return fly_mission(
        tmp_path_factory.mktemp("arduplane"),
        sitl_args=["--autopilot", "ardupilot", "--map", str(MAP), "--port",
                   str(9002 + 10 * INSTANCE), "--speed", "max"],
        autopilot=[str(binary), "--model", "JSON:127.0.0.1", "--speedup", "5", "-I",
                   str(INSTANCE), "--defaults", f"{defaults},{PARAMS}"],
        env=dict(os.environ), gcs_args=["--autopilot", "ardupilot", "--instance", str(INSTANCE)],
        timeout_s=600)          # ~80 s wall at --speedup 5 when it lands


def column(rows: list[dict], name: str) -> list[float]:
    return [float(row[name]) for row in rows]


@pytest.mark.slow
def test_arduplane_takes_the_plane_off_the_runway_and_flies_its_mission(flight):
    r, rows = flight
    assert_took_off_and_flew_the_mission(r, rows, loiter_item=2)   # item 0: ArduPilot's home
    # manta's truth: a takeoff run along the runway (east, the heading it stands at), wheels
    # on the ground until the plane has flying speed
    up, east, north = column(rows, "plane.up"), column(rows, "plane.east"), column(rows,
                                                                                 "plane.north")
    lift_off = next(i for i, u in enumerate(up) if u > 1.0)
    assert east[lift_off] > 5.0 and abs(north[lift_off]) < 0.2 * east[lift_off]
    assert math.hypot(float(rows[lift_off]["plane.v_east"]),
                      float(rows[lift_off]["plane.v_north"])) > 8.0


@pytest.mark.slow
def test_arduplane_reads_its_airspeed_from_the_velocity(flight):
    """ArduPlane's JSON backend makes its airspeed from the velocity (no wind here): the
    fastest airspeed it reported is manta's fastest truth speed."""
    r, rows = flight
    truth = max(math.hypot(float(x["plane.v_east"]), float(x["plane.v_north"]),
                           float(x["plane.v_up"])) for x in rows)
    assert r["max_airspeed"] == pytest.approx(truth, abs=1.0)


@pytest.mark.slow
def test_arduplane_lands_the_plane_on_the_runway(flight):
    """ArduPlane says it flared, landed and disarmed, and manta's truth agrees: it touched
    down near the landing point (home, eastbound at the end of a 300 m final) on the
    centreline and stayed down (no hop), wings level, and ends as it stood before the flight
    (on its wheels: the same height and nose-down attitude), stopped, on the runway."""
    r, rows = flight
    assert_landed(r, rows)
    why = f"ArduPlane said: {r['statustext'][-15:]}"
    assert any(t.startswith("Flare") for t in r["statustext"]), why
    up, east, north, roll, pitch, t = (np.array(column(rows, k)) for k in (
        "plane.up", "plane.east", "plane.north", "plane.roll_deg", "plane.pitch_deg", "time_us"))
    top = int(np.argmax(up))
    touchdown = top + int(np.flatnonzero(up[top:] < 0.3)[0])
    assert -60.0 < east[touchdown] < 100.0 and abs(north[touchdown]) < 5.0
    assert up[touchdown:].max() < 0.5, "a hop"
    assert np.abs(roll[touchdown:]).max() < 10.0 and np.abs(pitch[touchdown:]).max() < 15.0
    standing = int(np.searchsorted(t, 60e6))       # a minute on the runway before the arming
    assert up[-1] == pytest.approx(up[standing], abs=0.01), "on its wheels"
    assert pitch[-1] == pytest.approx(pitch[standing], abs=1.0) and abs(roll[-1]) < 3.0
    end = rows[-1]
    assert math.hypot(float(end["plane.v_east"]), float(end["plane.v_north"])) < 0.3
    assert -60.0 < east[-1] < 150.0 and abs(north[-1]) < 5.0, "on the runway"
