"""The FMI 3.0 Co-Simulation FMU (`fmi_version=3`, `--fmi 3`) through fmpy's FMU3Slave,
validate_fmu and simulate_fmu, against the FMI 2.0 FMU of the same tick and manta's Sim."""
from __future__ import annotations

import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

from fmu_helpers import QUAD_DT
from fmu_reference import Reference

import fmpy  # the FMI peer of these tests (a dependency of manta)
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmi3_host import Host  # noqa: E402


def test_validate_fmu_finds_no_problems(osc_fmu3, quad_fmu3):
    from fmpy.validation import validate_fmu
    assert validate_fmu(str(osc_fmu3)) == []
    assert validate_fmu(str(quad_fmu3)) == []


GOLDEN = Path(__file__).parent / "golden" / "osc3_modelDescription.xml"


def test_model_description_matches_golden(osc_fmu3):
    """A change of the FMI 3.0 format is reviewed: regenerate with MANTA_UPDATE_GOLDEN=1."""
    import os
    with zipfile.ZipFile(osc_fmu3) as zf:
        xml = zf.read("modelDescription.xml").decode()
    xml = re.sub(r'instantiationToken="\{[^}]*\}"', 'instantiationToken="{GUID}"', xml)
    xml = re.sub(r'generationTool="[^"]*"', 'generationTool="manta"', xml)
    if os.environ.get("MANTA_UPDATE_GOLDEN"):
        GOLDEN.write_text(xml)
    assert xml == GOLDEN.read_text()


def test_vectors_are_arrays_with_the_slot_names(osc_fmu3, osc_tick):
    from fmpy import read_model_description
    md = read_model_description(str(osc_fmu3))
    assert md.fmiVersion == "3.0"
    by = {v.name: v for v in md.modelVariables}
    assert not any("[" in n for n in by)
    for slot in osc_tick.output.slots:
        v = by[slot.name]
        assert v.type == "Float64" and v.causality == "output"
        assert [int(d.start) for d in v.dimensions] == ([slot.size] if slot.size > 1 else [])
    assert [int(d.start) for d in by["osc.attitude_start"].dimensions] == [4]
    assert by["osc.attitude_start"].start == "1.0 0.0 0.0 0.0"
    assert by["osc.attitude"].causality == "local"
    assert by["osc.stiffness"].variability == "tunable"
    assert by["noise_seed"].type == "Int32" and by["noise_enabled"].type == "Boolean"
    assert by["time"].causality == "independent"
    import xml.etree.ElementTree as ET
    with zipfile.ZipFile(osc_fmu3) as zf:
        cs = ET.fromstring(zf.read("modelDescription.xml")).find("CoSimulation").attrib
    for flag in ("canGetAndSetFMUState", "canSerializeFMUState", "providesDirectionalDerivatives",
                 "providesAdjointDerivatives"):
        assert cs[flag] == "true", flag
    assert cs["hasEventMode"] == "false" and float(cs["fixedInternalStepSize"]) == osc_tick.dt


def test_archive_has_the_fmi3_binary_and_exports_only_fmi3(osc_fmu3, tmp_path):
    with zipfile.ZipFile(osc_fmu3) as zf:
        names = set(zf.namelist())
        zf.extractall(tmp_path)
    assert "binaries/x86_64-linux/osc.so" in names
    assert not any(n.startswith("binaries/linux64") for n in names)
    assert {"sources/fmi3Functions.h", "sources/manta_fmi3.c"} <= names
    assert "sources/manta_fmi2.c" not in names
    if shutil.which("nm") is None:
        pytest.skip("nm is not installed: apt-get install binutils")
    nm = subprocess.run(["nm", "-D", "--defined-only",
                         str(tmp_path / "binaries/x86_64-linux/osc.so")],
                        capture_output=True, text=True)
    assert nm.returncode == 0, nm.stderr   # nm is there: a failure is the binary's
    exported = {line.split()[-1] for line in nm.stdout.splitlines() if line.strip()}
    assert exported and all(s.startswith("fmi3") for s in exported), exported
    assert {"fmi3DoStep", "fmi3GetAdjointDerivative", "fmi3SerializeFMUState"} <= exported


def test_fmi3_export_is_deterministic(osc_tick, osc_fmu3, tmp_path):
    import fmu
    again = tmp_path / "osc.fmu"
    fmu.export_tick(osc_tick, again, fmi_version=3, fmi3_arrays=True)
    assert again.read_bytes() == osc_fmu3.read_bytes()


def test_unknown_fmi_version_is_refused(osc_tick, tmp_path):
    import fmu
    from fmu.errors import ExportError
    with pytest.raises(ExportError, match="pass fmi_version=2"):
        fmu.export_tick(osc_tick, tmp_path / "x.fmu", fmi_version=4)


