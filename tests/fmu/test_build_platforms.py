"""Windows and ARM binaries: the platform table, `--platforms`, and the binaries run for real.

The win64 DLL (mingw-w64) runs under wine, the aarch64 library under qemu-user, both driven by
the same C master (drivers/fmi2_driver.c) as the linux64 library, and print the same digits.
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

import fmu
from fmu import build
from fmu_cross import (AARCH64_SYSROOT, build_driver, differing, driver_args, require,
                       run_driver, unpack, wine_env)
from fmu_helpers import QUAD_DT

QUAD_INPUTS = {f"quad.m{i}.throttle": 0.6 for i in range(1, 5)}
STEPS, H = 250, 5 * QUAD_DT
_CROSS = {"x86_64-w64-mingw32-gcc", "aarch64-linux-gnu-gcc"}


@pytest.fixture
def no_cross_compilers(monkeypatch):
    """A machine without any cross compiler (the host's cc stays)."""
    real = build.shutil.which
    monkeypatch.setattr(build.shutil, "which", lambda n: None if n in _CROSS else real(n))


def test_platform_table_is_keyed_by_fmi_version():
    assert list(build.PLATFORMS[2]) == ["linux64", "win64"]
    assert list(build.PLATFORMS[3]) == ["x86_64-linux", "x86_64-windows", "aarch64-linux"]
    for version, table in build.PLATFORMS.items():
        for plat, target in table.items():
            assert build.toolchain(target).suffix in (".so", ".dll"), (version, plat)


def test_without_cross_compilers_linux64_is_exported_and_the_package_named(
        osc_tick, tmp_path, no_cross_compilers):
    report = fmu.export_tick(osc_tick, tmp_path / "osc.fmu")
    assert report.platforms == ("linux64",)
    assert "gcc-mingw-w64-x86-64" in report.not_built["win64"]
    text = report.summary()
    assert "binaries: linux64" in text and "win64 not built: apt-get install " \
        "gcc-mingw-w64-x86-64" in text
    with zipfile.ZipFile(tmp_path / "osc.fmu") as zf:
        assert [n for n in zf.namelist() if n.startswith("binaries/")] == \
            ["binaries/linux64/osc.so"]


def test_an_explicitly_requested_missing_platform_is_an_error(quad_module, tmp_path, capsys,
                                                              no_cross_compilers):
    from manta.cli import main
    out = tmp_path / "q.fmu"
    assert main(["fmu", "export", quad_module.__file__, "-o", str(out), "--dt", "0.004",
                 "--platforms", "linux64,win64"]) == 1
    err = capsys.readouterr().err
    assert "platform win64" in err and "apt-get install gcc-mingw-w64-x86-64" in err, err
    assert not out.exists()


def test_an_unknown_platform_names_the_valid_ones(osc_tick, tmp_path):
    with pytest.raises(fmu.ExportError, match="FMI 2 FMUs are built for linux64, win64"):
        fmu.export_tick(osc_tick, tmp_path / "x.fmu", platforms=["linux64", "darwin64"])
    with pytest.raises(fmu.ExportError, match="name one or more"):
        fmu.export_tick(osc_tick, tmp_path / "x.fmu", platforms=[])


def test_platforms_option_chooses_the_binaries(quad_module, tmp_path, capsys):
    require("x86_64-w64-mingw32-gcc")
    from manta.cli import main
    out = tmp_path / "q.fmu"
    assert main(["fmu", "export", quad_module.__file__, "-o", str(out), "--dt", "0.004",
                 "--platforms", "win64"]) == 0
    assert "binaries: win64" in capsys.readouterr().out
    with zipfile.ZipFile(out) as zf:
        assert [n for n in zf.namelist() if n.startswith("binaries/")] == \
            ["binaries/win64/q.dll"]


def _dll_exports(dll: Path) -> set[str]:
    """The DLL's exported names; it must import nothing beyond KERNEL32 and msvcrt."""
    dump = subprocess.run(["x86_64-w64-mingw32-objdump", "-p", str(dll)], capture_output=True,
                          text=True, check=True).stdout
    table = dump.split("[Ordinal/Name Pointer] Table", 1)[1].split("\n\n", 1)[0]
    imports = {line.split(":")[1].strip() for line in dump.splitlines() if "DLL Name:" in line}
    assert imports <= {"KERNEL32.dll", "msvcrt.dll"}, imports
    return {line.split()[-1] for line in table.splitlines() if line.strip()}


def _so_exports(so: Path) -> set[str]:
    nm = subprocess.run(["nm", "-D", "--defined-only", str(so)], capture_output=True, text=True,
                        check=True).stdout
    return {line.split()[-1] for line in nm.splitlines() if line.strip()}


@pytest.fixture(scope="module")
def linux_rows(quad_fmu, tmp_path_factory):
    """The linux64 library's outputs through the C driver: noise on and off."""
    folder = unpack(quad_fmu, tmp_path_factory.mktemp("quad_linux"))
    from fmu.build import compiler
    exe = build_driver(compiler(), folder / "driver")
    lib = folder / "binaries" / "linux64" / "quad.so"
    return {noise: run_driver([str(exe), str(lib), *driver_args(
        quad_fmu, steps=STEPS, h=H, noise=noise, inputs=QUAD_INPUTS)]) for noise in (False, True)}


@pytest.mark.slow
def test_win64_dll_under_wine_matches_linux64(quad_fmu, linux_rows, tmp_path):
    mingw = require("x86_64-w64-mingw32-gcc")
    env = wine_env(tmp_path)
    folder = unpack(quad_fmu, tmp_path / "quad")
    dll = folder / "binaries" / "win64" / "quad.dll"
    assert dll.is_file(), "the exporter did not build win64 although mingw is installed"
    assert _dll_exports(dll) == _so_exports(folder / "binaries" / "linux64" / "quad.so")
    exe = build_driver(mingw, tmp_path / "driver.exe", windows=True)
    got = {noise: run_driver(["wine64", str(exe), str(dll), *driver_args(
        quad_fmu, steps=STEPS, h=H, noise=noise, inputs=QUAD_INPUTS)], env=env)
        for noise in (False, True)}
    # Without noise the tick is IEEE arithmetic and sqrt: the same digits on every platform.
    assert got[False] == linux_rows[False]
    # The noise generator calls log and cos, which msvcrt (here wine's) and glibc may round
    # differently in the last bit for a few arguments.
    count, worst = differing(got[True], linux_rows[True])
    print(f"win64 vs linux64, noise on: {count} of {STEPS * 12} printed outputs differ, "
          f"largest relative difference {worst:.3g}")
    assert worst < 1e-13


@pytest.mark.slow
def test_aarch64_library_under_qemu_matches_linux64(quad_fmu, linux_rows, tmp_path):
    cross = require("aarch64-linux-gnu-gcc")
    qemu = require("qemu-aarch64")
    folder = unpack(quad_fmu, tmp_path / "quad")
    src = folder / "sources"
    files = {p.name: p.read_text() for p in src.iterdir()
             if p.suffix in (".c", ".h") and not p.name.startswith("fmi")}
    lib = tmp_path / "quad.so"
    lib.write_bytes(build.compile_sources(files, "quad", target="aarch64-linux"))
    header = subprocess.run(["readelf", "-h", str(lib)], capture_output=True, text=True,
                            check=True).stdout
    assert "AArch64" in header, header
    exe = build_driver(cross, tmp_path / "driver_aarch64")
    got = {noise: run_driver([qemu, "-L", AARCH64_SYSROOT, str(exe), str(lib), *driver_args(
        quad_fmu, steps=STEPS, h=H, noise=noise, inputs=QUAD_INPUTS)]) for noise in (False, True)}
    assert got[False] == linux_rows[False]
    assert got[True] == linux_rows[True]  # glibc's log and cos agree across both


_REMOTE = r"""
import json, sys, fmpy
kw = dict(stop_time=float(sys.argv[2]), output_interval=float(sys.argv[3]),
          start_values=json.loads(sys.argv[4]))
r = fmpy.simulate_fmu(sys.argv[1], remote_platform=sys.argv[5] or None, **kw)
print(json.dumps([list(map(float, row)) for row in r]))
"""


def _simulate(path: Path, remote: str, env: dict[str, str], timeout: float):
    start = {"noise_enabled": False, **QUAD_INPUTS}
    proc = subprocess.Popen([sys.executable, "-c", _REMOTE, str(path), repr(10 * H), repr(H),
                             json.dumps(start), remote], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env=env, start_new_session=True)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)  # the wine server may have started children
        proc.communicate()
        return None
    assert proc.returncode == 0, err[-3000:]
    return json.loads(out.strip().splitlines()[-1])


