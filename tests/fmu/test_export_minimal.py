"""A tick with no inputs, no noise and no parameters still makes a valid, working FMU."""
from __future__ import annotations

import casadi as ca
import numpy as np

import fmu
from manta.trace.layout import Layout, Slot
from fmu_fake_tick import FakeTick


def _falling(dt=0.01) -> FakeTick:
    state = Layout([Slot("ball.height", 1, "R1", default=np.array([10.0]), unit="m"),
                    Slot("ball.speed", 1, "R1", default=np.array([0.0]), unit="m/s")],
                   what="state")
    empty = Layout([], what="empty")
    output = Layout([Slot("ball.altitude", 1, "R1", unit="m")], what="outputs")
    t, x = ca.SX.sym("t"), ca.SX.sym("x", 2)
    u, w, p = ca.SX.sym("u", 0), ca.SX.sym("w", 0), ca.SX.sym("p", 0)
    xn = ca.vertcat(x[0] + dt * x[1], x[1] - 9.81 * dt)
    step = ca.Function("step", [t, x, u, w, p], [xn, xn[0]])
    outs = ca.Function("outputs", [t, x, u, w, p], [x[0]])
    return FakeTick(dt, step, outs, state, empty, empty, empty, output)


def test_empty_layouts(tmp_path, ctypes_host):
    from fmpy.validation import validate_fmu
    path = tmp_path / "ball.fmu"
    fmu.export_tick(_falling(), path)
    assert validate_fmu(str(path)) == []
    h = ctypes_host.FMU(ctypes_host.unzip(str(path)))
    rows = ctypes_host.run_outputs(h, steps=10, h=0.01)
    z, v = 10.0, 0.0
    for row in rows:
        z, v = z + 0.01 * v, v - 9.81 * 0.01
        assert abs(row[0] - z) < 1e-12
