"""sources/ is enough to rebuild the binary with fmpy's own CMake build (`fmpy compile`)."""
from __future__ import annotations

import shutil

import numpy as np
import pytest

from fmu_reference import Reference


@pytest.mark.slow
def test_fmpy_rebuilds_a_working_binary_from_sources(osc_fmu, osc_tick, ctypes_host, tmp_path):
    if shutil.which("cmake") is None:
        pytest.skip("cmake is not installed: fmpy.build.build_platform_binary needs it")
    from fmpy.build import build_platform_binary
    folder = ctypes_host.unzip(str(osc_fmu), str(tmp_path / "x"))
    lib = tmp_path / "x" / "binaries" / "linux64" / "osc.so"
    original = lib.read_bytes()
    lib.unlink()
    (tmp_path / "build").mkdir()
    build_platform_binary(folder, build_dir=tmp_path / "build")
    assert lib.is_file() and lib.read_bytes() != original
    h = ctypes_host.FMU(folder)
    got = np.array(ctypes_host.run_outputs(h, steps=50, h=0.01, start={"noise_seed": 9}))
    ref = Reference(osc_tick, seed=9)
    want = np.array([ref.step() for _ in range(50)])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
