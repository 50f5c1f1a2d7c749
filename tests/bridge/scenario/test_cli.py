"""`manta sitl MODEL --scenario s.toml` end to end against a fake PX4 that flies missions
(tests/support/mission_peer.py): exit 0 and the JUnit XML, CSV and plot when it passes; exit 2
and every problem, before anything listens, on a bad scenario."""
from __future__ import annotations

import socket
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

import mission_peer
import quadrotor
from peer_process import collect

ROOT = Path(__file__).resolve().parents[3]
QUAD = ROOT / "examples" / "px4_quadrotor.py"
INSTANCE = 21                   # engineer S's PX4 instances: 20-29
SHORT = """
name = "hop"
timeout = 40
arm_after = 0.5
[[mission]]
kind = "takeoff"
alt = 1.5
[[mission]]
kind = "waypoint"
north = 1.5
east = 0
alt = 1.5
[[mission]]
kind = "land"
[[events]]
kind = "gps_jump"
at = 1
until = 2
offset = [0.5, 0, 0]
[criteria]
max_path_deviation = 1.0
landed_within = 0.5
max_tilt = 25
no_ground_contact_before_landing = true
max_time = 35
"""


def sitl(*args: str, timeout: float = 240) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "manta.cli", "sitl", str(QUAD), *args],
                          capture_output=True, text=True, timeout=timeout)


@pytest.mark.slow
def test_a_scenario_flies_passes_and_writes_its_reports(tmp_path):
    scenario = tmp_path / "hop.toml"
    scenario.write_text(SHORT)
    peer = mission_peer.start(4560 + INSTANCE, 18570 + INSTANCE, quadrotor.hover_throttle())
    run = sitl("--scenario", str(scenario), "--port", str(4560 + INSTANCE), "--log",
               str(tmp_path / "out"), "--quiet")
    assert run.returncode == 0, run.stdout + run.stderr
    seen = collect(peer, 30)
    assert "scenario 'hop': PASSED" in run.stdout
    for name in ("mission_completed", "max_path_deviation", "landed_within", "max_tilt",
                 "no_ground_contact_before_landing", "max_time"):
        assert f"PASS {name}" in run.stdout
    # the mission went up the mission protocol, item by item
    assert [row[0] for row in seen["mission"]] == [22, 16, 21]
    assert seen["gcs_messages"]["MISSION_COUNT"] == 1 and seen["landed_disarmed"]
    suite = ET.parse(tmp_path / "out" / "hop.junit.xml").getroot().find("testsuite")
    assert suite.get("tests") == "6" and suite.get("failures") == "0"
    assert (tmp_path / "out" / "flight_1.csv").exists()
    assert (tmp_path / "out" / "flight_1.png").exists()


def test_a_bad_scenario_is_exit_2_before_anything_listens(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(SHORT.replace('kind = "gps_jump"', 'kind = "gps_jmp"').replace(
        "at = 1\n", "at = 99\n").replace("max_tilt = 25", "max_tilt = 25\nmax_tlt = 3"))
    port = 4560 + INSTANCE + 5
    run = sitl("--scenario", str(bad), "--port", str(port), timeout=60)
    assert run.returncode == 2, run.stdout + run.stderr
    err = run.stderr
    assert f"{bad}: 4 problem(s) in the scenario" in err
    assert "events[0].until: 2 s must be after at = 99 s" in err
    assert "events[0].kind: 'gps_jmp' is not one of" in err and "gps_jump" in err
    assert "events[0].at: 99 s is outside the flight" in err
    assert "criteria.max_tlt: unknown key; did you mean 'max_tilt'?" in err
    assert "waiting for" not in run.stdout + err
    with socket.socket() as s:              # nothing was left listening
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        s.bind(("127.0.0.1", port))
        s.listen(1)


def test_a_missing_autopilot_binary_is_exit_2_before_the_model_loads(tmp_path):
    scenario = tmp_path / "hop.toml"
    scenario.write_text(SHORT)
    run = sitl("--scenario", str(scenario), "--px4", str(tmp_path / "no-such-build"),
               "--instance", str(INSTANCE), timeout=60)
    assert run.returncode == 2, run.stdout + run.stderr
    assert "no-such-build" in run.stderr and "waiting for" not in run.stdout
