"""Mapping inference, explicit overrides and the errors a user sees."""
from __future__ import annotations

import pytest

from bridge.maps.mapping import MappingError, crafts_of, infer_mapping, infer_mappings, load_map
from bridge.steppers.base import Role, Signal

from standin import StandinQuad


def signals(**extra):
    s = dict(StandinQuad().signals)
    s.update(extra)
    return s


def test_inferred_from_the_craft():
    m = infer_mapping(signals())
    assert (m.craft, m.accel, m.gyro, m.mag, m.gps) == (
        "quad", "quad.imu.accel", "quad.imu.gyro", "quad.mag.B", "quad.gps.position")
    assert [(a.index, a.name) for a in m.actuators] == [(i, f"quad.m{i + 1}.throttle")
                                                        for i in range(4)]
    assert m.truth["attitude"] == "quad.attitude" and m.rates["gps"] == 10.0
    assert any("controls[3] -> quad.m4.throttle" in line for line in m.describe())


def test_two_imus_are_ambiguous_and_an_override_resolves_it():
    extra = {n: Signal(n, 3, Role.OUTPUT) for n in ("quad.imu2.accel", "quad.imu2.gyro")}
    with pytest.raises(MappingError, match=r"several IMUs \['quad.imu', 'quad.imu2'\].*imu="):
        infer_mapping(signals(**extra))
    assert infer_mapping(signals(**extra), imu="quad.imu2").accel == "quad.imu2.accel"


def test_missing_pieces_are_all_reported_with_fixes():
    s = {n: v for n, v in signals().items() if not n.startswith(("quad.imu", "quad.mag"))}
    with pytest.raises(MappingError) as e:
        infer_mapping(s)
    text = str(e.value)
    assert len(e.value.problems) == 2
    assert "no IMU" in text and "Add an IMU" in text
    assert "no magnetometer" in text and "mag=None" in text
    m = infer_mapping({**s, **{n: signals()[n] for n in ("quad.imu.accel", "quad.imu.gyro")}},
                      mag=None)
    assert m.mag is None


def test_explicit_actuators_and_bad_names():
    m = infer_mapping(signals(), actuators={0: "quad.m2.throttle", "1": "quad.m1.throttle",
                                            2: {"input": "quad.m3.throttle", "min": 0.0,
                                                "max": 0.5}})
    assert [(a.index, a.name, a.hi) for a in m.actuators] == [
        (0, "quad.m2.throttle", 1.0), (1, "quad.m1.throttle", 1.0), (2, "quad.m3.throttle", 0.5)]
    with pytest.raises(MappingError) as e:
        infer_mapping(signals(), actuators={0: "quad.m1.throtle", 16: "quad.m2.throttle"},
                      gps="quad.gsp")
    text = str(e.value)
    assert "Did you mean ['quad.m1.throttle'" in text
    assert "outside HIL_ACTUATOR_CONTROLS' 0..15" in text
    assert "'quad.gsp.position'" in text


def test_crafts_and_several_crafts():
    s = StandinQuad(crafts=2).signals
    assert crafts_of(s) == ["quad0", "quad1"]
    with pytest.raises(MappingError, match="several crafts"):
        infer_mapping(s)
    maps = infer_mappings(s)
    assert [m.craft for m in maps] == ["quad0", "quad1"]
    assert maps[1].actuators[0].name == "quad1.m1.throttle"


def test_load_map_single_and_multi(tmp_path):
    one = tmp_path / "one.toml"
    one.write_text('imu = "quad.imu"\nmag = "none"\n[actuators]\n0 = "quad.m4.throttle"\n')
    ov = load_map(str(one))
    (m,) = infer_mappings(signals(), overrides=ov)
    assert m.mag is None and [a.name for a in m.actuators] == ["quad.m4.throttle"]
    multi = tmp_path / "multi.toml"
    multi.write_text('[crafts.quad1]\ngps = "none"\n')
    maps = infer_mappings(StandinQuad(crafts=2).signals, overrides=load_map(str(multi)))
    assert maps[0].gps == "quad0.gps.position" and maps[1].gps is None
    bad = tmp_path / "bad.toml"
    bad.write_text('imu_name = "x"\n')
    with pytest.raises(MappingError, match="unknown keys"):
        load_map(str(bad))


