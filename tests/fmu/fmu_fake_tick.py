"""A small hand-built tick with the documented signature (docs/interfaces.md), for exporter
tests that must not depend on the core: a damped oscillator with one latched input, a rated
and an unrated output, an SO3 state, white noise and two promoted parameters."""
from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from manta.trace.layout import Layout, Slot


@dataclass
class FakeTick:
    dt: float
    step: ca.Function
    outputs: ca.Function
    state: Layout
    inputs: Layout
    noise: Layout
    params: Layout
    output: Layout
    integrator: str = "euler"


def make_fake_tick(dt: float = 0.01, *, sigma: float = 0.05, input_rate: float | None = 20.0,
                   output_rate: float | None = 25.0) -> FakeTick:
    state = Layout([
        Slot("osc.position", 1, "R1", default=np.array([1.0]), unit="m",
             description="oscillator position", role="part_state", part="osc"),
        Slot("osc.velocity", 1, "R1", default=np.array([0.0]), unit="m/s",
             description="oscillator velocity", role="part_state", part="osc"),
        Slot("osc.attitude", 4, "SO3", default=np.array([1.0, 0, 0, 0]),
             description="a spinning frame", role="rigid", frame="World"),
    ], what="state")
    inputs = Layout([Slot("osc.force", 1, "R1", default=np.array([0.25]), unit="N",
                          description="force on the mass", rate=input_rate, part="osc")],
                    what="inputs")
    noise = Layout([Slot("osc.sensor.noise", 2, "Rn", sigma=np.array([sigma, 2 * sigma]),
                         unit="m", description="sensor noise", role="white")], what="noise")
    params = Layout([
        Slot("osc.stiffness", 1, "R1", default=np.array([4.0]), unit="N/m",
             description="spring constant"),
        Slot("osc.damping", 1, "R1", default=np.array([0.3]), unit="N.s/m",
             description="damping coefficient"),
    ], what="params")
    output = Layout([
        Slot("osc.sensor.reading", 2, "Rn", unit="m", description="noisy position and speed",
             rate=output_rate),
        Slot("osc.energy", 1, "R1", unit="J", description="mechanical energy"),
        Slot("osc.spin", 4, "SO3", description="frame attitude"),
    ], what="outputs")

    t = ca.SX.sym("t")
    x = ca.SX.sym("x", state.size)
    u = ca.SX.sym("u", inputs.size)
    w = ca.SX.sym("w", noise.size)
    p = ca.SX.sym("p", params.size)

    def outputs_expr(t_, x_):
        reading = ca.vertcat(x_[0] + w[0], x_[1] + w[1])
        energy = 0.5 * x_[1] ** 2 + 0.5 * p[0] * x_[0] ** 2 + 0.0 * ca.sin(t_)
        return ca.vertcat(reading, energy, x_[2:6])

    acc = -p[0] * x[0] - p[1] * x[1] + u[0] + 0.1 * ca.sin(3 * t)
    v_next = x[1] + dt * acc
    pos_next = x[0] + dt * v_next
    q = x[2:6]
    half = 0.5 * dt * 0.7
    dq = ca.vertcat(ca.cos(half), 0, 0, ca.sin(half))
    qn = ca.vertcat(q[0] * dq[0] - q[3] * dq[3], q[1] * dq[0] - q[2] * dq[3],
                    q[2] * dq[0] + q[1] * dq[3], q[3] * dq[0] + q[0] * dq[3])
    qn = qn / ca.norm_2(qn)
    x_next = ca.vertcat(pos_next, v_next, qn)
    step = ca.Function("step", [t, x, u, w, p], [x_next, outputs_expr(t + dt, x_next)],
                       ["t", "x", "u", "w", "p"], ["x_next", "y"])
    outs = ca.Function("outputs", [t, x, u, w, p], [outputs_expr(t, x)],
                       ["t", "x", "u", "w", "p"], ["y"])
    return FakeTick(dt, step, outs, state, inputs, noise, params, output)
