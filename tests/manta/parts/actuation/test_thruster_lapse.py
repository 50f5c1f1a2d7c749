"""Thruster's thrust lapse (`zero_thrust_speed`) against its closed form, PX4's Gazebo motor
model: F(v) = F(0) clamp(1 - |v_axial| / V0, 0, 1), the reaction torque unscaled."""
from __future__ import annotations

import numpy as np
import pytest

from manta import Craft, DensityField, Sim, World
from manta.parts import IMU, Mass, Thruster

F0, V0, MASS = 10.0, 25.0, 2.0


def pushed(*, zero_thrust_speed: float) -> Sim:
    """A 2 kg craft with an IMU at its centre of mass and one thruster pushing +x at full
    throttle, with the given lapse; no gravity, so the IMU reads the thrust over the mass."""
    world = World()
    world.add(DensityField(rho=1.225))
    craft = world.add(Craft("c"))
    craft.add(Mass("m", mass=MASS, moi=(1.0, 1.0, 1.0)))
    craft.add(Thruster("t", force_quadratic=(F0, 0.0, 0.0), torque_quadratic=(0.5, 0.0, 0.0),
                       zero_thrust_speed=zero_thrust_speed))
    craft.add(IMU("imu"))
    sim = Sim(world, dt=0.004)
    sim.set_inputs({"c.t.throttle": 1.0})
    return sim


def thrust_and_roll_rate(sim: Sim, velocity) -> tuple[np.ndarray, float, float]:
    """One tick from `velocity`: the thrust the IMU reads after it (at the tick's new state),
    the axial speed it was read at, and the roll rate the reaction torque gave."""
    sim.reset({"c.velocity": velocity})
    sim.set_inputs({"c.t.throttle": 1.0})
    sim.step()
    force = np.asarray(sim.outputs["c.imu.accel"]) * MASS
    return force, float(sim.state["c.velocity"][0]), float(sim.state["c.angular_velocity"][0])


@pytest.mark.parametrize("v_axial", [0.0, 5.0, 12.5, 24.0, 25.0, 40.0, -10.0])
def test_the_thrust_lapses_linearly_with_the_axial_airspeed(v_axial):
    force, v, _ = thrust_and_roll_rate(pushed(zero_thrust_speed=V0), (v_axial, 0.0, 0.0))
    closed = F0 * min(max(1.0 - abs(v) / V0, 0.0), 1.0)
    assert force == pytest.approx((closed, 0.0, 0.0), abs=1e-9)
    if abs(v_axial) >= V0:
        assert v == v_axial, "no thrust at or past V0"


def test_only_the_axial_airspeed_lapses_it_and_not_the_reaction_torque():
    sim = pushed(zero_thrust_speed=V0)
    sideways, v, spin_sideways = thrust_and_roll_rate(sim, (0.0, 20.0, 5.0))
    # 20 m/s across the axis take nothing (only the tick's own 2 cm/s along it does)
    assert sideways == pytest.approx((F0 * (1.0 - v / V0), 0.0, 0.0), abs=1e-9)
    _, _, spin_fast = thrust_and_roll_rate(sim, (20.0, 0.0, 0.0))
    assert spin_fast == pytest.approx(spin_sideways, rel=1e-9)    # Gazebo: torque unscaled
    assert spin_fast == pytest.approx(0.5 * 0.004 / 1.0, rel=1e-6)


def test_no_lapse_by_default_and_a_negative_speed_is_refused():
    force, _, _ = thrust_and_roll_rate(pushed(zero_thrust_speed=0.0), (40.0, 0.0, 0.0))
    assert force == pytest.approx((F0, 0.0, 0.0), abs=1e-9)
    with pytest.raises(ValueError, match="zero_thrust_speed"):
        Thruster("t", force_quadratic=(F0, 0.0, 0.0), zero_thrust_speed=-1.0)
