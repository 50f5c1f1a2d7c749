"""ArduPilot's own vehicles flown by the real ArduPilot, from the SDF alone (issue 24): the zoo's
iris_with_ardupilot by ArduCopter with ArduPilot's copter.parm + gazebo-iris.parm, and
zephyr_with_ardupilot by ArduPlane with gazebo-zephyr.parm (the files ArduPilot's
sim_vehicle.py loads for its gazebo-iris and gazebo-zephyr frames), each a scenario of
`manta sitl MODEL.sdf --scenario S.toml --ardupilot BIN --defaults ...`: take off, a mission,
land, judged on manta's truth; then ArduPilot's own DataFlash log of the flight beside that
truth (`bridge.compare`, issue 25 item 4). And examples/plane_crosswind.toml (issue 25 item 2)
flown for real.

Skipped without the binaries (MANTA_ARDUCOPTER / MANTA_ARDUPLANE: tests/support/peers.py names
the waf build) or without the zoo (MANTA_SDF_ZOO or GAZEBO_MODEL_PATH holding ardupilot_gazebo's
models). ArduPilot instances 1-3 (this engineer's 0-9: JSON UDP 9012-9032, MAVLink TCP
5770-5790); a fresh work folder each (ArduPilot's first boot writes eeprom.bin there)."""
from __future__ import annotations

import os
import re
import socket
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from peers import require

ROOT = Path(__file__).resolve().parents[3]
EXAMPLES = ROOT / "examples"
ZOO_HINT = ("set MANTA_SDF_ZOO to a folder holding a clone of ArduPilot/ardupilot_gazebo "
            "(git clone --depth 1 https://github.com/ArduPilot/ardupilot_gazebo), or put its "
            "models/ folder on GAZEBO_MODEL_PATH")

IRIS_MISSION = """
    name = "iris_with_ardupilot_square"
    autopilot = "ardupilot"
    speed = "max"
    timeout = 300
    arm_after = 20                        # s: ArduCopter's EKF settles and finds its origin

    [[mission]]
    kind = "takeoff"
    alt = 10
    [[mission]]
    kind = "waypoint"
    north = 20
    east = 0
    alt = 10
    [[mission]]
    kind = "waypoint"
    north = 20
    east = 20
    alt = 10
    [[mission]]
    kind = "waypoint"
    north = 0
    east = 20
    alt = 10
    [[mission]]
    kind = "waypoint"
    north = 0
    east = 0
    alt = 10
    [[mission]]
    kind = "land"

    [criteria]
    max_path_deviation = 5.0
    landed_within = 3.0
    max_tilt = 35.0
    no_ground_contact_before_landing = true
    max_time = 300.0
"""

ZEPHYR_MISSION = """
    name = "zephyr_with_ardupilot_circuit"
    autopilot = "ardupilot"
    speed = "max"
    timeout = 300
    arm_after = 30

    # the Zephyr starts nose south (its model's -y): take off south, turn east, come back
    # north and land heading north
    [[mission]]
    kind = "takeoff"
    alt = 20
    pitch = 15
    [[mission]]
    kind = "waypoint"
    north = -200
    east = 0
    alt = 25
    [[mission]]
    kind = "waypoint"
    north = -200
    east = 150
    alt = 25
    [[mission]]                           # no land_start: without RTL_AUTOLAND (not in
    kind = "waypoint"                     # gazebo-zephyr.parm) ArduPlane refuses to arm
    north = 50
    east = 150
    alt = 15
    [[mission]]
    kind = "land"
    north = 200
    east = 150

    [criteria]
    max_path_deviation = 100.0
    landed_within = 100.0
    max_tilt = 70.0
    max_time = 300.0
"""


def _zoo(name: str) -> dict[str, str]:
    """The environment with model://name findable, or a skip naming how to fetch it."""
    env = dict(os.environ)
    root = env.get("MANTA_SDF_ZOO")
    extra = [str(Path(root) / "ardupilot_gazebo" / "models")] if root else []
    paths = extra + [p for p in env.get("GAZEBO_MODEL_PATH", "").split(os.pathsep) if p]
    if not any((Path(p) / name).is_dir() for p in paths):
        pytest.skip(f"model://{name} is not here: {ZOO_HINT}")
    env["GAZEBO_MODEL_PATH"] = os.pathsep.join(paths)
    return env


def _checkout(binary: Path, *parm: str) -> list[Path]:
    """ArduPilot's own parameter files beside a build/sitl/bin binary, or the test fails."""
    tools = binary.resolve().parents[3] / "Tools" / "autotest" / "default_params"
    files = [tools / p for p in parm]
    missing = [str(f) for f in files if not f.is_file()]
    if missing:
        pytest.fail(f"{binary} is not in an ardupilot checkout's build/sitl/bin/ (no "
                    f"{', '.join(missing)})", pytrace=False)
    return files


def _free(instance: int) -> None:
    for port, kind in ((9002 + 10 * instance, socket.SOCK_DGRAM),
                       (5760 + 10 * instance, socket.SOCK_STREAM)):
        with socket.socket(socket.AF_INET, kind) as s:
            try:
                s.bind(("127.0.0.1", port))
            except OSError:
                pytest.skip(f"ArduPilot instance {instance}'s port {port} is taken")


