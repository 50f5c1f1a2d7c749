"""Scenario files: what they say, and every bad input as one error before anything starts."""
from __future__ import annotations

import math
from pathlib import Path

import pytest

from bridge.scenario import ScenarioError, load_scenario, scenario_from_dict
from bridge.scenario.parse import event_from_dict

ROOT = Path(__file__).resolve().parents[3]
GOOD = """
name = "box"
model = "quad.py"
timeout = 100
[[mission]]
kind = "takeoff"
alt = 5
[[mission]]
kind = "waypoint"
north = 10
east = -2
alt = 6
[[mission]]
kind = "land"
[[events]]
kind = "motor"
at = 20
motor = 3
fraction = 0.25
[[events]]
kind = "dropout"
at = 30
until = 35
sensor = "gps"
[[events]]
kind = "wind"
at = 0
mean = { speed = 10.0, from = 90 }
[criteria]
landed_within = 2.0
max_tilt = 30
"""


def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "s.toml"
    p.write_text(text)
    return p


def problems(tmp_path: Path, text: str) -> list[str]:
    with pytest.raises(ScenarioError) as e:
        load_scenario(write(tmp_path, text))
    assert str(tmp_path / "s.toml") in str(e.value)       # the file is named
    return e.value.problems


def test_a_good_file_reads_as_it_says(tmp_path):
    s = load_scenario(write(tmp_path, GOOD))
    assert s.name == "box" and s.model == str(tmp_path / "quad.py")   # relative to the file
    assert [m.kind for m in s.mission] == ["takeoff", "waypoint", "land"]
    assert (s.mission[1].north, s.mission[1].east, s.mission[1].alt) == (10.0, -2.0, 6.0)
    assert s.mission[2].at_home and s.landing is s.mission[2]
    motor, drop, wind = s.events
    assert (motor.at, motor.values) == (20.0, {"motor": 3, "fraction": 0.25})
    assert drop.until == 35.0 and drop.values == {"sensor": "gps"}
    assert drop.active(30.0) and not drop.active(35.0) and not drop.active(29.9)
    # a wind "from" the east (90 deg) blows toward the west: -x in ENU
    assert wind.values["mean"] == pytest.approx((-10.0, 0.0, 0.0), abs=1e-12)
    assert s.criteria.landed_within == 2.0 and s.criteria.max_tilt == 30.0
    assert s.criteria.must_land and s.timeout == 100.0 and s.speed == "max"


def test_a_model_uri_stays_as_it_is(tmp_path):
    """model://name (an SDF vehicle on GAZEBO_MODEL_PATH / GZ_SIM_RESOURCE_PATH) is not a path
    relative to the file."""
    s = load_scenario(write(tmp_path, GOOD.replace('"quad.py"', '"model://standard_vtol"')))
    assert s.model == "model://standard_vtol"


def test_the_command_lines_model_replaces_the_files(tmp_path):
    s = load_scenario(write(tmp_path, GOOD.replace('model = "quad.py"\n', "")), model="m.py")
    assert s.model == "m.py"
    assert "model: missing" in "\n".join(problems(tmp_path, GOOD.replace('model = "quad.py"\n',
                                                                        "")))


def test_unknown_keys_kinds_and_fields_are_named_with_the_fix(tmp_path):
    text = GOOD.replace('name = "box"', 'name = "box"\ntimout = 3').replace(
        'kind = "dropout"', 'kind = "dropuot"').replace("fraction = 0.25",
                                                       "fraction = 0.25\nmotr = 1")
    out = problems(tmp_path, text)
    assert any(p.startswith("timout: unknown key; did you mean 'timeout'") for p in out), out
    assert any(p.startswith("events[1].kind: 'dropuot' is not one of") and "dropout" in p
               for p in out), out
    assert any(p.startswith("events[0].motr: unknown key; did you mean 'motor'") for p in out)
    assert len(out) == 3            # every problem at once


