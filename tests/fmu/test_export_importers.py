"""Other importers run the FMU where they are installed: the Modelica Reference-FMUs' `fmusim`
(co-simulation and model exchange, FMI 2.0 and 3.0) and the FMU Compliance Checker (FMI 2.0,
co-simulation and model exchange), each against manta's Sim. A missing tool skips, naming the
variable that points to it and how to build it."""
from __future__ import annotations

import csv
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from fmu_helpers import QUAD_DT

from peers import require  # MANTA_FMUSIM / MANTA_FMUCHECK, then PATH (tests/support/peers.py)


def _throttles(quad_module):
    hv = quad_module.hover_throttle()
    thr = {f"quad.m{i}.throttle": hv * 1.02 for i in range(1, 5)}
    thr["quad.m1.throttle"] = hv * 1.04
    return thr


def _sim_outputs(quad_module, steps):
    import manta
    sim = manta.Sim(quad_module.build(), QUAD_DT, noise=False, parameters="all")
    sim.reset(_throttles(quad_module))
    for _ in range(steps):
        y = sim.step()
    return {c: float(v) for s in sim.tick.output.slots
            for c, v in zip(s.component_names(), np.atleast_1d(y[s.name]))}


def _read_csv(path: Path) -> dict[str, float]:
    """The last row of fmusim's CSV, by column name (FMI 3.0 arrays as name[i])."""
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    head = [h.strip().strip('"') for h in rows[0]]
    last = [float(v) for v in rows[-1]]
    out: dict[str, float] = {}
    for name, v in zip(head, last):
        out[name] = v
    return out


@pytest.fixture(scope="module", params=[2, 3], ids=["fmi2", "fmi3"])
def quad_any(request, tmp_path_factory, quad_module):
    require("fmusim")  # skip before exporting
    import fmu
    path = tmp_path_factory.mktemp("peer") / f"quad{request.param}.fmu"
    # scalars in FMI 3.0 too: every tool reads them (fmu/fmi3_scalars.py)
    fmu.export(quad_module.build(), path, dt=QUAD_DT, fmi_version=request.param,
               fmi3_arrays=False, platforms=["linux64" if request.param == 2 else
                                             "x86_64-linux"])
    return path


@pytest.mark.parametrize("kind", ["cs", "me"])
def test_fmusim_runs_both_interfaces_like_sim(quad_any, quad_module, kind, tmp_path):
    exe = str(require("fmusim"))
    steps = 100
    out = tmp_path / "out.csv"
    cmd = [exe, "--interface-type", kind, "--stop-time", repr(steps * QUAD_DT),
           "--output-interval", repr(QUAD_DT), "--output-file", str(out),
           "--start-value", "noise_enabled", "false"]
    if kind == "me":
        cmd += ["--solver", "cvode"]
    for k, v in _throttles(quad_module).items():
        cmd += ["--start-value", k, repr(v)]
    proc = subprocess.run(cmd + [str(quad_any)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    got, want = _read_csv(out), _sim_outputs(quad_module, steps)
    names = [n for n in want if n in got]
    assert len(names) == len(want), (sorted(want), sorted(got))
    atol = 1e-9 if kind == "cs" else 1e-3  # ME: fmusim's CVode at its default tolerance
    for n in names:
        assert abs(got[n] - want[n]) <= atol + 1e-9 * abs(want[n]), (n, got[n], want[n])


@pytest.mark.parametrize("kind", ["cs", "me"])
def test_compliance_checker_accepts_both_interfaces(quad_fmu, kind, tmp_path):
    exe = str(require("fmucheck"))
    proc = subprocess.run([exe, "-k", kind, "-s", "1", "-h", repr(QUAD_DT), "-o",
                           str(tmp_path / "out.csv"), "-l", "3", str(quad_fmu)],
                          capture_output=True, text=True, timeout=300)
    text = proc.stdout + proc.stderr
    assert proc.returncode == 0, text[-3000:]
    errors = re.findall(r"(\d+)\s+Error\(s\)", text)
    assert errors and all(int(e) == 0 for e in errors), text[-3000:]