def fly(tmp_path: Path, model: str, scenario: str | Path, binary: Path, defaults: list[Path],
        instance: int, env: dict[str, str], timeout_s: float) -> tuple[int, str, Path]:
    """`manta sitl MODEL --scenario S --ardupilot BIN --defaults ...` in tmp_path: (exit
    status, its output, the log folder)."""
    if isinstance(scenario, str):
        path = tmp_path / "scenario.toml"
        path.write_text(textwrap.dedent(scenario), encoding="utf-8")
        scenario = path
    _free(instance)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "manta.cli", "sitl", model, "--scenario", str(scenario),
           "--ardupilot", str(binary), "--defaults", ",".join(str(d) for d in defaults),
           "--instance", str(instance), "--log", str(out), "--no-plot", "--quiet"]
    proc = subprocess.run(cmd, cwd=tmp_path, env=env, capture_output=True, text=True,
                          timeout=timeout_s)
    text = proc.stdout + proc.stderr
    print(text[-6000:])
    return proc.returncode, text, out


def _log_agrees(out: Path, craft: str) -> str:
    """ArduPilot's DataFlash log of the flight against the flight CSV's truth: EKF3 within
    what its (noise-free here) sensors allow."""
    from bridge.compare import compare
    from bridge.compare.cli import newest_log
    logs = [p for p in (out / "autopilots").rglob("*") if p.suffix.lower() == ".bin"]
    assert logs, f"ArduPilot wrote no .BIN log under {out / 'autopilots'}"
    cmp = compare(newest_log(max(logs, key=lambda p: p.stat().st_mtime)),
                  next(out.glob("flight_*.csv")), craft=craft)
    table = cmp.table()
    s = cmp.stats
    assert cmp.t_position[-1] - cmp.t_position[0] > 30.0, "the log covers the flight"
    assert s["  horizontal (m)"].rms < 3.0 and s["  vertical (m)"].rms < 3.0, table
    assert s["velocity (m/s)"].rms < 1.0, table
    assert s["attitude (deg)"].rms < 5.0, table
    return table


def test_an_sdf_vehicle_flies_a_scenario_by_its_own_arducopter_channels(tmp_path, monkeypatch):
    """With no `map`, a scenario's SDF model (here `model://z`, a Zephyr-like wing written
    for the test) flies by ArduPilotPlugin's `<control>` list, as `manta sitl MODEL.sdf`:
    the propeller on SERVO3 over 1100..1900 us; and `model://` is not taken for a path."""
    from bridge.scenario import Flight, FlightOptions, load_scenario
    from tests.manta.sdf.test_ardupilot import zephyr_like
    folder = tmp_path / "models" / "z"
    folder.mkdir(parents=True)
    (folder / "model.sdf").write_text(textwrap.dedent(zephyr_like()).lstrip(), encoding="utf-8")
    (folder / "model.config").write_text("<model><sdf>model.sdf</sdf></model>", encoding="utf-8")
    monkeypatch.setenv("GAZEBO_MODEL_PATH", str(tmp_path / "models"))
    path = tmp_path / "s.toml"
    path.write_text('model = "model://z"\nautopilot = "ardupilot"\n', encoding="utf-8")
    sc = load_scenario(path)
    assert sc.model == "model://z"
    flight = Flight(sc, FlightOptions(instance=4, log=str(tmp_path), backend="vm")).build()
    try:
        codec = flight.lockstep.links[0].codec
        chans = {c.index: (c.name, c.pwm_min, c.pwm_max) for c in codec.mapping.channels}
        assert chans == {2: ("z.propeller.throttle", 1100.0, 1900.0)}
        assert flight.physics.motors == {3: "z.propeller.throttle"}     # SERVO3: motor 3
    finally:
        flight.close()


@pytest.mark.slow
def test_arducopter_flies_the_zoos_iris_with_ardupilot_square_and_lands(tmp_path):
    binary = require("arducopter")
    env = _zoo("iris_with_ardupilot")
    defaults = _checkout(binary, "copter.parm", "gazebo-iris.parm")
    code, text, out = fly(tmp_path, "model://iris_with_ardupilot", IRIS_MISSION, binary,
                          defaults, 1, env, timeout_s=900)
    assert code == 0, text[-4000:]
    assert re.search(r"scenario 'iris_with_ardupilot_square': PASSED", text)
    print(_log_agrees(out, "iris_with_ardupilot"))


@pytest.mark.slow
def test_arduplane_flies_the_zoos_zephyr_with_ardupilot_circuit_and_lands(tmp_path):
    binary = require("arduplane")
    env = _zoo("zephyr_with_ardupilot")
    defaults = _checkout(binary, "gazebo-zephyr.parm")
    code, text, out = fly(tmp_path, "model://zephyr_with_ardupilot", ZEPHYR_MISSION, binary,
                          defaults, 2, env, timeout_s=1200)
    assert code == 0, text[-4000:]
    assert re.search(r"scenario 'zephyr_with_ardupilot_circuit': PASSED", text)
    print(_log_agrees(out, "zephyr_with_ardupilot"))


@pytest.mark.slow
def test_arduplane_flies_the_crosswind_scenario(tmp_path):
    """examples/plane_crosswind.toml as its header gives it: examples/px4_plane.py under
    ArduPlane with its SITL plane.parm and examples/ardupilot_plane.parm, 25 km/h from the
    north with light Dryden turbulence and a gust on the circuit."""
    binary = require("arduplane")
    plane_parm = binary.resolve().parents[3] / "Tools" / "autotest" / "models" / "plane.parm"
    if not plane_parm.is_file():
        pytest.fail(f"{binary} is not in an ardupilot checkout (no {plane_parm})",
                    pytrace=False)
    code, text, out = fly(tmp_path, str(EXAMPLES / "px4_plane.py"),
                          EXAMPLES / "plane_crosswind.toml", binary,
                          [plane_parm, EXAMPLES / "ardupilot_plane.parm"], 3, dict(os.environ),
                          timeout_s=1500)
    assert code == 0, text[-4000:]
    assert "scenario 'plane_crosswind': PASSED" in text
