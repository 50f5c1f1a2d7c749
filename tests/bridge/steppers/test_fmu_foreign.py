"""FMUs the project did not export, flown against the PX4 and ArduPilot peer processes.

Each foreign FMU (tests/support/foreign_fmus.py, built once per session with pythonfmu) wraps the
FMU manta exported of the example quadrotor behind other names, frames, units and attitude
forms. Flown with its signal map, the autopilot must see what it sees from the manta FMU
itself: every decoded HIL_SENSOR / HIL_GPS / HIL_STATE_QUATERNION field and every JSON reply
number equal to float precision (float32: one unit in the last place; integers: one count).
"""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from peer_process import collect

from bridge.maps import convert
from bridge.ardupilot.assemble import ardupilot_lockstep
from bridge.ardupilot.channels import infer_ardupilot_mappings
from bridge.ardupilot.codec import ArduPilotOptions
from bridge.px4.assemble import px4_lockstep
from bridge.core.scheduler import close
from bridge.cli import main as sitl_main
from bridge.maps.guess import guess_signal_map
from bridge.maps.mapping import MappingError, infer_mappings, read_map, resolve_model
from bridge.core.report import Collect
from bridge.core.scheduler import LockstepOptions
from bridge.steppers import FmuStepper

import foreign_fmus as ff
from px4_testkit import _FMU_CACHE, _fmu_model

AP_PEER = Path(__file__).resolve().parents[2] / "support" / "ap_peer.py"
SEED = 7
TICKS = 400


@pytest.fixture(scope="session")
def foreign(fmu_dir, tmp_path_factory):
    """{variant: FMU path} plus the manta FMU ("manta") and the hover throttle ("hover")."""
    pytest.importorskip("pythonfmu", reason="a test dependency: pip install -e '.[test]'")
    model = _fmu_model(fmu_dir)
    inner = _FMU_CACHE["path"]
    folder = tmp_path_factory.mktemp("foreign_fmus")
    out = {v: ff.build_foreign(folder, inner=inner, variant=v, inner_step=0.004)
           for v in ("manta_outputs", "ned", "enu_dcm")}
    for v in ff.MAPS:
        (folder / f"{v}.toml").write_text(ff.MAPS[v])
        (folder / f"{v}_ardupilot.toml").write_text(ff.ardupilot_map(v))
    return {**out, "manta": inner, "hover": model.hover, "folder": folder}


@pytest.fixture
def steppers():
    made = []

    def make(path, **kw):
        s = FmuStepper(str(path), **kw)
        made.append(s)
        return s

    yield make
    for s in made:
        s.close()


def _seed(path: Path, foreign) -> dict:
    return {"noise_seed": SEED} if path == foreign["manta"] else {"seed": SEED}


