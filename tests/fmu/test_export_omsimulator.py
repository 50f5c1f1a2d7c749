"""The FMU in OpenModelica's OMSimulator (the command-line tool, FMI 2.0 and 3.0 co-simulation),
against the reference runner. OMSimulator (v3.0.0, late 2025) reads an FMI 3.0 array as one
value (fmi3GetFloat64 with nValues = 1): the FMU refuses those reads with a logged message and
nothing else breaks, so the FMI 3.0 run here uses a tick whose slots are all scalars."""
from __future__ import annotations

import csv
import subprocess
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from fmu_fake_tick import FakeTick
from fmu_reference import Reference
from peers import require
from manta.trace.layout import Layout, Slot


def scalar_tick(dt: float = 0.01) -> FakeTick:
    """A damped oscillator with scalar slots only: a rated input and output, white noise."""
    state = Layout([Slot("sc.position", 1, "R1", default=np.array([1.0]), unit="m"),
                    Slot("sc.velocity", 1, "R1", default=np.array([0.0]), unit="m/s")],
                   what="state")
    inputs = Layout([Slot("sc.force", 1, "R1", default=np.array([0.25]), unit="N", rate=20.0)],
                    what="inputs")
    noise = Layout([Slot("sc.noise", 1, "R1", sigma=np.array([0.05]), role="white")],
                   what="noise")
    params = Layout([Slot("sc.stiffness", 1, "R1", default=np.array([4.0]), unit="N/m")],
                    what="params")
    output = Layout([Slot("sc.reading", 1, "R1", unit="m", rate=25.0),
                     Slot("sc.energy", 1, "R1", unit="J")], what="outputs")
    t, x, u, w, p = (ca.SX.sym("t"), ca.SX.sym("x", 2), ca.SX.sym("u"), ca.SX.sym("w"),
                     ca.SX.sym("p"))

    def y(x_):
        return ca.vertcat(x_[0] + w[0], 0.5 * x_[1] ** 2 + 0.5 * p[0] * x_[0] ** 2)
    v_next = x[1] + dt * (-p[0] * x[0] - 0.3 * x[1] + u[0])
    x_next = ca.vertcat(x[0] + dt * v_next, v_next)
    names = ["t", "x", "u", "w", "p"]
    step = ca.Function("step", [t, x, u, w, p], [x_next, y(x_next)], names, ["x_next", "y"])
    outs = ca.Function("outputs", [t, x, u, w, p], [y(x)], names, ["y"])
    return FakeTick(dt, step, outs, state, inputs, noise, params, output)


def _run(exe: str, fmu: Path, folder: Path, *, stop: float, dt: float
         ) -> tuple[dict[str, np.ndarray], str]:
    result = folder / (fmu.stem + ".csv")
    proc = subprocess.run([exe, str(fmu), "--mode=cs", f"--stopTime={stop}", f"--stepSize={dt}",
                           f"--resultFile={result}"], capture_output=True, text=True,
                          timeout=120, cwd=folder)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    with open(result, newline="") as fh:
        rows = list(csv.reader(fh))
    head = [h.strip() for h in rows[0]]
    data = np.array([[float(v) for v in r] for r in rows[1:]])
    # OMSimulator writes a row before and after each communication point: keep the last
    last = np.r_[np.diff(data[:, 0]) > 0, True]
    data = data[last]
    return {name: data[:, i] for i, name in enumerate(head)}, proc.stdout + proc.stderr


def _reference(tick, steps: int) -> np.ndarray:
    ref = Reference(tick, seed=0)
    return np.array([ref.y.copy()] + [ref.step() for _ in range(steps)])


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_omsimulator_runs_the_scalar_fmu_like_the_reference(fmi_version, tmp_path):
    import fmu
    exe = str(require("omsimulator"))
    tick = scalar_tick()
    path = tmp_path / f"sc{fmi_version}.fmu"
    fmu.export_tick(tick, path, fmi_version=fmi_version)
    got, log = _run(exe, path, tmp_path, stop=1.0, dt=tick.dt)
    assert f"Loading FMI version {fmi_version}" in log or fmi_version == 2
    want = _reference(tick, 100)
    t = got["time"]
    assert len(t) == 101 and np.allclose(t, np.arange(101) * tick.dt, atol=1e-9)
    for j, name in enumerate(tick.output.component_names()):
        # OMSimulator's CSV has 12 significant digits
        np.testing.assert_allclose(got[name], want[:, j], rtol=1e-10, atol=1e-11)
    assert "error" not in log.lower().replace("0 errors", "")


def test_omsimulator_runs_the_fmi2_oscillator(osc_fmu, osc_tick, tmp_path):
    exe = str(require("omsimulator"))
    got, _ = _run(exe, Path(osc_fmu), tmp_path, stop=1.0, dt=osc_tick.dt)
    want = _reference(osc_tick, 100)
    for j, name in enumerate(osc_tick.output.component_names()):
        np.testing.assert_allclose(got[name], want[:, j], rtol=1e-10, atol=1e-11)


def test_omsimulator_array_reads_are_refused_with_a_message(osc_fmu3, tmp_path):
    exe = str(require("omsimulator"))
    proc = subprocess.run([exe, str(osc_fmu3), "--mode=cs", "--stopTime=0.05",
                           "--stepSize=0.01", f"--resultFile={tmp_path / 'x.csv'}"],
                          capture_output=True, text=True, timeout=120, cwd=tmp_path)
    log = proc.stdout + proc.stderr
    assert "Loading FMI version 3" in log
    assert "nValues = 1, but the 1 value references hold 4 values" in log
    assert "Segmentation" not in log and proc.returncode in (0, 1)
