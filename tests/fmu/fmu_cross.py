"""Cross toolchains and emulators for the FMU platform tests: find them (tests/support/peers.py),
or skip with the command that installs them (`.ci/run` installs them in CI), build the C driver,
run it."""
from __future__ import annotations

import math
import os
import subprocess
import zipfile
from pathlib import Path

import peers

DRIVERS = {v: Path(__file__).resolve().parent / "drivers" / f"fmi{v}_driver.c" for v in (2, 3)}
DRIVER = DRIVERS[2]
AARCH64_SYSROOT = "/usr/aarch64-linux-gnu"


def require(tool: str) -> str:
    """The tool's path (tests/support/peers.py: its variable, then PATH), or skip naming the
    command that installs it."""
    return str(peers.require(tool))


def wine_env(tmp_path: Path) -> dict[str, str]:
    """The environment for wine: quiet, no Mono/Gecko install prompt (it would wait for a
    click on a headless machine), and `wine64` on PATH (fmpy's remoting runs `wine64`)."""
    wine64 = require("wine")
    bin_dir = tmp_path / "wine-bin"
    bin_dir.mkdir(exist_ok=True)
    if not (bin_dir / "wine64").exists():
        (bin_dir / "wine64").symlink_to(wine64)
    return dict(os.environ, WINEDEBUG="-all", WINEDLLOVERRIDES="mscoree,mshtml=",
                PATH=f"{bin_dir}{os.pathsep}{os.environ['PATH']}")


def fmi_include() -> str:
    import fmpy
    return str(Path(fmpy.__file__).parent / "c-code")


def build_driver(cc: str, out: Path, *, windows: bool = False, fmi_version: int = 2) -> Path:
    """The FMI 2 (or 3) driver built with `cc` (mingw: a static .exe with C99 printf)."""
    extra = ["-D__USE_MINGW_ANSI_STDIO=1", "-static"] if windows else ["-ldl"]
    cmd = [cc, "-O2", "-std=c99", "-Wall", f"-I{fmi_include()}", str(DRIVERS[fmi_version]),
           "-o", str(out)]
    proc = subprocess.run(cmd + extra, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return out


def unpack(fmu_path: Path, into: Path) -> Path:
    with zipfile.ZipFile(fmu_path) as zf:
        zf.extractall(into)
    return into


def driver_args(fmu_path: Path, *, steps: int, h: float, noise: bool,
                inputs: dict[str, float]) -> list[str]:
    """GUID STEP N_STEPS OUT_VRS and the start values, from modelDescription.xml (FMI 3.0:
    each output array as VR:N)."""
    from fmpy import read_model_description
    md = read_model_description(str(fmu_path))
    vr = {v.name: v.valueReference for v in md.modelVariables}

    def out(v) -> str:
        if md.fmiVersion.startswith("2"):
            return str(v.valueReference)
        return f"{v.valueReference}:{math.prod(int(d.start) for d in v.dimensions)}"
    outs = ",".join(out(v) for v in md.modelVariables if v.causality == "output")
    sets = [f"{vr[k]}={v!r}" for k, v in inputs.items()]
    return [md.guid, repr(h), str(steps), outs, *sets, f"b{vr['noise_enabled']}={int(noise)}"]


def run_driver(cmd: list[str], *, env: dict[str, str] | None = None, timeout: float = 180
               ) -> list[str]:
    """The driver's stdout lines (CR stripped: Windows' text-mode stdout); asserts success."""
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=timeout)
    assert proc.returncode == 0, f"{cmd[0]} exited {proc.returncode}:\n{proc.stderr[-3000:]}"
    lines = proc.stdout.replace("\r", "").splitlines()
    assert lines[-2] == "replay identical" and lines[-1].startswith("fmi "), lines[-3:]
    return lines[:-2]


def differing(a: list[str], b: list[str]) -> tuple[int, float]:
    """(how many printed numbers differ, the largest relative difference)."""
    assert len(a) == len(b)
    count, worst = 0, 0.0
    for la, lb in zip(a, b):
        for x, y in zip(la.split(), lb.split(), strict=True):
            if x != y:
                count += 1
                fx, fy = float(x), float(y)
                worst = max(worst, abs(fx - fy) / max(abs(fx), abs(fy)))
    return count, worst
