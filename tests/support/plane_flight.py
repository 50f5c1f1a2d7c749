"""A real autopilot flies examples/px4_plane.py through `manta sitl`, driven by the ground
station examples/px4_plane_mission.py: the three processes of docs/sitl.md's fixed-wing section,
and the checks both autopilots' flights share (tests/examples/test_px4_plane_flight.py,
tests/examples/test_px4_plane_arduplane_flight.py)."""
from __future__ import annotations

import csv
import math
import socket
import subprocess
import sys
from pathlib import Path

from peer_process import collect, start_sitl, stop

ROOT = Path(__file__).resolve().parents[2]
PLANE = ROOT / "examples" / "px4_plane.py"
MISSION = ROOT / "examples" / "px4_plane_mission.py"


def port_free(port: int, kind: int = socket.SOCK_STREAM) -> bool:
    with socket.socket(socket.AF_INET, kind) as s:
        try:
            s.bind(("127.0.0.1", port))
            return True
        except OSError:
            return False


def fly_mission(folder: Path, *, sitl_args: list[str], autopilot: list[str], env: dict,
                gcs_args: list[str], timeout_s: float) -> tuple[dict, list[dict]]:
    """`manta sitl examples/px4_plane.py *sitl_args` (one session, logged in `folder`), the
    autopilot process (its output in folder/autopilot.log, its files in folder/autopilot),
    then the ground station until it ends: (its summary, the flight log's rows)."""
    sitl, _, _ = start_sitl(str(PLANE), *sitl_args, "--sessions", "1", "--log", str(folder),
                            "--quiet")
    work = folder / "autopilot"
    work.mkdir()
    with open(folder / "autopilot.log", "w") as log:
        ap = subprocess.Popen(autopilot, cwd=work, env=env, stdout=log,
                              stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL)
        try:
            gcs = subprocess.Popen([sys.executable, str(MISSION), *gcs_args, "--timeout",
                                    str(timeout_s)], stdout=subprocess.PIPE,
                                   stderr=subprocess.PIPE, text=True)
            summary = collect(gcs, timeout_s + 60)
        finally:
            stop(ap, timeout_s=5.0)     # ArduPlane in lockstep may not act on SIGTERM
            try:
                sitl.communicate(timeout=60)
            except subprocess.TimeoutExpired:
                sitl.kill()
    with open(folder / "flight_1.csv") as f:
        return summary, list(csv.DictReader(f))


def assert_took_off_and_flew_the_mission(r: dict, rows: list[dict], *, loiter_item: int
                                         ) -> None:
    """Armed, took off to the mission's takeoff altitude and reached its loiter (the
    autopilot's view), and manta's truth agrees: it climbed past 25 m."""
    why = f"the autopilot said: {r['statustext'][-15:]}; modes {r['modes']}"
    assert r["took_off"] and r["max_alt"] > 25.0, why                 # the takeoff to 30 m
    assert loiter_item in r["mission_reached"], why
    assert max(float(row["plane.up"]) for row in rows) > 25.0


def assert_landed(r: dict, rows: list[dict]) -> None:
    """Landed and disarmed (the autopilot's view), and manta's truth agrees: on the runway,
    upright, stopped, within 200 m of the landing point (home; the along-track scatter of a
    fixed-wing landing is tens of metres)."""
    why = f"the autopilot said: {r['statustext'][-15:]}; modes {r['modes']}"
    assert r["landed"] and r["disarmed_after_flight"], why
    end = rows[-1]
    assert abs(float(end["plane.up"])) < 1.0
    assert math.hypot(float(end["plane.east"]), float(end["plane.north"])) < 200.0
    assert abs(float(end["plane.roll_deg"])) < 30.0
    assert math.hypot(float(end["plane.v_east"]), float(end["plane.v_north"])) < 1.0
