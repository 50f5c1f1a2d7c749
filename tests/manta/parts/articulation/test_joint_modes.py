"""Joint modes on a free wheel (axis through the body centre): saturating clamps the command to
+-stall_torque, passive ignores it, viscous damping decays the relative rate. The closed forms
use the exchange I_b w' = -tau, I_w (w' + rate') = tau: rate' = tau (1/I_w + 1/I_b)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from manta import Craft, Sim, World
from manta.parts import Mass, RevoluteJoint

I_B, I_W = 2.0, 0.02


def _sim(**joint) -> Sim:
    w = World()
    c = w.add(Craft("sat"))
    c.add(Mass("body", mass=10.0, moi=(1.0, 1.5, I_B)))
    j = c.add(RevoluteJoint("wheel", axis=(0, 0, 1), **joint))
    j.add(Mass("rotor", mass=1.0, moi=(0.01, 0.01, I_W)))
    return Sim(w, 1e-3)


@pytest.mark.parametrize("cmd,applied", [(5.0, 1.0), (-5.0, -1.0), (0.3, 0.3)])
def test_saturating_mode_clamps_the_command(cmd, applied):
    sim = _sim(mode="saturating", stall_torque=1.0)
    traj = sim.run(0.5, inputs={"sat.wheel.torque_cmd": cmd})
    assert np.allclose(traj["sat.wheel.torque"][1:], applied)
    expect = applied * 0.5 * (1 / I_W + 1 / I_B)
    assert float(sim.state["sat.wheel.rate"]) == pytest.approx(expect, rel=1e-10)


def test_passive_mode_ignores_the_command():
    sim = _sim(mode="passive")
    y = sim.step({"sat.wheel.torque_cmd": 3.0})
    sim.run(0.3)
    assert float(y["sat.wheel.torque"]) == 0.0
    assert float(sim.state["sat.wheel.rate"]) == 0.0
    assert np.allclose(sim.state["sat.angular_velocity"], 0.0)


def test_viscous_damping_decays_the_relative_rate():
    c = 0.01
    sim = _sim(mode="passive", damping=c, rate=20.0)
    sim.run(2.0)
    expect = 20.0 * math.exp(-c * (1 / I_W + 1 / I_B) * 2.0)
    assert float(sim.state["sat.wheel.rate"]) == pytest.approx(expect, rel=1e-8)
    # angular momentum stays zero: I_b w + I_w (w + rate) = I_w * 20 at the start
    wz = float(sim.state["sat.angular_velocity"][2])
    assert I_B * wz + I_W * (wz + float(sim.state["sat.wheel.rate"])) == pytest.approx(
        I_W * 20.0, rel=1e-10)


def test_promoted_damping_and_rotor_inertia_are_live_parameters():
    """System identification targets: the joint damping and a rotor Mass under the joint."""
    w = World()
    c = w.add(Craft("sat"))
    c.add(Mass("body", mass=10.0, moi=(1.0, 1.5, I_B)))
    j = c.add(RevoluteJoint("wheel", axis=(0, 0, 1), damping=0.01, rate=20.0))
    j.add(Mass("rotor", mass=1.0, moi=(0.01, 0.01, I_W)))
    sim = Sim(w, 1e-3, parameters=["sat.wheel.damping", "sat.rotor.moi"])
    sim.set_parameters({"sat.wheel.damping": 0.02, "sat.rotor.moi": (0.01, 0.01, 0.04)})
    sim.run(1.0)
    expect = 20.0 * math.exp(-0.02 * (1 / 0.04 + 1 / I_B) * 1.0)
    assert float(sim.state["sat.wheel.rate"]) == pytest.approx(expect, rel=1e-8)
