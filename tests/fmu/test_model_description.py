"""modelDescription.xml, archive layout and determinism of the exported FMU."""
from __future__ import annotations

import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest

import fmu
from fmu.errors import ExportError

GOLDEN = Path(__file__).parent / "golden" / "osc_modelDescription.xml"


def _xml(path) -> str:
    with zipfile.ZipFile(path) as zf:
        return zf.read("modelDescription.xml").decode()


def _masked(xml: str) -> str:
    xml = re.sub(r'guid="\{[^}]*\}"', 'guid="{GUID}"', xml)
    return re.sub(r'generationTool="[^"]*"', 'generationTool="manta"', xml)


def test_validate_fmu_finds_no_problems(osc_fmu):
    from fmpy.validation import validate_fmu
    assert validate_fmu(str(osc_fmu)) == []


def test_model_description_matches_golden(osc_fmu):
    """A change of the format is reviewed: regenerate with MANTA_UPDATE_GOLDEN=1."""
    import os
    got = _masked(_xml(osc_fmu))
    if os.environ.get("MANTA_UPDATE_GOLDEN"):
        GOLDEN.parent.mkdir(exist_ok=True)
        GOLDEN.write_text(got)
    assert got == GOLDEN.read_text()


def test_variables_follow_the_naming_convention(osc_fmu):
    from fmpy import read_model_description
    md = read_model_description(str(osc_fmu))
    by = {v.name: v for v in md.modelVariables}
    assert by["osc.force"].causality == "input" and by["osc.force"].start == "0.25"
    assert by["osc.force"].unit == "N"
    assert [by[f"osc.sensor.reading[{i}]"].causality for i in (1, 2)] == ["output"] * 2
    assert by["osc.stiffness"].variability == "tunable"
    assert by["osc.attitude_start[1]"].variability == "fixed"
    assert by["osc.attitude_start[1]"].start == "1.0"
    assert by["osc.attitude[4]"].causality == "local"
    assert by["noise_seed"].type == "Integer" and by["noise_enabled"].type == "Boolean"
    assert "published at 25 Hz" in by["osc.sensor.reading[1]"].description
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert md.variableNamingConvention == "structured"
    n_out = sum(v.causality == "output" for v in md.modelVariables)
    assert len(md.outputs) == n_out == len(md.initialUnknowns)


def test_archive_layout_and_dependencies(osc_fmu, tmp_path):
    with zipfile.ZipFile(osc_fmu) as zf:
        names = set(zf.namelist())
        zf.extractall(tmp_path)
    assert "binaries/linux64/osc.so" in names
    assert "sources/buildDescription.xml" in names
    from fmpy import read_model_description
    md = read_model_description(str(osc_fmu))
    listed = md.buildConfigurations[0].sourceFileSets[0].sourceFiles
    assert all(f"sources/{s}" in names for s in listed)
    from fmpy.model_description import read_build_description
    bd = read_build_description(str(osc_fmu), validate=True)
    assert bd[0].sourceFileSets[0].sourceFiles == listed
    if shutil.which("readelf") is None or shutil.which("nm") is None:
        pytest.skip("readelf/nm are not installed: apt-get install binutils")
    readelf = subprocess.run(["readelf", "-d", str(tmp_path / "binaries/linux64/osc.so")],
                             capture_output=True, text=True)
    assert readelf.returncode == 0, readelf.stderr   # readelf is there: a failure is the binary's
    needed = set(re.findall(r"\[(.*?)\]", "\n".join(
        line for line in readelf.stdout.splitlines() if "NEEDED" in line)))
    assert needed <= {"libm.so.6", "libc.so.6"}, needed
    nm = subprocess.run(["nm", "-D", "--defined-only", str(tmp_path / "binaries/linux64/osc.so")],
                        capture_output=True, text=True)
    exported = {line.split()[-1] for line in nm.stdout.splitlines() if line.strip()}
    assert exported and all(s.startswith("fmi2") for s in exported), exported


def test_export_is_deterministic(osc_tick, osc_fmu, tmp_path):
    again = tmp_path / "osc.fmu"
    fmu.export_tick(osc_tick, again)
    assert again.read_bytes() == Path(osc_fmu).read_bytes()


def test_bad_identifier_is_refused(osc_tick, tmp_path):
    with pytest.raises(ExportError, match="not a C identifier"):
        fmu.export_tick(osc_tick, tmp_path / "x.fmu", model_identifier="my-quad")


_EXPORT = r"""
import sys
sys.path.insert(0, sys.argv[1])
import quadrotor, fmu
fmu.export(quadrotor.build(), sys.argv[2], dt=0.004)
"""


def test_quadrotor_export_is_byte_identical_across_processes(quad_fmu, tmp_path):
    import os
    import sys
    from fmu_helpers import ROOT
    again = tmp_path / "quad.fmu"
    env = dict(os.environ, PYTHONHASHSEED="12345")
    proc = subprocess.run([sys.executable, "-c", _EXPORT, str(ROOT / "examples"), str(again)],
                          capture_output=True, text=True, env=env, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert again.read_bytes() == Path(quad_fmu).read_bytes()


def test_missing_compiler_is_explained(osc_tick, tmp_path, monkeypatch):
    from fmu.errors import CompileError
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    with pytest.raises(CompileError, match="cannot run the C compiler"):
        fmu.export_tick(osc_tick, tmp_path / "x.fmu", use_cache=False)
