"""Thruster's `thrust_fraction` (a motor fault) against its closed form: force and reaction
torque scale by it, live through `sim.set_parameters`, 1 by default (the tick as it was)."""
from __future__ import annotations

import numpy as np
import pytest

from manta import Craft, Sim, World
from manta.parts import IMU, Mass, Thruster

F0, TAU0, MASS, IXX, DT = 8.0, 0.3, 2.0, 0.5, 0.004


def rig(**sim_kw) -> Sim:
    """A 2 kg craft in no gravity, an IMU at its centre, one thruster pushing +x with a roll
    reaction torque, at full throttle."""
    world = World()
    craft = world.add(Craft("c"))
    craft.add(Mass("m", mass=MASS, moi=(IXX, 1.0, 1.0)))
    craft.add(Thruster("t", force=(F0, 0.0, 0.0), torque=(TAU0, 0.0, 0.0)))
    craft.add(IMU("imu"))
    sim = Sim(world, DT, **sim_kw)
    sim.set_inputs({"c.t.throttle": 1.0})
    return sim


def push_and_spin(sim: Sim, fraction: float | None = None) -> tuple[float, float]:
    """(force N along x, roll acceleration rad/s^2) over one tick from rest, the motor at
    `fraction` (set live) or as built."""
    sim.reset()
    if fraction is not None:
        sim.set_parameters({"c.t.thrust_fraction": fraction})
    sim.set_inputs({"c.t.throttle": 1.0})
    sim.step()
    return (float(np.asarray(sim.outputs["c.imu.accel"])[0]) * MASS,
            float(sim.state["c.angular_velocity"][0]) / DT)


@pytest.mark.parametrize("fraction", [1.0, 0.5, 0.0])
def test_the_fraction_scales_force_and_reaction_torque_live(fraction):
    sim = rig(parameters=["c.t.thrust_fraction"])
    tick = sim.tick
    force, alpha = push_and_spin(sim, fraction)
    assert force == pytest.approx(F0 * fraction, abs=1e-9)
    assert alpha == pytest.approx(TAU0 * fraction / IXX, rel=1e-9, abs=1e-12)
    assert sim.tick is tick


def test_the_default_is_a_healthy_motor_and_the_reference_names_stay():
    force, alpha = push_and_spin(rig())
    assert (force, alpha) == pytest.approx((F0, TAU0 / IXX), rel=1e-9)
    t = Thruster("t")
    assert t.thrust_fraction == 1.0
    assert {"force", "torque", "force_quadratic", "torque_quadratic", "spin_up_time",
            "spin_down_time", "zero_thrust_speed", "throttle", "force_noise_sigma",
            "torque_noise_sigma", "thrust_fraction"} <= set(t.override_names())
