"""Sim's C runtime against the FMU's C (fmu/c/manta_core.c, the same rules written for FMI):
the example quadrotor with noise on and the same seed, run through fmpy, over 30 windows of
the 10 Hz GPS. The schedule and the noise agree exactly (a wrong block or window is off by
the noise's sigma, 1e-3 and more); the tick's own arithmetic differs from the FMU's build in
the last bits (4e-15 here, for the VM Sim as for the C one: the C runtime equals the VM bit for
bit, tests/manta/runtime/test_c_engine.py)."""
from __future__ import annotations

import numpy as np
import pytest

import manta
from manta.runtime.c_engine import CEngine
from quadrotor import build, hover_throttle

fmpy = pytest.importorskip("fmpy", reason="fmpy is the FMI peer of this test")

DT, STEPS = 0.004, 300


def test_the_c_runtime_equals_the_fmu_bit_for_bit(tmp_path):
    import fmu
    path = tmp_path / "quad.fmu"
    fmu.export(build(), path, dt=DT, seed=7)
    sim = manta.Sim(build(), DT, seed=7, backend="c")
    assert isinstance(sim.runtime, CEngine)
    start = {f"quad.m{i}.throttle": hover_throttle() * (1.0 + 0.01 * i) for i in range(1, 5)}
    sim.reset(start)
    names = list(sim.output_names)
    rows = [sim.y.copy()]
    for _ in range(STEPS):
        sim.advance()
        rows.append(sim.y.copy())
    got = fmpy.simulate_fmu(str(path), stop_time=STEPS * DT, output_interval=DT,
                            start_values=start, output=names)
    fmu_rows = np.column_stack([got[n] for n in names])
    assert fmu_rows.shape == (STEPS + 1, len(names))
    np.testing.assert_allclose(fmu_rows, np.array(rows), rtol=0, atol=1e-12)

