"""A real PX4 flies examples/px4_plane.py's mission (tests/support/plane_flight.py, PX4
instance 30) and its own ULog is put beside manta's truth: PX4's EKF2 agrees with the truth
within what its sensors allow (GPS and baro noise: metres; attitude: degrees). Skips without a
PX4 SITL build (MANTA_PX4_BUILD, or px4 on PATH: tests/support/peers.py)."""
from __future__ import annotations

import os
import socket

import pytest

pytest.importorskip("pyulog", reason="pip install -e '.[compare]' (pyulog reads PX4's ULog)")

from peers import require  # noqa: E402
from plane_flight import PLANE, fly_mission, port_free  # noqa: E402

from bridge.compare import compare  # noqa: E402
from bridge.compare.cli import home_of, newest_log  # noqa: E402

MAP = PLANE.with_name("px4_plane.toml")
INSTANCE = 30                   # engineer C's PX4 instances are 30-39
HOME = "47.397742,8.545594,0"   # as tests/examples/test_px4_plane_flight.py flies it


@pytest.mark.slow
def test_px4s_own_estimate_of_a_mission_agrees_with_manta_truth(tmp_path):
    build = require("px4")
    if not port_free(4560 + INSTANCE) or not port_free(18570 + INSTANCE, socket.SOCK_DGRAM):
        pytest.skip(f"TCP {4560 + INSTANCE} or UDP {18570 + INSTANCE} is taken")
    r, rows = fly_mission(
        tmp_path, sitl_args=["--map", str(MAP), "--home", HOME, "--port",
                             str(4560 + INSTANCE), "--speed", "max"],
        autopilot=[str(build / "bin" / "px4"), "-d", "-i", str(INSTANCE), "-w",
                   str(tmp_path / "autopilot"), str(build / "etc")],
        env=dict(os.environ, PX4_SIM_MODEL="gazebo-classic_plane"),
        gcs_args=["--instance", str(INSTANCE), "--arm-after", "30"], timeout_s=300)
    assert r["took_off"], f"PX4 said: {r['statustext'][-15:]}"
    cmp = compare(newest_log(tmp_path / "autopilot"), tmp_path / "flight_1.csv",
                  home=home_of(HOME))
    print(cmp.table())
    assert cmp.plot(tmp_path / "estimate.png") is not None
    s = cmp.stats
    assert cmp.t_position[-1] - cmp.t_position[0] > 60.0, "the log covers the flight"
    assert s["  horizontal (m)"].rms < 3.0 and s["  vertical (m)"].rms < 3.0
    assert s["velocity (m/s)"].rms < 1.0
    assert s["attitude (deg)"].rms < 3.0
