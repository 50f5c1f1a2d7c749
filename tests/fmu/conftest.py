"""Shared fixtures: the exported FMUs are built once per session (and cached by hash)."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from fmu_fake_tick import make_fake_tick  # noqa: E402
from fmu_helpers import QUAD_DT  # noqa: E402


@pytest.fixture(scope="session")
def osc_tick():
    return make_fake_tick()


@pytest.fixture(scope="session")
def osc_fmu(tmp_path_factory, osc_tick) -> Path:
    import fmu
    path = tmp_path_factory.mktemp("osc") / "osc.fmu"
    fmu.export_tick(osc_tick, path)
    return path


@pytest.fixture(scope="session")
def quad_module():
    """examples/quadrotor.py (on sys.path through tests/conftest.py); a broken core fails here."""
    import quadrotor
    return quadrotor


@pytest.fixture(scope="session")
def quad_fmu(tmp_path_factory, quad_module) -> Path:
    import fmu
    path = tmp_path_factory.mktemp("quad") / "quad.fmu"
    fmu.export(quad_module.build(), path, dt=QUAD_DT)
    return path


@pytest.fixture(scope="session")
def ctypes_host():
    import fmi2_ctypes
    return fmi2_ctypes


@pytest.fixture(scope="session")
def osc_fmu3(tmp_path_factory, osc_tick) -> Path:
    """The oscillator as an FMI 3.0 FMU with arrays (issue 14: `fmi_version=3`;
    `fmi3_arrays=True`: the scalars are the default, `quad3_scalars`)."""
    import fmu
    path = tmp_path_factory.mktemp("osc3") / "osc.fmu"
    fmu.export_tick(osc_tick, path, fmi_version=3, fmi3_arrays=True)
    return path


@pytest.fixture(scope="session")
def quad_fmu3(tmp_path_factory, quad_module) -> Path:
    import fmu
    path = tmp_path_factory.mktemp("quad3") / "quad.fmu"
    fmu.export(quad_module.build(), path, dt=QUAD_DT, fmi_version=3, fmi3_arrays=True)
    return path


@pytest.fixture(scope="session")
def quad3_scalars(tmp_path_factory, quad_module) -> Path:
    """The quadrotor as FMI 3.0 without arrays (the default, `fmi3_arrays=False`), x86_64-linux
    only."""
    import fmu
    path = tmp_path_factory.mktemp("quad3s") / "quad3s.fmu"
    fmu.export(quad_module.build(), path, dt=QUAD_DT, fmi_version=3, fmi3_arrays=False,
               platforms=["x86_64-linux"])
    return path