@pytest.mark.slow
def test_fmpy_remoting_runs_the_win64_dll_under_wine(quad_module, quad_fmu, tmp_path):
    """fmpy's own importer-side check: simulate_fmu(remote_platform='win64') on an FMU that
    carries win64 only (fmpy refuses remoting when the host platform is present)."""
    require("x86_64-w64-mingw32-gcc")
    env = wine_env(tmp_path)
    win_only = tmp_path / "quad.fmu"
    fmu.export(quad_module.build(), win_only, dt=QUAD_DT, model_identifier="quad",
               platforms=["win64"])
    want = _simulate(quad_fmu, "", env, timeout=120)
    got = _simulate(win_only, "win64", env, timeout=60)
    if got is None:
        # fmpy's server_tcp.exe polls its lock file every 0.5 s with CreateFileA(GENERIC_WRITE,
        # share 0, CREATE_ALWAYS) and stops when that succeeds. On Windows it fails while the
        # client holds the file; under wine the linux64 client's fcntl read lock is invisible
        # (and as root the file's mode does not stop it), so the server stops ~0.5-1 s after it
        # started and the client, whose RPC calls have no timeout, waits forever. A run that
        # finishes inside that window passes (most runs on an idle machine, 10 steps).
        pytest.xfail("fmpy remoting hung: its win64 server quits ~0.5 s after start under "
                     "wine (it cannot see the linux64 client's lock file lock) and the "
                     "client never times out")
    assert got == want  # bit for bit: noise off, the same digits on both platforms