# -- PX4 ---------------------------------------------------------------------------------------
def _fly_px4(stepper, mappings, dump: Path, hover: float, sessions: int = 1):
    """Fly against the PX4 peer: motors off for 20 ticks (the first answer lands at tick 0 or 1
    depending on the wall clock; lockstep from then on), then 5 % above hover throttle."""
    rep = Collect()
    # every session from the initial state (the world otherwise keeps flying between sessions)
    ls = px4_lockstep(stepper, mappings=mappings, port=0, seed=SEED, reporter=rep,
                      lockstep=LockstepOptions(reset_on_reconnect=True))
    port = ls.links[0].transport.port
    results = []
    try:
        for k in range(sessions):
            path = dump.with_name(f"{dump.stem}_{k}.json")
            proc = subprocess.Popen(
                [sys.executable, str(AP_PEER.with_name("px4_peer.py")), "fly", "--ticks",
                 str(TICKS), "--silent", "0", "--control", "hover", "--hover",
                 repr(hover + 0.05), "--zero-until", "20", "--dump", str(path),
                 "--port", str(port)],
                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            try:
                ls.serve(1, connect_timeout_s=60.0)
            finally:
                results.append(collect(proc, 60.0))
            results[-1]["dump"] = json.loads(path.read_text())
    finally:
        close(ls)
    return results


def _px4_flight(foreign, steppers, variant: str, tmp_path: Path, sessions: int = 1):
    path = foreign[variant]
    stepper = steppers(path, start_values=_seed(path, foreign))
    maps = foreign["folder"] / f"{variant}.toml" if variant in ff.MAPS else None
    view, overrides = resolve_model(stepper, map_path=str(maps) if maps else None)
    mappings = infer_mappings(view.signals, overrides=overrides)
    return _fly_px4(view, mappings, tmp_path / variant, foreign["hover"], sessions), view


_FLOAT32 = {"HIL_SENSOR": range(1, 13), "HIL_GPS": (), "HIL_STATE_QUATERNION": range(2, 5)}


def _same_messages(a: list, b: list) -> dict:
    """Assert two dumps hold the same messages to float precision: HIL_SENSOR and HIL_GPS in
    sequence, HIL_STATE_QUATERNION at the times both have (PX4's interval request lands at a
    tick that depends on the wall clock). Counts the fields that are bit for bit equal."""
    sensors = [[m for m in d if m[0] != "HIL_STATE_QUATERNION"] for d in (a, b)]
    assert [m[:2] for m in sensors[0]] == [m[:2] for m in sensors[1]], "not the same messages"
    states = [{m[1]: m for m in d if m[0] == "HIL_STATE_QUATERNION"} for d in (a, b)]
    common = sorted(set(states[0]) & set(states[1]))
    assert len(common) > TICKS // 2
    pairs = list(zip(*sensors)) + [(states[0][t], states[1][t]) for t in common]
    exact = {"equal": 0, "fields": 0}
    for ma, mb in pairs:
        kind = ma[0]
        for i, (x, y) in enumerate(zip(_flat(ma[1:]), _flat(mb[1:]))):
            exact["fields"] += 1
            exact["equal"] += x == y
            if isinstance(x, float) and (kind != "HIL_STATE_QUATERNION" or i < 7):
                ulp = float(np.spacing(np.float32(max(abs(x), abs(y)))))
                assert abs(x - y) <= ulp, (kind, ma[1], i, x, y)
            else:
                assert abs(x - y) <= 1, (kind, i, x, y)
    return exact


def _flat(values):
    out = []
    for v in values:
        out += v if isinstance(v, list) else [v]
    return out


@pytest.fixture(scope="session")
def manta_px4(foreign, tmp_path_factory):
    stepper = FmuStepper(str(foreign["manta"]), start_values={"noise_seed": SEED})
    try:
        mappings = infer_mappings(stepper.signals)
        (r,) = _fly_px4(stepper, mappings, tmp_path_factory.mktemp("manta_px4") / "manta",
                        foreign["hover"])
    finally:
        stepper.close()
    return r


@pytest.mark.parametrize("variant", ["manta_outputs", "ned", "enu_dcm"])
def test_px4_sees_the_same_numbers_from_a_foreign_fmu(variant, foreign, steppers, manta_px4,
                                                      tmp_path):
    (r,), _ = _px4_flight(foreign, steppers, variant, tmp_path)
    assert r["sensor"] == TICKS and r["gps"] > 0 and r["states"] > 0
    assert r["ups"][-1] > 0.05, "it must have climbed (on 5 % more than hover throttle)"
    exact = _same_messages(manta_px4["dump"], r["dump"])
    assert exact["fields"] > TICKS * 13
    if variant == "manta_outputs":      # the same names and conventions: bit for bit
        assert r["hash"] == manta_px4["hash"]


def test_a_foreign_fmu_restarts_by_reinstantiation_for_a_second_session(foreign, steppers,
                                                                         tmp_path):
    (first, second), view = _px4_flight(foreign, steppers, "ned", tmp_path, sessions=2)
    # built (1), the first session's reset keeps that fresh instance, the second makes one (2)
    assert view.inner.can_save_state is False and view.inner.instantiations == 2
    assert first["hash"] == second["hash"], "the second session must start from scratch"


# -- ArduPilot ---------------------------------------------------------------------------------
def _fly_ardupilot(stepper, mappings, dump: Path, hover_pwm: float) -> dict:
    rep = Collect()
    ls = ardupilot_lockstep(stepper, mappings=mappings, port=0, reporter=rep,
                            options=ArduPilotOptions(peer_timeout_s=2.0))
    port = ls.links[0].transport.port
    proc = subprocess.Popen([sys.executable, str(AP_PEER), "--port", str(port), "--frames",
                             str(TICKS), "--rate", "250", "--control", "pid", "--hover-pwm",
                             repr(hover_pwm), "--target-up", "1.0", "--dump", str(dump)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        ls.serve(1, connect_timeout_s=60.0)
    finally:
        result = collect(proc, 60.0)
        close(ls)
    result["dump"] = json.loads(dump.read_text())
    return result


def _ardupilot_flight(foreign, steppers, variant: str, tmp_path: Path) -> dict:
    path = foreign[variant]
    stepper = steppers(path, start_values=_seed(path, foreign))
    maps = foreign["folder"] / f"{variant}_ardupilot.toml" if variant in ff.MAPS else None
    view, overrides = resolve_model(stepper, map_path=str(maps) if maps else None,
                                    autopilot="ardupilot")
    mappings = infer_ardupilot_mappings(view.signals, overrides)
    return _fly_ardupilot(view, mappings, tmp_path / f"{variant}.json",
                          1000.0 + 1000.0 * foreign["hover"])


@pytest.fixture(scope="session")
def manta_ardupilot(foreign, tmp_path_factory):
    stepper = FmuStepper(str(foreign["manta"]), start_values={"noise_seed": SEED})
    try:
        return _fly_ardupilot(stepper, infer_ardupilot_mappings(stepper.signals),
                              tmp_path_factory.mktemp("manta_ap") / "manta.json",
                              1000.0 + 1000.0 * foreign["hover"])
    finally:
        stepper.close()


@pytest.mark.parametrize("variant", ["manta_outputs", "ned", "enu_dcm"])
def test_ardupilot_sees_the_same_numbers_from_a_foreign_fmu(variant, foreign, steppers,
                                                            manta_ardupilot, tmp_path):
    r = _ardupilot_flight(foreign, steppers, variant, tmp_path)
    a, b = manta_ardupilot["dump"], r["dump"]
    assert r["problems"] == [] and len(a) == len(b) == TICKS
    assert r["ups"][-1] > 0.3, f"the peer's controller climbs toward 1 m: {r['ups']}"
    for ra, rb in zip(a, b):
        fa, fb = _json_numbers(ra), _json_numbers(rb)
        assert len(fa) == len(fb)
        for x, y in zip(fa, fb):      # 9 significant digits on the wire
            assert math.isclose(x, y, rel_tol=2e-9, abs_tol=1e-12), (x, y, ra, rb)


def _json_numbers(obj) -> list[float]:
    if isinstance(obj, dict):
        return [x for k in sorted(obj) for x in _json_numbers(obj[k])]
    if isinstance(obj, list):
        return [x for v in obj for x in _json_numbers(v)]
    return [float(obj)]


# -- FMI 3.0, steps other than the tick ----------------------------------------------------------
def _values_after(stepper, ticks: int, inputs) -> list:
    """The craft's sensors and rigid state after each of `ticks` steps."""
    names = ("quad.imu.accel", "quad.imu.gyro", "quad.mag.B", "quad.gps.position",
             "quad.position", "quad.velocity", "quad.attitude", "quad.angular_velocity")
    rows = []
    for k in range(ticks):
        stepper.step(inputs(k))
        values = stepper.values()
        rows.append({n: list(values[n]) for n in names})
    return rows


def _throttle(k: int) -> dict:
    u = 0.55 + 0.02 * (k % 5)
    return {f"quad.m{i}.throttle": u for i in range(1, 5)}


@pytest.mark.parametrize("variant", ["manta_outputs", "manta_arrays"])
def test_an_fmi3_fmu_flies_px4_like_the_manta_fmu(variant, foreign, steppers, manta_px4,
                                                  tmp_path):
    pytest.importorskip("pythonfmu3", reason="a test dependency: pip install -e '.[test]'")
    path = ff.build_foreign(foreign["folder"], inner=foreign["manta"], variant=variant,
                            inner_step=0.004, fmi=3)
    stepper = steppers(path, start_values={"seed": SEED})
    assert stepper.fmi_version.startswith("3") and stepper.signals["quad.attitude"].size == 4
    (r,) = _fly_px4(stepper, infer_mappings(stepper.signals), tmp_path / "fmi3",
                    foreign["hover"])
    assert r["hash"] == manta_px4["hash"]


def test_mantas_own_fmi3_export_flies_like_its_fmi2_and_restores_its_state(
        foreign, steppers, manta_px4, tmp_path):
    import fmu
    from px4_testkit import load_example
    _, world = load_example()
    path = tmp_path / "quad3.fmu"
    fmu.export(world, path, dt=0.004, fmi_version=3)
    stepper = steppers(path, start_values={"noise_seed": SEED})
    assert stepper.fmi_version.startswith("3") and stepper.can_save_state
    first, second = _fly_px4(stepper, infer_mappings(stepper.signals), tmp_path / "m3",
                             foreign["hover"], sessions=2)
    assert first["hash"] == second["hash"] == manta_px4["hash"]
    assert stepper.instantiations == 1, "restarted by restoring its state, not a new instance"


def test_several_fmu_steps_per_tick(foreign, steppers):
    path = ff.build_foreign(foreign["folder"], inner=foreign["manta"], variant="manta_outputs",
                            inner_step=0.004, step=0.001)
    fine = steppers(path, dt_us=4000, start_values={"seed": SEED})
    manta = steppers(foreign["manta"], start_values={"noise_seed": SEED})
    assert (fine.step_us, fine.dt_us) == (1000, 4000)
    assert "4 doStep of 1000 us per 4000 us bridge tick" in fine.describe()[0]
    # the slave refuses a step that is not consecutive or not its own: this ran 4 x 50 right
    assert _values_after(fine, 50, _throttle) == _values_after(manta, 50, _throttle)


def test_one_fmu_step_per_several_ticks(foreign, steppers):
    path = ff.build_foreign(foreign["folder"], inner=foreign["manta"], variant="manta_outputs",
                            inner_step=0.004, step=0.004, variable_step=False)
    coarse = steppers(path, dt_us=2000, start_values={"seed": SEED})
    manta = steppers(foreign["manta"], start_values={"noise_seed": SEED})
    assert (coarse.step_us, coarse.dt_us) == (4000, 2000)
    assert "one doStep of 4000 us every 2 bridge ticks" in coarse.describe()[0]
    with pytest.raises(ValueError, match=r"step of 4000 us and the bridge tick of 3000 us do "
                                         r"not divide one another.*--dt-us 4000"):
        FmuStepper(str(path), dt_us=3000)
    held = _values_after(coarse, 40, lambda k: _throttle(k // 2))
    steps = _values_after(manta, 20, _throttle)
    assert held[0::2] == steps and held[1::2] == steps, "stepped at even ticks, held between"


def test_a_manta_fmu_restarts_from_its_saved_state(foreign, steppers):
    manta = steppers(foreign["manta"], start_values={"noise_seed": SEED})
    first = _values_after(manta, 30, _throttle)
    manta.reset()
    assert manta.can_save_state and manta.instantiations == 1
    assert _values_after(manta, 30, _throttle) == first


# -- inference that tries harder ---------------------------------------------------------------
def test_rigid_state_as_outputs_is_a_craft(foreign, steppers):
    stepper = steppers(foreign["manta_outputs"], start_values={"seed": SEED})
    view, overrides = resolve_model(stepper)
    (m,) = infer_mappings(view.signals, overrides=overrides)
    assert view is stepper and m.truth["attitude"] == "quad.attitude"


def test_foreign_spellings_are_guessed(foreign, steppers):
    stepper = steppers(foreign["ned"], start_values={"seed": SEED})
    view, _ = resolve_model(stepper)
    assert "GUESSED from the names" in view.describe()[0]
    smap, missing = guess_signal_map(stepper.signals)
    assert smap.accel.source == ["acc_x", "acc_y", "acc_z"]
    assert (smap.gyro.source, smap.mag.source, smap.mag.frame) == ("omega_b", "B_frd", "FRD")
    assert (smap.position.source, smap.position.frame) == ("pos_ned", "NED")
    assert (smap.attitude.source, smap.attitude.frame, smap.attitude.body) == (
        "euler", "NED", "FRD")
    assert [a.input for a in smap.actuators.values()] == [f"pwm[{i}]" for i in range(1, 5)]
    assert "airspeed" in missing


def test_no_craft_is_a_clear_error_and_write_map_writes_one_to_edit(foreign, capsys, tmp_path):
    cryptic = ff.build_foreign(foreign["folder"], inner=foreign["manta"], variant="cryptic",
                               inner_step=0.004)
    fmu = tmp_path / "foreign.fmu"
    fmu.write_bytes(Path(cryptic).read_bytes())
    assert sitl_main(["sitl", str(fmu), "--speed", "max", "--sessions", "0"]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "no craft found" in err
    assert "spelt like attitude, accel, gyro, gps_position" in err
    assert "Its outputs: ['y']" in err and "--write-map" in err
    assert sitl_main(["sitl", str(fmu), "--write-map"]) == 0
    written = tmp_path / "foreign.map.toml"
    assert f"wrote {written}" in capsys.readouterr().out
    text = written.read_text()
    assert "# accel = " in text and "# attitude = " in text and "outputs: y[25]" in text
    assert '0 = { input = "u[1]"' in text
    assert sitl_main(["sitl", str(fmu), "--write-map"]) == 2, "never overwrites an edited map"


def test_write_map_drafts_what_it_guessed(foreign, capsys, tmp_path):
    fmu = tmp_path / "dcm.fmu"
    fmu.write_bytes(Path(foreign["enu_dcm"]).read_bytes())
    assert sitl_main(["sitl", str(fmu), "--write-map"]) == 0
    mf = read_map(str(tmp_path / "dcm.map.toml"))
    (smap,) = mf.signal_maps.values()
    assert smap.accel.source == "imu.a" and smap.gyro.source == "imu.w"
    assert (smap.gps_position.source, smap.gps_position.frame) == (["lat", "lon", "alt"],
                                                                   "WGS84")
    assert (smap.attitude.source, smap.attitude.form) == ("R_bw", "dcm_rowmajor")
    assert [a.input for a in smap.actuators.values()] == [f"omega_cmd[{i}]" for i in range(1, 5)]
    text = (tmp_path / "dcm.map.toml").read_text()
    assert 'direction = "body_to_world"' in text, "the guessed direction is written, to check"


def test_a_map_naming_what_is_not_there_lists_every_problem(foreign, steppers, tmp_path):
    stepper = steppers(foreign["ned"], start_values={"seed": SEED})
    bad = tmp_path / "bad.toml"
    bad.write_text(ff.MAPS["ned"].replace('"omega_b"', '"omega_bb"')
                   .replace('unit = "gauss"', 'unit = "gaus"')
                   .replace('source = "vel_ned", frame = "NED", unit = "m/s"',
                            'source = "vel_ned", frame = "NED", unit = "deg/s"'))
    with pytest.raises(MappingError) as e:
        resolve_model(stepper, map_path=str(bad))
    text = str(e.value)
    assert "no variable 'omega_bb'; closest: ['omega_b']" in text
    assert "unknown unit 'gaus'" in text and "'deg/s'" in text and "speed" in text


def test_geodetic_gps_lands_on_the_tangent_plane(foreign, steppers):
    stepper = steppers(foreign["enu_dcm"], start_values={"seed": SEED})
    view, _ = resolve_model(stepper, map_path=str(foreign["folder"] / "enu_dcm.toml"),
                            home=convert.Home())
    manta = steppers(foreign["manta"], start_values={"noise_seed": SEED})
    for k in range(30):
        view.step({f"omega_cmd[{i}]": 0.6 for i in range(1, 5)})
        manta.step({f"quad.m{i}.throttle": 0.6 for i in range(1, 5)})
    a, b = manta.values()["quad.gps.position"], view.values()["quad.gps.position"]
    assert max(abs(x - y) for x, y in zip(a, b)) < 1e-6


# -- the command -------------------------------------------------------------------------------
@pytest.mark.parametrize("variant", ["manta_outputs", "ned"])
def test_manta_sitl_flies_a_foreign_fmu_and_says_how(variant, foreign, tmp_path):
    from tests.bridge.test_cli import fly, start_sitl
    maps = ["--map", str(foreign["folder"] / f"{variant}.toml")] if variant in ff.MAPS else []
    proc, port, lines = start_sitl(str(foreign[variant]), *maps, "--port", "0", "--speed",
                                   "max", "--sessions", "1", "--log", str(tmp_path), "--quiet",
                                   "--no-plot")
    r = fly(port, "--ticks", "300", "--control", "hover", "--hover", repr(foreign["hover"]))
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    assert r["sensor"] == 300 and r["dt_set"] == [4000] and r["gps"] > 0
    text = "".join(lines)
    assert "(FMI 2.0 co-simulation): one doStep of 4000 us per bridge tick; a new session is " \
           "re-instantiated" in text
    assert "baro                  <- synthesised: ISA pressure + noise" in text
    if variant == "ned":
        assert "quad.imu.gyro              <- omega_b (FRD, deg/s -> FLU, rad/s)" in text
        assert "quad.attitude              <- euler (euler_zyx_deg, FRD -> NED" in text
        assert "actuator 0: pwm[1] = 1000 + 1000 * u" in text


def test_manta_sitl_flies_a_foreign_fmu_with_ardupilot(foreign, tmp_path):
    import re
    proc = subprocess.Popen([sys.executable, "-m", "manta.cli", "sitl", str(foreign["enu_dcm"]),
                             "--map", str(foreign["folder"] / "enu_dcm_ardupilot.toml"),
                             "--autopilot", "ardupilot", "--port", "0", "--speed", "max",
                             "--sessions", "1", "--log", str(tmp_path), "--quiet", "--no-plot"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    lines, port = [], None
    for line in proc.stdout:
        lines.append(line)
        m = re.search(r"waiting for ArduPilot on UDP 127\.0\.0\.1:(\d+)", line)
        if m:
            port = int(m.group(1))
            break
    assert port is not None, "".join(lines) + proc.stderr.read()
    peer = subprocess.Popen([sys.executable, str(AP_PEER), "--port", str(port), "--frames", "200",
                             "--rate", "250", "--control", "hover", "--hover-pwm",
                             repr(1000.0 + 1000.0 * foreign["hover"])],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    r = collect(peer, 60.0)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 0, err
    assert r["replies"] == 200 and r["problems"] == [] and r["dts"] == [0.004]
    text = "".join(lines)
    assert "quad.attitude              <- R_bw (dcm_rowmajor, FLU <- ENU" in text
    assert "pwm[0] (SERVO1) 1000-2000 us -> omega_cmd[1] 0..1" in text
    assert "actuator 0: omega_cmd[1] = 0 + 1000 * u" in text


def test_the_python_example_in_docs_sitl_runs(foreign, tmp_path):
    """docs/sitl.md's Python example, run as a user would (its own process) on the NED/FRD FMU
    it describes."""
    import re
    root = Path(__file__).resolve().parents[3]
    text = (root / "docs" / "sitl.md").read_text()
    section = text[text.index("## Signal maps"):]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    code = code.replace('"ForeignNed.fmu"', repr(str(foreign["ned"])))
    script = tmp_path / "example.py"
    script.write_text(code + "(m,) = mappings\nprint(m.accel, m.actuators[0].name, "
                      "len(lockstep.links))\nfrom bridge import close\nclose(lockstep)\n"
                      "fmu.close()\n")
    out = subprocess.run([sys.executable, str(script)], cwd=root, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["quad.imu.accel", "pwm[1]", "1"]
