"""A real ArduPlane flies examples/px4_plane.py's mission (tests/support/plane_flight.py,
ArduPilot instance 30) and its own DataFlash log is put beside manta's truth: EKF3 agrees with
the truth within what its sensors allow. Skips without an ArduPlane SITL binary
(MANTA_ARDUPLANE, or arduplane on PATH: tests/support/peers.py)."""
from __future__ import annotations

import os
import socket

import pytest
from peers import require
from plane_flight import PLANE, fly_mission, port_free

from bridge.compare import compare
from bridge.compare.cli import newest_log

MAP = PLANE.with_name("ardupilot_plane.toml")
PARAMS = PLANE.with_name("ardupilot_plane.parm")
INSTANCE = 30                   # engineer C's instances: JSON UDP 9302, ground station TCP 6060


@pytest.mark.slow
def test_arduplanes_own_estimate_of_a_mission_agrees_with_manta_truth(tmp_path):
    binary = require("arduplane").resolve()
    defaults = binary.parents[3] / "Tools" / "autotest" / "models" / "plane.parm"
    if not defaults.is_file():
        pytest.fail(f"{binary} is not in an ardupilot checkout's build/sitl/bin/ (no "
                    f"{defaults})", pytrace=False)
    if not port_free(9002 + 10 * INSTANCE, socket.SOCK_DGRAM) or not port_free(
            5760 + 10 * INSTANCE):
        pytest.skip(f"ArduPilot instance {INSTANCE}'s ports are taken")
    r, _ = fly_mission(
        tmp_path, sitl_args=["--autopilot", "ardupilot", "--map", str(MAP), "--port",
                             str(9002 + 10 * INSTANCE), "--speed", "max"],
        autopilot=[str(binary), "--model", "JSON:127.0.0.1", "--speedup", "5", "-I",
                   str(INSTANCE), "--defaults", f"{defaults},{PARAMS}"],
        env=dict(os.environ), gcs_args=["--autopilot", "ardupilot", "--instance",
                                        str(INSTANCE)], timeout_s=600)
    assert r["took_off"], f"ArduPlane said: {r['statustext'][-15:]}"
    cmp = compare(newest_log(tmp_path / "autopilot"), tmp_path / "flight_1.csv")
    print(cmp.table())
    s = cmp.stats
    assert cmp.t_position[-1] - cmp.t_position[0] > 60.0, "the log covers the flight"
    assert s["  horizontal (m)"].rms < 3.0 and s["  vertical (m)"].rms < 3.0
    assert s["velocity (m/s)"].rms < 1.0
    assert s["attitude (deg)"].rms < 3.0
