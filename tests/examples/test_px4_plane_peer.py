"""examples/px4_plane.py under a peer process speaking PX4's side (px4_plane_peer.py): the
airspeed PX4 reads from HIL_SENSOR diff_pressure, and the surface mapping of airframe
1030_gazebo-classic_plane (examples/px4_plane.toml): which channel moves which surface, by how
much and which way the plane then turns."""
from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from peer_process import collect, start_sitl

import px4_plane
from bridge.px4.assemble import px4_lockstep
from bridge.core.scheduler import close
from bridge.maps.mapping import infer_mappings, load_map
from bridge.core.report import Collect
from bridge.steppers import SimStepper

PEER = Path(__file__).resolve().parents[1] / "support" / "px4_plane_peer.py"
MAP = Path(px4_plane.__file__).with_name("px4_plane.toml")
TAKEOFF = 260               # ticks of 4 ms at throttle 0.35: off the runway and climbing
PULSE = 25                  # ticks of one surface command after that


@pytest.fixture(scope="module")
def plane():
    stepper = SimStepper.from_world(px4_plane.build(), dt_us=4000, seed=1)
    mappings = infer_mappings(stepper.signals, overrides=load_map(str(MAP)))
    ls = px4_lockstep(stepper, mappings=mappings, port=0, reporter=Collect())
    yield ls
    close(ls)