# -- FMI 3.0: x86_64-windows and aarch64-linux in the same archive -----------------------------

@pytest.fixture(scope="module")
def quad3_fmu(quad_fmu3) -> Path:
    """The session's FMI 3.0 quadrotor (conftest.py: every platform whose compiler is here)."""
    return quad_fmu3


def _fmi3_args(quad3_fmu: Path, noise: bool) -> list[str]:
    return driver_args(quad3_fmu, steps=STEPS, h=H, noise=noise, inputs=QUAD_INPUTS)


@pytest.fixture(scope="module")
def linux3_rows(quad3_fmu, tmp_path_factory):
    folder = unpack(quad3_fmu, tmp_path_factory.mktemp("quad3_linux"))
    exe = build_driver(build.compiler(), folder / "driver3", fmi_version=3)
    lib = folder / "binaries" / "x86_64-linux" / "quad.so"
    return {noise: run_driver([str(exe), str(lib), *_fmi3_args(quad3_fmu, noise)])
            for noise in (False, True)}


@pytest.mark.slow
@pytest.mark.parametrize("platform", ["x86_64-windows", "aarch64-linux"])
def test_fmi3_cross_binaries_match_x86_64_linux(platform, quad3_fmu, linux3_rows, tmp_path):
    """The exporter packs the FMI 3.0 Windows and ARM binaries; the FMI 3.0 C master runs
    them under wine and qemu-user with the digits of the x86_64-linux binary."""
    windows = platform == "x86_64-windows"
    cc = require("x86_64-w64-mingw32-gcc" if windows else "aarch64-linux-gnu-gcc")
    runner = ["wine64"] if windows else [require("qemu-aarch64"), "-L", AARCH64_SYSROOT]
    env = wine_env(tmp_path) if windows else None
    folder = unpack(quad3_fmu, tmp_path / "quad3")
    lib = folder / "binaries" / platform / ("quad.dll" if windows else "quad.so")
    assert lib.is_file(), f"the exporter did not build {platform} although {cc} is installed"
    exe = build_driver(cc, tmp_path / ("driver3.exe" if windows else "driver3"),
                       windows=windows, fmi_version=3)
    got = {noise: run_driver([*runner, str(exe), str(lib), *_fmi3_args(quad3_fmu, noise)],
                             env=env) for noise in (False, True)}
    assert got[False] == linux3_rows[False]
    count, worst = differing(got[True], linux3_rows[True])
    print(f"FMI 3.0 {platform} vs x86_64-linux, noise on: {count} of {STEPS * 12} printed "
          f"outputs differ, largest relative difference {worst:.3g}")
    if windows:
        assert worst < 1e-13   # msvcrt's log/cos, as in FMI 2.0
    else:
        assert count == 0
