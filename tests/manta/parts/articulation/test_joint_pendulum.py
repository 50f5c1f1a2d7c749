"""A pendulum on a revolute joint: the small-amplitude period against its closed form.

The base is a very heavy body held up by a thruster through its centre (a fixed pivot to
1e-6): a free-falling base would carry the pendulum weightless.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from manta import Craft, GravityField, Sim, World
from manta.parts import IMU, Mass, RevoluteJoint, Thruster

G = 9.81
BASE = 1e6  # kg


def _pendulum(*, length: float, bob: float, bob_moi: float, angle: float,
              pivot=(0.0, 0.0, 0.0)) -> World:
    w = World()
    w.add(GravityField(g=(0.0, 0.0, -G)))
    c = w.add(Craft("rig"))
    c.add(Mass("base", mass=BASE, moi=(BASE, BASE, BASE), transform=pivot))
    c.add(Thruster("lift", force=(0.0, 0.0, (BASE + bob) * G), throttle=1.0, transform=pivot))
    hinge = c.add(RevoluteJoint("hinge", axis=(0, 1, 0), angle=angle, rate=0.0, transform=pivot))
    hinge.add(Mass("bob", mass=bob, moi=(bob_moi, bob_moi, bob_moi),
                   transform=(0.0, 0.0, -length)))
    return w


def _period(t: np.ndarray, x: np.ndarray) -> float:
    """Mean period from the upward zero crossings (linear interpolation)."""
    i = np.nonzero((x[:-1] < 0) & (x[1:] >= 0))[0]
    tc = t[i] - x[i] * (t[i + 1] - t[i]) / (x[i + 1] - x[i])
    assert len(tc) >= 3, "too few swings recorded"
    return float(np.mean(np.diff(tc)))


def _closed_form(L_eff: float, theta0: float) -> float:
    """Period of a pendulum of equivalent length L_eff at amplitude theta0 (series to theta^4)."""
    return 2 * math.pi * math.sqrt(L_eff / G) * (1 + theta0 ** 2 / 16 + 11 * theta0 ** 4 / 3072)


@pytest.mark.parametrize("bob_moi", [0.0, 0.05])
def test_pendulum_period_matches_closed_form(bob_moi):
    L, m, th0 = 0.8, 1.0, 0.02
    sim = Sim(_pendulum(length=L, bob=m, bob_moi=bob_moi, angle=th0), 1e-3)
    traj = sim.run(9.0, record=["rig.hinge.angle"])
    T = _period(traj.t, traj["rig.hinge.angle"])
    # a compound pendulum: I_pivot / (m L) is the equivalent simple length
    expect = _closed_form((m * L * L + bob_moi) / (m * L), th0)
    assert T == pytest.approx(expect, rel=2e-5)


def test_pendulum_with_offset_pivot_and_euler_integrator():
    L, m, th0 = 0.5, 2.0, 0.01
    w = _pendulum(length=L, bob=m, bob_moi=0.0, angle=th0, pivot=(0.3, -0.2, 0.1))
    sim = Sim(w, 5e-4, integrator="euler")
    traj = sim.run(6.0, record=["rig.hinge.angle"])
    T = _period(traj.t, traj["rig.hinge.angle"])
    assert T == pytest.approx(_closed_form(L, th0), rel=1e-3)


def test_pendulum_state_reads_back_and_is_continuous():
    sim = Sim(_pendulum(length=1.0, bob=1.0, bob_moi=0.0, angle=0.1), 1e-3)
    assert sim.state["rig.hinge.angle"] == pytest.approx(0.1)
    assert sim.tick.state["rig.hinge.angle"].role == "joint.angle"
    assert sim.tick.state["rig.hinge.rate"].role == "joint.rate"
    sim.step()
    # released from rest: theta'' = -g/L sin(theta0)
    acc = -G * math.sin(0.1)
    assert sim.state["rig.hinge.rate"] == pytest.approx(acc * 1e-3, rel=1e-4)


def test_imu_on_the_bob_reads_the_string_tension_in_its_own_frame():
    """Released from rest at theta: the bob's specific force is the tension per unit mass,
    g cos(theta), along the string towards the pivot: +z of the bob's (rotated) frame."""
    th = 0.6
    w = _pendulum(length=1.0, bob=1.0, bob_moi=0.0, angle=th)
    w.craft("rig").part("hinge").add(IMU("imu", transform=(0.0, 0.0, -1.0)))
    y = Sim(w, 1e-3).outputs
    assert np.allclose(y["rig.imu.accel"], [0.0, 0.0, G * math.cos(th)], atol=1e-5)
    assert np.allclose(y["rig.imu.gyro"], 0.0, atol=1e-12)
