"""Thruster motor lag (spin_up_time / spin_down_time) against the closed-form step response."""
from __future__ import annotations

import math

import numpy as np
import pytest

from manta import Craft, Sim, World
from manta.parts import Mass, Thruster

DT, MASS, F = 0.004, 2.0, 10.0
UP, DOWN = 0.0125, 0.025              # PX4's Gazebo Iris: timeConstantUp / timeConstantDown


def rocket(**lag) -> Sim:
    """A free body (no gravity) pushed along +x by one lagged thruster."""
    world = World()
    craft = world.add(Craft("c"))
    craft.add(Mass("body", mass=MASS, moi=(1.0, 1.0, 1.0)))
    craft.add(Thruster("m", force=(F, 0.0, 0.0), **lag))
    return Sim(world, dt=DT)


def test_spin_up_is_the_exponential_step_response():
    sim = rocket(spin_up_time=UP, spin_down_time=DOWN)
    sim.set_inputs({"c.m.throttle": 1.0})
    a = math.exp(-DT / UP)
    spins, speeds = [], []
    for _ in range(40):
        sim.step()
        spins.append(float(sim.state["c.m.spin"]))
        speeds.append(float(sim.state["c.velocity"][0]))
    k = np.arange(1, 41)
    np.testing.assert_allclose(spins, 1.0 - a ** k, rtol=0, atol=1e-12)
    # The thrust of tick j is F s_j (s_0 = 0): v_N = F/m dt sum_{j<N} (1 - a^j).
    v_closed = F / MASS * DT * (k - (1.0 - a ** k) / (1.0 - a))
    np.testing.assert_allclose(speeds, v_closed, rtol=1e-9, atol=1e-12)


def test_spin_down_uses_its_own_time_constant():
    sim = rocket(spin_up_time=UP, spin_down_time=DOWN)
    sim.reset({"c.m.spin": 0.8})
    sim.set_inputs({"c.m.throttle": 0.2})
    b = math.exp(-DT / DOWN)
    got = []
    for _ in range(30):
        sim.step()
        got.append(float(sim.state["c.m.spin"]))
    np.testing.assert_allclose(got, 0.2 + 0.6 * b ** np.arange(1, 31), rtol=0, atol=1e-12)


def test_thrust_is_quadratic_in_the_lagged_spin():
    world = World()
    craft = world.add(Craft("c"))
    craft.add(Mass("body", mass=MASS, moi=(1.0, 1.0, 1.0)))
    craft.add(Thruster("m", force_quadratic=(F, 0.0, 0.0), spin_up_time=UP))
    sim = Sim(world, dt=DT)
    sim.reset({"c.m.spin": 0.5})
    sim.step({"c.m.throttle": 0.5})           # settled: s = u = 0.5, F s^2 over one tick
    assert sim.state["c.velocity"][0] == pytest.approx(F * 0.25 / MASS * DT, rel=1e-12)


def test_no_lag_keeps_the_thruster_stateless_and_instant():
    sim = rocket()
    assert "c.m.spin" not in sim.tick.state.names
    sim.step({"c.m.throttle": 1.0})
    assert sim.state["c.velocity"][0] == pytest.approx(F / MASS * DT, rel=1e-12)


@pytest.mark.parametrize("bad", [-0.01, float("nan"), "fast"])
def test_a_bad_time_constant_is_refused_naming_the_thruster(bad):
    with pytest.raises(ValueError, match="Thruster 'm'.*spin_down_time"):
        Thruster("m", spin_down_time=bad)


def test_the_px4_quadrotor_flies_on_lagged_motors():
    import px4_quadrotor
    sim = Sim(px4_quadrotor.build(noise=False), dt=DT)
    names = [f"quad.m{i}.spin" for i in range(1, 5)]
    assert all(n in sim.tick.state.names for n in names)
    sim.set_inputs({f"quad.m{i}.throttle": 0.7 for i in range(1, 5)})
    sim.step()
    sim.step()
    a = math.exp(-DT / px4_quadrotor.SPIN_UP_TIME)
    assert [float(sim.state[n]) for n in names] == pytest.approx([0.7 * (1 - a * a)] * 4,
                                                                 abs=1e-12)
