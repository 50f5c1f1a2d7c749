"""MulticopterCascade against closed forms: the hover equilibrium (the hover throttle, held),
the velocity loop's first-order time constant, the steady altitude error of a mass mismatch
without integral action (and none with it), and in closed loop: reaching and holding a
position and heading setpoint with sensor noise."""
from __future__ import annotations

import math

import numpy as np
import pytest

import quadrotor as q
from manta import Craft, Sim
from manta.control import start
from manta.control.multicopter import MulticopterCascade
from manta.parts import Mass, Thruster

DT = 0.004
ROTORS = tuple((f"quad.{n}.throttle", x, y, s) for n, x, y, s in q.ROTORS)


def cascade(**overrides):
    kw = dict(mass=q.MASS, inertia=q.INERTIA, rotors=ROTORS, max_thrust=q.MAX_THRUST, km=q.KM)
    kw.update(overrides)
    return MulticopterCascade("ctl", **kw)


def bare_quad(mass: float = q.MASS, **overrides):
    """The example's airframe without drag or sensors (z'' is exactly the commanded one)."""
    world = q.environment(ground=False)
    quad = world.add(Craft("quad"))
    quad.add(Mass("body", mass=mass, moi=q.INERTIA))
    for rotor, x, y, spin in q.ROTORS:
        quad.add(Thruster(rotor, transform=(x, y, 0.0), force_quadratic=(0.0, 0.0, q.MAX_THRUST),
                          torque_quadratic=(0.0, 0.0, -spin * q.KM * q.MAX_THRUST)))
    quad.add(cascade(**overrides))
    return world


def test_hover_is_an_equilibrium_at_the_hover_throttle():
    sim = Sim(bare_quad(), DT, backend="vm")
    for rotor, *_ in q.ROTORS:
        assert sim.outputs[f"quad.ctl.{rotor}_throttle"] == pytest.approx(q.hover_throttle(),
                                                                         abs=1e-12)
    traj = sim.run(2.0)
    assert np.abs(traj["quad.position"]).max() < 1e-12
    assert np.abs(traj["quad.ctl.velocity_integral"]).max() < 1e-12


def test_velocity_loop_is_first_order_with_time_constant_one_over_the_gain():
    kv = 3.0
    sim = Sim(bare_quad(position_gain=(0.0, 0.0, 0.0), velocity_gain=(2.0, 2.0, kv),
                        velocity_integral_gain=(0.0, 0.0, 0.0), velocity_feedforward=(0, 0, 1.0)),
              DT, backend="vm")
    traj = sim.run(2.0)
    vz = traj["quad.velocity"][:, 2]
    n = np.arange(len(vz))
    # the acceleration is held over each step: v_n = 1 - (1 - kv dt)^n exactly
    np.testing.assert_allclose(vz, 1.0 - (1.0 - kv * DT) ** n, rtol=0, atol=1e-9)
    tau = int(round(1.0 / kv / DT))
    assert vz[tau] == pytest.approx(1.0 - math.exp(-1.0), abs=0.01)
    assert np.abs(traj["quad.position"][:, :2]).max() < 1e-12      # straight up


def test_mass_mismatch_leaves_the_closed_form_error_without_integral_and_none_with_it():
    ratio, kp, kv = 1.1, 4.0, 3.0
    common = dict(position_gain=(1.5, 1.5, kp), velocity_gain=(2.0, 2.0, kv),
                  position_setpoint=(0.0, 0.0, 1.0))
    p_only = Sim(bare_quad(mass=ratio * q.MASS, velocity_integral_gain=(0.0, 0.0, 0.0),
                           **common), DT, backend="vm")
    z = p_only.run(15.0)["quad.position"][-1, 2]
    # m_true z'' = m_nom (g + a) - m_true g = 0  =>  a = (ratio - 1) g = kv kp (1 - z)
    assert 1.0 - z == pytest.approx((ratio - 1.0) * 9.81 / (kp * kv), abs=1e-6)
    pi = Sim(bare_quad(mass=ratio * q.MASS, velocity_integral_gain=(0.4, 0.4, 1.0), **common),
             DT, backend="vm")
    traj = pi.run(30.0)
    assert abs(traj["quad.position"][-1, 2] - 1.0) < 1e-3
    assert traj["quad.ctl.velocity_integral"][-1, 2] == pytest.approx((ratio - 1) * 9.81,
                                                                       rel=1e-2)


def test_anti_windup_bounds_the_integral_while_the_collective_saturates():
    """thrust_max 0.3 cannot carry the weight: the collective stays saturated at its maximum
    with the craft below its setpoint, and the vertical integral does not wind up."""
    sim = Sim(bare_quad(thrust_max=0.3, max_speed_up=100.0, position_setpoint=(0, 0, 50.0)),
              DT, backend="vm")
    traj = sim.run(3.0)
    assert np.abs(traj["quad.ctl.velocity_integral"][:, 2]).max() < 1e-12


def test_closed_loop_reaches_and_holds_a_setpoint_with_noise():
    world = q.build(noise=True)
    world.craft("quad").add(cascade(gyro="quad.imu.gyro", position_setpoint=(1.0, -0.5, 2.0),
                                    yaw_setpoint=0.5))
    sim = Sim(world, DT, seed=3)
    start(sim)
    traj = sim.run(12.0)
    late = traj.t >= 9.0
    p = traj["quad.position"][late]
    assert np.abs(p - [1.0, -0.5, 2.0]).max() < 0.05
    qa = traj["quad.attitude"][late]
    yaw = np.arctan2(2 * (qa[:, 0] * qa[:, 3] + qa[:, 1] * qa[:, 2]),
                     1 - 2 * (qa[:, 2] ** 2 + qa[:, 3] ** 2))
    assert np.abs(yaw - 0.5).max() < 0.02
    assert np.abs(traj["quad.ctl.rate_integral"]).max() <= 3.0 + 1e-12    # its limit


def test_bad_rotors_are_refused_naming_the_part():
    with pytest.raises(ValueError, match="MulticopterCascade 'ctl': rotor .* is not"):
        cascade(rotors=(("quad.m1.throttle", 0.1, 0.1),) + ROTORS[1:])
    with pytest.raises(ValueError, match="rank < 4"):
        cascade(rotors=tuple((n, 0.1, 0.1, 1) for n, *_ in ROTORS))


def test_promoted_gains_are_tuned_without_a_rebuild():
    ratio = 1.1
    world = bare_quad(mass=ratio * q.MASS, velocity_integral_gain=(0.0, 0.0, 0.0),
                      position_setpoint=(0.0, 0.0, 1.0))
    sim = Sim(world, DT, backend="vm",
              parameters=["quad.ctl.position_gain", "quad.ctl.velocity_gain"])
    for kp, kv in ((2.0, 5.0), (6.0, 1.5)):
        sim.reset()      # back to the world's values; then the new gains
        sim.set_parameters({"quad.ctl.position_gain": (1.5, 1.5, kp),
                            "quad.ctl.velocity_gain": (2.0, 2.0, kv)})
        z = sim.run(20.0)["quad.position"][-1, 2]
        assert 1.0 - z == pytest.approx((ratio - 1.0) * 9.81 / (kp * kv), abs=1e-6)