def test_step_loop_matches_the_reference_with_mid_run_changes(osc_fmu3, osc_tick):
    h = Host(osc_fmu3)
    h.start({"noise_seed": 4})
    ref = Reference(osc_tick, seed=4)
    outs = h.names("output")
    dt, got, want = osc_tick.dt, [], []
    for k in range(90):
        if k == 30:
            h.set("osc.stiffness", 9.0)
            ref.set_params({"osc.stiffness": 9.0})
        if k == 47:
            h.set("osc.force", 2.0)
            ref.set_inputs({"osc.force": 2.0})
        event, terminate, early, last = h.slave.doStep(k * dt, dt)
        assert (event, terminate, early) == (False, False, False)
        assert last == pytest.approx((k + 1) * dt, abs=1e-12)
        got.append(h.get(*outs))
        want.append(ref.step())
    assert h.get("time") == [pytest.approx(90 * dt, abs=1e-12)]
    h.slave.terminate()
    h.free()
    np.testing.assert_allclose(np.array(got), np.array(want), rtol=0, atol=1e-12)


def _columns(result, names):
    return np.column_stack([np.asarray(result[n]).reshape(len(result), -1) for n in names])


def _quad_inputs(quad_module):
    hv = quad_module.hover_throttle()
    thr = {f"quad.m{i}.throttle": hv * 1.02 for i in range(1, 5)}
    thr["quad.m1.throttle"] = hv * 1.04
    return thr


def test_simulate_fmu_equals_sim_bit_for_bit(quad_fmu3, quad_module):
    import manta
    steps, every, seed = 400, 5, 5
    sim = manta.Sim(quad_module.build(), QUAD_DT, seed=seed, parameters="all")
    sim.reset(_quad_inputs(quad_module))
    names = [s.name for s in sim.tick.output.slots]

    def flat(y):
        return np.concatenate([np.atleast_1d(y[n]) for n in names])
    want = [flat(sim.outputs)]
    for k in range(steps):
        y = sim.step()
        if (k + 1) % every == 0:
            want.append(flat(y))
    r = fmpy.simulate_fmu(str(quad_fmu3), stop_time=steps * QUAD_DT,
                          output_interval=every * QUAD_DT,
                          start_values=dict(_quad_inputs(quad_module), noise_seed=seed),
                          output=names)
    assert np.array_equal(_columns(r, names), np.array(want))


def test_fmi3_and_fmi2_fmus_give_the_same_bits(osc_fmu, osc_fmu3, osc_tick):
    start = {"noise_seed": 9, "osc.damping": 0.8}
    r2 = fmpy.simulate_fmu(str(osc_fmu), stop_time=1.0, output_interval=osc_tick.dt,
                           start_values=start)
    r3 = fmpy.simulate_fmu(str(osc_fmu3), stop_time=1.0, output_interval=osc_tick.dt,
                           start_values=start)
    names2 = osc_tick.output.component_names()
    assert np.array_equal(_columns(r3, [s.name for s in osc_tick.output.slots]),
                          _columns(r2, names2))


def test_state_get_set_and_serialise_round_trip(osc_fmu3, osc_tick):
    h = Host(osc_fmu3)
    h.start({"noise_seed": 11})
    dt, outs = osc_tick.dt, h.names("output") + h.names("local")
    for k in range(37):
        h.slave.doStep(k * dt, dt)
    state = h.slave.getFMUState()
    blob = h.slave.serializeFMUState(state)

    def run():
        rows = []
        for k in range(37, 80):
            h.slave.doStep(k * dt, dt)
            rows.append(h.get(*outs))
        return rows
    a = run()
    h.slave.setFMUState(state)
    b = run()
    restored = h.slave.deserializeFMUState(blob)
    h.slave.setFMUState(restored)
    c = run()
    assert a == b == c
    h.slave.freeFMUState(state)
    h.slave.freeFMUState(restored)
    # bytes from this FMU, restored in a second instance of it
    other = Host(osc_fmu3, name="other", unzip=h.unzip)
    other.start()
    other.slave.setFMUState(other.slave.deserializeFMUState(blob))
    d = []
    for k in range(37, 80):
        other.slave.doStep(k * dt, dt)
        d.append(other.get(*outs))
    assert d == a
    bad = bytearray(blob)
    bad[10] ^= 0xFF
    with pytest.raises(FMICallException):
        other.slave.deserializeFMUState(bytes(bad))
    assert any("not made by this FMU" in m for _, m in other.messages)
    h.free()
    other.free()


def _refused(h, call, *fragments):
    h.messages.clear()
    with pytest.raises(FMICallException):
        call()
    text = " | ".join(m for s, m in h.messages if s == 3)
    for f in fragments:
        assert f in text, (f, text)


