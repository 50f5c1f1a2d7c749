"""sources/ is enough to rebuild the binary with fmpy's own CMake build (`fmpy compile`)."""
from __future__ import annotations

import shutil

import numpy as np
import pytest


@pytest.mark.slow
@pytest.mark.parametrize("which", ["osc_fmu", "quad_fmu"])
def test_fmpy_rebuilds_a_working_binary_from_sources(which, request, ctypes_host, tmp_path):
    if shutil.which("cmake") is None:
        pytest.skip("cmake is not installed (fmpy.build.build_platform_binary needs it): apt-get install cmake")
    from fmpy.build import build_platform_binary
    path = request.getfixturevalue(which)
    shipped = ctypes_host.FMU(ctypes_host.unzip(str(path), str(tmp_path / "shipped")))
    dt = float(shipped.md.step_size)
    want = np.array(ctypes_host.run_outputs(shipped, steps=50, h=dt, start={"noise_seed": 9}))
    folder = ctypes_host.unzip(str(path), str(tmp_path / "x"))
    lib = tmp_path / "x" / "binaries" / "linux64" / f"{shipped.md.identifier}.so"
    lib.unlink()
    (tmp_path / "build").mkdir()
    build_platform_binary(folder, build_dir=tmp_path / "build")
    assert lib.is_file()
    rebuilt = ctypes_host.FMU(folder)
    got = np.array(ctypes_host.run_outputs(rebuilt, steps=50, h=dt, start={"noise_seed": 9}))
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