def test_a_rangefinder_is_optional_inferred_when_alone_and_overridable(tmp_path):
    assert infer_mapping(signals()).rangefinder is None
    one = {"quad.lidar.distance": Signal("quad.lidar.distance", 1, Role.OUTPUT, rate=50.0)}
    m = infer_mapping(signals(**one))
    assert m.rangefinder == "quad.lidar.distance" and m.rates["rangefinder"] == 50.0
    assert "quad.lidar.distance" in m.read_names()
    two = dict(one, **{"quad.sonar.distance": Signal("quad.sonar.distance", 1, Role.OUTPUT)})
    with pytest.raises(MappingError, match=r"several rangefinders \['quad.lidar.distance', "
                                           r"'quad.sonar.distance'\]. Pass rangefinder="):
        infer_mapping(signals(**two))
    assert infer_mapping(signals(**two), rangefinder="quad.sonar").rangefinder == \
        "quad.sonar.distance"
    assert infer_mapping(signals(**two), rangefinder=None).rangefinder is None
    with pytest.raises(MappingError, match="rangefinder 'quad.nope.distance' must be a output of size 1, but it is absent"):
        infer_mapping(signals(**two), rangefinder="quad.nope")
    f = tmp_path / "map.toml"
    f.write_text('rangefinder = "none"\n')
    (m,) = infer_mappings(signals(**one), overrides=load_map(str(f)))
    assert m.rangefinder is None


# -- map files are data (issue 28 item 4): TOML read, never executed ---------------------------
def test_a_map_file_is_data_never_code(tmp_path):
    """Python in a map file's values stays a string: an unknown name is an error naming the
    file, and nothing the text says is run."""
    from bridge.fleet import load_pilots
    marker = tmp_path / "ran"
    code = f"__import__('pathlib').Path({str(marker)!r}).write_text('x')"
    path = tmp_path / "map.toml"
    path.write_text(f'craft = "quad"\nimu = "{code}"\nautopilot = "{code}"\n'
                    f'[actuators]\n"0" = "{code}"\n')
    overrides = load_map(str(path))
    assert overrides["quad"]["imu"] == code                 # a name like any other
    assert load_pilots(str(path))["quad"]["autopilot"] == code
    with pytest.raises(MappingError, match=r"IMU accel .*is absent"):
        infer_mapping(signals(), "quad", **overrides["quad"])
    not_toml = tmp_path / "map_py.toml"
    not_toml.write_text(f"{code}\n")
    with pytest.raises(MappingError, match=f"{not_toml}: not valid TOML"):
        load_map(str(not_toml))
    assert not marker.exists()


def test_the_map_readers_have_no_way_to_run_code():
    """The modules that read map files call nothing that executes text or unpickles."""
    import ast
    import inspect

    import bridge.fleet
    import bridge.maps.mapping
    runs = {"eval", "exec", "compile", "__import__", "import_module", "exec_module", "run_path",
            "run_module", "loads", "load"}
    for mod in (bridge.maps.mapping, bridge.fleet):
        calls = {node.func.attr if isinstance(node.func, ast.Attribute) else node.func.id
                 for node in ast.walk(ast.parse(inspect.getsource(mod)))
                 if isinstance(node, ast.Call) and isinstance(node.func, (ast.Name, ast.Attribute))}
        # tomllib.load is the one reader; nothing else that runs or unpickles text
        found = {c for c in calls & runs}
        assert found <= {"load"}, (mod.__name__, found)
        assert "pickle" not in inspect.getsource(mod) and "runpy" not in inspect.getsource(mod)