def test_bad_calls_are_refused_with_a_logged_reason(osc_fmu3):
    h = Host(osc_fmu3)
    s = h.slave
    _refused(h, lambda: s.doStep(0.0, 0.01),
             "fmi3DoStep is not allowed in the instantiated state",
             "FMI 3.0 co-simulation calling sequence")
    _refused(h, s.exitInitializationMode, "fmi3ExitInitializationMode is not allowed")
    h.start()
    _refused(h, lambda: s.doStep(0.0, 0.015), "not a whole number of ticks", "0.02")
    _refused(h, lambda: s.doStep(0.0, -0.01), "positive multiple")
    _refused(h, lambda: s.doStep(0.0, float("nan")), "positive multiple")
    _refused(h, lambda: s.doStep(0.5, 0.01), "currentCommunicationPoint")
    # a master's rounding remainder (OMSimulator ends runs so) is no tick, not an error
    assert s.doStep(0.0, 1.4e-17)[3] == 0.0 and h.get("time") == [0.0]
    _refused(h, lambda: h.set("osc.force", float("nan")), "osc.force = nan refused")
    assert h.get("osc.force") == [0.25]
    _refused(h, lambda: s.getFloat64([99999]), "unknown value reference 99999")
    _refused(h, lambda: s.setFloat64([h.vr("osc.energy")], [1.0]), "osc.energy is an output")
    _refused(h, lambda: s.setFloat64([h.vr("osc.attitude")], [1.0] * 4),
             "osc.attitude[1] is a state")
    _refused(h, lambda: s.setFloat64([h.vr("osc.position_start")], [2.0]),
             "osc.position_start is a fixed parameter", "fmi3ExitInitializationMode")
    _refused(h, lambda: s.setInt32([h.vr("noise_seed")], [2]), "noise_seed is a fixed parameter")
    _refused(h, lambda: s.setFloat64([h.vr("time")], [1.0]), "time is the independent variable")
    # an array read with too few values, an element reference inside an array
    _refused(h, lambda: s.getFloat64([h.vr("osc.spin")], 2), "nValues = 2", "hold 4 values")
    _refused(h, lambda: s.getFloat64([h.vr("osc.spin") + 1]), "unknown value reference")
    _refused(h, s.enterEventMode, "no event mode")
    _refused(h, lambda: s.getClock([0]), "unknown value reference")
    h.set("osc.stiffness", 1e300)
    with pytest.raises(FMICallException):
        for k in range(60):
            s.doStep(k * 0.01, 0.01)
    assert any("non-finite" in m for _, m in h.messages)
    _refused(h, lambda: s.doStep(0.6, 0.01), "error state", "fmi3Reset")
    s.reset()
    h.start()
    s.doStep(0.0, 0.01)
    s.terminate()
    _refused(h, lambda: s.doStep(0.01, 0.01), "terminated")
    h.free()


def test_wrong_token_and_event_mode_are_refused_at_instantiation(osc_fmu3):
    from fmpy import extract, read_model_description
    from fmpy.fmi3 import FMU3Slave
    md = read_model_description(str(osc_fmu3))
    unzip = extract(str(osc_fmu3))
    log: list[str] = []

    def logger(env, status, category, message):
        log.append(message.decode())
    for guid, event_mode, fragment in (("{00000000-0000-0000-0000-000000000000}", False,
                                        "wrong GUID"),
                                       (md.guid, True, "eventModeUsed = true")):
        s = FMU3Slave(guid=guid, unzipDirectory=unzip, instanceName="x",
                      modelIdentifier=md.coSimulation.modelIdentifier)
        with pytest.raises(Exception, match="Failed to instantiate"):
            s.instantiate(eventModeUsed=event_mode, logMessage=logger)
        assert any(fragment in m for m in log), log


def test_cli_exports_fmi3(quad_module, tmp_path, capsys):
    from manta.cli import main
    out = tmp_path / "quad3.fmu"
    assert main(["fmu", "export", quad_module.__file__, "-o", str(out), "--dt", "0.004",
                 "--fmi", "3"]) == 0
    text = capsys.readouterr().out
    assert "FMI 3.0 co-simulation" in text and "providesAdjointDerivatives" in text
    with zipfile.ZipFile(out) as zf:
        assert re.search(r'fmiVersion="3\.0"', zf.read("modelDescription.xml").decode())
        assert "binaries/x86_64-linux/quad3.so" in zf.namelist()
    with pytest.raises(SystemExit):
        main(["fmu", "export", quad_module.__file__, "--dt", "0.004", "--fmi", "4"])


@pytest.mark.slow
def test_fmpy_rebuilds_the_fmi3_binary_from_sources(osc_fmu3, tmp_path):
    import shutil
    if shutil.which("cmake") is None:
        pytest.skip("cmake is not installed (fmpy.build.build_platform_binary needs it): apt-get install cmake")
    from fmpy.build import build_platform_binary
    folder, shipped = tmp_path / "x", tmp_path / "shipped"
    with zipfile.ZipFile(osc_fmu3) as zf:
        zf.extractall(folder)
        zf.extractall(shipped)
    lib = folder / "binaries" / "x86_64-linux" / "osc.so"
    lib.unlink()
    (tmp_path / "build").mkdir()
    build_platform_binary(str(folder), build_dir=str(tmp_path / "build"))
    assert lib.is_file()

    def run(unzip):
        h = Host(osc_fmu3, unzip=str(unzip))
        h.start({"noise_seed": 9})
        rows = []
        for k in range(50):
            h.slave.doStep(k * 0.01, 0.01)
            rows.append(h.get(*h.names("output")))
        h.free()
        return rows
    assert run(folder) == run(shipped)