def fly(ls, *sets: str, ticks: int = TAKEOFF + PULSE) -> tuple[dict, dict]:
    """One session: take off at throttle 0.35, then hold `sets` (CH=VALUE) from TAKEOFF on;
    the peer's summary and the model's values at the end."""
    args = ["--ticks", str(ticks), "--throttle", "0.35", "--from-tick", str(TAKEOFF)]
    for s in sets:
        args += ["--set", s]
    proc = subprocess.Popen([sys.executable, str(PEER), "--port",
                             str(ls.links[0].transport.port), *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    (summary,) = ls.serve(1, connect_timeout_s=60)
    assert "peer gone" in summary.reason
    return collect(proc, 60), dict(ls.stepper.sim.state)


def test_the_mapping_is_the_airframes():
    m = infer_mappings(SimStepper.from_world(px4_plane.build(noise=False)).signals,
                       overrides=load_map(str(MAP)))[0]
    assert {a.index: (a.name, a.lo, a.hi) for a in m.actuators} == px4_plane.ACTUATORS
    assert m.airspeed == "plane.airspeed.airspeed"
    assert m.rangefinder == "plane.lidar.distance"


def test_px4_reads_the_true_airspeed_from_diff_pressure(plane):
    r, _ = fly(plane, ticks=TAKEOFF)
    assert r["sensor"] == TAKEOFF and r["with_diff_pressure"] == TAKEOFF, \
        "every HIL_SENSOR carries diff_pressure with its fields_updated bit"
    tas = np.array(r["airspeed"])
    truth = np.array([np.nan if t is None else t for t in r["truth_speed"]])
    # at rest it reads the pitot's 1 Pa noise only: |V| = sqrt(2 |dp| / rho), below 5 sigma
    assert np.abs(tas[:15]).max() < np.sqrt(2 * 5.0 / 1.17) and np.abs(tas[:15]).max() > 0
    flying = np.flatnonzero(truth > 5.0)
    assert len(flying) > 40
    # the noise is 1 Pa: about 0.1 m/s at 10 m/s; the pitot also sees only the body-x part
    err = tas[flying] - truth[flying]
    assert abs(err.mean()) < 0.1 and err.std() < 0.2


def test_px4_gets_the_downward_lidar_as_distance_sensor_at_its_rate(plane):
    """DISTANCE_SENSOR, facing down (MAV_SENSOR_ROTATION_PITCH_270), at the lidar's 20 Hz,
    in whole centimetres with a 2 cm noise: the slant range from the lidar (15 cm above the
    centre of mass) to the runway, h / cos(tilt) + 0.15 m for the centre of mass at height h,
    from the truth altitude and attitude PX4 is sent (on its wheels: 30 cm); the tilted and
    out-of-reach readings are the part's own tests."""
    r, _ = fly(plane, ticks=TAKEOFF)
    ranges = r["ranges"]
    assert len(ranges) == pytest.approx(TAKEOFF * 0.004 * px4_plane.LIDAR_RATE, abs=1)
    assert {(x["orientation"], x["min_cm"], x["max_cm"], x["quality"]) for x in ranges} == \
        {(25, 6, 3500, 100)}
    runway = 488.0 + px4_plane.GROUND_Z         # the bridge's default home altitude
    seen = [x for x in ranges if x["alt"] is not None]
    assert len(seen) > len(ranges) - 3
    mount = px4_plane.LIDAR_AT[2]
    err = np.array([x["cm"] / 100 - ((x["alt"] - runway) / x["cos_tilt"] + mount)
                    for x in seen])
    assert abs(err.mean()) < 0.01 and err.std() < 0.035
    assert ranges[0]["cm"] == pytest.approx(30, abs=6)


@pytest.mark.parametrize("channels, gyro_axis, sign", [
    (("5=-0.15", "6=0.15"), 0, +1),     # left aileron TE down, right TE up: roll right
    (("7=0.3",), 1, +1),                # elevator TE up: nose up
    (("2=0.4",), 2, +1),                # rudder TE right: yaw right
])
def test_each_channel_moves_its_surface_and_turns_the_plane_the_airframes_way(
        plane, channels, gyro_axis, sign):
    base, _ = fly(plane)
    moved, values = fly(plane, *channels, "3=0.9", "8=0.9")     # the flaps: not modelled
    surfaces = {2: "rudder", 5: "left_aileron", 6: "right_aileron", 7: "elevator"}
    commanded = {int(c.split("=")[0]): float(c.split("=")[1]) for c in channels}
    for ch, name in surfaces.items():
        # the servo's reference after PULSE ticks of 4 ms at its bandwidth (no slew limit hit)
        tau = 1 / (2 * math.pi * px4_plane.SERVO["bandwidth"])
        want = commanded.get(ch, 0.0) * (1 - math.exp(-PULSE * 0.004 / tau))
        assert float(values[f"plane.{name}.reference"]) == pytest.approx(want, abs=1e-3), name
    # PX4's FRD body rates: the commanded turn (the sessions share their noise: the
    # difference is the response alone; a sign error reads as large the other way)
    d = np.array(moved["gyro"])[-10:, gyro_axis] - np.array(base["gyro"])[-10:, gyro_axis]
    assert sign * d.mean() > 0.01, d


def test_manta_sitl_flies_the_plane_and_logs_airspeed_and_surfaces(tmp_path):
    """The documented command, end to end: `manta sitl examples/px4_plane.py --map
    examples/px4_plane.toml` against the PX4-side peer; the flight log and its plot."""
    sitl, port, lines = start_sitl(str(Path(px4_plane.__file__)), "--map", str(MAP), "--port",
                                   "0", "--speed", "max", "--sessions", "1", "--log",
                                   str(tmp_path), "--quiet")
    peer = subprocess.Popen([sys.executable, str(PEER), "--port", str(port), "--ticks",
                             "400", "--throttle", "0.35", "--from-tick", "300", "--set", "7=0.2"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    r = collect(peer, 120)
    _, err = sitl.communicate(timeout=120)
    text = "".join(lines)
    assert "airspeed              <- plane.airspeed.airspeed" in text
    assert "controls[7] -> plane.elevator.deflection_cmd  (clamped to [-1, 1])" in text
    assert sitl.returncode == 0, err
    assert r["sensor"] == 400 and r["with_diff_pressure"] == 400
    rows = (tmp_path / "flight_1.csv").read_text().splitlines()
    header = rows[0].split(",")
    assert "plane.airspeed" in header and "plane.controls[7]" in header
    last = dict(zip(header, rows[-1].split(",")))
    assert float(last["plane.airspeed"]) > 5.0 and float(last["plane.controls[7]"]) == 0.2
    assert (tmp_path / "flight_1.png").exists()
