"""Every FMI function of the shipped sources under AddressSanitizer + UBSan (leaks included)."""
from __future__ import annotations

import subprocess
import zipfile
from pathlib import Path

import pytest

HARNESS = Path(__file__).parent / "fmu_harness.c"
FLAGS = ["-std=c99", "-g", "-O1", "-fsanitize=address,undefined", "-fno-omit-frame-pointer",
         "-fno-sanitize-recover=all", "-ffp-contract=off"]


@pytest.mark.slow
@pytest.mark.parametrize("which", ["osc_fmu", "quad_fmu"])
def test_fmi_calls_are_clean_under_sanitizers(which, request, tmp_path):
    from fmpy import read_model_description
    path = request.getfixturevalue(which)
    with zipfile.ZipFile(path) as zf:
        zf.extractall(tmp_path)
    md = read_model_description(str(path))
    n_real = sum(v.type == "Real" and v.derivative is None for v in md.modelVariables)  # no der()
    sources = md.buildConfigurations[0].sourceFileSets[0].sourceFiles
    step = md.defaultExperiment.stepSize
    out = sanitized_run(tmp_path, HARNESS, sources, [md.guid, str(n_real), str(step)])
    assert out.split() == ["2.0", "default"]


def sanitized_run(folder: Path, harness: Path, sources: list[str], args: list[str]) -> str:
    """Build `harness` with the FMU sources unpacked in folder/sources under ASan + UBSan, run
    it with `args`; its stdout (skips where the compiler has no sanitizers)."""
    from fmu.build import compiler
    src = folder / "sources"
    exe = folder / harness.stem
    cc = compiler()
    probe = subprocess.run([cc, *FLAGS, "-x", "c", "-", "-o", str(folder / "probe")],
                           input="int main(void){return 0;}", capture_output=True, text=True)
    if probe.returncode != 0:
        pytest.skip(f"{cc} cannot build with -fsanitize=address,undefined")
    subprocess.run([cc, *FLAGS, f"-I{src}", f"-I{harness.parent}", str(harness),
                    *[str(src / f) for f in sources], "-o", str(exe), "-lm"],
                   check=True, capture_output=True, text=True)
    run = subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr[-4000:]
    return run.stdout
