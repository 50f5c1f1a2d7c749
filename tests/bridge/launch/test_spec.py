"""What each autopilot instance is started with: PX4's command line, environment, ports; ArduPilot's
JSON backend options (bridge/launch/spec.py)."""
from __future__ import annotations

from pathlib import Path

import pytest

from bridge.launch import ardupilot_specs, px4_airframe, px4_specs


def test_px4_instance_runs_with_its_number_folder_model_and_ports(tmp_path):
    (s10, s11) = px4_specs(tmp_path / "build", airframe="10040_sihsim_quadx", instances=(10, 11))
    assert s10.argv == (str(tmp_path / "build/bin/px4"), "-i", "10", "-d", "-w", "px4_10",
                        str(tmp_path / "build/etc"))
    assert s10.env["PX4_SIM_MODEL"] == "sihsim_quadx" and s10.folder == "px4_10"
    assert (s10.sim_port, s11.sim_port) == (4570, 4571)
    assert {(p.proto, p.port) for p in s11.binds} == {("udp", 18581), ("udp", 14591),
                                                        ("udp", 14291)}
    assert s10.link == "udpout:127.0.0.1:18580" and s10.mavlink == "udpin:0.0.0.0:14550"


def test_px4_build_may_be_given_as_its_program(tmp_path):
    (s,) = px4_specs(tmp_path / "b" / "bin" / "px4")
    assert s.argv[0] == str(tmp_path / "b/bin/px4") and s.argv[-1] == str(tmp_path / "b/etc")
    assert s.index == 0 and s.env["PX4_SIM_MODEL"] == "none_iris"


@pytest.mark.parametrize("bad", ["none iris", "", "../x"])
def test_a_bad_airframe_name_is_refused_with_the_fix(bad):
    with pytest.raises(ValueError, match="airframe name such as none_iris"):
        px4_airframe(bad)


@pytest.mark.parametrize("instances", [(), (3, 3), (-1,), (300,)])
def test_instance_numbers_must_be_distinct_and_in_range(instances, tmp_path):
    with pytest.raises(ValueError, match="distinct instance numbers"):
        px4_specs(tmp_path, instances=instances)


def test_ardupilot_instance_flies_the_json_backend_in_its_own_folder(tmp_path):
    parm = tmp_path / "a.parm"
    (s,) = ardupilot_specs("arducopter", instances=(12,), defaults=[parm, "b.parm"],
                           speedup=100.0, home="47.4,8.5,488")
    assert s.argv[1:] == ("--model", "JSON:127.0.0.1", "-I", "12", "--speedup", "100",
                          "--home", "47.4,8.5,488,0",
                          "--defaults", f"{parm},{Path('b.parm').resolve()}")
    assert Path(s.argv[0]).is_absolute() and s.folder == "ardupilot_12"
    assert s.sim_port == 9122 and s.link == "tcp:127.0.0.1:5880"
    assert s.mavlink == "tcp:127.0.0.1:5882"
    assert {p.port for p in s.binds} == {5880, 5882, 5883}


def test_ardupilot_on_its_own_physics_has_no_json_port():
    (s,) = ardupilot_specs("arducopter", model="quad")
    assert s.sim_port == 0 and "--speedup" not in s.argv and "--home" not in s.argv
