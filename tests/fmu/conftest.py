"""Shared fixtures: the exported FMUs are built once per session (and cached by hash)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from fmu_fake_tick import make_fake_tick  # noqa: E402

ROOT = HERE.parent.parent
QUAD_DT = 0.004


@pytest.fixture(scope="session")
def osc_tick():
    return make_fake_tick()


@pytest.fixture(scope="session")
def osc_fmu(tmp_path_factory, osc_tick) -> Path:
    import fmu
    path = tmp_path_factory.mktemp("osc") / "osc.fmu"
    fmu.export_tick(osc_tick, path)
    return path


def _quad_world():
    try:
        import manta
        manta.Sim  # noqa: B018
    except (ImportError, AttributeError) as e:
        pytest.skip(f"manta core (World, Sim) not available yet: {e}")
    sys.path.insert(0, str(ROOT / "examples"))
    try:
        import quadrotor
    except ImportError as e:
        pytest.skip(f"examples/quadrotor.py not importable: {e}")
    return quadrotor


@pytest.fixture(scope="session")
def quad_module():
    return _quad_world()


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


def run_python(code: str, *args: str, isolated: bool = False, timeout: float = 120
               ) -> subprocess.CompletedProcess:
    """Run `code` in a fresh interpreter (a crash there fails the test, not pytest)."""
    flags = ["-I", "-S"] if isolated else []
    env = dict(os.environ, PYTHONPATH=str(HERE)) if not isolated else {"PATH": os.environ["PATH"]}
    return subprocess.run([sys.executable, *flags, "-c", code, *args], capture_output=True,
                          text=True, timeout=timeout, env=env, cwd=str(HERE))


def json_result(proc: subprocess.CompletedProcess):
    assert proc.returncode == 0, f"subprocess failed ({proc.returncode}):\n{proc.stderr[-3000:]}"
    return json.loads(proc.stdout.strip().splitlines()[-1])
