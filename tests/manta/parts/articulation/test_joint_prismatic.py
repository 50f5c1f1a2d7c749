"""A mass on a prismatic joint, sprung by a commanded force (-k x each tick) and damped by the
joint's viscous damping, on a free-floating base: it oscillates at the damped frequency of the
reduced mass mu = m M / (m + M), decays at c / (2 mu), and the base recoils (momentum zero)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from manta import Craft, Sim, World
from manta.parts import Mass, PrismaticJoint

M_BASE, M_SLIDER, K, C = 3.0, 1.0, 30.0, 0.3


def _world() -> World:
    w = World()
    c = w.add(Craft("c"))
    c.add(Mass("base", mass=M_BASE, moi=(0.1, 0.1, 0.1)))
    s = c.add(PrismaticJoint("slide", axis=(2.0, 0.0, 0.0), mode="saturating",
                             stall_force=1e3, damping=C, displacement=0.1))
    s.add(Mass("slider", mass=M_SLIDER, moi=(0.01, 0.01, 0.01)))
    return w


def test_prismatic_spring_frequency_and_decay():
    dt = 2e-4
    sim = Sim(_world(), dt)
    traj = sim.run(4.0, inputs=lambda t, y: {
        "c.slide.force_cmd": -K * float(sim.state["c.slide.displacement"])},
        record=["c.slide.displacement", "c.velocity", "c.slide.rate"])
    t, x = traj.t, traj["c.slide.displacement"]
    mu = M_SLIDER * M_BASE / (M_SLIDER + M_BASE)
    # the held command lags half a tick: an effective damping of k dt / 2 less (a closed form
    # of the zero-order hold), which also leaves the frequency untouched to O(dt^2)
    c_eff = C - K * dt / 2
    wd = math.sqrt(K / mu - (c_eff / (2 * mu)) ** 2)
    up = np.nonzero((x[:-1] < 0) & (x[1:] >= 0))[0]
    tc = t[up] - x[up] * (t[up + 1] - t[up]) / (x[up + 1] - x[up])
    assert np.mean(np.diff(tc)) == pytest.approx(2 * math.pi / wd, rel=1e-4)
    # amplitude envelope: successive maxima shrink by exp(-c/(2 mu) T)
    peaks = np.nonzero((x[1:-1] > x[:-2]) & (x[1:-1] >= x[2:]))[0] + 1
    decay = np.log(x[peaks[0]] / x[peaks[-1]]) / (t[peaks[-1]] - t[peaks[0]])
    assert decay == pytest.approx(c_eff / (2 * mu), rel=1e-2)
    # the base recoils: total momentum stays zero
    p = (M_BASE + M_SLIDER) * traj["c.velocity"][:, 0] + M_SLIDER * traj["c.slide.rate"]
    assert np.max(np.abs(p)) < 1e-10
    assert np.max(np.abs(traj["c.velocity"][:, 0])) > 0.05


def test_prismatic_saturation_clamps_the_force():
    sim = Sim(_world(), 1e-3)
    y = sim.step({"c.slide.force_cmd": 5e3})
    assert float(y["c.slide.force"]) == pytest.approx(1e3)
