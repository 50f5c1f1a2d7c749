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


def _sim_outputs(quad_module, steps, seed) -> list[dict[str, float]]:
    """Sim's outputs after each of `steps` ticks (at t = dt, 2 dt, ...), by component name;
    noise off when `seed` is None."""
    import manta
    sim = manta.Sim(quad_module.build(), QUAD_DT, noise=seed is not None, seed=seed,
                    parameters="all")
    sim.reset(_throttles(quad_module))
    rows = []
    for _ in range(steps):
        y = sim.step()
        rows.append({c: float(v) for s in sim.tick.output.slots
                     for c, v in zip(s.component_names(), np.atleast_1d(y[s.name]))})
    return rows


def _rated(quad_module) -> set[str]:
    """The output components published at a rate (held between their events)."""
    import manta
    sim = manta.Sim(quad_module.build(), QUAD_DT, noise=False)
    return {c for s in sim.tick.output.slots if s.rate for c in s.component_names()}


def _read_csv(path: Path, steps: int) -> list[tuple[dict[str, float], dict[str, float]]]:
    """fmusim's CSV at t = dt, ..., steps dt, by component name (name[i] for vectors): the
    first and the last row at each time.

    fmusim writes a row at every output interval and, in model exchange, two at a time event:
    the values before it (the left limit) and after it. Co-simulation has one row a time."""
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    head = [h.strip().strip('"') for h in rows[0]]
    assert head[0] == "time", head
    # an FMI 3.0 array is one column, its values space-separated: name[1], ... as FMI 2.0
    sizes = [len(c.split()) for c in rows[1]]
    names = [n if k == 1 else f"{n}[{j}]" for n, k in zip(head[1:], sizes[1:])
             for j in range(1, k + 1)]
    data = np.array([[float(v) for c in r for v in c.split()] for r in rows[1:]])
    out = []
    for i in range(1, steps + 1):
        at = np.nonzero(np.abs(data[:, 0] - i * QUAD_DT) <= 1e-9)[0]
        assert at.size, f"no row at t = {i * QUAD_DT} in {path}"
        out.append((dict(zip(names, data[at[0], 1:])), dict(zip(names, data[at[-1], 1:]))))
    return out


@pytest.fixture(scope="module", params=["quad_fmu", "quad3_scalars", "quad_fmu3"],
                ids=["fmi2", "fmi3-scalars", "fmi3-arrays"])
def quad_any(request):
    """The session's quadrotor FMUs (conftest.py), read only: fmusim 0.0.39 reads FMI 3.0 both
    ways (fmu/fmi3_scalars.py), the same values."""
    require("fmusim")  # skip before exporting
    return request.getfixturevalue(request.param)


def _fmusim(quad_any, quad_module, kind, seed, tmp_path, steps=100):
    """fmusim's run of the FMU (noise off when `seed` is None) and Sim's, row by row."""
    exe = str(require("fmusim"))
    out = tmp_path / "out.csv"
    cmd = [exe, "--interface-type", kind, "--stop-time", repr(steps * QUAD_DT),
           "--output-interval", repr(QUAD_DT), "--output-file", str(out)]
    cmd += (["--start-value", "noise_enabled", "false"] if seed is None else
            ["--start-value", "noise_seed", str(seed)])
    if kind == "me":
        cmd += ["--solver", "cvode", "--tolerance", "1e-10"]
    for k, v in _throttles(quad_module).items():
        cmd += ["--start-value", k, repr(v)]
    proc = subprocess.run(cmd + [str(quad_any)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr[-2000:]
    got, want = _read_csv(out, steps), _sim_outputs(quad_module, steps, seed)
    assert sorted(got[0][0]) == sorted(want[0])
    return got, want


# CS runs Sim's own tick: rounding only. ME: CVode at rtol 1e-10 against Sim's RK4 at dt = 4 ms
# over 0.4 s; measured worst 2.9e-9 noise off, 3.3e-8 noise on (a time event every tick, each
# restarting CVode), fmusim 0.0.39
ATOL = {"cs": 1e-12, "me": 1e-7}


@pytest.mark.parametrize("seed", [None, 7], ids=["noise-off", "noise-on"])
@pytest.mark.parametrize("kind", ["cs", "me"])
def test_fmusim_runs_both_interfaces_like_sim(quad_any, quad_module, kind, seed, tmp_path):
    got, want = _fmusim(quad_any, quad_module, kind, seed, tmp_path)
    rated = _rated(quad_module)
    assert rated
    # Sim's y at t_n+1 is the ME left limit for the continuous outputs (noise block n + 1 and
    # the random-walk biases after tick n, fmu/c/manta_me.c) and the value published at the
    # event for the rated ones; noise on and off alike
    worst = 0.0
    for i, ((left, right), w) in enumerate(zip(got, want)):
        for n in sorted(want[0]):
            g = right[n] if n in rated else left[n]
            worst = max(worst, abs(g - w[n]))
            assert abs(g - w[n]) <= ATOL[kind] + 1e-12 * abs(w[n]), ((i + 1) * QUAD_DT, n, g, w[n])
    print(f"fmusim {kind} seed={seed}: worst |fmusim - Sim| = {worst:.3g}")


@pytest.mark.parametrize("kind", ["cs", "me"])
def test_compliance_checker_accepts_both_interfaces(quad_fmu, kind, tmp_path):
    exe = str(require("fmucheck"))
    proc = subprocess.run([exe, "-k", kind, "-s", "1", "-h", repr(QUAD_DT), "-o",
                           str(tmp_path / "out.csv"), "-l", "3", str(quad_fmu)],
                          capture_output=True, text=True, timeout=300)
    text = proc.stdout + proc.stderr
    assert proc.returncode == 0, text[-3000:]
    for what in ("Error", "Warning"):
        counts = re.findall(rf"(\d+)\s+{what}\(s\)", text)
        assert counts and all(int(c) == 0 for c in counts), text[-3000:]
    with open(tmp_path / "out.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    assert len(rows) > 1 and float(rows[-1][0]) == pytest.approx(1.0), rows[-1:]