def test_a_time_outside_the_flight_is_refused(tmp_path):
    out = problems(tmp_path, GOOD.replace("at = 20", "at = 120").replace("until = 35",
                                                                          "until = 25"))
    assert any(p.startswith("events[0].at: 120 s is outside the flight") and "timeout" in p
               for p in out), out
    assert any(p.startswith("events[1].until: 25 s must be after at = 30 s") for p in out), out
    out = problems(tmp_path, GOOD.replace("at = 20", "at = -1"))
    assert any(p.startswith("events[0].at: -1 s is outside the flight") for p in out)


def test_bad_values_are_each_named(tmp_path):
    text = GOOD.replace("fraction = 0.25", "fraction = 1.5").replace(
        'sensor = "gps"', 'sensor = "lidar"').replace("motor = 3", "motor = 0")
    text += '[[events]]\nkind = "gps_jump"\nat = 5\noffset = [1, 2]\n'
    text += '[[events]]\nkind = "imu_noise"\nat = 5\n'
    out = problems(tmp_path, text)
    joined = "\n".join(out)
    assert "events[0].fraction: 1.5 must be <= 1" in joined
    assert "events[0].motor: 0: give the motor's number" in joined
    assert "events[1].sensor: 'lidar' is not one of gps, mag, baro, airspeed" in joined
    assert "events[3].offset: [1, 2]: give three finite numbers" in joined
    assert "events[4].accel: an imu_noise needs accel" in joined


def test_the_mission_order_and_the_criteria_it_allows(tmp_path):
    text = GOOD.replace('[[mission]]\nkind = "land"\n', "").replace(
        '[[mission]]\nkind = "takeoff"\nalt = 5\n',
        '[[mission]]\nkind = "waypoint"\nalt = 5\n[[mission]]\nkind = "takeoff"\n')
    out = problems(tmp_path, text)
    joined = "\n".join(out)
    assert "mission[1].alt: missing: a takeoff needs its altitude" in joined
    assert "mission[1]: the takeoff must be the first item" in joined
    assert "criteria.landed_within: the mission has no land or rtl item" in joined
    text = GOOD.replace('[[mission]]\nkind = "takeoff"', '[[mission]]\nkind = "rtl"\n'
                        '[[mission]]\nkind = "takeoff"')
    assert any("mission[0]: a rtl must be the last item" in p for p in problems(tmp_path, text))


def test_not_toml_and_no_file(tmp_path):
    assert "not valid TOML" in problems(tmp_path, "name = = 3")[0]
    with pytest.raises(ScenarioError, match="no such file"):
        load_scenario(tmp_path / "missing.toml")


def test_what_ardupilot_cannot_be_given(tmp_path):
    text = GOOD.replace('timeout = 100', 'timeout = 100\nautopilot = "ardupilot"')
    text += '[[events]]\nkind = "imu_stuck"\nat = 5\nsensor = "gyro"\naxis = "z"\n'
    text += '[[events]]\nkind = "gps_bias"\nat = 5\ndrift = [0.1, 0, 0]\n'
    joined = "\n".join(problems(tmp_path, text))
    assert "events[3]: imu_stuck: ArduPilot SITL has no stuck IMU axis" in joined
    assert "events[4].drift: ArduPilot's GPS glitch" in joined


def test_the_python_form_and_one_event():
    s = scenario_from_dict({"model": "m.py", "mission": [{"kind": "takeoff", "alt": 3},
                                                         {"kind": "rtl"}],
                            "criteria": {"max_tilt": 20}})
    assert [m.kind for m in s.mission] == ["takeoff", "rtl"] and s.criteria.max_tilt == 20
    e = event_from_dict({"kind": "mag_bias", "at": 2, "bias": [10, 0, 0]}, timeout=50)
    assert e.values["bias"] == (10.0, 0.0, 0.0) and e.at == 2.0
    with pytest.raises(ScenarioError, match="bias: missing"):
        event_from_dict({"kind": "mag_bias"}, timeout=50)
    assert math.isinf(s.criteria.max_time or math.inf)


@pytest.mark.parametrize("name", ["hexa_motor_out.toml", "plane_crosswind.toml"])
def test_the_examples_read(name):
    s = load_scenario(ROOT / "examples" / name)
    assert Path(s.model).exists() and s.mission and s.events
